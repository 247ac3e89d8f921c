//! Open boundaries (issue 16): a channel with an inflow at one end and an outflow at the other,
//! no walls at either end. Expectations from mass conservation and the uniform flow of a
//! frictionless channel (docs/stability.md, "open boundaries").

use sleepy_sph::prelude::*;

const S: f32 = 0.02;
/// Channel: water `H` deep and `W` wide between x = 0 and x = `L`, fed at `U`.
const H: f32 = 0.1;
const W: f32 = 0.2;
const L: f32 = 1.0;
const U: f32 = 0.5;

struct Channel {
    world: FluidWorld,
    inflow: OpenBoundaryHandle,
    outflow: OpenBoundaryHandle,
}

/// The floor and side walls of a channel from `x0` to `x1` (a box tank's samples without its
/// two end walls), free-slip.
fn channel_walls(world: &mut FluidWorld, x0: f32, x1: f32) {
    let lo = Vector::new(x0, 0.0, -0.5 * W);
    let hi = Vector::new(x1, 3.0 * H, 0.5 * W);
    let points: Vec<Vector> = sleepy_sph::boundary::box_tank_samples(lo, hi, S)
        .into_iter()
        .filter(|p| p.x >= x0 && p.x <= x1)
        .collect();
    world
        .add_boundary(
            BoundarySamples::from_points(points, S),
            Pose::IDENTITY,
            BoundaryOptions::default(),
        )
        .unwrap();
}

/// The channel's walls and domain, without water or openings.
fn channel_world(sleep: SleepMode) -> FluidWorld {
    let mut world = FluidWorld::builder()
        .spacing(S)
        .sleep(sleep)
        .thread_pool(common::pool(2))
        .build()
        .unwrap();
    // the walls run a buffer and more past each opening; water that spilled over an end would
    // leave the domain and be counted
    channel_walls(&mut world, -0.3, L + 0.3);
    world
        .set_domain(Some(sleepy_sph::Domain::new(
            Vector::new(-0.4, -0.2, -0.2),
            Vector::new(L + 0.4, 1.0, 0.2),
        )))
        .unwrap();
    world
}

fn channel(sleep: SleepMode) -> Channel {
    let mut world = channel_world(sleep);
    world
        .add_block_with_velocity(
            Vector::new(0.0, 0.0, -0.5 * W),
            Vector::new(L, H, 0.5 * W),
            Vector::new(U, 0.0, 0.0),
        )
        .unwrap();
    let inflow = world
        .add_open_boundary(
            OpenBoundaryBuilder::inflow(Vector::new(0.0, 0.5 * H, 0.0), Vector::new(U, 0.0, 0.0))
                .half_extents(0.5 * W, 0.5 * H)
                .build(),
        )
        .unwrap();
    let outflow = world
        .add_open_boundary(
            OpenBoundaryBuilder::outflow(Vector::new(L, H, 0.0), Vector::X)
                .half_extents(0.5 * W, H)
                .build(),
        )
        .unwrap();
    Channel {
        world,
        inflow,
        outflow,
    }
}

mod common;

/// Particles between the openings, and the mean x-velocity and mass-based depth of those in
/// the middle fifth of the channel.
fn section(world: &FluidWorld) -> (usize, f32, f32) {
    let (mut n, mut n_mid, mut u) = (0usize, 0usize, 0.0f32);
    for p in world.particles() {
        if p.position.x > 0.0 && p.position.x < L {
            n += 1;
        }
        if (p.position.x - 0.5 * L).abs() < 0.1 * L {
            n_mid += 1;
            u += p.velocity.x;
        }
    }
    let depth = n_mid as f32 * S * S * S / (0.2 * L * W);
    (n, u / n_mid.max(1) as f32, depth)
}

/// One sample of the channel: (time, inflow added, outflow removed, particles between the
/// openings, mid-channel velocity, mid-channel depth).
type Sample = (f64, u64, u64, usize, f32, f32);

/// Runs the channel to `t_end`, returning a [`Sample`] every 0.1 s and the largest speed seen.
fn run(c: &mut Channel, t_end: f64) -> (Vec<Sample>, f32) {
    let mut out = Vec::new();
    let mut v_max = 0.0f32;
    while c.world.time() < t_end - 1e-9 {
        let r = c.world.step_frame(0.1).unwrap();
        assert!(!r.reached_substep_cap);
        assert_eq!(r.escaped, 0, "water left other than through the outflow");
        let ci = c.world.open_boundary_counts(c.inflow).unwrap();
        let co = c.world.open_boundary_counts(c.outflow).unwrap();
        let (n, u, d) = section(&c.world);
        for p in c.world.particles() {
            assert!(p.position.is_finite() && p.velocity.is_finite());
            v_max = v_max.max(p.velocity.length());
        }
        out.push((c.world.time(), ci.added, co.removed, n, u, d));
    }
    (out, v_max)
}

/// The channel's expectations over 3 s (docs/stability.md): the inflow's count is the exact
/// mass rate; from 1.5 s mass in = mass out within two layers; the middle section keeps the
/// inflow's speed within 5 % and depth within 10 %; nothing spills, nothing speeds up past 2 U.
fn check_channel(sleep: SleepMode) {
    let mut c = channel(sleep);
    let layer = (W / S).round() as u64 * (H / S).round() as u64;
    let added0 = c.world.open_boundary_counts(c.inflow).unwrap().added;
    let (rows, v_max) = run(&mut c, 3.0);
    for r in &rows {
        eprintln!(
            "t {:.1}  added {}  removed {}  in channel {}  u_mid {:.3}  depth_mid {:.4}",
            r.0, r.1, r.2, r.3, r.4, r.5
        );
    }
    eprintln!("largest speed {v_max:.3} m/s");
    // the inflow's rate is exact: a layer of 50 particles every spacing the buffer advances
    let (t_end, added_end) = (rows.last().unwrap().0, rows.last().unwrap().1);
    let expected = (U as f64 * t_end / S as f64) * layer as f64;
    assert!(
        ((added_end - added0) as f64 - expected).abs() <= layer as f64,
        "inflow added {} particles in {t_end} s, mass rate rho U A predicts {expected:.0}",
        added_end - added0
    );
    // steady state from 1.5 s: mass in = mass out over the window, up to the granularity of a
    // layer at each end (what the openings hold varies by up to one layer each)
    let a = rows.iter().find(|r| r.0 >= 1.5 - 1e-9).unwrap();
    let b = rows.last().unwrap();
    let (m_in, m_out) = ((b.1 - a.1) as i64, (b.2 - a.2) as i64);
    eprintln!("window 1.5..3 s: in {m_in}, out {m_out}");
    assert!(
        (m_in - m_out).abs() <= 2 * layer as i64,
        "mass in {m_in} and out {m_out} particles over 1.5..3 s differ by more than two layers"
    );
    assert!(m_in > 0 && m_out > 0);
    // uniform flow between the openings: the mean speed and depth of the middle section stay at
    // the inflow's (a frictionless channel has no cause to change them)
    for r in rows.iter().filter(|r| r.0 >= 1.5 - 1e-9) {
        assert!(
            (r.4 - U).abs() <= 0.05 * U,
            "mid-channel velocity {:.3} at t {:.1}, inflow {U}",
            r.4,
            r.0
        );
        assert!(
            (r.5 - H).abs() <= 0.1 * H,
            "mid-channel depth {:.4} at t {:.1}, inflow {H}",
            r.5,
            r.0
        );
    }
    assert!(v_max < 2.0 * U, "largest speed {v_max}");
}

#[test]
fn extreme_open_channel_mass_balance() {
    check_channel(SleepMode::Off);
}

/// With sleeping on, the moving water stays awake and the channel behaves the same.
#[test]
fn extreme_open_channel_sleeping() {
    check_channel(SleepMode::Adaptive(AdaptiveSleep::default()));
}

/// A snapshot restores the inflow's phase and both counts: a run restored at 0.5 s into a world
/// built the same way takes bit-identical steps to the one that went on.
#[test]
fn determinism_open_channel_restore() {
    let mut a = channel(SleepMode::Off);
    a.world.step_frame(0.5).unwrap();
    let snap = a.world.snapshot();
    let mut b = channel(SleepMode::Off);
    b.world.restore(&snap).unwrap();
    for _ in 0..3 {
        a.world.step_frame(0.1).unwrap();
        b.world.step_frame(0.1).unwrap();
    }
    for h in [a.inflow, a.outflow] {
        assert_eq!(
            a.world.open_boundary_counts(h),
            b.world.open_boundary_counts(h)
        );
    }
    let pa: Vec<_> = a.world.particles().collect();
    let pb: Vec<_> = b.world.particles().collect();
    assert_eq!(pa.len(), pb.len());
    for (x, y) in pa.iter().zip(&pb) {
        assert_eq!(x.id, y.id);
        assert_eq!(
            x.position.to_array().map(f32::to_bits),
            y.position.to_array().map(f32::to_bits)
        );
        assert_eq!(
            x.velocity.to_array().map(f32::to_bits),
            y.velocity.to_array().map(f32::to_bits)
        );
    }
    // a world without the open boundaries refuses the snapshot, naming the field
    let mut plain = channel_world(SleepMode::Off);
    let err = plain.restore(&snap).unwrap_err().to_string();
    assert!(err.contains("snapshot.open"), "{err}");
}

/// Bad open boundaries are refused with the field named, and add nothing.
#[test]
fn extreme_open_boundary_bad_input() {
    let mut world = FluidWorld::builder().spacing(S).build().unwrap();
    let c = Vector::new(0.0, 0.05, 0.0);
    let cases: Vec<(OpenBoundary, &str)> = vec![
        (
            OpenBoundaryBuilder::inflow(c, Vector::ZERO).build(),
            "velocity",
        ),
        (
            OpenBoundaryBuilder::inflow(c, Vector::new(f32::NAN, 0.0, 0.0)).build(),
            "velocity",
        ),
        (
            OpenBoundaryBuilder::inflow(Vector::new(f32::INFINITY, 0.0, 0.0), Vector::X).build(),
            "center",
        ),
        (
            OpenBoundaryBuilder::outflow(c, Vector::ZERO).build(),
            "direction",
        ),
        (
            OpenBoundaryBuilder::inflow(c, Vector::X)
                .half_extents(0.0, 0.05)
                .build(),
            "half_width",
        ),
        (
            OpenBoundaryBuilder::inflow(c, Vector::X)
                .half_extents(0.05, f32::NAN)
                .build(),
            "half_height",
        ),
        (
            OpenBoundaryBuilder::inflow(c, Vector::X)
                .up(Vector::X)
                .build(),
            "up",
        ),
        (
            OpenBoundaryBuilder::outflow(c, Vector::X)
                .depth(0.5 * S)
                .build(),
            "depth",
        ),
    ];
    for (b, field) in cases {
        let err = world.add_open_boundary(b).unwrap_err().to_string();
        assert!(
            err.contains(&format!("open_boundary.{field}")),
            "{field}: {err}"
        );
        assert_eq!(world.num_particles(), 0);
    }
    // a vertical inflow (a tap) gets the +x axis as its height
    let tap = OpenBoundaryBuilder::inflow(c, Vector::new(0.0, -1.0, 0.0)).build();
    assert_eq!(tap.up, Vector::X);
    let h = world.add_open_boundary(tap).unwrap();
    assert!(world.num_particles() > 0);
    world.remove_open_boundary(h).unwrap();
    assert!(world.open_boundary(h).is_none());
    assert!(world.remove_open_boundary(h).is_err());
}

/// `scenes/channel.toml` (the same channel in a scene file, `[[inflow]]` and `[[outflow]]`):
/// over its 3 s the `inflow` and `outflow` columns balance from 1.5 s within two layers,
/// nothing escapes, and the inflow adds exactly its mass rate.
#[test]
fn extreme_open_channel_scene() {
    use sleepy_sph::scene::{Scene, SceneRunner};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/channel.toml");
    let scene = Scene::load(&path).expect("valid scene");
    let mut runner = SceneRunner::new(scene).expect("built");
    let layer = (W / S).round() as u64 * (H / S).round() as u64;
    let (mut added, mut removed, mut window) = (0u64, 0u64, (0u64, 0u64));
    while !runner.is_finished() {
        let r = runner.step_frame().expect("step");
        assert_eq!(
            r.escaped, 0,
            "water left other than through the outflow at t {}",
            r.time
        );
        added += r.inflow;
        removed += r.outflow;
        if r.time > 1.5 + 1e-6 {
            window.0 += r.inflow;
            window.1 += r.outflow;
        }
    }
    let t = runner.fluid().time();
    eprintln!(
        "scene: added {added}, removed {removed}; from 1.5 s in {} out {}",
        window.0, window.1
    );
    let expected = U as f64 * t / S as f64 * layer as f64;
    assert!(
        (added as f64 - expected).abs() <= layer as f64,
        "added {added}, rate predicts {expected:.0}"
    );
    assert!(
        (window.0 as i64 - window.1 as i64).abs() <= 2 * layer as i64,
        "in {} and out {} over 1.5..3 s differ by more than two layers",
        window.0,
        window.1
    );
    // a bad opening is refused naming its table
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("half_height = 0.05", "half_height = -1.0");
    let err = Scene::parse(&text, "channel.toml").unwrap_err().to_string();
    assert!(err.contains("inflow[0].half_height"), "{err}");
}
