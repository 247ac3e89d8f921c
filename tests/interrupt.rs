//! Ctrl-C during `sleepy-sph run` (issue 16, "Interrupted runs"; docs/stability.md): the frame
//! being written is finished, a checkpoint is written (checkpoints on), and the run exits with
//! code 130 and a message saying how to resume; `sleepy-sph resume` then runs it to the end.

#![cfg(unix)]

use std::fs;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_sleepy-sph");

/// 10 x 15 x 10 = 1500 particles at 2 cm, 0.6 s at 30 fps: 18 frames of some tens of
/// substeps, long enough for the interrupt to land mid-run.
const SCENE: &str = r#"
name = "interrupt"
duration = 0.6
preset = "accurate"

[fluid]
spacing = 0.02

[[tank]]
min = [0.0, 0.0, 0.0]
max = [0.5, 0.4, 0.2]

[[block]]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.3, 0.2]

[output]
fps = 30
format = "vtk"
"#;

const FRAMES: usize = 18;

/// Rows of `stats.csv` (the header excluded).
fn stats_rows(dir: &Path) -> usize {
    fs::read_to_string(dir.join("stats.csv"))
        .expect("stats.csv")
        .lines()
        .count()
        - 1
}

/// A column of `stats.csv`, one value per frame.
fn stats_column(dir: &Path, name: &str) -> Vec<f64> {
    let text = fs::read_to_string(dir.join("stats.csv")).expect("stats.csv");
    let mut lines = text.lines();
    let col = lines
        .next()
        .expect("header")
        .split(',')
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    lines
        .map(|l| {
            l.split(',')
                .nth(col)
                .expect("value")
                .parse()
                .expect("number")
        })
        .collect()
}

/// The particle count of a legacy VTK frame, read with vtkio (the file parses whole).
fn vtk_points(path: &Path) -> usize {
    use vtkio::model::{DataSet, Piece, Vtk};
    let bytes = fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let vtk =
        Vtk::parse_legacy_be(&bytes[..]).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let DataSet::PolyData { pieces, .. } = vtk.data else {
        panic!("{}: not POLYDATA", path.display())
    };
    let Some(Piece::Inline(piece)) = pieces.into_iter().next() else {
        panic!("{}: no inline piece", path.display())
    };
    let points: Vec<f32> = piece.points.cast_into().expect("f32 points");
    assert!(
        points.iter().all(|x| x.is_finite()),
        "{}: non-finite point",
        path.display()
    );
    points.len() / 3
}

#[test]
fn extreme_interrupted_run() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scene = tmp.path().join("interrupt.toml");
    fs::write(&scene, SCENE).expect("write scene");
    let out = tmp.path().join("run");
    // checkpoints on, but none on the schedule before the end: the one found is the interrupt's
    let child = Command::new(BIN)
        .args(["--threads", "1", "run"])
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .args(["--checkpoint-every", "100", "--quiet"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn sleepy-sph run");
    let pid = child.id() as libc::pid_t;

    // wait until frame 1 is written, then Ctrl-C
    let first = out.join("particles_00001.vtk");
    let start = Instant::now();
    while !first.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "frame 1 never appeared"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    // SAFETY: kill(2) on the child's pid, which has not been waited for, so it is not reused
    let sent = unsafe { libc::kill(pid, libc::SIGINT) };
    assert_eq!(sent, 0, "kill(SIGINT) failed");
    let t_signal = Instant::now();
    let output = child.wait_with_output().expect("wait for sleepy-sph run");
    let stderr = String::from_utf8_lossy(&output.stderr);
    println!(
        "stopped {:.3} s after the signal, exit {:?}; stderr:\n{stderr}",
        t_signal.elapsed().as_secs_f64(),
        output.status.code()
    );

    assert_eq!(
        output.status.code(),
        Some(130),
        "an interrupted run exits with 130; stderr:\n{stderr}"
    );
    // "interrupted at frame K of 30 ..." and how to resume
    let k: usize = stderr
        .split("interrupted at frame ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no frame in the message:\n{stderr}"));
    assert!(
        (1..FRAMES).contains(&k),
        "the run should stop mid-way, stopped at frame {k} of {FRAMES}"
    );
    assert!(
        stderr.contains(&format!("of {FRAMES}")),
        "the message gives the run's frames:\n{stderr}"
    );
    let resume_line = format!("sleepy-sph resume {}", out.display());
    assert!(
        stderr.contains(&resume_line),
        "the message says how to resume (`{resume_line}`):\n{stderr}"
    );

    // the last frame is complete and nothing after it was begun
    let last = out.join(format!("particles_{k:05}.vtk"));
    assert_eq!(
        vtk_points(&last) as f64,
        stats_column(&out, "particles")[k],
        "{} is complete",
        last.display()
    );
    assert!(
        !out.join(format!("particles_{:05}.vtk", k + 1)).exists(),
        "no frame after the one the message names"
    );
    assert_eq!(stats_rows(&out), k + 1, "stats.csv has frames 0 to {k}");
    let leftovers: Vec<_> = fs::read_dir(&out)
        .expect("run folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");

    // the checkpoint holds that frame
    let cp: serde_json::Value = serde_json::from_str(
        &fs::read_to_string(out.join("checkpoint.json")).expect("checkpoint.json exists"),
    )
    .expect("checkpoint.json parses");
    assert_eq!(
        cp["frame"].as_u64(),
        Some(k as u64),
        "the checkpoint's frame"
    );

    // resume runs to the end
    let resumed = Command::new(BIN)
        .args(["--threads", "1", "resume"])
        .arg(&out)
        .arg("--quiet")
        .output()
        .expect("run sleepy-sph resume");
    assert!(
        resumed.status.success(),
        "resume failed: {}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    assert_eq!(stats_rows(&out), FRAMES + 1, "stats.csv has every frame");
    let end = out.join(format!("particles_{FRAMES:05}.vtk"));
    assert_eq!(
        vtk_points(&end) as f64,
        stats_column(&out, "particles")[FRAMES],
        "the last frame is written whole"
    );
    let times = stats_column(&out, "time");
    assert!(
        times.windows(2).all(|w| w[1] > w[0]) && (times[FRAMES] - 0.6).abs() < 1e-6, // frames are stepped in f32 lengths
        "frame times run from 0 to the scene's 0.6 s: {times:?}"
    );
}

/// Without checkpoints, the message says the run cannot be resumed and how to make it so.
#[test]
fn extreme_interrupted_run_without_checkpoints() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scene = tmp.path().join("interrupt.toml");
    fs::write(&scene, SCENE).expect("write scene");
    let out = tmp.path().join("run");
    let child = Command::new(BIN)
        .args(["--threads", "1", "run"])
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .args(["--until", "0.4", "--quiet"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn sleepy-sph run");
    let first = out.join("particles_00001.vtk");
    let start = Instant::now();
    while !first.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "frame 1 never appeared"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    // SAFETY: as above
    assert_eq!(
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) },
        0
    );
    let output = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "stderr:\n{stderr}");
    assert!(
        stderr.contains("no checkpoint") && stderr.contains("--checkpoint-every"),
        "the message says there is no checkpoint and how to get one:\n{stderr}"
    );
    assert!(!out.join("checkpoint.json").exists());
}
