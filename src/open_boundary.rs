//! Open boundaries: an inflow that feeds fluid in at a prescribed velocity through a rectangular
//! opening, and an outflow that lets it leave through one, so that a channel runs without walls
//! at its ends (docs/stability.md, "open boundaries").
//!
//! Both are buffer zones of ordinary fluid particles behind (inflow) or beyond (outflow) the
//! opening, at least one kernel support deep, so that the fluid at the opening has its full
//! neighbourhood:
//!
//! - in an **inflow** buffer every particle moves at the prescribed velocity (its acceleration
//!   is discarded); whenever the buffer has advanced one spacing a new layer of particles on the
//!   fluid's square lattice is added at its back, and a particle that crosses the opening becomes
//!   free fluid. The mass rate is exact: `layer particles × particle mass × speed / spacing`,
//!   which is `ρ₀ U A` for an opening of area `A` covered by whole lattice cells.
//! - in an **outflow** buffer every particle moves at the mean velocity of the fluid arriving at
//!   the opening (the Awake particles within a kernel support upstream of it: a zero-gradient
//!   condition; its acceleration is discarded, so the water neither falls nor spreads over the
//!   end of the channel, and the flow can speed up or slow down through it); a particle that
//!   reaches the buffer's far face is removed and counted. Freezing each particle's own velocity
//!   instead lets the outflow only ever slow the flow: in the channel test the water piled up
//!   to 1.3 times its depth at 0.7 times its speed within 3 s.
//!
//! The counts ([`OpenBoundaryCounts`]) and each substep's numbers
//! ([`crate::StepStats::inflow`], [`crate::StepStats::outflow`]) say how much mass went in and
//! out.

use crate::error::{SphError, SphResult};
use crate::math::Vector;
use serde::{Deserialize, Serialize};

/// What an [`OpenBoundary`] does.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum OpenBoundaryKind {
    /// Feeds fluid in at `speed` (m/s) along the boundary's direction.
    Inflow {
        /// Speed of the fluid through the opening, m/s (positive).
        speed: f32,
    },
    /// Lets fluid out along the boundary's direction.
    Outflow,
}

/// A rectangular opening through which fluid enters or leaves a [`crate::FluidWorld`]; build one
/// with [`OpenBoundaryBuilder`] and add it with [`crate::FluidWorld::add_open_boundary`].
///
/// The opening is centred at `center`, normal to `direction` (the direction the fluid flows
/// through it: into the fluid for an inflow, out of it for an outflow), `2 half_height` tall
/// along `up` and `2 half_width` wide along `direction × up`. An inflow's buffer lies behind the
/// opening (against `direction`), an outflow's beyond it; both `depth` deep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OpenBoundary {
    /// Inflow or outflow.
    pub kind: OpenBoundaryKind,
    /// Centre of the opening, in the fluid's coordinates, m.
    pub center: Vector,
    /// Unit direction of the flow through the opening.
    pub direction: Vector,
    /// Unit vector of the opening's height, normal to `direction`.
    pub up: Vector,
    /// Half the opening's width (along `direction × up`), m.
    pub half_width: f32,
    /// Half the opening's height (along `up`), m.
    pub half_height: f32,
    /// Depth of the buffer zone, m; `None`: twice the kernel support, so that the buffer
    /// particles the fluid at the opening sees have whole neighbourhoods themselves. At least
    /// the kernel support ([`crate::kernel::CubicSpline::support`]).
    pub depth: Option<f32>,
}

/// Builder of an [`OpenBoundary`], in the style of Rapier's builders.
///
/// ```
/// use sleepy_sph::prelude::*;
///
/// let mut world = FluidWorld::builder().spacing(0.02).build()?;
/// // water enters at x = 0 at 0.5 m/s, 0.1 m deep and 0.2 m wide, and leaves at x = 1
/// let inflow = world.add_open_boundary(
///     OpenBoundaryBuilder::inflow(Vector::new(0.0, 0.05, 0.0), Vector::new(0.5, 0.0, 0.0))
///         .half_extents(0.1, 0.05)
///         .build(),
/// )?;
/// let outflow = world.add_open_boundary(
///     OpenBoundaryBuilder::outflow(Vector::new(1.0, 0.05, 0.0), Vector::X)
///         .half_extents(0.1, 0.1)
///         .build(),
/// )?;
/// assert!(world.num_particles() > 0); // the inflow's buffer is filled at once
/// # let _ = (inflow, outflow);
/// # Ok::<(), sleepy_sph::SphError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenBoundaryBuilder {
    boundary: OpenBoundary,
}

impl OpenBoundaryBuilder {
    /// An inflow at `center` feeding fluid in at `velocity` (its direction is the opening's
    /// normal). Defaults: an opening of 0.1 × 0.1 m, `up` the +y axis (+x for a flow along y),
    /// the buffer twice the kernel support deep.
    pub fn inflow(center: Vector, velocity: Vector) -> Self {
        let speed = velocity.length();
        let direction = if speed > 0.0 {
            velocity / speed
        } else {
            velocity
        };
        Self::new(OpenBoundaryKind::Inflow { speed }, center, direction)
    }

    /// An outflow at `center` through which fluid leaves along `direction`.
    pub fn outflow(center: Vector, direction: Vector) -> Self {
        let d = direction.normalize_or_zero();
        Self::new(OpenBoundaryKind::Outflow, center, d)
    }

    fn new(kind: OpenBoundaryKind, center: Vector, direction: Vector) -> Self {
        let up = default_up(direction);
        Self {
            boundary: OpenBoundary {
                kind,
                center,
                direction,
                up,
                half_width: 0.05,
                half_height: 0.05,
                depth: None,
            },
        }
    }

    /// Half the width and half the height of the opening, m.
    pub fn half_extents(mut self, half_width: f32, half_height: f32) -> Self {
        self.boundary.half_width = half_width;
        self.boundary.half_height = half_height;
        self
    }

    /// The direction of the opening's height; its part normal to the flow is used.
    pub fn up(mut self, up: Vector) -> Self {
        let d = self.boundary.direction;
        self.boundary.up = (up - d * up.dot(d)).normalize_or_zero();
        self
    }

    /// Depth of the buffer zone, m (at least the kernel support).
    pub fn depth(mut self, depth: f32) -> Self {
        self.boundary.depth = Some(depth);
        self
    }

    /// The boundary (validated when it is added to a world).
    pub fn build(self) -> OpenBoundary {
        self.boundary
    }
}

/// +y, or +x for a flow along y, made normal to `direction`.
fn default_up(direction: Vector) -> Vector {
    let hint = if direction.y.abs() > 0.9 {
        Vector::X
    } else {
        Vector::Y
    };
    (hint - direction * hint.dot(direction)).normalize_or_zero()
}

/// How much fluid an open boundary has let through since it was added.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct OpenBoundaryCounts {
    /// Particles the inflow added (its initial buffer included); 0 for an outflow.
    pub added: u64,
    /// Particles the outflow removed; 0 for an inflow.
    pub removed: u64,
}

impl OpenBoundary {
    /// Checks the fields; `spacing` and `support` are the world's. Errors name the field as
    /// `prefix.field`.
    pub(crate) fn validate(&self, prefix: &str, spacing: f32, support: f32) -> SphResult<()> {
        let field = |f: &str| format!("{prefix}.{f}");
        if !self.center.is_finite() {
            return Err(SphError::invalid(
                field("center"),
                format!("must be finite, got {:?}", self.center),
            ));
        }
        if let OpenBoundaryKind::Inflow { speed } = self.kind
            && !(speed.is_finite() && speed > 0.0)
        {
            return Err(SphError::invalid(
                field("velocity"),
                format!("must be finite and non-zero, got a speed of {speed}"),
            ));
        }
        if !(self.direction.is_finite() && (self.direction.length() - 1.0).abs() < 1e-3) {
            return Err(SphError::invalid(
                field("direction"),
                format!("must be a finite non-zero vector, got {:?}", self.direction),
            ));
        }
        if !(self.up.is_finite()
            && (self.up.length() - 1.0).abs() < 1e-3
            && self.up.dot(self.direction).abs() < 1e-3)
        {
            return Err(SphError::invalid(
                field("up"),
                format!(
                    "must be a unit vector normal to the direction {:?}, got {:?} (not parallel \
                     to the flow)",
                    self.direction, self.up
                ),
            ));
        }
        for (name, v) in [
            ("half_width", self.half_width),
            ("half_height", self.half_height),
        ] {
            if !(v.is_finite() && v >= 0.5 * spacing) {
                return Err(SphError::invalid(
                    field(name),
                    format!("must be finite and at least half a spacing ({spacing} m), got {v}"),
                ));
            }
        }
        if let OpenBoundaryKind::Inflow { .. } = self.kind {
            // the inflow fills its buffer at once: refuse one that would not fit in the ids
            let limit = u32::MAX as f64;
            let count = |half: f32| lattice_count(half, spacing);
            let per_layer = count(self.half_height) * count(self.half_width);
            if per_layer > limit {
                return Err(SphError::invalid(
                    field("half_width"),
                    format!(
                        "the opening ({} x {} m) holds {per_layer:.3e} particles per layer at \
                         spacing {spacing} m, more than 2^32",
                        2.0 * self.half_width,
                        2.0 * self.half_height
                    ),
                ));
            }
            let d = self.depth.unwrap_or(2.0 * support);
            if d.is_finite() && per_layer * (d as f64 / spacing as f64).ceil() > limit {
                return Err(SphError::invalid(
                    field("depth"),
                    format!(
                        "a buffer {d} m deep holds more than 2^32 particles at spacing {spacing} m"
                    ),
                ));
            }
        }
        if let Some(d) = self.depth
            && !(d.is_finite() && d >= support)
        {
            return Err(SphError::invalid(
                field("depth"),
                format!(
                    "must be finite and at least the kernel support ({support} m), so that the \
                     fluid at the opening has its whole neighbourhood; got {d}"
                ),
            ));
        }
        Ok(())
    }

    /// The buffer's depth in whole spacings.
    pub(crate) fn layers(&self, spacing: f32, support: f32) -> usize {
        let d = self.depth.unwrap_or(2.0 * support);
        ((d / spacing) - 1e-4).ceil().max(1.0) as usize
    }

    /// The opening's third axis, `direction × up`.
    pub(crate) fn side(&self) -> Vector {
        self.direction.cross(self.up)
    }

    /// `p` in the opening's frame: (along the flow, along `up`, along the side).
    #[inline]
    pub(crate) fn local(&self, p: Vector) -> Vector {
        let r = p - self.center;
        Vector::new(r.dot(self.direction), r.dot(self.up), r.dot(self.side()))
    }

    /// Whether a point of the opening's frame lies within the opening's rectangle.
    #[inline]
    pub(crate) fn in_rectangle(&self, l: Vector) -> bool {
        l.y.abs() <= self.half_height && l.z.abs() <= self.half_width
    }

    /// One layer's offsets (`up`, side) on the square lattice of `spacing` covering the
    /// rectangle with whole cells, centred.
    pub(crate) fn layer_offsets(&self, spacing: f32) -> Vec<(f32, f32)> {
        let count = |half: f32| lattice_count(half, spacing) as usize;
        let (ny, nz) = (count(self.half_height), count(self.half_width));
        let mut out = Vec::with_capacity(ny * nz);
        for j in 0..ny {
            for k in 0..nz {
                out.push((
                    (j as f32 + 0.5 - ny as f32 / 2.0) * spacing,
                    (k as f32 + 0.5 - nz as f32 / 2.0) * spacing,
                ));
            }
        }
        out
    }
}

/// Lattice points across an opening of half extent `half`: whole cells of `spacing`, at least
/// one (in f64, so that an opening too large for the ids is counted, not overflowed).
fn lattice_count(half: f32, spacing: f32) -> f64 {
    ((2.0 * half as f64 / spacing as f64) + 1e-3)
        .floor()
        .max(1.0)
}
