//! `sleepy-sph bench` and `sleepy-sph compare`: the solver benchmark on its own scenes (a dam
//! break and a settled pool, defined here), the corner dam break run ([`super::corner`]), the
//! harbour's settled world ([`super::harbor`]), the partly active pool ([`super::partly`]), and
//! the memory reading from `/proc` they report.

use super::CliResult;
use super::corner::{self, CornerResult, sleep_name};
use super::harbor;
use super::partly;
use serde::Serialize;
use sleepy_sph::math::Vector;
use sleepy_sph::params::{SleepMode, SolverParams, SpeedOfSound};
use sleepy_sph::stats::StageTimes;
use sleepy_sph::{
    BoundaryOptions, DensityError, FluidWorld, FluidWorldBuilder, ParticleId, SphResult,
    StateCounts,
};
use std::error::Error;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Spacing that puts about `particles` particles on a lattice filling a block of size `block`.
fn spacing_for(block: Vector, particles: usize) -> f32 {
    (block.x * block.y * block.z / particles.max(1) as f32).cbrt()
}

/// The benchmark's dam break, fluid only: a block of water `0.5 m` long (x), `0.5 m` high and
/// across the tank's `0.4 m` width, against the back wall of an open tank `1.6 m` long and
/// `0.8 m` high. The spacing is chosen so that the block holds about `particles` particles.
#[derive(Debug, Clone, Copy, PartialEq)]
struct DamBreak {
    /// Approximate number of fluid particles.
    particles: usize,
}

impl DamBreak {
    /// Tank inner size (x, y, z) in m.
    const TANK: Vector = Vector::new(1.6, 0.8, 0.4);
    /// Water block size (x, y, z) in m.
    const WATER: Vector = Vector::new(0.5, 0.5, 0.4);

    /// Builds the world from a builder (whose spacing is overridden).
    fn build(&self, builder: FluidWorldBuilder) -> SphResult<FluidWorld> {
        let s = spacing_for(Self::WATER, self.particles);
        let mut w = builder.spacing(s).build()?;
        w.add_box_tank(Vector::ZERO, Self::TANK, BoundaryOptions::default())?;
        w.add_block(Vector::ZERO, Self::WATER)?;
        Ok(w)
    }
}

/// A pool at rest for the sleeping benchmark: a box tank `SIDE × SIDE` m of floor, water
/// `DEPTH` deep, the spacing chosen for about `particles` particles.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SettledPool {
    /// Approximate number of fluid particles.
    particles: usize,
}

impl SettledPool {
    /// Tank floor side in m.
    const SIDE: f32 = 1.0;
    /// Water depth in m.
    const DEPTH: f32 = 0.3;

    /// Builds the world from a builder (whose spacing is overridden).
    fn build(&self, builder: FluidWorldBuilder) -> SphResult<FluidWorld> {
        let water = Vector::new(Self::SIDE, Self::DEPTH, Self::SIDE);
        let s = spacing_for(water, self.particles);
        let mut w = builder
            .spacing(s)
            .speed_of_sound(SpeedOfSound::Fixed(
                10.0 * (2.0 * 9.81 * Self::DEPTH).sqrt(),
            ))
            .build()?;
        w.add_box_tank(
            Vector::ZERO,
            Vector::new(Self::SIDE, Self::DEPTH + 0.2, Self::SIDE),
            BoundaryOptions::default(),
        )?;
        w.add_block(Vector::ZERO, water)?;
        Ok(w)
    }
}

/// What the benchmark measured (the JSON object `sleepy-sph bench --json` prints).
#[derive(Debug, Clone, Serialize)]
pub(crate) struct BenchResult {
    /// Scene name.
    pub(crate) scene: String,
    /// Fluid particles.
    pub(crate) particles: usize,
    /// Boundary particles.
    pub(crate) boundary_particles: usize,
    /// Timed steps.
    pub(crate) steps: u32,
    /// Worker threads.
    pub(crate) threads: usize,
    /// Wall time of the timed steps, s.
    pub(crate) wall_s: f64,
    /// Simulated time the timed steps covered, s.
    pub(crate) simulated_s: f64,
    /// Mean time step, s.
    pub(crate) dt_mean: f64,
    /// Fluid particles × steps / wall seconds.
    pub(crate) particle_steps_per_s: f64,
    /// Wall seconds per simulated second.
    pub(crate) wall_s_per_simulated_s: f64,
    /// Mean number of fluid and boundary neighbours closer than the support (self excluded).
    pub(crate) neighbors_mean: f32,
    /// Share of step time spent re-sorting and building neighbour lists.
    pub(crate) neighbor_search_fraction: f64,
    /// Share of the timed steps that rebuilt the neighbour lists.
    pub(crate) neighbor_rebuild_fraction: f64,
    /// Wall seconds of each stage of the substep, summed over the timed steps (where the
    /// time goes: docs/performance.md).
    pub(crate) stage_s: StageTimes,
    /// Peak resident memory / fluid particles.
    pub(crate) bytes_per_particle: f64,
    /// Bytes of the world's own arrays / fluid particles.
    pub(crate) heap_bytes_per_particle: f64,
    /// Mean of `max(0, rho/rho0 - 1)` after the timed steps.
    pub(crate) density_error_mean: f32,
    /// Max of `max(0, rho/rho0 - 1)` after the timed steps.
    pub(crate) density_error_max: f32,
    /// Speed of sound in use, m/s.
    pub(crate) speed_of_sound: f32,
    /// Instruction set of the neighbour loops.
    pub(crate) simd: &'static str,
    /// Sleeping mode (`off`, `paper`, `adaptive`).
    pub(crate) sleep: String,
    /// Awake particles after the timed steps.
    pub(crate) awake: usize,
    /// Intermediate particles after the timed steps.
    pub(crate) intermediate: usize,
    /// Asleep particles after the timed steps.
    pub(crate) asleep: usize,
    /// Mean wall time of one timed step, s.
    pub(crate) step_time_s: f64,
    /// Mean particles processed (Awake + Intermediate) per timed step.
    pub(crate) processed_mean: f64,
    /// Simulated seconds of the untimed settle phase (settled-pool, settled-bodies and
    /// partly-active only).
    pub(crate) settle_s: f64,
}

/// Options of a benchmark run.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Scene name (`dam-break`, `settled-pool`, `settled-bodies` or `partly-active`).
    pub scene: String,
    /// Approximate fluid particles.
    pub particles: usize,
    /// Timed steps.
    pub steps: u32,
    /// Simulated time before timing starts, s (dam-break: of the dam break; partly-active: of
    /// the drive, after the settle).
    pub warmup_s: f32,
    /// partly-active: the stirred fraction of the particles (`--active`).
    pub active: f64,
    /// Solver parameters (skin, CFL factor, ...).
    pub solver: SolverParams,
    /// Sleeping mode.
    pub sleep: SleepMode,
    /// Print one JSON object as the last line.
    pub json: bool,
}

/// Peak resident set size of this process in bytes (`VmHWM` of `/proc/self/status`; 0 where it
/// cannot be read).
pub(crate) fn peak_rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        })
        .map(|kb| kb * 1024)
        .unwrap_or(0)
}

/// Runs the benchmark (scene `dam-break` or `settled-pool`) on the current rayon pool.
fn run(opts: &BenchOptions) -> SphResult<BenchResult> {
    let builder = FluidWorldBuilder::new()
        .solver(opts.solver)
        .sleep(opts.sleep);
    let mut settle_s = 0.0;
    let mut world = match opts.scene.as_str() {
        "settled-pool" => {
            let scene = SettledPool {
                particles: opts.particles,
            };
            let mut w = scene.build(builder)?;
            settle_s = settle(&mut w, opts.sleep != SleepMode::Off)?;
            w
        }
        _ => {
            let scene = DamBreak {
                particles: opts.particles,
            };
            let mut w = scene.build(builder)?;
            let mut t = 0.0f32;
            while t < opts.warmup_s {
                let r = w.step_frame(opts.warmup_s - t)?;
                t += r.simulated as f32;
            }
            w
        }
    };
    let t_sim0 = world.time();
    let mut times = StageTimes::default();
    let mut rebuilds = 0u32;
    let mut processed = 0usize;
    let start = Instant::now();
    for _ in 0..opts.steps {
        let s = world.substep(1.0)?;
        times.add(&s.times);
        rebuilds += s.rebuilt_neighbors as u32;
        processed += s.processed;
    }
    let timed = Timed {
        times,
        rebuilds,
        processed,
        wall: start.elapsed().as_secs_f64(),
        simulated: world.time() - t_sim0,
    };
    Ok(BenchResult::measured(
        opts.scene.clone(),
        &world,
        opts,
        &timed,
        settle_s,
    ))
}

/// What a timed loop of `opts.steps` substeps collected.
pub(crate) struct Timed {
    /// Stage times summed over the substeps.
    pub times: StageTimes,
    /// Substeps that rebuilt the neighbour lists.
    pub rebuilds: u32,
    /// Awake + Intermediate particles summed over the substeps.
    pub processed: usize,
    /// Wall time of the loop, s.
    pub wall: f64,
    /// Simulated time it covered, s.
    pub simulated: f64,
}

impl BenchResult {
    /// The figures of a timed loop over `world`, read after it.
    pub(crate) fn measured(
        scene: String,
        world: &FluidWorld,
        opts: &BenchOptions,
        t: &Timed,
        settle_s: f64,
    ) -> Self {
        let n = world.num_particles();
        let steps = opts.steps.max(1) as f64;
        let DensityError { mean: em, max: ex } = world.density_error();
        let StateCounts {
            awake,
            intermediate,
            asleep,
        } = world.state_counts();
        Self {
            scene,
            particles: n,
            boundary_particles: world.num_boundary_particles(),
            steps: opts.steps,
            threads: rayon::current_num_threads(),
            wall_s: t.wall,
            simulated_s: t.simulated,
            dt_mean: t.simulated / steps,
            particle_steps_per_s: n as f64 * opts.steps as f64 / t.wall,
            wall_s_per_simulated_s: t.wall / t.simulated,
            neighbors_mean: world.mean_neighbor_count(),
            neighbor_search_fraction: t.times.neighbors / t.times.total(),
            neighbor_rebuild_fraction: t.rebuilds as f64 / steps,
            stage_s: t.times,
            bytes_per_particle: peak_rss_bytes() as f64 / n as f64,
            heap_bytes_per_particle: world.heap_bytes() as f64 / n as f64,
            density_error_mean: em,
            density_error_max: ex,
            speed_of_sound: world.speed_of_sound().unwrap_or(0.0),
            simd: world.simd_in_use(),
            sleep: sleep_name(&opts.sleep).into(),
            awake,
            intermediate,
            asleep,
            step_time_s: t.wall / steps,
            processed_mean: t.processed as f64 / steps,
            settle_s,
        }
    }
}

/// The untimed settle phase of `settled-pool` and `partly-active`: velocities damped (×0.98
/// per substep) for 0.3 s, then undamped steps until every particle sleeps (sleeping modes, at
/// most 4 s) or for 0.3 s (sleeping off). Returns the simulated time it took.
pub(crate) fn settle(world: &mut FluidWorld, sleeping: bool) -> SphResult<f64> {
    let ids: Vec<ParticleId> = world.particles().map(|p| p.id).collect();
    while world.time() < 0.3 {
        world.substep(1.0)?;
        for &id in &ids {
            let v = world.particle(id).map(|p| p.velocity).unwrap_or_default();
            world.set_velocity(id, v * 0.98)?;
        }
    }
    let limit = if sleeping { 4.3 } else { 0.6 };
    while world.time() < limit {
        let s = world.substep(1.0)?;
        if sleeping && s.asleep == world.num_particles() {
            break;
        }
    }
    Ok(world.time())
}

/// `sleepy-sph bench --scene dam-break|settled-pool|settled-bodies|partly-active`: prints the
/// figures of [`BenchResult`] (or of the scene's own result, which contains them), one per
/// line or (with `--json`) as one JSON object.
pub fn bench(opts: &BenchOptions) -> CliResult {
    opts.solver.validate()?;
    if opts.particles == 0 {
        return Err("--particles must be at least 1".into());
    }
    if opts.steps == 0 {
        return Err("--steps must be at least 1".into());
    }
    let s = if opts.scene == "settled-bodies" {
        serde_json::to_string(&harbor::settled_bodies(opts)?)?
    } else if opts.scene == "partly-active" {
        serde_json::to_string(&partly::run(opts)?)?
    } else {
        serde_json::to_string(&run(opts)?)?
    };
    if opts.json {
        println!("{s}");
    } else {
        let v: serde_json::Value = serde_json::from_str(&s)?;
        for (k, val) in v.as_object().into_iter().flatten() {
            println!("{k:28} {val}");
        }
    }
    Ok(())
}

/// `sleepy-sph bench --scene corner-dam-break`: runs [`corner::run_corner_with`] (with the
/// `--viscosity-alpha`, `--maps-at` and `--stop-at-rest` of `extras`), writes the whole
/// result to `out` (JSON) if given and prints a summary as one JSON object.
pub fn corner(
    particles: usize,
    sleep: SleepMode,
    solver: SolverParams,
    jitter: f32,
    until: f64,
    out: Option<PathBuf>,
    extras: &corner::CornerExtras,
) -> CliResult {
    solver.validate()?;
    if particles == 0 {
        return Err("--particles must be at least 1".into());
    }
    if !(until.is_finite() && until > 0.0) {
        return Err(format!("--until must be positive, got {until}").into());
    }
    if !(jitter.is_finite() && jitter >= 0.0) {
        return Err(format!("--jitter must be non-negative, got {jitter}").into());
    }
    if let Some(alpha) = extras.viscosity_alpha
        && !(alpha.is_finite() && alpha >= 0.0)
    {
        return Err(format!("--viscosity-alpha must be non-negative, got {alpha}").into());
    }
    corner::check_map_times(&extras.maps_at, until)?;
    let r = corner::run_corner_with(particles, sleep, solver, jitter, until, true, extras)?;
    let text = serde_json::to_string(&r)?;
    if let Some(path) = out {
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, &text).map_err(|e| format!("--out {}: {e}", path.display()))?;
        std::fs::rename(&tmp, &path).map_err(|e| format!("--out {}: {e}", path.display()))?;
    }
    let summary = serde_json::json!({
        "scene": "corner-dam-break",
        "sleep": r.sleep,
        "particles": r.particles,
        "threads": r.threads,
        "wall_s": r.wall_s,
        "steps": r.steps,
        "simulated_s": r.simulated_s,
        "density_error_mean": r.density_error_mean,
        "density_error_max": r.density_error_max,
        "awake_fraction_mean": r.awake_fraction.iter().map(|a| a.1).sum::<f64>() / r.awake_fraction.len().max(1) as f64,
        "active_fraction_mean": r.awake_fraction.iter().map(|a| a.2).sum::<f64>() / r.awake_fraction.len().max(1) as f64,
        "sleep_energy_removed_J": r.sleep_energy_removed,
        "sleep_energy_removed_J_per_s": r.sleep_energy_removed_per_s,
        "sleep_momentum_removed_per_s": r.sleep_momentum_removed_per_s,
        "initial_potential_energy_J": r.initial_potential_energy,
        "viscosity_alpha": r.viscosity_alpha,
        "cpu_s": r.cpu_s,
        "rest_time_s": r.rest_time,
        "height_sd_last": r.height_sd.last().map(|s| s.1),
        "height_map_times": r.height_maps.iter().map(|m| m.0).collect::<Vec<_>>(),
    });
    println!("{summary}");
    Ok(())
}

/// `sleepy-sph compare A B`: the RMS of two corner dam break results' height maps at each
/// common checkpoint, and their wall times, as one JSON object.
pub fn compare(a: &Path, b: &Path) -> CliResult {
    let read = |p: &Path| -> Result<CornerResult, Box<dyn Error>> {
        let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
        Ok(serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?)
    };
    let (ra, rb) = (read(a)?, read(b)?);
    let rows = corner::compare_height_maps(&ra, &rb);
    let obj: Vec<_> = rows
        .iter()
        .map(|(t, rms)| serde_json::json!({"t": t, "height_rms_spacings": rms}))
        .collect();
    println!(
        "{}",
        serde_json::json!({"a": ra.sleep, "b": rb.sleep, "wall_a": ra.wall_s, "wall_b": rb.wall_s, "speedup_b_over_a": ra.wall_s / rb.wall_s, "rms": obj})
    );
    Ok(())
}
