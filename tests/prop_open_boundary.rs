//! Property test of the open-boundary builder (issue 16, "Bad input"; docs/stability.md):
//! [`CASES`] random inflows and outflows ([`OpenBoundaryBuilder`]) added to a small world
//! (a closed box of 10 spacings with a block of 4 x 4 x 4 particles), each then stepped twice.
//!
//! Every `f32` of the input (centre, velocity or direction, `up`, half extents, depth) is, at
//! random, its default, the default scaled by up to 10^±3, an extreme (NaN, ±inf, ±0, the
//! smallest normal, ±subnormals, ±f32::MAX, ±1e30, -1, 1e-30, epsilon, 1), any bit pattern, or
//! uniform in ±1000. Adding must either succeed or return [`SphError::InvalidParameter`] naming
//! an `open_boundary.*` field, and a refused boundary adds nothing. The two substeps must succeed
//! with every particle finite, or be refused by the step's guard with [`SphError::NonFinite`]
//! (an inflow of 1e30 m/s), leaving no NaN behind; never a panic.
//!
//! An accepted inflow fills its buffer at once; inputs whose buffer would hold more than 20,000
//! particles (a valid opening metres wide: gigabytes) are counted and not added, the rest are.
//! The inputs come from a fixed seed.

mod common;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use sleepy_sph::prelude::*;
use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;

/// Inputs tried (issue 16 asks for at least 10,000 per target).
const CASES: u32 = 10_000;
const S: f32 = 0.02;

fn value(default: f32) -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => Just(default),
        3 => (-3.0f32..3.0).prop_map(move |e| default * 10f32.powf(e)),
        3 => prop::sample::select(&common::F32_EXTREMES[..]),
        1 => proptest::num::f32::ANY,
        1 => -1e3f32..1e3,
    ]
}

fn vec3(d: [f32; 3]) -> impl Strategy<Value = Vector> {
    (value(d[0]), value(d[1]), value(d[2])).prop_map(|(x, y, z)| Vector::new(x, y, z))
}

#[derive(Debug, Clone)]
struct Input {
    inflow: bool,
    center: Vector,
    flow: Vector,
    up: Option<Vector>,
    half_width: f32,
    half_height: f32,
    depth: Option<f32>,
}

fn input() -> impl Strategy<Value = Input> {
    (
        any::<bool>(),
        vec3([0.0, 0.05, 0.0]),
        vec3([0.5, 0.0, 0.0]),
        prop::option::of(vec3([0.0, 1.0, 0.0])),
        value(0.05),
        value(0.05),
        prop::option::of(value(0.08)),
    )
        .prop_map(
            |(inflow, center, flow, up, half_width, half_height, depth)| Input {
                inflow,
                center,
                flow,
                up,
                half_width,
                half_height,
                depth,
            },
        )
}

fn boundary(i: &Input) -> OpenBoundary {
    let mut b = if i.inflow {
        OpenBoundaryBuilder::inflow(i.center, i.flow)
    } else {
        OpenBoundaryBuilder::outflow(i.center, i.flow)
    }
    .half_extents(i.half_width, i.half_height);
    if let Some(up) = i.up {
        b = b.up(up);
    }
    if let Some(d) = i.depth {
        b = b.depth(d);
    }
    b.build()
}

/// Particles an accepted inflow's buffer would hold (infinite when the input is not finite).
fn buffer_size(b: &OpenBoundary) -> f64 {
    let count = |half: f32| ((2.0 * half as f64 / S as f64) + 1e-3).floor().max(1.0);
    let depth = b.depth.unwrap_or(0.08) as f64;
    count(b.half_width) * count(b.half_height) * (depth / S as f64).ceil()
}

fn run_one(i: &Input) -> Result<&'static str, String> {
    let mut world = FluidWorld::builder().spacing(S).build().unwrap();
    world
        .add_closed_box(
            Vector::splat(-0.1),
            Vector::splat(0.1),
            BoundaryOptions::default(),
        )
        .unwrap();
    world
        .add_block(
            Vector::new(-0.04, -0.1, -0.04),
            Vector::new(0.04, -0.02, 0.04),
        )
        .unwrap();
    let n0 = world.num_particles();
    let b = boundary(i);
    if i.inflow {
        let n = buffer_size(&b);
        let sizes_valid = b.half_width >= 0.5 * S && b.half_height >= 0.5 * S;
        if n.is_finite() && n > 20_000.0 && n <= u32::MAX as f64 && sizes_valid {
            return Ok("large (not added)");
        }
    }
    match world.add_open_boundary(b) {
        Err(SphError::InvalidParameter { field, .. }) => {
            let known = [
                "center",
                "velocity",
                "direction",
                "up",
                "half_width",
                "half_height",
                "depth",
            ];
            let ok = field
                .strip_prefix("open_boundary.")
                .is_some_and(|f| known.contains(&f));
            if !ok {
                return Err(format!("refused naming `{field}`"));
            }
            if world.num_particles() != n0 {
                return Err("a refused boundary added particles".into());
            }
            Ok("refused")
        }
        Err(e) => Err(format!("refused with {e}")),
        Ok(_) => {
            for _ in 0..2 {
                match world.substep(1e-3) {
                    Ok(_) => {}
                    Err(SphError::NonFinite { .. }) => return Ok("refused by the step"),
                    Err(e) => return Err(format!("step failed with {e}")),
                }
                if let Some(p) = world
                    .particles()
                    .find(|p| !(p.position.is_finite() && p.velocity.is_finite()))
                {
                    return Err(format!("non-finite particle {p:?}"));
                }
            }
            Ok("stepped")
        }
    }
}

#[test]
fn prop_open_boundary() {
    let tally: Mutex<BTreeMap<&'static str, u64>> = Mutex::new(BTreeMap::new());
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: CASES,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    let result = runner.run(&input(), |i| {
        let r = catch_unwind(AssertUnwindSafe(|| run_one(&i)))
            .map_err(|_| TestCaseError::fail(format!("panicked on {i:?}")))?;
        let outcome = r.map_err(|why| TestCaseError::fail(format!("{why}; input {i:?}")))?;
        *tally.lock().unwrap().entry(outcome).or_default() += 1;
        Ok(())
    });
    let tally = tally.into_inner().unwrap();
    let total: u64 = tally.values().sum();
    println!("prop_open_boundary: {total} inputs tried: {tally:?}");
    if let Err(e) = result {
        panic!("{e}");
    }
    assert!(total >= CASES as u64, "only {total} inputs tried");
    for o in ["refused", "stepped"] {
        assert!(
            tally.get(o).copied().unwrap_or(0) > 0,
            "no input {o}: {tally:?}"
        );
    }
}
