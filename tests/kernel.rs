//! The cubic spline kernel: normalisation on the particle lattice, gradient symmetry, support.

mod common;

use common::Rng;
use sleepy_sph::kernel::CubicSpline;
use sleepy_sph::math::Vector;

/// `sum_i h^3 W(x - x_i)` over a cubic lattice of spacing `h` (the crate's rest lattice: the
/// smoothing length equals the spacing).
fn lattice_sum(kernel: &CubicSpline, spacing: f32, offset: Vector) -> f64 {
    let n = (kernel.support() / spacing).ceil() as i32 + 1;
    let mut sum = 0.0f64;
    for k in -n..=n {
        for j in -n..=n {
            for i in -n..=n {
                let xi = Vector::new(i as f32, j as f32, k as f32) * spacing;
                let r = (xi - offset).length();
                sum += kernel.w(r) as f64;
            }
        }
    }
    sum * (spacing as f64).powi(3)
}

#[test]
fn kernel_partition_of_unity() {
    // Analytic value: a normalised kernel sampled on a lattice of volume h^3 per point sums to 1
    // (the discrete form of `integral W dV = 1`); the tolerance is 1 %.
    for &h in &[0.02f32, 0.05715 / 20.0, 1.0] {
        let kernel = CubicSpline::new(h);
        let offsets = [
            Vector::ZERO,
            Vector::new(0.5, 0.0, 0.0),
            Vector::new(0.5, 0.5, 0.5),
            Vector::new(0.25, 0.1, 0.7),
            Vector::new(0.33, 0.66, 0.9),
        ];
        for o in offsets {
            let sum = lattice_sum(&kernel, h, o * h);
            println!("h = {h}: offset {o:?} h: sum h^3 W = {sum:.5}");
            assert!(
                (sum - 1.0).abs() <= 0.01,
                "partition of unity (analytic value 1): sum h^3 W at offset {o:?} h \
                 with h = {h} is {sum:.5}, off by more than 1 %"
            );
        }
    }
}

#[test]
fn kernel_gradient_antisymmetric() {
    // Analytic property: W depends only on |d|, so grad W(d) = -grad W(-d); grad W(0) = 0 by
    // symmetry, and grad W = 0 for |d| >= 2h (compact support).
    let h = 0.02f32;
    let kernel = CubicSpline::new(h);
    let mut rng = Rng::new(7);
    for _ in 0..10_000 {
        let d = rng.vector(2.5 * h);
        let g = kernel.grad(d);
        let gm = kernel.grad(-d);
        assert!(g.is_finite(), "grad({d:?}) = {g:?} is not finite");
        assert_eq!(
            g, -gm,
            "grad W(d) must equal -grad W(-d) exactly: d = {d:?}, grad(d) = {g:?}, grad(-d) = {gm:?}"
        );
        // the gradient points towards the centre (W decreases outwards)
        assert!(
            g.dot(d) <= 0.0,
            "grad W(d) must point against d: d = {d:?}, grad = {g:?}"
        );
    }
    assert_eq!(
        kernel.grad(Vector::ZERO),
        Vector::ZERO,
        "grad W(0) must be 0"
    );
    for _ in 0..1000 {
        let dir = rng.vector(1.0).normalize_or(Vector::X);
        let r = rng.range(2.0 * h, 10.0 * h);
        let g = kernel.grad(dir * r);
        assert_eq!(
            g,
            Vector::ZERO,
            "grad W must vanish beyond the support: r = {r}, grad = {g:?}"
        );
    }
    let g = kernel.grad(Vector::new(2.0 * h, 0.0, 0.0));
    assert_eq!(g, Vector::ZERO, "grad W must vanish at r = 2h, got {g:?}");
}

#[test]
fn kernel_compact_support() {
    // Analytic property: W > 0 for r < 2h, W = 0 for r >= 2h, W continuous at r = h and r = 2h,
    // and W decreasing in r.
    let h = 0.02f32;
    let kernel = CubicSpline::new(h);
    assert_eq!(kernel.support(), 2.0 * h, "support radius must be 2h");
    let steps = 4000;
    let mut prev = kernel.w(0.0);
    assert!(prev > 0.0, "W(0) must be positive, got {prev}");
    let w0_expected = 1.0 / (std::f32::consts::PI * h * h * h);
    assert!(
        (prev - w0_expected).abs() <= 1e-5 * w0_expected,
        "W(0) must be 1/(pi h^3) = {w0_expected}, got {prev}"
    );
    for s in 1..steps {
        let r = 2.0 * h * s as f32 / steps as f32;
        let w = kernel.w(r);
        assert!(
            w > 0.0,
            "W({r}) must be positive inside the support, got {w}"
        );
        assert!(
            w <= prev,
            "W must decrease with r: W({r}) = {w} > previous {prev}"
        );
        prev = w;
    }
    for r in [
        2.0 * h,
        2.0 * h * (1.0 + 1e-6),
        2.5 * h,
        3.0 * h,
        100.0 * h,
        f32::MAX,
    ] {
        let w = kernel.w(r);
        assert_eq!(
            w,
            0.0,
            "W({r}) must be 0 at or beyond the support 2h = {}",
            2.0 * h
        );
    }
    // continuity across q = 1 and at the edge q -> 2
    let eps = 1e-4 * h;
    let jump = (kernel.w(h - eps) - kernel.w(h + eps)).abs();
    assert!(jump <= 1e-3 * w0_expected, "W jumps at r = h by {jump}");
    let edge = kernel.w(2.0 * h - eps);
    assert!(
        edge <= 1e-6 * w0_expected,
        "W must go to 0 continuously at 2h, W(2h-eps) = {edge}"
    );
}
