//! Property test of the public parameter builders (issue 16, "Bad input"; docs/stability.md):
//! [`FluidParams`], [`SolverParams`] (with [`Periodic`] and [`Domain`]), the sleep parameters
//! ([`SleepMode`] with [`PaperSleep`] and [`AdaptiveSleep`]) and [`FluidWorldBuilder`] (its
//! setters and gravity).
//!
//! [`CASES`] inputs, each a set of parameters where every `f32` is, at random, its default, the
//! default scaled by up to 10^±3, a value from a list of extremes (NaN, ±inf, ±0, the smallest
//! normal, ±subnormals, ±f32::MAX, ±1e30, -1, 1e-30), any bit pattern, or a uniform value in
//! ±1000; the enums take every variant. Each input builds a world, adds a tank (6 x 6 x 4
//! spacings) and a block of 3 x 3 x 3 particles in it (sized in spacings, so that any spacing
//! gives a tiny world), and takes one substep (with a random `max_dt` argument). Every stage
//! must either succeed or return an error, never panic (a panic is caught and turned into a
//! failure). A rejection must be [`SphError::InvalidParameter`] naming a field the input
//! changed (or one that depends on it: `block.*`/`tank.*` on the spacing, `sleep_speed`
//! against `wake_speed`, `sleep` with periodic axes). A step that succeeds leaves every
//! particle finite.
//!
//! A step refused by the non-finite guard ([`SphError::NonFinite`], which names the particle,
//! not the parameter) fails the test: the validation bounds the parameters whose finite
//! extremes overflowed the first step (a `gamma` or a `rest_density` near 1e-38, a repulsion
//! `k`, a speed of sound or a viscosity of 1e30, a spacing of 1e-30, a gravity of 1e30: 109 of
//! these inputs before the bounds), so that such input is refused naming the field.
//!
//! The inputs come from a fixed seed, so CI sees the same ones every run.

mod common;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use sleepy_sph::math::Vector;
use sleepy_sph::params::Periodic;
use sleepy_sph::{
    AdaptiveSleep, BoundaryOptions, Domain, FluidParams, FluidWorld, NegativePressure, PaperSleep,
    RepulsionReference, SimdMode, SleepMode, SolverParams, SpeedOfSound, SphError, Viscosity,
};
use std::collections::{BTreeMap, BTreeSet};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;

/// Inputs tried (issue 16 asks for at least 10,000 per target).
const CASES: u32 = 10_000;

/// A random value for a field whose default is `default`: `None` keeps the default.
fn value(default: f32) -> impl Strategy<Value = Option<f32>> {
    prop_oneof![
        16 => Just(None),
        3 => (-3.0f32..3.0).prop_map(move |e| Some(default * 10f32.powf(e))),
        2 => prop::sample::select(&common::F32_EXTREMES[..]).prop_map(Some),
        1 => proptest::num::f32::ANY.prop_map(Some),
        1 => (-1e3f32..1e3).prop_map(Some),
    ]
}

/// A field of the input: its name as the library's errors write it, and its value if changed.
type Field = (&'static str, Option<f32>);

fn fields(defaults: Vec<(&'static str, f32)>) -> impl Strategy<Value = Vec<Field>> {
    defaults
        .into_iter()
        .map(|(name, d)| value(d).prop_map(move |v| (name, v)))
        .collect::<Vec<_>>()
}

/// One input: the raw choices; [`Params::build`] turns it into the library's structs.
#[derive(Debug, Clone)]
struct Params {
    fluid: Vec<Field>,
    solver: Vec<Field>,
    sleep_kind: u8,
    sleep: Vec<Field>,
    sound_fixed: bool,
    viscosity_kinematic: bool,
    negative: u8,
    fixed_dt: Option<f32>,
    substeps: u32,
    simd_scalar: bool,
    domain: Option<([f32; 3], [f32; 3])>,
    periodic: Option<([bool; 3], [f32; 3], [f32; 3])>,
    gravity: Option<[f32; 3]>,
    /// The argument of the substep.
    step_dt: Option<f32>,
    /// Set the spacing with the builder's `spacing` setter instead of `fluid`.
    spacing_setter: bool,
}

fn vec3() -> impl Strategy<Value = [f32; 3]> {
    (value(1.0), value(1.0), value(1.0))
        .prop_map(|(x, y, z)| [x.unwrap_or(1.0), y.unwrap_or(-1.0), z.unwrap_or(0.5)])
}

fn params() -> impl Strategy<Value = Params> {
    let fluid = fields(vec![
        ("fluid.spacing", 0.05),
        ("fluid.rest_density", 1000.0),
        ("fluid.gamma", 7.0),
        ("fluid.speed_of_sound", 10.0),
        ("fluid.viscosity", 0.02),
        ("fluid.negative_pressure.repulsive.k", 0.001),
    ]);
    let solver = fields(vec![
        ("solver.cfl_factor", 0.4),
        ("solver.force_factor", 0.25),
        ("solver.viscous_factor", 0.125),
        ("solver.max_dt", 0.005),
        ("solver.neighbor_skin", 0.1),
        ("solver.origin", 1.0),
    ]);
    let sleep = fields(vec![
        ("wake_speed", 1.0),
        ("sleep_speed", 0.6),
        ("pressure_change", 3.0),
        ("surface_change", 0.3),
        ("density_loss", 0.02),
        ("time_until_sleep", 0.1),
        ("sleep_acceleration", 0.1),
        ("flood_speed", 2.0),
    ]);
    let enums = (
        0u8..3,
        any::<bool>(),
        any::<bool>(),
        0u8..4,
        any::<bool>(),
        any::<bool>(),
    );
    let options = (
        prop_oneof![3 => Just(None), 1 => value(1e-3).prop_map(|v| Some(v.unwrap_or(1e-3)))],
        prop_oneof![4 => Just(2000u32), 1 => Just(0u32), 1 => Just(1u32), 1 => any::<u32>()],
        prop_oneof![4 => Just(None), 1 => (vec3(), vec3()).prop_map(Some)],
        prop_oneof![
            6 => Just(None),
            1 => (any::<[bool; 3]>(), vec3(), vec3()).prop_map(Some)
        ],
        prop_oneof![3 => Just(None), 1 => vec3().prop_map(Some)],
        value(0.01),
    );
    (fluid, solver, sleep, enums, options).prop_map(
        |(
            fluid,
            solver,
            sleep,
            (sleep_kind, sound_fixed, viscosity_kinematic, negative, simd_scalar, spacing_setter),
            (fixed_dt, substeps, domain, periodic, gravity, step_dt),
        )| Params {
            fluid,
            solver,
            sleep_kind,
            sleep,
            sound_fixed,
            viscosity_kinematic,
            negative,
            fixed_dt,
            substeps,
            simd_scalar,
            domain,
            periodic,
            gravity,
            step_dt,
            spacing_setter,
        },
    )
}

/// Defaults of the random fields, for [`Params::extreme_fields`].
const DEFAULTS: &[(&str, f32)] = &[
    ("fluid.spacing", 0.05),
    ("fluid.rest_density", 1000.0),
    ("fluid.gamma", 7.0),
    ("fluid.speed_of_sound", 10.0),
    ("fluid.viscosity", 0.02),
    ("fluid.negative_pressure.repulsive.k", 0.001),
    ("solver.cfl_factor", 0.4),
    ("solver.force_factor", 0.25),
    ("solver.viscous_factor", 0.125),
    ("solver.max_dt", 0.005),
    ("solver.neighbor_skin", 0.1),
    ("solver.origin", 1.0),
    ("wake_speed", 1.0),
    ("sleep_speed", 0.6),
    ("pressure_change", 3.0),
    ("surface_change", 0.3),
    ("density_loss", 0.02),
    ("time_until_sleep", 0.1),
    ("sleep_acceleration", 0.1),
    ("flood_speed", 2.0),
];

impl Params {
    /// The changed fields whose value is not within 10^±3 of the default (same sign), with
    /// the gravity, the domain and the step argument when they are not moderate either.
    fn extreme_fields(&self) -> Vec<String> {
        let moderate = |v: f32, d: f32| v.is_finite() && v / d >= 1e-3 && v / d <= 1e3;
        let mut out = Vec::new();
        for (name, v) in self.fluid.iter().chain(&self.solver).chain(&self.sleep) {
            if let Some(v) = v {
                let d = DEFAULTS.iter().find(|x| x.0 == *name).map_or(1.0, |x| x.1);
                if !moderate(*v, d) {
                    out.push(format!("{name} = {v:e}"));
                }
            }
        }
        if let Some(g) = self.gravity {
            if g.iter().any(|x| !x.is_finite() || x.abs() > 1e3) {
                out.push(format!("gravity = {g:?}"));
            }
        }
        if let Some(dt) = self.fixed_dt {
            if !moderate(dt, 1e-3) {
                out.push(format!("solver.fixed_dt = {dt:e}"));
            }
        }
        out
    }
}

fn pick(fields: &[Field], name: &str, default: f32) -> f32 {
    fields
        .iter()
        .find(|f| f.0 == name)
        .and_then(|f| f.1)
        .unwrap_or(default)
}

impl Params {
    /// The library's parameters, and the names of the fields this input changed (as the
    /// library's errors name them).
    fn build(&self) -> (FluidParams, SolverParams, SleepMode, BTreeSet<String>) {
        let mut changed = BTreeSet::new();
        let f = &self.fluid;
        let d = FluidParams::default();
        let spacing = pick(f, "fluid.spacing", 0.05);
        let changed_raw = |name: &str| f.iter().any(|x| x.0 == name && x.1.is_some());
        let sound = pick(f, "fluid.speed_of_sound", 10.0);
        let speed_of_sound = if self.sound_fixed {
            SpeedOfSound::Fixed(sound)
        } else {
            SpeedOfSound::Auto { factor: sound }
        };
        if changed_raw("fluid.speed_of_sound") {
            changed.insert(
                if self.sound_fixed {
                    "fluid.speed_of_sound.fixed"
                } else {
                    "fluid.speed_of_sound.auto.factor"
                }
                .into(),
            );
        }
        let viscosity = if self.viscosity_kinematic {
            Viscosity::Kinematic {
                nu: pick(f, "fluid.viscosity", 1e-6),
            }
        } else {
            Viscosity::Artificial {
                alpha: pick(f, "fluid.viscosity", 0.02),
            }
        };
        if changed_raw("fluid.viscosity") {
            changed.insert(
                if self.viscosity_kinematic {
                    "fluid.viscosity.kinematic.nu"
                } else {
                    "fluid.viscosity.artificial.alpha"
                }
                .into(),
            );
        }
        let k = pick(f, "fluid.negative_pressure.repulsive.k", 0.001);
        let negative_pressure = match self.negative {
            0 => NegativePressure::Clamp,
            1 => NegativePressure::None,
            2 => NegativePressure::Repulsive {
                k,
                reference: RepulsionReference::RestSpacing,
            },
            _ => NegativePressure::Repulsive {
                k,
                reference: RepulsionReference::MeanNeighborDistance,
            },
        };
        for name in [
            "fluid.spacing",
            "fluid.rest_density",
            "fluid.gamma",
            "fluid.negative_pressure.repulsive.k",
        ] {
            if changed_raw(name) {
                changed.insert(name.to_string());
            }
        }
        let fluid = FluidParams {
            spacing,
            rest_density: pick(f, "fluid.rest_density", d.rest_density),
            gamma: pick(f, "fluid.gamma", d.gamma),
            speed_of_sound,
            viscosity,
            negative_pressure,
        };

        let s = &self.solver;
        let ds = SolverParams::default();
        for (name, v) in s {
            if v.is_some() {
                changed.insert(name.to_string());
            }
        }
        if self.fixed_dt.is_some() {
            changed.insert("solver.fixed_dt".into());
        }
        if self.substeps != ds.max_substeps_per_frame {
            changed.insert("solver.max_substeps_per_frame".into());
        }
        let domain = self.domain.map(|(a, b)| {
            changed.insert("solver.domain".into());
            Domain::new(Vector::from_array(a), Vector::from_array(b))
        });
        let periodic = match self.periodic {
            Some((axes, min, max)) => {
                for a in 0..3 {
                    changed.insert(format!("solver.periodic.min[{a}]"));
                    changed.insert(format!("solver.periodic.max[{a}]"));
                }
                changed.insert("sleep".into());
                Periodic { axes, min, max }
            }
            None => Periodic::NONE,
        };
        let solver = SolverParams {
            cfl_factor: pick(s, "solver.cfl_factor", ds.cfl_factor),
            force_factor: pick(s, "solver.force_factor", ds.force_factor),
            viscous_factor: pick(s, "solver.viscous_factor", ds.viscous_factor),
            max_dt: pick(s, "solver.max_dt", ds.max_dt),
            fixed_dt: self.fixed_dt,
            max_substeps_per_frame: self.substeps,
            neighbor_skin: pick(s, "solver.neighbor_skin", ds.neighbor_skin),
            simd: if self.simd_scalar {
                SimdMode::Scalar
            } else {
                SimdMode::Auto
            },
            periodic,
            domain,
            // the same random value on every axis (any finite origin is valid)
            origin: sleepy_sph::math::DVec3::splat(pick(s, "solver.origin", 0.0) as f64),
        };

        let sl = &self.sleep;
        let mut mark = |prefix: &str| {
            for (name, v) in sl {
                if v.is_some() {
                    changed.insert(format!("{prefix}{name}"));
                }
            }
        };
        let sleep = match self.sleep_kind {
            0 => SleepMode::Off,
            1 => {
                mark("sleep.paper.");
                let p = PaperSleep::default();
                // the paper's four thresholds take the first four random fields
                let energy = pick(sl, "wake_speed", p.energy);
                let pressure = pick(sl, "sleep_speed", p.pressure);
                let surface_distance = pick(sl, "pressure_change", p.surface_distance);
                let flood_energy = pick(sl, "surface_change", p.flood_energy);
                for (from, to) in [
                    ("wake_speed", "energy"),
                    ("sleep_speed", "pressure"),
                    ("pressure_change", "surface_distance"),
                    ("surface_change", "flood_energy"),
                ] {
                    if sl.iter().any(|f| f.0 == from && f.1.is_some()) {
                        changed.insert(format!("sleep.paper.{to}"));
                    }
                }
                SleepMode::Paper(PaperSleep {
                    energy,
                    pressure,
                    surface_distance,
                    flood_energy,
                })
            }
            _ => {
                mark("sleep.adaptive.");
                let a = AdaptiveSleep::default();
                if sl.iter().any(|f| f.0 == "wake_speed" && f.1.is_some()) {
                    // sleep_speed is checked against wake_speed
                    changed.insert("sleep.adaptive.sleep_speed".into());
                }
                SleepMode::Adaptive(AdaptiveSleep {
                    wake_speed: pick(sl, "wake_speed", a.wake_speed),
                    sleep_speed: pick(sl, "sleep_speed", a.sleep_speed),
                    pressure_change: pick(sl, "pressure_change", a.pressure_change),
                    surface_change: pick(sl, "surface_change", a.surface_change),
                    density_loss: pick(sl, "density_loss", a.density_loss),
                    time_until_sleep: pick(sl, "time_until_sleep", a.time_until_sleep),
                    sleep_acceleration: pick(sl, "sleep_acceleration", a.sleep_acceleration),
                    flood_speed: pick(sl, "flood_speed", a.flood_speed),
                })
            }
        };
        if self.gravity.is_some() {
            changed.insert("gravity".into());
        }
        if self.step_dt.is_some() {
            changed.insert("max_dt".into());
        }
        (fluid, solver, sleep, changed)
    }
}

/// What the input got to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Outcome {
    RefusedByBuild,
    RefusedByGeometry,
    RefusedByStep,
    Stepped,
}

/// Whether a refusal names a field the input changed (or one that depends on it).
fn check_refusal(e: &SphError, changed: &BTreeSet<String>) -> Result<(), String> {
    let SphError::InvalidParameter { field, .. } = e else {
        return Err(format!("not an error naming a field: {e}"));
    };
    // the tank and the block are sized in spacings: only the spacing makes them invalid
    let depends_on_spacing = changed.contains("fluid.spacing")
        && ["block.", "tank.", "positions"]
            .iter()
            .any(|p| field.starts_with(p));
    if changed.contains(field.as_str()) || depends_on_spacing {
        Ok(())
    } else {
        Err(format!(
            "names `{field}`, which the input did not change (changed: {changed:?})"
        ))
    }
}

fn run_one(p: &Params) -> Result<(Outcome, String), String> {
    let (fluid, solver, sleep, changed) = p.build();
    let mut builder = FluidWorld::builder().solver(solver).sleep(sleep);
    builder = if p.spacing_setter {
        builder
            .spacing(fluid.spacing)
            .speed_of_sound(fluid.speed_of_sound)
            .negative_pressure(fluid.negative_pressure)
            .fluid(FluidParams {
                spacing: fluid.spacing,
                speed_of_sound: fluid.speed_of_sound,
                negative_pressure: fluid.negative_pressure,
                ..fluid
            })
    } else {
        builder.fluid(fluid)
    };
    if let Some((axes, min, max)) = p.periodic {
        builder = builder.periodic(axes, Vector::from_array(min), Vector::from_array(max));
    }
    if let Some(g) = p.gravity {
        builder = builder.gravity(Vector::from_array(g));
    }
    let mut world = match builder.build() {
        Ok(w) => w,
        Err(e) => {
            check_refusal(&e, &changed)?;
            return Ok((Outcome::RefusedByBuild, field_of(&e)));
        }
    };
    let s = fluid.spacing;
    let geometry = world
        .add_box_tank(
            Vector::ZERO,
            Vector::new(6.0 * s, 6.0 * s, 4.0 * s),
            BoundaryOptions::default(),
        )
        .and_then(|_| world.add_block(Vector::splat(0.5 * s), Vector::splat(3.5 * s)));
    if let Err(e) = geometry {
        check_refusal(&e, &changed)?;
        return Ok((Outcome::RefusedByGeometry, field_of(&e)));
    }
    match world.substep(p.step_dt.unwrap_or(0.01)) {
        Ok(_) => {
            if let Some(q) = world
                .particles()
                .find(|q| !(q.position.is_finite() && q.velocity.is_finite()))
            {
                return Err(format!("the step succeeded but left {q:?}"));
            }
            Ok((Outcome::Stepped, String::new()))
        }
        Err(e @ SphError::NonFinite { .. }) => {
            if world.time() != 0.0
                || world
                    .particles()
                    .any(|q| !(q.position.is_finite() && q.velocity.is_finite()))
            {
                return Err(format!("the refused step changed the world: {e}"));
            }
            // the validation's bounds (src/params.rs: rest density, gamma, repulsion k, speed of
            // sound, viscosity, spacing, gravity) refuse every extreme that used to overflow here
            // (109 of these 10,000 inputs before them), naming the field
            Err(format!(
                "a step overflowed instead of the parameters being refused (extreme fields: \
                 {:?}): {e}",
                p.extreme_fields()
            ))
        }
        Err(e) => {
            check_refusal(&e, &changed)?;
            Ok((Outcome::RefusedByStep, field_of(&e)))
        }
    }
}

fn field_of(e: &SphError) -> String {
    match e {
        SphError::InvalidParameter { field, .. } => field.clone(),
        e => e.to_string(),
    }
}

#[test]
fn prop_builder_params() {
    let tally: Mutex<BTreeMap<Outcome, u64>> = Mutex::new(BTreeMap::new());
    let fields: Mutex<BTreeMap<String, u64>> = Mutex::new(BTreeMap::new());
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: CASES,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    let result = runner.run(&params(), |p| {
        let r = catch_unwind(AssertUnwindSafe(|| run_one(&p)))
            .map_err(|_| TestCaseError::fail(format!("panicked on {p:?}")))?;
        let (outcome, field) =
            r.map_err(|why| TestCaseError::fail(format!("{why}; input {p:?}")))?;
        *tally.lock().unwrap().entry(outcome).or_default() += 1;
        if !field.is_empty() {
            *fields.lock().unwrap().entry(field).or_default() += 1;
        }
        Ok(())
    });
    let tally = tally.into_inner().unwrap();
    let fields = fields.into_inner().unwrap();
    let total: u64 = tally.values().sum();
    println!("prop_builder_params: {total} inputs tried: {tally:?}");
    println!("prop_builder_params: refusals by field: {fields:?}");
    if let Err(e) = result {
        panic!("{e}");
    }
    assert!(
        total >= CASES as u64,
        "only {total} inputs were tried, {CASES} wanted"
    );
    for o in [
        Outcome::RefusedByBuild,
        Outcome::RefusedByStep,
        Outcome::Stepped,
    ] {
        assert!(
            tally.get(&o).copied().unwrap_or(0) > 0,
            "no input reached {o:?}: {tally:?}"
        );
    }
}
