//! Conservation of linear momentum by the pair forces (pressure, viscosity, repulsion).
//!
//! No gravity and no walls: the only forces are fluid-fluid pair forces, which the SPH
//! formulation is meant to make antisymmetric, so the total momentum `sum m v` must stay constant
//! (analytic conservation law). Tolerance: 1e-5 of `sum m |v|` over 100 substeps.
//!
//! Each test runs the blob twice: with the default viscosity (artificial, alpha = 0.02) and
//! inviscid (alpha = 0), so that a failure says which force breaks the conservation.

mod common;

use common::Rng;
use sleepy_sph::math::Vector;
use sleepy_sph::{
    FluidParams, FluidWorld, NegativePressure, RepulsionReference, SpeedOfSound, Viscosity,
};

const SPACING: f32 = 0.02;
const SUBSTEPS: usize = 100;
const TOLERANCE: f64 = 1e-5;

fn momentum(world: &FluidWorld) -> ([f64; 3], f64) {
    let m = world.particle_mass() as f64;
    let mut p = [0.0f64; 3];
    let mut abs = 0.0f64;
    for q in world.particles() {
        let v = q.velocity;
        p[0] += m * v.x as f64;
        p[1] += m * v.y as f64;
        p[2] += m * v.z as f64;
        abs += m * (v.length() as f64);
    }
    (p, abs)
}

/// Runs a free 10x10x10 blob with jittered positions (±0.1 spacing) and random velocities
/// (|v| about 0.5 m/s) for 100 substeps; returns the largest drift of the total momentum relative
/// to the initial `sum m |v|`.
fn drift_ratio(name: &str, negative_pressure: NegativePressure, viscosity: Viscosity) -> f64 {
    let fluid = FluidParams {
        spacing: SPACING,
        speed_of_sound: SpeedOfSound::Fixed(10.0),
        negative_pressure,
        viscosity,
        ..FluidParams::default()
    };
    let mut world = FluidWorld::builder()
        .fluid(fluid)
        .gravity(Vector::ZERO)
        .build()
        .expect("valid parameters");
    let mut rng = Rng::new(0x5eed);
    let n = 10;
    let mut positions = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let lattice = Vector::new(i as f32, j as f32, k as f32) * SPACING;
                positions.push(lattice + rng.vector(0.1 * SPACING));
            }
        }
    }
    let velocities: Vec<Vector> = (0..positions.len()).map(|_| rng.vector(0.5)).collect();
    world
        .add_particles(&positions, |k| velocities[k])
        .expect("finite particles");
    let (p0, abs0) = momentum(&world);
    let mut worst = 0.0f64;
    let mut rebuilds = 0;
    for _ in 0..SUBSTEPS {
        let s = world.substep(1e-3).expect("step");
        rebuilds += s.rebuilt_neighbors as u32;
        let (p, _) = momentum(&world);
        let d = ((p[0] - p0[0]).powi(2) + (p[1] - p0[1]).powi(2) + (p[2] - p0[2]).powi(2)).sqrt();
        worst = worst.max(d / abs0);
    }
    let (_, abs1) = momentum(&world);
    println!(
        "{name}, {viscosity:?}: max |P - P0| / sum m|v| = {worst:.3e} (sum m|v| {abs0:.3} -> \
         {abs1:.3} kg m/s, t = {:.4} s, {rebuilds} neighbour rebuilds)",
        world.time()
    );
    worst
}

/// Runs both viscosities and asserts that each keeps the drift within the tolerance.
fn check(name: &str, np: NegativePressure) -> Vec<String> {
    let mut failures = Vec::new();
    for viscosity in [
        Viscosity::Artificial { alpha: 0.02 },
        Viscosity::Artificial { alpha: 0.0 },
    ] {
        let r = drift_ratio(name, np, viscosity);
        if r > TOLERANCE {
            failures.push(format!("{name}, {viscosity:?}: {r:.3e}"));
        }
    }
    failures
}

fn assert_conserved(failures: Vec<String>) {
    assert!(
        failures.is_empty(),
        "linear momentum must be conserved (analytic: antisymmetric pair forces, no external \
         force) to {TOLERANCE:e} of sum m|v| over {SUBSTEPS} substeps; drift ratios over the \
         tolerance: {failures:?}"
    );
}

#[test]
fn momentum_conserved_none() {
    assert_conserved(check("NegativePressure::None", NegativePressure::None));
}

#[test]
fn momentum_conserved_clamp() {
    assert_conserved(check("NegativePressure::Clamp", NegativePressure::Clamp));
}

#[test]
fn momentum_conserved_repulsive() {
    let cases = [
        (0.01, RepulsionReference::MeanNeighborDistance),
        (0.01, RepulsionReference::RestSpacing),
        (1.0, RepulsionReference::RestSpacing),
    ];
    let mut failures = Vec::new();
    for (k, reference) in cases {
        let name = format!("Repulsive {{ k: {k}, reference: {reference:?} }}");
        failures.extend(check(&name, NegativePressure::Repulsive { k, reference }));
    }
    assert_conserved(failures);
}
