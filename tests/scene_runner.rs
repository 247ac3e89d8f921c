//! The library's scene runner: emitters, drains, kinematic motions and probes run in-process as
//! they do in `sleepy-sph run`, whose files it writes byte for byte; the shipped corner dam
//! break with its overrides.

use sleepy_sph::SleepMode;
use sleepy_sph::scene::{RunError, RunOutput, Scene, SceneRunner};
use std::fs;
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_sleepy-sph");

/// 5 x 6 x 5 = 150 particles at 5 cm in a 0.5 m tank, a floating cube, two probes, a nozzle,
/// a drain in the block's corner and an oscillating paddle (not coupled); 2 frames of 0.025 s.
const MOTION: &str = r#"
name = "motion"
duration = 0.05
preset = "accurate"

[fluid]
spacing = 0.05

[[tank]]
min = [0.0, 0.0, 0.0]
max = [0.5, 0.5, 0.5]

[[block]]
min = [0.0, 0.0, 0.0]
max = [0.25, 0.3, 0.25]

[[body]]
name = "cube"
position = [0.4, 0.06, 0.4]
[[body.collider]]
shape = "cuboid"
half_extents = [0.05, 0.05, 0.05]
density = 500.0

[[probe]]
name = "column"
kind = "height"
x = 0.125
z = 0.125

[[probe]]
kind = "body"
body = "cube"

[[emitter]]
position = [0.25, 0.4, 0.25]
velocity = [0.0, -1.5, 0.0]
radius = 0.06

[[drain]]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]

[[body]]
name = "paddle"
type = "kinematic"
coupled = false
position = [0.4, 0.3, 0.4]
[body.motion]
amplitude = [0.05, 0.0, 0.0]
frequency = 5.0
[[body.collider]]
shape = "cuboid"
half_extents = [0.01, 0.05, 0.05]

[output]
fps = 40
"#;

/// In-process, without output: the nozzle's two layers of 5 particles, the drain's 8 corner
/// particles in the first frame, the paddle on its sine, the probe columns; no step after the
/// last frame.
#[test]
fn runner_runs_emitters_drains_and_motions() {
    let scene = Scene::parse(MOTION, "motion.toml").expect("valid scene");
    let mut runner = SceneRunner::new(scene).expect("built");
    assert_eq!((runner.frame(), runner.frames()), (0, 2));
    assert_eq!(runner.record().particles, 150);
    assert_eq!(
        runner.probe_columns(),
        [
            "column_height_m",
            "cube_x",
            "cube_y",
            "cube_z",
            "cube_vx",
            "cube_vy",
            "cube_vz"
        ]
    );
    assert!((runner.probe_values()[0] - 0.3).abs() < 0.01 * 0.05);
    let (mut emitted, mut drained) = (0, 0);
    for k in 1..=2 {
        let r = runner.step_frame().expect("step");
        assert_eq!(runner.frame(), k);
        assert!(r.substeps > 0);
        // the first substep of the run builds the lists, and no frame rebuilds more than it steps
        assert!(r.neighbor_rebuilds >= 1 && r.neighbor_rebuilds <= r.substeps);
        // each stage's time is part of the frame's
        let stages = r.neighbors_s
            + r.density_s
            + r.forces_s
            + r.integrate_s
            + r.classify_s
            + r.solids_s
            + r.other_s;
        assert!(
            stages <= r.frame_wall_s * (1.0 + 1e-9) + 1e-9,
            "{stages} > {}",
            r.frame_wall_s
        );
        if k == 1 {
            assert_eq!(r.drained, 8);
        }
        emitted += r.emitted;
        drained += r.drained;
        assert_eq!(r.particles, 150 + emitted - drained);
        let paddle = &runner.built().bodies[1];
        assert_eq!(paddle.name, "paddle");
        let x = runner.physics().bodies[paddle.handle].translation().x as f64;
        let t = 0.025 * k as f64;
        let expect = 0.4 + 0.05 * (2.0 * std::f64::consts::PI * 5.0 * t).sin();
        assert!(
            (x - expect).abs() < 1e-5,
            "paddle x {x} at {t}, expected {expect}"
        );
    }
    assert_eq!(emitted, 10);
    assert!(runner.is_finished());
    assert!(matches!(
        runner.step_frame(),
        Err(RunError::Finished { frames: 2 })
    ));
    assert!(runner.finish().expect("no output").plots.is_empty());
}

/// Columns of `stats.csv` that hold wall times (which differ between runs).
const WALL_COLUMNS: [&str; 9] = [
    "step_time_s",
    "frame_wall_s",
    "neighbors_s",
    "density_s",
    "forces_s",
    "integrate_s",
    "other_s",
    "classify_s",
    "solids_s",
];

/// `stats.csv` without the wall-time columns.
fn stats_without_wall_times(path: &Path) -> Vec<Vec<String>> {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !WALL_COLUMNS.contains(&header[i]))
        .collect();
    std::iter::once(header.iter().map(|s| s.to_string()).collect::<Vec<_>>())
        .chain(lines.map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| v[i].to_string()).collect()
        }))
        .collect()
}

/// A program that runs a scene with output gets the files of `sleepy-sph run`, byte for byte
/// (the statistics but for their wall times).
#[test]
fn runner_output_is_the_command_line_output() {
    let tmp = tempfile::tempdir().unwrap();
    let (lib, cli) = (tmp.path().join("lib"), tmp.path().join("cli"));
    let scene = Scene::parse(MOTION, "motion.toml").expect("valid scene");
    let mut runner = SceneRunner::new(scene)
        .and_then(|r| r.with_output(RunOutput::new(&lib)))
        .expect("runner with output");
    runner.run_to_end().expect("run");
    let summary = runner.finish().expect("plots");
    assert_eq!(summary.particle_frames, 3);
    assert_eq!(summary.previews, 0);
    assert!(!summary.plots.is_empty());

    let file = tmp.path().join("motion.toml");
    fs::write(&file, MOTION).unwrap();
    let o = Command::new(BIN)
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            cli.to_str().unwrap(),
        ])
        .current_dir(tmp.path())
        .output()
        .expect("the binary runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    for f in [
        "scene.toml",
        "particles_00000.vtk",
        "particles_00001.vtk",
        "particles_00002.vtk",
        "particles.vtk.series",
        "bodies.csv",
        "probes.csv",
        "body_cube.vtk",
        "body_paddle.vtk",
    ] {
        let (a, b) = (fs::read(lib.join(f)), fs::read(cli.join(f)));
        assert!(a.is_ok() && b.is_ok(), "{f}: {a:?} {b:?}");
        assert!(a.unwrap() == b.unwrap(), "{f} differs");
    }
    assert_eq!(
        stats_without_wall_times(&lib.join("stats.csv")),
        stats_without_wall_times(&cli.join("stats.csv"))
    );
}

/// The output starts at frame 0: a runner that has stepped refuses it, naming `output`.
#[test]
fn runner_output_only_before_the_first_step() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = Scene::parse(MOTION, "motion.toml").expect("valid scene");
    let mut runner = SceneRunner::new(scene).expect("built");
    runner.step_frame().expect("step");
    let e = runner
        .with_output(RunOutput::new(tmp.path()))
        .err()
        .expect("refused");
    assert!(e.to_string().starts_with("output:"), "{e}");
    assert!(fs::read_dir(tmp.path()).unwrap().next().is_none());
    let scene = Scene::parse(MOTION, "motion.toml").expect("valid scene");
    let e = SceneRunner::new(scene)
        .and_then(|r| r.with_output(RunOutput::new(tmp.path()).checkpoint_every(-1.0)))
        .err()
        .expect("refused");
    assert!(e.to_string().contains("checkpoint_every"), "{e}");
}

/// The shipped corner dam break (scenes/corner_dam_break_50k.toml): a closed 1 x 0.8 x 1 m box,
/// a 0.5 m cube of water, adaptive sleeping; `set_particle_count` sets the spacing as
/// `fluid.particles` does, and the other overrides are its resolved fields.
#[test]
fn corner_dam_break_and_its_overrides() {
    let file =
        Scene::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/corner_dam_break_50k.toml"))
            .expect("shipped file");
    let mut scene = Scene::corner_dam_break();
    assert_eq!(scene.name, "corner_dam_break_50k");
    assert_eq!(scene.fluid, file.fluid);
    assert_eq!(scene.sleep, file.sleep);
    assert!(matches!(scene.sleep, SleepMode::Adaptive(_)));
    assert_eq!(scene.file.tank.len(), 1);
    assert_eq!(scene.file.tank[0].max, [1.0, 0.8, 1.0]);
    assert_eq!(scene.file.tank[0].closed, Some(true));
    assert_eq!(scene.file.block[0].max, [0.5, 0.5, 0.5]);
    assert_eq!(scene.spacing(), (0.125f64 / 50_000.0).cbrt() as f32);

    scene.set_particle_count(3000).expect("3000 particles");
    assert_eq!(scene.spacing(), (0.125f64 / 3000.0).cbrt() as f32);
    scene.sleep = SleepMode::Off;
    let built = scene.build().expect("built");
    assert_eq!(built.fluid.num_particles(), 14 * 14 * 14);
    assert_eq!(built.fluid.sleep_mode(), &SleepMode::Off);

    let e = scene.set_particle_count(0).expect_err("zero particles");
    assert_eq!(e.path, "fluid.particles");
    assert_eq!(
        scene.spacing(),
        (0.125f64 / 3000.0).cbrt() as f32,
        "unchanged"
    );
}

/// `set_particle_count` refuses a spacing thicker than a block, naming `fluid.particles` and
/// the block.
#[test]
fn particle_count_too_small_for_a_block() {
    let mut scene = Scene::parse(
        "[fluid]\nspacing = 0.01\n[[block]]\nmin = [0, 0, 0]\nmax = [1, 0.05, 1]\n",
        "flat.toml",
    )
    .expect("valid scene");
    let e = scene.set_particle_count(10).expect_err("too coarse");
    assert_eq!(e.path, "fluid.particles");
    assert!(e.message.contains("block[0].max"), "{e}");
    assert_eq!(scene.spacing(), 0.01);
}

/// A jittered corner dam break is the same on every build, each particle within the jitter of
/// its lattice point; a negative jitter is refused, naming `block_jitter`.
#[test]
fn block_jitter_is_reproducible() {
    let mut scene = Scene::corner_dam_break();
    scene.set_particle_count(1000).expect("1000 particles");
    let lattice: Vec<_> = scene
        .build()
        .unwrap()
        .fluid
        .particles()
        .map(|p| p.position)
        .collect();
    scene.block_jitter = 0.01;
    let a: Vec<_> = scene
        .build()
        .unwrap()
        .fluid
        .particles()
        .map(|p| p.position)
        .collect();
    let b: Vec<_> = scene
        .build()
        .unwrap()
        .fluid
        .particles()
        .map(|p| p.position)
        .collect();
    assert_eq!(a, b);
    assert_ne!(a, lattice);
    let s = scene.spacing();
    for (p, q) in a.iter().zip(&lattice) {
        assert!(
            (*p - *q).abs().max_element() <= 0.01 * s * 1.0001,
            "{p} vs {q}"
        );
    }
    scene.block_jitter = -1.0;
    let e = scene.build().err().expect("refused");
    assert!(e.message.contains("block_jitter"), "{e}");
}
