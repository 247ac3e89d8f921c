//! Probes: water height, pressure and velocity at a point, measured from the particles the way
//! SPH wave gauges and pressure sensors are (the same functions the command-line runner writes
//! into `probes.csv`).
//!
//! All three interpolate with the world's kernel `W` (cubic spline, support `2 h`, `h` = the
//! particle spacing) and the particle volumes `V_j = m / max(rho_j, rho_0)`: the mass over the
//! density, where a density below the rest density (the kernel deficiency of particles at a free
//! surface, which are not really less dense) counts as the rest density, so that surface
//! particles keep the volume `s^3` of their lattice cell.
//!
//! * [`water_height`]: going up from the floor, the height at which the volume fraction
//!   `phi(x) = sum_j V_j W(x - x_j)` first falls below [`VOLUME_FRACTION_THRESHOLD`] (one half).
//!   Drops and spray above the water are separated from it by a dry gap where `phi < 1/2`, so
//!   they do not count; only water connected to the floor does.
//! * [`pressure_at`], [`velocity_at`]: Shepard-normalised kernel averages
//!   `sum_j f_j V_j W_j / sum_j V_j W_j` over the fluid within the support; `None` where no
//!   fluid particle is that close (a dry point).
//!
//! Pressures are the solver's gauge pressures (zero at the rest density), in Pa.
//!
//! Cost: one pass over the particles per call (the world has no public spatial query; a
//! [`ProbeSampler`] measures any number of probes in that one pass), then, for a height probe,
//! a sort of the `M` particles in the probe's column (`M` about `4 pi (H / s)` for water `H`
//! deep) and a sweep of about `4 H / s` samples, each summing the about 50 particles within the
//! support of the sample point. For several probes per sample use a [`ProbeSampler`], which
//! also keeps its buffers between calls (no allocation once warm).

use crate::FluidWorld;
use crate::kernel::CubicSpline;
use crate::math::Vector;

/// The volume fraction below which a point counts as dry ([`water_height`]).
pub const VOLUME_FRACTION_THRESHOLD: f32 = 0.5;

/// Vertical step of the height sweep, in particle spacings.
pub const HEIGHT_STEP: f32 = 0.25;

/// What a probe measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Probe {
    /// Water height (along +y) over the column at `(x, z)`, above a flat floor at `y = floor`
    /// ([`water_height`]).
    Height {
        /// x of the column, m.
        x: f32,
        /// z of the column, m.
        z: f32,
        /// y of the floor under the column, m.
        floor: f32,
    },
    /// Gauge pressure at a point ([`pressure_at`]).
    Pressure {
        /// The point, m.
        point: Vector,
    },
    /// Fluid velocity at a point ([`velocity_at`]).
    Velocity {
        /// The point, m.
        point: Vector,
    },
}

/// A probe's reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ProbeValue {
    /// Water height above the floor, m (0 for a dry column).
    Height(f32),
    /// Gauge pressure, Pa (`None`: no fluid within the kernel support of the point).
    Pressure(Option<f32>),
    /// Velocity, m/s (`None`: no fluid within the kernel support of the point).
    Velocity(Option<Vector>),
}

/// A particle of a height probe's column: height, squared horizontal distance to the column's
/// axis, volume.
#[derive(Debug, Clone, Copy)]
struct ColumnParticle {
    y: f32,
    r2: f32,
    v: f32,
}

/// Sums of a point probe: `sum V W`, `sum p V W`, `sum v V W`.
#[derive(Debug, Clone, Copy, Default)]
struct PointSums {
    w: f64,
    p: f64,
    v: [f64; 3],
}

/// Measures a fixed set of probes, all in one pass over the particles per [`ProbeSampler::sample`],
/// reusing its buffers between calls.
#[derive(Debug, Clone)]
pub struct ProbeSampler {
    probes: Vec<Probe>,
    columns: Vec<Vec<ColumnParticle>>,
    sums: Vec<PointSums>,
}

impl ProbeSampler {
    /// A sampler of `probes`.
    pub fn new(probes: Vec<Probe>) -> Self {
        let n = probes.len();
        Self {
            probes,
            columns: vec![Vec::new(); n],
            sums: vec![PointSums::default(); n],
        }
    }

    /// The probes, in the order of the readings.
    pub fn probes(&self) -> &[Probe] {
        &self.probes
    }

    /// Reads every probe on the world's current state into `out` (cleared first), in the order
    /// of [`ProbeSampler::probes`]. One pass over the particles for all probes, then the
    /// column sweeps (see the module documentation for the cost).
    pub fn sample(&mut self, world: &FluidWorld, out: &mut Vec<ProbeValue>) {
        let k = *world.kernel();
        let r = k.support();
        let r2 = r * r;
        let mass = world.particle_mass();
        let rho0 = world.fluid_params().rest_density;
        for c in &mut self.columns {
            c.clear();
        }
        for s in &mut self.sums {
            *s = PointSums::default();
        }
        for p in world.particles() {
            let x = p.position;
            let vol = mass / p.density.max(rho0);
            for (i, probe) in self.probes.iter().enumerate() {
                match *probe {
                    Probe::Height {
                        x: cx,
                        z: cz,
                        floor,
                    } => {
                        let (dx, dz) = (x.x - cx, x.z - cz);
                        let d2 = dx * dx + dz * dz;
                        // a particle below the floor (a leak) is not water above it
                        if d2 < r2 && x.y >= floor {
                            self.columns[i].push(ColumnParticle {
                                y: x.y,
                                r2: d2,
                                v: vol,
                            });
                        }
                    }
                    Probe::Pressure { point } | Probe::Velocity { point } => {
                        let d2 = (x - point).length_squared();
                        if d2 < r2 {
                            let w = (vol * k.w(d2.sqrt())) as f64;
                            let s = &mut self.sums[i];
                            s.w += w;
                            s.p += w * p.pressure as f64;
                            s.v[0] += w * p.velocity.x as f64;
                            s.v[1] += w * p.velocity.y as f64;
                            s.v[2] += w * p.velocity.z as f64;
                        }
                    }
                }
            }
        }
        out.clear();
        let spacing = world.fluid_params().spacing;
        for (i, probe) in self.probes.iter().enumerate() {
            let s = self.sums[i];
            out.push(match *probe {
                Probe::Height { floor, .. } => ProbeValue::Height(column_height(
                    &mut self.columns[i],
                    &k,
                    floor,
                    HEIGHT_STEP * spacing,
                )),
                Probe::Pressure { .. } => {
                    ProbeValue::Pressure((s.w > 0.0).then(|| (s.p / s.w) as f32))
                }
                Probe::Velocity { .. } => ProbeValue::Velocity((s.w > 0.0).then(|| {
                    Vector::new(
                        (s.v[0] / s.w) as f32,
                        (s.v[1] / s.w) as f32,
                        (s.v[2] / s.w) as f32,
                    )
                })),
            });
        }
    }
}

/// The volume fraction `phi(y)` on a column's axis at height `y`, from its particles sorted by
/// `y`, summing those in `lo..` with `|y_j - y| < support` (`lo` advances with the sweep).
fn column_fraction(col: &[ColumnParticle], lo: &mut usize, k: &CubicSpline, y: f32) -> f32 {
    let r = k.support();
    while *lo < col.len() && col[*lo].y <= y - r {
        *lo += 1;
    }
    let mut phi = 0.0f32;
    for c in &col[*lo..] {
        let dy = c.y - y;
        if dy >= r {
            break;
        }
        let d2 = c.r2 + dy * dy;
        if d2 < r * r {
            phi += c.v * k.w(d2.sqrt());
        }
    }
    phi
}

/// Height above `floor` where the volume fraction on the column's axis first falls below the
/// threshold, sampled every `step` from the floor up and interpolated linearly between the
/// last wet and the first dry sample. The particles within the support of the floor are
/// mirrored below it (the floor is a wall: without the mirror the fraction at the floor of a
/// deep pool would be one half).
fn column_height(col: &mut Vec<ColumnParticle>, k: &CubicSpline, floor: f32, step: f32) -> f32 {
    if col.is_empty() {
        return 0.0;
    }
    let r = k.support();
    let n = col.len();
    for i in 0..n {
        let c = col[i];
        if c.y - floor < r {
            col.push(ColumnParticle {
                y: 2.0 * floor - c.y,
                ..c
            });
        }
    }
    col.sort_unstable_by(|a, b| a.y.total_cmp(&b.y));
    let top = col[col.len() - 1].y;
    let t = VOLUME_FRACTION_THRESHOLD;
    let mut lo = 0usize;
    let mut prev = column_fraction(col, &mut lo, k, floor);
    if prev < t {
        return 0.0;
    }
    let mut j = 1u32;
    loop {
        let y = floor + j as f32 * step;
        let phi = column_fraction(col, &mut lo, k, y);
        if phi < t || y > top + r {
            // linear interpolation of the crossing between the samples j - 1 and j
            let frac = if prev > phi {
                ((prev - t) / (prev - phi)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            return (j as f32 - 1.0 + frac) * step;
        }
        prev = phi;
        j += 1;
    }
}

/// Water height (along +y, m) over the column at `(x, z)` above a flat floor at `y = floor`:
/// going up from the floor in steps of [`HEIGHT_STEP`] spacings, the height at which the
/// volume fraction `sum_j V_j W(x - x_j)` first falls below [`VOLUME_FRACTION_THRESHOLD`],
/// interpolated linearly between the two samples around the crossing; 0 for a column dry at
/// the floor. Drops and spray above the water do not count (see the module documentation).
/// With the mirror below the floor a single layer of particles on a lattice reads one spacing
/// (its thickness). A column within 2 spacings of a side wall reads low (the kernel reaches
/// into the wall, where there is no fluid and no mirror).
///
/// One pass over the particles; use a [`ProbeSampler`] to read several probes in one pass.
pub fn water_height(world: &FluidWorld, x: f32, z: f32, floor: f32) -> f32 {
    let mut s = ProbeSampler::new(vec![Probe::Height { x, z, floor }]);
    let mut out = Vec::with_capacity(1);
    s.sample(world, &mut out);
    match out[0] {
        ProbeValue::Height(h) => h,
        _ => unreachable!("a height probe reads a height"),
    }
}

/// Gauge pressure (Pa) at `point`: the Shepard average `sum p_j V_j W_j / sum V_j W_j` over the
/// fluid within the kernel support; `None` where no fluid is that close (the point is dry).
///
/// One pass over the particles; use a [`ProbeSampler`] to read several probes in one pass.
pub fn pressure_at(world: &FluidWorld, point: Vector) -> Option<f32> {
    let mut s = ProbeSampler::new(vec![Probe::Pressure { point }]);
    let mut out = Vec::with_capacity(1);
    s.sample(world, &mut out);
    match out[0] {
        ProbeValue::Pressure(p) => p,
        _ => unreachable!("a pressure probe reads a pressure"),
    }
}

/// Fluid velocity (m/s) at `point`: the Shepard average `sum v_j V_j W_j / sum V_j W_j` over the
/// fluid within the kernel support; `None` where no fluid is that close (the point is dry).
///
/// One pass over the particles; use a [`ProbeSampler`] to read several probes in one pass.
pub fn velocity_at(world: &FluidWorld, point: Vector) -> Option<Vector> {
    let mut s = ProbeSampler::new(vec![Probe::Velocity { point }]);
    let mut out = Vec::with_capacity(1);
    s.sample(world, &mut out);
    match out[0] {
        ProbeValue::Velocity(v) => v,
        _ => unreachable!("a velocity probe reads a velocity"),
    }
}
