//! sleepy-sph against salva3d 0.11 (DFSPH), side by side in one run: the same dam break and the
//! same floating box in both libraries (docs/peers.md).
//!
//! ```text
//! cargo run --release --features salva --example compare_salva -- --repeat 3 --out peers.json
//! ```
//!
//! **Dam break.** A block of water 1.0 × 0.8 × 0.5 m (50 × 40 × 25 = 50,000 particles at the
//! spacing 0.02 m; salva's particle radius 0.01 m) against the end wall of an open tank
//! 2.0 × 1.0 × 0.5 m, gravity −9.81 m/s², simulated for `--until` seconds (0.25) in frames of
//! 1/60 s. Both libraries get the same particle positions and the same tank samples (the one
//! layer sleepy-sph's `add_box_tank` puts 0.6 spacing behind the wetted faces; each library
//! computes its own Akinci volumes from them). sleepy-sph: the builder's defaults (WCSPH, CFL
//! 0.4, speed of sound 10 × the free-fall speed over the scene's height, artificial viscosity
//! α = 0.02), sleeping off. salva: `DFSPHSolver` with its default tolerances,
//! `--salva-substeps` fixed substeps per frame (10), `ArtificialViscosity` with the coefficient
//! that gives sleepy-sph's kinematic viscosity (`--salva-viscosity` overrides it).
//!
//! Reported per run: wall time of the stepping (set-up excluded) and per simulated second,
//! substeps, particle-steps per second, peak resident memory (`VmHWM` of the child process that
//! ran it), stability (no non-finite value, no particle behind the tank's sample layer, top
//! speed below 3 × √(2 g H)), and the density error by one common measure: after the window,
//! `rho_i = sum_j m_j W(|x_i - x_j|)` over each library's fluid particles (self included) with
//! its own masses (sleepy-sph `rho0 s³`, salva `rho0 V_i`, `V_i = 0.8 (2 r)³`) plus its boundary
//! samples with their own volumes (`rho0 V_b`), with one kernel (the cubic spline of support
//! 0.04 m, checked equal to salva's `CubicSplineKernel` at start), then the mean and max of the
//! compression `max(0, rho_i / rho0 - 1)`.
//!
//! **Floating box.** A pool 0.6 × 0.24 × 0.6 m (10,800 particles) in a tank 0.6 × 0.5 × 0.6 m
//! settles alone for `--box-settle` seconds (0.5); then a 0.2 m Rapier cube of 500 kg/m³ is
//! released with its bottom 2 cm above the water level measured from the particles, coupled
//! two-way (sleepy-sph: `RapierCoupling` in `Lockstep` with its default options, fluid sleeping
//! adaptive and off; salva: `ColliderCouplingSet` with the cube's samples, placed as sleepy-sph's
//! sampler places them, as `StaticSampling`, Rapier stepped after every salva substep), until
//! `--box-until` seconds (5). Rapier's sleeping is on (its defaults) in both. Reported: the
//! cube's rest height (mean centre height over the last second), the water level, the draft
//! against Archimedes' 0.1 m, and whether and when Rapier reports the body sleeping
//! (`RigidBody::is_sleeping` at the end of every frame).
//!
//! Every measurement runs in its own child process (the example re-executes itself with
//! `--child`), in the order sleepy 1 thread, salva 1 thread, sleepy 2 threads, salva 2 threads,
//! `--repeat` times; the parent prints a markdown table of the medians and writes every run to
//! `--out` (JSON). Threads: a rayon global pool of `--threads` workers in the child, which both
//! libraries run on.

use clap::{Parser, ValueEnum};
use rapier3d::pipeline::PhysicsWorld;
use rapier3d::prelude::{ColliderBuilder, RigidBodyBuilder};
use salva3d::LiquidWorld;
use salva3d::integrations::rapier::{ColliderSampling, FluidsPipeline};
use salva3d::kernel::{CubicSplineKernel, Kernel};
use salva3d::object::interaction_groups::InteractionGroups;
use salva3d::object::{Boundary, Fluid};
use salva3d::solver::{ArtificialViscosity, DFSPHSolver, DfsphParameters};
use serde::{Deserialize, Serialize};
use sleepy_sph::boundary::{SamplingOptions, box_tank_boundary, box_tank_samples, sample_shape};
use sleepy_sph::coupling::{CouplingMode, RapierCoupling};
use sleepy_sph::kernel::CubicSpline;
use sleepy_sph::prelude::*;
use std::collections::HashMap;
use std::error::Error;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Instant;

type Res<T> = Result<T, Box<dyn Error>>;
/// salva's vector type (nalgebra).
type SVec = salva3d::math::Vector<f32>;

/// Particle spacing, m (salva: twice the particle radius).
const S: f32 = 0.02;
/// salva's particle radius, m.
const RADIUS: f32 = 0.5 * S;
/// salva's smoothing factor: kernel radius `RADIUS * 2 * 2 = 0.04` m, sleepy-sph's support.
const SMOOTHING: f32 = 2.0;
/// Rest density, kg/m³.
const RHO0: f32 = 1000.0;
/// Gravity, m/s².
const G: f32 = 9.81;
/// Rendering frame, s.
const FRAME: f32 = 1.0 / 60.0;
/// Dam break: the tank's inner size and the water block, m.
const DAM_TANK: Vector = Vector::new(2.0, 1.0, 0.5);
const DAM_BLOCK: Vector = Vector::new(1.0, 0.8, 0.5);
/// Floating box: the tank, the pool, the cube's half edge and density.
const POOL_TANK: Vector = Vector::new(0.6, 0.5, 0.6);
const POOL_BLOCK: Vector = Vector::new(0.6, 0.24, 0.6);
const CUBE_HALF: f32 = 0.1;
const CUBE_DENSITY: f32 = 500.0;
/// Height of the cube's bottom above the water when released, m.
const CUBE_DROP: f32 = 0.02;
/// sleepy-sph's default artificial viscosity coefficient and speed-of-sound factor.
const SLEEPY_ALPHA: f32 = 0.02;
const SLEEPY_CS_FACTOR: f32 = 10.0;

#[derive(Parser, Debug, Clone)]
#[command(about = "sleepy-sph against salva3d: dam break and floating box (docs/peers.md)")]
struct Args {
    /// Simulated time of the dam break, s (a multiple of 1/60 s is stepped).
    #[arg(long, default_value_t = 0.25)]
    until: f64,
    /// Rounds of the four dam-break runs (sleepy 1t, salva 1t, sleepy 2t, salva 2t).
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// Thread counts of the dam-break runs (a child takes the first).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// salva's fixed substeps per 1/60 s frame.
    #[arg(long, default_value_t = 10)]
    salva_substeps: u32,
    /// salva's `ArtificialViscosity` fluid coefficient; default: the one matching sleepy-sph's
    /// kinematic viscosity for the scene.
    #[arg(long)]
    salva_viscosity: Option<f32>,
    /// Simulated time of the floating box, s, the pool's settling included.
    #[arg(long, default_value_t = 5.0)]
    box_until: f64,
    /// Time the pool settles alone before the cube is released, s.
    #[arg(long, default_value_t = 0.5)]
    box_settle: f64,
    /// Threads of the floating-box runs (each runs once).
    #[arg(long, default_value_t = 2)]
    box_threads: usize,
    /// Leave out the dam break.
    #[arg(long)]
    skip_dam: bool,
    /// Leave out the floating box.
    #[arg(long)]
    skip_box: bool,
    /// Write every run and the medians here (JSON).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Internal: run one measurement of this library and print it as JSON.
    #[arg(long, hide = true)]
    child: Option<Lib>,
    /// Internal: which scene the child runs.
    #[arg(long, hide = true, default_value = "dam")]
    case: Case,
    /// Internal: sleepy-sph's fluid sleeping in the floating-box child.
    #[arg(long, hide = true, default_value = "adaptive")]
    fluid_sleep: FluidSleep,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Lib {
    Sleepy,
    Salva,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Case {
    Dam,
    Box,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum FluidSleep {
    Off,
    Adaptive,
}

impl Lib {
    fn name(self) -> &'static str {
        match self {
            Lib::Sleepy => "sleepy",
            Lib::Salva => "salva",
        }
    }
}

impl FluidSleep {
    fn name(self) -> &'static str {
        match self {
            FluidSleep::Off => "off",
            FluidSleep::Adaptive => "adaptive",
        }
    }
}

/// Stability of a run: what was checked and what was found.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct Health {
    /// A position or velocity was NaN or infinite at the end of some frame.
    nonfinite: bool,
    /// Largest particle speed at the end of any frame, m/s.
    max_speed: f32,
    /// The bound the top speed is held to, m/s (3 × √(2 g H), H the water's height).
    speed_bound: f32,
    /// Particles behind the tank's sample layer (floor or walls) after the window.
    outside: usize,
    /// Particles above the tank's rim after the window (splash, not a leak).
    above_rim: usize,
    /// The library returned an error or the step did not complete.
    error: Option<String>,
    /// All checks passed.
    stable: bool,
}

impl Health {
    fn new(speed_bound: f32) -> Self {
        Self {
            speed_bound,
            ..Self::default()
        }
    }

    /// Takes one frame's particles into account.
    fn observe(&mut self, p: Vector, v: Vector) {
        if !(p.is_finite() && v.is_finite()) {
            self.nonfinite = true;
        } else {
            self.max_speed = self.max_speed.max(v.length());
        }
    }

    /// Counts the particles that left the tank `0..inner` and settles the verdict.
    fn finish(&mut self, positions: &[Vector], inner: Vector) {
        let tol = 0.6 * S;
        for p in positions {
            let behind = p.x < -tol
                || p.z < -tol
                || p.y < -tol
                || p.x > inner.x + tol
                || p.z > inner.z + tol;
            if behind || !p.is_finite() {
                self.outside += 1;
            } else if p.y > inner.y {
                self.above_rim += 1;
            }
        }
        self.stable = self.error.is_none()
            && !self.nonfinite
            && self.outside == 0
            && self.max_speed < self.speed_bound;
    }
}

/// One dam-break measurement (the JSON line a child prints).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct DamRun {
    library: Lib,
    threads: usize,
    particles: usize,
    boundary_particles: usize,
    /// Simulated time covered, s.
    simulated_s: f64,
    /// Wall time of building the world, s (not in `wall_s`).
    setup_s: f64,
    /// Wall time of the stepping, s.
    wall_s: f64,
    /// CPU time (user + system, all threads) of the stepping, s.
    cpu_s: f64,
    /// `wall_s / simulated_s`.
    wall_per_simulated_s: f64,
    /// Solver substeps (sleepy: CFL steps; salva: fixed substeps).
    substeps: u64,
    /// Fluid particles × substeps.
    particle_steps: f64,
    /// Fluid particles × substeps / wall second.
    particle_steps_per_s: f64,
    /// Peak resident memory of the child process, MB (10^6 bytes), read after the stepping.
    peak_mb: f64,
    /// Mean compression `max(0, rho/rho0 - 1)` by the common measure.
    density_error_mean: f64,
    /// Max compression by the common measure.
    density_error_max: f64,
    /// Mean `rho / rho0` by the common measure (all particles, the free surface included).
    density_ratio_mean: f64,
    /// The library's own density error (mean, max of the compression), where it reports one.
    own_density_error: Option<(f64, f64)>,
    /// Largest x a fluid particle reached (the front), m.
    front_x: f32,
    health: Health,
    /// Parameters in force (speed of sound, viscosity, tolerances).
    settings: serde_json::Value,
}

/// One floating-box measurement.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct BoxRun {
    library: Lib,
    /// sleepy-sph's fluid sleeping (`None` for salva).
    fluid_sleep: Option<FluidSleep>,
    threads: usize,
    particles: usize,
    simulated_s: f64,
    /// When the cube was released (the pool settled alone before), s.
    release_s: f64,
    /// The cube's centre height at release, m.
    release_y: f32,
    wall_s: f64,
    /// CPU time of the stepping (user + system, all threads), s.
    cpu_s: f64,
    wall_per_simulated_s: f64,
    substeps: u64,
    peak_mb: f64,
    /// The cube's centre height, mean over the last second, m.
    rest_y: f32,
    /// Its lowest and highest value over the last second, m.
    rest_y_range: (f32, f32),
    /// Water level measured from the particles away from the cube at the end, m.
    level: f32,
    /// Water level from the volumes (fluid at rest density + the water the cube displaces over
    /// the floor), m.
    level_from_volume: f32,
    /// `level - (rest_y - half edge)`, m.
    draft: f32,
    /// Archimedes' draft `density / rho0 × edge`, m.
    archimedes_draft: f32,
    /// Whether Rapier reported the body sleeping at the end of any frame.
    slept: bool,
    /// First frame end at which it slept, s from the start.
    first_sleep_s: Option<f64>,
    /// The same, s after the release.
    first_sleep_after_release_s: Option<f64>,
    /// Share of the frames after `first_sleep_s` at which it slept.
    asleep_share_after_first: f64,
    /// Times it went from sleeping to awake between frames.
    woke: u32,
    asleep_at_end: bool,
    /// Particles in each sleep state at the end (sleepy-sph with fluid sleeping).
    fluid_states: Option<(usize, usize, usize)>,
    /// `(t, centre height, sleeping)` every 0.1 s.
    trace: Vec<(f64, f32, bool)>,
    health: Health,
    settings: serde_json::Value,
}

fn main() -> Res<()> {
    let args = Args::parse();
    match args.child {
        Some(lib) => child(&args, lib),
        None => parent(&args),
    }
}

// ---------------------------------------------------------------------------------------------
// The parent: runs the children, collects, prints.

fn parent(args: &Args) -> Res<()> {
    if !(args.until > 0.0 && args.repeat > 0) {
        return Err("--until must be positive, --repeat at least 1".into());
    }
    if !(args.box_settle >= 0.0 && args.box_until > args.box_settle + 1.0) {
        return Err(
            "--box-until must exceed --box-settle by more than the 1 s of the rest height".into(),
        );
    }
    let kernel_diff = check_kernel();
    eprintln!("kernel check: max |W_sleepy - W_salva| / W(0) = {kernel_diff:.1e}");
    if kernel_diff > 1e-5 {
        return Err(
            "the two cubic splines differ; the common density measure is not common".into(),
        );
    }
    let machine = machine();
    let load_before = load();
    eprintln!("load before: {load_before}");
    let started = Instant::now();
    let mut dam: Vec<DamRun> = Vec::new();
    let mut failures: Vec<String> = Vec::new();
    if !args.skip_dam {
        for round in 0..args.repeat {
            for &t in &args.threads {
                for lib in [Lib::Sleepy, Lib::Salva] {
                    eprintln!(
                        "[{:6.0} s] dam break, round {}/{}, {} on {t} thread(s)",
                        started.elapsed().as_secs_f64(),
                        round + 1,
                        args.repeat,
                        lib.name()
                    );
                    let mut extra = vec!["--case".to_string(), "dam".into()];
                    extra.extend(["--until".into(), args.until.to_string()]);
                    match run_child::<DamRun>(args, lib, t, &extra) {
                        Ok(r) => {
                            eprintln!(
                                "    {:.1} s wall ({:.1} s CPU), {:.0} s per simulated s, density error {:.3} % / {:.2} %, stable {}, {:.0} MB",
                                r.wall_s,
                                r.cpu_s,
                                r.wall_per_simulated_s,
                                100.0 * r.density_error_mean,
                                100.0 * r.density_error_max,
                                r.health.stable,
                                r.peak_mb
                            );
                            dam.push(r);
                        }
                        Err(e) => {
                            let msg = format!("dam {} {t}t round {}: {e}", lib.name(), round + 1);
                            eprintln!("    FAILED: {msg}");
                            failures.push(msg);
                        }
                    }
                }
            }
        }
    }
    let mut boxes: Vec<BoxRun> = Vec::new();
    if !args.skip_box {
        let variants = [
            (Lib::Sleepy, FluidSleep::Adaptive),
            (Lib::Sleepy, FluidSleep::Off),
            (Lib::Salva, FluidSleep::Off),
        ];
        for (lib, sleep) in variants {
            eprintln!(
                "[{:6.0} s] floating box, {}{} on {} thread(s)",
                started.elapsed().as_secs_f64(),
                lib.name(),
                if lib == Lib::Sleepy {
                    format!(" (fluid sleeping {})", sleep.name())
                } else {
                    String::new()
                },
                args.box_threads
            );
            let mut extra = vec!["--case".to_string(), "box".into()];
            extra.extend(["--box-until".into(), args.box_until.to_string()]);
            extra.extend(["--box-settle".into(), args.box_settle.to_string()]);
            extra.extend(["--fluid-sleep".into(), sleep.name().into()]);
            match run_child::<BoxRun>(args, lib, args.box_threads, &extra) {
                Ok(r) => {
                    eprintln!(
                        "    rest height {:.4} m, draft {:.4} m, slept {} (first {:?} s after release), {:.0} s wall",
                        r.rest_y, r.draft, r.slept, r.first_sleep_after_release_s, r.wall_s
                    );
                    boxes.push(r);
                }
                Err(e) => {
                    let msg = format!("box {} {}: {e}", lib.name(), sleep.name());
                    eprintln!("    FAILED: {msg}");
                    failures.push(msg);
                }
            }
        }
    }
    let load_after = load();
    eprintln!("load after: {load_after}");
    let medians = dam_medians(&dam, &args.threads);
    let ratios = ratios(&medians, &args.threads);
    print_tables(args, &medians, &ratios, &boxes, &failures);
    if let Some(path) = &args.out {
        let doc = serde_json::json!({
            "command": std::env::args().collect::<Vec<_>>().join(" "),
            "machine": machine,
            "load_before": load_before,
            "load_after": load_after,
            "total_wall_s": started.elapsed().as_secs_f64(),
            "kernel_check_max_rel_diff": kernel_diff,
            "dam_runs": dam,
            "dam_medians": medians,
            "ratios": ratios,
            "box_runs": boxes,
            "failures": failures,
        });
        std::fs::write(path, serde_json::to_string_pretty(&doc)?)
            .map_err(|e| format!("--out {}: {e}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// Runs one child and parses the JSON object on the last line of its output.
fn run_child<T: for<'de> Deserialize<'de>>(
    args: &Args,
    lib: Lib,
    threads: usize,
    extra: &[String],
) -> Res<T> {
    let exe = std::env::current_exe()?;
    let mut cmd = Command::new(exe);
    cmd.args(["--child", lib.name(), "--threads", &threads.to_string()])
        .args(["--salva-substeps", &args.salva_substeps.to_string()])
        .args(extra)
        .stdin(Stdio::null())
        .stderr(Stdio::inherit());
    if let Some(v) = args.salva_viscosity {
        cmd.args(["--salva-viscosity", &v.to_string()]);
    }
    let out = cmd.output()?;
    if !out.status.success() {
        return Err(format!("child exited with {}", out.status).into());
    }
    let text = String::from_utf8(out.stdout)?;
    let line = text
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .ok_or("child printed nothing")?;
    Ok(serde_json::from_str(line)?)
}

/// Median of a list (the mean of the two middle values for an even count).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The medians over the repeats of one library on one thread count.
#[derive(Debug, Clone, Serialize)]
struct DamMedian {
    library: Lib,
    threads: usize,
    runs: usize,
    particles: usize,
    wall_s: f64,
    wall_s_min: f64,
    wall_s_max: f64,
    wall_per_simulated_s: f64,
    cpu_s: f64,
    substeps: f64,
    particle_steps_per_s: f64,
    density_error_mean: f64,
    density_error_max: f64,
    own_density_error: Option<(f64, f64)>,
    peak_mb: f64,
    stable_runs: usize,
    max_speed: f64,
    front_x: f64,
}

fn dam_medians(runs: &[DamRun], threads: &[usize]) -> Vec<DamMedian> {
    let mut out = Vec::new();
    for &t in threads {
        for lib in [Lib::Sleepy, Lib::Salva] {
            let rs: Vec<&DamRun> = runs
                .iter()
                .filter(|r| r.library == lib && r.threads == t)
                .collect();
            if rs.is_empty() {
                continue;
            }
            let m = |f: &dyn Fn(&DamRun) -> f64| median(rs.iter().map(|r| f(r)).collect());
            let own = if rs.iter().all(|r| r.own_density_error.is_some()) {
                Some((
                    m(&|r| r.own_density_error.map_or(0.0, |e| e.0)),
                    m(&|r| r.own_density_error.map_or(0.0, |e| e.1)),
                ))
            } else {
                None
            };
            let walls: Vec<f64> = rs.iter().map(|r| r.wall_s).collect();
            out.push(DamMedian {
                library: lib,
                threads: t,
                runs: rs.len(),
                particles: rs[0].particles,
                wall_s: m(&|r| r.wall_s),
                wall_s_min: walls.iter().copied().fold(f64::INFINITY, f64::min),
                wall_s_max: walls.iter().copied().fold(0.0, f64::max),
                wall_per_simulated_s: m(&|r| r.wall_per_simulated_s),
                cpu_s: m(&|r| r.cpu_s),
                substeps: m(&|r| r.substeps as f64),
                particle_steps_per_s: m(&|r| r.particle_steps_per_s),
                density_error_mean: m(&|r| r.density_error_mean),
                density_error_max: m(&|r| r.density_error_max),
                own_density_error: own,
                peak_mb: m(&|r| r.peak_mb),
                stable_runs: rs.iter().filter(|r| r.health.stable).count(),
                max_speed: m(&|r| r.health.max_speed as f64),
                front_x: m(&|r| r.front_x as f64),
            });
        }
    }
    out
}

/// salva / sleepy per thread count, and each library's speed-up from the first thread count to
/// the others.
fn ratios(medians: &[DamMedian], threads: &[usize]) -> serde_json::Value {
    let get = |lib: Lib, t: usize| medians.iter().find(|m| m.library == lib && m.threads == t);
    let mut per_threads = Vec::new();
    for &t in threads {
        if let (Some(a), Some(b)) = (get(Lib::Sleepy, t), get(Lib::Salva, t)) {
            per_threads.push(serde_json::json!({
                "threads": t,
                "wall_salva_over_sleepy": b.wall_s / a.wall_s,
                "cpu_salva_over_sleepy": b.cpu_s / a.cpu_s,
                "peak_mb_salva_over_sleepy": b.peak_mb / a.peak_mb,
            }));
        }
    }
    let mut speedups = Vec::new();
    if let Some(&t0) = threads.first() {
        for lib in [Lib::Sleepy, Lib::Salva] {
            for &t in &threads[1..] {
                if let (Some(a), Some(b)) = (get(lib, t0), get(lib, t)) {
                    speedups.push(serde_json::json!({
                        "library": lib,
                        "from_threads": t0,
                        "to_threads": t,
                        "speedup": a.wall_s / b.wall_s,
                        "cpu_ratio": b.cpu_s / a.cpu_s,
                    }));
                }
            }
        }
    }
    serde_json::json!({ "per_threads": per_threads, "speedups": speedups })
}

fn print_tables(
    args: &Args,
    medians: &[DamMedian],
    ratios: &serde_json::Value,
    boxes: &[BoxRun],
    failures: &[String],
) {
    if !medians.is_empty() {
        println!(
            "### Dam break, 50,000 particles, {} s simulated (medians of {} round(s))\n",
            args.until, args.repeat
        );
        println!(
            "| library | threads | wall s (min–max) | s per simulated s | CPU s | substeps | particle-steps/s | density error mean / max (common) | own measure | stable | peak MB | top speed m/s | front x m |"
        );
        println!(
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: |"
        );
        for m in medians {
            let own = m.own_density_error.map_or("n/a".to_string(), |(a, b)| {
                format!("{:.2} % / {:.2} %", 100.0 * a, 100.0 * b)
            });
            println!(
                "| {} | {} | {:.1} ({:.1}–{:.1}) | {:.0} | {:.1} | {:.0} | {:.2} M | {:.2} % / {:.2} % | {} | {}/{} | {:.0} | {:.2} | {:.3} |",
                m.library.name(),
                m.threads,
                m.wall_s,
                m.wall_s_min,
                m.wall_s_max,
                m.wall_per_simulated_s,
                m.cpu_s,
                m.substeps,
                m.particle_steps_per_s / 1e6,
                100.0 * m.density_error_mean,
                100.0 * m.density_error_max,
                own,
                m.stable_runs,
                m.runs,
                m.peak_mb,
                m.max_speed,
                m.front_x
            );
        }
        println!();
        for r in ratios["per_threads"].as_array().into_iter().flatten() {
            println!(
                "- {} thread(s): salva / sleepy wall time {:.2}x, CPU time {:.2}x, peak memory {:.2}x",
                r["threads"],
                r["wall_salva_over_sleepy"].as_f64().unwrap_or(f64::NAN),
                r["cpu_salva_over_sleepy"].as_f64().unwrap_or(f64::NAN),
                r["peak_mb_salva_over_sleepy"].as_f64().unwrap_or(f64::NAN)
            );
        }
        for r in ratios["speedups"].as_array().into_iter().flatten() {
            println!(
                "- {} from {} to {} threads: {:.2}x faster in wall time, {:.2}x the CPU time",
                r["library"].as_str().unwrap_or("?"),
                r["from_threads"],
                r["to_threads"],
                r["speedup"].as_f64().unwrap_or(f64::NAN),
                r["cpu_ratio"].as_f64().unwrap_or(f64::NAN)
            );
        }
        println!();
    }
    if !boxes.is_empty() {
        println!(
            "### Floating box, 0.2 m cube of {CUBE_DENSITY} kg/m³ released {} cm above the water at t = {} s, {} s simulated\n",
            100.0 * CUBE_DROP,
            args.box_settle,
            args.box_until
        );
        println!(
            "| library | fluid sleeping | threads | wall s | CPU s | s per simulated s | rest height m (range, last 1 s) | level m (from volume) | draft m (Archimedes 0.100) | body slept | first asleep, s after release | asleep share after | woke | asleep at end | peak MB | stable |"
        );
        println!(
            "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: | --- | ---: | --- |"
        );
        for b in boxes {
            println!(
                "| {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.4} ({:.4}–{:.4}) | {:.4} ({:.4}) | {:.4} | {} | {} | {:.0} % | {} | {} | {:.0} | {} |",
                b.library.name(),
                b.fluid_sleep.map_or("n/a", FluidSleep::name),
                b.threads,
                b.wall_s,
                b.cpu_s,
                b.wall_per_simulated_s,
                b.rest_y,
                b.rest_y_range.0,
                b.rest_y_range.1,
                b.level,
                b.level_from_volume,
                b.draft,
                if b.slept { "yes" } else { "never" },
                b.first_sleep_after_release_s
                    .map_or("–".to_string(), |t| format!("{t:.2}")),
                100.0 * b.asleep_share_after_first,
                b.woke,
                b.asleep_at_end,
                b.peak_mb,
                b.health.stable
            );
        }
        println!();
    }
    for f in failures {
        println!("- failed: {f}");
    }
}

/// CPU model and vector extensions from `/proc/cpuinfo`, cores from the available parallelism.
fn machine() -> serde_json::Value {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |name: &str| {
        info.lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split(':').nth(1))
            .map(|s| s.trim().to_string())
            .unwrap_or_default()
    };
    let flags = field("flags");
    let has = |f: &str| flags.split_whitespace().any(|x| x == f);
    serde_json::json!({
        "model_name": field("model name"),
        "cpus": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0),
        "avx2": has("avx2"),
        "fma": has("fma"),
        "avx512f": has("avx512f"),
    })
}

/// `/proc/loadavg` (1, 5 and 15 min load averages).
fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

/// Largest difference between sleepy-sph's cubic spline (h = S) and salva's (kernel radius
/// 2 S) over the support, relative to W(0).
fn check_kernel() -> f64 {
    let k = CubicSpline::new(S);
    let radius = 2.0 * RADIUS * SMOOTHING;
    let w0 = k.w(0.0) as f64;
    (0..=200)
        .map(|i| {
            let r = 2.0 * S * i as f32 / 200.0;
            let a = k.w(r) as f64;
            let b = CubicSplineKernel::scalar_apply(r, radius) as f64;
            (a - b).abs() / w0
        })
        .fold(0.0, f64::max)
}

// ---------------------------------------------------------------------------------------------
// The child: one measurement.

fn child(args: &Args, lib: Lib) -> Res<()> {
    let threads = args.threads.first().copied().unwrap_or(1).max(1);
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()?;
    // the whole measurement on a worker of the pool, for both libraries: their parallel loops
    // then start from inside the pool instead of being handed over from the main thread
    let run = || -> Res<String> {
        Ok(match (args.case, lib) {
            (Case::Dam, Lib::Sleepy) => serde_json::to_string(&sleepy_dam(args, threads)?)?,
            (Case::Dam, Lib::Salva) => serde_json::to_string(&salva_dam(args, threads)?)?,
            (Case::Box, Lib::Sleepy) => serde_json::to_string(&sleepy_box(args, threads)?)?,
            (Case::Box, Lib::Salva) => serde_json::to_string(&salva_box(args, threads)?)?,
        })
    };
    let json = rayon::scope(|_| run().map_err(|e| e.to_string()))?;
    println!("{json}");
    Ok(())
}

/// Peak resident memory of this process, MB (`VmHWM` of `/proc/self/status`, 0 if unreadable).
fn peak_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
            line.split_whitespace().nth(1)?.parse::<f64>().ok()
        })
        .map_or(0.0, |kb| kb * 1024.0 / 1e6)
}

/// CPU time of this process (user + system, all threads), s.
#[cfg(unix)]
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage only writes the struct it is given, which is plain data and zeroed.
    let r = unsafe {
        let mut r: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut r);
        r
    };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(r.ru_utime) + tv(r.ru_stime)
}

/// CPU time where `getrusage` is not available: not measured.
#[cfg(not(unix))]
fn cpu_seconds() -> f64 {
    0.0
}

/// Wall and CPU time summed over the timed calls.
#[derive(Default)]
struct Clock {
    wall: f64,
    cpu: f64,
}

impl Clock {
    /// Runs `f`, adding its wall and CPU time.
    fn time<R>(&mut self, f: impl FnOnce() -> R) -> R {
        let (t, c) = (Instant::now(), cpu_seconds());
        let r = f();
        self.wall += t.elapsed().as_secs_f64();
        self.cpu += cpu_seconds() - c;
        r
    }
}

/// Points of a cubic lattice of spacing `S` filling `min..max`, the first layer half a spacing
/// inside each face (as `FluidWorld::add_block` places them), x fastest.
fn lattice(min: Vector, max: Vector) -> Vec<Vector> {
    let ext = max - min;
    let n = |e: f32| (e / S + 1e-4).floor() as usize;
    let (nx, ny, nz) = (n(ext.x), n(ext.y), n(ext.z));
    let mut pts = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                pts.push(min + Vector::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5) * S);
            }
        }
    }
    pts
}

fn to_salva(v: Vector) -> SVec {
    SVec::new(v.x, v.y, v.z)
}

fn from_salva(v: &SVec) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// sleepy-sph's speed of sound for a block of water (`SpeedOfSound::Auto` with its default
/// factor): 10 × the free-fall speed over the height from the lowest to the highest particle
/// (what the world measures at its first step, before the tank's samples are placed; the child
/// of sleepy-sph reports the value in force).
fn sleepy_speed_of_sound(fluid: &[Vector]) -> f32 {
    let top = fluid.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max);
    let bottom = fluid.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    SLEEPY_CS_FACTOR * (2.0 * G * (top - bottom)).sqrt()
}

/// salva's `ArtificialViscosity` coefficient giving sleepy-sph's kinematic viscosity. Both are
/// Monaghan's artificial viscosity, `nu = alpha c h_M / 10` in 3D with `h_M` the length in the
/// pair term `h_M v.r / (r² + 0.01 h_M²)`: sleepy-sph `alpha = 0.02`, its `c_s`, `h_M = S`;
/// salva `alpha = 1`, `c = 10 m/s` (its defaults) times the coefficient, `h_M` = its kernel
/// radius `2 S`.
fn matched_salva_viscosity(c_s: f32) -> f32 {
    let nu = SLEEPY_ALPHA * S * c_s / 10.0;
    nu / (1.0 * 10.0 * 2.0 * S / 10.0)
}

/// The common density measure: `rho_i = sum_j m_j W(|x_i - x_j|)` over the fluid (self
/// included) and the boundary samples (`mass = rho0 V_b`), with sleepy-sph's cubic spline
/// (h = S, support 2 S; equal to salva's). Returns the mean and max of `max(0, rho_i/rho0 - 1)`
/// and the mean of `rho_i / rho0`.
fn common_density_error(
    fluid: &[Vector],
    fluid_mass: &[f32],
    boundary: &[Vector],
    boundary_mass: &[f32],
) -> (f64, f64, f64) {
    let kernel = CubicSpline::new(S);
    let cell = kernel.support();
    let key = |p: Vector| {
        let c = (p / cell).floor();
        (c.x as i32, c.y as i32, c.z as i32)
    };
    let mut grid: HashMap<(i32, i32, i32), Vec<(Vector, f32)>> = HashMap::new();
    for (p, m) in fluid
        .iter()
        .zip(fluid_mass)
        .chain(boundary.iter().zip(boundary_mass))
    {
        if p.is_finite() {
            grid.entry(key(*p)).or_default().push((*p, *m));
        }
    }
    let (mut sum_err, mut max_err, mut sum_ratio) = (0.0f64, 0.0f64, 0.0f64);
    let r2max = cell * cell;
    for &p in fluid {
        if !p.is_finite() {
            continue;
        }
        let (cx, cy, cz) = key(p);
        let mut rho = 0.0f64;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(list) = grid.get(&(cx + dx, cy + dy, cz + dz)) {
                        for &(q, m) in list {
                            let d2 = (p - q).length_squared();
                            if d2 < r2max {
                                rho += m as f64 * kernel.w(d2.sqrt()) as f64;
                            }
                        }
                    }
                }
            }
        }
        let ratio = rho / RHO0 as f64;
        let e = (ratio - 1.0).max(0.0);
        sum_err += e;
        max_err = max_err.max(e);
        sum_ratio += ratio;
    }
    let n = fluid.len().max(1) as f64;
    (sum_err / n, max_err, sum_ratio / n)
}

/// Frames to step for `until` seconds.
fn frames_for(until: f64) -> u32 {
    (until / FRAME as f64).round().max(1.0) as u32
}

fn sleepy_dam(args: &Args, threads: usize) -> Res<DamRun> {
    let t0 = Instant::now();
    let points = lattice(Vector::ZERO, DAM_BLOCK);
    let mut world = FluidWorld::builder().spacing(S).build()?;
    world.add_box_tank(Vector::ZERO, DAM_TANK, BoundaryOptions::default())?;
    world.add_particles(&points, |_| Vector::ZERO)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let mut health = Health::new(3.0 * (2.0 * G * DAM_BLOCK.y).sqrt());
    let frames = frames_for(args.until);
    let (mut clock, mut substeps) = (Clock::default(), 0u64);
    for f in 1..=frames {
        let r = clock.time(|| world.step_frame(FRAME));
        match r {
            Ok(r) => {
                substeps += r.substeps as u64;
                if r.reached_substep_cap {
                    health.error = Some(format!("substep cap reached in frame {f}"));
                }
            }
            Err(e) => {
                health.error = Some(e.to_string());
                break;
            }
        }
        for p in world.particles() {
            health.observe(p.position, p.velocity);
        }
        if f % 5 == 0 {
            eprintln!(
                "    sleepy t = {:.3} s, {substeps} substeps, {:.1} s",
                world.time(),
                clock.wall
            );
        }
    }
    let peak = peak_mb();
    let positions: Vec<Vector> = world.particles().map(|p| p.position).collect();
    health.finish(&positions, DAM_TANK);
    let tank = box_tank_boundary(Vector::ZERO, DAM_TANK, S);
    let bmass: Vec<f32> = tank.volumes().iter().map(|v| RHO0 * v).collect();
    let fmass = vec![world.particle_mass(); positions.len()];
    let (em, ex, ratio) = common_density_error(&positions, &fmass, tank.points(), &bmass);
    let own = world.density_error();
    let n = positions.len();
    let simulated = world.time();
    Ok(DamRun {
        library: Lib::Sleepy,
        threads,
        particles: n,
        boundary_particles: world.num_boundary_particles(),
        simulated_s: simulated,
        setup_s,
        wall_s: clock.wall,
        cpu_s: clock.cpu,
        wall_per_simulated_s: clock.wall / simulated,
        substeps,
        particle_steps: n as f64 * substeps as f64,
        particle_steps_per_s: n as f64 * substeps as f64 / clock.wall,
        peak_mb: peak,
        density_error_mean: em,
        density_error_max: ex,
        density_ratio_mean: ratio,
        own_density_error: Some((own.mean as f64, own.max as f64)),
        front_x: positions
            .iter()
            .map(|p| p.x)
            .fold(f32::NEG_INFINITY, f32::max),
        health,
        settings: serde_json::json!({
            "solver": "WCSPH, builder defaults (balanced), sleeping off",
            "speed_of_sound": world.speed_of_sound(),
            "kinematic_viscosity": world.kinematic_viscosity(),
            "cfl_factor": world.solver_params().cfl_factor,
            "simd": world.simd_in_use(),
            "particle_mass": world.particle_mass(),
        }),
    })
}

/// salva's fluid for the given points: rest density 1000, artificial viscosity with the given
/// fluid coefficient (none against boundaries, as in salva's examples).
fn salva_fluid(points: &[Vector], viscosity: f32) -> Fluid {
    let mut fluid = Fluid::new(
        points.iter().map(|p| to_salva(*p)).collect(),
        RADIUS,
        RHO0,
        InteractionGroups::all(),
    );
    fluid
        .nonpressure_forces
        .push(Box::new(ArtificialViscosity::new(viscosity, 0.0)));
    fluid
}

fn dfsph_settings(p: Option<DfsphParameters>) -> serde_json::Value {
    match p {
        Some(p) => serde_json::json!({
            "min_pressure_iter": p.min_pressure_iter,
            "max_pressure_iter": p.max_pressure_iter,
            "max_density_error": p.max_density_error,
            "min_divergence_iter": p.min_divergence_iter,
            "max_divergence_iter": p.max_divergence_iter,
            "max_divergence_error": p.max_divergence_error,
        }),
        None => serde_json::Value::Null,
    }
}

fn salva_dam(args: &Args, threads: usize) -> Res<DamRun> {
    let t0 = Instant::now();
    let points = lattice(Vector::ZERO, DAM_BLOCK);
    let c_s = sleepy_speed_of_sound(&points);
    let visc = args
        .salva_viscosity
        .unwrap_or_else(|| matched_salva_viscosity(c_s));
    let solver: DFSPHSolver = DFSPHSolver::new();
    let mut world = LiquidWorld::new(solver, RADIUS, SMOOTHING, 1.0);
    world.add_fluid(salva_fluid(&points, visc));
    let tank = box_tank_samples(Vector::ZERO, DAM_TANK, S);
    world.add_boundary(Boundary::new(
        tank.iter().map(|p| to_salva(*p)).collect(),
        InteractionGroups::all(),
    ));
    let setup_s = t0.elapsed().as_secs_f64();
    let gravity = SVec::new(0.0, -G, 0.0);
    let mut health = Health::new(3.0 * (2.0 * G * DAM_BLOCK.y).sqrt());
    let frames = frames_for(args.until);
    let n_sub = args.salva_substeps.max(1);
    let dt = FRAME / n_sub as f32;
    let (mut clock, mut substeps) = (Clock::default(), 0u64);
    for f in 1..=frames {
        clock.time(|| {
            for _ in 0..n_sub {
                world.step(dt, &gravity);
            }
        });
        substeps += n_sub as u64;
        let fl = &world.fluids().as_slice()[0];
        for (p, v) in fl.positions.iter().zip(&fl.velocities) {
            health.observe(from_salva(p), from_salva(v));
        }
        if f % 5 == 0 {
            eprintln!(
                "    salva t = {:.3} s, {substeps} substeps, {:.1} s",
                f as f32 * FRAME,
                clock.wall
            );
        }
    }
    let peak = peak_mb();
    let fl = &world.fluids().as_slice()[0];
    let positions: Vec<Vector> = fl.positions.iter().map(from_salva).collect();
    health.finish(&positions, DAM_TANK);
    let fmass: Vec<f32> = fl.volumes.iter().map(|v| v * fl.density0).collect();
    let bd = &world.boundaries().as_slice()[0];
    let bpos: Vec<Vector> = bd.positions.iter().map(from_salva).collect();
    let bmass: Vec<f32> = bd.volumes.iter().map(|v| v * RHO0).collect();
    let (em, ex, ratio) = common_density_error(&positions, &fmass, &bpos, &bmass);
    let n = positions.len();
    let simulated = frames as f64 * FRAME as f64;
    Ok(DamRun {
        library: Lib::Salva,
        threads,
        particles: n,
        boundary_particles: bpos.len(),
        simulated_s: simulated,
        setup_s,
        wall_s: clock.wall,
        cpu_s: clock.cpu,
        wall_per_simulated_s: clock.wall / simulated,
        substeps,
        particle_steps: n as f64 * substeps as f64,
        particle_steps_per_s: n as f64 * substeps as f64 / clock.wall,
        peak_mb: peak,
        density_error_mean: em,
        density_error_max: ex,
        density_ratio_mean: ratio,
        own_density_error: None,
        front_x: positions
            .iter()
            .map(|p| p.x)
            .fold(f32::NEG_INFINITY, f32::max),
        health,
        settings: serde_json::json!({
            "solver": "DFSPH (DFSPHSolver::new, cubic spline)",
            "substeps_per_frame": n_sub,
            "dt": dt,
            "dfsph": dfsph_settings(world.dfsph_parameters()),
            "artificial_viscosity_coefficient": visc,
            "matched_kinematic_viscosity": SLEEPY_ALPHA * S * c_s / 10.0,
            "particle_volume": fl.volumes.first(),
            "kernel_radius": world.h(),
        }),
    })
}

/// What a floating-box run records frame by frame after the cube's release.
struct BoxTrace {
    /// `(t, centre height, sleeping)` at the end of every frame, t from the run's start.
    frames: Vec<(f64, f32, bool)>,
}

/// The figures of [`BoxRun`] that come from the trace.
struct TraceSummary {
    rest_y: f32,
    range: (f32, f32),
    first_sleep: Option<f64>,
    share: f64,
    woke: u32,
    at_end: bool,
}

impl BoxTrace {
    /// Rest height and its range over the last second, and the sleeping history.
    fn summary(&self) -> TraceSummary {
        let end = self.frames.last().map_or(0.0, |f| f.0);
        let last: Vec<f32> = self
            .frames
            .iter()
            .filter(|f| f.0 > end - 1.0 + 1e-9)
            .map(|f| f.1)
            .collect();
        let first = self.frames.iter().position(|f| f.2);
        TraceSummary {
            rest_y: last.iter().sum::<f32>() / last.len().max(1) as f32,
            range: (
                last.iter().copied().fold(f32::INFINITY, f32::min),
                last.iter().copied().fold(f32::NEG_INFINITY, f32::max),
            ),
            first_sleep: first.map(|i| self.frames[i].0),
            share: first.map_or(0.0, |i| {
                let after = &self.frames[i..];
                after.iter().filter(|f| f.2).count() as f64 / after.len() as f64
            }),
            woke: self.frames.windows(2).filter(|w| w[0].2 && !w[1].2).count() as u32,
            at_end: self.frames.last().is_some_and(|f| f.2),
        }
    }

    /// Every sixth frame (0.1 s).
    fn sampled(&self) -> Vec<(f64, f32, bool)> {
        self.frames.iter().skip(5).step_by(6).copied().collect()
    }
}

/// The water level from the particles: the median, over columns 2 spacings wide at least 4 cm
/// from the walls (and, with a cube, at least 6 cm from its sides), of the top particle's
/// height, plus half the rest spacing `cbrt(V_rest)` of the library's particles.
fn measured_level(positions: &[Vector], cube: Option<Vector>, rest_volume: f32) -> f32 {
    let col = 2.0 * S;
    let mut tops: HashMap<(i32, i32), f32> = HashMap::new();
    for p in positions.iter().filter(|p| p.is_finite()) {
        let k = ((p.x / col).floor() as i32, (p.z / col).floor() as i32);
        let t = tops.entry(k).or_insert(f32::NEG_INFINITY);
        *t = t.max(p.y);
    }
    let mut keep: Vec<f32> = tops
        .iter()
        .filter(|((i, k), _)| {
            let x = (*i as f32 + 0.5) * col;
            let z = (*k as f32 + 0.5) * col;
            let away = cube.is_none_or(|c| (x - c.x).abs().max((z - c.z).abs()) > CUBE_HALF + 0.06);
            let inside = x > 0.04 && x < POOL_TANK.x - 0.04 && z > 0.04 && z < POOL_TANK.z - 0.04;
            away && inside
        })
        .map(|(_, &t)| t)
        .collect();
    keep.sort_by(f32::total_cmp);
    let med = keep.get(keep.len() / 2).copied().unwrap_or(f32::NAN);
    med + 0.5 * rest_volume.cbrt()
}

/// The cube's release point: centred over the pool, its bottom `CUBE_DROP` above `level`.
fn cube_start(level: f32) -> Vector {
    Vector::new(
        0.5 * POOL_TANK.x,
        level + CUBE_DROP + CUBE_HALF,
        0.5 * POOL_TANK.z,
    )
}

/// What a floating-box run measured, besides the trace.
struct BoxMeasured {
    /// The fluid at the end.
    positions: Vec<Vector>,
    /// Volume of one particle at rest density, m³.
    rest_volume: f32,
    /// Centre height at release, m.
    release_y: f32,
    clock: Clock,
    substeps: u64,
    peak: f64,
    fluid_states: Option<(usize, usize, usize)>,
    health: Health,
}

/// Assembles a [`BoxRun`].
fn box_run(
    args: &Args,
    library: Lib,
    threads: usize,
    trace: &BoxTrace,
    m: BoxMeasured,
    settings: serde_json::Value,
) -> BoxRun {
    let t = trace.summary();
    let simulated = trace.frames.last().map_or(0.0, |f| f.0);
    let release_s = frames_for(args.box_settle) as f64 * FRAME as f64;
    let centre = cube_start(0.0);
    let level = measured_level(&m.positions, Some(centre), m.rest_volume);
    let cube_volume = (2.0 * CUBE_HALF).powi(3);
    let displaced = cube_volume * (CUBE_DENSITY / RHO0).min(1.0);
    let level_from_volume =
        (m.positions.len() as f32 * m.rest_volume + displaced) / (POOL_TANK.x * POOL_TANK.z);
    BoxRun {
        library,
        fluid_sleep: (library == Lib::Sleepy).then_some(args.fluid_sleep),
        threads,
        particles: m.positions.len(),
        simulated_s: simulated,
        release_s,
        release_y: m.release_y,
        wall_s: m.clock.wall,
        cpu_s: m.clock.cpu,
        wall_per_simulated_s: m.clock.wall / simulated.max(1e-9),
        substeps: m.substeps,
        peak_mb: m.peak,
        rest_y: t.rest_y,
        rest_y_range: t.range,
        level,
        level_from_volume,
        draft: level - (t.rest_y - CUBE_HALF),
        archimedes_draft: CUBE_DENSITY / RHO0 * 2.0 * CUBE_HALF,
        slept: t.first_sleep.is_some(),
        first_sleep_s: t.first_sleep,
        first_sleep_after_release_s: t.first_sleep.map(|s| s - release_s),
        asleep_share_after_first: t.share,
        woke: t.woke,
        asleep_at_end: t.at_end,
        fluid_states: m.fluid_states,
        trace: trace.sampled(),
        health: m.health,
        settings,
    }
}

fn sleepy_box(args: &Args, threads: usize) -> Res<BoxRun> {
    let sleep = match args.fluid_sleep {
        FluidSleep::Off => SleepMode::Off,
        FluidSleep::Adaptive => SleepMode::Adaptive(AdaptiveSleep::default()),
    };
    let points = lattice(Vector::ZERO, POOL_BLOCK);
    let mut fluid = FluidWorld::builder().spacing(S).sleep(sleep).build()?;
    fluid.add_box_tank(Vector::ZERO, POOL_TANK, BoundaryOptions::default())?;
    fluid.add_particles(&points, |_| Vector::ZERO)?;
    let rest_volume = fluid.particle_mass() / RHO0;
    let mut physics = PhysicsWorld::default();
    let mut coupling = RapierCoupling::new(CouplingMode::Lockstep);
    let mut health = Health::new(3.0 * (2.0 * G * (POOL_BLOCK.y + 0.1)).sqrt());
    let mut trace = BoxTrace { frames: Vec::new() };
    let (mut clock, mut substeps, mut woken) = (Clock::default(), 0u64, 0u64);
    let (mut body, mut release_y) = (None, 0.0);
    let settle = frames_for(args.box_settle);
    for f in 1..=frames_for(args.box_until) {
        if f == settle + 1 {
            let pos: Vec<Vector> = fluid.particles().map(|p| p.position).collect();
            let start = cube_start(measured_level(&pos, None, rest_volume));
            release_y = start.y;
            let (b, _) = physics.insert(
                RigidBodyBuilder::dynamic().translation(start),
                ColliderBuilder::cuboid(CUBE_HALF, CUBE_HALF, CUBE_HALF).density(CUBE_DENSITY),
            );
            body = Some(b);
        }
        let r = clock.time(|| coupling.step(&mut fluid, &mut physics, FRAME, &(), &()));
        match r {
            Ok(r) => {
                substeps += r.fluid.substeps as u64;
                woken += r.bodies_woken as u64;
            }
            Err(e) => {
                health.error = Some(e.to_string());
                break;
            }
        }
        for p in fluid.particles() {
            health.observe(p.position, p.velocity);
        }
        if let Some(b) = body {
            let rb = &physics.bodies[b];
            let (y, sleeping) = (rb.translation().y, rb.is_sleeping());
            trace.frames.push((f as f64 * FRAME as f64, y, sleeping));
            if f % 30 == 0 {
                eprintln!(
                    "    sleepy box t = {:.2} s, y = {y:.4}, sleeping {sleeping}, {:.1} s",
                    f as f32 * FRAME,
                    clock.wall
                );
            }
        }
    }
    let peak = peak_mb();
    let positions: Vec<Vector> = fluid.particles().map(|p| p.position).collect();
    health.finish(&positions, POOL_TANK);
    let c = fluid.state_counts();
    let settings = serde_json::json!({
        "coupling": "RapierCoupling Lockstep, default options (body_wake on), Rapier sleeping on",
        "fluid_sleep": args.fluid_sleep,
        "speed_of_sound": fluid.speed_of_sound(),
        "kinematic_viscosity": fluid.kinematic_viscosity(),
        "bodies_woken_by_fluid": woken,
    });
    let measured = BoxMeasured {
        positions,
        rest_volume,
        release_y,
        clock,
        substeps,
        peak,
        fluid_states: Some((c.awake, c.intermediate, c.asleep)),
        health,
    };
    Ok(box_run(
        args,
        Lib::Sleepy,
        threads,
        &trace,
        measured,
        settings,
    ))
}

fn salva_box(args: &Args, threads: usize) -> Res<BoxRun> {
    let points = lattice(Vector::ZERO, POOL_BLOCK);
    let c_s = sleepy_speed_of_sound(&points);
    let visc = args
        .salva_viscosity
        .unwrap_or_else(|| matched_salva_viscosity(c_s));
    let mut pipeline = FluidsPipeline::new(RADIUS, SMOOTHING);
    pipeline.liquid_world.add_fluid(salva_fluid(&points, visc));
    let tank = box_tank_samples(Vector::ZERO, POOL_TANK, S);
    pipeline.liquid_world.add_boundary(Boundary::new(
        tank.iter().map(|p| to_salva(*p)).collect(),
        InteractionGroups::all(),
    ));
    let rest_volume = pipeline.liquid_world.fluids().as_slice()[0].default_particle_volume();
    let mut physics = PhysicsWorld::default();
    let mut health = Health::new(3.0 * (2.0 * G * (POOL_BLOCK.y + 0.1)).sqrt());
    let mut trace = BoxTrace { frames: Vec::new() };
    let n_sub = args.salva_substeps.max(1);
    let dt = FRAME / n_sub as f32;
    let (mut clock, mut substeps) = (Clock::default(), 0u64);
    let (mut body, mut release_y, mut n_samples) = (None, 0.0, 0);
    let settle = frames_for(args.box_settle);
    for f in 1..=frames_for(args.box_until) {
        if f == settle + 1 {
            let fl = &pipeline.liquid_world.fluids().as_slice()[0];
            let pos: Vec<Vector> = fl.positions.iter().map(from_salva).collect();
            let start = cube_start(measured_level(&pos, None, rest_volume));
            release_y = start.y;
            let (b, collider) = physics.insert(
                RigidBodyBuilder::dynamic().translation(start),
                ColliderBuilder::cuboid(CUBE_HALF, CUBE_HALF, CUBE_HALF).density(CUBE_DENSITY),
            );
            // the cube's samples where sleepy-sph's coupling puts them: 0.6 spacing behind the
            // faces, in the collider's frame
            let samples = sample_shape(
                physics.colliders[collider].shape(),
                &SamplingOptions::new(S),
            )?;
            n_samples = samples.len();
            let cube_boundary = pipeline
                .liquid_world
                .add_boundary(Boundary::new(Vec::new(), InteractionGroups::all()));
            pipeline.coupling.register_coupling(
                cube_boundary,
                collider,
                ColliderSampling::StaticSampling(samples.iter().map(|p| to_salva(*p)).collect()),
            );
            body = Some(b);
        }
        clock.time(|| {
            for _ in 0..n_sub {
                let gravity = physics.gravity;
                pipeline.step(&gravity, dt, &physics.colliders, &mut physics.bodies);
                physics.integration_parameters.dt = dt;
                physics.step();
            }
        });
        substeps += n_sub as u64;
        let fl = &pipeline.liquid_world.fluids().as_slice()[0];
        for (p, v) in fl.positions.iter().zip(&fl.velocities) {
            health.observe(from_salva(p), from_salva(v));
        }
        if let Some(b) = body {
            let rb = &physics.bodies[b];
            let (y, sleeping) = (rb.translation().y, rb.is_sleeping());
            trace.frames.push((f as f64 * FRAME as f64, y, sleeping));
            if f % 30 == 0 {
                eprintln!(
                    "    salva box t = {:.2} s, y = {y:.4}, sleeping {sleeping}, {:.1} s",
                    f as f32 * FRAME,
                    clock.wall
                );
            }
        }
    }
    let peak = peak_mb();
    let fl = &pipeline.liquid_world.fluids().as_slice()[0];
    let positions: Vec<Vector> = fl.positions.iter().map(from_salva).collect();
    health.finish(&positions, POOL_TANK);
    let settings = serde_json::json!({
        "coupling": "ColliderCouplingSet, StaticSampling of the cube (sleepy-sph's sampler), Rapier (sleeping on) stepped after every salva substep",
        "substeps_per_frame": n_sub,
        "dt": dt,
        "dfsph": dfsph_settings(pipeline.dfsph_parameters()),
        "artificial_viscosity_coefficient": visc,
        "cube_samples": n_samples,
    });
    let measured = BoxMeasured {
        positions,
        rest_volume,
        release_y,
        clock,
        substeps,
        peak,
        fluid_states: None,
        health,
    };
    Ok(box_run(
        args,
        Lib::Salva,
        threads,
        &trace,
        measured,
        settings,
    ))
}
