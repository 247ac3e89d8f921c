//! The Martin & Moyce (1952) dam break (n^2 = 2, a = 2.25 in), shared by
//! `tests/martin_moyce.rs`, `tests/common/tensile.rs` and `examples/martin_moyce_study.rs`.
//! Public API only.
//!
//! Measured data: `tests/data/martin_moyce_1952_n2_2_a2.25in_table2_front.csv` (surge front,
//! their Table 2) and `..._table6_height.csv` (residual column height at the back wall, Table 6),
//! copied unchanged from the project's validation data.

use super::{read_table, surge_front};
use rapier3d::geometry::SharedShape;
use sleepy_sph::boundary::{BoundarySamples, box_tank_samples, box_tank_walls};
use sleepy_sph::math::{Pose, Vector};
use sleepy_sph::{
    BoundaryOptions, FluidParams, FluidWorld, NegativePressure, SpeedOfSound, Viscosity,
};
use std::time::Instant;

/// Column width a, m.
pub const A: f32 = 0.05715;
/// Gravity, m/s².
pub const G: f32 = 9.81;

/// One set-up of the dam break.
#[derive(Debug, Clone, Copy)]
pub struct Setup {
    /// Particles across the column width a.
    pub across: usize,
    /// Particles across the channel (z).
    pub nz: usize,
    /// Channel length in column widths.
    pub length: f32,
    /// Boundary friction of the back, far and side walls (0: free slip; 1: the fluid's own
    /// viscosity).
    pub friction: f32,
    /// Boundary friction of the floor.
    pub floor_friction: f32,
    /// Viscosity of the fluid.
    pub viscosity: Viscosity,
    /// Negative-pressure handling.
    pub negative_pressure: NegativePressure,
}

impl Default for Setup {
    /// The set-up of `tests/martin_moyce.rs`: 20 particles across a, 6 across the channel, a
    /// channel 6 a long (the surge reaches its end at about T = 4.5, beyond Table 2; a channel
    /// 12 a long gives the same residual heights up to tau = 7.4 within 0.001), a
    /// floor with the fluid's own viscosity as friction (the experiment's floor is a no-slip
    /// wall; friction 1 is the library's "drags like fluid", not a fitted value) and free-slip
    /// walls (a 3-D slice of a 2-D experiment: its side walls stand for none), default viscosity
    /// and `Clamp`. docs/validation.md measures each choice.
    fn default() -> Self {
        Self {
            across: 20,
            nz: 6,
            length: 6.0,
            friction: 0.0,
            floor_friction: 1.0,
            viscosity: Viscosity::default(),
            negative_pressure: NegativePressure::Clamp,
        }
    }
}

/// Result of one run: rows `(T, Z_exp, Z_sim)` of Table 2 and `(tau, H_exp, H_sim)` of Table 6.
#[derive(Debug, Clone)]
pub struct Run {
    pub fronts: Vec<(f32, f32, f32)>,
    pub heights: Vec<(f32, f32, f32)>,
    pub particles: usize,
    pub substeps: u32,
    pub wall: f64,
}

impl Run {
    /// RMS of `Z_sim - Z_exp` over all rows of Table 2.
    pub fn front_rms(&self) -> f64 {
        rms(&self.fronts)
    }

    /// RMS of `H_sim - H_exp` over all rows of Table 6.
    pub fn height_rms(&self) -> f64 {
        rms(&self.heights)
    }
}

fn rms(rows: &[(f32, f32, f32)]) -> f64 {
    let sq: f64 = rows.iter().map(|r| ((r.2 - r.1) as f64).powi(2)).sum();
    (sq / rows.len().max(1) as f64).sqrt()
}

/// Residual column height at the back wall: going up from the floor in the slab within one
/// spacing of the back wall, the top of the connected water (the first gap wider than two
/// spacings between particle centres ends it, so that drops above do not count), plus half a
/// spacing.
pub fn column_height(world: &FluidWorld, spacing: f32) -> f32 {
    let mut ys: Vec<f32> = world
        .particles()
        .filter(|p| p.position.x < 1.5 * spacing)
        .map(|p| p.position.y)
        .collect();
    ys.sort_by(f32::total_cmp);
    let Some(&first) = ys.first() else {
        return 0.0;
    };
    if first > 2.0 * spacing {
        return 0.0;
    }
    let mut top = first;
    for &y in &ys[1..] {
        if y - top > 2.0 * spacing {
            break;
        }
        top = y;
    }
    top + 0.5 * spacing
}

/// Runs the dam break through every row of both tables.
pub fn run(setup: Setup) -> Run {
    let t0 = Instant::now();
    let fronts = read_table("martin_moyce_1952_n2_2_a2.25in_table2_front.csv");
    let heights = read_table("martin_moyce_1952_n2_2_a2.25in_table6_height.csv");
    assert_eq!(fronts.len(), 15, "Table 2 rows");
    assert_eq!(heights.len(), 17, "Table 6 rows");
    let s = A / setup.across as f32;
    let width = setup.nz as f32 * s;
    let c = 10.0 * (2.0 * G * 2.0 * A).sqrt();
    let mut world = FluidWorld::builder()
        .fluid(FluidParams {
            spacing: s,
            speed_of_sound: SpeedOfSound::Fixed(c),
            viscosity: setup.viscosity,
            negative_pressure: setup.negative_pressure,
            ..Default::default()
        })
        .gravity(Vector::new(0.0, -G, 0.0))
        .build()
        .expect("valid parameters");
    let tank_max = Vector::new(setup.length * A, 2.5 * A, width);
    if setup.floor_friction == setup.friction {
        world
            .add_box_tank(
                Vector::ZERO,
                tank_max,
                BoundaryOptions {
                    friction: setup.friction,
                    ..Default::default()
                },
            )
            .expect("tank");
    } else {
        // the tank's samples and solid as two objects, the floor (its lowest sample layer) with
        // its own friction
        let points = box_tank_samples(Vector::ZERO, tank_max, s);
        let floor_y = points.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
        let (floor, walls): (Vec<Vector>, Vec<Vector>) =
            points.into_iter().partition(|p| p.y < floor_y + 0.5 * s);
        let boxes = box_tank_walls(Vector::ZERO, tank_max, 2.0 * s, false);
        let solid = |b: &[(Vector, Vector)]| {
            SharedShape::compound(
                b.iter()
                    .map(|&(lo, hi)| {
                        let h = 0.5 * (hi - lo);
                        (
                            Pose::from_translation(0.5 * (lo + hi)),
                            SharedShape::cuboid(h.x, h.y, h.z),
                        )
                    })
                    .collect(),
            )
        };
        for (pts, friction, parts) in [
            (floor, setup.floor_friction, &boxes[..1]),
            (walls, setup.friction, &boxes[1..]),
        ] {
            let h = world
                .add_boundary(
                    BoundarySamples::from_points(pts, s),
                    Pose::IDENTITY,
                    BoundaryOptions {
                        friction,
                        ..Default::default()
                    },
                )
                .expect("tank part");
            world
                .set_boundary_solid(h, Some(solid(parts)))
                .expect("tank solid");
        }
    }
    world
        .add_block(Vector::ZERO, Vector::new(A, 2.0 * A, width))
        .expect("column");
    // sample times: T = t sqrt(2 g / a) (front), tau = t sqrt(g / a) (height)
    let t_front = (2.0 * G / A).sqrt();
    let t_height = (G / A).sqrt();
    let mut samples: Vec<(f32, bool, usize)> = Vec::new();
    samples.extend(
        fronts
            .iter()
            .enumerate()
            .map(|(k, r)| (r.0 / t_front, true, k)),
    );
    samples.extend(
        heights
            .iter()
            .enumerate()
            .map(|(k, r)| (r.0 / t_height, false, k)),
    );
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Run {
        fronts: Vec::new(),
        heights: Vec::new(),
        particles: world.num_particles(),
        substeps: 0,
        wall: 0.0,
    };
    for (t, is_front, k) in samples {
        // frames end at the sample times, at most 0.01 s long
        while t as f64 - world.time() > 1e-7 {
            let dt = (t as f64 - world.time()).min(0.01);
            let r = world.step_frame(dt as f32).expect("dam break step");
            assert!(!r.reached_substep_cap, "frame hit the substep cap");
            out.substeps += r.substeps;
        }
        if is_front {
            let (tt, z) = fronts[k];
            out.fronts.push((tt, z, surge_front(&world, s) / A));
        } else {
            let (tau, h) = heights[k];
            out.heights
                .push((tau, h, column_height(&world, s) / (2.0 * A)));
        }
    }
    out.fronts.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.heights.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.wall = t0.elapsed().as_secs_f64();
    out
}
