//! Corner dam break with chosen sleeping thresholds (the calibration runs of
//! `docs/sleeping.md`): writes the same JSON as `sleepy-sph bench --scene corner-dam-break --out`,
//! so `sleepy-sph compare` reads it.
//!
//! ```sh
//! cargo run --release --example corner_thresholds -- 20000 6 adaptive out.json w=1.0 s=0.6
//! ```
//!
//! Arguments: particles, simulated seconds, mode (`off`, `paper`, `adaptive`), output file, then
//! `key=value` overrides of the defaults: paper `E`, `P`, `D`, `FE` (flood energy); adaptive `w`
//! (wake speed), `s` (sleep speed), `T` (time until sleep), `dp` (pressure change), `dd` (surface
//! change), `F` (flood speed), `dl` (density loss), `a` (sleep acceleration, in g; 1e30 turns
//! the test off); `jitter` (spacings). Runs on `RAYON_NUM_THREADS` threads.
//!
//! The run is the command line's own (`src/cli/corner.rs`, compiled in here): the shipped
//! corner dam break (`scenes/corner_dam_break_50k.toml`) with the particle count, the sleeping
//! mode and the jitter as overrides.

// the corner dam break run of `sleepy-sph bench`; `compare` and the scene helper are the
// command line's only
#[allow(dead_code)]
#[path = "../src/cli/corner.rs"]
mod corner;

use sleepy_sph::{AdaptiveSleep, PaperSleep, SleepMode, SolverParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 5 {
        return Err("usage: corner_thresholds PARTICLES UNTIL MODE OUT [key=value ...]".into());
    }
    let n: usize = a[1]
        .parse()
        .map_err(|e| format!("PARTICLES {:?}: {e}", a[1]))?;
    let until: f64 = a[2].parse().map_err(|e| format!("UNTIL {:?}: {e}", a[2]))?;
    let mut paper = PaperSleep::default();
    let mut ad = AdaptiveSleep::default();
    let mut jitter = 0.0f32;
    for kv in &a[5..] {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| format!("{kv:?}: expected key=value"))?;
        let v: f32 = v.parse().map_err(|e| format!("{k}: {e}"))?;
        match k {
            "E" => paper.energy = v,
            "P" => paper.pressure = v,
            "D" => paper.surface_distance = v,
            "FE" => paper.flood_energy = v,
            "w" => ad.wake_speed = v,
            "s" => ad.sleep_speed = v,
            "T" => ad.time_until_sleep = v,
            "dp" => ad.pressure_change = v,
            "dd" => ad.surface_change = v,
            "F" => ad.flood_speed = v,
            "dl" => ad.density_loss = v,
            "a" => ad.sleep_acceleration = v,
            "jitter" => jitter = v,
            _ => return Err(format!("unknown threshold {k:?}").into()),
        }
    }
    let mode = match a[3].as_str() {
        "paper" => SleepMode::Paper(paper),
        "adaptive" => SleepMode::Adaptive(ad),
        "off" => SleepMode::Off,
        m => return Err(format!("MODE {m:?}: expected off, paper or adaptive").into()),
    };
    mode.validate()?;
    eprintln!("{mode:?}");
    let extras = corner::CornerExtras::default();
    let r = corner::run_corner_with(
        n,
        mode,
        SolverParams::default(),
        jitter,
        until,
        true,
        &extras,
    )?;
    std::fs::write(&a[4], serde_json::to_string(&r)?).map_err(|e| format!("{}: {e}", a[4]))?;
    println!("{mode:?} wall {:.1} s", r.wall_s);
    Ok(())
}
