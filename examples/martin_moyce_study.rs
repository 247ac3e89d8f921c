//! The Martin & Moyce (1952) dam break under changed set-ups, to find what moves the surge
//! front and the residual column height (docs/validation.md, "Martin & Moyce").
//!
//! ```text
//! cargo run --release --example martin_moyce_study                      # the test's set-up
//! cargo run --release --example martin_moyce_study -- across=40 nz=12 friction=1 alpha=0.05
//! cargo run --release --example martin_moyce_study -- nu=1e-6 length=6
//! ```
//!
//! The set-up and measures are those of `tests/martin_moyce.rs` (shared code in
//! `tests/common/martin_moyce.rs`, included here by path; public API only).

#[path = "../tests/common/mod.rs"]
mod common;

use common::martin_moyce::{Setup, run};
use sleepy_sph::{NegativePressure, Viscosity};

fn main() {
    let mut setup = Setup::default();
    for arg in std::env::args().skip(1) {
        let (key, value) = arg
            .split_once('=')
            .unwrap_or_else(|| panic!("arguments are key=value, got {arg}"));
        let num = || -> f32 {
            value
                .parse()
                .unwrap_or_else(|_| panic!("{key}: not a number: {value}"))
        };
        match key {
            "across" => setup.across = num() as usize,
            "nz" => setup.nz = num() as usize,
            "length" => setup.length = num(),
            "friction" => setup.friction = num(),
            "floor_friction" => setup.floor_friction = num(),
            "alpha" => setup.viscosity = Viscosity::Artificial { alpha: num() },
            "nu" => setup.viscosity = Viscosity::Kinematic { nu: num() },
            "repulsive" => setup.negative_pressure = NegativePressure::REPULSIVE,
            _ => panic!(
                "unknown key {key} (across, nz, length, friction, floor_friction, alpha, nu, repulsive)"
            ),
        }
    }
    let r = run(setup);
    println!("{setup:?}");
    println!(
        "{} particles, {} substeps, {:.1} s wall",
        r.particles, r.substeps, r.wall
    );
    println!("     T   Z_exp   Z_sim   diff");
    for (t, e, s) in &r.fronts {
        println!("  {t:4.2}   {e:5.2}   {s:5.2}   {:+.3}", s - e);
    }
    println!("   tau   H_exp   H_sim   diff");
    for (t, e, s) in &r.heights {
        println!("  {t:4.2}   {e:5.2}   {s:5.3}   {:+.3}", s - e);
    }
    println!(
        "RMS Z over {} rows: {:.3}; RMS H over {} rows: {:.4}",
        r.fronts.len(),
        r.front_rms(),
        r.heights.len(),
        r.height_rms()
    );
}
