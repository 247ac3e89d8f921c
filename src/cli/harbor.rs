//! The harbour: a settled pool with 20 floating boxes, coupled two-way to Rapier with Rapier's
//! own (default) sleeping, the use case of issue 13 (docs/sleeping.md, "Two sleeping systems:
//! the harbour").
//!
//! - `sleepy-sph bench --scene settled-bodies`: the settled world alone, its coupled substep
//!   timed with sleeping on or off ([`settled_bodies`], the JSON of the other benchmarks plus
//!   the bodies).
//! - `sleepy-sph bench --scene harbor`: a heavy ball dropped into the settled world near four
//!   boxes; the run goes on until fluid and bodies all sleep again, and is repeated from the
//!   same settled state with sleeping off and with sleeping off and a jittered fluid, for the
//!   CPU time and the error of the sleeping result ([`harbor`]).
//!
//! The geometry is fixed in metres; the spacing follows the particle count (0.02 m at the
//! default 200,000 particles, where the water is 15 spacings deep and the boxes 8 spacings
//! tall). Every world is built with `max_substeps_per_frame = 1`, so that one call to
//! [`RapierCoupling::step`] is one coupled substep (Lockstep: one fluid substep, one Rapier
//! step), which lets the settle damp the fluid after every substep and the benchmark time
//! exactly `--steps` substeps.

use super::CliResult;
use super::bench::{BenchOptions, BenchResult, Timed};
use super::corner::{height_map, rms_difference, sleep_name};
use rapier3d::dynamics::{RigidBodyBuilder, RigidBodyHandle};
use rapier3d::geometry::ColliderBuilder;
use rapier3d::pipeline::PhysicsWorld;
use rayon::ThreadPool;
use serde::Serialize;
use sleepy_sph::coupling::{CouplingMode, CouplingOptions, RapierCoupling, box_tank_colliders};
use sleepy_sph::math::Vector;
use sleepy_sph::params::{SleepMode, SolverParams, SpeedOfSound};
use sleepy_sph::stats::{FrameReport, StageTimes};
use sleepy_sph::{FluidWorld, FluidWorldBuilder, ParticleId, SphResult, StateCounts};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Spacing at [`BASE_PARTICLES`], m.
const BASE_SPACING: f32 = 0.02;
/// The particle count the geometry is drawn for (the default of both scenes).
pub const BASE_PARTICLES: usize = 200_000;
/// Distance between neighbouring box centres, along x and z, m.
const PITCH: f32 = 0.54;
/// Boxes along x.
const COLUMNS: usize = 5;
/// Boxes along z.
const ROWS: usize = 4;
/// Water depth, m (15 spacings at the base count).
const DEPTH: f32 = 0.3;
/// Height of the tank walls above the water, m.
const FREEBOARD: f32 = 0.4;
/// Thickness of the tank's Rapier cuboids, m.
const WALL: f32 = 0.1;
/// Box height, m (8 spacings at the base count; rounded to an even number of spacings).
const BOX_HEIGHT: f32 = 0.16;
/// Box density, kg/m³ (draft: half the height).
const BOX_DENSITY: f32 = 500.0;
/// Ball radius, m.
const BALL_RADIUS: f32 = 0.08;
/// Ball density, kg/m³.
const BALL_DENSITY: f32 = 3000.0;
/// Height of the ball's lowest point above the water when it is released, m.
const BALL_DROP: f32 = 0.2;
/// Rest density of the water, kg/m³ (the fluid's default).
const WATER_DENSITY: f32 = 1000.0;
/// The settle damps the fluid's velocities (×0.98 per substep) until this time, s.
const DAMPED_S: f64 = 0.5;
/// The settle with sleeping on ends when fluid and bodies all sleep, at the latest here, s.
const SETTLE_CAP_S: f64 = 4.0;
/// With sleeping off the settle runs undamped for this long after the damping, s.
const OFF_UNDAMPED_S: f64 = 0.1;
/// Interval of the recorded samples, s.
const SAMPLE_S: f64 = 0.05;
/// Jitter of the jittered sleeping-off run, in spacings (the corner dam break's chaos floor
/// uses the same).
const JITTER: f32 = 1e-4;
/// Height-map columns per side.
const MAP_CELLS: usize = 50;
/// A particle this far below the floor, m, has left the tank (a splash over a wall) and is
/// removed, as a game removes what falls out of its world: it would fall for ever, never
/// sleep, and stretch the neighbour grid.
const ESCAPE_DEPTH: f32 = 0.2;

/// CPU time (user + system) from `getrusage(2)`, s: of the process (`RUSAGE_SELF`, 0) or of
/// the calling thread (`RUSAGE_THREAD`, 1). NaN where it cannot be read.
fn rusage_s(who: i32) -> f64 {
    #[cfg(all(target_os = "linux", target_pointer_width = "64"))]
    {
        #[repr(C)]
        #[derive(Default)]
        struct Timeval {
            sec: i64,
            usec: i64,
        }
        #[repr(C)]
        #[derive(Default)]
        struct Rusage {
            utime: Timeval,
            stime: Timeval,
            rest: [i64; 14],
        }
        unsafe extern "C" {
            fn getrusage(who: i32, usage: *mut Rusage) -> i32;
        }
        let mut u = Rusage::default();
        // SAFETY: on 64-bit Linux `struct rusage` is two `struct timeval` (two longs each)
        // followed by 14 longs, which is `Rusage`; getrusage writes only into it, and `u`
        // outlives the call.
        let rc = unsafe { getrusage(who, &mut u) };
        if rc != 0 {
            return f64::NAN;
        }
        let t = |v: &Timeval| v.sec as f64 + v.usec as f64 * 1e-6;
        t(&u.utime) + t(&u.stime)
    }
    #[cfg(not(all(target_os = "linux", target_pointer_width = "64")))]
    {
        let _ = who;
        f64::NAN
    }
}

/// CPU time of this process, s.
fn process_cpu_s() -> f64 {
    rusage_s(0)
}

/// CPU time of a run that is driven from the calling thread on `pool`: the calling thread's
/// (Rapier, the coupling) and every worker's of the pool (the fluid), s.
fn run_cpu_s(pool: &ThreadPool) -> f64 {
    rusage_s(1) + pool.broadcast(|_| rusage_s(1)).iter().sum::<f64>()
}

/// The harbour's geometry at a particle count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Layout {
    /// Particle spacing, m.
    pub spacing: f32,
    /// Inner size of the tank's floor (x, z) and the still-water level (y) of the lattice, m.
    pub size: Vector,
    /// Half extents of a box, m.
    pub box_half: Vector,
}

impl Layout {
    /// The geometry for about `particles` fluid particles.
    pub fn new(particles: usize) -> Self {
        let s = BASE_SPACING * (BASE_PARTICLES as f32 / particles.max(1) as f32).cbrt();
        let layers = (DEPTH / s + 1e-3).floor().max(1.0);
        let h = 2.0 * (0.5 * BOX_HEIGHT / s).round().max(1.0) * s;
        Self {
            spacing: s,
            size: Vector::new(COLUMNS as f32 * PITCH, layers * s, ROWS as f32 * PITCH),
            box_half: Vector::new(h, 0.5 * h, h),
        }
    }

    /// Archimedes' draft of a box, m.
    fn draft(&self) -> f32 {
        2.0 * self.box_half.y * BOX_DENSITY / WATER_DENSITY
    }

    /// The boxes' centres, at their drafts, on a `COLUMNS × ROWS` grid; their faces lie on
    /// lattice planes (multiples of the spacing).
    fn box_centres(&self) -> Vec<Vector> {
        let s = self.spacing;
        let y = self.size.y - self.draft() + self.box_half.y;
        let on_lattice = |x: f32| (x / s).floor() * s;
        (0..ROWS)
            .flat_map(|k| {
                (0..COLUMNS).map(move |i| {
                    Vector::new(
                        on_lattice((i as f32 + 0.5) * PITCH),
                        y,
                        on_lattice((k as f32 + 0.5) * PITCH),
                    )
                })
            })
            .collect()
    }

    /// The water: the lattice of the pool up to the still-water level, without the points
    /// inside a box (grown by 0.4 spacing, so that no point is closer to a face than the half
    /// spacing a lattice keeps from its walls).
    fn water(&self) -> Vec<Vector> {
        let s = self.spacing;
        let n = |e: f32| (e / s + 1e-3).floor() as usize;
        let (nx, ny, nz) = (n(self.size.x), n(self.size.y), n(self.size.z));
        let boxes = self.box_centres();
        let reach = self.box_half + Vector::splat(0.4 * s);
        let mut points = Vec::with_capacity(nx * ny * nz);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let p = Vector::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5) * s;
                    let inside = boxes.iter().any(|c| {
                        let d = (p - *c).abs();
                        d.x < reach.x && d.y < reach.y && d.z < reach.z
                    });
                    if !inside {
                        points.push(p);
                    }
                }
            }
        }
        points
    }

    /// Where the ball is released: above the meeting point of the gaps between four boxes
    /// (the middle of the pool), its lowest point [`BALL_DROP`] above the water.
    fn ball_start(&self) -> Vector {
        Vector::new(
            3.0 * PITCH,
            self.size.y + BALL_DROP + BALL_RADIUS,
            2.0 * PITCH,
        )
    }

    /// Speed of sound: ten times the free-fall speed over the water depth, m/s.
    fn speed_of_sound(&self) -> f32 {
        10.0 * (2.0 * 9.81 * self.size.y).sqrt()
    }
}

/// A harbour world: the fluid, Rapier and their coupling.
struct Harbour {
    layout: Layout,
    fluid: FluidWorld,
    physics: PhysicsWorld,
    coupling: RapierCoupling,
    boxes: Vec<RigidBodyHandle>,
    ball: Option<RigidBodyHandle>,
    /// The fluid's own pool, if it has one (the harbour runs measure its CPU time).
    pool: Option<Arc<ThreadPool>>,
}

/// The fluid's builder for a layout: spacing, fixed speed of sound, one substep per frame.
fn fluid_builder(
    layout: &Layout,
    sleep: SleepMode,
    solver: SolverParams,
    pool: Option<Arc<ThreadPool>>,
) -> FluidWorldBuilder {
    let b = FluidWorldBuilder::new()
        .spacing(layout.spacing)
        .speed_of_sound(SpeedOfSound::Fixed(layout.speed_of_sound()))
        .solver(SolverParams {
            max_substeps_per_frame: 1,
            ..solver
        })
        .sleep(sleep);
    match pool {
        Some(p) => b.thread_pool(p),
        None => b,
    }
}

/// Makes a body unable to sleep (and wakes it): the sleeping-off runs.
fn never_sleep(physics: &mut PhysicsWorld, h: RigidBodyHandle) {
    physics.wake_up(h, true);
    if let Some(rb) = physics.bodies.get_mut(h) {
        let a = rb.activation_mut();
        a.normalized_linear_threshold = -1.0;
        a.angular_threshold = -1.0;
    }
}

impl Harbour {
    /// The harbour as built: the water lattice at rest, the boxes at their drafts, the tank
    /// as fixed Rapier cuboids, everything coupled. With sleeping off the bodies cannot sleep
    /// in Rapier either; otherwise Rapier's default sleeping is on.
    fn build(
        layout: Layout,
        sleep: SleepMode,
        solver: SolverParams,
        pool: Option<Arc<ThreadPool>>,
    ) -> SphResult<Self> {
        let mut fluid = fluid_builder(&layout, sleep, solver, pool.clone()).build()?;
        fluid.add_particles(&layout.water(), |_| Vector::ZERO)?;
        let mut physics = PhysicsWorld::default();
        let tank = physics.insert_body(RigidBodyBuilder::fixed());
        let top = Vector::new(layout.size.x, layout.size.y + FREEBOARD, layout.size.z);
        for wall in box_tank_colliders(Vector::ZERO, top, WALL, false) {
            physics.insert_collider(wall, Some(tank));
        }
        let hb = layout.box_half;
        let boxes = layout
            .box_centres()
            .into_iter()
            .map(|c| {
                let body = RigidBodyBuilder::dynamic().translation(c);
                let body = if sleep == SleepMode::Off {
                    body.can_sleep(false)
                } else {
                    body
                };
                let collider = ColliderBuilder::cuboid(hb.x, hb.y, hb.z).density(BOX_DENSITY);
                physics.insert(body, collider).0
            })
            .collect();
        Ok(Self {
            layout,
            fluid,
            physics,
            coupling: RapierCoupling::new(CouplingMode::Lockstep),
            boxes,
            ball: None,
            pool,
        })
    }

    /// A world with sleeping off from a saved state: the fluid's positions and velocities
    /// (moved by `jitter` spacings, see [`jittered`]) and a Rapier world saved as JSON, whose
    /// bodies are woken and may not sleep. The coupling does not displace fluid: the saved
    /// fluid already stands around the bodies (settled against them, closer to their faces
    /// than a newly placed body's displacement gap), and every particle of it is kept.
    #[allow(clippy::too_many_arguments)]
    fn from_state(
        layout: Layout,
        solver: SolverParams,
        positions: &[Vector],
        velocities: &[Vector],
        physics_json: &str,
        boxes: &[RigidBodyHandle],
        jitter: f32,
        pool: Arc<ThreadPool>,
    ) -> Result<Self, Box<dyn std::error::Error + Send + Sync>> {
        let mut fluid =
            fluid_builder(&layout, SleepMode::Off, solver, Some(pool.clone())).build()?;
        let points = jittered(positions, jitter * layout.spacing);
        fluid.add_particles(&points, |k| velocities[k])?;
        let mut physics: PhysicsWorld = serde_json::from_str(physics_json)?;
        for &b in boxes {
            never_sleep(&mut physics, b);
        }
        Ok(Self {
            layout,
            fluid,
            physics,
            coupling: RapierCoupling::new(CouplingMode::Lockstep).with_options(CouplingOptions {
                displace_fluid: false,
                ..CouplingOptions::default()
            }),
            boxes: boxes.to_vec(),
            ball: None,
            pool: Some(pool),
        })
    }

    /// One coupled substep of at most `max_dt` (the fluid substep and Rapier's step).
    fn substep(&mut self, max_dt: f32) -> SphResult<FrameReport> {
        let f = self
            .coupling
            .step(&mut self.fluid, &mut self.physics, max_dt, &(), &())?;
        Ok(f.fluid)
    }

    /// Coupled substeps until the fluid's clock reaches `t`.
    fn advance_to(&mut self, t: f64) -> SphResult<u64> {
        let mut n = 0;
        while self.fluid.time() < t - 1e-7 {
            self.substep((t - self.fluid.time()) as f32)?;
            n += 1;
        }
        Ok(n)
    }

    /// The dynamic bodies (boxes, and the ball once dropped).
    fn dynamic(&self) -> impl Iterator<Item = RigidBodyHandle> + '_ {
        self.boxes.iter().copied().chain(self.ball)
    }

    /// Dynamic bodies that sleep in Rapier.
    fn sleeping_bodies(&self) -> usize {
        self.dynamic()
            .filter(|&h| self.physics.bodies[h].is_sleeping())
            .count()
    }

    /// Boxes awake in Rapier.
    fn awake_boxes(&self) -> usize {
        self.boxes
            .iter()
            .filter(|&&h| !self.physics.bodies[h].is_sleeping())
            .count()
    }

    /// Every fluid particle Asleep and every dynamic body asleep in Rapier.
    fn all_asleep(&self) -> bool {
        self.fluid.state_counts().asleep == self.fluid.num_particles()
            && self.sleeping_bodies() == self.dynamic().count()
    }

    /// Removes the particles that have left the tank (below [`ESCAPE_DEPTH`] under the
    /// floor); returns how many.
    fn remove_escaped(&mut self) -> SphResult<usize> {
        let gone: Vec<ParticleId> = self
            .fluid
            .particles()
            .filter(|p| p.position.y < -ESCAPE_DEPTH)
            .map(|p| p.id)
            .collect();
        if !gone.is_empty() {
            self.fluid.remove_particles(&gone)?;
        }
        Ok(gone.len())
    }

    /// Releases the ball at [`Layout::ball_start`], at rest (coupled at the next substep).
    fn drop_ball(&mut self) {
        let can_sleep = *self.fluid.sleep_mode() != SleepMode::Off;
        let body = RigidBodyBuilder::dynamic()
            .translation(self.layout.ball_start())
            .can_sleep(can_sleep);
        let collider = ColliderBuilder::ball(BALL_RADIUS).density(BALL_DENSITY);
        self.ball = Some(self.physics.insert(body, collider).0);
    }

    /// Positions of the boxes' centres, m.
    fn box_positions(&self) -> Vec<[f32; 3]> {
        self.boxes
            .iter()
            .map(|&h| self.physics.bodies[h].translation().to_array())
            .collect()
    }

    /// The free-surface height map over the tank's floor (spacings).
    fn height_map(&self) -> Vec<f32> {
        let hi = (self.layout.size.x, self.layout.size.z);
        height_map(&self.fluid, (0.0, 0.0), hi, MAP_CELLS)
    }

    /// The CPU time of the runs on this world so far, s: the calling thread and the fluid's
    /// own pool ([`run_cpu_s`]), or the whole process without one.
    fn cpu_s(&self) -> f64 {
        match &self.pool {
            Some(p) => run_cpu_s(p),
            None => process_cpu_s(),
        }
    }
}

/// The positions moved by up to `amplitude` along each axis, by a fixed pseudo-random
/// sequence of the index (SplitMix64's output function), the same on every machine.
fn jittered(positions: &[Vector], amplitude: f32) -> Vec<Vector> {
    if amplitude == 0.0 {
        return positions.to_vec();
    }
    let unit = |n: u64| {
        let mut z = n.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    };
    positions
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let k = 3 * k as u64;
            *p + Vector::new(unit(k), unit(k + 1), unit(k + 2)) * amplitude
        })
        .collect()
}

/// One recorded sample of a run: the state after the substep that reached `t`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time, s (since the start of the settle, or since the ball's release in an event run).
    pub t: f64,
    /// Fluid woken: (Awake + Intermediate) / particles.
    pub woken_fraction: f64,
    /// Awake particles.
    pub awake: usize,
    /// Intermediate particles.
    pub intermediate: usize,
    /// Dynamic bodies (boxes and ball) awake in Rapier.
    pub awake_bodies: usize,
    /// Boxes awake in Rapier.
    pub awake_boxes: usize,
}

impl Sample {
    fn of(h: &Harbour, t: f64) -> Self {
        let StateCounts {
            awake,
            intermediate,
            ..
        } = h.fluid.state_counts();
        let n = h.fluid.num_particles().max(1) as f64;
        Self {
            t,
            woken_fraction: (awake + intermediate) as f64 / n,
            awake,
            intermediate,
            awake_bodies: h.dynamic().count() - h.sleeping_bodies(),
            awake_boxes: h.awake_boxes(),
        }
    }
}

/// What the untimed settle did.
#[derive(Debug, Clone, Serialize)]
pub struct Settle {
    /// Fluid particles as built.
    pub particles_built: usize,
    /// Fluid particles at the end (fewer if the coupling removed particles that a collider
    /// occupies, or particles left the tank).
    pub particles: usize,
    /// Particles removed because they left the tank ([`ESCAPE_DEPTH`]).
    pub escaped: usize,
    /// Simulated seconds of the settle (damped and undamped).
    pub settle_s: f64,
    /// Of which with the fluid's velocities damped.
    pub damped_s: f64,
    /// Fluid and bodies all asleep at its end (always false with sleeping off).
    pub settled: bool,
    /// Coupled substeps.
    pub substeps: u64,
    /// Wall time, s.
    pub wall_s: f64,
    /// CPU time, s.
    pub cpu_s: f64,
    /// Every [`SAMPLE_S`].
    pub samples: Vec<Sample>,
}

/// The untimed settle: the fluid's velocities multiplied by 0.98 after every coupled substep
/// until [`DAMPED_S`], then undamped substeps until fluid and bodies all sleep (sleeping on,
/// at most until [`SETTLE_CAP_S`]) or for [`OFF_UNDAMPED_S`] (sleeping off).
fn settle(h: &mut Harbour) -> SphResult<Settle> {
    let sleeping = *h.fluid.sleep_mode() != SleepMode::Off;
    let (cpu0, wall0) = (h.cpu_s(), Instant::now());
    let mut out = Settle {
        particles_built: h.fluid.num_particles(),
        particles: 0,
        escaped: 0,
        settle_s: 0.0,
        damped_s: DAMPED_S,
        settled: false,
        substeps: 0,
        wall_s: 0.0,
        cpu_s: 0.0,
        samples: Vec::new(),
    };
    let cap = if sleeping {
        SETTLE_CAP_S
    } else {
        DAMPED_S + OFF_UNDAMPED_S
    };
    let mut next_sample = SAMPLE_S;
    while h.fluid.time() < cap - 1e-7 {
        let t = h.fluid.time();
        let stop = if t < DAMPED_S - 1e-7 { DAMPED_S } else { cap };
        h.substep((stop.min(next_sample) - t) as f32)?;
        out.substeps += 1;
        let t = h.fluid.time();
        if t <= DAMPED_S + 1e-7 {
            // collected anew each time: the coupling may remove particles a collider occupies
            let damped: Vec<(ParticleId, Vector)> = h
                .fluid
                .particles()
                .map(|p| (p.id, p.velocity * 0.98))
                .collect();
            for (id, v) in damped {
                h.fluid.set_velocity(id, v)?;
            }
        }
        if t >= next_sample - 1e-7 {
            out.escaped += h.remove_escaped()?;
            out.samples.push(Sample::of(h, t));
            next_sample += SAMPLE_S;
        }
        if sleeping && t > DAMPED_S + 1e-7 && h.all_asleep() {
            out.settled = true;
            break;
        }
    }
    out.settle_s = h.fluid.time();
    out.particles = h.fluid.num_particles();
    out.wall_s = wall0.elapsed().as_secs_f64();
    out.cpu_s = h.cpu_s() - cpu0;
    Ok(out)
}

/// What `sleepy-sph bench --scene settled-bodies` measured: the JSON of the other benchmarks
/// and the bodies, the settle and the CPU time.
#[derive(Debug, Clone, Serialize)]
pub struct SettledBodiesResult {
    /// The figures every benchmark reports (`step_time_s` is wall time).
    #[serde(flatten)]
    pub bench: BenchResult,
    /// Dynamic bodies (the boxes).
    pub bodies: usize,
    /// Of which asleep in Rapier after the timed steps.
    pub sleeping_bodies: usize,
    /// CPU time of the timed steps (whole process, getrusage), s.
    pub cpu_s: f64,
    /// CPU time per timed step, s.
    pub cpu_step_time_s: f64,
    /// Fluid and bodies all asleep when the timing started.
    pub settled: bool,
    /// Wall time of the untimed settle, s.
    pub settle_wall_s: f64,
}

/// `sleepy-sph bench --scene settled-bodies`: builds the harbour without the ball, settles it
/// (untimed, [`settle`]), then times `opts.steps` coupled substeps on the current rayon pool.
pub fn settled_bodies(opts: &BenchOptions) -> SphResult<SettledBodiesResult> {
    let layout = Layout::new(opts.particles);
    let mut h = Harbour::build(layout, opts.sleep, opts.solver, None)?;
    let settled = settle(&mut h)?;
    let t_sim0 = h.fluid.time();
    let mut times = StageTimes::default();
    let mut rebuilds = 0u32;
    let mut processed = 0usize;
    let cpu0 = process_cpu_s();
    let start = Instant::now();
    for _ in 0..opts.steps {
        let r = h.substep(1.0)?;
        times.add(&r.times);
        rebuilds += r.neighbor_rebuilds;
        let c = h.fluid.state_counts();
        processed += c.awake + c.intermediate;
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = process_cpu_s() - cpu0;
    let timed = Timed {
        times,
        rebuilds,
        processed,
        wall,
        simulated: h.fluid.time() - t_sim0,
    };
    let bench = BenchResult::measured(
        "settled-bodies".into(),
        &h.fluid,
        opts,
        &timed,
        settled.settle_s,
    );
    Ok(SettledBodiesResult {
        bench,
        bodies: h.boxes.len(),
        sleeping_bodies: h.sleeping_bodies(),
        cpu_s: cpu,
        cpu_step_time_s: cpu / opts.steps.max(1) as f64,
        settled: settled.settled,
        settle_wall_s: settled.wall_s,
    })
}

/// One event run of the harbour: from the ball's release to its end.
#[derive(Debug, Clone, Serialize)]
pub struct EventRun {
    /// Sleeping mode of the fluid (`off`: Rapier's bodies may not sleep either).
    pub sleep: String,
    /// Jitter of the fluid's start, spacings.
    pub jitter: f32,
    /// Worker threads of the fluid.
    pub threads: usize,
    /// Fluid particles at the end.
    pub particles: usize,
    /// Particles removed because they left the tank (a splash over a wall, [`ESCAPE_DEPTH`]).
    pub escaped: usize,
    /// CPU time of the run (its thread and its fluid's workers, getrusage), s.
    pub cpu_s: f64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Coupled substeps.
    pub substeps: u64,
    /// Simulated seconds since the release.
    pub simulated_s: f64,
    /// Time since the release at which fluid and bodies all slept again (sleeping runs;
    /// `None` if they did not by the cap).
    pub asleep_again_s: Option<f64>,
    /// Every [`SAMPLE_S`] since the release.
    pub samples: Vec<Sample>,
    /// Boxes' centres at the end, m.
    pub boxes: Vec<[f32; 3]>,
    /// Ball's centre at the end, m.
    pub ball: [f32; 3],
    /// Free-surface height map at the end (`MAP_CELLS` × `MAP_CELLS` columns over the floor,
    /// spacings).
    pub height_map: Vec<f32>,
    /// Mean density error at the end.
    pub density_error_mean: f32,
    /// Max density error at the end.
    pub density_error_max: f32,
}

/// How long an event run goes on after the release.
#[derive(Debug, Clone, Copy)]
enum EventEnd {
    /// Until fluid and bodies all sleep (checked every [`SAMPLE_S`]), at most this long, s.
    AsleepOrCap(f64),
    /// Exactly this long, s.
    For(f64),
}

/// Drops the ball into the world and runs it (see [`EventEnd`]), recording every
/// [`SAMPLE_S`] and measuring the CPU time of the whole run; `progress` labels a line on
/// stderr per simulated 0.5 s.
fn run_event(h: &mut Harbour, end: EventEnd, jitter: f32, progress: &str) -> SphResult<EventRun> {
    let (cpu0, wall0) = (h.cpu_s(), Instant::now());
    let t0 = h.fluid.time();
    h.drop_ball();
    let mut samples = Vec::new();
    let mut substeps = 0;
    let mut asleep_again = None;
    let mut escaped = 0;
    let limit = match end {
        EventEnd::AsleepOrCap(c) | EventEnd::For(c) => c,
    };
    let n_samples = (limit / SAMPLE_S - 1e-6).ceil().max(1.0) as u64;
    for k in 1..=n_samples {
        let t = (k as f64 * SAMPLE_S).min(limit);
        substeps += h.advance_to(t0 + t)?;
        escaped += h.remove_escaped()?;
        samples.push(Sample::of(h, t));
        if k % 10 == 0 && !progress.is_empty() {
            let s = samples.last().unwrap();
            eprintln!(
                "{progress}: t {t:.2} s  woken {:.1} %  awake bodies {}  cpu {:.0} s",
                100.0 * s.woken_fraction,
                s.awake_bodies,
                h.cpu_s() - cpu0
            );
        }
        if matches!(end, EventEnd::AsleepOrCap(_)) && h.all_asleep() {
            asleep_again = Some(t);
            break;
        }
    }
    let cpu_s = h.cpu_s() - cpu0;
    let wall_s = wall0.elapsed().as_secs_f64();
    let err = h.fluid.density_error();
    let ball = h.ball.expect("dropped above");
    Ok(EventRun {
        sleep: sleep_name(h.fluid.sleep_mode()).into(),
        jitter,
        threads: h
            .pool
            .as_ref()
            .map_or(rayon::current_num_threads(), |p| p.current_num_threads()),
        particles: h.fluid.num_particles(),
        escaped,
        cpu_s,
        wall_s,
        substeps,
        simulated_s: h.fluid.time() - t0,
        asleep_again_s: asleep_again,
        samples,
        boxes: h.box_positions(),
        ball: h.physics.bodies[ball].translation().to_array(),
        height_map: h.height_map(),
        density_error_mean: err.mean,
        density_error_max: err.max,
    })
}

/// How far apart two runs ended, in spacings.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Difference {
    /// Largest distance between a box's two end positions.
    pub box_max: f64,
    /// RMS over the boxes of that distance.
    pub box_rms: f64,
    /// Distance between the ball's two end positions.
    pub ball: f64,
    /// RMS difference of the end height maps.
    pub height_rms: f64,
    /// Largest difference of a column of the end height maps.
    pub height_max: f64,
}

impl Difference {
    fn between(a: &EventRun, b: &EventRun, spacing: f32) -> Self {
        let dist = |p: &[f32; 3], q: &[f32; 3]| {
            let d: f64 = p.iter().zip(q).map(|(x, y)| ((x - y) as f64).powi(2)).sum();
            d.sqrt() / spacing as f64
        };
        let boxes: Vec<f64> = a
            .boxes
            .iter()
            .zip(&b.boxes)
            .map(|(p, q)| dist(p, q))
            .collect();
        let n = boxes.len().max(1) as f64;
        Self {
            box_max: boxes.iter().copied().fold(0.0, f64::max),
            box_rms: (boxes.iter().map(|d| d * d).sum::<f64>() / n).sqrt(),
            ball: dist(&a.ball, &b.ball),
            height_rms: rms_difference(&a.height_map, &b.height_map),
            height_max: a
                .height_map
                .iter()
                .zip(&b.height_map)
                .map(|(x, y)| (x - y).abs() as f64)
                .fold(0.0, f64::max),
        }
    }
}

/// What `sleepy-sph bench --scene harbor` measured (the JSON of `--out`).
#[derive(Debug, Clone, Serialize)]
pub struct HarborResult {
    /// The geometry.
    pub layout: Layout,
    /// Fluid particles.
    pub particles: usize,
    /// Boundary samples after the ball was coupled (sleeping run).
    pub boundary_particles: usize,
    /// Boxes.
    pub boxes: usize,
    /// Speed of sound, m/s.
    pub speed_of_sound: f32,
    /// Instruction set of the neighbour loops.
    pub simd: &'static str,
    /// The settle the three runs start from (sleeping on).
    pub settle: Settle,
    /// The cap of the sleeping run, s after the release.
    pub cap_s: f64,
    /// The sleeping run.
    pub sleeping: EventRun,
    /// The sleeping-off runs and the comparison (absent with `--sleeping-only`).
    #[serde(flatten)]
    pub reference: Option<Reference>,
}

/// The same event with sleeping off, and the sleeping run judged against it.
#[derive(Debug, Clone, Serialize)]
pub struct Reference {
    /// The same event from the same settled state with sleeping off, as long as the sleeping
    /// run.
    pub off: EventRun,
    /// The same with the fluid's start jittered by [`JITTER`] spacings.
    pub off_jitter: EventRun,
    /// The two sleeping-off runs ran at the same time, one thread each.
    pub off_runs_concurrent: bool,
    /// CPU time of the sleeping-off run / the sleeping run's.
    pub cpu_ratio: f64,
    /// CPU time of the jittered sleeping-off run / the sleeping run's.
    pub cpu_ratio_jitter: f64,
    /// The sleeping run's end against the sleeping-off run's.
    pub error: Difference,
    /// The jittered sleeping-off run's end against the sleeping-off run's: the spread the
    /// error is judged against.
    pub spread: Difference,
}

/// Options of `sleepy-sph bench --scene harbor`.
#[derive(Debug, Clone)]
pub struct HarborOptions {
    /// Approximate fluid particles.
    pub particles: usize,
    /// Sleeping mode of the sleeping run (adaptive or paper).
    pub sleep: SleepMode,
    /// Solver parameters.
    pub solver: SolverParams,
    /// Cap of the sleeping run, simulated s after the release.
    pub cap_s: f64,
    /// Worker threads of the settle and the sleeping run; with 2 or more the two
    /// sleeping-off runs run at the same time, one thread each, otherwise one after the
    /// other on this many.
    pub threads: usize,
    /// Also write the whole result as JSON here.
    pub out: Option<PathBuf>,
    /// Stop after the sleeping run: no sleeping-off runs, no comparison.
    pub sleeping_only: bool,
}

type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// A rayon pool of `n` threads.
fn pool(n: usize) -> Result<Arc<ThreadPool>, BoxError> {
    Ok(Arc::new(
        rayon::ThreadPoolBuilder::new().num_threads(n).build()?,
    ))
}

/// Runs the harbour: settle (sleeping on), the ball's release with sleeping on until all
/// sleeps again (or the cap), then the same event from the same settled state with sleeping
/// off and with sleeping off and jitter, as long as the sleeping run.
fn run_harbor(opts: &HarborOptions) -> Result<HarborResult, BoxError> {
    let layout = Layout::new(opts.particles);
    let threads = opts.threads.max(1);
    let mut h = Harbour::build(layout, opts.sleep, opts.solver, Some(pool(threads)?))?;
    eprintln!(
        "harbor: {} particles, spacing {:.4} m, {} boxes, sleeping {}; settling",
        h.fluid.num_particles(),
        layout.spacing,
        h.boxes.len(),
        super::sleep_text(&opts.sleep)
    );
    let settled = settle(&mut h)?;
    eprintln!(
        "harbor: settle {:.2} s simulated (all asleep: {}), {:.0} s CPU",
        settled.settle_s, settled.settled, settled.cpu_s
    );
    let positions: Vec<Vector> = h.fluid.particles().map(|p| p.position).collect();
    let velocities: Vec<Vector> = h.fluid.particles().map(|p| p.velocity).collect();
    let physics_json = serde_json::to_string(&h.physics)?;
    let sleeping = run_event(&mut h, EventEnd::AsleepOrCap(opts.cap_s), 0.0, "sleeping")?;
    eprintln!(
        "harbor: sleeping run {:.2} s simulated, asleep again: {:?}, {:.0} s CPU",
        sleeping.simulated_s, sleeping.asleep_again_s, sleeping.cpu_s
    );
    let particles = h.fluid.num_particles();
    let boundary_particles = h.fluid.num_boundary_particles();
    let speed_of_sound = h.fluid.speed_of_sound().unwrap_or(0.0);
    let simd = h.fluid.simd_in_use();
    let boxes = h.boxes.clone();
    drop(h);

    let result = |reference| HarborResult {
        layout,
        particles,
        boundary_particles,
        boxes: boxes.len(),
        speed_of_sound,
        simd,
        settle: settled.clone(),
        cap_s: opts.cap_s,
        sleeping: sleeping.clone(),
        reference,
    };
    if opts.sleeping_only {
        return Ok(result(None));
    }
    let duration = sleeping.simulated_s;
    let off_run = |jitter: f32, threads: usize| -> Result<EventRun, BoxError> {
        let mut w = Harbour::from_state(
            layout,
            opts.solver,
            &positions,
            &velocities,
            &physics_json,
            &boxes,
            jitter,
            pool(threads)?,
        )?;
        let label = if jitter > 0.0 { "off, jitter" } else { "off" };
        Ok(run_event(&mut w, EventEnd::For(duration), jitter, label)?)
    };
    let concurrent = threads >= 2;
    let (off, off_jitter) = if concurrent {
        std::thread::scope(|scope| {
            let a = scope.spawn(|| off_run(0.0, 1));
            let b = scope.spawn(|| off_run(JITTER, 1));
            let a = a.join().map_err(|_| "the sleeping-off run panicked")?;
            let b = b
                .join()
                .map_err(|_| "the jittered sleeping-off run panicked")?;
            Ok::<_, BoxError>((a?, b?))
        })?
    } else {
        (off_run(0.0, threads)?, off_run(JITTER, threads)?)
    };
    let s = layout.spacing;
    Ok(result(Some(Reference {
        cpu_ratio: off.cpu_s / sleeping.cpu_s,
        cpu_ratio_jitter: off_jitter.cpu_s / sleeping.cpu_s,
        error: Difference::between(&sleeping, &off, s),
        spread: Difference::between(&off_jitter, &off, s),
        off,
        off_jitter,
        off_runs_concurrent: concurrent,
    })))
}

/// `sleepy-sph bench --scene harbor`: runs [`run_harbor`], writes the whole result to `--out`
/// (JSON) if given and prints a summary as one JSON object.
pub fn harbor(opts: &HarborOptions) -> CliResult {
    opts.solver.validate()?;
    if opts.particles == 0 {
        return Err("--particles must be at least 1".into());
    }
    if !(opts.cap_s.is_finite() && opts.cap_s > 0.0) {
        return Err(format!("--until must be positive, got {}", opts.cap_s).into());
    }
    if opts.sleep == SleepMode::Off {
        return Err("the harbor's sleeping run needs a sleeping mode".into());
    }
    let r = run_harbor(opts).map_err(|e| e.to_string())?;
    let text = serde_json::to_string(&r)?;
    if let Some(path) = &opts.out {
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, &text).map_err(|e| format!("--out {}: {e}", path.display()))?;
        std::fs::rename(&tmp, path).map_err(|e| format!("--out {}: {e}", path.display()))?;
    }
    let woken_max = r
        .sleeping
        .samples
        .iter()
        .map(|s| s.woken_fraction)
        .fold(0.0, f64::max);
    let mut summary = serde_json::json!({
        "scene": "harbor",
        "sleep": r.sleeping.sleep,
        "particles": r.particles,
        "spacing": r.layout.spacing,
        "boxes": r.boxes,
        "settle_s": r.settle.settle_s,
        "settled": r.settle.settled,
        "asleep_again_s": r.sleeping.asleep_again_s,
        "event_s": r.sleeping.simulated_s,
        "woken_fraction_max": woken_max,
        "cpu_sleeping_s": r.sleeping.cpu_s,
        "threads": r.sleeping.threads,
    });
    if let Some(f) = &r.reference {
        let extra = serde_json::json!({
            "cpu_off_s": f.off.cpu_s,
            "cpu_off_jitter_s": f.off_jitter.cpu_s,
            "cpu_ratio": f.cpu_ratio,
            "cpu_ratio_jitter": f.cpu_ratio_jitter,
            "escaped": [r.settle.escaped, r.sleeping.escaped, f.off.escaped, f.off_jitter.escaped],
            "off_runs_concurrent": f.off_runs_concurrent,
            "error": f.error,
            "spread": f.spread,
        });
        if let (Some(m), serde_json::Value::Object(e)) = (summary.as_object_mut(), extra) {
            m.extend(e);
        }
    } else if let Some(m) = summary.as_object_mut() {
        m.insert(
            "escaped".into(),
            serde_json::json!([r.settle.escaped, r.sleeping.escaped]),
        );
    }
    println!("{summary}");
    Ok(())
}
