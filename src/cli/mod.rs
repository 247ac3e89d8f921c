//! The `check`, `run`, `resume` and `plot` subcommands, and `bench` and `compare` ([`bench`]).
//!
//! `run` and `resume` are the library's [`SceneRunner`] behind the command line: what runs in a
//! frame and what is written is the runner's; this module parses the options, picks the output
//! folder, refuses scenes larger than the available memory and reports progress.

pub mod bench;
pub mod corner;
pub mod harbor;
pub mod partly;
pub mod study;

use indicatif::{ProgressBar, ProgressStyle};
use sleepy_sph::io;
use sleepy_sph::params::{SleepMode, SpeedOfSound, Viscosity};
use sleepy_sph::scene::schema::{BodyKind, ColorKind, FormatKind, ViewKind};
use sleepy_sph::scene::{FrameRecord, RunOutput, Scene, SceneRunner};
use std::error::Error;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Result of a subcommand; every error is one message for the user (exit code 2, or
/// [`INTERRUPTED_EXIT_CODE`] for [`Interrupted`]).
pub type CliResult = Result<(), Box<dyn Error>>;

/// Exit code of a `run` or `resume` stopped by Ctrl-C (128 + SIGINT, as shells report it).
pub const INTERRUPTED_EXIT_CODE: u8 = 130;

/// `run` or `resume` stopped by Ctrl-C after finishing the frame being written; the message
/// says what is in the folder and how to resume (exit code [`INTERRUPTED_EXIT_CODE`]).
#[derive(Debug)]
pub struct Interrupted(pub String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl Error for Interrupted {}

/// Catches Ctrl-C (SIGINT) for the run loop: the first sets the returned flag, which the loop
/// reads between frames (docs/stability.md, "Interrupted runs"); a second ends the process at
/// once with [`INTERRUPTED_EXIT_CODE`] (every file is written atomically, src/io/atomic.rs, so
/// none is left half-written). Where no handler can be set, Ctrl-C keeps its default.
fn catch_ctrl_c() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let set = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            eprintln!("\ninterrupted again: stopping now");
            std::process::exit(INTERRUPTED_EXIT_CODE.into());
        }
        eprintln!(
            "\ninterrupted: finishing the frame being written (Ctrl-C again to stop at once)"
        );
    });
    if let Err(e) = set {
        eprintln!("warning: Ctrl-C will stop the run at once, without a checkpoint: {e}");
    }
    flag
}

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

/// The scene file, or the built-in default scene.
fn load(scene: Option<&Path>) -> Result<Scene, Box<dyn Error>> {
    Ok(match scene {
        Some(p) => Scene::load(p)?,
        None => Scene::default_scene(),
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

pub(crate) fn sleep_text(s: &SleepMode) -> String {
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

/// `sleepy-sph run` and `sleepy-sph resume`: the library's [`SceneRunner`] with the command
/// line's overrides, writing into the output folder, with a progress bar on a terminal (a line
/// per frame otherwise) and a summary of what was written.
pub fn run(opts: &RunOptions) -> CliResult {
    let resume_scene = opts.resume.as_ref().map(|d| d.join("scene.toml"));
    let mut scene = load(resume_scene.as_deref().or(opts.scene.as_deref()))?;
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
    scene.output.preview |= opts.preview;
    if let Some(v) = opts.view {
        scene.output.preview_view = v;
    }
    if let Some(c) = opts.color_by {
        scene.output.preview_color = c;
    }
    check_memory(&scene)?;
    let interrupted = catch_ctrl_c();
    let runner = SceneRunner::new(scene)?;
    if interrupted.load(Ordering::SeqCst) {
        return Err(
            Interrupted("interrupted before the run started: nothing was written".into()).into(),
        );
    }

    // the output folder: created (and tested for writing) before anything runs
    let mut runner = match (&opts.resume, &opts.out) {
        (Some(d), _) => runner.resume(d)?,
        (None, out) => {
            let dir = match out {
                Some(d) => {
                    prepare_out_dir(d)?;
                    d.clone()
                }
                None => fresh_out_dir(&runner.scene().name)?,
            };
            runner.with_output(RunOutput {
                dir,
                checkpoint_every: opts.checkpoint_every,
            })?
        }
    };
    let out = runner
        .output_dir()
        .expect("the runner writes a folder")
        .to_path_buf();
    let frames = runner.frames();
    let duration = runner.scene().duration;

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
        let scene = runner.scene();
        println!(
            "{}: {} fluid particles, {} boundary samples, {} bodies, spacing {:.4} m, {frames} frames of {:.4} s -> {}",
            scene.name,
            runner.fluid().num_particles(),
            runner.fluid().num_boundary_particles(),
            runner.built().bodies.len(),
            scene.spacing(),
            scene.frame_dt() as f64,
            out.display()
        );
    }

    let start = Instant::now();
    let mut total_steps = 0u64;
    let report = |k: u64, line: &FrameRecord, total_steps: u64| {
        let wall = start.elapsed().as_secs_f64();
        let awake_pct = 100.0 * line.awake as f64 / line.particles.max(1) as f64;
        let msg = format!(
            "t {:.3}/{:.3} s  {:.0} steps/s  awake {awake_pct:.0} %",
            line.time,
            duration,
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
    };
    if opts.resume.is_none() {
        report(runner.frame(), runner.record(), total_steps);
    }
    let mut warned_clamp = false;
    while !runner.is_finished() {
        if interrupted.load(Ordering::SeqCst) {
            if let Some(b) = &bar {
                b.abandon();
            }
            return Err(interrupted_run(&mut runner, &out)?.into());
        }
        let line = runner.step_frame()?;
        total_steps += line.substeps as u64;
        if line.fixed_dt_clamped > 0 && !warned_clamp {
            warned_clamp = true;
            eprintln!(
                "warning: solver.fixed_dt was clamped to the stable step in {} of the {} \
                 substeps of frame {} (stats.csv, column fixed_dt_clamped, counts every frame)",
                line.fixed_dt_clamped,
                line.substeps,
                runner.frame()
            );
        }
        report(runner.frame(), &line, total_steps);
    }
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let summary = runner.finish()?;
    let wall = start.elapsed().as_secs_f64();
    println!(
        "done: {:.3} s simulated in {wall:.1} s wall, {total_steps} substeps, {} fluid particles",
        runner.fluid().time(),
        runner.fluid().num_particles()
    );
    println!("results in {}/", out.display());
    let output = &runner.scene().output;
    if summary.particle_frames > 0 {
        println!(
            "  {} particle frames ({})",
            summary.particle_frames,
            match output.format {
                FormatKind::Vtk => "particles_*.vtk; open particles.vtk.series in ParaView",
                _ => "particles_*.ply; splashsurf reads them",
            }
        );
    }
    if summary.previews > 0 {
        println!(
            "  {} previews (preview_*.png, preview.png = last frame)",
            summary.previews
        );
    }
    println!(
        "  stats.csv and {} plots ({})",
        summary.plots.len(),
        io::PLOT_FILES.join(", ")
    );
    if !runner.built().bodies.is_empty() {
        println!("  bodies.csv (poses), body_*.vtk (meshes in the body frame)");
    }
    if !runner.probe_columns().is_empty() {
        if output.probe_rate.is_some() {
            println!("  probes.csv (frame values and interval maxima), probe_samples.csv");
        } else {
            println!("  probes.csv");
        }
    }
    Ok(())
}

/// Stops a run on Ctrl-C after its last complete frame: writes a checkpoint when the run takes
/// them and says what the folder holds and how to go on.
fn interrupted_run(runner: &mut SceneRunner, out: &Path) -> Result<Interrupted, Box<dyn Error>> {
    let (k, frames) = (runner.frame(), runner.frames());
    let head = format!(
        "interrupted at frame {k} of {frames} (t = {:.4} s): frames 0 to {k} are complete in {}",
        runner.fluid().time(),
        out.display()
    );
    Ok(Interrupted(match runner.write_checkpoint()? {
        Some(cp) => format!(
            "{head}; checkpoint.json holds frame {cp}\nto continue the run: sleepy-sph resume {}",
            out.display()
        ),
        None => format!(
            "{head}; no checkpoint, so the run cannot be resumed\nto make a run resumable, \
             run it with --checkpoint-every SECONDS"
        ),
    }))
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
