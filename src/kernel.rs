//! The cubic spline kernel (Monaghan 2005) in three dimensions.
//!
//! With smoothing length `h` and `q = r / h`:
//!
//! ```text
//! W(r) = sigma * ( (2 - q)^3 / 4 - (1 - q)^3 )   for q < 1
//! W(r) = sigma * (2 - q)^3 / 4                   for 1 <= q < 2
//! W(r) = 0                                       otherwise,      sigma = 1 / (pi h^3)
//! ```
//!
//! written branch-free as `sigma * (max(2 - q, 0)^3 / 4 - max(1 - q, 0)^3)`. The support
//! radius is `2 h`; this crate uses `h = spacing`, so the support is twice the particle
//! spacing (README, "The physics, briefly").

use crate::math::Vector;

/// Cubic spline kernel with smoothing length `h` (support `2 h`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubicSpline {
    h: f32,
    inv_h: f32,
    sigma: f32,
}

impl CubicSpline {
    /// A kernel with smoothing length `h` (support radius `2 h`).
    pub fn new(h: f32) -> Self {
        Self {
            h,
            inv_h: 1.0 / h,
            sigma: 1.0 / (std::f32::consts::PI * h * h * h),
        }
    }

    /// Smoothing length `h`.
    pub fn h(&self) -> f32 {
        self.h
    }

    /// `1 / h`.
    pub fn inv_h(&self) -> f32 {
        self.inv_h
    }

    /// Normalisation `1 / (pi h^3)`.
    pub fn sigma(&self) -> f32 {
        self.sigma
    }

    /// Support radius `2 h`: the kernel and its gradient vanish beyond it.
    pub fn support(&self) -> f32 {
        2.0 * self.h
    }

    /// `W(r)` for a distance `r >= 0`.
    #[inline(always)]
    pub fn w(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        let a = (2.0 - q).max(0.0);
        let b = (1.0 - q).max(0.0);
        self.sigma * (0.25 * a * a * a - b * b * b)
    }

    /// `dW/dr` for a distance `r >= 0` (non-positive).
    #[inline(always)]
    pub fn dw_dr(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        let a = (2.0 - q).max(0.0);
        let b = (1.0 - q).max(0.0);
        self.sigma * self.inv_h * (3.0 * b * b - 0.75 * a * a)
    }

    /// Gradient `grad_i W(x_i - x_j)` for `d = x_i - x_j`. Zero at `d = 0`.
    #[inline(always)]
    pub fn grad(&self, d: Vector) -> Vector {
        let r = d.length();
        if r <= 1e-12 {
            return Vector::ZERO;
        }
        d * (self.dw_dr(r) / r)
    }
}
