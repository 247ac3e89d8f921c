//! Buoyancy through the Rapier coupling (issue 4): the fluid's force on a fixed submerged box,
//! a floating flat box (Archimedes), a sinking and a floating sphere.
//! The bodies use Rapier's default sleeping (`can_sleep` true): the fluid wakes a body it pushes
//! differently (docs/coupling.md, "Two sleeping systems"), so no work-around is needed.

mod common;

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::pipeline::PhysicsWorld;
use rapier3d::prelude::{ColliderBuilder, RigidBodyBuilder};
use sleepy_sph::coupling::{CouplingMode, CouplingOptions, RapierCoupling};
use sleepy_sph::prelude::*;
use std::time::Instant;

/// Particle spacing of every test here (m).
const S: f32 = 0.02;
const RHO0: f64 = 1000.0;
const FRAME: f32 = 1.0 / 60.0;
/// A floating body counts as at rest when its height varies by at most this many spacings peak
/// to peak over the last second of a run (the residual heave then stays inside the draft
/// tolerance of half a spacing).
const REST_HEAVE: f64 = 1.0;

/// A fluid world at spacing `S` with the Rapier world's gravity and speed of sound `c`, on a
/// 2-thread pool.
fn fluid_world(physics: &PhysicsWorld, c: SpeedOfSound) -> FluidWorld {
    fluid_world_with(physics, c, Viscosity::default())
}

/// As [`fluid_world`], with the given viscosity.
fn fluid_world_with(physics: &PhysicsWorld, c: SpeedOfSound, viscosity: Viscosity) -> FluidWorld {
    FluidWorld::builder()
        .fluid(FluidParams {
            spacing: S,
            speed_of_sound: c,
            viscosity,
            ..Default::default()
        })
        .gravity(physics.gravity)
        .thread_pool(common::pool(2))
        .build()
        .expect("valid parameters")
}

/// Lattice points `(i + 1/2, j + 1/2, k + 1/2) * S` for cells `0..n` on each axis, without the
/// cells `skip` rejects.
fn lattice(n: [u32; 3], skip: impl Fn(u32, u32, u32) -> bool) -> Vec<Vector> {
    let mut out = Vec::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                if !skip(i, j, k) {
                    out.push(Vector::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5) * S);
                }
            }
        }
    }
    out
}

/// Constructs a settled start: `time` seconds of substeps after each of which every fluid
/// velocity is multiplied by `damping`. Only for building the initial state; every measured
/// phase of these tests runs undamped.
fn settle_damped(fluid: &mut FluidWorld, time: f64, damping: f32) {
    let t_end = fluid.time() + time;
    while fluid.time() < t_end {
        fluid.substep(1e-3).expect("settling substep");
        let vels: Vec<(ParticleId, Vector)> =
            fluid.particles().map(|p| (p.id, p.velocity)).collect();
        for (id, v) in vels {
            fluid.set_velocity(id, v * damping).expect("live particle");
        }
    }
}

/// Root-mean-square fluid speed.
fn v_rms(fluid: &FluidWorld) -> f64 {
    let (s, n) = fluid.particles().fold((0.0f64, 0usize), |(s, n), p| {
        (s + p.velocity.length_squared() as f64, n + 1)
    });
    (s / n.max(1) as f64).sqrt()
}

/// A fixed cube of 16 spacings on a side, its centre 12 spacings above the floor of a tank of
/// 24 x 24 spacings filled 24 spacings deep (4 spacings of water on every side of the cube,
/// the top included). Analytic value: Archimedes, `F = rho0 g V` upward, with
/// `V = (16 S)^3` the collider's geometric volume (the wetted surface is the collider's surface:
/// the samples sit `SAMPLE_INSET` behind it).
///
/// The start is a lattice with the cube's cells left empty, settled with velocity damping
/// (initial state only); the force is then averaged over an undamped window in `PerFrame` mode
/// (a fixed body does not move, so both modes see the same fluid; `PerFrame` reports the frame's
/// mean force, which averages the acoustic noise of the substeps).
#[test]
fn submerged_box_force() {
    let started = Instant::now();
    let mut physics = PhysicsWorld::default();
    let g = -physics.gravity.y as f64;
    let n = 24u32;
    let (lo, hi) = (4u32, 20u32);
    let mut fluid = fluid_world(&physics, SpeedOfSound::default());
    let side = n as f32 * S;
    fluid
        .add_box_tank(
            Vector::ZERO,
            Vector::new(side, side + 8.0 * S, side),
            BoundaryOptions::default(),
        )
        .expect("tank");
    let inside = |c: u32| (lo..hi).contains(&c);
    let points = lattice([n, n, n], |i, j, k| inside(i) && inside(j) && inside(k));
    fluid
        .add_particles(&points, |_| Vector::ZERO)
        .expect("fluid");
    let half = 0.5 * (hi - lo) as f32 * S;
    let centre = Vector::splat(0.5 * (hi + lo) as f32 * S);
    let (cube, _) = physics.insert(
        RigidBodyBuilder::fixed().translation(centre),
        ColliderBuilder::cuboid(half, half, half),
    );
    let mut coupling = RapierCoupling::new(CouplingMode::PerFrame).with_options(CouplingOptions {
        measure_fixed: true,
        ..Default::default()
    });
    coupling
        .sync(&mut fluid, &physics.bodies, &physics.colliders)
        .expect("coupling");

    settle_damped(&mut fluid, 0.6, 0.98);
    println!(
        "{} particles, c_s {:?}; settled (damped) at t = {:.3} s, v_rms {:.2e} m/s, {:.1} s",
        fluid.num_particles(),
        fluid.speed_of_sound(),
        fluid.time(),
        v_rms(&fluid),
        started.elapsed().as_secs_f64()
    );

    let volume = (2.0 * half as f64).powi(3);
    let target = RHO0 * g * volume;
    let (fy, frames) = mean_force(&mut coupling, &mut fluid, &mut physics, cube, 30);
    println!(
        "upward force {fy:.2} N over {frames} frames = {:.4} rho0 g V (rho0 g V = {target:.2} N); \
         v_rms {:.2e}; {:.1} s",
        fy / target,
        v_rms(&fluid),
        started.elapsed().as_secs_f64()
    );
    assert!(
        (fy / target - 1.0).abs() <= 0.05,
        "buoyancy {fy:.2} N vs rho0 g V = {target:.2} N ({:+.2} %)",
        100.0 * (fy / target - 1.0)
    );
}

/// Mean of the fluid's upward force on `body` over `frames` coupled frames (each frame's mean).
fn mean_force(
    coupling: &mut RapierCoupling,
    fluid: &mut FluidWorld,
    physics: &mut PhysicsWorld,
    body: RigidBodyHandle,
    frames: usize,
) -> (f64, usize) {
    let mut sum = 0.0f64;
    for _ in 0..frames {
        coupling
            .step(fluid, physics, FRAME, &(), &())
            .expect("coupled frame");
        sum += coupling.body_force(body).expect("measured body").force.y as f64;
    }
    (sum / frames as f64, frames)
}

/// A tank whose wetted inner faces are `0..inner` (metres): boundary samples in the fluid, and
/// the same faces as fixed Rapier cuboids that are *not* coupled (the coupling selects only the
/// bodies), so a body rests on the floor in Rapier while the fluid feels each wall once.
fn tank(physics: &mut PhysicsWorld, fluid: &mut FluidWorld, inner: Vector) {
    fluid
        .add_box_tank(Vector::ZERO, inner, BoundaryOptions::default())
        .expect("tank");
    let t = 0.1;
    let c = 0.5 * inner;
    let walls = [
        (
            Vector::new(c.x, -t, c.z),
            Vector::new(c.x + 2.0 * t, t, c.z + 2.0 * t),
        ),
        (
            Vector::new(-t, c.y, c.z),
            Vector::new(t, c.y, c.z + 2.0 * t),
        ),
        (
            Vector::new(inner.x + t, c.y, c.z),
            Vector::new(t, c.y, c.z + 2.0 * t),
        ),
        (
            Vector::new(c.x, c.y, -t),
            Vector::new(c.x + 2.0 * t, c.y, t),
        ),
        (
            Vector::new(c.x, c.y, inner.z + t),
            Vector::new(c.x + 2.0 * t, c.y, t),
        ),
    ];
    for (centre, half) in walls {
        physics.insert(
            RigidBodyBuilder::fixed().translation(centre),
            ColliderBuilder::cuboid(half.x, half.y, half.z),
        );
    }
}

/// Angle in degrees between a body's local up axis and the world's.
fn tilt_deg(physics: &PhysicsWorld, body: RigidBodyHandle) -> f64 {
    let up = *physics.bodies[body].rotation() * Vector::Y;
    (up.y.clamp(-1.0, 1.0) as f64).acos().to_degrees()
}

/// One recorded frame of a body.
#[derive(Debug, Clone, Copy)]
struct Sample {
    t: f64,
    y: f64,
    tilt: f64,
    speed: f64,
    /// Still-water level around the body ([`level_around`]).
    level: f64,
}

/// A recorded body: name, handle, horizontal half-size of the square footprint left out of the
/// water-level count, and the distance from its centre down to its lowest point.
type Tracked<'a> = (&'a str, RigidBodyHandle, f32, f32);

/// The still-water level around a body: [`common::level_by_mass`] at spacing `S`.
fn level_around(fluid: &FluidWorld, y_ref: f32, centre: Vector, half: f32, area: f64) -> f64 {
    common::level_by_mass(fluid, S, y_ref, centre, half, area)
}

/// Runs `seconds` of coupled frames (undamped), recording `bodies` every frame and printing
/// them every quarter second.
fn run_coupled(
    coupling: &mut RapierCoupling,
    fluid: &mut FluidWorld,
    physics: &mut PhysicsWorld,
    bodies: &[Tracked],
    tank_area: f64,
    seconds: f64,
) -> Vec<Vec<Sample>> {
    let frames = (seconds / FRAME as f64).round() as usize;
    let mut out = vec![Vec::with_capacity(frames); bodies.len()];
    let t0 = fluid.time();
    let started = Instant::now();
    let (mut substeps, mut dt_min) = (0u32, f32::INFINITY);
    for f in 1..=frames {
        let report = coupling
            .step(fluid, physics, FRAME, &(), &())
            .expect("coupled frame");
        assert!(!report.fluid.reached_substep_cap, "substep cap reached");
        substeps += report.fluid.substeps;
        dt_min = dt_min.min(report.fluid.dt_min);
        let t = fluid.time() - t0;
        for (k, &(_, b, half, below)) in bodies.iter().enumerate() {
            let rb = &physics.bodies[b];
            let x = rb.translation();
            out[k].push(Sample {
                t,
                y: x.y as f64,
                tilt: tilt_deg(physics, b),
                speed: rb.linvel().length() as f64,
                level: level_around(fluid, x.y - below, x, half, tank_area),
            });
        }
        if f % 15 == 0 {
            let line: Vec<String> = bodies
                .iter()
                .zip(&out)
                .map(|((name, ..), s)| {
                    let s = s.last().unwrap();
                    format!(
                        "{name}: y {:.4} level {:.4} tilt {:.2} deg |v| {:.3}",
                        s.y, s.level, s.tilt, s.speed
                    )
                })
                .collect();
            println!(
                "  t {t:.2} s  {}  [{substeps} substeps, dt_min {dt_min:.2e} s; {:.0} s wall]",
                line.join("  "),
                started.elapsed().as_secs_f64()
            );
            (substeps, dt_min) = (0, f32::INFINITY);
        }
    }
    out
}

/// Mean of `f` over the samples with `t >= from`.
fn window_mean(s: &[Sample], from: f64, f: impl Fn(&Sample) -> f64) -> f64 {
    let w: Vec<f64> = s.iter().filter(|x| x.t >= from).map(f).collect();
    w.iter().sum::<f64>() / w.len() as f64
}

/// Maximum of `f` over the samples with `t >= from`.
fn window_max(s: &[Sample], from: f64, f: impl Fn(&Sample) -> f64) -> f64 {
    s.iter()
        .filter(|x| x.t >= from)
        .map(f)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Archimedes: a flat box 20 x 10 x 20 spacings (x, y, z) of density 500 kg/m^3 released with
/// its bottom 3 spacings above the water (beyond the kernel support) of a tank 40 x 40
/// spacings filled 25 spacings (2.5 box heights) deep. Analytic values
/// (`shared/validation/README.md`, floating bodies): draft `d = (rho_s / rho_f) h_b = 5`
/// spacings below the still-water level, upright (a flat box is stable at this density ratio).
/// The level is measured by the mass above the box's bottom ([`level_around`]); the README's
/// `h_w = (V_water + m / rho_f) / A_t` from the fluid's rest volume is printed too (it ignores
/// the fluid's compression and how close it comes to the tank walls, together 0.4 spacing here).
///
/// Fluid: speed of sound 15 m/s (14 times the impact speed of 1.1 m/s; half the automatic
/// value, which would double the cost) and artificial viscosity `alpha = 0.1` (a common WCSPH
/// value; the default 0.02 leaves the tank's sloshing with an e-folding time of several
/// seconds). Neither enters the equilibrium. The box is released after a damped settling of the
/// water (initial state only); the 4 s after the release are undamped.
///
/// Mode: `Lockstep` ([`archimedes`]): a floating box is a stiff coupled oscillator (buoyancy
/// changes with the draft at every substep, and the water under a flat bottom moves with it as
/// added mass larger than its own), so Rapier gets the force of every substep.
/// [`archimedes_per_frame`] runs the same in `PerFrame` (ignored by default: it doubles the
/// file's runtime; its figures are in `docs/coupling.md`).
fn archimedes_in(mode: CouplingMode) {
    let started = Instant::now();
    let mut physics = PhysicsWorld::default();
    let mut fluid = fluid_world_with(
        &physics,
        SpeedOfSound::Fixed(15.0),
        Viscosity::Artificial { alpha: 0.1 },
    );
    let (nx, nw) = (40u32, 25u32);
    let (bx, by) = (20.0 * S, 10.0 * S);
    let inner = Vector::new(nx as f32 * S, (nw + 20) as f32 * S, nx as f32 * S);
    tank(&mut physics, &mut fluid, inner);
    let points = lattice([nx, nw, nx], |_, _, _| false);
    fluid
        .add_particles(&points, |_| Vector::ZERO)
        .expect("fluid");
    let water = fluid.num_particles() as f64 * (S as f64).powi(3);
    let area = (inner.x * inner.z) as f64;
    let rho_s = 500.0;
    let mass = rho_s * (bx * by * bx) as f64;
    let h_w = (water + mass / RHO0) / area;
    let draft = rho_s / RHO0 * by as f64;
    let release = nw as f32 * S + 3.0 * S + 0.5 * by;
    let (body, collider) = physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.5 * inner.x, release, 0.5 * inner.z)),
        ColliderBuilder::cuboid(0.5 * bx, 0.5 * by, 0.5 * bx).density(rho_s as f32),
    );
    assert!(((physics.bodies[body].mass() as f64) / mass - 1.0).abs() < 1e-4);
    let mut coupling = RapierCoupling::new(mode).couple_only([collider]);
    coupling
        .sync(&mut fluid, &physics.bodies, &physics.colliders)
        .expect("coupling");
    settle_damped(&mut fluid, 0.3, 0.98);
    println!(
        "{mode:?}: {} particles, c_s {:?}; settled (damped) in {:.1} s, v_rms {:.2e}",
        fluid.num_particles(),
        fluid.speed_of_sound(),
        started.elapsed().as_secs_f64(),
        v_rms(&fluid)
    );
    let (total, window) = (4.0, 1.0);
    let rec = run_coupled(
        &mut coupling,
        &mut fluid,
        &mut physics,
        &[("box", body, 0.5 * bx, 0.5 * by)],
        area,
        total,
    );
    let s = &rec[0];
    let from = total - window;
    let bottom = window_mean(s, from, |x| x.y) - 0.5 * by as f64;
    let measured = window_mean(s, from, |x| x.level - x.y + 0.5 * by as f64);
    let level = window_mean(s, from, |x| x.level);
    let tilt = window_max(s, from, |x| x.tilt);
    let speed = window_max(s, from, |x| x.speed);
    let heave = window_max(s, from, |x| x.y) + window_max(s, from, |x| -x.y);
    println!(
        "{mode:?}: draft {:.3} spacings (analytic {:.3}) below the level {level:.4} m measured \
         by mass (rest-volume level h_w {h_w:.4} m: draft {:.3} spacings); bottom {bottom:.4} m; \
         in the last {window} s: max tilt {tilt:.2} deg, heave {:.3} spacings peak to peak, max \
         |v| {speed:.4} m/s; {:.0} s",
        measured / S as f64,
        draft / S as f64,
        (h_w - bottom) / S as f64,
        heave / S as f64,
        started.elapsed().as_secs_f64()
    );
    assert!(tilt < 5.0, "box tilted by {tilt:.2} deg");
    assert!(
        heave <= REST_HEAVE * S as f64,
        "box not at rest: heave {:.3} spacings peak to peak in the last second",
        heave / S as f64
    );
    assert!(
        (measured - draft).abs() <= 0.5 * S as f64,
        "draft {:.3} spacings vs analytic {:.3}",
        measured / S as f64,
        draft / S as f64
    );
}

/// [`archimedes_in`], `Lockstep`.
#[test]
fn archimedes() {
    archimedes_in(CouplingMode::Lockstep);
}

/// [`archimedes_in`], `PerFrame` (run with `--ignored`).
#[test]
#[ignore = "doubles the runtime of this file; run with --ignored"]
fn archimedes_per_frame() {
    archimedes_in(CouplingMode::PerFrame);
}

/// Volume fraction of a sphere of radius `r` centred at height `y` that lies below `level`.
fn submerged_fraction(y: f64, r: f64, level: f64) -> f64 {
    let h = (level - (y - r)).clamp(0.0, 2.0 * r);
    h * h * (3.0 * r - h) / (4.0 * r * r * r)
}

/// Sink and float: two balls of radius 6 spacings in one tank of 40 x 20 spacings filled 16
/// spacings deep, each released with its bottom 3 spacings above the water: a dense one
/// (3000 kg/m^3) comes to rest on the floor (centre one radius above it: the floor is a Rapier
/// collider as well as the fluid's tank floor, see [`tank`]); a light one (200 kg/m^3) comes
/// back to float with a submerged volume fraction of `rho_s / rho_f = 0.20` (analytic,
/// `shared/validation/README.md`), the fraction of the ball below the still-water level.
/// Both must be at rest: over the last second the dense ball's centre stays within 0.1 spacing
/// of one radius above the floor, and neither ball's height varies by more than `REST_HEAVE`.
///
/// The level is measured by the mass above the light ball's lowest point ([`level_around`],
/// the dense ball lies below that height); the README's rest-volume level
/// `h_w = (V_water + V_dense + m_light / rho_f) / A_t` is printed too.
///
/// Fluid: automatic speed of sound (the dense ball reaches about 2 m/s), artificial viscosity
/// `alpha = 0.1` as in [`archimedes_in`]. Damped settling before the release only.
///
/// Mode: `Lockstep`, as for [`archimedes`]: the light ball is lighter than the water it moves
/// with (added mass about half its displaced volume), the case where a force lagging by a frame
/// is least accurate; [`sink_and_float_per_frame`] runs `PerFrame` (ignored by default).
fn sink_and_float_in(mode: CouplingMode) {
    let started = Instant::now();
    let mut physics = PhysicsWorld::default();
    let mut fluid = fluid_world_with(
        &physics,
        SpeedOfSound::default(),
        Viscosity::Artificial { alpha: 0.1 },
    );
    let (nx, nz, nw) = (40u32, 20u32, 16u32);
    let r = 6.0 * S;
    let inner = Vector::new(nx as f32 * S, (nw + 20) as f32 * S, nz as f32 * S);
    tank(&mut physics, &mut fluid, inner);
    let points = lattice([nx, nw, nz], |_, _, _| false);
    fluid
        .add_particles(&points, |_| Vector::ZERO)
        .expect("fluid");
    let water = fluid.num_particles() as f64 * (S as f64).powi(3);
    let area = (inner.x * inner.z) as f64;
    let ball_volume = 4.0 / 3.0 * std::f64::consts::PI * (r as f64).powi(3);
    let (rho_dense, rho_light) = (3000.0f32, 200.0f32);
    let h_w = (water + ball_volume + rho_light as f64 * ball_volume / RHO0) / area;
    let release = nw as f32 * S + 3.0 * S + r;
    let mut ball = |x: f32, rho: f32| {
        physics.insert(
            RigidBodyBuilder::dynamic().translation(Vector::new(x, release, 0.5 * inner.z)),
            ColliderBuilder::ball(r).density(rho),
        )
    };
    let (dense, dense_c) = ball(0.25 * inner.x, rho_dense);
    let (light, light_c) = ball(0.75 * inner.x, rho_light);
    let mut coupling = RapierCoupling::new(mode).couple_only([dense_c, light_c]);
    coupling
        .sync(&mut fluid, &physics.bodies, &physics.colliders)
        .expect("coupling");
    settle_damped(&mut fluid, 0.3, 0.98);
    println!(
        "{mode:?}: {} particles, c_s {:?}; settled (damped) in {:.1} s, v_rms {:.2e}",
        fluid.num_particles(),
        fluid.speed_of_sound(),
        started.elapsed().as_secs_f64(),
        v_rms(&fluid)
    );
    let (total, window) = (3.0, 1.0);
    let rec = run_coupled(
        &mut coupling,
        &mut fluid,
        &mut physics,
        &[("dense", dense, r, r), ("light", light, r + S, r)],
        area,
        total,
    );
    let from = total - window;
    let dense_y = window_mean(&rec[0], from, |x| x.y);
    let dense_v = window_max(&rec[0], from, |x| x.speed);
    let fraction = window_mean(&rec[1], from, |x| {
        submerged_fraction(x.y, r as f64, x.level)
    });
    let fraction_hw = window_mean(&rec[1], from, |x| submerged_fraction(x.y, r as f64, h_w));
    let level = window_mean(&rec[1], from, |x| x.level);
    let light_v = window_max(&rec[1], from, |x| x.speed);
    let light_heave = window_max(&rec[1], from, |x| x.y) + window_max(&rec[1], from, |x| -x.y);
    let target = rho_light as f64 / RHO0;
    println!(
        "{mode:?}: dense ball: centre {:.3} spacings above the floor (radius 6), max |v| {dense_v:.4} m/s; \
         light ball: submerged fraction {fraction:.4} (analytic {target}), max |v| {light_v:.4} m/s, \
         heave {:.3} spacings peak to peak \
         (level by mass {level:.4} m; with the rest-volume level h_w {h_w:.4} m: {fraction_hw:.4}); {:.0} s",
        dense_y / S as f64,
        light_heave / S as f64,
        started.elapsed().as_secs_f64()
    );
    let dense_dev = window_max(&rec[0], from, |x| (x.y - r as f64).abs());
    assert!(
        dense_dev <= 0.1 * S as f64,
        "dense ball not on the floor: centre off by {dense_dev:.2e} m from one radius ({r} m)"
    );
    assert!(
        light_heave <= REST_HEAVE * S as f64,
        "light ball not at rest: heave {:.3} spacings peak to peak in the last second",
        light_heave / S as f64
    );
    assert!(
        (fraction - target).abs() <= 0.05,
        "light ball's submerged fraction {fraction:.4} vs {target}"
    );
}

/// [`sink_and_float_in`], `Lockstep`.
#[test]
fn sink_and_float() {
    sink_and_float_in(CouplingMode::Lockstep);
}

/// [`sink_and_float_in`], `PerFrame` (run with `--ignored`).
#[test]
#[ignore = "adds to the runtime of this file; run with --ignored"]
fn sink_and_float_per_frame() {
    sink_and_float_in(CouplingMode::PerFrame);
}

/// The stand-off of the fluid from a sampled surface, measured in the hydrostatic set-up
/// (`tests/hydrostatic.rs`, smaller): a box tank 20 x 20 spacings filled 20 deep, settled with
/// velocity damping, then an undamped window. Reported: the mean height of the first layer's
/// particle centres above the floor's wetted surface (0.5 spacing if the fluid fills the tank
/// up to its wetted surface, as a lattice block does), the same for the first layer at a side
/// wall, and where the floor effectively is for pressure: the least-squares line `p(y)` of the
/// core's pressures reaches the floor load (the tank's measured vertical force over its floor
/// area) at `y_f`, which is 0 if the fluid's weight rests on the wetted surface. Analytic
/// reference for the pressures: `p = rho0 g d`, `d` the depth of the mass above.
#[test]
fn stand_off() {
    let started = Instant::now();
    let physics = PhysicsWorld::default();
    let g = -physics.gravity.y as f64;
    let mut fluid = fluid_world(&physics, SpeedOfSound::default());
    let (n, ny) = (20u32, 20u32);
    let w = n as f32 * S;
    let tank = fluid
        .add_box_tank(
            Vector::ZERO,
            Vector::new(w, (ny + 6) as f32 * S, w),
            BoundaryOptions {
                measure_force: true,
                ..Default::default()
            },
        )
        .expect("tank");
    let ids = fluid
        .add_block(Vector::ZERO, Vector::new(w, ny as f32 * S, w))
        .expect("block");
    settle_damped(&mut fluid, 0.4, 0.98);
    let window = 0.1;
    let t_end = fluid.time() + window;
    let margin = 5.0 * S;
    let core = |p: Vector| p.x > margin && p.x < w - margin && p.z > margin && p.z < w - margin;
    let offset = |id: ParticleId| ids.offset_of(id).expect("an id of the block") as u32;
    let layer_of = |id: ParticleId| (offset(id) / n) % ny;
    let column_of = |id: ParticleId| offset(id) % n;
    let (mut floor_y, mut floor_n) = (0.0f64, 0usize);
    let (mut wall_x, mut wall_n) = (0.0f64, 0usize);
    let mut p_layer = vec![(0.0f64, 0.0f64, 0usize); ny as usize];
    let (mut load, mut steps) = (0.0f64, 0usize);
    while fluid.time() < t_end {
        fluid.substep(1e-3).expect("substep");
        // the fluid pushes the tank down: the floor load is minus the tank's vertical force
        load -= fluid.boundary_force(tank).expect("tank").force.y as f64;
        steps += 1;
        for p in fluid.particles() {
            let j = layer_of(p.id) as usize;
            if core(p.position) {
                if j == 0 {
                    floor_y += p.position.y as f64;
                    floor_n += 1;
                }
                let e = &mut p_layer[j];
                e.0 += p.position.y as f64;
                e.1 += p.pressure as f64;
                e.2 += 1;
            }
            let mid_height = p.position.y > margin && p.position.y < (ny as f32 * S) - margin;
            let mid_z = p.position.z > margin && p.position.z < w - margin;
            if column_of(p.id) == 0 && mid_height && mid_z {
                wall_x += p.position.x as f64;
                wall_n += 1;
            }
        }
    }
    let s = S as f64;
    let floor_gap = floor_y / floor_n as f64 / s;
    let wall_gap = wall_x / wall_n as f64 / s;
    let load = load / steps as f64 / (w as f64 * w as f64);
    let weight =
        fluid.num_particles() as f64 * fluid.particle_mass() as f64 * g / (w as f64 * w as f64);
    // least-squares p(y) over layers 2..ny-3 (away from the floor and the free surface)
    let pts: Vec<(f64, f64)> = p_layer[2..ny as usize - 3]
        .iter()
        .map(|e| (e.0 / e.2 as f64, e.1 / e.2 as f64))
        .collect();
    let m = pts.len() as f64;
    let (my, mp) = (
        pts.iter().map(|q| q.0).sum::<f64>() / m,
        pts.iter().map(|q| q.1).sum::<f64>() / m,
    );
    let slope = pts.iter().map(|q| (q.0 - my) * (q.1 - mp)).sum::<f64>()
        / pts.iter().map(|q| (q.0 - my).powi(2)).sum::<f64>();
    let y_f = my + (load - mp) / slope;
    let y_zero = my - mp / slope;
    let p0 = p_layer[0].1 / p_layer[0].2 as f64;
    let d0 = (ny as f64 - 0.5) * s;
    println!(
        "{} particles; first layer centres: {floor_gap:.3} spacings above the floor, \
         {wall_gap:.3} from a side wall (0.5 = no stand-off); bottom layer pressure {p0:.1} Pa \
         vs rho0 g d = {:.1} Pa; dp/dy = {:.4} rho0 g; floor load {load:.1} Pa (weight/area \
         {weight:.1}); p(y) reaches the floor load at y = {:.3} spacings, zero at {:.3} \
         spacings (mass-based surface {ny}); {:.0} s",
        fluid.num_particles(),
        RHO0 * g * d0,
        -slope / (RHO0 * g),
        y_f / s,
        y_zero / s,
        started.elapsed().as_secs_f64()
    );
    // equilibrium: the tank carries the fluid's whole weight (Newton's third law, measured)
    assert!(
        (load / weight - 1.0).abs() <= 0.01,
        "floor load {load:.1} Pa vs weight per area {weight:.1} Pa"
    );
    // design value (src/boundary/mod.rs): the first layer half a spacing from the wetted
    // surface; the tolerance, 0.15 spacing, is what the buoyancy tests can afford (a stand-off
    // error of 0.15 spacing on every face of the 16-spacing box changes its volume by 6 %)
    for (what, gap) in [("floor", floor_gap), ("side wall", wall_gap)] {
        assert!(
            (gap - 0.5).abs() <= 0.15,
            "first layer {gap:.3} spacings from the {what} (design 0.5)"
        );
    }
}
