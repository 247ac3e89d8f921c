//! The command-line tool end to end: the built binary on tiny scenes, its files, their headers
//! and values, and its errors (one message, exit code 2, nothing half-written).

use std::fs;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use vtkio::model::{Attribute, DataSet, Piece, Vtk};

const BIN: &str = env!("CARGO_BIN_EXE_sleepy-sph");

/// A tiny scene: 5 x 6 x 5 = 150 particles at 5 cm in a 0.5 x 0.5 x 0.5 m tank, a small box on
/// the dry floor, two probes, 2 frames of 0.025 s, 160 x 120 previews.
const TINY: &str = r#"
name = "tiny"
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
name = "floor"
kind = "pressure"
point = [0.125, 0.05, 0.125]

[output]
fps = 40
preview_width = 160
preview_height = 120
"#;

fn run(args: &[&str], cwd: &Path) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn write_scene(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn decode_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let dec = png::Decoder::new(BufReader::new(fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Asserts a user error: exit code 2, one `error:` line that contains every `needle`.
fn assert_user_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one message expected, got: {err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
}

#[test]
fn cli_run_writes_frames_tables_and_previews() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write_scene(tmp.path(), "tiny.toml", TINY);
    let out = tmp.path().join("result");
    let o = run(
        &[
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--preview",
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // not a terminal: a plain line per frame (frames 0, 1, 2)
    assert_eq!(stdout(&o).matches("frame ").count(), 3, "{}", stdout(&o));

    let files = entries(&out);
    for f in [
        "particles_00000.vtk",
        "particles_00001.vtk",
        "particles_00002.vtk",
        "particles.vtk.series",
        "preview_00000.png",
        "preview.png",
        "stats.csv",
        "bodies.csv",
        "probes.csv",
        "body_cube.vtk",
        "scene.toml",
        "awake_fraction.png",
    ] {
        assert!(files.contains(&f.to_string()), "{f} missing in {files:?}");
    }
    assert!(
        !files.iter().any(|f| f.contains(".tmp-")),
        "temporary files left: {files:?}"
    );

    // frame 0 is the state at t = 0: the lattice, at rest
    let vtk = Vtk::import(out.join("particles_00000.vtk")).expect("vtkio reads the frame");
    assert!(vtk.title.contains("time=0e0"), "{}", vtk.title);
    let DataSet::PolyData { pieces, .. } = vtk.data else {
        panic!("not POLYDATA")
    };
    let Piece::Inline(piece) = pieces.into_iter().next().unwrap() else {
        panic!("not inline")
    };
    let points: Vec<f32> = piece.points.cast_into().unwrap();
    assert_eq!(points.len(), 3 * 150);
    let mut ys: Vec<f32> = points.iter().skip(1).step_by(3).copied().collect();
    ys.sort_by(f32::total_cmp);
    assert!((ys[0] - 0.025).abs() < 1e-6 && (ys[149] - 0.275).abs() < 1e-6);
    let mut names = Vec::new();
    for a in &piece.data.point {
        match a {
            Attribute::DataArray(d) => {
                names.push(d.name.clone());
                let v: Vec<f32> = d.data.clone().cast_into().unwrap();
                assert!(v.iter().all(|c| *c == 0.0), "velocity at t = 0");
            }
            Attribute::Field { data_array, .. } => {
                for f in data_array {
                    names.push(f.name.clone());
                    if f.name == "id" {
                        let mut ids: Vec<u32> = f.data.clone().cast_into().unwrap();
                        ids.sort();
                        assert_eq!(ids, (0..150).collect::<Vec<u32>>());
                    }
                    if f.name == "density" {
                        let rho: Vec<f32> = f.data.clone().cast_into().unwrap();
                        assert!(rho.iter().all(|r| *r == 1000.0), "rest density at t = 0");
                    }
                }
            }
        }
    }
    names.sort();
    assert_eq!(names, ["density", "id", "pressure", "state", "velocity"]);

    // statistics: header, one row per frame, times 0, 0.025, 0.05
    let stats = fs::read_to_string(out.join("stats.csv")).unwrap();
    let mut lines = stats.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for c in [
        "time",
        "dt",
        "substeps",
        "awake",
        "intermediate",
        "asleep",
        "step_time_s",
        "density_error_mean",
        "kinetic_energy",
        "neighbors_s",
        "forces_s",
    ] {
        assert!(header.contains(&c), "{c} not in {header:?}");
    }
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3);
    for (k, r) in rows.iter().enumerate() {
        assert!(
            (r[0] - 0.025 * k as f64).abs() < 1e-6,
            "time of row {k}: {}",
            r[0]
        );
    }
    assert_eq!(rows[0][2], 0.0, "no substeps before frame 0");
    assert!(rows[1][2] > 0.0 && rows[1][1] > 0.0);
    // accurate preset: no sleeping, all 150 awake
    assert!(rows.iter().all(|r| r[3] == 150.0));
    // the column falls: kinetic energy grows from zero
    assert_eq!(rows[0][9], 0.0);
    assert!(rows[2][9] > rows[1][9] && rows[1][9] > 0.0);

    // bodies: one row per frame; the cube starts where the scene put it
    let bodies = fs::read_to_string(out.join("bodies.csv")).unwrap();
    let mut bl = bodies.lines();
    assert_eq!(
        bl.next().unwrap(),
        "time,body,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz,sleeping"
    );
    let first: Vec<&str> = bl.next().unwrap().split(',').collect();
    assert_eq!(first[1], "cube");
    assert_eq!(first[2..5], ["0.4", "0.06", "0.4"]);
    assert_eq!(bl.count(), 2);

    // probes: the column's water height at t = 0 is the block's top (6 layers of 5 cm), the
    // kernel volume-fraction height within 0.01 spacing (measured 0.29996 m; tests/probes.rs)
    let probes = fs::read_to_string(out.join("probes.csv")).unwrap();
    let mut pl = probes.lines();
    assert_eq!(pl.next().unwrap(), "time,column_height_m,floor_pressure_pa");
    let p0: Vec<f64> = pl
        .next()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!((p0[1] - 0.3).abs() < 0.01 * 0.05, "height {}", p0[1]);
    let p2: Vec<f64> = pl
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    // after the first steps the floor point carries hydrostatic pressure: rho0 g d with
    // d = 0.25 m of water above it is 2452 Pa; the collapsing column is not hydrostatic, so
    // only its order of magnitude is checked
    assert!(p2[2] > 500.0 && p2[2] < 6000.0, "pressure {}", p2[2]);

    // preview: 160 x 120, with particle (non-background) pixels
    let (w, h, px) = decode_png(&out.join("preview.png"));
    assert_eq!((w, h), (160, 120));
    let bg = [250u8, 250, 250];
    let drawn = px.chunks(3).filter(|c| *c != bg).count();
    assert!(drawn > 500, "only {drawn} drawn pixels");
    // awake particles are blue
    assert!(px.chunks(3).any(|c| c == [20, 80, 230]));

    // plot draws the statistics again from the folder
    for f in [
        "awake_fraction.png",
        "step_time.png",
        "kinetic_energy.png",
        "density_error.png",
    ] {
        fs::remove_file(out.join(f)).unwrap();
    }
    let o = run(&["plot", out.to_str().unwrap()], tmp.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h, px) = decode_png(&out.join("kinetic_energy.png"));
    assert_eq!((w, h), (800, 480));
    assert!(px.chunks(3).filter(|c| *c != [255, 255, 255]).count() > 1000);
}

#[test]
fn cli_run_ply_for_splashsurf() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write_scene(tmp.path(), "tiny.toml", TINY);
    let out = tmp.path().join("ply");
    let o = run(
        &[
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--format",
            "ply",
            "--until",
            "0.025",
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let files = entries(&out);
    assert!(
        files.contains(&"particles_00001.ply".to_string()),
        "{files:?}"
    );
    assert!(
        !files
            .iter()
            .any(|f| f.ends_with(".vtk") && f.starts_with("particles"))
    );
    let bytes = fs::read(out.join("particles_00000.ply")).unwrap();
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    assert!(header.starts_with("ply\nformat binary_little_endian 1.0\n"));
    assert!(
        header
            .contains("element vertex 150\nproperty float x\nproperty float y\nproperty float z\n")
    );
    // x y z vx vy vz (6 floats), id (uint), density, pressure (floats), state (uchar)
    assert_eq!(bytes.len() - end, 150 * (6 * 4 + 4 + 4 + 4 + 1));
}

#[test]
fn cli_no_arguments_writes_a_new_folder_each_run() {
    // `run` without a scene is the built-in default; `--until` keeps this short (one frame)
    let tmp = tempfile::tempdir().unwrap();
    for n in 1..=2 {
        let o = run(&["run", "--until", "0.005", "--format", "none"], tmp.path());
        assert!(o.status.success(), "{}", stderr(&o));
        let dir = format!("out/dam_break-00{n}");
        assert!(stdout(&o).contains(&dir), "{}", stdout(&o));
        let files = entries(&tmp.path().join(&dir));
        assert!(files.contains(&"stats.csv".to_string()), "{files:?}");
        assert!(files.contains(&"bodies.csv".to_string()), "{files:?}");
    }
    assert_eq!(
        entries(&tmp.path().join("out")),
        ["dam_break-001", "dam_break-002"]
    );
}

#[test]
fn cli_check_prints_the_resolved_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write_scene(tmp.path(), "tiny.toml", TINY);
    let o = run(&["check", scene.to_str().unwrap()], tmp.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let s = stdout(&o);
    for needle in [
        "preset            accurate",
        "spacing 0.05000 m",
        "150 fluid in 1 block(s)",
        "sleep             off",
        "time step",
        "memory            estimate",
        "built             150 fluid particles",
    ] {
        assert!(s.contains(needle), "`{needle}` not in:\n{s}");
    }
    // nothing is written by check
    assert_eq!(entries(tmp.path()), ["tiny.toml"]);
}

#[test]
fn cli_every_shipped_scene_checks() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut n = 0;
    for e in fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let o = run(&["check", p.to_str().unwrap()], &dir);
            assert!(o.status.success(), "{}: {}", p.display(), stderr(&o));
            n += 1;
        }
    }
    assert!(n >= 6, "only {n} scenes");
}

#[test]
fn cli_scene_errors_name_field_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str, &[&str])] = &[
        // unknown key
        (
            "[fluid]\nspacing = 0.05\nviscosty = 0.1\n",
            "unknown",
            &["line 3", "fluid.viscosty", "unknown field"],
        ),
        // wrong type
        (
            "[fluid]\nspacing = \"small\"\n",
            "type",
            &["line 2", "fluid.spacing", "invalid type"],
        ),
        // invalid value, deep in an array of tables
        (
            "[fluid]\nspacing = 0.05\n[[block]]\nmin = [0, 0, 0]\nmax = [0.2, 0.2, 0.2]\n[[body]]\n[[body.collider]]\nshape = \"ball\"\nradius = -1.0\n",
            "value",
            &["line 9", "body[0].collider[0].radius", "must be positive"],
        ),
        // missing field for the shape: points at the collider's table
        (
            "[fluid]\nspacing = 0.05\n[[block]]\nmin = [0, 0, 0]\nmax = [0.2, 0.2, 0.2]\n[[body]]\n[[body.collider]]\nshape = \"cuboid\"\n",
            "missing",
            &["body[0].collider[0].half_extents", "missing"],
        ),
        // impossible: an empty box
        (
            "[fluid]\nspacing = 0.05\n[[block]]\nmin = [0, 0, 0]\nmax = [0.2, -0.2, 0.2]\n",
            "box",
            &["line 5", "block[0].max", "must exceed min"],
        ),
        // a block thinner than the spacing (the library's check, located)
        (
            "[fluid]\nspacing = 0.05\n[[block]]\nmin = [0, 0, 0]\nmax = [0.2, 0.01, 0.2]\n",
            "thin",
            &["line 5", "block[0].max", "at least one spacing"],
        ),
        // a mode's field under another mode
        (
            "[fluid]\nspacing = 0.05\n[[block]]\nmin = [0, 0, 0]\nmax = [0.2, 0.2, 0.2]\n[sleep]\nmode = \"off\"\nwake_speed = 0.1\n",
            "sleep",
            &[
                "line 8",
                "sleep.wake_speed",
                "only used with sleep.mode = \"adaptive\"",
            ],
        ),
        // TOML syntax
        ("[fluid\nspacing = 0.05\n", "syntax", &["line 1"]),
        // a probe of a body that does not exist
        (
            "[fluid]\nspacing = 0.05\n[[block]]\nmin = [0, 0, 0]\nmax = [0.2, 0.2, 0.2]\n[[probe]]\nkind = \"body\"\nbody = \"nope\"\n",
            "probe",
            &["line 8", "probe[0].body", "no body named `nope`"],
        ),
    ];
    for (text, name, needles) in cases {
        let scene = write_scene(tmp.path(), &format!("{name}.toml"), text);
        let out = tmp.path().join(format!("out-{name}"));
        let o = run(
            &[
                "run",
                scene.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            tmp.path(),
        );
        assert_user_error(&o, needles);
        assert!(
            stderr(&o).contains(&format!("{name}.toml")),
            "{}",
            stderr(&o)
        );
        // nothing ran: no output folder
        assert!(!out.exists(), "{name}: {} was created", out.display());
        let o = run(&["check", scene.to_str().unwrap()], tmp.path());
        assert_user_error(&o, needles);
    }
}

#[test]
fn cli_user_errors_exit_2_and_leave_files_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write_scene(tmp.path(), "tiny.toml", TINY);
    let s = scene.to_str().unwrap();

    // missing scene file
    let o = run(&["run", "nope.toml"], tmp.path());
    assert_user_error(&o, &["nope.toml", "cannot read the scene file"]);
    let o = run(&["check", "nope.toml"], tmp.path());
    assert_user_error(&o, &["nope.toml"]);

    // an output folder below a regular file cannot be created
    fs::write(tmp.path().join("a_file"), "keep").unwrap();
    let bad = tmp.path().join("a_file").join("sub");
    let o = run(&["run", s, "--out", bad.to_str().unwrap()], tmp.path());
    assert_user_error(&o, &["--out", "cannot create the directory"]);
    assert_eq!(
        fs::read_to_string(tmp.path().join("a_file")).unwrap(),
        "keep"
    );

    // a folder with an earlier run is never overwritten
    let prev = tmp.path().join("previous");
    fs::create_dir(&prev).unwrap();
    fs::write(prev.join("stats.csv"), "old").unwrap();
    let o = run(&["run", s, "--out", prev.to_str().unwrap()], tmp.path());
    assert_user_error(&o, &["not empty"]);
    assert_eq!(entries(&prev), ["stats.csv"]);
    assert_eq!(fs::read_to_string(prev.join("stats.csv")).unwrap(), "old");

    // impossible parameters on the command line
    let o = run(&["run", s, "--until=-1"], tmp.path());
    assert_user_error(&o, &["--until"]);
    assert!(!tmp.path().join("out").exists());

    // a scene too big for this machine's memory is refused, by check and by run
    let huge = TINY.replace("spacing = 0.05", "spacing = 0.00005");
    let huge = write_scene(tmp.path(), "huge.toml", &huge);
    let o = run(&["check", huge.to_str().unwrap()], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("MiB are available"), "{}", stderr(&o));
    let o = run(&["run", huge.to_str().unwrap()], tmp.path());
    assert_user_error(&o, &["MiB are available", "fluid.spacing"]);
    assert!(!tmp.path().join("out").exists());

    // plot of a folder without statistics
    let o = run(&["plot", tmp.path().to_str().unwrap()], tmp.path());
    assert_user_error(&o, &["no stats.csv"]);
}

#[test]
fn cli_emitter_drain_and_kinematic_motions() {
    // the tiny scene with an emitter, a drain in the block's corner and two kinematic bodies
    // (not coupled, so only their prescribed motion moves them)
    let text = format!(
        "{TINY}\n{}",
        r#"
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

[[body]]
name = "spinner"
type = "kinematic"
coupled = false
position = [0.1, 0.4, 0.4]
[body.motion]
angular_velocity = [0.0, 2.0, 0.0]
[[body.collider]]
shape = "cylinder"
half_height = 0.02
radius = 0.04
"#
    );
    let tmp = tempfile::tempdir().unwrap();
    let scene = write_scene(tmp.path(), "motion.toml", &text);
    let out = tmp.path().join("motion");
    let o = run(
        &[
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--format",
            "none",
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));

    // stats: columns by name
    let stats = fs::read_to_string(out.join("stats.csv")).unwrap();
    let mut lines = stats.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let (em, dr, np) = (col("emitted"), col("drained"), col("particles"));
    // the nozzle's disc at 5 cm spacing and 6 cm radius holds 5 particles; a layer leaves at
    // the start and then whenever the last one has moved a spacing (every 1/30 s at 1.5 m/s):
    // two layers by t = 0.05 s
    let emitted: f64 = rows.iter().map(|r| r[em]).sum();
    assert_eq!(emitted, 10.0);
    // the drain box holds the block's 2 x 2 x 2 corner particles
    assert_eq!(rows[1][dr], 8.0);
    let drained: f64 = rows.iter().map(|r| r[dr]).sum();
    assert_eq!(rows[0][np], 150.0);
    assert_eq!(rows[2][np], 150.0 + emitted - drained);

    // kinematic bodies follow their motions exactly
    let bodies = fs::read_to_string(out.join("bodies.csv")).unwrap();
    let get = |name: &str, t: f64| -> Vec<f64> {
        bodies
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .find(|c| c[1] == name && (c[0].parse::<f64>().unwrap() - t).abs() < 1e-6)
            .unwrap_or_else(|| panic!("{name} at {t}"))
            .iter()
            .enumerate()
            .map(|(i, v)| {
                if i == 1 || i == 15 {
                    0.0
                } else {
                    v.parse().unwrap()
                }
            })
            .collect()
    };
    for t in [0.025, 0.05] {
        // x = 0.4 + 0.05 sin(2 pi 5 t)
        let x = 0.4 + 0.05 * (2.0 * std::f64::consts::PI * 5.0 * t).sin();
        let p = get("paddle", t);
        assert!(
            (p[2] - x).abs() < 1e-5,
            "paddle x {} at {t}, expected {x}",
            p[2]
        );
        // rotation by 2 t about y: quaternion (0, sin t, 0, cos t)
        let s = get("spinner", t);
        assert!((s[6] - t.sin()).abs() < 1e-4, "spinner qy {} at {t}", s[6]);
        assert!((s[8] - t.cos()).abs() < 1e-4, "spinner qw {} at {t}", s[8]);
        assert!((s[2] - 0.1).abs() < 1e-6 && (s[3] - 0.4).abs() < 1e-6);
    }
}

#[test]
fn cli_resume_is_bit_identical() {
    // the tiny scene, 4 frames, without its body and with it (a body floating in the tank, so
    // the checkpoint carries the Rapier world and the coupling's registry)
    let fluid_only = TINY
        .split("[[body]]")
        .next()
        .unwrap()
        .replace("duration = 0.05", "duration = 0.1")
        .to_string()
        + "\n[output]\nfps = 40\n";
    let with_body = TINY.replace("duration = 0.05", "duration = 0.1");
    for (name, text, bodies) in [
        ("cp.toml", fluid_only, false),
        ("cpb.toml", with_body, true),
    ] {
        let tmp = tempfile::tempdir().unwrap();
        let scene = write_scene(tmp.path(), name, &text);
        // `a` runs through, taking a checkpoint at t = 0.05 s (frame 2); `b` is the same run,
        // interrupted after that checkpoint, then resumed. (Taking a checkpoint makes the next
        // step rebuild the neighbour lists, as a restored world's first step does, so the
        // reference is the run that took the checkpoint; a run without checkpoints differs in
        // the last bits.)
        let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
        for d in [&a, &b] {
            let o = run(
                &[
                    "run",
                    scene.to_str().unwrap(),
                    "--out",
                    d.to_str().unwrap(),
                    "--checkpoint-every",
                    "0.05",
                ],
                tmp.path(),
            );
            assert!(o.status.success(), "{}", stderr(&o));
        }
        assert!(b.join("checkpoint.json").is_file());
        // interrupted after the checkpoint (frame 2): the later frames are lost
        for k in [3, 4] {
            fs::remove_file(b.join(format!("particles_{k:05}.vtk"))).unwrap();
        }
        let before = fs::read_to_string(b.join("bodies.csv")).ok();
        let o = run(&["resume", b.to_str().unwrap()], tmp.path());
        assert!(o.status.success(), "{}", stderr(&o));
        for k in 0..=4 {
            let name = format!("particles_{k:05}.vtk");
            assert!(
                fs::read(a.join(&name)).unwrap() == fs::read(b.join(&name)).unwrap(),
                "{name} differs ({})",
                if bodies { "with a body" } else { "fluid only" }
            );
        }
        let stats = fs::read_to_string(b.join("stats.csv")).unwrap();
        assert_eq!(stats.lines().count(), 6, "{stats}");
        let series = fs::read_to_string(b.join("particles.vtk.series")).unwrap();
        assert!(series.contains("particles_00004.vtk"));
        assert_eq!(series.matches("\"name\"").count(), 5);
        if bodies {
            // the body's trajectory after the resume is the uninterrupted one's, bit for bit
            let ra = fs::read_to_string(a.join("bodies.csv")).unwrap();
            let rb = fs::read_to_string(b.join("bodies.csv")).unwrap();
            assert_eq!(ra, rb, "bodies.csv differs after the resume");
            assert_eq!(ra.lines().count(), 6, "{ra}");
            assert!(before.is_some());
        }
    }
}

/// The harbour's scenes at a tiny particle count (about 2,300 particles, 20 boxes): the
/// settled world's benchmark prints the benchmark JSON with the bodies, and the harbour writes
/// its three runs (sleeping, off, off with jitter) and prints their comparison.
#[test]
fn cli_bench_harbor_scenes() {
    let tmp = tempfile::tempdir().unwrap();
    let args = ["bench", "--scene", "settled-bodies", "--particles", "3000"];
    let o = run(
        &[&args[..], &["--steps", "5", "--threads", "1", "--json"]].concat(),
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let r: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!(r["scene"], "settled-bodies", "{out}");
    assert_eq!(r["bodies"], 20, "{out}");
    assert_eq!(r["steps"], 5, "{out}");
    for k in [
        "step_time_s",
        "cpu_step_time_s",
        "settle_s",
        "processed_mean",
    ] {
        assert!(r[k].as_f64().is_some_and(|v| v >= 0.0), "{k}: {out}");
    }
    assert!(r["sleeping_bodies"].as_u64().is_some(), "{out}");

    let file = tmp.path().join("harbor.json");
    let harbor = [
        "bench",
        "--scene",
        "harbor",
        "--particles",
        "3000",
        "--threads",
        "1",
    ];
    let o = run(
        &[
            &harbor[..],
            &["--until", "0.2", "--out", file.to_str().unwrap()],
        ]
        .concat(),
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let s: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!(s["scene"], "harbor", "{out}");
    assert!(s["cpu_ratio"].as_f64().is_some_and(|v| v > 0.0), "{out}");
    assert!(s["error"]["height_rms"].as_f64().is_some(), "{out}");
    assert!(s["spread"]["box_max"].as_f64().is_some(), "{out}");
    let full: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&file).unwrap()).unwrap();
    let event = full["sleeping"]["simulated_s"].as_f64().unwrap();
    assert!(event > 0.0 && event <= 0.2 + 1e-6, "{event}");
    for run in ["sleeping", "off", "off_jitter"] {
        assert_eq!(full[run]["boxes"].as_array().unwrap().len(), 20, "{run}");
        assert_eq!(
            full[run]["height_map"].as_array().unwrap().len(),
            2500,
            "{run}"
        );
        assert!(
            !full[run]["samples"].as_array().unwrap().is_empty(),
            "{run}"
        );
        // the sleeping-off runs cover the sleeping run's time, and nothing sleeps in them
        assert!(
            (full[run]["simulated_s"].as_f64().unwrap() - event).abs() < 1e-6,
            "{run}"
        );
    }
    let last = full["off"]["samples"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()
        .clone();
    assert_eq!(last["woken_fraction"], 1.0, "{last}");
    assert_eq!(last["awake_bodies"], 21, "{last}");

    // --sleeping-only: the sleeping run alone (adaptive, with a threshold given), no
    // reference runs and no comparison
    let o = run(
        &[
            &harbor[..],
            &[
                "--until",
                "0.1",
                "--sleep",
                "adaptive",
                "--pressure-change",
                "30",
                "--sleeping-only",
            ],
        ]
        .concat(),
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let s: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert!(
        s["cpu_sleeping_s"].as_f64().is_some_and(|v| v > 0.0),
        "{out}"
    );
    assert!(s["cpu_ratio"].is_null() && s["error"].is_null(), "{out}");
    assert!(stderr(&o).contains("pressure_change 30"), "{}", stderr(&o));

    // adaptive thresholds with another mode, and --sleeping-only for another scene, are
    // refused naming the argument
    let o = run(
        &["bench", "--sleep", "paper", "--pressure-change", "3"],
        tmp.path(),
    );
    assert_user_error(&o, &["--pressure-change", "adaptive"]);
    let o = run(
        &["bench", "--scene", "settled-pool", "--sleeping-only"],
        tmp.path(),
    );
    assert_user_error(&o, &["--sleeping-only", "harbor"]);
}

/// The partly active pool at a tiny size (2,940 particles, a quarter stirred): the benchmark
/// JSON with the stirred compartment's share and the measured active share; a bad `--active`,
/// or `--active` for another scene, is refused naming it, and nothing is printed or written.
#[test]
fn cli_bench_partly_active() {
    let tmp = tempfile::tempdir().unwrap();
    let args = ["bench", "--scene", "partly-active", "--particles", "3000"];
    let o = run(
        &[
            &args[..],
            &[
                "--active",
                "0.25",
                "--steps",
                "5",
                "--warmup",
                "0.05",
                "--sleep",
                "adaptive",
                "--threads",
                "1",
                "--json",
            ],
        ]
        .concat(),
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let r: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!(r["scene"], "partly-active", "{out}");
    assert_eq!(r["steps"], 5, "{out}");
    assert_eq!(r["threads"], 1, "{out}");
    assert_eq!(r["active_requested"], 0.25, "{out}");
    let f = |k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k}: {out}"));
    let share = f("compartment_share");
    assert!((share - 0.25).abs() <= 0.05, "{out}");
    let n = f("particles");
    assert!((f("stirred_particles") - share * n).abs() < 0.5, "{out}");
    // the stirred compartment is awake throughout, the rest asleep (settled: no contact)
    let a = f("processed_share");
    assert!(a >= share - 1e-9 && a <= 1.0, "{out}");
    assert!(
        (f("awake_share") + f("intermediate_share") - a).abs() < 1e-9,
        "{out}"
    );
    assert!((f("processed_mean") / n - a).abs() < 1e-9, "{out}");
    assert!(f("step_time_s") > 0.0, "{out}");
    assert!(
        r["stage_times_per_step_s"]["forces"].as_f64().unwrap() > 0.0,
        "{out}"
    );
    assert!(f("settle_s") > 0.3, "{out}");
    // the floor layer of the settled pool: about the hydrostatic head of 14 spacings or more
    let floor = r["settled_pressure"]["layers"][0]["interior_mean"].as_f64();
    assert!(floor.is_some_and(|p| p > 10.0), "{out}");

    for bad in ["1.5", "-1", "nan", "0", "1"] {
        let o = run(
            &[&args[..], &["--active", bad, "--json"]].concat(),
            tmp.path(),
        );
        assert_user_error(&o, &["--active", "between 0 and 1"]);
        assert!(stdout(&o).is_empty(), "{bad}: {}", stdout(&o));
    }
    let o = run(
        &[
            "bench",
            "--scene",
            "settled-pool",
            "--active",
            "0.5",
            "--particles",
            "100",
        ],
        tmp.path(),
    );
    assert_user_error(&o, &["--active", "partly-active"]);
    assert!(stdout(&o).is_empty());
    assert!(entries(tmp.path()).is_empty(), "{:?}", entries(tmp.path()));
}
