//! `sleepy-sph study`: the price of each speed/accuracy knob, measured on reference scenes and
//! written as `tradeoffs.md` (tables) and PNG plots (speed-up against error, a point per
//! setting) into the output folder (`docs/` for the shipped study).
//!
//! Each knob is varied alone from a reference (the most accurate setting of every knob), so
//! that a row's error is that knob's price; the three presets are run as shipped, each a
//! combination of knobs. Every case runs on a one-thread pool of its own and its cost is that
//! thread's CPU time; `--jobs` cases run at once (one per core by default).
//!
//! Reference scenes:
//! - `dam_break`: the default scene (about 20k particles, three floating boxes, 2 s). Errors
//!   against the reference run: free-surface height map (columns 2 spacings wide) RMS in
//!   spacings over every 0.1 s, the wall probe's height RMS, the boxes' largest distance from
//!   their reference trajectories, and the density error (mean and max of `max(0, rho/rho0 -
//!   1)` over the frames).
//! - `martin_moyce`: `scenes/martin_moyce.toml`, errors against the measured data of Martin &
//!   Moyce (1952) (Table 2 surge front Z, Table 6 residual column height H; copies in
//!   `tests/data/`).
//! - `tensile`: a small dam break from a jittered lattice (as `tests/tensile.rs`): pairs
//!   closer than half a spacing at 0.6, 0.8 and 1.0 s (clumping) for each negative-pressure
//!   handling.
//! - the sleep thresholds on the 50k corner dam break are not re-run: the trade curves of
//!   `docs/sleeping.md` (`docs/bench/trade_323ace0/trade_50k*.md`) are read and tabulated.

use super::CliResult;
use super::corner::thread_cpu_s;
use sleepy_sph::FluidWorld;
use sleepy_sph::io::{ScatterPoint, plot_scatter, write_atomic};
use sleepy_sph::math::Vector;
use sleepy_sph::probes::{Probe, ProbeSampler, ProbeValue};
use sleepy_sph::scene::{DEFAULT_SCENE, Scene, SceneRunner};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// `scenes/martin_moyce.toml`.
const MARTIN_MOYCE_SCENE: &str = include_str!("../../scenes/martin_moyce.toml");
/// Martin & Moyce (1952) Table 2 (T, Z).
const TABLE2: &str =
    include_str!("../../tests/data/martin_moyce_1952_n2_2_a2.25in_table2_front.csv");
/// Martin & Moyce (1952) Table 6 (tau, H).
const TABLE6: &str =
    include_str!("../../tests/data/martin_moyce_1952_n2_2_a2.25in_table6_height.csv");
/// Column width `a` of the Martin & Moyce scene, m.
const MM_A: f64 = 0.05715;

/// The tensile dam break of `tests/tensile.rs`: a column 12 × 24 × 6 particles at 1 cm in a
/// tank 48 × 36 × 6 spacings, from a lattice jittered by 0.01 spacing, 1 s.
const TENSILE_SCENE: &str = r#"
name = "tensile_dam_break"
preset = "balanced"
duration = 1.0
[sleep]
mode = "off"
[fluid]
spacing = 0.01
[[tank]]
min = [0.0, 0.0, 0.0]
max = [0.48, 0.36, 0.06]
[[block]]
min = [0.0, 0.0, 0.0]
max = [0.12, 0.24, 0.06]
[output]
fps = 50
"#;

/// The line of `tradeoffs.md` after which the text is written by hand: a new study keeps it.
pub const NOTES_MARKER: &str = "<!-- notes: the text below is kept when the study is run again -->";

/// Options of `sleepy-sph study`.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    /// Folder for `tradeoffs.md` and the plots (created).
    pub out: PathBuf,
    /// Reduced sizes and durations (seconds of CPU in all): a smoke test of the study.
    pub smoke: bool,
    /// Cases run at once, each on one thread.
    pub jobs: usize,
    /// Folder of the 50k sleep trade curves (`trade_50k.md`, `trade_50k_b.md`); `None`
    /// leaves that table out.
    pub sleep_curves: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RefScene {
    DamBreak,
    MartinMoyce,
    Tensile,
}

impl RefScene {
    fn name(self) -> &'static str {
        match self {
            RefScene::DamBreak => "dam_break",
            RefScene::MartinMoyce => "martin_moyce",
            RefScene::Tensile => "tensile",
        }
    }
}

/// A value written into the scene file.
#[derive(Debug, Clone)]
enum Val {
    F(f64),
    S(&'static str),
}

/// One setting: a scene file with some keys set.
#[derive(Debug, Clone)]
struct Case {
    scene: RefScene,
    family: &'static str,
    label: String,
    /// `section.key` (every table of an array of tables for `tank.walls`) or a top-level key.
    set: Vec<(&'static str, Val)>,
    preset: bool,
}

fn case(scene: RefScene, family: &'static str, label: &str, set: &[(&'static str, Val)]) -> Case {
    Case {
        scene,
        family,
        label: label.to_string(),
        set: set.to_vec(),
        preset: false,
    }
}

/// The reference of the default scene: the accurate preset (no sleeping, speed of sound 15 ×
/// free fall) with CFL 0.2, Lockstep coupling, sampled walls, clamped negative pressure.
fn dam_break_reference() -> Vec<(&'static str, Val)> {
    vec![
        ("preset", Val::S("accurate")),
        ("solver.cfl_factor", Val::F(0.2)),
    ]
}

fn cases() -> Vec<Case> {
    use RefScene::*;
    use Val::*;
    let r = dam_break_reference();
    let with = |extra: &[(&'static str, Val)]| -> Vec<(&'static str, Val)> {
        let mut v = r.clone();
        v.extend_from_slice(extra);
        v
    };
    let mut out = vec![case(DamBreak, "reference", "reference", &r)];
    for cfl in [0.3, 0.4, 0.5] {
        out.push(case(
            DamBreak,
            "CFL factor",
            &format!("cfl {cfl}"),
            &with(&[("solver.cfl_factor", F(cfl))]),
        ));
    }
    for f in [7.0, 10.0] {
        out.push(case(
            DamBreak,
            "speed of sound",
            &format!("c {f}x"),
            &with(&[("fluid.speed_of_sound_factor", F(f))]),
        ));
    }
    for hz in [60.0, 120.0, 240.0] {
        out.push(case(
            DamBreak,
            "coupling",
            &format!("per-frame {hz} Hz"),
            &with(&[("rapier.coupling", S("per_frame")), ("output.fps", F(hz))]),
        ));
    }
    for mode in ["paper", "adaptive"] {
        out.push(case(
            DamBreak,
            "sleeping",
            mode,
            &with(&[("sleep.mode", S(mode))]),
        ));
    }
    out.push(case(
        DamBreak,
        "boundary model",
        "wall-weight walls",
        &with(&[("tank.walls", S("wall_weight"))]),
    ));
    for np in ["none", "repulsive"] {
        out.push(case(
            DamBreak,
            "negative pressure",
            np,
            &with(&[("fluid.negative_pressure", S(np))]),
        ));
    }
    for p in ["fast", "balanced", "accurate"] {
        let mut c = case(DamBreak, "preset", p, &[("preset", S(p))]);
        c.preset = true;
        out.push(c);
    }

    out.push(case(MartinMoyce, "reference", "reference", &[]));
    for cfl in [0.4, 0.5] {
        out.push(case(
            MartinMoyce,
            "CFL factor",
            &format!("cfl {cfl}"),
            &[("solver.cfl_factor", F(cfl))],
        ));
    }
    out.push(case(
        MartinMoyce,
        "speed of sound",
        "c 10 m/s",
        &[("fluid.speed_of_sound", F(10.0))],
    ));
    out.push(case(
        MartinMoyce,
        "boundary model",
        "wall-weight walls",
        &[("tank.walls", S("wall_weight"))],
    ));
    out.push(case(
        MartinMoyce,
        "negative pressure",
        "repulsive",
        &[("fluid.negative_pressure", S("repulsive"))],
    ));
    out.push(case(
        MartinMoyce,
        "sleeping",
        "adaptive",
        &[("sleep.mode", S("adaptive"))],
    ));

    for np in ["clamp", "none", "repulsive"] {
        out.push(case(
            Tensile,
            "negative pressure",
            np,
            &[("fluid.negative_pressure", S(np))],
        ));
    }
    out
}

/// Sets `key` (dotted) in a parsed scene file; `tank.walls` and other keys of arrays of tables
/// are set in every table of the array.
fn set_key(doc: &mut toml::Table, key: &str, val: &Val) -> Result<(), String> {
    let v = match val {
        Val::F(x) => toml::Value::Float(*x),
        Val::S(s) => toml::Value::String(s.to_string()),
    };
    let Some((section, name)) = key.split_once('.') else {
        doc.insert(key.to_string(), v);
        return Ok(());
    };
    let entry = doc
        .entry(section.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    match entry {
        toml::Value::Table(t) => {
            t.insert(name.to_string(), v);
        }
        toml::Value::Array(a) => {
            for t in a.iter_mut() {
                let toml::Value::Table(t) = t else {
                    return Err(format!("{section}: not an array of tables"));
                };
                t.insert(name.to_string(), v.clone());
            }
        }
        _ => return Err(format!("{section}: not a table")),
    }
    Ok(())
}

/// The scene of a case, at the study's size.
fn scene_of(c: &Case, smoke: bool) -> Result<Scene, String> {
    let text = match c.scene {
        RefScene::DamBreak => DEFAULT_SCENE,
        RefScene::MartinMoyce => MARTIN_MOYCE_SCENE,
        RefScene::Tensile => TENSILE_SCENE,
    };
    let mut doc: toml::Table = text.parse().map_err(|e| format!("{e}"))?;
    for (k, v) in &c.set {
        set_key(&mut doc, k, v)?;
    }
    if c.scene == RefScene::MartinMoyce {
        // frames every millisecond: the tables' times are interpolated between frames
        set_key(&mut doc, "output.fps", &Val::F(1000.0))?;
        set_key(&mut doc, "duration", &Val::F(mm_duration()))?;
    }
    let text = toml::to_string(&doc).map_err(|e| format!("{e}"))?;
    let origin = format!("study case {} / {}", c.scene.name(), c.label);
    let mut scene = Scene::parse(&text, &origin).map_err(|e| e.to_string())?;
    match c.scene {
        RefScene::DamBreak => {
            if smoke {
                scene.set_particle_count(2500).map_err(|e| e.to_string())?;
                scene.duration = 0.1;
            }
        }
        RefScene::MartinMoyce => {
            if smoke {
                // the first rows of both tables (T = 0.41, tau = 0.56 at 22 and 43 ms)
                scene.duration = 0.045;
            }
        }
        RefScene::Tensile => {
            scene.block_jitter = 0.01;
            if smoke {
                scene.duration = 0.1;
            }
        }
    }
    Ok(scene)
}

/// What makes two cases the same run: the resolved parameters, not how the file spelt them
/// (the `accurate` preset is the reference's CFL row at 0.3).
fn resolved_key(s: &Scene) -> String {
    format!(
        "{:?}",
        (
            &s.fluid,
            &s.solver,
            &s.sleep,
            s.duration,
            s.block_jitter,
            s.output.fps,
            s.gravity,
            &s.file.rapier,
            &s.file.tank,
            &s.file.block,
            &s.file.body,
            s.spacing(),
        )
    )
}

/// Rows `(x, y)` of a CSV table of `tests/data` (comment lines start with `#`, one header).
fn table(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .filter_map(|l| {
            let (a, b) = l.split_once(',')?;
            Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
        })
        .collect()
}

/// Simulated time the Martin & Moyce cases need: the last row of either table, plus a frame.
fn mm_duration() -> f64 {
    let g = 9.81f64;
    let t2 = table(TABLE2)
        .iter()
        .map(|r| r.0 / (2.0 * g / MM_A).sqrt())
        .fold(0.0, f64::max);
    let t6 = table(TABLE6)
        .iter()
        .map(|r| r.0 / (g / MM_A).sqrt())
        .fold(0.0, f64::max);
    t2.max(t6) + 0.002
}

/// Surge front: the largest x of the water connected along the floor (within two spacings of
/// it; a gap wider than two spacings between particle centres ends it), plus half a spacing.
fn surge_front(world: &FluidWorld, s: f32) -> f32 {
    let mut xs: Vec<f32> = world
        .particles()
        .filter(|p| p.position.y < 2.0 * s)
        .map(|p| p.position.x)
        .collect();
    connected_top(&mut xs, s)
}

/// Residual column height at the back wall: going up from the floor within 1.5 spacings of
/// the wall, the top of the connected water, plus half a spacing.
fn column_height(world: &FluidWorld, s: f32) -> f32 {
    let mut ys: Vec<f32> = world
        .particles()
        .filter(|p| p.position.x < 1.5 * s)
        .map(|p| p.position.y)
        .collect();
    if ys.iter().all(|&y| y > 2.0 * s) {
        return 0.0;
    }
    connected_top(&mut ys, s)
}

/// The end of the run of sorted values starting at the smallest whose gaps are at most two
/// spacings, plus half a spacing (0 for none).
fn connected_top(v: &mut [f32], s: f32) -> f32 {
    v.sort_by(f32::total_cmp);
    let Some(&first) = v.first() else {
        return 0.0;
    };
    let mut top = first;
    for &x in &v[1..] {
        if x - top > 2.0 * s {
            break;
        }
        top = x;
    }
    top + 0.5 * s
}

/// Pairs closer than half a spacing, and the smallest pair distance in spacings.
fn close_pairs(world: &FluidWorld, s: f32) -> (usize, f32) {
    let p: Vec<Vector> = world.particles().map(|p| p.position).collect();
    let (mut n, mut min) = (0, f32::INFINITY);
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let d = p[i].distance(p[j]) / s;
            min = min.min(d);
            if d < 0.5 {
                n += 1;
            }
        }
    }
    (n, min)
}

/// A `dam_break` run at one of its 0.1-s marks.
#[derive(Debug, Clone, Default)]
struct Sample {
    /// Water heights (spacings) at the centres of the height map's columns, row-major in z:
    /// wave gauges ([`sleepy_sph::probes::water_height`]), so spray does not count.
    heights: Vec<f32>,
    /// Values of the height probes, m.
    probes: Vec<f64>,
    /// Positions of the bodies, in file order.
    bodies: Vec<Vector>,
}

/// What a case's run measured.
#[derive(Debug, Clone, Default)]
struct Outcome {
    cpu_s: f64,
    substeps: u64,
    particles: usize,
    spacing: f32,
    duration: f64,
    /// Error that stopped the run, if any.
    failed: Option<String>,
    /// `dam_break`: at every 0.1 s from 0.
    samples: Vec<Sample>,
    density_mean: f64,
    density_max: f64,
    /// `martin_moyce`: (time, front, column height) at every frame.
    mm: Vec<(f64, f32, f32)>,
    /// `tensile`: close pairs and smallest distance at 0.6, 0.8 and 1.0 of the duration.
    tensile: Vec<(usize, f32)>,
}

fn run_case(c: &Case, smoke: bool) -> Outcome {
    let mut out = Outcome::default();
    let scene = match scene_of(c, smoke) {
        Ok(s) => s,
        Err(e) => {
            out.failed = Some(e);
            return out;
        }
    };
    out.spacing = scene.spacing();
    out.duration = scene.duration;
    let cpu0 = thread_cpu_s();
    if let Err(e) = drive(&scene, c, &mut out) {
        out.failed = Some(e);
    }
    out.cpu_s = thread_cpu_s() - cpu0;
    out
}

fn drive(scene: &Scene, c: &Case, out: &mut Outcome) -> Result<(), String> {
    let s = scene.spacing();
    let duration = scene.duration;
    let mut runner = SceneRunner::new(scene.clone()).map_err(|e| e.to_string())?;
    let height_cols: Vec<usize> = runner
        .probe_columns()
        .iter()
        .enumerate()
        .filter(|(_, n)| n.ends_with("_height_m"))
        .map(|(i, _)| i)
        .collect();
    let (tank_lo, tank_hi) = scene
        .file
        .tank
        .first()
        .map(|t| ((t.min[0], t.min[2]), (t.max[0], t.max[2])))
        .unwrap_or(((0.0, 0.0), (1.0, 1.0)));
    let cells = (
        (((tank_hi.0 - tank_lo.0) / (2.0 * s)).round() as usize).max(1),
        (((tank_hi.1 - tank_lo.1) / (2.0 * s)).round() as usize).max(1),
    );
    // wave gauges at the columns' centres: drops and spray above the water do not count
    let floor = scene.file.tank.first().map_or(0.0, |t| t.min[1]);
    let (dx, dz) = (
        (tank_hi.0 - tank_lo.0) / cells.0 as f32,
        (tank_hi.1 - tank_lo.1) / cells.1 as f32,
    );
    let gauges: Vec<Probe> = (0..cells.1)
        .flat_map(|k| {
            (0..cells.0).map(move |i| Probe::Height {
                x: tank_lo.0 + (i as f32 + 0.5) * dx,
                z: tank_lo.1 + (k as f32 + 0.5) * dz,
                floor,
            })
        })
        .collect();
    let mut sampler = ProbeSampler::new(gauges);
    let mut readings = Vec::new();
    let checkpoints = [0.6, 0.8, 1.0].map(|f| f * duration);
    let (mut next_sample, mut next_check, mut frames) = (0.0f64, 0usize, 0u64);
    while !runner.is_finished() {
        let rec = runner.step_frame().map_err(|e| e.to_string())?;
        out.substeps += rec.substeps as u64;
        frames += 1;
        out.density_mean += rec.density_error_mean;
        out.density_max = out.density_max.max(rec.density_error_max);
        let t = rec.time;
        let half_frame = 0.5 / scene.output.fps as f64;
        let w = runner.fluid();
        match c.scene {
            RefScene::DamBreak => {
                if t + half_frame >= next_sample {
                    let probes = height_cols
                        .iter()
                        .map(|&i| runner.probe_values()[i])
                        .collect();
                    let bodies = runner
                        .built()
                        .bodies
                        .iter()
                        .map(|b| runner.physics().bodies[b.handle].translation())
                        .collect();
                    sampler.sample(w, &mut readings);
                    let h = readings
                        .iter()
                        .map(|r| match r {
                            ProbeValue::Height(h) => h / s,
                            _ => f32::NAN,
                        })
                        .collect();
                    out.samples.push(Sample {
                        heights: h,
                        probes,
                        bodies,
                    });
                    next_sample += 0.1;
                }
            }
            RefScene::MartinMoyce => {
                out.mm.push((t, surge_front(w, s), column_height(w, s)));
            }
            RefScene::Tensile => {
                if next_check < checkpoints.len() && t + half_frame >= checkpoints[next_check] {
                    out.tensile.push(close_pairs(w, s));
                    next_check += 1;
                }
            }
        }
    }
    out.density_mean /= frames.max(1) as f64;
    out.particles = runner.fluid().num_particles();
    Ok(())
}

/// Linear interpolation of `(t, value)` samples (sorted by t) at `t`.
fn interpolate(samples: &[(f64, f64)], t: f64) -> f64 {
    match samples.iter().position(|s| s.0 >= t) {
        None => samples.last().map_or(f64::NAN, |s| s.1),
        Some(0) => samples[0].1,
        Some(i) => {
            let (a, b) = (samples[i - 1], samples[i]);
            a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
        }
    }
}

/// RMS of the simulated against the measured column of a table, its time column scaled to
/// seconds by `time_scale` and the simulated value divided by `length`.
fn table_rms(
    rows: &[(f64, f64)],
    sim: &[(f64, f64)],
    time_scale: f64,
    length: f64,
) -> (f64, usize) {
    let sq: Vec<f64> = rows
        .iter()
        .map(|&(t, v)| interpolate(sim, t / time_scale) / length - v)
        .filter(|d| d.is_finite())
        .map(|d| d * d)
        .collect();
    (
        (sq.iter().sum::<f64>() / sq.len().max(1) as f64).sqrt(),
        sq.len(),
    )
}

/// Martin & Moyce errors of a run: (Z RMS over Table 2, H RMS over Table 6, rows compared).
fn mm_errors(o: &Outcome) -> (f64, f64, usize, usize) {
    let g = 9.81f64;
    let front: Vec<(f64, f64)> = o.mm.iter().map(|r| (r.0, r.1 as f64)).collect();
    let height: Vec<(f64, f64)> = o.mm.iter().map(|r| (r.0, r.2 as f64)).collect();
    let end = o.mm.last().map_or(0.0, |r| r.0);
    let t2: Vec<(f64, f64)> = table(TABLE2)
        .into_iter()
        .filter(|r| r.0 / (2.0 * g / MM_A).sqrt() <= end + 1e-9)
        .collect();
    let t6: Vec<(f64, f64)> = table(TABLE6)
        .into_iter()
        .filter(|r| r.0 / (g / MM_A).sqrt() <= end + 1e-9)
        .collect();
    let (z, nz) = table_rms(&t2, &front, (2.0 * g / MM_A).sqrt(), MM_A);
    let (h, nh) = table_rms(&t6, &height, (g / MM_A).sqrt(), 2.0 * MM_A);
    (z, h, nz, nh)
}

/// Errors of a `dam_break` run against the reference: (height-map RMS in spacings, probe
/// height RMS in mm, largest body deviation in mm).
fn dam_break_errors(o: &Outcome, r: &Outcome) -> (f64, f64, f64) {
    let (mut hsq, mut hn, mut psq, mut pn, mut dev) = (0.0, 0usize, 0.0, 0usize, 0.0f64);
    for (a, b) in o.samples.iter().zip(&r.samples) {
        for (x, y) in a.heights.iter().zip(&b.heights) {
            hsq += ((x - y) as f64).powi(2);
            hn += 1;
        }
        for (x, y) in a.probes.iter().zip(&b.probes) {
            if x.is_finite() && y.is_finite() {
                psq += (x - y).powi(2);
                pn += 1;
            }
        }
        for (x, y) in a.bodies.iter().zip(&b.bodies) {
            dev = dev.max(x.distance(*y) as f64);
        }
    }
    (
        (hsq / hn.max(1) as f64).sqrt(),
        1e3 * (psq / pn.max(1) as f64).sqrt(),
        1e3 * dev,
    )
}

/// A row of the 50k sleep trade curves (`trade_50k*.md`).
struct CurveRow {
    run: String,
    mode: String,
    cpu_s: f64,
    speedup: f64,
    active: f64,
    rms4: f64,
    rms6: f64,
}

fn read_curves(dir: &Path) -> Result<(Vec<CurveRow>, Vec<String>), String> {
    let mut rows = Vec::new();
    let mut heads = Vec::new();
    for f in ["trade_50k.md", "trade_50k_b.md"] {
        let p = dir.join(f);
        let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        if let Some(first) = text.lines().next() {
            heads.push(format!("`{f}`: {first}"));
        }
        for l in text
            .lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| run") && !l.starts_with("| ---"))
        {
            let c: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
            if c.len() < 7 {
                continue;
            }
            let num = |i: usize| c[i].parse::<f64>().unwrap_or(f64::NAN);
            rows.push(CurveRow {
                run: c[0].to_string(),
                mode: c[1].to_string(),
                cpu_s: num(2),
                speedup: num(3),
                active: num(4),
                rms4: num(5),
                rms6: num(6),
            });
        }
    }
    if rows.is_empty() {
        return Err(format!("{}: no rows in trade_50k*.md", dir.display()));
    }
    Ok((rows, heads))
}

/// CPU times on a shared machine move by about this fraction between identical runs (the
/// first full study, with another job on the machine, measured 132.9 and 161.2 CPU s for two
/// cases that are the same run): a point is cheaper than another only by more than this.
pub const CPU_NOISE: f64 = 0.1;

/// The points `(cpu, error)` not dominated by another: one that costs no more and errs no more,
/// and is better in one (cheaper by more than [`CPU_NOISE`], or of smaller error).
fn non_dominated(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(c, e)| {
            c.is_finite()
                && e.is_finite()
                && !points
                    .iter()
                    .any(|&(c2, e2)| c2 <= c && e2 <= e && (c2 < c / (1.0 + CPU_NOISE) || e2 < e))
        })
        .collect()
}

fn machine() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map_or("unknown CPU", |(_, m)| m.trim())
        .to_string();
    let flags = cpuinfo
        .lines()
        .find(|l| l.starts_with("flags"))
        .unwrap_or_default();
    let has = |f: &str| flags.split_whitespace().any(|x| x == f);
    let simd = match (has("avx512f"), has("avx2")) {
        (true, _) => "AVX-512 + AVX2",
        (false, true) => "AVX2, no AVX-512",
        _ => "no AVX2",
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{model} ({simd}), {cores} cores")
}

/// Runs the study and writes `tradeoffs.md` and the plots into `opts.out`.
pub fn study(opts: &StudyOptions) -> CliResult {
    let cases = cases();
    // every case's scene must build before anything runs
    for c in &cases {
        scene_of(c, opts.smoke).map_err(|e| format!("study case {}: {e}", c.label))?;
    }
    let curves = match &opts.sleep_curves {
        Some(d) => Some(read_curves(d).map_err(|e| format!("--sleep-curves: {e}"))?),
        None => None,
    };
    std::fs::create_dir_all(&opts.out).map_err(|e| format!("--out {}: {e}", opts.out.display()))?;
    // cases whose scenes resolve to the same parameters are one run, reported in each row
    let keys: Vec<String> = cases
        .iter()
        .map(|c| scene_of(c, opts.smoke).map_or_else(|e| e, |s| resolved_key(&s)))
        .collect();
    let same_as: Vec<usize> = (0..cases.len())
        .map(|i| (0..i).find(|&j| keys[j] == keys[i]).unwrap_or(i))
        .collect();
    let started = Instant::now();
    let n = cases.len();
    let results: Vec<Mutex<Option<Outcome>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let next = Mutex::new(0usize);
    let jobs = opts.jobs.clamp(1, n);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(1)
                    .build()
                    .expect("a one-thread pool");
                loop {
                    let i = {
                        let mut g = next.lock().expect("study queue");
                        let i = *g;
                        *g += 1;
                        i
                    };
                    if i >= n {
                        break;
                    }
                    if same_as[i] != i {
                        continue;
                    }
                    let c = &cases[i];
                    let o = pool.install(|| run_case(c, opts.smoke));
                    eprintln!(
                        "study: {} / {}: {:.1} CPU s, {} substeps{}",
                        c.scene.name(),
                        c.label,
                        o.cpu_s,
                        o.substeps,
                        o.failed
                            .as_ref()
                            .map_or(String::new(), |e| format!(", FAILED: {e}"))
                    );
                    *results[i].lock().expect("study result") = Some(o);
                }
            });
        }
    });
    let mut results: Vec<Outcome> = results
        .into_iter()
        .map(|m| m.into_inner().expect("study result").unwrap_or_default())
        .collect();
    for i in 0..n {
        if same_as[i] != i {
            results[i] = results[same_as[i]].clone();
        }
    }
    let failed: Vec<String> = cases
        .iter()
        .zip(&results)
        .filter_map(|(c, o)| {
            o.failed
                .as_ref()
                .map(|e| format!("{} / {}: {e}", c.scene.name(), c.label))
        })
        .collect();
    let md = report(
        opts,
        &cases,
        &results,
        &same_as,
        curves.as_ref(),
        started.elapsed().as_secs_f64(),
    )?;
    let path = opts.out.join("tradeoffs.md");
    // what follows the notes marker in an existing file is the reader's commentary: kept
    let mut md = md;
    if let Ok(old) = std::fs::read_to_string(&path) {
        if let Some(k) = old.find(NOTES_MARKER) {
            md.push_str(&old[k..]);
        }
    }
    write_atomic(&path, |w| w.write_all(md.as_bytes()))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    println!("wrote {}", path.display());
    if !failed.is_empty() {
        return Err(format!("{} study cases failed: {}", failed.len(), failed.join("; ")).into());
    }
    Ok(())
}

/// A sleep-curve run's label in a plot: its thresholds (`adaptive_50k_a=0.2` is `a=0.2`),
/// `default` for the mode's defaults.
fn curve_label(r: &CurveRow) -> String {
    let prefix = format!("{}_50k", r.mode);
    let t = r.run.trim_start_matches(&prefix).trim_start_matches('_');
    format!("{} {}", r.mode, if t.is_empty() { "default" } else { t })
}

/// A case's label in a plot, with its knob where the setting alone does not say it.
fn plot_label(c: &Case) -> String {
    match c.family {
        "negative pressure" => format!("p<0 {}", c.label),
        "sleeping" => format!("sleep {}", c.label),
        _ => c.label.clone(),
    }
}

fn pct(x: f64) -> String {
    format!("{:.2}", 100.0 * x)
}

fn report(
    opts: &StudyOptions,
    cases: &[Case],
    results: &[Outcome],
    same_as: &[usize],
    curves: Option<&(Vec<CurveRow>, Vec<String>)>,
    wall_s: f64,
) -> Result<String, String> {
    let mut md = String::new();
    let cpu_total: f64 = results.iter().map(|o| o.cpu_s).sum();
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".to_string());
    let cmd = format!(
        "sleepy-sph study --out {}{}",
        opts.out.display(),
        if opts.smoke { " --smoke" } else { "" }
    );
    let _ = writeln!(md, "# The speed/accuracy trade, measured\n");
    let _ = writeln!(
        md,
        "Written by `{cmd}` (`cargo run --release -- study --out docs` for this file) at commit \
         {commit} on {}; \
         {} cases, {:.0} CPU s in all, {:.0} s wall with {} cases at a time, each on one \
         thread. Cost is the CPU time of the thread that ran the case (`/proc/thread-self/stat`); \
         speed-up is the reference's cost over the case's.{}\n",
        machine(),
        cases.len(),
        cpu_total,
        wall_s,
        opts.jobs,
        if opts.smoke {
            " **Smoke size**: the scenes are cut down, the figures mean nothing."
        } else {
            ""
        }
    );
    let _ = writeln!(
        md,
        "Each knob is varied alone from its scene's reference (the most accurate setting of \
         every knob), so a row's error is that knob's price; the presets are run as shipped.\n"
    );
    let shared: Vec<String> = (0..cases.len())
        .filter(|&i| same_as[i] != i)
        .map(|i| {
            let j = same_as[i];
            format!(
                "`{} / {}` is `{} / {}`",
                cases[i].scene.name(),
                cases[i].label,
                cases[j].scene.name(),
                cases[j].label
            )
        })
        .collect();
    if !shared.is_empty() {
        let _ = writeln!(
            md,
            "Rows whose scenes resolve to the same parameters are one run, reported in each: {}.\n",
            shared.join("; ")
        );
    }

    // the default scene
    let idx = |scene: RefScene, family: &str| -> Option<usize> {
        cases
            .iter()
            .position(|c| c.scene == scene && c.family == family)
    };
    let mut plot_dir_points = Vec::new();
    if let Some(ri) = idx(RefScene::DamBreak, "reference") {
        let r = &results[ri];
        let _ = writeln!(
            md,
            "## The default scene (`scenes/dam_break.toml`)\n\n{} particles (spacing {:.4} m), {} s \
             simulated. Reference: the `accurate` preset with CFL 0.2 (no sleeping, speed of \
             sound 15 x free fall, Lockstep coupling, sampled walls, negative pressure clamped): \
             {:.1} CPU s, {} substeps. Errors against it: the free-surface height map (wave gauges \
             2 spacings apart, each the height where the water's volume fraction falls below \
             one half going up from the floor, so that spray does not count) RMS over every \
             0.1 s, in spacings; the wall probe's height RMS; the \
             largest distance of any of the three boxes from its reference trajectory; density \
             error mean and max over the frames (`max(0, rho/rho0 - 1)`, absolute, not against \
             the reference). A floating-box scene is chaotic: two runs that differ in the last \
             bit part after the wave breaks (the chaos floor of the corner dam break is 0.15-0.25 \
             spacings in the height map), so read small differences as noise.\n",
            r.particles, r.spacing, r.duration, r.cpu_s, r.substeps
        );
        let _ = writeln!(
            md,
            "| knob | setting | CPU s | speed-up | height RMS (spacings) | wall probe RMS (mm) | \
             box deviation max (mm) | density err mean % | max % | Pareto |\n| --- | --- | ---: | \
             ---: | ---: | ---: | ---: | ---: | ---: | --- |"
        );
        let members: Vec<usize> = (0..cases.len())
            .filter(|&i| cases[i].scene == RefScene::DamBreak)
            .collect();
        let errs: Vec<(f64, f64, f64)> = members
            .iter()
            .map(|&i| {
                if results[i].failed.is_some() {
                    (f64::NAN, f64::NAN, f64::NAN)
                } else {
                    dam_break_errors(&results[i], r)
                }
            })
            .collect();
        let front = non_dominated(
            &members
                .iter()
                .zip(&errs)
                .map(|(&i, e)| (results[i].cpu_s, e.0))
                .collect::<Vec<_>>(),
        );
        for (k, &i) in members.iter().enumerate() {
            let (c, o, e) = (&cases[i], &results[i], errs[k]);
            if let Some(f) = &o.failed {
                let _ = writeln!(md, "| {} | {} | failed: {f} |||||||", c.family, c.label);
                continue;
            }
            let _ = writeln!(
                md,
                "| {} | {} | {:.1} | {:.2} | {:.2} | {:.1} | {:.0} | {} | {} | {} |",
                c.family,
                c.label,
                o.cpu_s,
                r.cpu_s / o.cpu_s,
                e.0,
                e.1,
                e.2,
                pct(o.density_mean),
                pct(o.density_max),
                if front[k] { "yes" } else { "" }
            );
            plot_dir_points.push(ScatterPoint {
                label: plot_label(c),
                x: r.cpu_s / o.cpu_s,
                y: e.0,
                highlight: c.preset,
            });
        }
        let presets: Vec<String> = members
            .iter()
            .enumerate()
            .filter(|(_, i)| cases[**i].preset)
            .map(|(k, i)| {
                format!(
                    "`{}` {}",
                    cases[*i].label,
                    if front[k] {
                        "is on the front"
                    } else {
                        "is dominated"
                    }
                )
            })
            .collect();
        let _ = writeln!(
            md,
            "\nPareto: a setting is on the front when no other setting of this scene costs no \
             more CPU and has no larger height-map error, and is better in one (cheaper by more \
             than the machine's {:.0} % noise in CPU time, or of smaller error). Presets: {}.\n\n\
             ![speed-up against height-map error, default scene](tradeoffs_dam_break.png)\n",
            100.0 * CPU_NOISE,
            presets.join(", ")
        );
        plot_scatter(
            opts.out.join("tradeoffs_dam_break.png"),
            "Default scene: speed-up against height-map error (presets in red)",
            "speed-up over the reference (CPU time)",
            "height-map RMS against the reference (spacings)",
            &plot_dir_points,
        )
        .map_err(|e| e.to_string())?;
    }

    // Martin & Moyce
    if let Some(ri) = idx(RefScene::MartinMoyce, "reference") {
        let r = &results[ri];
        let (rz, rh, nz, nh) = mm_errors(r);
        let _ = writeln!(
            md,
            "## Martin & Moyce (1952) (`scenes/martin_moyce.toml`)\n\n{} particles, a slice 6 \
             particles thin with free-slip walls. Errors against the measured data (Table 2: \
             surge front Z over {nz} rows; Table 6: residual column height H over {nh} rows; \
             copies in `tests/data/`), the simulated values interpolated between frames 1 ms \
             apart. Reference: the scene as shipped (`accurate` preset, c = 14.975 m/s): Z RMS \
             {rz:.3}, H RMS {rh:.3}, {:.1} CPU s.\n",
            r.particles, r.cpu_s
        );
        let _ = writeln!(
            md,
            "| knob | setting | CPU s | speed-up | Z RMS | H RMS | density err mean % | max % \
             |\n| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"
        );
        let mut pts = Vec::new();
        for i in (0..cases.len()).filter(|&i| cases[i].scene == RefScene::MartinMoyce) {
            let (c, o) = (&cases[i], &results[i]);
            if let Some(f) = &o.failed {
                let _ = writeln!(md, "| {} | {} | failed: {f} |||||", c.family, c.label);
                continue;
            }
            let (z, h, _, _) = mm_errors(o);
            let _ = writeln!(
                md,
                "| {} | {} | {:.1} | {:.2} | {z:.3} | {h:.3} | {} | {} |",
                c.family,
                c.label,
                o.cpu_s,
                r.cpu_s / o.cpu_s,
                pct(o.density_mean),
                pct(o.density_max)
            );
            pts.push(ScatterPoint {
                label: plot_label(c),
                x: r.cpu_s / o.cpu_s,
                y: z,
                highlight: false,
            });
        }
        let _ = writeln!(
            md,
            "\n![speed-up against the front's error, Martin & Moyce](tradeoffs_martin_moyce.png)\n"
        );
        plot_scatter(
            opts.out.join("tradeoffs_martin_moyce.png"),
            "Martin & Moyce: speed-up against the surge front's RMS error",
            "speed-up over the shipped scene (CPU time)",
            "Z RMS against Table 2 (column widths)",
            &pts,
        )
        .map_err(|e| e.to_string())?;
    }

    // tensile
    if idx(RefScene::Tensile, "negative pressure").is_some() {
        let _ = writeln!(
            md,
            "## Negative pressure on the tensile dam break\n\nA column 12 x 24 x 6 particles at \
             1 cm, jittered by 0.01 spacing (one seed), as in `tests/tensile.rs` (which asserts \
             over five seeds). Clumping: pairs closer than half a spacing at 0.6, 0.8 and 1.0 of \
             the run (a lattice has none; each is made by the flow); cost against `clamp`.\n"
        );
        let _ = writeln!(
            md,
            "| handling | CPU s | cost / clamp | close pairs at 0.6 / 0.8 / 1.0 | closest pair \
             (spacings) |\n| --- | ---: | ---: | --- | ---: |"
        );
        let base = cases
            .iter()
            .position(|c| c.scene == RefScene::Tensile)
            .map(|i| results[i].cpu_s)
            .unwrap_or(f64::NAN);
        for i in (0..cases.len()).filter(|&i| cases[i].scene == RefScene::Tensile) {
            let (c, o) = (&cases[i], &results[i]);
            if let Some(f) = &o.failed {
                let _ = writeln!(md, "| {} | failed: {f} ||||", c.label);
                continue;
            }
            let pairs: Vec<String> = o.tensile.iter().map(|t| t.0.to_string()).collect();
            let closest = o.tensile.iter().map(|t| t.1).fold(f32::INFINITY, f32::min);
            let _ = writeln!(
                md,
                "| {} | {:.1} | {:.2} | {} | {closest:.3} |",
                c.label,
                o.cpu_s,
                o.cpu_s / base,
                pairs.join(" / ")
            );
        }
        let _ = writeln!(md);
    }

    // the 50k sleep curves
    if let Some((rows, heads)) = curves {
        let _ = writeln!(
            md,
            "## Sleep thresholds on the 50k corner dam break (reused, not re-run)\n\nThe trade \
             curves of `docs/sleeping.md` (two batches, each against its own standard run; \
             `docs/bench/trade_323ace0/`): {}\n",
            heads.join("; ")
        );
        let _ = writeln!(
            md,
            "| run | mode | CPU s | speed-up | mean active % | height RMS at 4 s | at 6 s |\n| \
             --- | --- | ---: | ---: | ---: | ---: | ---: |"
        );
        let mut pts = Vec::new();
        for r in rows {
            let _ = writeln!(
                md,
                "| {} | {} | {:.0} | {:.2} | {:.1} | {:.2} | {:.2} |",
                r.run, r.mode, r.cpu_s, r.speedup, r.active, r.rms4, r.rms6
            );
            pts.push(ScatterPoint {
                label: curve_label(r),
                x: r.speedup,
                y: r.rms6,
                highlight: r.mode == "paper",
            });
        }
        let _ = writeln!(
            md,
            "\n![speed-up against height-map error at 6 s, 50k corner dam break (paper mode in \
             red)](tradeoffs_sleep_50k.png)\n"
        );
        plot_scatter(
            opts.out.join("tradeoffs_sleep_50k.png"),
            "50k corner dam break: sleep settings (paper mode in red)",
            "speed-up over the standard run (CPU time)",
            "height-map RMS at 6 s (spacings)",
            &pts,
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_case_builds_its_scene() {
        for c in cases() {
            let s = scene_of(&c, true).unwrap_or_else(|e| panic!("{}: {e}", c.label));
            assert!(s.duration > 0.0, "{}", c.label);
        }
    }

    #[test]
    fn the_accurate_preset_is_the_reference_at_cfl_0_3() {
        let all = cases();
        let key = |family: &str, label: &str| {
            let c = all
                .iter()
                .find(|c| c.scene == RefScene::DamBreak && c.family == family && c.label == label)
                .unwrap();
            resolved_key(&scene_of(c, false).unwrap())
        };
        assert_eq!(key("preset", "accurate"), key("CFL factor", "cfl 0.3"));
        assert_ne!(key("preset", "balanced"), key("CFL factor", "cfl 0.4"));
    }

    #[test]
    fn keys_are_set_in_every_tank() {
        let c = cases()
            .into_iter()
            .find(|c| c.scene == RefScene::DamBreak && c.family == "boundary model")
            .unwrap();
        let s = scene_of(&c, false).unwrap();
        assert!(
            s.file
                .tank
                .iter()
                .all(|t| t.walls == Some(sleepy_sph::scene::schema::WallsKind::WallWeight))
        );
    }

    #[test]
    fn pareto_front_of_a_known_set() {
        let pts = [(1.0, 3.0), (2.0, 1.0), (2.0, 2.0), (3.0, 1.0), (0.5, 5.0)];
        assert_eq!(non_dominated(&pts), vec![true, true, false, false, true]);
    }

    #[test]
    fn tables_have_all_rows_and_interpolation_is_linear() {
        assert_eq!(table(TABLE2).len(), 15);
        assert_eq!(table(TABLE6).len(), 17);
        let s = [(0.0, 0.0), (1.0, 2.0)];
        assert_eq!(interpolate(&s, 0.25), 0.5);
    }
}
