//! Exact momentum exchange in a fast impact: a free ball fired at 10 m/s into a free blob of
//! water, no gravity, no walls (issue 10, item 4).
//!
//! There is no external force, so the total linear momentum of fluid + ball must stay at its
//! initial value, the ball's `m_ball * 10 m/s` (analytic conservation law). At that speed the
//! Akinci samples do not stop every particle: the solid pass puts the particles that got into
//! the ball back on its surface and removes their normal velocity, and the momentum it removes
//! must reach the ball (docs/coupling.md, "Leaks: the solid behind the samples"). The test
//! asserts, at every frame and in both coupling modes, `|P - P0| <= 1e-4 |P0|`, and that the
//! solid pass moved at least 100 particles over the run, so that the bound tests the pass's
//! handover and not only the samples'. Measured: about 200 particles moved, `|P - P0| / |P0|`
//! at most 2.3e-6 (Lockstep) and 5.6e-7 (PerFrame); with the pass's impulse not handed to the
//! ball, 2.1e-2 and 2.2e-2.

mod common;

use rapier3d::pipeline::PhysicsWorld;
use rapier3d::prelude::{ColliderBuilder, RigidBodyBuilder, RigidBodyHandle};
use sleepy_sph::coupling::{CouplingMode, RapierCoupling};
use sleepy_sph::prelude::*;

const SPACING: f32 = 0.02;
/// Half side of the cubic blob (20 particles a side, 8000 particles).
const HALF: f32 = 0.2;
/// Five spacings: a larger ball meets more particles on its way through (with four spacings
/// the pass moved about 110-150 particles, too close to the bound below).
const BALL_RADIUS: f32 = 0.1;
/// Five times water's: 20.9 kg, against 64 kg of water.
const BALL_DENSITY: f32 = 5000.0;
const BALL_SPEED: f32 = 10.0;
/// Mach 0.67 at the ball's speed: soft enough that the samples let particles through (with 40
/// m/s the pass moved only 10-15 particles in the run, with 20 m/s about 120), stiff enough that
/// the run stays stable (no particle left inside the ball, fluid speeds bounded).
const SPEED_OF_SOUND: f32 = 15.0;
const FRAME: f32 = 1.0 / 240.0;
/// 0.1 s: the ball crosses the blob and leaves it (x from -0.32 to about 0.55 m).
const FRAMES: usize = 24;
const TOLERANCE: f64 = 1e-4;
const MIN_CORRECTIONS: u64 = 100;

/// Linear momentum and angular momentum about the origin of fluid + ball, in f64.
fn momenta(fluid: &FluidWorld, physics: &PhysicsWorld, ball: RigidBodyHandle) -> [[f64; 3]; 2] {
    let m = fluid.particle_mass() as f64;
    let mut p = [0.0f64; 3];
    let mut l = [0.0f64; 3];
    let mut add = |x: [f64; 3], mv: [f64; 3], spin: [f64; 3]| {
        for k in 0..3 {
            p[k] += mv[k];
        }
        let c = cross(x, mv);
        for k in 0..3 {
            l[k] += c[k] + spin[k];
        }
    };
    for q in fluid.particles() {
        let x = q.position.to_array().map(|a| a as f64);
        let v = q.velocity.to_array().map(|a| m * a as f64);
        add(x, v, [0.0; 3]);
    }
    let rb = &physics.bodies[ball];
    let mb = rb.mass() as f64;
    let x = rb.center_of_mass().to_array().map(|a| a as f64);
    let v = rb.linvel().to_array().map(|a| mb * a as f64);
    // a ball's inertia is isotropic: I omega in any frame
    let inertia = rb.mass_properties().local_mprops.principal_inertia();
    let w = rb.angvel().to_array();
    let spin = [0, 1, 2].map(|k| inertia.to_array()[k] as f64 * w[k] as f64);
    add(x, v, spin);
    [p, l]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Fires the ball (off-centre by 1.5 spacings in y, so that the exchange has a torque too)
/// into the blob for [`FRAMES`] frames of [`FRAME`]; asserts the bounds of the module doc.
fn impact(mode: CouplingMode) {
    let mut fluid = FluidWorld::builder()
        .spacing(SPACING)
        .speed_of_sound(SpeedOfSound::Fixed(SPEED_OF_SOUND))
        .gravity(Vector::ZERO)
        .thread_pool(common::pool(1))
        .build()
        .unwrap();
    fluid
        .add_block(Vector::splat(-HALF), Vector::splat(HALF))
        .unwrap();
    let mut physics = PhysicsWorld {
        gravity: Vector::ZERO,
        ..Default::default()
    };
    let (ball, _) = physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(
                -HALF - BALL_RADIUS - SPACING,
                1.5 * SPACING,
                0.0,
            ))
            .linvel(Vector::new(BALL_SPEED, 0.0, 0.0)),
        ColliderBuilder::ball(BALL_RADIUS).density(BALL_DENSITY),
    );
    let [p0, l0] = momenta(&fluid, &physics, ball);
    let p0_norm = dist(p0, [0.0; 3]);
    let mut coupling = RapierCoupling::new(mode);
    let mut corrections = 0u64;
    let mut unresolved = 0u64;
    let mut substeps = 0u64;
    let mut worst_p = 0.0f64;
    let mut worst_l = 0.0f64;
    let mut failures = Vec::new();
    let mut v_min = f32::INFINITY;
    let mut fluid_speed = 0.0f32;
    for frame in 0..FRAMES {
        let r = coupling
            .step(&mut fluid, &mut physics, FRAME, &(), &())
            .unwrap();
        corrections += r.fluid.solid_corrections;
        unresolved += r.fluid.solid_unresolved;
        substeps += r.fluid.substeps as u64;
        let [p, l] = momenta(&fluid, &physics, ball);
        let err = dist(p, p0) / p0_norm;
        worst_p = worst_p.max(err);
        worst_l = worst_l.max(dist(l, l0));
        v_min = v_min.min(physics.bodies[ball].linvel().x);
        fluid_speed = fluid
            .particles()
            .map(|q| q.velocity.length())
            .fold(fluid_speed, f32::max);
        if err > TOLERANCE {
            failures.push(format!("frame {frame}: {err:.3e}"));
        }
    }
    let ball_loss = 1.0 - v_min / BALL_SPEED;
    println!(
        "{mode:?}: {FRAMES} frames, {substeps} substeps, {corrections} solid corrections \
         ({unresolved} unresolved); ball vx {BALL_SPEED} -> min {v_min:.3} m/s (loses \
         {:.1} % of P0), fastest particle {fluid_speed:.2} m/s; max |P - P0| / |P0| = \
         {worst_p:.3e}; max |L - L0| = {worst_l:.3e} kg m^2/s ({:.3e} of |P0| x ball radius)",
        100.0 * ball_loss,
        worst_l / (p0_norm * BALL_RADIUS as f64)
    );
    assert_eq!(
        fluid.gravity(),
        Vector::ZERO,
        "the coupling gives the fluid the PhysicsWorld's gravity"
    );
    // the exchange is large against the bound: the ball loses over 1000 times the tolerance
    assert!(
        ball_loss > 0.1,
        "the ball should be slowed by the water: vx {BALL_SPEED} -> min {v_min} m/s"
    );
    assert!(
        corrections >= MIN_CORRECTIONS,
        "the solid pass should work hard in this impact: {corrections} particles moved, at \
         least {MIN_CORRECTIONS} expected"
    );
    assert!(
        failures.is_empty(),
        "linear momentum of fluid + ball must be conserved (no external force) to \
         {TOLERANCE:e} of |P0| = {p0_norm:.4} N s at every frame; over the bound: {failures:?}"
    );
}

#[test]
fn impact_momentum_lockstep() {
    impact(CouplingMode::Lockstep);
}

#[test]
fn impact_momentum_per_frame() {
    impact(CouplingMode::PerFrame);
}
