//! `sleepy-sph study --smoke`: the trade-off study at a reduced size (seconds), as CI runs it.
//! The full study's figures are in docs/tradeoffs.md; this checks that every case runs, that
//! the tables and plots are written, and that bad options are refused before anything runs.

use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_sleepy-sph");

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Rows of the markdown table that follows `heading` (up to the next heading).
fn table_rows(md: &str, heading: &str) -> Vec<Vec<String>> {
    let start = md
        .find(heading)
        .unwrap_or_else(|| panic!("no section {heading}"));
    let rest = &md[start + heading.len()..];
    let end = rest.find("\n## ").unwrap_or(rest.len());
    rest[..end]
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| ---"))
        .skip(1)
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect()
}

#[test]
fn study_smoke_writes_every_case_and_the_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    // a study run before, with notes written by hand below the marker
    std::fs::create_dir_all(&out).unwrap();
    let notes = "<!-- notes: the text below is kept when the study is run again -->\n\
                 ## What we make of it\n\nhand-written\n";
    std::fs::write(
        out.join("tradeoffs.md"),
        format!("# stale table\n\n{notes}"),
    )
    .unwrap();
    let o = Command::new(BIN)
        .args(["study", "--smoke", "--jobs", "2", "--out"])
        .arg(&out)
        .current_dir(repo())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "study failed: {err}");
    let md = std::fs::read_to_string(out.join("tradeoffs.md")).unwrap();
    assert!(md.contains("**Smoke size**"), "the smoke run says so");
    assert!(!md.contains("stale table"), "the tables are rewritten");
    assert!(md.ends_with(notes), "the notes are kept");

    // the default scene: the reference, 3 CFL, 2 speed of sound, 3 coupling, 2 sleeping,
    // 1 boundary model, 2 negative pressure, 3 presets
    let rows = table_rows(&md, "## The default scene");
    assert_eq!(rows.len(), 17, "default-scene rows: {rows:?}");
    for r in &rows {
        assert!(!r[2].starts_with("failed"), "{r:?}");
        let speedup: f64 = r[3].parse().unwrap();
        let height: f64 = r[4].parse().unwrap();
        assert!(speedup > 0.0 && height >= 0.0, "{r:?}");
    }
    // the reference against itself
    assert_eq!(rows[0][1], "reference");
    assert_eq!(rows[0][4], "0.00");
    assert_eq!(rows[0][5], "0.0");
    assert!(
        rows.iter().filter(|r| r[9] == "yes").count() >= 1,
        "a Pareto front"
    );

    let rows = table_rows(&md, "## Martin & Moyce");
    assert_eq!(rows.len(), 7, "Martin & Moyce rows: {rows:?}");
    // the smoke run reaches the first row of each table: the errors are numbers
    for r in &rows {
        let z: f64 = r[4].parse().unwrap();
        let h: f64 = r[5].parse().unwrap();
        assert!(z.is_finite() && h.is_finite(), "{r:?}");
    }
    let rows = table_rows(&md, "## Negative pressure on the tensile dam break");
    assert_eq!(rows.len(), 3, "tensile rows: {rows:?}");
    for r in &rows {
        assert_eq!(r[3].split(" / ").count(), 3, "three checkpoints: {r:?}");
    }
    // the sleep curves read from docs/bench: twelve settings in two batches
    let rows = table_rows(&md, "## Sleep thresholds on the 50k corner dam break");
    assert_eq!(rows.len(), 12, "sleep-curve rows: {rows:?}");

    for png in [
        "tradeoffs_dam_break.png",
        "tradeoffs_martin_moyce.png",
        "tradeoffs_sleep_50k.png",
    ] {
        let bytes = std::fs::read(out.join(png)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{png}");
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let reader = decoder.read_info().unwrap();
        assert_eq!(reader.info().width, 900, "{png}");
    }
}

#[test]
fn study_bad_options_are_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let o = Command::new(BIN)
        .args(["study", "--smoke", "--jobs", "0", "--out"])
        .arg(&out)
        .current_dir(repo())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--jobs"));
    assert!(!out.exists());

    let o = Command::new(BIN)
        .args(["study", "--smoke", "--sleep-curves"])
        .arg(dir.path().join("missing"))
        .arg("--out")
        .arg(&out)
        .current_dir(repo())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--sleep-curves"), "{err}");
    assert!(!out.exists(), "nothing written on a bad option");
}
