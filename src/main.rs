//! The `sleepy-sph` command-line tool: parses the arguments and calls [`cli`], which runs scenes
//! with the library's `SceneRunner` and prints.

mod cli;

use clap::{Parser, Subcommand};
use cli::bench::BenchOptions;
use sleepy_sph::scene::schema::{ColorKind, FormatKind, ViewKind};
use sleepy_sph::{SimdMode, SleepMode, SolverParams};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "sleepy-sph", version, about = "Sleepy WCSPH fluids for Rapier")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    threads: Option<usize>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene and write its frames, statistics and previews (default: the built-in dam
    /// break with floating boxes, into a new folder under out/).
    Run {
        /// Scene file (scenes/*.toml); without it, the built-in default scene.
        scene: Option<PathBuf>,
        /// Output directory (created; must be empty). Default: a new folder out/NAME-NNN.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Simulated seconds (overrides the scene's `duration`).
        #[arg(long)]
        until: Option<f64>,
        /// Particle files: vtk (ParaView), ply (splashsurf) or none.
        #[arg(long, value_parser = ["vtk", "ply", "none"])]
        format: Option<String>,
        /// Write PNG previews (always on for the built-in scene run without arguments).
        #[arg(long)]
        preview: bool,
        /// Preview camera.
        #[arg(long, value_parser = ["front", "back", "side", "top", "oblique"])]
        view: Option<String>,
        /// Preview colouring: by sleep state or by speed.
        #[arg(long, value_parser = ["state", "speed"])]
        color_by: Option<String>,
        /// Only errors and the final summary.
        #[arg(long)]
        quiet: bool,
        /// Write DIR/checkpoint.json (the fluid, the Rapier world and the coupling) every this
        /// many simulated seconds, for `resume`.
        #[arg(long)]
        checkpoint_every: Option<f64>,
    },
    /// Continue an interrupted run from DIR/checkpoint.json (frames after it are rewritten,
    /// bit-identical to those of the run that wrote the checkpoint).
    Resume {
        /// Folder of the run (written by `run --checkpoint-every`).
        dir: PathBuf,
        /// Only errors and the final summary.
        #[arg(long)]
        quiet: bool,
    },
    /// Check a scene file: validate it, print the resolved parameters, particle counts, time
    /// step and memory estimate, and build it (nothing runs).
    Check {
        /// Scene file.
        scene: PathBuf,
    },
    /// Draw the statistics of a run folder (stats.csv) as PNG plots in that folder.
    Plot {
        /// Folder written by `run`.
        dir: PathBuf,
    },
    /// Measure the price of each speed/accuracy knob on reference scenes (the default scene,
    /// Martin & Moyce, the tensile dam break; the 50k sleep curves are read, not re-run) and
    /// write OUT/tradeoffs.md with PNG plots (docs/tradeoffs.md says how long it takes).
    Study {
        /// Folder for tradeoffs.md and the plots (created).
        #[arg(long, default_value = "docs")]
        out: PathBuf,
        /// Reduced sizes and durations: a smoke test (seconds); its figures mean nothing.
        #[arg(long)]
        smoke: bool,
        /// Cases run at once, each on one thread (default: the --threads value, else all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Folder of the 50k sleep trade curves (trade_50k.md, trade_50k_b.md); "none" leaves
        /// that table out.
        #[arg(long, default_value = "docs/bench/trade_323ace0")]
        sleep_curves: String,
    },
    /// Benchmark the solver and print the figures.
    Bench {
        /// Scene to benchmark (settled-bodies and harbor: the harbour of docs/sleeping.md, a
        /// settled pool with 20 floating boxes coupled to Rapier; partly-active: a settled
        /// pool of which the fraction --active is kept moving).
        #[arg(long, default_value = "dam-break", value_parser = ["dam-break", "settled-pool", "corner-dam-break", "settled-bodies", "harbor", "partly-active"])]
        scene: String,
        /// partly-active: fraction of the particles kept moving, in (0, 1) (default 0.25).
        #[arg(long, allow_negative_numbers = true)]
        active: Option<f64>,
        /// Sleeping strategy (harbor: of its sleeping run, adaptive when off is given; it
        /// always runs sleeping off too).
        #[arg(long, default_value = "off", value_parser = ["off", "paper", "adaptive"])]
        sleep: String,
        /// Adaptive sleeping: wake speed in sqrt(g spacing) (default 1.0).
        #[arg(long)]
        wake_speed: Option<f32>,
        /// Adaptive sleeping: sleep speed in sqrt(g spacing) (default 0.6).
        #[arg(long)]
        sleep_speed: Option<f32>,
        /// Adaptive sleeping: pressure change that wakes a particle, in rho0 g spacing
        /// (default 3.0).
        #[arg(long)]
        pressure_change: Option<f32>,
        /// harbor: stop after the sleeping run (no sleeping-off reference runs, no error or
        /// CPU ratio).
        #[arg(long)]
        sleeping_only: bool,
        /// corner-dam-break: simulated seconds; harbor: the longest the sleeping run may take
        /// to sleep again after the ball's release.
        #[arg(long, default_value_t = 6.0)]
        until: f64,
        /// corner-dam-break: jitter of the initial positions, in spacings.
        #[arg(long, default_value_t = 0.0)]
        jitter: f32,
        /// corner-dam-break: artificial viscosity coefficient alpha instead of the scene's
        /// (0.02).
        #[arg(long, allow_negative_numbers = true)]
        viscosity_alpha: Option<f32>,
        /// corner-dam-break: further height-map times, s (multiples of 0.05 s up to --until,
        /// comma-separated or repeated).
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        maps_at: Vec<f64>,
        /// corner-dam-break: stop at T_rest + 1 s once the run has come to rest (the
        /// column-height standard deviation below 0.25 spacing for a second; its height map
        /// is written there), or at --until.
        #[arg(long)]
        stop_at_rest: bool,
        /// corner-dam-break, harbor: also write the full result (height maps) as JSON to this
        /// file.
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// Approximate fluid particles (default 50000; settled-bodies, harbor and
        /// partly-active: 200000).
        #[arg(long)]
        particles: Option<usize>,
        /// Timed steps.
        #[arg(long, default_value_t = 100)]
        steps: u32,
        /// Simulated seconds before timing starts (partly-active: of the drive, after the
        /// settle).
        #[arg(long, default_value_t = 0.2)]
        warmup: f32,
        /// Print one JSON object as the last line.
        #[arg(long)]
        json: bool,
        /// Verlet skin of the neighbour lists, as a fraction of the support radius.
        #[arg(long, default_value_t = SolverParams::default().neighbor_skin)]
        skin: f32,
        /// Factor of the CFL time-step condition.
        #[arg(long, default_value_t = SolverParams::default().cfl_factor)]
        cfl: f32,
        /// Use the portable scalar loops even where AVX2 is available.
        #[arg(long)]
        scalar: bool,
    },
    /// Compare two corner-dam-break results: RMS of the free-surface height maps, in spacings.
    Compare {
        /// First result (JSON written by `bench --scene corner-dam-break --out`).
        a: std::path::PathBuf,
        /// Second result.
        b: std::path::PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(t) = cli.threads {
        if t == 0 {
            eprintln!("error: --threads must be at least 1");
            return ExitCode::from(2);
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
        {
            eprintln!("error: --threads: {e}");
            return ExitCode::from(2);
        }
    }
    let no_command = cli.command.is_none();
    let command = cli.command.unwrap_or(Command::Run {
        scene: None,
        out: None,
        until: None,
        format: None,
        preview: true,
        view: None,
        color_by: None,
        quiet: false,
        checkpoint_every: None,
    });
    let result = match command {
        Command::Run {
            scene,
            out,
            until,
            format,
            preview,
            view,
            color_by,
            quiet,
            checkpoint_every,
        } => cli::run(&cli::RunOptions {
            checkpoint_every,
            resume: None,
            preview: preview || no_command,
            format: format.map(|f| match f.as_str() {
                "ply" => FormatKind::Ply,
                "none" => FormatKind::None,
                _ => FormatKind::Vtk,
            }),
            view: view.map(|v| match v.as_str() {
                "back" => ViewKind::Back,
                "side" => ViewKind::Side,
                "top" => ViewKind::Top,
                "oblique" => ViewKind::Oblique,
                _ => ViewKind::Front,
            }),
            color_by: color_by.map(|c| match c.as_str() {
                "speed" => ColorKind::Speed,
                _ => ColorKind::State,
            }),
            scene,
            out,
            until,
            quiet,
        }),
        Command::Check { scene } => cli::check(&scene),
        Command::Resume { dir, quiet } => {
            if dir.join("scene.toml").is_file() {
                cli::run(&cli::RunOptions {
                    resume: Some(dir),
                    quiet,
                    ..Default::default()
                })
            } else {
                Err(format!(
                    "{}: no scene.toml here (a folder written by `sleepy-sph run`)",
                    dir.display()
                )
                .into())
            }
        }
        Command::Plot { dir } => cli::plot(&dir),
        Command::Study {
            out,
            smoke,
            jobs,
            sleep_curves,
        } => {
            let jobs = jobs
                .or(cli.threads)
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            if jobs == 0 {
                eprintln!("error: --jobs must be at least 1");
                return ExitCode::from(2);
            }
            cli::study::study(&cli::study::StudyOptions {
                out,
                smoke,
                jobs,
                sleep_curves: (sleep_curves != "none").then(|| PathBuf::from(sleep_curves)),
            })
        }
        Command::Compare { a, b } => cli::bench::compare(&a, &b),
        Command::Bench {
            scene,
            active,
            sleep,
            wake_speed,
            sleep_speed,
            pressure_change,
            sleeping_only,
            until,
            jitter,
            viscosity_alpha,
            maps_at,
            stop_at_rest,
            out,
            particles,
            steps,
            warmup,
            json,
            skin,
            cfl,
            scalar,
        } => {
            let solver = SolverParams {
                neighbor_skin: skin,
                cfl_factor: cfl,
                simd: if scalar {
                    SimdMode::Scalar
                } else {
                    SimdMode::Auto
                },
                ..SolverParams::default()
            };
            // the harbour always has a sleeping run: adaptive unless paper is asked for
            let sleep = if scene == "harbor" && sleep == "off" {
                "adaptive".to_string()
            } else {
                sleep
            };
            let adaptive_arg = [
                (wake_speed.is_some(), "--wake-speed"),
                (sleep_speed.is_some(), "--sleep-speed"),
                (pressure_change.is_some(), "--pressure-change"),
            ]
            .iter()
            .find_map(|(given, arg)| given.then_some(*arg));
            let sleep_kind = sleep.clone();
            let sleep = match sleep.as_str() {
                "paper" => SleepMode::Paper(Default::default()),
                "adaptive" => {
                    let mut a = sleepy_sph::AdaptiveSleep::default();
                    if let Some(w) = wake_speed {
                        a.wake_speed = w;
                    }
                    if let Some(v) = sleep_speed {
                        a.sleep_speed = v;
                    }
                    if let Some(v) = pressure_change {
                        a.pressure_change = v;
                    }
                    SleepMode::Adaptive(a)
                }
                _ => SleepMode::Off,
            };
            let particles = particles.unwrap_or(match scene.as_str() {
                "settled-bodies" | "harbor" | "partly-active" => cli::harbor::BASE_PARTICLES,
                _ => 50_000,
            });
            if let Err(e) = sleep.validate() {
                Err(e.into())
            } else if let Some(arg) = adaptive_arg.filter(|_| sleep_kind != "adaptive") {
                Err(format!("{arg} applies to --sleep adaptive only, not {sleep_kind}").into())
            } else if active.is_some() && scene != "partly-active" {
                Err(format!("--active applies to --scene partly-active only, not {scene}").into())
            } else if scene != "corner-dam-break"
                && let Some(arg) = [
                    (viscosity_alpha.is_some(), "--viscosity-alpha"),
                    (!maps_at.is_empty(), "--maps-at"),
                    (stop_at_rest, "--stop-at-rest"),
                ]
                .iter()
                .find_map(|(given, arg)| given.then_some(*arg))
            {
                Err(format!("{arg} applies to --scene corner-dam-break only, not {scene}").into())
            } else if sleeping_only && scene != "harbor" {
                Err(format!("--sleeping-only applies to --scene harbor only, not {scene}").into())
            } else if scene == "harbor" {
                cli::harbor::harbor(&cli::harbor::HarborOptions {
                    particles,
                    sleep,
                    solver,
                    cap_s: until,
                    threads: rayon::current_num_threads(),
                    out,
                    sleeping_only,
                })
            } else if scene == "corner-dam-break" {
                let extras = cli::corner::CornerExtras {
                    viscosity_alpha,
                    maps_at,
                    stop_at_rest,
                };
                cli::bench::corner(particles, sleep, solver, jitter, until, out, &extras)
            } else {
                cli::bench::bench(&BenchOptions {
                    scene,
                    particles,
                    steps,
                    warmup_s: warmup,
                    active: active.unwrap_or(cli::partly::DEFAULT_ACTIVE),
                    solver,
                    sleep,
                    json,
                })
            }
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => match e.downcast_ref::<cli::Interrupted>() {
            Some(i) => {
                eprintln!("{i}");
                ExitCode::from(cli::INTERRUPTED_EXIT_CODE)
            }
            None => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
    }
}
