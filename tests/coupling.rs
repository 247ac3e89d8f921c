//! Two-way coupling with Rapier: Newton's third law between fluid and bodies, measured.

mod common;

use rapier3d::pipeline::PhysicsWorld;
use rapier3d::prelude::{ColliderBuilder, RigidBodyBuilder};
use sleepy_sph::coupling::{CouplingMode, RapierCoupling};
use sleepy_sph::prelude::*;

/// Total linear momentum of the fluid, f64.
fn fluid_momentum(w: &FluidWorld) -> [f64; 3] {
    let m = w.particle_mass() as f64;
    let mut s = [0.0f64; 3];
    for p in w.particles() {
        s[0] += m * p.velocity.x as f64;
        s[1] += m * p.velocity.y as f64;
        s[2] += m * p.velocity.z as f64;
    }
    s
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// No gravity, no walls: a ball thrown at 1 m/s through a free 0.3 m blob of water. Fluid +
/// ball momentum must stay at its initial value (the ball's, `m_ball * 1 m/s`) to 1e-4 of it
/// (the bound, relative to `sum m |v|` at the start, which is the ball's momentum),
/// while the ball's own momentum changes by much more (it is slowed by the water).
fn momentum_exchange(mode: CouplingMode) {
    let spacing = 0.02;
    let mut fluid = FluidWorld::builder()
        .spacing(spacing)
        .speed_of_sound(SpeedOfSound::Fixed(15.0))
        .gravity(Vector::ZERO)
        .thread_pool(common::pool(2))
        .build()
        .unwrap();
    fluid
        .add_block(Vector::splat(-0.15), Vector::splat(0.15))
        .unwrap();
    let mut physics = PhysicsWorld {
        gravity: Vector::ZERO,
        ..Default::default()
    };
    let ball_speed = 1.0;
    let (ball, _) = physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(-0.25, 0.01, 0.0))
            .linvel(Vector::new(ball_speed, 0.0, 0.0)),
        ColliderBuilder::ball(0.06).density(2000.0),
    );
    let m_ball = physics.bodies[ball].mass() as f64;
    let p0 = m_ball * ball_speed as f64;
    let mut coupling = RapierCoupling::new(mode);
    let mut max_err = 0.0f64;
    let mut min_ball = f64::INFINITY;
    let frame = 1.0 / 60.0;
    for _ in 0..24 {
        coupling
            .step(&mut fluid, &mut physics, frame, &(), &())
            .unwrap();
        let f = fluid_momentum(&fluid);
        let v = physics.bodies[ball].linvel();
        let b = [
            m_ball * v.x as f64,
            m_ball * v.y as f64,
            m_ball * v.z as f64,
        ];
        let total = [f[0] + b[0], f[1] + b[1], f[2] + b[2]];
        let err = norm([total[0] - p0, total[1], total[2]]);
        max_err = max_err.max(err);
        min_ball = min_ball.min(b[0]);
    }
    let change = p0 - min_ball;
    println!(
        "{mode:?}: ball momentum {p0:.4} -> min {min_ball:.4} N s; max |total - initial| = {max_err:.3e} N s ({:.2e} of the initial)",
        max_err / p0
    );
    assert!(
        change > 0.1 * p0,
        "the ball should lose a good part of its momentum in the water: {change} of {p0}"
    );
    assert!(
        max_err <= 1e-4 * p0,
        "momentum not conserved: error {max_err:e} N s, bound {:e}",
        1e-4 * p0
    );
}

#[test]
fn momentum_exchange_lockstep() {
    momentum_exchange(CouplingMode::Lockstep);
}

#[test]
fn momentum_exchange_per_frame() {
    momentum_exchange(CouplingMode::PerFrame);
}

/// Level (b): the program keeps calling Rapier's own step with its split sets; the fluid's part
/// of the frame goes before it (`step_fluid`, `PerFrame`). The same conservation bound as above.
#[test]
fn momentum_exchange_user_step() {
    use rapier3d::prelude::*;
    let mut fluid = FluidWorld::builder()
        .spacing(0.02)
        .speed_of_sound(SpeedOfSound::Fixed(15.0))
        .gravity(Vector::ZERO)
        .thread_pool(common::pool(2))
        .build()
        .unwrap();
    fluid
        .add_block(Vector::splat(-0.15), Vector::splat(0.15))
        .unwrap();
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let ball = bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(-0.25, 0.01, 0.0))
            .linvel(Vector::new(1.0, 0.0, 0.0)),
    );
    colliders.insert_with_parent(
        ColliderBuilder::ball(0.06).density(2000.0),
        ball,
        &mut bodies,
    );
    let mut pipeline = PhysicsPipeline::new();
    let params = IntegrationParameters {
        dt: 1.0 / 60.0,
        ..Default::default()
    };
    let (mut islands, mut broad, mut narrow) = (
        IslandManager::new(),
        BroadPhaseBvh::new(),
        NarrowPhase::new(),
    );
    let (mut joints, mut multibody, mut soft, mut ccd) = (
        ImpulseJointSet::new(),
        MultibodyJointSet::new(),
        SoftBodySet::new(),
        CCDSolver::new(),
    );
    let gravity = Vector::ZERO;
    let mut coupling = RapierCoupling::new(CouplingMode::PerFrame);
    let m_ball = bodies[ball].mass() as f64;
    let p0 = m_ball;
    let mut max_err = 0.0f64;
    let mut min_ball = f64::INFINITY;
    for _ in 0..24 {
        coupling
            .step_fluid(&mut fluid, &mut bodies, &colliders, gravity, params.dt)
            .unwrap();
        pipeline.step(
            gravity,
            &params,
            &mut islands,
            &mut broad,
            &mut narrow,
            &mut bodies,
            &mut colliders,
            &mut joints,
            &mut multibody,
            &mut soft,
            &mut ccd,
            &(),
            &(),
        );
        let f = fluid_momentum(&fluid);
        let v = bodies[ball].linvel();
        let total = [
            f[0] + m_ball * v.x as f64,
            f[1] + m_ball * v.y as f64,
            f[2] + m_ball * v.z as f64,
        ];
        max_err = max_err.max(norm([total[0] - p0, total[1], total[2]]));
        min_ball = min_ball.min(m_ball * v.x as f64);
    }
    println!("user step: ball {p0:.4} -> {min_ball:.4} N s, max error {max_err:.3e} N s");
    assert!(p0 - min_ball > 0.1 * p0, "the ball should be slowed");
    assert!(max_err <= 1e-4 * p0, "momentum error {max_err:e} N s");
    // Lockstep cannot be driven from outside Rapier's step
    let mut lock = RapierCoupling::new(CouplingMode::Lockstep);
    let err = lock
        .step_fluid(&mut fluid, &mut bodies, &colliders, gravity, 1.0 / 60.0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("coupling.mode"), "{err}");
}

/// Colliders added and removed after the first step are picked up; a collider outside the
/// selection is not sampled.
#[test]
fn colliders_added_and_removed() {
    use rapier3d::prelude::*;
    let mut fluid = FluidWorld::builder().spacing(0.05).build().unwrap();
    fluid
        .add_block(Vector::ZERO, Vector::new(0.5, 0.2, 0.5))
        .unwrap();
    let mut physics = PhysicsWorld::default();
    let floor = physics.insert_collider(
        ColliderBuilder::cuboid(1.0, 0.05, 1.0).translation(Vector::new(0.25, -0.05, 0.25)),
        None,
    );
    let mut coupling = RapierCoupling::new(CouplingMode::PerFrame);
    coupling
        .step(&mut fluid, &mut physics, 0.01, &(), &())
        .unwrap();
    assert_eq!(fluid.num_boundaries(), 1);
    assert!(coupling.boundary_of(floor).is_some());
    let (_, ball) = physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.25, 0.4, 0.25)),
        // a body PerFrame accepts (Rapier's default density, 1 kg/m^3, is below the added-mass
        // limit `PER_FRAME_MIN_DENSITY_RATIO`: docs/coupling.md)
        ColliderBuilder::ball(0.1).density(1000.0),
    );
    let sensor = physics.insert_collider(ColliderBuilder::ball(0.1).sensor(true), None);
    coupling
        .step(&mut fluid, &mut physics, 0.01, &(), &())
        .unwrap();
    assert_eq!(
        fluid.num_boundaries(),
        2,
        "the ball is added, the sensor is not"
    );
    assert!(coupling.boundary_of(ball).is_some());
    assert!(coupling.boundary_of(sensor).is_none());
    physics.remove_collider(floor);
    coupling
        .step(&mut fluid, &mut physics, 0.01, &(), &())
        .unwrap();
    assert_eq!(fluid.num_boundaries(), 1, "the floor is gone");
    assert!(coupling.boundary_of(floor).is_none());
}

/// A body moving into sleeping fluid wakes it (docs/coupling.md): once a ball dropped into a pool at
/// rest is below the surface, no particle within the kernel support of its surface is anything
/// but Awake, and none is inside it.
#[test]
fn moving_body_wakes_fluid() {
    use rapier3d::prelude::*;
    use sleepy_sph::{AdaptiveSleep, ParticleState, SleepMode};
    let s = 0.025;
    let mut fluid = FluidWorld::builder()
        .spacing(s)
        .sleep(SleepMode::Adaptive(AdaptiveSleep::default()))
        .thread_pool(common::pool(2))
        .build()
        .unwrap();
    fluid
        .add_box_tank(
            Vector::ZERO,
            Vector::new(0.6, 0.4, 0.3),
            BoundaryOptions::default(),
        )
        .unwrap();
    let ids = fluid
        .add_block(Vector::ZERO, Vector::new(0.6, 0.15, 0.3))
        .unwrap();
    // settle (damped: constructing the start) until most of the pool sleeps
    while fluid.time() < 0.5 {
        fluid.substep(1.0).unwrap();
        for id in ids.clone() {
            let v = fluid.particle(id).unwrap().velocity;
            fluid.set_velocity(id, v * 0.95).unwrap();
        }
    }
    let n = fluid.num_particles();
    let mut k = 0;
    while fluid.state_counts().asleep < n / 2 && k < 6000 {
        fluid.substep(1.0).unwrap();
        k += 1;
    }
    let asleep0 = fluid.state_counts().asleep;
    assert!(
        asleep0 >= n / 2,
        "the pool should sleep first: {asleep0} of {n}"
    );
    let mut physics = PhysicsWorld::default();
    let r = 0.05;
    let (ball, _) = physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.3, 0.15 + r + 0.01, 0.15))
            .linvel(Vector::new(0.0, -1.0, 0.0)),
        ColliderBuilder::ball(r).density(3000.0),
    );
    let mut coupling = RapierCoupling::new(CouplingMode::Lockstep);
    let mut checked = 0;
    for _ in 0..12 {
        coupling
            .step(&mut fluid, &mut physics, 1.0 / 120.0, &(), &())
            .unwrap();
        let c = physics.bodies[ball].translation();
        for p in fluid.particles() {
            let d = (p.position - c).length();
            assert!(d > r, "particle {} inside the ball", p.id);
            // the first layer of fluid around the ball (within half a spacing of its surface)
            // is well within the support of its samples, which sit 0.6 s inside the surface
            if d < r + 0.5 * s {
                assert_eq!(
                    p.state,
                    ParticleState::Awake,
                    "particle {} at {d:.3} m from the ball centre is not awake",
                    p.id
                );
                checked += 1;
            }
        }
    }
    println!("{asleep0} of {n} asleep before; {checked} particle-frames near the ball checked");
    assert!(checked > 0, "the ball should reach the water");
}

/// A fixed collider the user moves (Rapier never moves one itself) is re-placed: its samples
/// and solid follow it, and the fluid it now occupies, asleep or not, is displaced as for a
/// newly coupled collider. A cube of 0.1 m, parentless, is coupled above a settled, sleeping
/// pool, then moved into the water (its lower 0.11 m under the surface). Expectation: within
/// 0.5 s no particle lies inside the cube more than half a spacing behind its faces (before
/// the fix the samples stayed above the water and 65 particles stayed inside), the boundary
/// object's pose is the new one, and the pool stays still: no particle above its surface plus
/// a spacing, none as fast as a fall of one spacing (`sqrt(2 g s)` = 0.63 m/s). When the
/// cube's solid pushed the covered water out instead, the test passed on the first two and
/// the pool exploded: 1,241 of its 1,800 particles above 0.3 m, 18 m/s.
#[test]
fn fixed_collider_moved_is_replaced() {
    use rapier3d::prelude::*;
    let s = 0.02;
    let mut fluid = FluidWorld::builder()
        .spacing(s)
        .sleep(SleepMode::Adaptive(Default::default()))
        .build()
        .unwrap();
    fluid
        .add_box_tank(
            Vector::ZERO,
            Vector::new(0.3, 0.4, 0.3),
            BoundaryOptions::default(),
        )
        .unwrap();
    fluid
        .add_block(Vector::ZERO, Vector::new(0.3, 0.16, 0.3))
        .unwrap();
    let mut physics = PhysicsWorld::default();
    let cube = physics.insert_collider(
        ColliderBuilder::cuboid(0.05, 0.05, 0.05).translation(Vector::new(0.15, 0.3, 0.15)),
        None,
    );
    let mut coupling = RapierCoupling::new(CouplingMode::Lockstep).couple_only([cube]);
    let frame = 1.0 / 60.0;
    common::rapier::settle_to_sleep(&mut fluid, &mut physics, &mut coupling);
    let asleep_before = fluid.state_counts().asleep;
    let n_before = fluid.num_particles();
    let to = Vector::new(0.15, 0.1, 0.15);
    physics.colliders[cube].set_translation(to);
    let t0 = fluid.time();
    while fluid.time() < t0 + 0.5 {
        coupling
            .step(&mut fluid, &mut physics, frame, &(), &())
            .unwrap();
    }
    let inside = fluid
        .particles()
        .filter(|p| {
            let d = (p.position - to).abs();
            d.max_element() < 0.05 - 0.5 * s
        })
        .count();
    let (top, vmax) = fluid.particles().fold((f32::MIN, 0.0f32), |(y, v), p| {
        (y.max(p.position.y), v.max(p.velocity.length()))
    });
    let h = coupling.boundary_of(cube).unwrap();
    let placed = fluid.boundary_motion(h).unwrap().pose.translation;
    println!(
        "{asleep_before} of {n_before} particles asleep before the move; after 0.5 s {inside} \
         inside the cube, its samples at {placed:?}"
    );
    assert_eq!(asleep_before, n_before, "the pool sleeps before the move");
    assert_eq!(placed, to);
    assert_eq!(inside, 0, "particles inside the moved cube");
    println!(
        "highest particle {top:.3} m, fastest {vmax:.3} m/s, {} particles left",
        fluid.num_particles()
    );
    assert!(
        top < 0.16 + s && vmax < 0.63,
        "the pool stays still: highest particle {top} m, fastest {vmax} m/s"
    );
}
