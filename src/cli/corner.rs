//! The corner dam break run of `sleepy-sph bench --scene corner-dam-break` and `sleepy-sph
//! compare`: the shipped scene ([`Scene::corner_dam_break`]) at a chosen particle count,
//! sleeping mode, solver, jitter and (optionally) artificial viscosity, run fluid only to a
//! chosen time, with the awake fraction, density error and CPU time every 0.1 s, free-surface
//! height maps at 1, 2, 4 and 6 s and at chosen extra times, and the rest statistic of
//! `docs/sleeping.md` ("Event, then rest"): the standard deviation of the column heights about
//! their mean level every 0.05 s, and `T_rest`, the start of the first second throughout which
//! it stays below a quarter spacing (a height map is written at `T_rest + 1 s`, where that is
//! known, and the run can stop there).
//!
//! `examples/corner_thresholds.rs` compiles this file too (`#[path]`), so that its JSON is the
//! one `compare` reads.

use serde::{Deserialize, Serialize};
use sleepy_sph::math::Vector;
use sleepy_sph::params::Viscosity;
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
    /// Artificial viscosity coefficient alpha of the run (None: a kinematic viscosity, or a
    /// result written before this field).
    #[serde(default)]
    pub viscosity_alpha: Option<f32>,
    /// CPU time (user + system) of the whole process over the run (the scene's build
    /// excluded), s; 0 in results written before this field.
    #[serde(default)]
    pub cpu_s: f64,
    /// `(time, wall s, CPU s)` since the start of the run every 0.1 s, so that a run's cost
    /// up to any earlier time can be read off.
    #[serde(default)]
    pub cost: Vec<(f64, f64, f64)>,
    /// `(time, standard deviation of the column heights about their mean level in spacings,
    /// dry columns)` every [`REST_SAMPLE`] s, from the height map over the tank floor
    /// ([`height_sd`]: dry columns count as height 0).
    #[serde(default)]
    pub height_sd: Vec<(f64, f32, u32)>,
    /// `T_rest` ([`rest_time`]): the start of the first [`REST_WINDOW`] s throughout which the
    /// standard deviation of [`CornerResult::height_sd`] stays below [`REST_SD`] spacings, or
    /// None if the run did not come to rest (or ended within the window).
    #[serde(default)]
    pub rest_time: Option<f64>,
}

/// Sampling interval of the rest statistic, s (the slosh period is about a second).
pub const REST_SAMPLE: f64 = 0.05;
/// The rest statistic's threshold: standard deviation of the column heights, spacings.
pub const REST_SD: f32 = 0.25;
/// The time the rest statistic must stay below [`REST_SD`], s.
pub const REST_WINDOW: f64 = 1.0;

/// What a corner dam break run records beyond the defaults, and when it stops.
#[derive(Debug, Clone, Default)]
pub struct CornerExtras {
    /// Artificial viscosity coefficient alpha replacing the scene's (None: the scene's).
    pub viscosity_alpha: Option<f32>,
    /// Further height-map times, s: positive multiples of [`REST_SAMPLE`] (checked by
    /// [`check_map_times`]).
    pub maps_at: Vec<f64>,
    /// Stop as soon as `T_rest` is known, at `T_rest + REST_WINDOW` (its height map written),
    /// instead of at `until`.
    pub stop_at_rest: bool,
}

/// Checks extra height-map times against the run's end: each must be a positive multiple of
/// [`REST_SAMPLE`] s no later than `until`. Errors name `--maps-at`.
pub fn check_map_times(times: &[f64], until: f64) -> Result<(), String> {
    for &t in times {
        let k = t / REST_SAMPLE;
        if !(t.is_finite() && t > 0.0) || (k - k.round()).abs() > 1e-6 {
            return Err(format!(
                "--maps-at: {t} is not a positive multiple of {REST_SAMPLE} s"
            ));
        }
        if t > until + 1e-9 {
            return Err(format!("--maps-at: {t} s is after --until {until} s"));
        }
    }
    Ok(())
}

/// Standard deviation of a height map's columns about their mean level, in spacings, and the
/// number of dry columns. Dry columns (no particle, height 0) count with height 0: the mean
/// level is that of the water spread over the whole floor, so water that has not yet covered
/// the floor (the block at the start, a dry patch) is far from rest by this measure, and a
/// rest state has every column wet.
pub fn height_sd(map: &[f32]) -> (f32, u32) {
    let n = map.len().max(1) as f64;
    let mean = map.iter().map(|&h| h as f64).sum::<f64>() / n;
    let var = map.iter().map(|&h| (h as f64 - mean).powi(2)).sum::<f64>() / n;
    let dry = map.iter().filter(|&&h| h <= 0.0).count() as u32;
    (var.sqrt() as f32, dry)
}

/// `T_rest` of a series of `(time, statistic)` samples in time order: the time of the first
/// sample that starts a run of consecutive samples below `threshold` spanning at least
/// `window` s (the window's first and last samples included), or None.
pub fn rest_time(series: &[(f64, f32)], threshold: f32, window: f64) -> Option<f64> {
    let mut start: Option<f64> = None;
    for &(t, v) in series {
        if v < threshold {
            let s = *start.get_or_insert(t);
            if t - s >= window - 1e-6 {
                return Some(s);
            }
        } else {
            start = None;
        }
    }
    None
}

/// CPU time (user + system) of this process, s, from `/proc/self/stat` (whose times are in
/// units of USER_HZ, 1/100 s on Linux); NaN where that cannot be read.
pub fn process_cpu_s() -> f64 {
    cpu_s_from("/proc/self/stat")
}

/// CPU time (user + system) of the calling thread, s, from `/proc/thread-self/stat`; NaN where
/// that cannot be read.
pub fn thread_cpu_s() -> f64 {
    cpu_s_from("/proc/thread-self/stat")
}

fn cpu_s_from(path: &str) -> f64 {
    let Ok(stat) = std::fs::read_to_string(path) else {
        return f64::NAN;
    };
    // the fields after the command name in parentheses: state is field 3, utime 14, stime 15
    let Some((_, rest)) = stat.rsplit_once(')') else {
        return f64::NAN;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok());
    match (tick(11), tick(12)) {
        (Some(u), Some(s)) => (u + s) / 100.0,
        _ => f64::NAN,
    }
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

/// Runs the corner dam break to `until` seconds (or, with [`CornerExtras::stop_at_rest`], to
/// `T_rest + 1 s` if that is earlier), fluid only (the tank's own walls, no Rapier), recording
/// what [`CornerResult`] holds, with the extras' viscosity and height-map times; with
/// `progress`, a line on stderr every 0.1 s.
pub fn run_corner_with(
    particles: usize,
    sleep: SleepMode,
    solver: SolverParams,
    jitter: f32,
    until: f64,
    progress: bool,
    extras: &CornerExtras,
) -> Result<CornerResult, Box<dyn std::error::Error>> {
    let mut scene = corner_scene(particles, sleep, solver, jitter)?;
    if let Some(alpha) = extras.viscosity_alpha {
        scene.fluid.viscosity = Viscosity::Artificial { alpha };
        scene.fluid.validate()?;
    }
    check_map_times(&extras.maps_at, until)?;
    let mut world = scene.build()?.fluid;
    Ok(record_corner(&mut world, &scene, until, progress, extras)?)
}

fn record_corner(
    world: &mut FluidWorld,
    scene: &Scene,
    until: f64,
    progress: bool,
    extras: &CornerExtras,
) -> SphResult<CornerResult> {
    let checkpoints = [1.0f64, 2.0, 4.0, 6.0];
    // a frame per rest sample; awake fractions, density errors and cost every other one
    let per_second = (1.0 / REST_SAMPLE).round() as u32;
    let is_at = |t: f64, times: &[f64]| times.iter().any(|&c| (c - t).abs() < 1e-6);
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
        viscosity_alpha: match scene.fluid.viscosity {
            Viscosity::Artificial { alpha } => Some(alpha),
            Viscosity::Kinematic { .. } => None,
        },
        cpu_s: 0.0,
        cost: Vec::new(),
        height_sd: Vec::new(),
        rest_time: None,
    };
    let mut momentum = Vector::ZERO;
    let start = Instant::now();
    let cpu0 = process_cpu_s();
    let mut frames = 0u32;
    let mut k = 1u32;
    let mut sd_series: Vec<(f64, f32)> = Vec::new();
    while k as f64 / per_second as f64 <= until + 1e-9 {
        let target = k as f64 / per_second as f64;
        while world.time() < target - 1e-7 {
            let r = world.step_frame((target - world.time()) as f32)?;
            out.steps += r.substeps as u64;
            out.sleep_energy_removed += r.sleep_energy_removed;
            momentum += r.sleep_momentum_removed;
        }
        let map = height_map(world, (0.0, 0.0), (1.0, 1.0), 50);
        let (sd, dry) = height_sd(&map);
        out.height_sd.push((target, sd, dry));
        sd_series.push((target, sd));
        let at_rest = out.rest_time.is_none() && {
            out.rest_time = rest_time(&sd_series, REST_SD, REST_WINDOW);
            out.rest_time.is_some()
        };
        if checkpoints.iter().any(|&c| (c - target).abs() < 1e-6)
            || is_at(target, &extras.maps_at)
            || at_rest
        {
            out.height_maps.push((target, map));
        }
        let stop = at_rest && extras.stop_at_rest;
        if k % 2 != 0 && !stop {
            k += 1;
            continue;
        }
        out.cost.push((
            target,
            start.elapsed().as_secs_f64(),
            process_cpu_s() - cpu0,
        ));
        let n = world.num_particles() as f64;
        let counts = world.state_counts();
        let (a, i) = (counts.awake, counts.intermediate);
        out.awake_fraction
            .push((target, a as f64 / n, (a + i) as f64 / n));
        let err = world.density_error();
        out.density_error_mean += err.mean as f64;
        out.density_error_max = out.density_error_max.max(err.max);
        frames += 1;
        if progress {
            eprintln!(
                "t = {target:.2} s  awake {:.1} %  height sd {sd:.3}  dry {dry}  wall {:.0} s{}",
                100.0 * a as f64 / n,
                start.elapsed().as_secs_f64(),
                match (at_rest, out.rest_time) {
                    (true, Some(r)) => format!("  at rest since {r:.2} s"),
                    _ => String::new(),
                }
            );
        }
        if stop {
            break;
        }
        k += 1;
    }
    out.wall_s = start.elapsed().as_secs_f64();
    out.cpu_s = process_cpu_s() - cpu0;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples every 0.05 s of a decaying slosh `amp e^(-t/tau) |cos(pi t)|` (which crosses
    /// the threshold twice a second long before it stays below it).
    fn slosh(amp: f32, tau: f64, until: f64) -> Vec<(f64, f32)> {
        (1..=(until * 20.0).round() as u32)
            .map(|k| {
                let t = k as f64 / 20.0;
                (
                    t,
                    amp * ((-t / tau).exp() * (std::f64::consts::PI * t).cos().abs()) as f32,
                )
            })
            .collect()
    }

    #[test]
    fn rest_is_the_start_of_the_first_quiet_second() {
        let s = slosh(2.0, 2.0, 10.0);
        let r = rest_time(&s, REST_SD, REST_WINDOW).expect("comes to rest");
        // every sample of [r, r + 1] is below, and the sample before r is not
        assert!(
            s.iter()
                .filter(|p| p.0 >= r - 1e-9 && p.0 <= r + 1.0 + 1e-9)
                .all(|p| p.1 < REST_SD)
        );
        let before = s.iter().rfind(|p| p.0 < r - 1e-9).unwrap();
        assert!(before.1 >= REST_SD, "{before:?}");
        // the dips through the threshold at the slosh's nodes before that are not rest
        assert!(s.iter().any(|p| p.0 < r - 1.0 && p.1 < REST_SD));
        // the last crest above the threshold is at 4 s (2 e^-2 = 0.27): rest starts just after
        assert!(r > 4.0 && r < 4.3, "{r}");
    }

    #[test]
    fn no_rest_when_the_series_ends_inside_the_window_or_stays_above() {
        let mut s: Vec<(f64, f32)> = (1..=30).map(|k| (k as f64 / 20.0, 0.1)).collect();
        s[10].1 = 0.3;
        // below from 0.6 s to 1.5 s: 0.9 s, not a second
        assert_eq!(rest_time(&s, REST_SD, REST_WINDOW), None);
        s.push((1.55, 0.1));
        s.push((1.6, 0.2));
        assert_eq!(rest_time(&s, REST_SD, REST_WINDOW), Some(0.6));
        assert_eq!(
            rest_time(&slosh(2.0, 1e9, 10.0), REST_SD, REST_WINDOW),
            None
        );
    }

    #[test]
    fn dry_columns_count_as_height_zero() {
        assert_eq!(height_sd(&[3.0; 4]), (0.0, 0));
        let (sd, dry) = height_sd(&[2.0, 2.0, 0.0, 0.0]);
        assert!((sd - 1.0).abs() < 1e-6 && dry == 2);
    }

    #[test]
    fn map_times_must_be_sample_multiples_before_the_end() {
        assert!(check_map_times(&[7.3, 8.35], 9.0).is_ok());
        for bad in [[7.33], [0.0], [9.5], [f64::NAN]] {
            let e = check_map_times(&bad, 9.0).unwrap_err();
            assert!(e.contains("--maps-at"), "{e}");
        }
    }
}
