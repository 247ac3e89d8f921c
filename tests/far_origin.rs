//! A fluid far from the world's zero (issue 16, "Scale"): the same coupled scene at the origin
//! and 10 km away, the fluid's coordinates local to `SolverParams::origin` (docs/stability.md,
//! "Far from the origin").
//!
//! In `f32` a coordinate near 10 km is rounded to 2^-10 m (about 1 mm), coarser than a slow
//! particle moves in a substep (0.1 m/s over a 2.6e-4 s substep is 2.6e-5 m): stored in world
//! coordinates, such a fluid cannot move slowly at all. With a local origin the fluid keeps the
//! precision it has at zero; only Rapier's own body positions, which are world `f32`, are on the
//! coarse grid.

use rapier3d::pipeline::PhysicsWorld;
use rapier3d::prelude::{ColliderBuilder, RigidBodyBuilder};
use sleepy_sph::coupling::{CouplingMode, RapierCoupling, box_tank_colliders};
use sleepy_sph::math::DVec3;
use sleepy_sph::prelude::*;

const S: f32 = 0.02;
const FRAME: f32 = 1.0 / 60.0;
/// The far origin: 10 km along x and z (exact in `f32` and `f64`).
const FAR: [f64; 3] = [10_000.0, 0.0, -10_000.0];

/// What a run ends with: particle positions by id (local coordinates), the box's position
/// relative to the run's origin, and the box's lowest height over the run (local).
struct Run {
    positions: Vec<(u32, Vector)>,
    body: Vector,
    body_min_y: f32,
}

/// A pool 20 x 20 spacings, 12 deep, in a tank that is both the fluid's own sampled walls
/// (local coordinates) and Rapier colliders (on a fixed body at the origin); a 500 kg/m^3 box
/// of 8 x 4 x 8 spacings released with its bottom 3 spacings above the water (moved by `nudge`),
/// `seconds` of coupled frames.
fn run(origin: DVec3, mode: CouplingMode, local_fluid: bool, seconds: f32, nudge: Vector) -> Run {
    let o = origin.as_vec3();
    let mut physics = PhysicsWorld::default();
    let mut builder = FluidWorld::builder().spacing(S).gravity(physics.gravity);
    if local_fluid {
        builder = builder.origin(origin);
    }
    let mut fluid = builder.build().expect("valid parameters");
    // without a local origin the fluid's coordinates are the world's
    let shift = if local_fluid { Vector::ZERO } else { o };
    let inner = Vector::new(20.0, 20.0, 20.0) * S;
    fluid
        .add_box_tank(shift, shift + inner, BoundaryOptions::default())
        .expect("tank");
    let tank = physics.insert_body(RigidBodyBuilder::fixed().translation(o));
    for c in box_tank_colliders(Vector::ZERO, inner, 0.1, false) {
        physics.insert_collider(c, Some(tank));
    }
    fluid
        .add_block(shift, shift + Vector::new(20.0, 12.0, 20.0) * S)
        .expect("water");
    let start = Vector::new(10.0, 12.0 + 3.0 + 2.0, 10.0) * S + nudge;
    let (body, collider) = physics.insert(
        RigidBodyBuilder::dynamic().translation((origin + start.as_dvec3()).as_vec3()),
        ColliderBuilder::cuboid(4.0 * S, 2.0 * S, 4.0 * S).density(500.0),
    );
    let mut coupling = RapierCoupling::new(mode).couple_only([collider]);
    coupling
        .sync(&mut fluid, &physics.bodies, &physics.colliders)
        .expect("coupling");
    let mut body_min_y = f32::INFINITY;
    let frames = (seconds / FRAME).round() as u32;
    for _ in 0..frames {
        coupling
            .step(&mut fluid, &mut physics, FRAME, &(), &())
            .expect("coupled frame");
        let y = (physics.bodies[body].translation().as_dvec3() - origin)
            .as_vec3()
            .y;
        body_min_y = body_min_y.min(y);
    }
    let mut positions: Vec<(u32, Vector)> = fluid
        .particles()
        .map(|p| {
            let local = if local_fluid {
                p.position
            } else {
                (p.position.as_dvec3() - origin).as_vec3()
            };
            (p.id.index(), local)
        })
        .collect();
    positions.sort_by_key(|p| p.0);
    Run {
        positions,
        body: (physics.bodies[body].translation().as_dvec3() - origin).as_vec3(),
        body_min_y,
    }
}

/// Largest and rms distance between the same particle in two runs, in spacings.
fn max_deviation(a: &Run, b: &Run) -> (f32, f32) {
    assert_eq!(a.positions.len(), b.positions.len(), "particle counts");
    let m = a
        .positions
        .iter()
        .zip(&b.positions)
        .map(|((ia, pa), (ib, pb))| {
            assert_eq!(ia, ib);
            (*pa - *pb).length() / S
        })
        .fold((0.0f32, 0.0f32), |(m, s), d| (m.max(d), s + d * d));
    let n = a.positions.len() as f32;
    (m.0, (m.1 / n).sqrt())
}

/// Where the box starts, rounded to Rapier's `f32` world position at `origin`, relative to the
/// exact start: the far run's initial error.
fn start_rounding(origin: DVec3) -> Vector {
    let start = (Vector::new(10.0, 17.0, 10.0) * S).as_dvec3();
    ((origin + start).as_vec3().as_dvec3() - origin - start).as_vec3()
}

/// The box dropped into the pool, at the origin and 10 km away, for `SECONDS`; the chaos floor
/// is the run at the origin with the box started where Rapier's `f32` puts it at 10 km (the
/// far run's initial rounding, about 0.2 mm), so a splash's sensitivity is not counted against
/// the origin. Expectation: the far run within 0.1 spacing of the near one or within twice
/// the chaos floor, whichever is larger, for the box and for the rms particle deviation, and
/// within twice the floor for the largest particle deviation (measured on the AMD EPYC, AVX2:
/// Lockstep box 0.023 spacing against a floor of 0.026, rms 0.074 against 0.067, max 1.01
/// against 0.61; PerFrame 0.106 / 0.104, 0.124 / 0.124, 1.657 / 1.657: the splash is chaotic,
/// the origin adds nothing to it). Without a local origin (the fluid stored in world `f32`:
/// the lattice rounded to 1 mm, slow motion lost) the rms deviation is 11 (Lockstep) and 7.9
/// (PerFrame) times the chaos floor; asserted more than 3 times.
fn compare(mode: CouplingMode) {
    const SECONDS: f32 = 0.3;
    let far_origin = DVec3::from_array(FAR);
    let near = run(DVec3::ZERO, mode, true, SECONDS, Vector::ZERO);
    let far = run(far_origin, mode, true, SECONDS, Vector::ZERO);
    let floor = run(DVec3::ZERO, mode, true, SECONDS, start_rounding(far_origin));
    let flat = run(far_origin, mode, false, SECONDS, Vector::ZERO);
    let (far_max, far_rms) = max_deviation(&near, &far);
    let (floor_max, floor_rms) = max_deviation(&near, &floor);
    let (flat_max, flat_rms) = max_deviation(&near, &flat);
    let far_body = (near.body - far.body).length() / S;
    let floor_body = (near.body - floor.body).length() / S;
    println!(
        "{mode:?}, {SECONDS} s, in spacings: 10 km vs origin: box {far_body:.4}, particles max \
         {far_max:.4} rms {far_rms:.4}; chaos floor (start rounded as at 10 km): box \
         {floor_body:.4}, max {floor_max:.4} rms {floor_rms:.4}; without a local origin: box \
         {:.4}, max {flat_max:.3} rms {flat_rms:.3}; lowest box height {:.4} / {:.4} m",
        (near.body - flat.body).length() / S,
        near.body_min_y,
        far.body_min_y
    );
    let bound = |floor: f32| (2.0 * floor).max(0.1);
    assert!(
        far_body <= bound(floor_body),
        "box {far_body} spacings apart"
    );
    assert!(
        far_rms <= bound(floor_rms),
        "rms particle deviation {far_rms} spacings"
    );
    assert!(
        far_max <= (2.0 * floor_max).max(0.1),
        "largest particle deviation {far_max} spacings"
    );
    assert!(
        flat_rms > 3.0 * floor_rms,
        "without a local origin: rms {flat_rms}, chaos floor {floor_rms}"
    );
}

#[test]
fn extreme_far_origin_per_frame() {
    compare(CouplingMode::PerFrame);
}

#[test]
fn extreme_far_origin_lockstep() {
    compare(CouplingMode::Lockstep);
}

/// The scene file key `solver.origin` reaches the world, and a non-finite one is refused
/// naming it.
#[test]
fn extreme_far_origin_scene_key() {
    let text = |o: &str| {
        format!(
            "[fluid]\nspacing = 0.05\n[solver]\norigin = {o}\n[[tank]]\nmin = [0, 0, 0]\n\
             max = [0.5, 0.5, 0.5]\n[[block]]\nmin = [0, 0, 0]\nmax = [0.25, 0.25, 0.25]\n"
        )
    };
    let scene = sleepy_sph::scene::Scene::parse(&text("[10000.0, 0.0, -10000.0]"), "far")
        .expect("scene with an origin");
    assert_eq!(scene.solver.origin, DVec3::from_array(FAR));
    let built = scene.build().expect("built");
    assert_eq!(built.fluid.origin(), DVec3::from_array(FAR));
    let err = sleepy_sph::scene::Scene::parse(&text("[inf, 0, 0]"), "far")
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(err.contains("solver.origin"), "error: {err}");
}
