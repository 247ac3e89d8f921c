//! Dam break against the experiment of Martin & Moyce (1952), n^2 = 2, a = 2.25 in: every row
//! of their Table 2 (surge front) and Table 6 (residual column height at the back wall).
//!
//! Measured data: `tests/data/martin_moyce_1952_n2_2_a2.25in_table2_front.csv` and
//! `..._table6_height.csv`, copied unchanged from the project's validation data. Set-up and
//! measures: `tests/common/martin_moyce.rs`; what moves the front: docs/validation.md.

mod common;

use common::martin_moyce::{Setup, run};

#[test]
fn martin_moyce() {
    let r = run(Setup::default());
    println!(
        "{} fluid particles, {} substeps, {:.1} s",
        r.particles, r.substeps, r.wall
    );
    println!("     T   Z_exp   Z_sim   Z_sim - Z_exp");
    for &(t, ze, zs) in &r.fronts {
        println!("  {t:4.2}   {ze:5.2}   {zs:5.2}   {:+.3}", zs - ze);
    }
    println!("   tau   H_exp   H_sim   H_sim - H_exp");
    for &(tau, he, hs) in &r.heights {
        println!("  {tau:4.2}   {he:5.2}   {hs:5.3}   {:+.3}", hs - he);
    }
    let (z_rms, h_rms) = (r.front_rms(), r.height_rms());
    println!(
        "RMS(Z_sim - Z_exp) over {} rows = {z_rms:.3}; RMS(H_sim - H_exp) over {} rows = {h_rms:.4}",
        r.fronts.len(),
        r.heights.len()
    );
    assert_eq!(r.fronts.len(), 15, "every row of Table 2");
    assert_eq!(r.heights.len(), 17, "every row of Table 6");
    assert!(
        z_rms <= 0.3,
        "surge front vs Martin & Moyce (1952) Table 2 (measured): RMS of Z_sim - Z_exp over all \
         15 rows is {z_rms:.3} > 0.3; rows (T, Z_exp, Z_sim): {:?}",
        r.fronts
    );
    assert!(
        h_rms <= 0.03,
        "residual column height vs Martin & Moyce (1952) Table 6 (measured): RMS of H_sim - H_exp \
         over all 17 rows is {h_rms:.4} > 0.03; rows (tau, H_exp, H_sim): {:?}",
        r.heights
    );
}
