//! The `check`, `run` and `plot` subcommands.

mod probes;

use indicatif::{ProgressBar, ProgressStyle};
use sleepy_sph::FluidWorld;
use sleepy_sph::io::{
    self, ColorBy, FrameData, OrientedBox, PreviewOptions, SplatSize, StatsRow, View, ViewAxis,
    write_atomic,
};
use sleepy_sph::math::{Pose, Rotation, Vector};
use sleepy_sph::params::{SleepMode, SpeedOfSound, Viscosity};
use sleepy_sph::scene::schema::{BodyKind, ColorKind, FormatKind, ViewKind};
use sleepy_sph::scene::{BuiltScene, Scene};
use std::error::Error;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Result of a subcommand; every error is one message for the user (exit code 2).
pub type CliResult = Result<(), Box<dyn Error>>;

/// Options of `run` that override the scene.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Scene file (None: the built-in default).
    pub scene: Option<PathBuf>,
    /// Output directory (None: a new folder under `out/`).
    pub out: Option<PathBuf>,
    /// End time, s.
    pub until: Option<f64>,
    /// Particle file format.
    pub format: Option<FormatKind>,
    /// PNG previews.
    pub preview: bool,
    /// Preview camera.
    pub view: Option<ViewKind>,
    /// Preview colouring.
    pub color_by: Option<ColorKind>,
    /// Print nothing but errors and the final summary.
    pub quiet: bool,
    /// Write `checkpoint.json` every this many simulated seconds.
    pub checkpoint_every: Option<f64>,
    /// Continue the run in this folder from its `checkpoint.json` (`resume DIR`).
    pub resume: Option<PathBuf>,
}

/// What `checkpoint.json` holds: the frame it was written after, the fluid, the emitters, and
/// the Rapier world with the coupling's registry.
#[derive(serde::Deserialize)]
struct Checkpoint {
    frame: u64,
    fluid: sleepy_sph::world::FluidSnapshot,
    emitters: Vec<probes::EmitterState>,
    physics: rapier3d::pipeline::PhysicsWorld,
    coupling: sleepy_sph::coupling::RapierCoupling,
}

/// [`Checkpoint`] as written, borrowing the worlds.
#[derive(serde::Serialize)]
struct CheckpointRef<'a> {
    frame: u64,
    fluid: sleepy_sph::world::FluidSnapshot,
    emitters: &'a [probes::EmitterState],
    physics: &'a rapier3d::pipeline::PhysicsWorld,
    coupling: &'a sleepy_sph::coupling::RapierCoupling,
}

/// Rows of a CSV written by this tool, up to and including frame `last`.
fn read_rows<T: serde::de::DeserializeOwned>(
    path: &Path,
    last: u64,
) -> Result<Vec<T>, Box<dyn Error>> {
    read_rows_per_frame(path, last, 1)
}

/// As [`read_rows`], with `per_frame` rows for each frame.
fn read_rows_per_frame<T: serde::de::DeserializeOwned>(
    path: &Path,
    last: u64,
    per_frame: usize,
) -> Result<Vec<T>, Box<dyn Error>> {
    let want = (last as usize + 1) * per_frame;
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let rows: Vec<T> = r
        .deserialize()
        .take(want)
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if rows.len() != want {
        return Err(format!(
            "{}: has fewer rows than the checkpoint's frames",
            path.display()
        )
        .into());
    }
    Ok(rows)
}

fn load(scene: Option<&Path>) -> Result<(Scene, String), Box<dyn Error>> {
    Ok(match scene {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| format!("{}: cannot read the scene file: {e}", p.display()))?;
            (Scene::load(p)?, text)
        }
        None => (
            Scene::default_scene(),
            sleepy_sph::scene::DEFAULT_SCENE.to_string(),
        ),
    })
}

/// `MemAvailable` of `/proc/meminfo`, bytes (None where it cannot be read).
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn mib(b: u64) -> f64 {
    b as f64 / (1024.0 * 1024.0)
}

/// Refuses a scene whose memory estimate exceeds the available memory.
fn check_memory(scene: &Scene) -> CliResult {
    let est = scene.memory_estimate();
    if let Some(avail) = available_memory() {
        if est > avail {
            let c = scene.counts();
            return Err(format!(
                "{}: the scene needs about {:.0} MiB ({} fluid particles, {} emitted, {} boundary samples) but only {:.0} MiB are available; use a larger fluid.spacing or fewer particles",
                scene.origin,
                mib(est),
                c.block_particles,
                c.emitted_particles,
                c.boundary_samples,
                mib(avail)
            )
            .into());
        }
    }
    Ok(())
}

fn sleep_text(s: &SleepMode) -> String {
    match s {
        SleepMode::Off => "off".to_string(),
        SleepMode::Paper(p) => format!(
            "paper (energy {}, pressure {}, surface_distance {}, flood_energy {})",
            p.energy, p.pressure, p.surface_distance, p.flood_energy
        ),
        SleepMode::Adaptive(a) => format!(
            "adaptive (wake_speed {}, sleep_speed {}, pressure_change {}, surface_change {}, time_until_sleep {} s, flood_speed {})",
            a.wake_speed,
            a.sleep_speed,
            a.pressure_change,
            a.surface_change,
            a.time_until_sleep,
            a.flood_speed
        ),
    }
}

/// `sleepy-sph check SCENE`.
pub fn check(path: &Path) -> CliResult {
    let scene = Scene::load(path)?;
    let f = &scene.fluid;
    let s = &scene.solver;
    let c = scene.counts();
    let frames = (scene.duration * scene.output.fps as f64).ceil() as u64;
    let cs = scene.speed_of_sound();
    let dt = scene.rest_time_step();
    println!("scene             {} ({})", scene.name, scene.origin);
    if let Some(d) = &scene.file.description {
        println!("description       {d}");
    }
    println!("preset            {}", scene.preset.name());
    println!(
        "duration          {} s, {frames} frames at {} fps",
        scene.duration, scene.output.fps
    );
    println!(
        "gravity           [{}, {}, {}] m/s^2",
        scene.gravity.x, scene.gravity.y, scene.gravity.z
    );
    println!(
        "fluid             spacing {:.5} m, rest density {} kg/m^3, gamma {}, particle mass {:.4e} kg",
        f.spacing,
        f.rest_density,
        f.gamma,
        f.particle_mass()
    );
    match f.speed_of_sound {
        SpeedOfSound::Fixed(v) => println!("speed of sound    {v:.3} m/s (fixed)"),
        SpeedOfSound::Auto { factor } => println!(
            "speed of sound    {cs:.3} m/s ({factor} x free-fall speed over {:.3} m)",
            scene.fall_height()
        ),
    }
    println!(
        "stiffness         {:.4e} Pa (B = rho0 c^2 / gamma)",
        f.rest_density * cs * cs / f.gamma
    );
    match f.viscosity {
        Viscosity::Artificial { alpha } => println!(
            "viscosity         artificial, alpha {alpha} (nu = {:.3e} m^2/s)",
            f.kinematic_viscosity(cs)
        ),
        Viscosity::Kinematic { nu } => println!("viscosity         kinematic, nu {nu} m^2/s"),
    }
    println!("negative pressure {:?}", f.negative_pressure);
    println!(
        "solver            cfl_factor {}, force_factor {}, viscous_factor {}, max_dt {} s, max_substeps_per_frame {}, neighbor_skin {}, simd {:?}",
        s.cfl_factor,
        s.force_factor,
        s.viscous_factor,
        s.max_dt,
        s.max_substeps_per_frame,
        s.neighbor_skin,
        s.simd
    );
    println!("sleep             {}", sleep_text(&scene.sleep));
    println!(
        "time step         {dt:.3e} s at rest, about {:.0} substeps per frame (fast flow takes more)",
        (scene.frame_dt() / dt).ceil()
    );
    println!(
        "particles         {} fluid in {} block(s), up to {} emitted, about {} boundary samples",
        c.block_particles,
        scene.file.block.len(),
        c.emitted_particles,
        c.boundary_samples
    );
    for (i, b) in scene.file.body.iter().enumerate() {
        println!(
            "body              {} ({:?}, {}, {} collider(s))",
            b.name.clone().unwrap_or_else(|| format!("body{i}")),
            b.kind.unwrap_or(BodyKind::Dynamic),
            if b.coupled.unwrap_or(true) {
                "coupled"
            } else {
                "not coupled"
            },
            b.collider.len()
        );
    }
    println!(
        "probes            {} ({}), emitters {}, drains {}",
        scene.file.probe.len(),
        match scene.output.probe_rate {
            Some(r) => format!("sampled {r} times per second, frame values and maxima"),
            None => "read at the frames".to_string(),
        },
        scene.file.emitter.len(),
        scene.file.drain.len()
    );
    let est = scene.memory_estimate();
    let avail = available_memory();
    println!(
        "memory            estimate {:.1} MiB ({} B per fluid particle), available {}",
        mib(est),
        sleepy_sph::scene::BYTES_PER_FLUID_PARTICLE,
        avail.map_or("unknown".to_string(), |a| format!("{:.0} MiB", mib(a)))
    );
    check_memory(&scene)?;
    let t0 = Instant::now();
    let mut built = scene.build()?;
    println!(
        "built             {} fluid particles, {} boundary samples of tanks, {} Rapier bodies ({} coupled colliders, sampled at the first step), {:.2} s",
        built.fluid.num_particles(),
        built.fluid.num_boundary_particles(),
        built.physics.bodies.len(),
        built
            .bodies
            .iter()
            .filter(|b| b.coupled)
            .map(|b| b.colliders.len())
            .sum::<usize>(),
        t0.elapsed().as_secs_f64()
    );
    if built.fluid.num_particles() > 0 {
        // one fluid substep builds the neighbour lists, the largest arrays; nothing is written
        let t1 = Instant::now();
        let st = built.fluid.substep(scene.solver.max_dt)?;
        println!(
            "measured          heap {:.1} MiB after one fluid substep ({:.0} B per fluid particle), dt {:.3e} s, {:.2} s",
            mib(built.fluid.heap_bytes() as u64),
            built.fluid.heap_bytes() as f64 / built.fluid.num_particles() as f64,
            st.dt,
            t1.elapsed().as_secs_f64()
        );
    }
    println!("ok");
    Ok(())
}

/// Picks a new folder `out/<name>-NNN` (never an existing one) and creates it.
fn fresh_out_dir(name: &str) -> Result<PathBuf, Box<dyn Error>> {
    let base = Path::new("out");
    std::fs::create_dir_all(base)
        .map_err(|e| format!("cannot create the output folder {}: {e}", base.display()))?;
    for n in 1..100_000 {
        let dir = base.join(format!("{name}-{n:03}"));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(
                    format!("cannot create the output folder {}: {e}", dir.display()).into(),
                );
            }
        }
    }
    Err("out/ holds too many runs of this scene; remove some".into())
}

/// Creates `--out DIR`, refusing one that already holds files (never overwrites a run).
fn prepare_out_dir(dir: &Path) -> CliResult {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(format!("--out {}: exists and is not a directory", dir.display()).into());
        }
        let mut entries = std::fs::read_dir(dir)
            .map_err(|e| format!("--out {}: cannot read the directory: {e}", dir.display()))?;
        if entries.next().is_some() {
            return Err(format!(
                "--out {}: the directory is not empty; choose a new one (runs are never overwritten)",
                dir.display()
            )
            .into());
        }
    } else {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("--out {}: cannot create the directory: {e}", dir.display()))?;
    }
    Ok(())
}

/// Statistics CSV row: the columns of [`StatsRow`] first (so `plot` reads the file), then the
/// stage times and more.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct StatsLine {
    time: f64,
    dt: f64,
    substeps: u32,
    awake: u64,
    intermediate: u64,
    asleep: u64,
    step_time_s: f64,
    density_error_mean: f64,
    density_error_max: f64,
    kinetic_energy: f64,
    dt_min: f64,
    dt_max: f64,
    frame_wall_s: f64,
    neighbors_s: f64,
    density_s: f64,
    forces_s: f64,
    integrate_s: f64,
    /// Wall time of the frame outside the fluid's stages (Rapier, coupling, readback), s.
    other_s: f64,
    particles: u64,
    emitted: u64,
    drained: u64,
}

const STATS_EXTRA: [&str; 11] = [
    "dt_min",
    "dt_max",
    "frame_wall_s",
    "neighbors_s",
    "density_s",
    "forces_s",
    "integrate_s",
    "other_s",
    "particles",
    "emitted",
    "drained",
];

fn write_csv_rows<T: serde::Serialize>(
    path: &Path,
    header: &[String],
    rows: &[T],
) -> Result<(), io::IoError> {
    write_atomic(path, |w| {
        let mut csv = csv::WriterBuilder::new().has_headers(false).from_writer(w);
        csv.write_record(header)?;
        for r in rows {
            csv.serialize(r)?;
        }
        csv.flush()
    })
}

/// Particle arrays copied out of the world for the writers.
#[derive(Default)]
struct FrameBuf {
    ids: Vec<u32>,
    pos: Vec<Vector>,
    vel: Vec<Vector>,
    rho: Vec<f32>,
    p: Vec<f32>,
    state: Vec<u8>,
}

impl FrameBuf {
    fn fill(&mut self, w: &FluidWorld) {
        self.ids.clear();
        self.pos.clear();
        self.vel.clear();
        self.rho.clear();
        self.p.clear();
        self.state.clear();
        for p in w.particles() {
            self.ids.push(p.id);
            self.pos.push(p.position);
            self.vel.push(p.velocity);
            self.rho.push(p.density);
            self.p.push(p.pressure);
            self.state.push(p.state as u8);
        }
    }

    fn data(&self, time: f64) -> FrameData<'_> {
        FrameData::new(time, &self.ids, &self.pos, &self.vel, &self.rho, &self.p)
            .with_states(&self.state)
    }

    fn kinetic_energy(&self, mass: f32) -> f64 {
        0.5 * mass as f64
            * self
                .vel
                .iter()
                .map(|v| v.length_squared() as f64)
                .sum::<f64>()
    }
}

fn preview_options(scene: &Scene, built: &BuiltScene, opts: &RunOptions) -> PreviewOptions {
    let view = match opts.view.unwrap_or(scene.output.preview_view) {
        ViewKind::Front => View::Axis(ViewAxis::PosZ),
        ViewKind::Back => View::Axis(ViewAxis::NegZ),
        ViewKind::Side => View::Axis(ViewAxis::PosX),
        ViewKind::Top => View::Axis(ViewAxis::PosY),
        ViewKind::Oblique => View::Direction {
            forward: -Vector::new(1.0, 0.8, 1.4),
            up: Vector::Y,
        },
    };
    let color_by = match opts.color_by.unwrap_or(scene.output.preview_color) {
        ColorKind::State => ColorBy::State,
        ColorKind::Speed => ColorBy::Speed { max: None },
    };
    let mut bounds: Option<(Vector, Vector)> = None;
    let mut boxes = Vec::new();
    for t in &scene.file.tank {
        let (lo, hi) = (
            Vector::new(t.min[0], t.min[1], t.min[2]),
            Vector::new(t.max[0], t.max[1], t.max[2]),
        );
        bounds = Some(match bounds {
            Some((a, b)) => (a.min(lo), b.max(hi)),
            None => (lo, hi),
        });
        let mut b = OrientedBox::new((lo + hi) * 0.5, (hi - lo) * 0.5, Rotation::IDENTITY);
        b.color = [150, 150, 150];
        boxes.push(b);
    }
    let _ = built;
    PreviewOptions {
        width: scene.output.preview_size.0,
        height: scene.output.preview_size.1,
        view,
        bounds,
        splat: SplatSize::World(0.5 * scene.spacing()),
        color_by,
        boxes,
        ..PreviewOptions::default()
    }
}

fn body_boxes(built: &BuiltScene) -> Vec<OrientedBox> {
    let mut out = Vec::new();
    for b in &built.bodies {
        for c in &b.colliders {
            let pose: Pose = *built.physics.colliders[c.handle].position();
            out.push(OrientedBox::new(
                pose.translation,
                c.half_extents,
                pose.rotation,
            ));
        }
    }
    out
}

/// `sleepy-sph run`.
pub fn run(opts: &RunOptions) -> CliResult {
    let resume_scene = opts.resume.as_ref().map(|d| d.join("scene.toml"));
    let (mut scene, text) = load(resume_scene.as_deref().or(opts.scene.as_deref()))?;
    if let Some(c) = opts.checkpoint_every {
        if !(c.is_finite() && c > 0.0) {
            return Err(format!(
                "--checkpoint-every must be a positive number of seconds, got {c}"
            )
            .into());
        }
    }
    if let Some(u) = opts.until {
        if !(u.is_finite() && u > 0.0) {
            return Err(format!("--until must be a positive number of seconds, got {u}").into());
        }
        if u * scene.output.fps as f64 > 1.0e6 {
            return Err(format!("--until {u}: more than a million frames").into());
        }
        scene.duration = u;
    }
    if let Some(f) = opts.format {
        scene.output.format = f;
    }
    let preview = opts.preview || scene.output.preview;
    check_memory(&scene)?;
    let mut built = scene.build()?;

    // the output folder: created (and tested for writing) before anything runs
    let out = match (&opts.resume, &opts.out) {
        (Some(d), _) => d.clone(),
        (None, Some(d)) => {
            prepare_out_dir(d)?;
            d.clone()
        }
        (None, None) => fresh_out_dir(&scene.name)?,
    };
    if opts.resume.is_none() {
        write_atomic(out.join("scene.toml"), |w| w.write_all(text.as_bytes())).map_err(|e| {
            format!(
                "--out {}: the directory is not writable: {e}",
                out.display()
            )
        })?;
    }

    let frame_dt = scene.frame_dt() as f64;
    let frames = (scene.duration / frame_dt - 1e-9).ceil().max(1.0) as u64;
    let mass = built.fluid.particle_mass();
    let mut buf = FrameBuf::default();
    let mut stats: Vec<StatsLine> = Vec::with_capacity(frames as usize + 1);
    let mut scene_probes = probes::SceneProbes::new(&scene);
    let probe_rate = scene.output.probe_rate.map(|r| r as f64);
    let mut probe_rows: Vec<Vec<f64>> = Vec::new();
    // with a probe rate: every sample, in probe_samples.csv (appended as the run goes)
    let samples_path = out.join("probe_samples.csv");
    let mut sample_rows: Vec<Vec<f64>> = Vec::new();
    let mut body_rows: Vec<BodyRow> = Vec::new();
    let mut series: Vec<(String, f64)> = Vec::new();
    let mut emitters = vec![probes::EmitterState::default(); scene.file.emitter.len()];
    let mut first_frame = 0u64;
    if let Some(dir) = &opts.resume {
        let cp_path = dir.join("checkpoint.json");
        let text = std::fs::read_to_string(&cp_path)
            .map_err(|e| format!("{}: cannot read the checkpoint: {e}", cp_path.display()))?;
        let cp: Checkpoint = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a checkpoint of this tool: {e}", cp_path.display()))?;
        // the coupled colliders' boundary objects, re-created in the order of the first run,
        // then the saved Rapier world and registry, then the fluid
        built
            .coupling
            .sync(
                &mut built.fluid,
                &built.physics.bodies,
                &built.physics.colliders,
            )
            .map_err(|e| format!("{}: {e}", cp_path.display()))?;
        built.physics = cp.physics;
        built.coupling = cp.coupling;
        built
            .fluid
            .restore(&cp.fluid)
            .map_err(|e| format!("{}: {e}", cp_path.display()))?;
        if cp.emitters.len() != emitters.len() {
            return Err(format!("{}: does not match scene.toml", cp_path.display()).into());
        }
        emitters = cp.emitters;
        stats = read_rows(&dir.join("stats.csv"), cp.frame)?;
        if !built.bodies.is_empty() {
            body_rows = read_rows_per_frame(&dir.join("bodies.csv"), cp.frame, built.bodies.len())?;
        }
        if !scene_probes.is_empty() {
            let rows: Vec<Vec<f64>> = read_rows(&dir.join("probes.csv"), cp.frame)?;
            probe_rows = rows;
            if probe_rate.is_some() {
                sample_rows = probes::read_samples(&samples_path, built.fluid.time())?;
            }
        }
        if scene.output.format != FormatKind::None {
            let ext = if scene.output.format == FormatKind::Vtk {
                "vtk"
            } else {
                "ply"
            };
            series = stats
                .iter()
                .enumerate()
                .map(|(k, r)| (format!("particles_{k:05}.{ext}"), r.time))
                .collect();
        }
        first_frame = cp.frame + 1;
    }
    let mut next_checkpoint = opts
        .checkpoint_every
        .map(|c| ((built.fluid.time() / c + 1e-9).floor() + 1.0) * c);
    let mut popts = preview_options(&scene, &built, opts);
    let tank_boxes = popts.boxes.clone();
    let stats_header: Vec<String> = StatsRow::COLUMNS
        .iter()
        .chain(STATS_EXTRA.iter())
        .map(|s| s.to_string())
        .collect();
    let probe_header = scene_probes.frame_header(probe_rate.is_some());
    let mut samples_header = vec!["time".to_string()];
    samples_header.extend(scene_probes.columns().iter().cloned());
    let mut probe_values: Vec<f64> = Vec::new();
    let mut interval_max = probes::IntervalMax::default();
    let mut samples_file = None;
    if probe_rate.is_some() && !scene_probes.is_empty() {
        if first_frame == 0 {
            // the first sample is the state at t = 0, as the first frame
            scene_probes.values(&built, &mut probe_values);
            let mut row = vec![built.fluid.time()];
            row.extend(&probe_values);
            sample_rows.push(row);
        }
        // the samples up to now (those of the first run up to its checkpoint when resuming),
        // then the new ones appended frame by frame
        write_csv_rows(&samples_path, &samples_header, &sample_rows)?;
        sample_rows.clear();
        samples_file = Some(probes::SampleWriter::append(&samples_path)?);
    }
    let body_header: Vec<String> = [
        "time", "body", "x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "vz", "wx", "wy", "wz",
        "sleeping",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    write_body_meshes(&out, &built)?;

    let terminal = std::io::stderr().is_terminal() && !opts.quiet;
    let bar = if terminal {
        let b = ProgressBar::new(frames);
        b.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} frames  {msg}  ETA {eta}")
                .map_err(|e| e.to_string())?,
        );
        Some(b)
    } else {
        None
    };
    if !opts.quiet {
        println!(
            "{}: {} fluid particles, {} boundary samples, {} bodies, spacing {:.4} m, {frames} frames of {:.4} s -> {}",
            scene.name,
            built.fluid.num_particles(),
            built.fluid.num_boundary_particles(),
            built.bodies.len(),
            scene.spacing(),
            frame_dt,
            out.display()
        );
    }

    let start = Instant::now();
    let mut total_steps = 0u64;
    let mut written = FrameOut::default();
    for k in first_frame..=frames {
        let t0 = Instant::now();
        interval_max.reset();
        let mut line = StatsLine {
            time: built.fluid.time(),
            dt: 0.0,
            substeps: 0,
            awake: 0,
            intermediate: 0,
            asleep: 0,
            step_time_s: 0.0,
            density_error_mean: 0.0,
            density_error_max: 0.0,
            kinetic_energy: 0.0,
            dt_min: 0.0,
            dt_max: 0.0,
            frame_wall_s: 0.0,
            neighbors_s: 0.0,
            density_s: 0.0,
            forces_s: 0.0,
            integrate_s: 0.0,
            other_s: 0.0,
            particles: 0,
            emitted: 0,
            drained: 0,
        };
        if k > 0 {
            let target = (k as f64 * frame_dt).min(scene.duration);
            let dt = target - built.fluid.time();
            if dt > 0.0 {
                let now = built.fluid.time();
                line.emitted = probes::emit(
                    &mut built.fluid,
                    &scene.file.emitter,
                    &mut emitters,
                    scene.duration,
                    now,
                    dt,
                )? as u64;
                kinematic_targets(&scene, &mut built, target);
                let mut dt_min = f64::INFINITY;
                let mut dt_max = 0.0f64;
                // a frame cut short by the substep cap is continued until it is covered; with a
                // probe rate the frame is stepped up to each sample time in turn (its last
                // substep shortened to land on it) and the probes are read there
                while built.fluid.time() < target - 1e-9 {
                    let now = built.fluid.time();
                    let (end, sample_at) = match probe_rate {
                        Some(rate) if !scene_probes.is_empty() => {
                            let at = probes::next_sample_time(now, rate);
                            (at.min(target), Some((at, rate)))
                        }
                        _ => (target, None),
                    };
                    if sample_at.is_some() {
                        kinematic_targets(&scene, &mut built, end);
                    }
                    let r = built.step((end - now) as f32)?;
                    if let Some((at, rate)) = sample_at {
                        let t = built.fluid.time();
                        if probes::reached_sample(t, at, rate) {
                            scene_probes.values(&built, &mut probe_values);
                            interval_max.add(&probe_values);
                            let mut row = vec![t];
                            row.extend(&probe_values);
                            sample_rows.push(row);
                        }
                    }
                    let f = r.fluid;
                    line.substeps += f.substeps;
                    dt_min = dt_min.min(f.dt_min as f64);
                    dt_max = dt_max.max(f.dt_max as f64);
                    line.neighbors_s += f.times.neighbors;
                    line.density_s += f.times.density;
                    line.forces_s += f.times.forces;
                    line.integrate_s += f.times.integrate;
                    if f.substeps == 0 {
                        break;
                    }
                }
                line.drained = probes::drain(&mut built.fluid, &scene.file.drain)? as u64;
                line.dt_min = dt_min;
                line.dt_max = dt_max;
                line.dt = if line.substeps > 0 {
                    dt / line.substeps as f64
                } else {
                    0.0
                };
            }
        }
        total_steps += line.substeps as u64;
        line.time = built.fluid.time();
        let (a, i, s) = built.fluid.state_counts();
        line.awake = a as u64;
        line.intermediate = i as u64;
        line.asleep = s as u64;
        line.particles = built.fluid.num_particles() as u64;
        let (em, ex) = built.fluid.density_error();
        line.density_error_mean = em as f64;
        line.density_error_max = ex as f64;
        buf.fill(&built.fluid);
        line.kinetic_energy = buf.kinetic_energy(mass);
        let step_wall = t0.elapsed().as_secs_f64();
        line.frame_wall_s = step_wall;
        line.other_s = (step_wall
            - (line.neighbors_s + line.density_s + line.forces_s + line.integrate_s))
            .max(0.0);
        line.step_time_s = if line.substeps > 0 {
            step_wall / line.substeps as f64
        } else {
            0.0
        };

        // outputs of this frame
        let frame = buf.data(line.time);
        let name = match scene.output.format {
            FormatKind::Vtk => Some(format!("particles_{k:05}.vtk")),
            FormatKind::Ply => Some(format!("particles_{k:05}.ply")),
            FormatKind::None => None,
        };
        if let Some(name) = name {
            let path = out.join(&name);
            match scene.output.format {
                FormatKind::Vtk => io::write_vtk(&path, &frame)?,
                _ => io::write_ply(&path, &frame)?,
            }
            series.push((name, line.time));
            if scene.output.format == FormatKind::Vtk {
                io::write_vtk_series(out.join("particles.vtk.series"), &series)?;
            }
            written.frames += 1;
        }
        if preview && (k % scene.output.preview_every as u64 == 0 || k == frames) {
            popts.boxes = tank_boxes.clone();
            popts.boxes.extend(body_boxes(&built));
            io::write_preview_png(out.join(format!("preview_{k:05}.png")), &frame, &popts)?;
            if k == frames {
                io::write_preview_png(out.join("preview.png"), &frame, &popts)?;
            }
            written.previews += 1;
        }
        for b in &built.bodies {
            let rb = &built.physics.bodies[b.handle];
            let (p, q, v, w) = (rb.translation(), rb.rotation(), rb.linvel(), rb.angvel());
            body_rows.push(BodyRow {
                time: line.time,
                body: b.name.clone(),
                x: p.x,
                y: p.y,
                z: p.z,
                qx: q.x,
                qy: q.y,
                qz: q.z,
                qw: q.w,
                vx: v.x,
                vy: v.y,
                vz: v.z,
                wx: w.x,
                wy: w.y,
                wz: w.z,
                sleeping: rb.is_sleeping(),
            });
        }
        if !built.bodies.is_empty() {
            write_csv_rows(&out.join("bodies.csv"), &body_header, &body_rows)?;
        }
        if !scene_probes.is_empty() {
            scene_probes.values(&built, &mut probe_values);
            let row = if probe_rate.is_some() {
                // the maximum over the samples since the last frame and this frame's value
                interval_max.add(&probe_values);
                scene_probes.frame_row(line.time, &probe_values, Some(interval_max.get()))
            } else {
                scene_probes.frame_row(line.time, &probe_values, None)
            };
            probe_rows.push(row);
            write_csv_rows(&out.join("probes.csv"), &probe_header, &probe_rows)?;
            if let Some(f) = &mut samples_file {
                f.write(&sample_rows)
                    .map_err(|e| format!("{}: {e}", samples_path.display()))?;
                sample_rows.clear();
            }
        }
        stats.push(line);
        write_csv_rows(&out.join("stats.csv"), &stats_header, &stats)?;
        if let (Some(every), Some(at)) = (opts.checkpoint_every, next_checkpoint) {
            if line.time >= at - 1e-9 && k < frames {
                let cp = CheckpointRef {
                    frame: k,
                    fluid: built.fluid.snapshot(),
                    emitters: &emitters,
                    physics: &built.physics,
                    coupling: &built.coupling,
                };
                write_atomic(out.join("checkpoint.json"), |w| {
                    serde_json::to_writer(&mut *w, &cp).map_err(std::io::Error::from)
                })?;
                next_checkpoint = Some(((line.time / every + 1e-9).floor() + 1.0) * every);
            }
        }

        let wall = start.elapsed().as_secs_f64();
        let awake_pct = 100.0 * line.awake as f64 / line.particles.max(1) as f64;
        let msg = format!(
            "t {:.3}/{:.3} s  {:.0} steps/s  awake {awake_pct:.0} %",
            line.time,
            scene.duration,
            total_steps as f64 / wall.max(1e-9)
        );
        if let Some(b) = &bar {
            b.set_position(k);
            b.set_message(msg);
        } else if !opts.quiet {
            println!(
                "frame {k}/{frames}  t {:.3} s  substeps {}  awake {awake_pct:.1} %  density error {:.2} %  wall {wall:.1} s",
                line.time,
                line.substeps,
                line.density_error_mean * 100.0
            );
        }
    }
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let plots = io::plot_statistics(out.join("stats.csv").as_path(), &out)?;
    let wall = start.elapsed().as_secs_f64();
    println!(
        "done: {:.3} s simulated in {wall:.1} s wall, {total_steps} substeps, {} fluid particles",
        built.fluid.time(),
        built.fluid.num_particles()
    );
    println!("results in {}/", out.display());
    if written.frames > 0 {
        println!(
            "  {} particle frames ({})",
            written.frames,
            match scene.output.format {
                FormatKind::Vtk => "particles_*.vtk; open particles.vtk.series in ParaView",
                _ => "particles_*.ply; splashsurf reads them",
            }
        );
    }
    if written.previews > 0 {
        println!(
            "  {} previews (preview_*.png, preview.png = last frame)",
            written.previews
        );
    }
    println!(
        "  stats.csv and {} plots ({})",
        plots.len(),
        io::PLOT_FILES.join(", ")
    );
    if !built.bodies.is_empty() {
        println!("  bodies.csv (poses), body_*.vtk (meshes in the body frame)");
    }
    if !scene_probes.is_empty() {
        if probe_rate.is_some() {
            println!("  probes.csv (frame values and interval maxima), probe_samples.csv");
        } else {
            println!("  probes.csv");
        }
    }
    Ok(())
}

#[derive(Default)]
struct FrameOut {
    frames: u64,
    previews: u64,
}

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct BodyRow {
    time: f64,
    body: String,
    x: f32,
    y: f32,
    z: f32,
    qx: f32,
    qy: f32,
    qz: f32,
    qw: f32,
    vx: f32,
    vy: f32,
    vz: f32,
    wx: f32,
    wy: f32,
    wz: f32,
    sleeping: bool,
}

/// Sets the next pose of oscillating kinematic bodies for the end of the frame at `t`.
fn kinematic_targets(scene: &Scene, built: &mut BuiltScene, t: f64) {
    let _ = scene;
    for b in &built.bodies {
        let Some(m) = &b.motion else { continue };
        if let (Some(a), Some(f)) = (m.amplitude, m.frequency) {
            let s = (2.0 * std::f64::consts::PI * f as f64 * t).sin() as f32;
            let p = b.initial_pose.translation + Vector::new(a[0], a[1], a[2]) * s;
            if let Some(rb) = built.physics.bodies.get_mut(b.handle) {
                rb.set_next_kinematic_translation(p);
            }
        }
    }
}

/// Writes each body's colliders as one triangle mesh in the body's frame (`body_<name>.vtk`).
fn write_body_meshes(out: &Path, built: &BuiltScene) -> CliResult {
    use vtkio::model::{
        Attributes, ByteOrder, DataSet, PolyDataPiece, Version, VertexNumbers, Vtk,
    };
    for b in &built.bodies {
        let body_pose = b.initial_pose;
        let mut pts: Vec<f32> = Vec::new();
        let mut cells: Vec<u32> = Vec::new();
        let mut n_tri = 0u32;
        for c in &b.colliders {
            let col = &built.physics.colliders[c.handle];
            let local = body_pose.inverse() * *col.position();
            let (v, idx) = match col.shape().as_typed_shape() {
                rapier3d::parry::shape::TypedShape::Cuboid(s) => s.to_trimesh(),
                rapier3d::parry::shape::TypedShape::Ball(s) => s.to_trimesh(16, 16),
                rapier3d::parry::shape::TypedShape::Capsule(s) => s.to_trimesh(16, 8),
                rapier3d::parry::shape::TypedShape::Cylinder(s) => s.to_trimesh(24),
                rapier3d::parry::shape::TypedShape::Cone(s) => s.to_trimesh(24),
                _ => continue,
            };
            let base = (pts.len() / 3) as u32;
            for p in v {
                let q = local * p;
                pts.extend([q.x, q.y, q.z]);
            }
            for t in idx {
                cells.extend([3, base + t[0], base + t[1], base + t[2]]);
                n_tri += 1;
            }
        }
        let vtk = Vtk {
            version: Version::new_legacy(4, 2),
            title: format!("sleepy-sph body {} (body frame)", b.name),
            byte_order: ByteOrder::BigEndian,
            file_path: None,
            data: DataSet::inline(PolyDataPiece {
                points: pts.into(),
                verts: None,
                lines: None,
                polys: Some(VertexNumbers::Legacy {
                    num_cells: n_tri,
                    vertices: cells,
                }),
                strips: None,
                data: Attributes::new(),
            }),
        };
        let path = out.join(format!("body_{}.vtk", b.name));
        write_atomic(&path, |w| vtk.write_legacy(w).map_err(std::io::Error::from))?;
    }
    Ok(())
}

/// `sleepy-sph plot DIR`.
pub fn plot(dir: &Path) -> CliResult {
    let csv = dir.join("stats.csv");
    if !csv.is_file() {
        return Err(format!(
            "{}: no stats.csv here (a folder written by `sleepy-sph run`)",
            dir.display()
        )
        .into());
    }
    let paths = io::plot_statistics(csv.as_path(), dir)?;
    for p in paths {
        println!("{}", p.display());
    }
    Ok(())
}
