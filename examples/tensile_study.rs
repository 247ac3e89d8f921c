//! Tensile instability study (paper §4.2, Fig. 3): clumping, cohesion and the Martin & Moyce
//! front for each negative-pressure handling, and a sweep of the repulsive force's `k` for both
//! reference distances. Results and their reading: `docs/tensile.md`.
//!
//! ```text
//! cargo run --release --example tensile_study            # the table of docs/tensile.md
//! cargo run --release --example tensile_study -- rest 0.01 0.1   # only these Repulsive runs
//! cargo run --release --example tensile_study -- --jitter 0.1 clamp
//! ```
//!
//! The set-ups and measures are those of `tests/tensile.rs` (shared code in
//! `tests/common/tensile.rs`, included here by path; public API only).

#[path = "../tests/common/mod.rs"]
mod common;

use common::tensile::{self, Clumping};
use sleepy_sph::{NegativePressure, RepulsionReference};

fn name(np: NegativePressure) -> String {
    match np {
        NegativePressure::None => "None".into(),
        NegativePressure::Clamp => "Clamp".into(),
        NegativePressure::Repulsive { k, reference } => {
            let r = match reference {
                RepulsionReference::MeanNeighborDistance => "mean",
                RepulsionReference::RestSpacing => "rest",
            };
            format!("Rep {r} k={k}")
        }
    }
}

fn clump_cols(c: &Clumping) -> String {
    format!(
        "{:>6} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>8}",
        c.close_pairs,
        c.min_pair,
        c.nn_p[0],
        c.nn_p[1],
        c.nn_p[2],
        c.nn_p[3],
        c.nn_std_bulk,
        c.isolated
    )
}

const CLUMP_HEAD: &str = " close    min     p1     p5    p50    p95 stdbulk isolated";

/// Runs `f`, turning a panic (a blow-up: substep cap or non-finite state) into `None`.
fn guarded<T>(f: impl FnOnce() -> T) -> Option<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).ok()
}

fn usage() -> ! {
    eprintln!(
        "usage: tensile_study [--jitter J] [none | clamp | rest K... | mean K...]\n\
         \x20      tensile_study --seeds FIRST LAST [none | clamp | rest K... | mean K...]\n\
         without a mode: None, Clamp, the default Repulsive and sweeps of k for both references;\n\
         with --seeds: close pairs of the dam break at 0.6, 0.8 and 1 s for each seed"
    );
    std::process::exit(2)
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut jitter = tensile::JITTER;
    if args.first().map(String::as_str) == Some("--jitter") {
        if args.len() < 2 {
            usage();
        }
        jitter = args[1].parse().unwrap_or_else(|_| usage());
        args.drain(..2);
    }
    let mut seeds = None;
    if args.first().map(String::as_str) == Some("--seeds") {
        if args.len() < 3 {
            usage();
        }
        let first: u64 = args[1].parse().unwrap_or_else(|_| usage());
        let last: u64 = args[2].parse().unwrap_or_else(|_| usage());
        seeds = Some(first..=last);
        args.drain(..3);
    }
    let rest = |k| NegativePressure::Repulsive {
        k,
        reference: RepulsionReference::RestSpacing,
    };
    let mean = |k| NegativePressure::Repulsive {
        k,
        reference: RepulsionReference::MeanNeighborDistance,
    };
    let mut modes = Vec::new();
    match args.first().map(String::as_str) {
        None => {
            modes.push(NegativePressure::None);
            modes.push(NegativePressure::Clamp);
            modes.extend([1e-4, 3e-4, 1e-3, 3e-3, 1e-2].map(rest));
            modes.extend([3e-7, 1e-6, 3e-6, 1e-5].map(mean));
        }
        Some("none") => modes.push(NegativePressure::None),
        Some("clamp") => modes.push(NegativePressure::Clamp),
        Some(r @ ("rest" | "mean")) => {
            for a in &args[1..] {
                let k: f32 = a.parse().unwrap_or_else(|_| usage());
                modes.push(if r == "rest" { rest(k) } else { mean(k) });
            }
        }
        Some(_) => usage(),
    }
    if let Some(seeds) = seeds {
        seed_sweep(&modes, jitter, seeds);
        return;
    }
    println!(
        "dam break: {:?} particles in a {:?}-spacing open tank, spacing {} m, 1 s; blob: radius {} \
         spacings, zero gravity, c_s {} m/s, 1 s; jitter ±{jitter} spacing; Martin & Moyce as \
         tests/martin_moyce.rs (no jitter)",
        tensile::COLUMN,
        tensile::TANK,
        tensile::SPACING,
        tensile::BLOB_RADIUS,
        tensile::BLOB_SOUND
    );
    println!(
        "distances in spacings; p1..p95: percentiles of the nearest-neighbour distance; close: \
         pairs < 0.5; stdbulk: std dev of the nearest-neighbour distance where it is < 2; \
         isolated: no fluid neighbour within 2"
    );
    let mut runs = Vec::new();
    for &np in &modes {
        let d = guarded(|| tensile::dam_break(np, jitter));
        let b = guarded(|| tensile::blob(np, jitter));
        let m = guarded(|| tensile::martin_moyce(np));
        eprintln!(
            "{:<22} dam {:.1} s, blob {:.1} s, M&M {:.1} s",
            name(np),
            d.as_ref().map_or(f64::NAN, |d| d.wall),
            b.as_ref().map_or(f64::NAN, |b| b.wall),
            m.as_ref().map_or(f64::NAN, |m| m.wall)
        );
        runs.push((np, d, b, m));
    }
    let blown = "blew up (substep cap or non-finite state)";
    println!("\n(a) dam break at 1 s");
    println!("{:<22} {CLUMP_HEAD} {:>8}", "mode", "substeps");
    for (np, d, _, _) in &runs {
        match d {
            Some(d) => println!(
                "{:<22} {} {:>8}",
                name(*np),
                clump_cols(&d.at_1s),
                d.substeps
            ),
            None => println!("{:<22} {blown}", name(*np)),
        }
    }
    println!(
        "\n(b) free blob, zero gravity: radius of gyration in spacings at 0 .. 1 s; state at 1 s"
    );
    println!(
        "{:<22} {:>6} {:>6} {:>6} {:>6} {:>6} {CLUMP_HEAD}",
        "mode", "Rg 0", "0.25", "0.5", "0.75", "1 s"
    );
    for (np, _, b, _) in &runs {
        match b {
            Some(b) => println!(
                "{:<22} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {}",
                name(*np),
                b.rg[0],
                b.rg[1],
                b.rg[2],
                b.rg[3],
                b.rg[4],
                clump_cols(&b.at_1s)
            ),
            None => println!("{:<22} {blown}", name(*np)),
        }
    }
    println!(
        "\n(c) Martin & Moyce surge front: RMS(Z_sim - Z_exp) over T <= 3 (tolerance {})",
        tensile::MM_TOLERANCE
    );
    println!("{:<22} {:>6} {:>8}", "mode", "RMS", "Z(T=3)");
    for (np, _, _, m) in &runs {
        match m {
            Some(m) => {
                let last = m.fronts.last().map_or(f32::NAN, |r| r.2);
                println!("{:<22} {:>6.3} {:>8.2}", name(*np), m.front_rms(), last);
            }
            None => println!("{:<22} {blown}", name(*np)),
        }
    }
    if args.is_empty() {
        // (d) the same for other jitters of the start
        println!("\n(d) other jitters: dam break and blob at 1 s");
        println!(
            "{:<22} {:>6} {CLUMP_HEAD} | blob Rg 1 s, isolated",
            "mode", "jitter"
        );
        for np in [
            NegativePressure::None,
            NegativePressure::Clamp,
            NegativePressure::REPULSIVE,
        ] {
            for j in [0.0, 0.03, 0.1] {
                let d = guarded(|| tensile::dam_break(np, j));
                let b = guarded(|| tensile::blob(np, j));
                let dc = d.map_or(blown.to_string(), |d| clump_cols(&d.at_1s));
                let bc = b.map_or(blown.to_string(), |b| {
                    format!("{:.2}, {}", b.rg[4], b.isolated)
                });
                println!("{:<22} {j:>6} {dc} | {bc}", name(np));
            }
        }
    }
    if let Some((_, Some(d), _, _)) = runs.first() {
        println!("\n{} dam-break particles", d.at_1s.n);
    }
    if let Some((_, _, Some(b), _)) = runs.first() {
        println!("{} blob particles", b.n);
    }
}

/// Close pairs (< 0.5 spacing) of the dam break at the checkpoints of `tests/tensile.rs`, per
/// seed, and their mean and standard deviation over seeds and checkpoints.
fn seed_sweep(modes: &[NegativePressure], jitter: f32, seeds: std::ops::RangeInclusive<u64>) {
    let checkpoints = tensile::CHECKPOINTS;
    println!("dam break, jitter ±{jitter}, close pairs at t = {checkpoints:?} s per seed");
    for &np in modes {
        let mut all = Vec::new();
        let mut cells = Vec::new();
        for seed in seeds.clone() {
            match guarded(|| tensile::dam_break_at(np, jitter, seed, &checkpoints)) {
                Some((c, _)) => {
                    let pairs: Vec<usize> = c.iter().map(|c| c.close_pairs).collect();
                    all.extend(pairs.iter().map(|&p| p as f64));
                    cells.push(format!("{seed}: {pairs:?}"));
                }
                None => cells.push(format!("{seed}: blew up")),
            }
        }
        let n = all.len().max(1) as f64;
        let mean = all.iter().sum::<f64>() / n;
        let std = (all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        println!(
            "{:<22} mean {mean:.2} std {std:.2} max {:.0}  {}",
            name(np),
            all.iter().copied().fold(0.0, f64::max),
            cells.join("  ")
        );
    }
}
