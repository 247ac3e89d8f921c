//! The benchmark behind `sleepy-sph bench`.

use crate::error::SphResult;
use crate::scenes::{CornerDamBreak, DamBreak, SettledPool};
use crate::world::FluidWorldBuilder;
use serde::Serialize;
use std::time::Instant;

/// What the benchmark measured (the JSON object `sleepy-sph bench --json` prints).
#[derive(Debug, Clone, Serialize)]
pub struct BenchResult {
    /// Scene name.
    pub scene: String,
    /// Fluid particles.
    pub particles: usize,
    /// Boundary particles.
    pub boundary_particles: usize,
    /// Timed steps.
    pub steps: u32,
    /// Worker threads.
    pub threads: usize,
    /// Wall time of the timed steps, s.
    pub wall_s: f64,
    /// Simulated time the timed steps covered, s.
    pub simulated_s: f64,
    /// Mean time step, s.
    pub dt_mean: f64,
    /// Fluid particles × steps / wall seconds.
    pub particle_steps_per_s: f64,
    /// Wall seconds per simulated second.
    pub wall_s_per_simulated_s: f64,
    /// Mean number of fluid and boundary neighbours closer than the support (self excluded).
    pub neighbors_mean: f32,
    /// Share of step time spent re-sorting and building neighbour lists.
    pub neighbor_search_fraction: f64,
    /// Share of the timed steps that rebuilt the neighbour lists.
    pub neighbor_rebuild_fraction: f64,
    /// Peak resident memory / fluid particles.
    pub bytes_per_particle: f64,
    /// Bytes of the world's own arrays / fluid particles.
    pub heap_bytes_per_particle: f64,
    /// Mean of `max(0, rho/rho0 - 1)` after the timed steps.
    pub density_error_mean: f32,
    /// Max of `max(0, rho/rho0 - 1)` after the timed steps.
    pub density_error_max: f32,
    /// Speed of sound in use, m/s.
    pub speed_of_sound: f32,
    /// Instruction set of the neighbour loops.
    pub simd: &'static str,
    /// Sleeping mode (`off`, `paper`, `adaptive`).
    pub sleep: String,
    /// Awake particles after the timed steps.
    pub awake: usize,
    /// Intermediate particles after the timed steps.
    pub intermediate: usize,
    /// Asleep particles after the timed steps.
    pub asleep: usize,
    /// Mean wall time of one timed step, s.
    pub step_time_s: f64,
    /// Mean particles processed (Awake + Intermediate) per timed step.
    pub processed_mean: f64,
    /// Simulated seconds of the untimed settle phase (settled-pool only).
    pub settle_s: f64,
}

/// Options of a benchmark run.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Scene name (`dam-break`).
    pub scene: String,
    /// Approximate fluid particles.
    pub particles: usize,
    /// Timed steps.
    pub steps: u32,
    /// Simulated time before timing starts, s.
    pub warmup_s: f32,
    /// Solver parameters (skin, CFL factor, ...).
    pub solver: crate::params::SolverParams,
    /// Sleeping mode.
    pub sleep: crate::params::SleepMode,
}

/// Name of a sleeping mode as the command line spells it.
pub fn sleep_name(m: &crate::params::SleepMode) -> &'static str {
    match m {
        crate::params::SleepMode::Off => "off",
        crate::params::SleepMode::Paper(_) => "paper",
        crate::params::SleepMode::Adaptive(_) => "adaptive",
    }
}

/// Peak resident set size of this process in bytes (Linux; 0 elsewhere).
pub fn peak_rss_bytes() -> u64 {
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
pub fn run(opts: &BenchOptions) -> SphResult<BenchResult> {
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
            settle_s = settle(&mut w, opts.sleep != crate::params::SleepMode::Off)?;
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
    let mut times = crate::stats::StageTimes::default();
    let mut rebuilds = 0u32;
    let mut processed = 0usize;
    let start = Instant::now();
    for _ in 0..opts.steps {
        let s = world.substep(1.0)?;
        times.add(&s.times);
        rebuilds += s.rebuilt_neighbors as u32;
        processed += s.processed;
    }
    let wall = start.elapsed().as_secs_f64();
    let simulated = world.time() - t_sim0;
    let n = world.num_particles();
    let (em, ex) = world.density_error();
    let (awake, intermediate, asleep) = world.state_counts();
    Ok(BenchResult {
        scene: opts.scene.clone(),
        particles: n,
        boundary_particles: world.num_boundary_particles(),
        steps: opts.steps,
        threads: rayon::current_num_threads(),
        wall_s: wall,
        simulated_s: simulated,
        dt_mean: simulated / opts.steps.max(1) as f64,
        particle_steps_per_s: n as f64 * opts.steps as f64 / wall,
        wall_s_per_simulated_s: wall / simulated,
        neighbors_mean: world.mean_neighbor_count(),
        neighbor_search_fraction: times.neighbors / times.total(),
        neighbor_rebuild_fraction: rebuilds as f64 / opts.steps.max(1) as f64,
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
        step_time_s: wall / opts.steps.max(1) as f64,
        processed_mean: processed as f64 / opts.steps.max(1) as f64,
        settle_s,
    })
}

/// The untimed settle phase of `settled-pool`: velocities damped (×0.98 per substep) for
/// 0.3 s, then undamped steps until every particle sleeps (sleeping modes, at most 4 s) or for
/// 0.3 s (sleeping off). Returns the simulated time it took.
fn settle(world: &mut crate::FluidWorld, sleeping: bool) -> SphResult<f64> {
    let ids: Vec<u32> = world.particles().map(|p| p.id).collect();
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

/// What the corner dam break run measured (`sleepy-sph bench --scene corner-dam-break`).
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct CornerResult {
    /// Sleeping mode.
    pub sleep: String,
    /// Fluid particles.
    pub particles: usize,
    /// Spacing in m.
    pub spacing: f32,
    /// Initial jitter in spacings.
    pub jitter: f32,
    /// Worker threads.
    pub threads: usize,
    /// Wall time of the whole run, s.
    pub wall_s: f64,
    /// Substeps.
    pub steps: u64,
    /// Simulated seconds.
    pub simulated_s: f64,
    /// `(time, awake fraction, (awake + intermediate) fraction)` every 0.1 s.
    pub awake_fraction: Vec<(f64, f64, f64)>,
    /// Mean over frames of the mean density error.
    pub density_error_mean: f64,
    /// Max over frames of the max density error.
    pub density_error_max: f32,
    /// Free-surface height maps (50 × 50 columns over the tank floor, heights in spacings) at
    /// the checkpoint times.
    pub height_maps: Vec<(f64, Vec<f32>)>,
}

/// Runs the corner dam break to `until` seconds, recording what [`CornerResult`] holds.
pub fn run_corner(
    particles: usize,
    sleep: crate::params::SleepMode,
    solver: crate::params::SolverParams,
    jitter: f32,
    until: f64,
    progress: bool,
) -> SphResult<CornerResult> {
    let scene = CornerDamBreak { particles, jitter };
    let mut world = scene.build(FluidWorldBuilder::new().solver(solver).sleep(sleep))?;
    let checkpoints = [1.0f64, 2.0, 4.0, 6.0];
    let frame = 0.1f64;
    let mut out = CornerResult {
        sleep: sleep_name(&sleep).into(),
        particles: world.num_particles(),
        spacing: scene.spacing(),
        jitter,
        threads: rayon::current_num_threads(),
        wall_s: 0.0,
        steps: 0,
        simulated_s: 0.0,
        awake_fraction: Vec::new(),
        density_error_mean: 0.0,
        density_error_max: 0.0,
        height_maps: Vec::new(),
    };
    let start = Instant::now();
    let mut frames = 0u32;
    let mut k = 1u32;
    while (k as f64) * frame <= until + 1e-9 {
        let target = k as f64 * frame;
        while world.time() < target - 1e-7 {
            let r = world.step_frame((target - world.time()) as f32)?;
            out.steps += r.substeps as u64;
        }
        let n = world.num_particles() as f64;
        let (a, i, _) = world.state_counts();
        out.awake_fraction
            .push((target, a as f64 / n, (a + i) as f64 / n));
        let (em, ex) = world.density_error();
        out.density_error_mean += em as f64;
        out.density_error_max = out.density_error_max.max(ex);
        frames += 1;
        if checkpoints.iter().any(|&c| (c - target).abs() < 1e-6) {
            out.height_maps.push((
                target,
                crate::scenes::height_map(&world, (0.0, 0.0), (1.0, 1.0), 50),
            ));
        }
        if progress {
            eprintln!(
                "t = {target:.1} s  awake {:.1} %  wall {:.0} s",
                100.0 * a as f64 / n,
                start.elapsed().as_secs_f64()
            );
        }
        k += 1;
    }
    out.wall_s = start.elapsed().as_secs_f64();
    out.simulated_s = world.time();
    out.density_error_mean /= frames.max(1) as f64;
    Ok(out)
}

/// RMS difference of two runs' height maps at each common checkpoint, in spacings.
pub fn compare_height_maps(a: &CornerResult, b: &CornerResult) -> Vec<(f64, f64)> {
    a.height_maps
        .iter()
        .filter_map(|(t, ha)| {
            let (_, hb) = b.height_maps.iter().find(|(tb, _)| (tb - t).abs() < 1e-6)?;
            let n = ha.len().min(hb.len()).max(1);
            let sq: f64 = ha
                .iter()
                .zip(hb)
                .map(|(x, y)| ((x - y) as f64).powi(2))
                .sum();
            Some((*t, (sq / n as f64).sqrt()))
        })
        .collect()
}
