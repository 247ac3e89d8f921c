//! No leaks through coupled Rapier colliders: a thin wall hit by a dam break, and a ball that
//! enters the water fast.
//!
//! Both compare with the exact expectation "no fluid particle inside any collider" (zero
//! particles), tested with parry's exact point query (`Shape::contains_point` at the collider's
//! pose), plus a count of particles that got through (also zero). The tanks are coupled fixed
//! Rapier cuboids too, so "any collider" includes their walls.
//!
//! Without the solid behind the samples (`FluidWorld::set_boundary_solid`, given to every
//! coupled collider) both tests fail: splash sheets with no pressure run up to 0.13 spacing into
//! the tank walls. With a solid-pass reach of 0.8 spacing one splash particle was missed 0.008
//! spacing inside a side wall, 0.85 spacing from the nearest sample (a point of a lattice face is
//! up to 0.93 spacing from one); the reach is now 1.0 spacing.

mod common;

use common::rapier::{cuboid_tank, fixed_box, inside_any};
use rapier3d::pipeline::PhysicsWorld;
use rapier3d::prelude::{ColliderBuilder, RigidBodyBuilder};
use sleepy_sph::coupling::{CouplingMode, RapierCoupling};
use sleepy_sph::prelude::*;
use std::collections::BTreeMap;
use std::time::Instant;

/// Particles inside colliders, per collider (by the collider's index in its set): the most at
/// one check, and the deepest one seen.
#[derive(Debug, Clone, Default)]
struct Intrusions {
    /// Collider index -> (most particles inside at one check, deepest intrusion).
    per_collider: BTreeMap<u32, (usize, Deepest)>,
    /// The first check that found a particle inside, and where.
    first: Option<(usize, Vector)>,
}

/// The deepest particle inside a collider: depth below its surface in spacings, density / rho0,
/// speed in m/s, position.
#[derive(Debug, Clone, Copy, Default)]
#[allow(dead_code)] // read through Debug
struct Deepest(f32, f32, f32, Vector);

impl Intrusions {
    /// Checks every particle against every collider (check number `check`).
    fn check(&mut self, check: usize, fluid: &FluidWorld, physics: &PhysicsWorld) {
        let s = fluid.fluid_params().spacing;
        let rho0 = fluid.fluid_params().rest_density;
        let mut now: BTreeMap<u32, usize> = BTreeMap::new();
        for p in fluid.particles() {
            let Some(h) = inside_any(&physics.colliders, p.position) else {
                continue;
            };
            self.first.get_or_insert((check, p.position));
            let c = &physics.colliders[h];
            let proj = c.shape().project_point(c.position(), p.position, false);
            let depth = (proj.point - p.position).length() / s;
            let k = h.into_raw_parts().0;
            *now.entry(k).or_default() += 1;
            let e = self.per_collider.entry(k).or_default();
            if depth > e.1.0 {
                e.1 = Deepest(depth, p.density / rho0, p.velocity.length(), p.position);
            }
        }
        for (k, n) in now {
            let e = self.per_collider.entry(k).or_default();
            e.0 = e.0.max(n);
        }
    }

    /// Most particles found inside collider `k` at one check.
    fn most_in(&self, k: u32) -> usize {
        self.per_collider.get(&k).map_or(0, |e| e.0)
    }

    /// Most particles found inside any one collider at one check.
    fn most(&self) -> usize {
        self.per_collider.values().map(|e| e.0).max().unwrap_or(0)
    }
}

/// A dam break in a narrow tank (quasi-2-D: 5 particles across in z) against a wall one spacing
/// thick that spans the tank's width and rises well above anything the water reaches. Tank and
/// wall are fixed Rapier cuboids, coupled. Checked at every frame (1/100 s) over 1 s: no
/// particle inside any collider, and no particle beyond the wall's far face (the wall is sealed
/// against the tank, so any particle there came through it).
#[test]
fn leak_thin_wall() {
    let o = thin_wall(1.0);
    // the solid pass is a safety net, not the wall: it put back 8 particles (AVX2 path) and 5
    // (scalar path) in this run; twice the larger is the bound
    assert!(
        o.corrections <= 16,
        "the solid pass put back {} particles (measured 5-8): the samples stop less",
        o.corrections
    );
}

/// The same dam break against walls half and a tenth of a spacing thick (issue 16, thin walls):
/// the same checks as `leak_thin_wall` (no particle beyond the wall, none inside a collider,
/// none left inside a solid) and the same bound on the solid pass's count.
#[test]
fn extreme_thin_wall_half_spacing() {
    for thickness in [0.5, 0.1] {
        let o = thin_wall(thickness);
        // measured 8 at both thicknesses (AVX2; 5 scalar), as at one spacing: a cuboid this thin is
        // sampled as one layer in its mid-plane whatever its thickness; the bound is that of
        // `leak_thin_wall`
        assert!(
            o.corrections <= 16,
            "{thickness} spacing: the solid pass put back {} particles",
            o.corrections
        );
    }
}

/// What a thin-wall run measured.
struct ThinWall {
    corrections: u64,
}

/// The dam break of `leak_thin_wall` against a wall `thickness` spacings thick; asserts the
/// leak checks and returns the solid pass's count.
fn thin_wall(thickness: f32) -> ThinWall {
    let s = 0.02;
    let depth = 5.0 * s;
    let (tank_lo, tank_hi) = (Vector::ZERO, Vector::new(0.8, 1.0, depth));
    // column 12 x 18 x 5 particles; highest speed about sqrt(2 g H) = 2.7 m/s, so c_s = 30
    // is over ten times it
    let column = Vector::new(0.24, 0.36, depth);
    let wall_x = 0.5;
    let mut fluid = FluidWorld::builder()
        .spacing(s)
        .speed_of_sound(SpeedOfSound::Fixed(30.0))
        .thread_pool(common::pool(2))
        .build()
        .unwrap();
    fluid.add_block(Vector::ZERO, column).unwrap();
    let mut physics = PhysicsWorld::default();
    cuboid_tank(&mut physics, tank_lo, tank_hi, 0.1);
    // one spacing thick, its ends buried in the z walls and its foot in the floor
    let half = 0.5 * thickness * s;
    let wall = fixed_box(
        &mut physics,
        Vector::new(wall_x - half, -0.05, -0.05),
        Vector::new(wall_x + half, tank_hi.y, depth + 0.05),
    );
    let mut coupling = RapierCoupling::new(CouplingMode::PerFrame);
    let frame = 0.01;
    let started = Instant::now();
    let mut intrusions = Intrusions::default();
    let mut worst_through = 0;
    let mut max_x = f32::NEG_INFINITY;
    let mut substeps = 0;
    let (mut corrections, mut unresolved) = (0u64, 0u64);
    for f in 0..100 {
        let r = coupling
            .step(&mut fluid, &mut physics, frame, &(), &())
            .unwrap();
        assert!(!r.fluid.reached_substep_cap);
        substeps += r.fluid.substeps;
        corrections += r.fluid.solid_corrections;
        unresolved += r.fluid.solid_unresolved;
        intrusions.check(f, &fluid, &physics);
        let through = fluid
            .particles()
            .filter(|p| p.position.x > wall_x + half)
            .count();
        worst_through = worst_through.max(through);
        max_x = fluid
            .particles()
            .map(|p| p.position.x)
            .fold(max_x, f32::max);
    }
    // the water must actually have hit the wall: its front came within a spacing of the face
    println!(
        "thin wall ({thickness} spacing): {} particles, {} boundary samples, {substeps} substeps, solid pass: {corrections} corrections, {unresolved} unresolved, {:.1} s; front reached x = {max_x:.4} (wall face at {:.4}); most beyond the wall {worst_through}; wall is collider {}; inside colliders (collider: (most at one check, deepest (depth/spacing, rho/rho0, speed, position))): {:?}, first (frame, position): {:?}",
        fluid.num_particles(),
        fluid.num_boundary_particles(),
        started.elapsed().as_secs_f64(),
        wall_x - half,
        wall.into_raw_parts().0,
        intrusions.per_collider,
        intrusions.first,
    );
    assert!(
        max_x > wall_x - half - s,
        "the water never reached the wall (front at {max_x})"
    );
    assert_eq!(worst_through, 0, "particles got through the wall");
    assert_eq!(
        unresolved, 0,
        "particles left inside a solid by the solid pass"
    );
    assert_eq!(
        intrusions.most_in(wall.into_raw_parts().0),
        0,
        "particles inside the thin wall"
    );
    assert_eq!(intrusions.most(), 0, "particles inside a collider");
    ThinWall { corrections }
}

/// Whether the straight segment from `a` to `b` (particle positions relative to the ball's
/// centre at two checks) passes through the cylinder of radius `r` around the ball's axis of
/// travel `dir` at the centre plane: both ends within `r` of the axis and on opposite sides of
/// the plane through the centre. Such a particle crossed the ball (the cylinder's disk at the
/// centre plane lies inside the ball for `r` below the ball's radius).
fn crossed(a: Vector, b: Vector, dir: Vector, r: f32) -> bool {
    let (aa, ab) = (a.dot(dir), b.dot(dir));
    let lat = |v: Vector, ax: f32| (v - dir * ax).length();
    aa * ab < 0.0 && lat(a, aa) < r && lat(b, ab) < r
}

/// A steel-dense ball (radius 3 spacings) thrown down at 10 m/s into a pool 15 spacings deep,
/// dynamic and coupled, through its impact on the floor. The speed of sound is ten times the
/// impact speed (100 m/s), as WCSPH needs. Every 0.5 ms (the ball moves a quarter spacing):
/// no particle inside any collider (ball, floor, walls), and none crossed the ball (see
/// [`crossed`]; with that interval a crossing particle would also be seen inside).
#[test]
fn leak_fast_ball() {
    let s = 0.02;
    let width = 0.3;
    let water = 0.3;
    let r = 3.0 * s;
    let v0 = 10.0;
    let mut fluid = FluidWorld::builder()
        .spacing(s)
        .speed_of_sound(SpeedOfSound::Fixed(10.0 * v0))
        .thread_pool(common::pool(2))
        .build()
        .unwrap();
    fluid
        .add_block(Vector::ZERO, Vector::new(width, water, width))
        .unwrap();
    let mut physics = PhysicsWorld::default();
    cuboid_tank(
        &mut physics,
        Vector::ZERO,
        Vector::new(width, 0.6, width),
        0.1,
    );
    let (ball, ball_collider) = physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.5 * width, water + r + 0.5 * s, 0.5 * width))
            .linvel(Vector::new(0.0, -v0, 0.0)),
        ColliderBuilder::ball(r).density(7800.0),
    );
    let mut coupling = RapierCoupling::new(CouplingMode::Lockstep);
    let frame = 5e-4;
    let started = Instant::now();
    let ids: Vec<ParticleId> = fluid.particles().map(|p| p.id).collect();
    let rel = |fluid: &FluidWorld, c: Vector| -> Vec<Vector> {
        ids.iter()
            .map(|&i| fluid.particle(i).unwrap().position - c)
            .collect()
    };
    let mut prev = rel(&fluid, physics.bodies[ball].translation());
    let mut intrusions = Intrusions::default();
    let mut crossings = 0;
    let mut entry_speed = None;
    let mut min_y = f32::INFINITY;
    let mut substeps = 0;
    let (mut corrections, mut unresolved) = (0u64, 0u64);
    let mut track = Vec::new();
    for f in 0..120 {
        let dir = physics.bodies[ball].linvel().normalize_or(Vector::NEG_Y);
        coupling
            .step(&mut fluid, &mut physics, frame, &(), &())
            .map(|r| {
                substeps += r.fluid.substeps;
                corrections += r.fluid.solid_corrections;
                unresolved += r.fluid.solid_unresolved;
            })
            .unwrap();
        let c = physics.bodies[ball].translation();
        let v = physics.bodies[ball].linvel();
        if entry_speed.is_none() && c.y - r < water {
            entry_speed = Some(v.length());
        }
        min_y = min_y.min(c.y);
        if f % 10 == 9 {
            track.push((f as f32 * frame * 1e3, c.y, v.y));
        }
        intrusions.check(f, &fluid, &physics);
        let now = rel(&fluid, c);
        crossings += prev
            .iter()
            .zip(&now)
            .filter(|(a, b)| crossed(**a, **b, dir, 0.8 * r))
            .count();
        prev = now;
    }
    let ball_inside = fluid
        .particles()
        .filter(|p| {
            let c = &physics.colliders[ball_collider];
            c.shape().contains_point(c.position(), p.position)
        })
        .count();
    println!(
        "leak_fast_ball: {} particles, {} boundary samples, {substeps} substeps, solid pass: {corrections} corrections, {unresolved} unresolved, {:.1} s; entry speed {:?} m/s, lowest centre y {min_y:.4} (floor contact at {r:.4}); ball is collider {}; inside colliders (collider: (most at one check, deepest (depth/spacing, rho/rho0, speed, position))): {:?}, first (check, position): {:?}; crossings {crossings}; (t ms, y, vy): {track:.3?}",
        fluid.num_particles(),
        fluid.num_boundary_particles(),
        started.elapsed().as_secs_f64(),
        entry_speed,
        ball_collider.into_raw_parts().0,
        intrusions.per_collider,
        intrusions.first,
    );
    let entry = entry_speed.expect("the ball never reached the water");
    assert!(
        entry > 0.95 * v0,
        "the ball should enter at about {v0} m/s, got {entry}"
    );
    assert!(
        min_y < r + 0.5 * water,
        "the ball should go through most of the water (lowest centre {min_y})"
    );
    assert_eq!(crossings, 0, "particles crossed the ball");
    // measured: 35 corrections (AVX2 path) and 39 (scalar path); twice the larger is the bound
    assert_eq!(
        unresolved, 0,
        "particles left inside a solid by the solid pass"
    );
    assert!(
        corrections <= 78,
        "the solid pass put back {corrections} particles (measured 35-39): the samples stop less"
    );
    assert_eq!(
        intrusions.most_in(ball_collider.into_raw_parts().0),
        0,
        "particles inside the ball"
    );
    assert_eq!(ball_inside, 0, "particles inside the ball at the end");
    assert_eq!(intrusions.most(), 0, "particles inside a collider");
}
