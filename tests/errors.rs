//! Invalid parameters are reported with the name of the field, and non-finite state is reported
//! with the id of the particle, without corrupting the other particles.

use sleepy_sph::math::Vector;
use sleepy_sph::{
    BoundaryOptions, FluidParams, FluidWorld, FluidWorldBuilder, ParticleId, SolverParams,
    SpeedOfSound, SphError, SphResult, Viscosity,
};
use std::collections::HashMap;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Runs `f` and checks that it returns `InvalidParameter` whose field satisfies `ok_field`;
/// a panic, an `Ok` or another error is recorded as a failure.
fn expect_invalid<T: std::fmt::Debug>(
    failures: &mut Vec<String>,
    case: &str,
    expected: &str,
    ok_field: impl Fn(&str) -> bool,
    f: impl FnOnce() -> SphResult<T>,
) {
    match catch_unwind(AssertUnwindSafe(f)) {
        Err(_) => failures.push(format!("{case}: panicked (expected field {expected})")),
        Ok(Ok(v)) => failures.push(format!("{case}: accepted, returned {v:?}")),
        Ok(Err(SphError::InvalidParameter { field, reason })) => {
            println!("{case}: InvalidParameter {{ field: {field:?}, reason: {reason:?} }}");
            if !ok_field(&field) {
                failures.push(format!("{case}: field {field:?}, expected {expected}"));
            }
        }
        Ok(Err(e)) => failures.push(format!("{case}: wrong error {e:?}")),
    }
}

fn exact(name: &'static str) -> impl Fn(&str) -> bool {
    move |f| f == name
}

/// `name` itself or a sub-field of it (`block`, `block.min`, ...).
fn under(name: &'static str) -> impl Fn(&str) -> bool {
    move |f| f == name || f.starts_with(&format!("{name}."))
}

fn fluid(f: impl FnOnce(&mut FluidParams)) -> FluidWorldBuilder {
    let mut p = FluidParams::default();
    f(&mut p);
    FluidWorld::builder().fluid(p)
}

fn solver(f: impl FnOnce(&mut SolverParams)) -> FluidWorldBuilder {
    let mut p = SolverParams::default();
    f(&mut p);
    FluidWorld::builder().solver(p)
}

fn small_world() -> FluidWorld {
    let mut w = FluidWorld::builder().spacing(0.05).build().expect("valid");
    w.add_box_tank(
        Vector::ZERO,
        Vector::new(0.5, 0.5, 0.5),
        BoundaryOptions::default(),
    )
    .expect("tank");
    w.add_block(Vector::ZERO, Vector::new(0.2, 0.2, 0.2))
        .expect("block");
    w
}

#[test]
fn bad_parameters_name_the_field() {
    let mut failures = Vec::new();
    let fails = &mut failures;
    for s in [0.0, -0.02, f32::NAN, f32::INFINITY] {
        expect_invalid(
            fails,
            &format!("spacing {s}"),
            "fluid.spacing",
            exact("fluid.spacing"),
            || FluidWorld::builder().spacing(s).build(),
        );
    }
    expect_invalid(
        fails,
        "rest_density 0",
        "fluid.rest_density",
        exact("fluid.rest_density"),
        || fluid(|p| p.rest_density = 0.0).build(),
    );
    expect_invalid(
        fails,
        "gamma 0",
        "fluid.gamma",
        exact("fluid.gamma"),
        || fluid(|p| p.gamma = 0.0).build(),
    );
    for c in [0.0, f32::NAN] {
        expect_invalid(
            fails,
            &format!("speed of sound Fixed({c})"),
            "fluid.speed_of_sound.fixed",
            exact("fluid.speed_of_sound.fixed"),
            || {
                FluidWorld::builder()
                    .speed_of_sound(SpeedOfSound::Fixed(c))
                    .build()
            },
        );
    }
    expect_invalid(
        fails,
        "speed of sound Auto { factor: 0 }",
        "fluid.speed_of_sound.auto.factor",
        exact("fluid.speed_of_sound.auto.factor"),
        || {
            FluidWorld::builder()
                .speed_of_sound(SpeedOfSound::Auto { factor: 0.0 })
                .build()
        },
    );
    expect_invalid(
        fails,
        "viscosity alpha -1",
        "fluid.viscosity.artificial.alpha",
        exact("fluid.viscosity.artificial.alpha"),
        || fluid(|p| p.viscosity = Viscosity::Artificial { alpha: -1.0 }).build(),
    );
    expect_invalid(
        fails,
        "cfl_factor 0",
        "solver.cfl_factor",
        exact("solver.cfl_factor"),
        || solver(|p| p.cfl_factor = 0.0).build(),
    );
    expect_invalid(
        fails,
        "max_dt NaN",
        "solver.max_dt",
        exact("solver.max_dt"),
        || solver(|p| p.max_dt = f32::NAN).build(),
    );
    expect_invalid(
        fails,
        "max_substeps_per_frame 0",
        "solver.max_substeps_per_frame",
        exact("solver.max_substeps_per_frame"),
        || solver(|p| p.max_substeps_per_frame = 0).build(),
    );
    for skin in [1.5, -0.1, f32::NAN] {
        expect_invalid(
            fails,
            &format!("neighbor_skin {skin}"),
            "solver.neighbor_skin",
            exact("solver.neighbor_skin"),
            || solver(|p| p.neighbor_skin = skin).build(),
        );
    }
    expect_invalid(fails, "gravity NaN", "gravity", exact("gravity"), || {
        FluidWorld::builder()
            .gravity(Vector::new(0.0, f32::NAN, 0.0))
            .build()
    });
    for dt in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let mut w = small_world();
        expect_invalid(
            fails,
            &format!("step_frame({dt})"),
            "frame_dt",
            exact("frame_dt"),
            || w.step_frame(dt),
        );
        let mut w = small_world();
        expect_invalid(
            fails,
            &format!("substep({dt})"),
            "max_dt",
            exact("max_dt"),
            || w.substep(dt),
        );
    }
    {
        let mut w = small_world();
        expect_invalid(
            fails,
            "add_block NaN min corner",
            "block[.min]",
            under("block"),
            || w.add_block(Vector::new(f32::NAN, 0.0, 0.0), Vector::splat(0.1)),
        );
        expect_invalid(
            fails,
            "add_block NaN max corner",
            "block[.max]",
            under("block"),
            || w.add_block(Vector::ZERO, Vector::new(0.1, f32::NAN, 0.1)),
        );
        expect_invalid(
            fails,
            "add_box_tank inverted corners",
            "tank",
            under("tank"),
            || w.add_box_tank(Vector::splat(1.0), Vector::ZERO, BoundaryOptions::default()),
        );
        expect_invalid(
            fails,
            "add_box_tank NaN corner",
            "tank",
            under("tank"),
            || {
                w.add_box_tank(
                    Vector::ZERO,
                    Vector::new(1.0, f32::NAN, 1.0),
                    BoundaryOptions::default(),
                )
            },
        );
        expect_invalid(
            fails,
            "add_box_tank friction -1",
            "boundary.friction",
            exact("boundary.friction"),
            || {
                w.add_box_tank(
                    Vector::ZERO,
                    Vector::splat(1.0),
                    BoundaryOptions {
                        friction: -1.0,
                        ..Default::default()
                    },
                )
            },
        );
        // the world still works after the rejected calls
        let r = w.step_frame(0.01);
        if r.is_err() {
            failures.push(format!("world unusable after rejected calls: {r:?}"));
        }
    }
    assert!(
        failures.is_empty(),
        "bad parameters must give InvalidParameter naming the field, never a panic: {failures:#?}"
    );
}

type State = HashMap<ParticleId, ([u32; 3], [u32; 3])>;

fn state(w: &FluidWorld) -> State {
    let bits = |v: Vector| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
    w.particles()
        .map(|p| (p.id, (bits(p.position), bits(p.velocity))))
        .collect()
}

/// Sets particle `id`'s velocity (or position) to NaN after a few steps and checks the next
/// substep: `NonFinite` naming `id`, and every other particle unchanged.
fn inject(what: &str, id: ParticleId, set: impl FnOnce(&mut FluidWorld)) -> Vec<String> {
    let mut failures = Vec::new();
    let mut w = small_world();
    for _ in 0..5 {
        w.substep(1e-3).expect("step");
    }
    set(&mut w);
    let before = state(&w);
    let (t0, s0) = (w.time(), w.steps());
    let r = catch_unwind(AssertUnwindSafe(|| w.substep(1e-3)));
    match &r {
        Err(_) => failures.push(format!("{what}: substep panicked")),
        Ok(Ok(s)) => failures.push(format!("{what}: substep succeeded: {s:?}")),
        Ok(Err(SphError::NonFinite {
            id: got,
            what: msg,
            step,
            ..
        })) => {
            println!("{what}: NonFinite {{ id: {got}, what: {msg:?}, step: {step} }}");
            if *got != id {
                failures.push(format!(
                    "{what}: error names particle {got} ({msg}), expected {id}"
                ));
            }
        }
        Ok(Err(e)) => failures.push(format!("{what}: wrong error {e:?}")),
    }
    if r.is_err() {
        return failures;
    }
    let after = state(&w);
    let changed: Vec<ParticleId> = before
        .iter()
        .filter(|(k, v)| **k != id && after.get(k) != Some(v))
        .map(|(k, _)| *k)
        .collect();
    if !changed.is_empty() {
        failures.push(format!(
            "{what}: the failed step changed {} other particles, e.g. {:?}",
            changed.len(),
            &changed[..changed.len().min(5)]
        ));
    }
    if after.len() != before.len() {
        failures.push(format!("{what}: particle count changed"));
    }
    if (w.time(), w.steps()) != (t0, s0) {
        failures.push(format!(
            "{what}: the failed step advanced the clock: t {t0} -> {}, steps {s0} -> {}",
            w.time(),
            w.steps()
        ));
    }
    failures
}

#[test]
fn nan_injection_reported() {
    // the block is 4 x 4 x 4 particles (ids 0..64, x fastest); id 21 = lattice (1, 1, 1) is
    // inside, so it has neighbours with lower and higher ids
    let id = ParticleId::from_raw(21);
    let mut failures = inject("velocity NaN", id, |w| {
        w.set_velocity(id, Vector::new(f32::NAN, 0.0, 0.0))
            .expect("live id")
    });
    failures.extend(inject("position NaN", id, |w| {
        w.set_position(id, Vector::new(0.1, f32::NAN, 0.1))
            .expect("live id")
    }));
    let lowest = ParticleId::from_raw(0);
    failures.extend(inject("velocity NaN (lowest id)", lowest, |w| {
        w.set_velocity(lowest, Vector::splat(f32::NAN))
            .expect("live id")
    }));
    assert!(
        failures.is_empty(),
        "a NaN injected into one particle must be reported as NonFinite naming that particle, \
         with the other particles unchanged: {failures:#?}"
    );
}

/// A step that would overflow returns `NonFinite` before it writes anything (the error
/// contract, docs/architecture.md): every particle, the one named included, keeps its position
/// and velocity, and the clock does not advance. The overflow: a particle at the largest finite
/// coordinate, given a finite speed (1e36 m/s) whose square overflows `f32`. Since a kick
/// counts in the very next substep's CFL condition (docs/stability.md), the step would be zero
/// long; it is refused before it runs, naming the particle. (Before, the kick was taken one
/// step late and the integration itself overflowed; the integration's own guard is now a
/// safety net that finite speeds and accelerations under the CFL and force conditions cannot
/// reach.)
#[test]
fn integration_overflow_leaves_state_unchanged() {
    let id = ParticleId::from_raw(21);
    let mut w = small_world();
    for _ in 0..5 {
        w.substep(1e-3).expect("step");
    }
    w.set_position(id, Vector::new(f32::MAX, 0.1, 0.1))
        .expect("live id");
    w.set_velocity(id, Vector::new(1e36, 0.0, 0.0))
        .expect("live id");
    let before = state(&w);
    let (t0, s0) = (w.time(), w.steps());
    match w.substep(1e-3) {
        Err(SphError::NonFinite { id: got, what, .. }) => {
            println!("NonFinite {{ id: {got}, what: {what:?} }}");
            assert_eq!(got, id, "the error names particle {got}, expected {id}");
        }
        other => panic!("expected NonFinite for particle {id}, got {other:?}"),
    }
    let after = state(&w);
    let changed: Vec<ParticleId> = before
        .iter()
        .filter(|(k, v)| after.get(k) != Some(v))
        .map(|(k, _)| *k)
        .collect();
    assert!(
        changed.is_empty() && after.len() == before.len(),
        "the failed step changed {} particles, e.g. {:?}",
        changed.len(),
        &changed[..changed.len().min(5)]
    );
    assert_eq!(
        (w.time(), w.steps()),
        (t0, s0),
        "the failed step advanced the clock"
    );
}
