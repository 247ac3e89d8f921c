//! Tensile instability (paper §4.2, Fig. 3): negative pressure makes free-surface particles
//! clump; the repulsive force (eq 7) must stop that without spoiling the flow.
//!
//! Set-ups and measures: `tests/common/tensile.rs`; the full study with `Clamp`, the cohesion of
//! a free blob and the calibration of `k`: `examples/tensile_study.rs`, docs/tensile.md.

mod common;

use common::tensile::{self, CHECKPOINTS, JITTER, MM_TOLERANCE};
use sleepy_sph::NegativePressure;

/// Seeds of the jittered start this test asserts on. `k` of `NegativePressure::REPULSIVE` was
/// checked on other seeds (101-105, docs/tensile.md), never on these.
const SEEDS: std::ops::RangeInclusive<u64> = 1..=5;

/// Upper bound of the mean close-pair count per checkpoint with `REPULSIVE`. On the calibration
/// seeds 101-105 (15 counts: 5 seeds x 3 checkpoints) it measured mean 0.33, standard deviation
/// 0.49, at most 1; the mean of 15 counts then has a standard error of 0.13, and 1.0 is that
/// mean plus five standard errors. `None` measured 85.9 (standard deviation 21.1) there.
const REPULSIVE_MEAN_BOUND: f64 = 1.0;
/// Lower bound of the mean close-pair count with `None`: the set-up must show the instability
/// (calibration seeds: 85.9, standard deviation 21.1, at least 51; a tenth of that is still far
/// from zero and from `REPULSIVE`).
const NONE_MEAN_BOUND: f64 = 10.0;

/// Close pairs (< 0.5 spacing) at each checkpoint for each seed, run two seeds at a time.
fn close_pairs(np: NegativePressure) -> Vec<(u64, Vec<usize>)> {
    let seeds: Vec<u64> = SEEDS.collect();
    let mut out = Vec::new();
    for pair in seeds.chunks(2) {
        std::thread::scope(|s| {
            let handles: Vec<_> = pair
                .iter()
                .map(|&seed| {
                    s.spawn(move || {
                        let (c, _) = tensile::dam_break_at(np, JITTER, seed, &CHECKPOINTS);
                        (seed, c.iter().map(|c| c.close_pairs).collect::<Vec<_>>())
                    })
                })
                .collect();
            out.extend(handles.into_iter().map(|h| h.join().expect("dam break")));
        });
    }
    out
}

fn mean(rows: &[(u64, Vec<usize>)]) -> f64 {
    let all: Vec<usize> = rows.iter().flat_map(|r| r.1.iter().copied()).collect();
    all.iter().sum::<usize>() as f64 / all.len() as f64
}

/// A small dam break from jittered starts (five seeds), close pairs counted at 0.6, 0.8 and 1 s:
/// with negative pressures kept (`None`) surface particles clump (pairs closer than half a
/// spacing: a lattice has none, the start has none, so each one is made by the flow); with the
/// calibrated repulsive force the mean count stays within the calibration's spread of zero. A
/// count is chaotic (a last-bit change of the arithmetic moves single pairs), so the verdict is
/// on the mean over 15 counts. And the repulsive force leaves the surge front where
/// `tests/martin_moyce.rs` demands it: RMS of `Z_sim - Z_exp` against Martin & Moyce (1952)
/// Table 2 (measured data, the same file, set-up and front measure) within the same tolerance.
#[test]
fn tensile_clumping() {
    let none = close_pairs(NegativePressure::None);
    let rep = close_pairs(NegativePressure::REPULSIVE);
    let (none_mean, rep_mean) = (mean(&none), mean(&rep));
    println!("close pairs at t = {CHECKPOINTS:?} s per seed");
    println!("None      mean {none_mean:.2}: {none:?}");
    println!("Repulsive mean {rep_mean:.2}: {rep:?}");
    let mm = tensile::martin_moyce(NegativePressure::REPULSIVE);
    println!(
        "Martin & Moyce with Repulsive: RMS {:.3} ({:.1} s); rows (T, Z_exp, Z_sim): {:?}",
        mm.front_rms(),
        mm.wall,
        mm.fronts
    );
    assert!(
        none_mean >= NONE_MEAN_BOUND,
        "None made only {none_mean:.2} pairs closer than 0.5 spacing per checkpoint: the set-up \
         shows no clumping"
    );
    assert!(
        rep_mean <= REPULSIVE_MEAN_BOUND,
        "Repulsive left {rep_mean:.2} pairs closer than 0.5 spacing per checkpoint (bound \
         {REPULSIVE_MEAN_BOUND}, from the calibration seeds' spread): {rep:?}"
    );
    assert!(
        mm.front_rms() <= MM_TOLERANCE,
        "surge front with Repulsive vs Martin & Moyce (1952) Table 2 (measured): RMS {:.3} > \
         {MM_TOLERANCE}; rows (T, Z_exp, Z_sim): {:?}",
        mm.front_rms(),
        mm.fronts
    );
}
