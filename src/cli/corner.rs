//! The corner dam break run of `sleepy-sph bench --scene corner-dam-break` and `sleepy-sph
//! compare`: the shipped scene ([`Scene::corner_dam_break`]) at a chosen particle count,
//! sleeping mode, solver and jitter, run fluid only to a chosen time, with the awake fraction
//! and density error every 0.1 s and free-surface height maps at 1, 2, 4 and 6 s.
//!
//! `examples/corner_thresholds.rs` compiles this file too (`#[path]`), so that its JSON is the
//! one `compare` reads.

use serde::{Deserialize, Serialize};
use sleepy_sph::math::Vector;
use sleepy_sph::scene::Scene;
use sleepy_sph::{FluidWorld, SleepMode, SolverParams, SphResult};
use std::time::Instant;

/// Name of a sleeping mode as the command line spells it.
pub fn sleep_name(m: &SleepMode) -> &'static str {
    match m {
        SleepMode::Off => "off",
        SleepMode::Paper(_) => "paper",
        SleepMode::Adaptive(_) => "adaptive",
    }
}

/// What the corner dam break run measured (`sleepy-sph bench --scene corner-dam-break`).
#[derive(Debug, Clone, Serialize, Deserialize)]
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
    /// Kinetic energy the sleeping strategy removed over the run (the velocities of the
    /// particles that stopped), J.
    #[serde(default)]
    pub sleep_energy_removed: f64,
    /// The same per simulated second, J/s.
    #[serde(default)]
    pub sleep_energy_removed_per_s: f64,
    /// Magnitude of the summed momentum the sleeping strategy removed, per simulated second,
    /// kg m/s².
    #[serde(default)]
    pub sleep_momentum_removed_per_s: f64,
    /// The fluid's initial potential energy above the tank floor, J (the scale of the energy
    /// removed).
    #[serde(default)]
    pub initial_potential_energy: f64,
}

/// The corner dam break of the shipped scene with the run's overrides: about `particles`
/// particles, the sleeping mode, the solver parameters and the jitter (spacings).
pub fn corner_scene(
    particles: usize,
    sleep: SleepMode,
    solver: SolverParams,
    jitter: f32,
) -> Result<Scene, Box<dyn std::error::Error>> {
    let mut scene = Scene::corner_dam_break();
    scene.set_particle_count(particles as u64)?;
    scene.sleep = sleep;
    scene.solver = solver;
    scene.block_jitter = jitter;
    Ok(scene)
}

/// Runs the corner dam break to `until` seconds, fluid only (the tank's own walls, no Rapier),
/// recording what [`CornerResult`] holds; with `progress`, a line on stderr every 0.1 s.
pub fn run_corner(
    particles: usize,
    sleep: SleepMode,
    solver: SolverParams,
    jitter: f32,
    until: f64,
    progress: bool,
) -> Result<CornerResult, Box<dyn std::error::Error>> {
    let scene = corner_scene(particles, sleep, solver, jitter)?;
    let mut world = scene.build()?.fluid;
    Ok(record_corner(&mut world, &scene, until, progress)?)
}

fn record_corner(
    world: &mut FluidWorld,
    scene: &Scene,
    until: f64,
    progress: bool,
) -> SphResult<CornerResult> {
    let checkpoints = [1.0f64, 2.0, 4.0, 6.0];
    let frame = 0.1f64;
    let mut out = CornerResult {
        sleep: sleep_name(&scene.sleep).into(),
        particles: world.num_particles(),
        spacing: scene.spacing(),
        jitter: scene.block_jitter,
        threads: rayon::current_num_threads(),
        wall_s: 0.0,
        steps: 0,
        simulated_s: 0.0,
        awake_fraction: Vec::new(),
        density_error_mean: 0.0,
        density_error_max: 0.0,
        height_maps: Vec::new(),
        sleep_energy_removed: 0.0,
        sleep_energy_removed_per_s: 0.0,
        sleep_momentum_removed_per_s: 0.0,
        initial_potential_energy: {
            let (m, g) = (
                world.particle_mass() as f64,
                world.gravity().length() as f64,
            );
            world.particles().map(|p| m * g * p.position.y as f64).sum()
        },
    };
    let mut momentum = Vector::ZERO;
    let start = Instant::now();
    let mut frames = 0u32;
    let mut k = 1u32;
    while (k as f64) * frame <= until + 1e-9 {
        let target = k as f64 * frame;
        while world.time() < target - 1e-7 {
            let r = world.step_frame((target - world.time()) as f32)?;
            out.steps += r.substeps as u64;
            out.sleep_energy_removed += r.sleep_energy_removed;
            momentum += r.sleep_momentum_removed;
        }
        let n = world.num_particles() as f64;
        let counts = world.state_counts();
        let (a, i) = (counts.awake, counts.intermediate);
        out.awake_fraction
            .push((target, a as f64 / n, (a + i) as f64 / n));
        let err = world.density_error();
        out.density_error_mean += err.mean as f64;
        out.density_error_max = out.density_error_max.max(err.max);
        frames += 1;
        if checkpoints.iter().any(|&c| (c - target).abs() < 1e-6) {
            out.height_maps
                .push((target, height_map(world, (0.0, 0.0), (1.0, 1.0), 50)));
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
    let t = out.simulated_s.max(1e-9);
    out.sleep_energy_removed_per_s = out.sleep_energy_removed / t;
    out.sleep_momentum_removed_per_s = momentum.length() as f64 / t;
    Ok(out)
}

/// Free-surface height map: for each column of a regular grid over the floor `lo..hi` (x, z)
/// with `cells` columns per side, the height of the highest particle in it plus half a spacing
/// (0 for an empty column), in units of `spacing`.
pub fn height_map(world: &FluidWorld, lo: (f32, f32), hi: (f32, f32), cells: usize) -> Vec<f32> {
    let s = world.fluid_params().spacing;
    let mut h = vec![0.0f32; cells * cells];
    let (dx, dz) = ((hi.0 - lo.0) / cells as f32, (hi.1 - lo.1) / cells as f32);
    for p in world.particles() {
        let i = ((p.position.x - lo.0) / dx).floor();
        let k = ((p.position.z - lo.1) / dz).floor();
        if i < 0.0 || k < 0.0 || i >= cells as f32 || k >= cells as f32 {
            continue;
        }
        let c = &mut h[k as usize * cells + i as usize];
        *c = c.max(p.position.y / s + 0.5);
    }
    h
}

/// RMS difference of two runs' height maps at each common checkpoint, in spacings.
pub fn compare_height_maps(a: &CornerResult, b: &CornerResult) -> Vec<(f64, f64)> {
    a.height_maps
        .iter()
        .filter_map(|(t, ha)| {
            let (_, hb) = b.height_maps.iter().find(|(tb, _)| (tb - t).abs() < 1e-6)?;
            Some((*t, rms_difference(ha, hb)))
        })
        .collect()
}

/// RMS difference of two height maps (of [`height_map`], in spacings) over their common
/// columns.
pub fn rms_difference(a: &[f32], b: &[f32]) -> f64 {
    let n = a.len().min(b.len()).max(1);
    let sq: f64 = a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum();
    (sq / n as f64).sqrt()
}
