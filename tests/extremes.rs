//! Behaviour at the extremes (issue 16; the table is docs/stability.md): a fixed time step, the
//! CFL condition seeing kicks, new particles and a conveyor's surface speed in the substep they
//! happen, particles that leave the domain, sleep thresholds at zero and at 1e30, an empty world
//! and a single particle. Every case: no NaN or infinity, no panic, and either a bounded
//! simulation (stated per test) or a clear error naming the field.

use sleepy_sph::boundary::box_tank_boundary;
use sleepy_sph::math::{Pose, Vector};
use sleepy_sph::{
    AdaptiveSleep, BoundaryMotion, BoundaryOptions, Domain, DtLimit, FluidWorld, PaperSleep,
    SleepMode, SolverParams, SpeedOfSound, SphError, StepStats,
};

const S: f32 = 0.02;
const C: f32 = 20.0;

fn world(solver: SolverParams, sleep: SleepMode) -> FluidWorld {
    FluidWorld::builder()
        .spacing(S)
        .speed_of_sound(SpeedOfSound::Fixed(C))
        .solver(solver)
        .sleep(sleep)
        .build()
        .expect("valid parameters")
}

/// A small dam break: a 0.2 m cube of water in the corner of a 0.6 × 0.4 × 0.2 m tank.
fn dam(solver: SolverParams, sleep: SleepMode) -> FluidWorld {
    let mut w = world(solver, sleep);
    w.add_box_tank(
        Vector::ZERO,
        Vector::new(0.6, 0.4, 0.2),
        BoundaryOptions::default(),
    )
    .expect("tank");
    w.add_block(Vector::ZERO, Vector::splat(0.2))
        .expect("block");
    w
}

/// The acoustic CFL limit `cfl_factor h / c_s`.
fn acoustic_cfl(w: &FluidWorld) -> f32 {
    w.solver_params().cfl_factor * w.kernel().h() / C
}

fn all_finite(w: &FluidWorld) -> bool {
    w.particles()
        .all(|p| p.position.is_finite() && p.velocity.is_finite() && p.density.is_finite())
}

/// A fixed step at half the acoustic CFL limit: every substep of a dam break takes it exactly
/// (`DtLimit::Fixed`) while the flow is slow enough, and the run stays bounded (density error
/// below 3 %, speeds below the free-fall speed from the block's height twice over).
#[test]
fn extreme_fixed_dt_taken() {
    let probe = dam(SolverParams::default(), SleepMode::Off);
    let fixed = 0.5 * acoustic_cfl(&probe);
    let mut w = dam(
        SolverParams {
            fixed_dt: Some(fixed),
            ..Default::default()
        },
        SleepMode::Off,
    );
    let mut taken = 0;
    for _ in 0..400 {
        let s = w.substep(1.0).expect("step");
        if s.dt_limit == DtLimit::Fixed {
            assert_eq!(s.dt, fixed);
            assert!(!s.fixed_dt_clamped);
            taken += 1;
        } else {
            assert!(
                s.fixed_dt_clamped,
                "{:?} without the clamp flag",
                s.dt_limit
            );
            assert!(s.dt < fixed);
        }
    }
    let err = w.density_error();
    let v_max = w
        .particles()
        .map(|p| p.velocity.length())
        .fold(0.0, f32::max);
    println!(
        "fixed dt {fixed:.3e} s: taken in {taken} of 400 substeps; density error mean {:.4} \
         max {:.4}; max speed {v_max:.3} m/s",
        err.mean, err.max
    );
    assert_eq!(taken, 400, "half the acoustic limit is always stable here");
    assert!(all_finite(&w));
    assert!(err.max < 0.03, "density error {err:?}");
    assert!(v_max < 2.0 * (2.0 * 9.81f32 * 0.2).sqrt());
}

/// A fixed step between the stable limit and ten times the acoustic limit is clamped to the
/// stable step (the substep reports the condition and the clamp), so the run stays as stable
/// as the adaptive one; more than ten times is refused by the first substep, naming
/// `solver.fixed_dt`, before anything moves. Non-finite and negative values are refused when
/// the world is built.
#[test]
fn extreme_fixed_dt_clamped_or_refused() {
    let probe = dam(SolverParams::default(), SleepMode::Off);
    let cfl = acoustic_cfl(&probe);
    // clamped: 3 times the acoustic limit
    let mut w = dam(
        SolverParams {
            fixed_dt: Some(3.0 * cfl),
            ..Default::default()
        },
        SleepMode::Off,
    );
    let mut clamped = 0;
    for _ in 0..200 {
        let s = w.substep(1.0).expect("step");
        assert!(
            s.dt <= cfl * (1.0 + 1e-6),
            "dt {} over the CFL limit {cfl}",
            s.dt
        );
        clamped += s.fixed_dt_clamped as usize;
    }
    assert_eq!(clamped, 200, "every substep clamped");
    assert!(all_finite(&w));
    assert!(w.density_error().max < 0.03);
    // refused: 10.5 times
    let mut w = dam(
        SolverParams {
            fixed_dt: Some(10.5 * cfl),
            ..Default::default()
        },
        SleepMode::Off,
    );
    let before: Vec<Vector> = w.particles().map(|p| p.position).collect();
    let e = w
        .substep(1.0)
        .expect_err("a fixed dt 10.5 times the CFL limit");
    println!("{e}");
    assert!(
        matches!(&e, SphError::InvalidParameter { field, .. } if field == "solver.fixed_dt"),
        "{e:?}"
    );
    let after: Vec<Vector> = w.particles().map(|p| p.position).collect();
    assert_eq!(before, after, "nothing moved");
    assert_eq!(w.time(), 0.0);
    for bad in [0.0, -1e-4, f32::NAN, f32::INFINITY] {
        let r = FluidWorld::builder()
            .solver(SolverParams {
                fixed_dt: Some(bad),
                ..Default::default()
            })
            .build();
        let e = r.err().unwrap_or_else(|| panic!("fixed_dt {bad} accepted"));
        assert!(e.to_string().contains("solver.fixed_dt"), "{e}");
    }
}

/// The CFL condition is taken in the substep a speed appears, not one step late: a particle
/// kicked to 20 m/s, particles added at 20 m/s, and a static floor whose surface moves at
/// 20 m/s (a conveyor) each limit the very next substep to `cfl h / (c_s + 20)`, and the
/// conveyor every substep after it too (before, its speed counted only in the first substep
/// after the boundary was built).
#[test]
fn extreme_cfl_sees_new_speeds() {
    let fast = 20.0;
    let limit = |w: &FluidWorld| w.solver_params().cfl_factor * w.kernel().h() / (C + fast);
    let check = |s: &StepStats, lim: f32, what: &str| {
        assert!(
            s.dt <= lim * (1.0 + 1e-6),
            "{what}: dt {:.3e} s over the CFL limit {lim:.3e} s with the new speed ({:?})",
            s.dt,
            s.dt_limit
        );
    };
    // a kick
    let mut w = world(SolverParams::default(), SleepMode::Off);
    let ids = w
        .add_block(Vector::ZERO, Vector::splat(0.1))
        .expect("block");
    w.substep(1.0).expect("step");
    w.set_velocity(ids.get(0).unwrap(), Vector::new(fast, 0.0, 0.0))
        .expect("id");
    let s = w.substep(1.0).expect("step");
    check(&s, limit(&w), "kick");
    // added particles
    let mut w = world(SolverParams::default(), SleepMode::Off);
    w.add_block(Vector::ZERO, Vector::splat(0.1))
        .expect("block");
    w.substep(1.0).expect("step");
    w.add_particles(&[Vector::new(1.0, 1.0, 1.0)], |_| {
        Vector::new(0.0, -fast, 0.0)
    })
    .expect("added");
    let s = w.substep(1.0).expect("step");
    check(&s, limit(&w), "added particle");
    // a conveyor: static samples with a surface velocity, under a slow block
    let mut w = world(SolverParams::default(), SleepMode::Off);
    let floor = box_tank_boundary(Vector::new(-0.1, 0.0, -0.1), Vector::new(0.3, 0.2, 0.3), S);
    let motion = BoundaryMotion {
        linvel: Vector::new(fast, 0.0, 0.0),
        ..BoundaryMotion::at_rest(Pose::IDENTITY)
    };
    w.add_boundary_with_motion(floor, motion, BoundaryOptions::default())
        .expect("conveyor");
    w.add_block(Vector::ZERO, Vector::splat(0.1))
        .expect("block");
    for k in 0..20 {
        let s = w.substep(1.0).expect("step");
        check(&s, limit(&w), &format!("conveyor, substep {k}"));
    }
}

/// Particles that leave the domain are removed at the end of the substep and counted
/// (`StepStats::escaped`, `FluidWorld::escaped`), never silently: a block of water dropped
/// beside the domain's floor level falls out of it. Bounded: the time step stays at the
/// block's own (the fallen particles no longer set it), and every particle left is inside.
#[test]
fn extreme_escaping_particles_removed() {
    let domain = Domain::new(Vector::new(-1.0, -0.5, -1.0), Vector::new(1.0, 1.0, 1.0));
    let mut w = world(
        SolverParams {
            domain: Some(domain),
            ..Default::default()
        },
        SleepMode::Off,
    );
    w.add_block(Vector::ZERO, Vector::splat(0.1))
        .expect("block");
    let n0 = w.num_particles();
    let (mut escaped, mut t_first) = (0usize, None);
    while w.time() < 0.6 {
        let s = w.step_frame(0.01).expect("frame");
        let _ = s;
        if w.escaped() > 0 && t_first.is_none() {
            t_first = Some(w.time());
        }
        escaped = w.escaped() as usize;
    }
    println!(
        "{n0} particles, {escaped} escaped (first at {t_first:?} s), {} left",
        w.num_particles()
    );
    // free fall to y = -0.5 from at most 0.1 m: t = sqrt(2 * 0.6 / g) = 0.35 s
    assert_eq!(escaped, n0, "the whole block falls out within 0.6 s");
    assert_eq!(w.num_particles(), 0);
    let t = t_first.expect("escaped");
    assert!((0.25..0.4).contains(&t), "first escape at {t} s");
    assert!(w.particles().all(|p| domain.contains(p.position)));
    // a step's count: the substeps' escaped sum to the total
    let mut w = world(
        SolverParams {
            domain: Some(domain),
            ..Default::default()
        },
        SleepMode::Off,
    );
    w.add_block(Vector::ZERO, Vector::splat(0.1))
        .expect("block");
    let mut sum = 0;
    while w.time() < 0.6 {
        sum += w.substep(1.0).expect("step").escaped;
    }
    assert_eq!(sum as u64, w.escaped());
    assert_eq!(sum, n0);
    // bad domains are refused naming the field, and change nothing
    for bad in [
        Domain::new(Vector::ONE, Vector::ZERO),
        Domain::new(Vector::ZERO, Vector::new(1.0, f32::INFINITY, 1.0)),
    ] {
        let e = w.set_domain(Some(bad)).expect_err("bad domain");
        assert!(e.to_string().contains("solver.domain"), "{e}");
        assert_eq!(w.solver_params().domain, Some(domain));
    }
}

/// Sleep thresholds at the extremes. At zero nothing sleeps (adaptive: every speed is at
/// least a zero wake speed); at 1e30 everything sleeps at once (paper mode: no particle reaches
/// any threshold, so a dam break at t = 0 is frozen after its first classification and stays
/// still and finite); infinity is refused naming the field.
#[test]
fn extreme_sleep_thresholds() {
    let zero = AdaptiveSleep {
        wake_speed: 0.0,
        sleep_speed: 0.0,
        pressure_change: 0.0,
        surface_change: 0.0,
        density_loss: 0.0,
        time_until_sleep: 0.0,
        sleep_acceleration: 0.0,
        flood_speed: 0.0,
    };
    let mut w = dam(SolverParams::default(), SleepMode::Adaptive(zero));
    let n = w.num_particles();
    for _ in 0..300 {
        let s = w.substep(1.0).expect("step");
        assert_eq!(s.awake, n, "zero thresholds: nothing may sleep");
    }
    assert!(all_finite(&w));

    let huge = PaperSleep {
        energy: 1e30,
        pressure: 1e30,
        surface_distance: 1e30,
        flood_energy: 1e30,
    };
    let mut w = dam(SolverParams::default(), SleepMode::Paper(huge));
    w.substep(1.0).expect("first step: densities");
    let s = w.substep(1.0).expect("second step classifies");
    assert_eq!(s.asleep, n, "1e30 thresholds: everything asleep at once");
    let before: Vec<Vector> = w.particles().map(|p| p.position).collect();
    for _ in 0..100 {
        let s = w.substep(1.0).expect("step");
        assert_eq!(s.processed, 0);
    }
    let after: Vec<Vector> = w.particles().map(|p| p.position).collect();
    assert_eq!(before, after, "frozen and still");
    assert!(all_finite(&w));

    let inf = PaperSleep {
        pressure: f32::INFINITY,
        ..PaperSleep::default()
    };
    let e = FluidWorld::builder()
        .sleep(SleepMode::Paper(inf))
        .build()
        .expect_err("infinite threshold refused");
    assert!(e.to_string().contains("sleep.paper.pressure"), "{e}");
    let inf = AdaptiveSleep {
        time_until_sleep: f32::INFINITY,
        ..AdaptiveSleep::default()
    };
    let e = FluidWorld::builder()
        .sleep(SleepMode::Adaptive(inf))
        .build()
        .expect_err("infinite threshold refused");
    assert!(
        e.to_string().contains("sleep.adaptive.time_until_sleep"),
        "{e}"
    );
}

/// An empty world steps (time advances by each substep's step, nothing else happens); a single particle
/// in free fall follows `v = g t` and `y = y0 - g t^2 / 2` (analytic) within 0.1 % after 0.5 s
/// (symplectic Euler's error, `g t dt / 2`, is 0.05 % of `g t^2 / 2` at the default `max_dt`).
#[test]
fn extreme_empty_and_single() {
    let mut w = world(
        SolverParams::default(),
        SleepMode::Adaptive(AdaptiveSleep::default()),
    );
    let mut t = 0.0f64;
    for _ in 0..10 {
        let s = w.substep(1.0).expect("empty step");
        assert_eq!(s.processed, 0);
        assert!(s.dt > 0.0 && s.dt.is_finite());
        t += s.dt as f64;
    }
    assert_eq!(w.time(), t);

    let mut w = world(SolverParams::default(), SleepMode::Off);
    let y0 = 1.0f32;
    let ids = w
        .add_particles(&[Vector::new(0.0, y0, 0.0)], |_| Vector::ZERO)
        .expect("one particle");
    while w.time() < 0.5 {
        w.step_frame(0.5 - w.time() as f32).expect("frame");
    }
    let t = w.time() as f32;
    let p = w.particle(ids.get(0).unwrap()).expect("live");
    let (v_exact, drop_exact) = (9.81 * t, 0.5 * 9.81 * t * t);
    println!(
        "single particle at t = {t}: v {:?} (exact {v_exact}), fell {} (exact {drop_exact})",
        p.velocity,
        y0 - p.position.y
    );
    assert!((-p.velocity.y - v_exact).abs() <= 1e-3 * v_exact);
    assert!(((y0 - p.position.y) - drop_exact).abs() <= 1e-3 * drop_exact);
    assert_eq!(p.velocity.x, 0.0);
}

/// A scene file gives its domain by both corners or by neither (then it is derived from the
/// scene and contains every tank, block and collider with a margin); one corner alone is
/// refused naming the missing one.
#[test]
fn extreme_scene_domain() {
    use sleepy_sph::scene::Scene;
    let base = "[fluid]\nspacing = 0.05\n[[tank]]\nmin = [0, 0, 0]\nmax = [1, 1, 0.5]\n\
                [[block]]\nmin = [0, 0, 0]\nmax = [0.4, 0.6, 0.5]\n";
    let s = Scene::parse(base, "inline.toml").expect("scene");
    let built = s.build().expect("builds");
    let d = built.fluid.solver_params().domain.expect("derived domain");
    println!("derived domain {d:?}");
    // the tank and its colliders, grown by half the largest extent (the colliders' box), and
    // upwards (against gravity) by two extents more
    assert!(d.min.cmple(Vector::new(-0.5, -0.5, -0.5)).all(), "{d:?}");
    assert!(d.max.cmpge(Vector::new(1.5, 3.5, 1.0)).all(), "{d:?}");
    assert!(
        d.min.y > -1.5,
        "{d:?}: only upwards the box reaches further"
    );
    let text = format!("{base}[solver]\ndomain_min = [-1, -1, -1]\n");
    let e = Scene::parse(&text, "inline.toml").expect_err("one corner");
    assert!(e.to_string().contains("solver.domain_max"), "{e}");
    let text = format!("{base}[solver]\ndomain_min = [1, 1, 1]\ndomain_max = [0, 2, 2]\n");
    let e = Scene::parse(&text, "inline.toml").expect_err("min above max");
    assert!(e.to_string().contains("solver.domain"), "{e}");
    let text = format!("{base}[solver]\ndomain_min = [-2, -2, -2]\ndomain_max = [3, 3, 3]\n");
    let s = Scene::parse(&text, "inline.toml").expect("scene");
    let built = s.build().expect("builds");
    assert_eq!(
        built.fluid.solver_params().domain,
        Some(Domain::new(Vector::splat(-2.0), Vector::splat(3.0)))
    );
}

/// Runs the small dam break for `t_end` s; returns the largest density error and speed seen
/// (sampled every substep) or the step's error.
fn run_dam(solver: SolverParams, c: f32, t_end: f64) -> Result<DamRun, SphError> {
    let mut w = FluidWorld::builder()
        .spacing(S)
        .speed_of_sound(SpeedOfSound::Fixed(c))
        .solver(solver)
        .build()
        .expect("valid parameters");
    w.add_box_tank(
        Vector::ZERO,
        Vector::new(0.6, 0.4, 0.2),
        BoundaryOptions::default(),
    )
    .expect("tank");
    w.add_block(Vector::ZERO, Vector::splat(0.2))
        .expect("block");
    let mut r = DamRun::default();
    while w.time() < t_end {
        let s = w.substep(1.0)?;
        let e = w.density_error();
        r.mean_err = r.mean_err.max(e.mean);
        r.max_err = r.max_err.max(e.max);
        r.speed = r.speed.max(s.max_speed);
        assert!(all_finite(&w), "a step left a non-finite value unreported");
        if r.speed > 100.0 {
            break;
        }
    }
    r.steps = w.steps();
    Ok(r)
}

/// What [`run_dam`] saw over the run.
#[derive(Debug, Default, Clone, Copy)]
struct DamRun {
    /// Largest mean density error (`DensityError::mean`) of any substep.
    mean_err: f32,
    /// Largest density error of any particle in any substep.
    max_err: f32,
    /// Largest speed, m/s.
    speed: f32,
    steps: u64,
}

/// CFL factors from 0.05 to 1.0 on the small dam break (0.5 s, c_s = 20 m/s): each run either
/// stays bounded or is reported (a `NonFinite` error or the bound exceeded), never NaN silently.
/// Bounded: mean density error below 2 % and speed below 3 `sqrt(2 g H)` = 5.9 m/s (Ritter's
/// front runs at `2 sqrt(g H)` = 2.8 m/s; a splash off the far wall is faster). The default
/// (0.4) and everything below it must be bounded; docs/stability.md gives this test's table.
#[test]
fn extreme_cfl_factors() {
    let v_free = (2.0 * 9.81f32 * 0.2).sqrt();
    for cfl in [0.05f32, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0] {
        let r = run_dam(
            SolverParams {
                cfl_factor: cfl,
                ..Default::default()
            },
            C,
            0.5,
        );
        let bounded = matches!(r, Ok(d) if d.mean_err < 0.02 && d.speed < 3.0 * v_free);
        println!("cfl {cfl}: {r:?}, bounded {bounded}");
        if cfl <= SolverParams::default().cfl_factor {
            assert!(bounded, "cfl_factor {cfl} (at or below the default): {r:?}");
        }
    }
}

/// The speed of sound from 2 to 100 times the free-fall speed `sqrt(2 g H)` (1.98 m/s) on the
/// small dam break (0.3 s): no NaN at any ratio, speeds below 3 `sqrt(2 g H)`, and the mean
/// density error falls as the ratio grows, as WCSPH's compressibility `(v / c_s)^2` says: at
/// ten times (the usual choice, about 1 % compression expected) at most 1.5 %.
#[test]
fn extreme_speed_of_sound() {
    let v_free = (2.0 * 9.81f32 * 0.2).sqrt();
    let mut last = f32::INFINITY;
    for ratio in [2.0f32, 5.0, 10.0, 20.0, 50.0, 100.0] {
        let c = ratio * v_free;
        let r = run_dam(SolverParams::default(), c, 0.3).expect("stable");
        println!("c_s = {ratio} x free fall ({c:.1} m/s): {r:?}");
        assert!(r.speed < 3.0 * v_free, "speed {} at c_s {c}", r.speed);
        assert!(
            r.mean_err <= last * 1.05,
            "mean density error grew with c_s: {} after {last}",
            r.mean_err
        );
        if ratio == 10.0 {
            assert!(r.mean_err <= 0.015, "{r:?} at c_s = 10 x free fall");
        }
        last = r.mean_err;
    }
}

/// An emitter and a drain running for 10⁶ emissions keep the world's memory flat: ids grow
/// without bound (they are `u32`, never reused; after 2³² − 1 of them `add_particles` refuses
/// with an error naming `positions`), but the id map keeps only the window from the oldest live
/// particle to the newest. Emission: 1000 particles a cycle in a layer above a pool, one
/// substep, then the 1000 oldest removed, for 1000 cycles. Bound: the world's own arrays
/// (`FluidWorld::heap_bytes`) after the last cycle at most 10 % above their size after the
/// tenth (measured: equal). Before, the id map held one entry per id ever issued, 4 MB here.
#[test]
fn extreme_emitter_memory_flat() {
    use sleepy_sph::ParticleId;
    use std::collections::VecDeque;
    let mut w = world(SolverParams::default(), SleepMode::Off);
    let layer: Vec<Vector> = (0..1000)
        .map(|k| {
            let (i, j) = (k % 40, k / 40);
            Vector::new(i as f32 * S, 0.0, j as f32 * S)
        })
        .collect();
    let mut live: VecDeque<ParticleId> = VecDeque::new();
    let mut after_ten = 0;
    for cycle in 0..1000 {
        let ids = w.add_particles(&layer, |_| Vector::ZERO).expect("emit");
        live.extend(ids);
        w.substep(1e-4).expect("step");
        if live.len() > 2000 {
            let old: Vec<ParticleId> = live.drain(..1000).collect();
            w.remove_particles(&old).expect("drain");
        }
        if cycle == 9 {
            after_ten = w.heap_bytes();
        }
    }
    let last = w.heap_bytes();
    let newest = *live.back().expect("live");
    println!(
        "after 10 cycles {after_ten} B, after 1000 ({} ids issued) {last} B, {} live",
        newest.index() + 1,
        w.num_particles()
    );
    assert_eq!(newest.index(), 999_999);
    assert!(
        last as f64 <= 1.1 * after_ten as f64,
        "memory grew from {after_ten} B to {last} B over 10^6 emissions"
    );
    // the live particles are all found, the drained ones are not
    assert!(live.iter().all(|&id| w.particle(id).is_some()));
    assert!(w.particle(ParticleId::from_raw(0)).is_none());
}

/// After the last id is issued, `add_particles` refuses, naming `positions`, and adds nothing.
/// The world is brought to the end of its ids through a snapshot whose id window starts just
/// below `u32::MAX`.
#[test]
fn extreme_ids_exhausted() {
    let mut w = world(SolverParams::default(), SleepMode::Off);
    let snap = w.snapshot();
    let mut json = serde_json::to_value(&snap).expect("snapshot serialises");
    json["id_base"] = serde_json::json!(u32::MAX - 5);
    let snap: sleepy_sph::world::FluidSnapshot =
        serde_json::from_value(json).expect("snapshot reads");
    w.restore(&snap).expect("restores");
    let five: Vec<Vector> = (0..5)
        .map(|k| Vector::new(k as f32 * S, 0.0, 0.0))
        .collect();
    let ids = w
        .add_particles(&five, |_| Vector::ZERO)
        .expect("the last five ids");
    assert_eq!(ids.clone().next_back().unwrap().index(), u32::MAX - 1);
    let e = w
        .add_particles(&[Vector::new(0.0, 1.0, 0.0)], |_| Vector::ZERO)
        .expect_err("no id left");
    println!("{e}");
    assert!(e.to_string().contains("positions"), "{e}");
    assert_eq!(w.num_particles(), 5);
}

/// Thresholds where the particles are do not make states flicker: in a pool settled with
/// damping (15 × 10 × 15 particles), stepped for 2 s undamped, with the default adaptive
/// thresholds and with paper mode's pressure threshold at mid-depth (P = 5 spacings of head in
/// water 10 deep, so a whole layer sits at its threshold), a particle rarely changes state and
/// changes back in the next step (a flip). Statistic and margins from the measured run (AMD
/// EPYC, AVX2): flips per particle-step at most 1e-4 (measured 0 adaptive, 1.6e-5 paper), and
/// no particle flipping in more than 1 % of the steps (measured worst 7 flips in about 4700
/// steps, paper). The adaptive mode's band between `sleep_speed` and `wake_speed` and its
/// timer are its hysteresis; paper mode has none, as printed, and the pressure noise of a
/// settled pool is below one spacing of head.
#[test]
fn extreme_no_flicker() {
    use sleepy_sph::{ParticleId, ParticleState};
    use std::collections::HashMap;
    let modes = [
        ("adaptive", SleepMode::Adaptive(AdaptiveSleep::default())),
        (
            "paper, P at mid-depth",
            SleepMode::Paper(PaperSleep {
                pressure: 5.0,
                ..PaperSleep::default()
            }),
        ),
    ];
    for (name, mode) in modes {
        let mut w = FluidWorld::builder()
            .spacing(S)
            .sleep(mode)
            .build()
            .expect("valid parameters");
        w.add_box_tank(
            Vector::ZERO,
            Vector::new(0.3, 0.4, 0.3),
            BoundaryOptions::default(),
        )
        .expect("tank");
        w.add_block(Vector::ZERO, Vector::new(0.3, 0.2, 0.3))
            .expect("block");
        let ids: Vec<ParticleId> = w.particles().map(|p| p.id).collect();
        while w.time() < 0.5 {
            w.substep(1.0).expect("step");
            for &id in &ids {
                let v = w.particle(id).expect("live").velocity;
                w.set_velocity(id, v * 0.98).expect("live");
            }
        }
        let mut last: HashMap<ParticleId, (ParticleState, ParticleState)> = HashMap::new();
        let mut flips: HashMap<ParticleId, u32> = HashMap::new();
        let (mut total, mut particle_steps, mut steps) = (0u64, 0u64, 0u32);
        let t0 = w.time();
        while w.time() < t0 + 2.0 {
            w.substep(1.0).expect("step");
            steps += 1;
            for p in w.particles() {
                particle_steps += 1;
                let e = last.entry(p.id).or_insert((p.state, p.state));
                if p.state != e.1 && p.state == e.0 {
                    total += 1;
                    *flips.entry(p.id).or_default() += 1;
                }
                *e = (e.1, p.state);
            }
        }
        let worst = flips.values().max().copied().unwrap_or(0);
        let rate = total as f64 / particle_steps as f64;
        println!(
            "{name}: {total} flips in {particle_steps} particle-steps ({rate:.2e}), {} particles \
             flipped, the worst {worst} times in {steps} steps; {:?}",
            flips.len(),
            w.state_counts()
        );
        assert!(rate <= 1e-4, "{name}: {rate:.2e} flips per particle-step");
        assert!(
            worst as f64 <= 0.01 * steps as f64,
            "{name}: a particle flipped {worst} times in {steps} steps"
        );
    }
}

/// A pool 20 x 20 spacings, 12 deep, in a sampled tank, with the block of 8 x 2 x 8 spacings
/// below its surface removed (or never added) before the first step, as a coupled body placed
/// at its waterline removes the water it displaces.
fn pool_with_hole(remove: bool) -> FluidWorld {
    let mut world = FluidWorld::builder()
        .spacing(S)
        .build()
        .expect("valid parameters");
    let inner = Vector::new(20.0, 20.0, 20.0) * S;
    world
        .add_box_tank(Vector::ZERO, inner, BoundaryOptions::default())
        .expect("tank");
    let hole = |q: Vector| q.y > 10.0 && q.x > 6.0 && q.x < 14.0 && q.z > 6.0 && q.z < 14.0;
    let mut points = Vec::new();
    for k in 0..20 {
        for j in 0..12 {
            for i in 0..20 {
                let q = Vector::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5);
                if remove || !hole(q) {
                    points.push(q * S);
                }
            }
        }
    }
    world
        .add_particles(&points, |_| Vector::ZERO)
        .expect("water");
    if remove {
        let ids: Vec<_> = world
            .particles()
            .filter(|p| hole(p.position / S))
            .map(|p| p.id)
            .collect();
        assert_eq!(ids.len(), 128);
        world.remove_particles(&ids).expect("removal");
    }
    world
}

/// Particles removed before the first step (a body placed at its waterline displaces them when
/// it is coupled) wait for the compaction as dead rows 1e18 m away; the automatic speed of sound
/// must not count them. Expectation: the same speed of sound, bit for bit, as the world where
/// those particles were never added, and a first frame as ordinary as that world's (same
/// substep count within one, pressures within 1 %). Before the fix the dead rows made the
/// height 1e18 m: c_s 4e10 m/s, pressures of 1e21 Pa, the frame at the substep cap with
/// dt 2e-13 s.
#[test]
fn extreme_removed_before_first_step() {
    let mut removed = pool_with_hole(true);
    let mut never = pool_with_hole(false);
    let a = removed.step_frame(1.0 / 60.0).expect("frame");
    let b = never.step_frame(1.0 / 60.0).expect("frame");
    let (ca, cb) = (removed.speed_of_sound(), never.speed_of_sound());
    let pmax = |w: &FluidWorld| w.particles().map(|p| p.pressure).fold(0.0f32, f32::max);
    println!(
        "c_s {ca:?} / {cb:?}; substeps {} / {}; max pressure {:.1} / {:.1} Pa",
        a.substeps,
        b.substeps,
        pmax(&removed),
        pmax(&never)
    );
    assert_eq!(ca, cb, "speed of sound");
    assert!(!a.reached_substep_cap && a.substeps.abs_diff(b.substeps) <= 1);
    assert!((pmax(&removed) / pmax(&never) - 1.0).abs() < 0.01);
}

/// A million particles (a block of 100 x 100 x 100 at 1 cm in a tank twice as long), stepping
/// once. Expectation: the substep succeeds, every particle finite and slower than 1 m/s (from
/// rest, one substep of gravity and settling pressure), the mean density error of the fresh
/// lattice (analytic: 0, the lattice is at the rest density) below 1e-4, and the world's arrays within the core's memory budget of 300 bytes
/// per fluid particle (`FluidWorld::heap_bytes`: particles, neighbour lists, grids and
/// boundary samples; the process's resident memory is not measured here, the tests share one
/// process).
#[test]
fn extreme_million_particles() {
    let s = 0.01;
    let mut world = FluidWorld::builder()
        .spacing(s)
        .build()
        .expect("valid parameters");
    world
        .add_box_tank(
            Vector::ZERO,
            Vector::new(2.0, 1.2, 1.0),
            BoundaryOptions::default(),
        )
        .expect("tank");
    world
        .add_block(Vector::ZERO, Vector::new(1.0, 1.0, 1.0))
        .expect("block");
    let n = world.num_particles();
    assert_eq!(n, 1_000_000);
    let stats = world.substep(1e-3).expect("one substep");
    let v_max = world
        .particles()
        .map(|p| {
            assert!(p.position.is_finite() && p.velocity.is_finite());
            p.velocity.length()
        })
        .fold(0.0f32, f32::max);
    let bytes = world.heap_bytes() as f64 / n as f64;
    let err = world.density_error();
    println!(
        "{n} particles, {} boundary samples: one substep of {:.2e} s, v_max {v_max:.4} m/s, \
         mean density error {:.2e}, {bytes:.0} B per particle",
        world.num_boundary_particles(),
        stats.dt,
        err.mean
    );
    assert!(v_max < 1.0, "v_max {v_max}");
    assert!(err.mean < 1e-4, "mean density error {}", err.mean);
    assert!(bytes <= 300.0, "{bytes} B per particle");
}
