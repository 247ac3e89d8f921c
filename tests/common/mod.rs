//! Helpers shared by the integration tests (each test binary includes this module).

#![allow(dead_code)]

use sleepy_sph::math::Vector;
use std::sync::Arc;

/// A small deterministic random number generator (SplitMix64), so that the tests need no
/// extra dependency and every run sees the same numbers.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    /// Each component uniform in `[-a, a)`.
    pub fn vector(&mut self, a: f32) -> Vector {
        Vector::new(self.range(-a, a), self.range(-a, a), self.range(-a, a))
    }
}

/// The extreme `f32` values the property tests draw from (`tests/prop_params.rs`,
/// `tests/prop_open_boundary.rs`).
pub const F32_EXTREMES: [f32; 16] = [
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    0.0,
    -0.0,
    f32::MIN_POSITIVE,
    1e-40,
    -1e-40,
    f32::MAX,
    -f32::MAX,
    1e30,
    -1e30,
    -1.0,
    1e-30,
    f32::EPSILON,
    1.0,
];

/// A rayon pool with `n` threads.
pub fn pool(n: usize) -> Arc<rayon::ThreadPool> {
    Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("thread pool"),
    )
}

/// Reads a two-column CSV from `tests/data/` (comment lines start with `#`, then a header
/// line), as `tests/martin_moyce.rs` does.
pub fn read_table(name: &str) -> Vec<(f32, f32)> {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .skip(1)
        .map(|l| {
            let mut it = l
                .split(',')
                .map(|v| v.trim().parse::<f32>().expect("number"));
            (it.next().expect("column 1"), it.next().expect("column 2"))
        })
        .collect()
}

/// Surge front of a dam break along +x, the measure of `tests/martin_moyce.rs`: the largest x
/// reached by the connected body of fluid within two spacings of the floor (y = 0). Near-floor
/// particles are sorted by x and walked from the back wall; the walk stops at the first gap
/// wider than two spacings (spray ahead of it is ignored). The front is half a spacing beyond
/// the last particle centre.
pub fn surge_front(world: &sleepy_sph::FluidWorld, spacing: f32) -> f32 {
    let mut xs: Vec<f32> = world
        .particles()
        .filter(|p| p.position.y < 2.0 * spacing)
        .map(|p| p.position.x)
        .collect();
    xs.sort_by(f32::total_cmp);
    let mut last = match xs.first() {
        Some(&x) => x,
        None => return 0.0,
    };
    for &x in &xs[1..] {
        if x - last > 2.0 * spacing {
            break;
        }
        last = x;
    }
    last + 0.5 * spacing
}

pub mod martin_moyce;
pub mod tensile;

/// Rapier helpers of the coupling tests.
pub mod rapier {
    use rapier3d::geometry::{ColliderHandle, ColliderSet};
    use rapier3d::pipeline::PhysicsWorld;
    use rapier3d::prelude::{ColliderBuilder, RigidBodyBuilder};
    use sleepy_sph::math::Vector;

    /// Adds an open-top tank of fixed cuboid colliders (floor and four walls, `thickness`
    /// thick) whose inner faces are `inner_min..inner_max`. The walls overlap at the corners, so
    /// the tank has no gaps. Returns the colliders.
    pub fn cuboid_tank(
        world: &mut PhysicsWorld,
        inner_min: Vector,
        inner_max: Vector,
        thickness: f32,
    ) -> Vec<ColliderHandle> {
        let boxes = sleepy_sph::boundary::box_tank_walls(inner_min, inner_max, thickness, false);
        boxes.iter().map(|&(a, b)| fixed_box(world, a, b)).collect()
    }

    /// Adds a fixed cuboid collider filling the world box `min..max`.
    pub fn fixed_box(world: &mut PhysicsWorld, min: Vector, max: Vector) -> ColliderHandle {
        let half = 0.5 * (max - min);
        let (_, c) = world.insert(
            RigidBodyBuilder::fixed().translation(0.5 * (min + max)),
            ColliderBuilder::cuboid(half.x, half.y, half.z),
        );
        c
    }

    /// Settles a coupled pool: frames of 1/60 s for 0.5 s with the fluid's velocities damped by
    /// 0.9 each frame, then undamped until every particle sleeps (at most 5 s of fluid time).
    pub fn settle_to_sleep(
        fluid: &mut sleepy_sph::FluidWorld,
        physics: &mut PhysicsWorld,
        coupling: &mut sleepy_sph::coupling::RapierCoupling,
    ) {
        while fluid.time() < 0.5
            || (fluid.state_counts().asleep < fluid.num_particles() && fluid.time() < 5.0)
        {
            coupling.step(fluid, physics, 1.0 / 60.0, &(), &()).unwrap();
            if fluid.time() < 0.5 {
                let v: Vec<_> = fluid.particles().map(|p| (p.id, p.velocity)).collect();
                for (id, v) in v {
                    fluid.set_velocity(id, v * 0.9).unwrap();
                }
            }
        }
    }

    /// The first collider that contains `p` (parry's exact point query on the collider's shape
    /// at its pose), if any.
    pub fn inside_any(colliders: &ColliderSet, p: Vector) -> Option<ColliderHandle> {
        colliders
            .iter()
            .find(|(_, c)| c.shape().contains_point(c.position(), p))
            .map(|(h, _)| h)
    }
}

/// The still-water level measured by the mass above a reference height: `y_ref` plus the rest
/// volume (particles times `spacing^3`) of the fluid above `y_ref`, outside the square
/// footprint of half-size `half` around `centre`, over that region's area (the tank's floor
/// area `area` minus the footprint). Hydrostatics puts a floating body's bottom at the depth
/// where the mass above (per area) matches it, so this is the level its draft is measured
/// from; the fluid's compression below `y_ref` does not enter.
pub fn level_by_mass(
    fluid: &sleepy_sph::FluidWorld,
    spacing: f32,
    y_ref: f32,
    centre: Vector,
    half: f32,
    area: f64,
) -> f64 {
    let n = fluid
        .particles()
        .filter(|p| {
            let d = p.position - centre;
            p.position.y > y_ref && (d.x.abs() >= half || d.z.abs() >= half)
        })
        .count();
    y_ref as f64 + n as f64 * (spacing as f64).powi(3) / (area - 4.0 * (half as f64).powi(2))
}
