//! The benchmark behind `sleepy-sph bench`.

use crate::error::SphResult;
use crate::scenes::DamBreak;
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

/// Runs the benchmark on the current rayon pool.
pub fn run(opts: &BenchOptions) -> SphResult<BenchResult> {
    let scene = DamBreak {
        particles: opts.particles,
    };
    let mut world = scene.build(FluidWorldBuilder::new().solver(opts.solver))?;
    let mut t = 0.0f32;
    while t < opts.warmup_s {
        let r = world.step_frame(opts.warmup_s - t)?;
        t += r.simulated as f32;
    }
    let t_sim0 = world.time();
    let mut times = crate::stats::StageTimes::default();
    let mut rebuilds = 0u32;
    let start = Instant::now();
    for _ in 0..opts.steps {
        let s = world.substep(1.0)?;
        times.add(&s.times);
        rebuilds += s.rebuilt_neighbors as u32;
    }
    let wall = start.elapsed().as_secs_f64();
    let simulated = world.time() - t_sim0;
    let n = world.num_particles();
    let (em, ex) = world.density_error();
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
    })
}
