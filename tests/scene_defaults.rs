//! Scene-file defaults that stand for calibrated library values.

use sleepy_sph::scene::Scene;
use sleepy_sph::{NegativePressure, RepulsionReference};

fn fluid_with(extra: &str) -> sleepy_sph::FluidParams {
    let text = format!(
        "duration = 0.1\n[fluid]\nspacing = 0.05\n{extra}\n[[tank]]\nmin = [0, 0, 0]\nmax = [1, 1, 0.5]\n[[block]]\nmin = [0, 0, 0]\nmax = [0.4, 0.6, 0.5]\n"
    );
    Scene::parse(&text, "inline.toml")
        .unwrap_or_else(|e| panic!("{extra}: {e}"))
        .fluid
}

/// `negative_pressure = "repulsive"` alone is the calibrated `NegativePressure::REPULSIVE`
/// (k = 0.001, rest spacing; docs/tensile.md); a reference alone takes that reference's
/// calibrated k; an explicit k is kept.
#[test]
fn scene_repulsive_defaults() {
    assert_eq!(
        fluid_with("negative_pressure = \"repulsive\"").negative_pressure,
        NegativePressure::REPULSIVE
    );
    assert_eq!(
        fluid_with(
            "negative_pressure = \"repulsive\"\nrepulsion_reference = \"mean_neighbor_distance\""
        )
        .negative_pressure,
        NegativePressure::Repulsive {
            k: RepulsionReference::MeanNeighborDistance.calibrated_k(),
            reference: RepulsionReference::MeanNeighborDistance,
        }
    );
    assert_eq!(
        fluid_with("negative_pressure = \"repulsive\"\nrepulsion_k = 0.01").negative_pressure,
        NegativePressure::Repulsive {
            k: 0.01,
            reference: RepulsionReference::RestSpacing,
        }
    );
    assert_eq!(
        RepulsionReference::RestSpacing.calibrated_k(),
        match NegativePressure::REPULSIVE {
            NegativePressure::Repulsive { k, .. } => k,
            _ => unreachable!("REPULSIVE is a repulsive setting"),
        }
    );
}
