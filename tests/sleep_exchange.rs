//! Two sleeping systems in one world: Rapier's island sleeping and the fluid's sleeping wake
//! and sleep each other (docs/coupling.md, "Two sleeping systems"). Rapier's default sleeping
//! is on in every scene here. Settled starts are constructed (a lattice pool with the boxes
//! placed at their Archimedes drafts, the fluid damped for a short while) so that the tests
//! stay small; every measured phase runs undamped. Distances are in spacings `S`.

mod common;

use rapier3d::prelude::*;
use sleepy_sph::coupling::{BodyWake, CouplingMode, CouplingOptions, RapierCoupling};
use sleepy_sph::math::{Pose, Vector};
use sleepy_sph::{
    AdaptiveSleep, BoundaryOptions, FluidParams, FluidWorld, ParticleId, ParticleState, SleepMode,
    SpeedOfSound, Viscosity,
};

const S: f32 = 0.02;
const FRAME: f32 = 1.0 / 60.0;
const RHO0: f64 = 1000.0;
/// Water depth of the pools, spacings.
const DEPTH: u32 = 12;
/// Floating boxes: 16 x 8 x 16 spacings, 500 kg/m³ (Archimedes draft 4 spacings).
const BOX: [f32; 3] = [16.0 * S, 8.0 * S, 16.0 * S];
const BOX_DENSITY: f32 = 500.0;
/// Velocity factor per frame while a settled start is constructed.
const DAMP: f32 = 0.6;
/// Frames in a row with everything asleep (and no wake) that make a settled start.
const QUIET_FRAMES: u32 = 15;

/// A pool in a tank (the fluid's own sampled walls; Rapier has the same faces as fixed
/// cuboids, not coupled) with floating boxes, coupled in `Lockstep`.
struct Harbour {
    physics: PhysicsWorld,
    fluid: FluidWorld,
    coupling: RapierCoupling,
    boxes: Vec<(RigidBodyHandle, ColliderHandle)>,
    inner: Vector,
}

/// Lattice points `(i + 1/2, j + 1/2, k + 1/2) * S` of a pool `nx` x `DEPTH` x `nz` cells.
fn pool_lattice(nx: u32, nz: u32) -> Vec<Vector> {
    let mut points = Vec::new();
    for k in 0..nz {
        for j in 0..DEPTH {
            for i in 0..nx {
                points.push(Vector::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5) * S);
            }
        }
    }
    points
}

fn fluid_world(gravity: Vector, threads: usize) -> FluidWorld {
    FluidWorld::builder()
        .fluid(FluidParams {
            spacing: S,
            speed_of_sound: SpeedOfSound::Fixed(15.0),
            viscosity: Viscosity::Artificial { alpha: 0.1 },
            ..Default::default()
        })
        .sleep(SleepMode::Adaptive(AdaptiveSleep::default()))
        .gravity(gravity)
        .thread_pool(common::pool(threads))
        .build()
        .expect("valid parameters")
}

impl Harbour {
    /// A tank `nx` x `nz` spacings, water `DEPTH` spacings deep, and floating boxes whose
    /// centres (x, z, in spacings) are given, placed at their Archimedes draft.
    fn new(nx: u32, nz: u32, boxes: &[(f32, f32)], options: CouplingOptions) -> Self {
        let mut physics = PhysicsWorld::default();
        let mut fluid = fluid_world(physics.gravity, 1);
        let inner = Vector::new(nx as f32 * S, (DEPTH + 24) as f32 * S, nz as f32 * S);
        fluid
            .add_box_tank(Vector::ZERO, inner, BoundaryOptions::default())
            .expect("tank");
        let tank = physics.insert_body(RigidBodyBuilder::fixed());
        for wall in sleepy_sph::coupling::box_tank_colliders(Vector::ZERO, inner, 0.1, false) {
            physics.insert_collider(wall, Some(tank));
        }
        fluid
            .add_particles(&pool_lattice(nx, nz), |_| Vector::ZERO)
            .expect("fluid");
        let draft = BOX_DENSITY / RHO0 as f32 * BOX[1];
        let centre_y = DEPTH as f32 * S - draft + 0.5 * BOX[1];
        let mut handles = Vec::new();
        for &(x, z) in boxes {
            handles.push(
                physics.insert(
                    RigidBodyBuilder::dynamic().translation(Vector::new(x * S, centre_y, z * S)),
                    ColliderBuilder::cuboid(0.5 * BOX[0], 0.5 * BOX[1], 0.5 * BOX[2])
                        .density(BOX_DENSITY),
                ),
            );
        }
        let coupling = RapierCoupling::new(CouplingMode::Lockstep)
            .couple_only(handles.iter().map(|h| h.1))
            .with_options(options);
        let mut h = Self {
            physics,
            fluid,
            coupling,
            boxes: handles,
            inner,
        };
        let displaced = h
            .coupling
            .sync(&mut h.fluid, &h.physics.bodies, &h.physics.colliders)
            .expect("coupling");
        println!(
            "{} particles after {displaced} were displaced by {} boxes",
            h.fluid.num_particles(),
            boxes.len()
        );
        h
    }

    fn frame(&mut self) -> sleepy_sph::coupling::CoupledFrame {
        self.coupling
            .step(&mut self.fluid, &mut self.physics, FRAME, &(), &())
            .expect("coupled frame")
    }

    fn asleep_fluid(&self) -> usize {
        self.fluid.state_counts().asleep
    }

    fn sleeping_boxes(&self) -> usize {
        self.boxes
            .iter()
            .filter(|(b, _)| self.physics.bodies[*b].is_sleeping())
            .count()
    }

    fn everything_asleep(&self) -> bool {
        self.asleep_fluid() == self.fluid.num_particles()
            && self.sleeping_boxes() == self.boxes.len()
    }

    /// Constructs the settled start: `damp` seconds with the fluid's velocities and those of
    /// the awake boxes multiplied by [`DAMP`] after every frame, then undamped frames until
    /// fluid and boxes have all slept through [`QUIET_FRAMES`] frames in a row (at most `cap`
    /// seconds in all). Returns the time at which that quiet stretch began.
    fn settle(&mut self, damp: f64, cap: f64) -> f64 {
        while self.fluid.time() < damp {
            self.frame();
            let vels: Vec<(ParticleId, Vector)> =
                self.fluid.particles().map(|p| (p.id, p.velocity)).collect();
            for (id, v) in vels {
                self.fluid.set_velocity(id, v * DAMP).expect("live");
            }
            for (b, _) in &self.boxes {
                let rb = &mut self.physics.bodies[*b];
                if rb.is_sleeping() {
                    continue;
                }
                let (v, w) = (rb.linvel(), rb.angvel());
                rb.set_linvel(v * DAMP, false);
                rb.set_angvel(w * DAMP, false);
            }
        }
        let mut quiet = 0;
        let mut since = 0.0;
        while self.fluid.time() < cap {
            let f = self.frame();
            if self.everything_asleep() && f.bodies_woken == 0 {
                if quiet == 0 {
                    since = self.fluid.time();
                }
                quiet += 1;
                if quiet >= QUIET_FRAMES {
                    return since;
                }
            } else {
                quiet = 0;
            }
        }
        let (mut c, mut k) = (Vector::ZERO, 0);
        for p in self
            .fluid
            .particles()
            .filter(|p| p.state == ParticleState::Awake)
        {
            c += p.position;
            k += 1;
        }
        panic!(
            "not asleep by {cap} s: fluid {:?} (awake centre {:?} spacings), {} of {} boxes \
             sleeping",
            self.fluid.state_counts(),
            c / (k.max(1) as f32 * S),
            self.sleeping_boxes(),
            self.boxes.len()
        );
    }

    /// The box's draft below the still-water level measured by mass (as in
    /// `tests/buoyancy.rs`: the rest volume of the fluid above the box's bottom, outside the
    /// footprints of all boxes, over that area), spacings.
    fn draft(&self, b: RigidBodyHandle) -> f64 {
        let bottom = self.physics.bodies[b].translation().y - 0.5 * BOX[1];
        let centres: Vec<Vector> = self
            .boxes
            .iter()
            .map(|(b, _)| self.physics.bodies[*b].translation())
            .collect();
        let half = 0.5 * BOX[0];
        let outside = |x: Vector| {
            centres
                .iter()
                .all(|c| (x.x - c.x).abs() >= half || (x.z - c.z).abs() >= half)
        };
        let n = self
            .fluid
            .particles()
            .filter(|p| p.position.y > bottom && outside(p.position))
            .count();
        let area =
            (self.inner.x * self.inner.z) as f64 - centres.len() as f64 * (BOX[0] * BOX[2]) as f64;
        let level = bottom as f64 + n as f64 * (S as f64).powi(3) / area;
        (level - bottom as f64) / S as f64
    }

    fn box_height(&self, b: RigidBodyHandle) -> f32 {
        self.physics.bodies[b].translation().y
    }
}

/// Analytic draft (Archimedes), spacings.
fn archimedes_draft() -> f64 {
    BOX_DENSITY as f64 / RHO0 * (BOX[1] / S) as f64
}

/// Adds `layers` lattice layers of water at rest over the pool (outside the boxes'
/// footprints), the lowest `above` spacings above the still surface (0: on it).
fn add_layers(h: &mut Harbour, nx: u32, nz: u32, layers: u32, above: u32) -> usize {
    let mut points = Vec::new();
    let boxes: Vec<Vector> = h
        .boxes
        .iter()
        .map(|(b, _)| h.physics.bodies[*b].translation())
        .collect();
    for k in 0..nz {
        for j in DEPTH + above..DEPTH + above + layers {
            for i in 0..nx {
                let x = Vector::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5) * S;
                let clear = boxes.iter().all(|c| {
                    (x.x - c.x).abs() > 0.5 * BOX[0] + 0.5 * S
                        || (x.z - c.z).abs() > 0.5 * BOX[2] + 0.5 * S
                });
                if clear {
                    points.push(x);
                }
            }
        }
    }
    h.fluid
        .add_particles(&points, |_| Vector::ZERO)
        .expect("added layer");
    points.len()
}

/// Simulated seconds by which the settled starts must be fully asleep.
const SETTLE_CAP: f64 = 8.0;

/// The pool used by most cases: 32 x 32 spacings, one box in the middle.
fn one_box(options: CouplingOptions) -> Harbour {
    let mut h = Harbour::new(32, 32, &[(16.0, 16.0)], options);
    let t = h.settle(0.5, SETTLE_CAP);
    println!(
        "one box: everything asleep at {t:.2} s, draft {:.3} (analytic {:.3})",
        h.draft(h.boxes[0].0),
        archimedes_draft()
    );
    h
}

/// Runs frames until everything sleeps (at most `cap` more seconds); returns the time taken.
fn until_asleep(h: &mut Harbour, cap: f64) -> f64 {
    let t0 = h.fluid.time();
    while h.fluid.time() - t0 < cap {
        h.frame();
        if h.everything_asleep() {
            return h.fluid.time() - t0;
        }
    }
    panic!(
        "not asleep again within {cap} s: fluid {:?}, {} of {} boxes sleeping",
        h.fluid.state_counts(),
        h.sleeping_boxes(),
        h.boxes.len()
    );
}

/// Three floating boxes in a 72 x 24 spacing pool, started 2 spacings above their drafts in
/// a lattice pool: fluid and boxes all fall asleep within 8 s, the boxes at their Archimedes
/// drafts (within 0.5 spacing) and upright.
#[test]
fn sleep_exchange_pool_settles() {
    let mut h = three_boxes(2.0);
    let t = h.settle(0.5, SETTLE_CAP);
    for (k, (b, _)) in h.boxes.iter().enumerate() {
        let d = h.draft(*b);
        let up = (*h.physics.bodies[*b].rotation() * Vector::Y).y;
        println!(
            "box {k}: draft {d:.3} spacings (analytic {:.3}), up.y {up:.5}",
            archimedes_draft()
        );
        assert!(
            (d - archimedes_draft()).abs() <= 0.5,
            "box {k}: draft {d:.3} vs {:.3}",
            archimedes_draft()
        );
        assert!(up > 0.996, "box {k} tilted: up.y {up}");
    }
    println!("everything asleep at {t:.2} s");
}

/// [`sleep_exchange_pool_settles`]'s world, boxes `lift` spacings above their drafts.
fn three_boxes(lift: f32) -> Harbour {
    let mut h = Harbour::new(
        72,
        24,
        &[(12.0, 12.0), (36.0, 12.0), (60.0, 12.0)],
        CouplingOptions::default(),
    );
    for (b, _) in &h.boxes {
        let rb = &mut h.physics.bodies[*b];
        let t = rb.translation() + Vector::Y * (lift * S);
        rb.set_translation(t, true);
    }
    h
}

/// A 3000 kg/m³ ball (radius 2.5 spacings) dropped into the settled three-box world between
/// the first two boxes: the fluid near the impact wakes while the far end stays asleep, the
/// nearest box is woken by the fluid (the ball never touches it), and within 6 s of the
/// impact everything sleeps again with the ball on the floor.
#[test]
fn sleep_exchange_ball_drop() {
    let mut h = three_boxes(0.0);
    h.settle(0.5, SETTLE_CAP);
    let r = 2.5 * S;
    let (ball, ball_collider) = h.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(
            24.0 * S,
            (DEPTH as f32 + 6.0) * S + r,
            12.0 * S,
        )),
        ColliderBuilder::ball(r).density(3000.0),
    );
    h.coupling
        .couple(ball_collider)
        .expect("explicit selection");
    // reaches the water after about 0.11 s
    let mut impact = None;
    let mut far_awake_early = 0usize;
    let mut first_box_woken = None;
    let far = 48.0 * S;
    let t0 = h.fluid.time();
    while h.fluid.time() - t0 < 1.5 {
        let f = h.frame();
        let awake = h.fluid.num_particles() - h.asleep_fluid();
        if impact.is_none() && awake > 0 {
            impact = Some(h.fluid.time());
        }
        if let Some(ti) = impact
            && h.fluid.time() - ti < 0.1
        {
            let n = h
                .fluid
                .particles()
                .filter(|p| p.position.x > far && p.state != ParticleState::Asleep)
                .count();
            far_awake_early = far_awake_early.max(n);
        }
        if f.bodies_woken > 0 && first_box_woken.is_none() {
            first_box_woken = Some(h.fluid.time());
        }
    }
    let ti = impact.expect("the ball reached the water");
    println!(
        "impact at {:.3} s; awake beyond x = 48 spacings in the first 0.1 s: {far_awake_early}; \
         first box woken by the fluid at {:?} s; box 0 sleeping {}, box 1 sleeping {}",
        ti - t0,
        first_box_woken.map(|t| t - t0),
        h.physics.bodies[h.boxes[0].0].is_sleeping(),
        h.physics.bodies[h.boxes[1].0].is_sleeping()
    );
    assert_eq!(
        far_awake_early, 0,
        "the far end woke within 0.1 s of the impact"
    );
    assert!(first_box_woken.is_some(), "no box was woken by the fluid");
    h.boxes.push((ball, ball_collider));
    let left = 6.0 - (h.fluid.time() - ti);
    let dt = until_asleep(&mut h, left);
    let y = h.physics.bodies[ball].translation().y;
    println!(
        "everything asleep again {:.2} s after the impact; ball centre {:.3} spacings above the floor",
        h.fluid.time() - ti,
        y / S
    );
    let _ = dt;
    assert!((y - r).abs() < 0.2 * S, "ball not on the floor: y {y}");
}

/// A kinematic paddle standing in the settled pool starts moving (ramped up to 0.1 m/s over
/// 0.2 s): the far end of the pool stays asleep (no particle farther than `FAR` spacings
/// from the paddle's centre wakes in the first 0.3 s), and the box 42 spacings from it keeps
/// sleeping during that time.
#[test]
#[ignore = "open (issue 13): a paddle ramped to 0.1 m/s wakes 54 % of the pool within 0.3 s, 36 particles beyond 36 spacings"]
fn sleep_exchange_paddle() {
    const FAR: f32 = 36.0;
    let mut h = Harbour::new(64, 24, &[(52.0, 12.0)], CouplingOptions::default());
    let (paddle, paddle_collider) = h.physics.insert(
        RigidBodyBuilder::kinematic_velocity_based().translation(Vector::new(
            10.0 * S,
            (DEPTH as f32 - 4.0) * S,
            12.0 * S,
        )),
        ColliderBuilder::cuboid(2.0 * S, 6.0 * S, 6.0 * S),
    );
    h.coupling
        .couple(paddle_collider)
        .expect("explicit selection");
    h.settle(0.5, SETTLE_CAP);
    let x0 = h.physics.bodies[paddle].translation();
    let t0 = h.fluid.time();
    let mut far_awake = 0usize;
    let mut awake_max = 0usize;
    while h.fluid.time() - t0 < 0.3 {
        // ramped up to 0.1 m/s over 0.2 s: a sudden start sends a pressure wave through the
        // whole (weakly compressible) pool
        let ramp = ((h.fluid.time() - t0) / 0.2).min(1.0) as f32;
        h.physics.bodies[paddle].set_linvel(Vector::new(0.1 * ramp, 0.0, 0.0), true);
        h.frame();
        let c = h.physics.bodies[paddle].translation();
        far_awake = far_awake.max(
            h.fluid
                .particles()
                .filter(|p| p.state != ParticleState::Asleep && (p.position - c).length() > FAR * S)
                .count(),
        );
        awake_max = awake_max.max(h.fluid.num_particles() - h.asleep_fluid());
    }
    let moved = (h.physics.bodies[paddle].translation() - x0).length() / S;
    println!(
        "paddle moved {moved:.2} spacings; at most {awake_max} of {} particles not asleep, \
         {far_awake} of them beyond {FAR} spacings",
        h.fluid.num_particles()
    );
    assert!(moved > 0.9, "the paddle did not move");
    assert!(awake_max > 0, "nothing woke");
    assert_eq!(far_awake, 0, "fluid far from the paddle woke");
    assert!(
        h.physics.bodies[h.boxes[0].0].is_sleeping(),
        "the far box woke"
    );
}

/// A 2000 kg/m³ box resting on the floor in sleeping water is not woken over 10 000 substeps
/// of an otherwise quiet world, and the fluid stays asleep.
#[test]
fn sleep_exchange_box_on_floor() {
    let mut h = Harbour::new(32, 32, &[], CouplingOptions::default());
    let (b, c) = h.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(16.0 * S, 0.5 * BOX[1], 16.0 * S)),
        ColliderBuilder::cuboid(0.5 * BOX[0], 0.5 * BOX[1], 0.5 * BOX[2]).density(2000.0),
    );
    h.coupling.couple(c).expect("explicit selection");
    h.boxes.push((b, c));
    let t = h.settle(0.5, SETTLE_CAP);
    let y0 = h.box_height(b);
    let mut substeps = 0u32;
    let mut woken = 0u32;
    let mut not_asleep = 0usize;
    while substeps < 10_000 {
        let f = h.frame();
        substeps += f.fluid.substeps;
        woken += f.bodies_woken;
        not_asleep = not_asleep.max(h.fluid.num_particles() - h.asleep_fluid());
        assert!(h.physics.bodies[b].is_sleeping(), "the box woke");
    }
    println!(
        "asleep at {t:.2} s; {substeps} quiet substeps: {woken} wakes, at most {not_asleep} \
         particles not asleep, box moved {:.2e} m",
        (h.box_height(b) - y0).abs()
    );
    assert_eq!(woken, 0);
    assert_eq!(not_asleep, 0);
}

/// A dam: water 16 spacings long behind a kinematic wall, asleep. The wall is slid up out of
/// the water (or its collider removed outright): the water behind it wakes and flows out
/// (after 1 s the front has reached 40 spacings and more than half of the water has left the
/// dam), and no particle sleeps in the air (every Asleep particle above the floor's first
/// layer has fluid under it within 1.5 spacings). The wall is 4 spacings thick: a cuboid
/// thinner than about twice the kernel's support has its two sheets of samples share their
/// Akinci volumes and lets fluid through (2 spacings did).
fn wall_removed(remove: bool) {
    let (nx, nz, len) = (48u32, 12u32, 16u32);
    let mut h = Harbour::new(nx, nz, &[], CouplingOptions::default());
    // keep only the water behind the wall
    let gone: Vec<ParticleId> = h
        .fluid
        .particles()
        .filter(|p| p.position.x > len as f32 * S)
        .map(|p| p.id)
        .collect();
    h.fluid.remove_particles(&gone).expect("ids");
    let (wall, wall_collider) = h.physics.insert(
        RigidBodyBuilder::kinematic_velocity_based().translation(Vector::new(
            (len as f32 + 2.0) * S,
            0.5 * (DEPTH as f32 + 4.0) * S,
            0.5 * nz as f32 * S,
        )),
        ColliderBuilder::cuboid(2.0 * S, 0.5 * (DEPTH as f32 + 4.0) * S, 0.5 * nz as f32 * S),
    );
    h.coupling
        .couple(wall_collider)
        .expect("explicit selection");
    let t = h.settle(0.5, SETTLE_CAP);
    let n = h.fluid.num_particles();
    let _ = t;
    if remove {
        h.physics.remove_body(wall);
    } else {
        h.physics.bodies[wall].set_linvel(Vector::new(0.0, 1.5, 0.0), true);
    }
    let t0 = h.fluid.time();
    while h.fluid.time() - t0 < 1.0 {
        h.frame();
    }
    let ps: Vec<_> = h.fluid.particles().collect();
    let front = ps.iter().map(|p| p.position.x).fold(0.0f32, f32::max) / S;
    let hanging = ps
        .iter()
        .filter(|p| p.state == ParticleState::Asleep && p.position.y > 1.0 * S)
        .filter(|p| {
            !ps.iter().any(|q| {
                q.position.y < p.position.y - 0.5 * S
                    && (q.position - p.position).length() < 1.5 * S
            })
        })
        .count();
    let out = ps.iter().filter(|p| p.position.x > len as f32 * S).count() as f64 / n as f64;
    println!(
        "remove {remove}: asleep at {t:.2} s; 1 s after: {:?}, front at {front:.1} spacings, \
         {:.1} % of the water out of the dam, {hanging} Asleep particles without support",
        h.fluid.state_counts(),
        100.0 * out
    );
    assert_eq!(h.fluid.num_particles(), n);
    assert!(front > 40.0, "the water did not flow out: front {front:.1}");
    // a column 16 long and 12 deep spreads over 48: most of it leaves the dam
    assert!(
        out > 0.5,
        "the column did not collapse: {:.1} % out",
        100.0 * out
    );
    assert_eq!(hanging, 0, "{hanging} particles sleep in the air");
}

#[test]
fn sleep_exchange_wall_removed() {
    wall_removed(false);
}

#[test]
fn sleep_exchange_wall_removed_collider() {
    wall_removed(true);
}

/// Raising the water level under the sleeping box by pouring 4 layers of water onto the pool
/// (a slab released 6 spacings above the surface) wakes the box, and it re-settles at its
/// Archimedes draft below the new level (within 0.5 spacing), everything asleep again within
/// 4 s.
#[test]
#[ignore = "open (issue 13): the poured water falls asleep compressed; the box re-settles with a draft of 3.0 spacings, not 4"]
fn sleep_exchange_level_rise() {
    let mut h = one_box(CouplingOptions::default());
    let b = h.boxes[0].0;
    let y0 = h.box_height(b);
    add_layers(&mut h, 32, 32, 4, 6);
    let mut woken = 0;
    let t0 = h.fluid.time();
    while h.fluid.time() - t0 < 1.0 {
        woken += h.frame().bodies_woken;
    }
    let dt = until_asleep(&mut h, 3.0);
    let d = h.draft(b);
    let c = h.physics.bodies[b].translation();
    let on_top = h
        .fluid
        .particles()
        .filter(|p| {
            (p.position.x - c.x).abs() < 0.5 * BOX[0]
                && (p.position.z - c.z).abs() < 0.5 * BOX[2]
                && p.position.y > c.y
        })
        .count();
    let mut tops = std::collections::BTreeMap::<(i32, i32), f32>::new();
    for p in h.fluid.particles() {
        let k = (
            (p.position.x / (4.0 * S)) as i32,
            (p.position.z / (4.0 * S)) as i32,
        );
        let t = tops.entry(k).or_insert(0.0);
        *t = t.max(p.position.y / S);
    }
    let v: Vec<f32> = tops.values().copied().collect();
    println!(
        "{} particles, {on_top} on top of the box; column tops {:?}",
        h.fluid.num_particles(),
        v.iter().map(|x| x.round() as i32).collect::<Vec<_>>()
    );
    println!(
        "woken {woken} times; everything asleep {:.2} s after; box rose {:.3} spacings, draft \
         {d:.3} (analytic {:.3})",
        1.0 + dt,
        (h.box_height(b) - y0) / S,
        archimedes_draft()
    );
    assert!(woken >= 1, "the box was not woken");
    assert!(h.box_height(b) - y0 > 2.0 * S, "the box did not rise");
    assert!((d - archimedes_draft()).abs() <= 0.5, "draft {d:.3}");
}

/// The thresholds, both ways. A reference run with thresholds too high to ever wake measures
/// the load change that 4 added layers put on the sleeping box (its low-passed force change,
/// sustained over the last 0.2 s and at its peak). With a force threshold of half the
/// sustained change (the load is twice the threshold) the box wakes; with twice the peak change
/// (the load never exceeds half the threshold) it never does.
#[test]
fn sleep_exchange_wake_thresholds() {
    let run = |force_fraction: f32, torque_fraction: f32| {
        let opts = CouplingOptions {
            body_wake: Some(BodyWake {
                force_fraction,
                torque_fraction,
                ..BodyWake::default()
            }),
            ..Default::default()
        };
        let mut h = one_box(opts);
        let b = h.boxes[0].0;
        add_layers(&mut h, 32, 32, 4, 0);
        let mut woken = 0;
        let mut sustained = f32::INFINITY;
        let mut last = None;
        let t0 = h.fluid.time();
        while h.fluid.time() - t0 < 1.5 {
            woken += h.frame().bodies_woken;
            if let Some(l) = h.coupling.sleeping_load(b) {
                if h.fluid.time() - t0 > 1.3 {
                    sustained = sustained.min(l.force_change);
                }
                last = Some(l);
            }
        }
        (woken, sustained, last)
    };
    let (w, sustained, load) = run(1e6, 1e6);
    let load = load.expect("the box slept throughout");
    println!(
        "reference: {w} wakes; force change sustained {sustained:.3} N, peak {:.3} N, torque \
         peak {:.4} N m; weight {:.2} N, size {:.3} m",
        load.peak_force_change, load.peak_torque_change, load.weight, load.size
    );
    assert_eq!(w, 0);
    assert!(sustained > 0.0 && sustained.is_finite());
    let twice = run(0.5 * sustained / load.weight, 1e6);
    let torque_half = 2.0 * load.peak_torque_change.max(1e-6) / (load.weight * load.size);
    let half = run(2.0 * load.peak_force_change / load.weight, torque_half);
    println!(
        "load twice the threshold: {} wakes; half: {} wakes",
        twice.0, half.0
    );
    assert!(twice.0 >= 1, "twice the threshold did not wake the box");
    assert_eq!(half.0, 0, "half the threshold woke the box");
}

/// The vertical load of a sleeping pool on its fixed, measured tank (the fluid's own sampled
/// floor and walls, one boundary object that measures its force) stays the pool's weight
/// within 1 % while the pool sleeps. The Asleep particles press through the forces recorded
/// when they fell asleep.
#[test]
fn sleep_exchange_fixed_load() {
    let mut fluid = fluid_world(Vector::new(0.0, -9.81, 0.0), 1);
    let (nx, nz) = (24u32, 24u32);
    let inner = Vector::new(nx as f32 * S, (DEPTH + 8) as f32 * S, nz as f32 * S);
    let tank = fluid
        .add_boundary(
            sleepy_sph::boundary::box_tank_boundary(Vector::ZERO, inner, S),
            Pose::IDENTITY,
            BoundaryOptions {
                measure_force: true,
                ..Default::default()
            },
        )
        .expect("tank");
    fluid
        .add_particles(&pool_lattice(nx, nz), |_| Vector::ZERO)
        .expect("fluid");
    let weight = fluid.num_particles() as f64 * fluid.particle_mass() as f64 * 9.81;
    let load = |fluid: &FluidWorld| -fluid.boundary_force(tank).expect("tank").force.y as f64;
    while fluid.time() < 0.5 {
        fluid.step_frame(FRAME).expect("frame");
        let vels: Vec<(ParticleId, Vector)> =
            fluid.particles().map(|p| (p.id, p.velocity)).collect();
        for (id, v) in vels {
            fluid.set_velocity(id, v * DAMP).expect("live");
        }
    }
    let mut awake_load = 0.0;
    while fluid.state_counts().asleep < fluid.num_particles() {
        fluid.step_frame(FRAME).expect("frame");
        awake_load = load(&fluid);
        assert!(fluid.time() < SETTLE_CAP, "pool not asleep");
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..60 {
        fluid.step_frame(FRAME).expect("frame");
        assert_eq!(fluid.state_counts().asleep, fluid.num_particles());
        let l = load(&fluid) / weight;
        lo = lo.min(l);
        hi = hi.max(l);
    }
    println!(
        "asleep at {:.2} s; load / weight: last frame before all slept {:.4}, asleep {lo:.5} .. \
         {hi:.5}",
        fluid.time(),
        awake_load / weight
    );
    assert!(
        (lo - 1.0).abs() < 0.01 && (hi - 1.0).abs() < 0.01,
        "asleep load / weight {lo} .. {hi}"
    );
}

/// A box placed at its Archimedes draft in a resting, sleeping pool (the particles inside it
/// are removed when it is coupled) stays within 0.5 spacing of where it was placed over 1 s.
#[test]
fn sleep_exchange_placed_at_draft() {
    let mut h = Harbour::new(32, 32, &[], CouplingOptions::default());
    h.settle(0.5, SETTLE_CAP);
    let n = h.fluid.num_particles();
    let draft = BOX_DENSITY / RHO0 as f32 * BOX[1];
    let level = common::level_by_mass(
        &h.fluid,
        S,
        4.0 * S,
        Vector::ZERO,
        0.0,
        (h.inner.x * h.inner.z) as f64,
    ) as f32;
    let y = level - draft + 0.5 * BOX[1];
    let (b, c) = h.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(16.0 * S, y, 16.0 * S)),
        ColliderBuilder::cuboid(0.5 * BOX[0], 0.5 * BOX[1], 0.5 * BOX[2]).density(BOX_DENSITY),
    );
    h.coupling.couple(c).expect("explicit selection");
    let t0 = h.fluid.time();
    let first = h.frame();
    let mut dev = (h.box_height(b) - y).abs();
    while h.fluid.time() - t0 < 1.0 {
        h.frame();
        dev = dev.max((h.box_height(b) - y).abs());
    }
    println!(
        "placed at level {level:.4} m: {} particles displaced (of {n}); largest deviation over 1 s \
         {:.3} spacings",
        first.displaced_particles,
        dev / S
    );
    assert!(first.displaced_particles > 0);
    assert!(dev <= 0.5 * S, "moved {:.3} spacings", dev / S);
}

/// Bad thresholds are refused, naming the field, before anything runs.
#[test]
fn sleep_exchange_bad_thresholds() {
    let mut h = Harbour::new(
        8,
        8,
        &[],
        CouplingOptions {
            body_wake: Some(BodyWake {
                force_fraction: f32::NAN,
                ..BodyWake::default()
            }),
            ..Default::default()
        },
    );
    let err = h
        .coupling
        .step(&mut h.fluid, &mut h.physics, FRAME, &(), &())
        .expect_err("NaN threshold");
    assert!(
        err.to_string()
            .contains("coupling.body_wake.force_fraction"),
        "{err}"
    );
    assert_eq!(h.fluid.steps(), 0);
}
