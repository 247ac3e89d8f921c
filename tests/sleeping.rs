//! The sleeping strategy (paper §4, Algorithm 2): states, cost that follows the awake set,
//! waking, and no hanging water.

mod common;

use sleepy_sph::math::Vector;
use sleepy_sph::{
    AdaptiveSleep, BoundaryOptions, FluidWorld, PaperSleep, ParticleId, ParticleState, SleepMode,
    SpeedOfSound, StateCounts,
};

/// Velocities are multiplied by this after every settling substep.
const DAMPING: f32 = 0.98;

/// Damps a world for `damp_time` seconds, then steps it until every particle sleeps (at most
/// `max_time` seconds in all). Returns the time at which it was fully asleep.
fn settle_to_sleep(world: &mut FluidWorld, damp_time: f64, max_time: f64) -> f64 {
    let ids: Vec<ParticleId> = world.particles().map(|p| p.id).collect();
    while world.time() < max_time {
        let s = world.substep(1.0).expect("settling step");
        if world.time() < damp_time {
            for &id in &ids {
                let v = world.particle(id).expect("live").velocity;
                world.set_velocity(id, v * DAMPING).expect("live");
            }
        } else if s.asleep == world.num_particles() {
            return world.time();
        }
    }
    panic!(
        "did not fall asleep within {max_time} s: {:?}",
        world.state_counts()
    );
}

fn pool(spacing: f32, size: Vector, depth: f32, sleep: SleepMode) -> FluidWorld {
    let mut world = FluidWorld::builder()
        .spacing(spacing)
        .sleep(sleep)
        .build()
        .expect("valid parameters");
    world
        .add_box_tank(
            Vector::ZERO,
            Vector::new(size.x, size.y, size.z),
            BoundaryOptions::default(),
        )
        .expect("tank");
    world
        .add_block(Vector::ZERO, Vector::new(size.x, depth, size.z))
        .expect("block");
    world
}

fn positions(world: &FluidWorld) -> Vec<(ParticleId, [u32; 3])> {
    let mut v: Vec<(ParticleId, [u32; 3])> = world
        .particles()
        .map(|p| {
            (
                p.id,
                [
                    p.position.x.to_bits(),
                    p.position.y.to_bits(),
                    p.position.z.to_bits(),
                ],
            )
        })
        .collect();
    v.sort_by_key(|p| p.0);
    v
}

/// With every threshold at zero nothing can sleep, and the paper mode must give the trajectory
/// of sleeping off bit for bit (one code path, one switch).
#[test]
fn sleep_off_identical() {
    let run = |sleep: SleepMode| {
        let mut w = FluidWorld::builder()
            .spacing(0.02)
            .speed_of_sound(SpeedOfSound::Fixed(25.0))
            .sleep(sleep)
            .build()
            .expect("valid parameters");
        w.add_box_tank(
            Vector::ZERO,
            Vector::new(0.6, 0.5, 0.2),
            BoundaryOptions::default(),
        )
        .expect("tank");
        w.add_block(Vector::ZERO, Vector::new(0.3, 0.4, 0.2))
            .expect("block");
        let mut rebuilds = 0;
        for _ in 0..200 {
            let s = w.substep(1.0).expect("step");
            rebuilds += s.rebuilt_neighbors as u32;
            if !matches!(sleep, SleepMode::Off) {
                assert_eq!(s.awake, w.num_particles(), "zero thresholds: all awake");
            }
        }
        (positions(&w), rebuilds)
    };
    let (off, r_off) = run(SleepMode::Off);
    let zero = PaperSleep {
        energy: 0.0,
        pressure: 0.0,
        surface_distance: 0.0,
        flood_energy: 0.0,
    };
    let (paper, r_paper) = run(SleepMode::Paper(zero));
    println!(
        "{} particles, 200 substeps, {r_off} / {r_paper} rebuilds",
        off.len()
    );
    assert_eq!(r_off, r_paper);
    let differ = off.iter().zip(&paper).filter(|(a, b)| a != b).count();
    assert_eq!(
        differ, 0,
        "{differ} particles differ between off and zero-threshold paper mode"
    );
}

/// A fully asleep pool stays exactly still for 1000 steps and processes (near) zero particles.
#[test]
fn settled_pool_still() {
    let mut w = pool(
        0.025,
        Vector::new(0.5, 0.4, 0.5),
        0.2,
        SleepMode::Adaptive(AdaptiveSleep::default()),
    );
    let t_sleep = settle_to_sleep(&mut w, 0.5, 6.0);
    println!(
        "{} particles, fully asleep at t = {t_sleep:.3} s",
        w.num_particles()
    );
    let before = positions(&w);
    let mut processed = 0usize;
    for _ in 0..1000 {
        let s = w.substep(1.0).expect("step");
        processed += s.processed;
    }
    let after = positions(&w);
    let moved = before.iter().zip(&after).filter(|(a, b)| a != b).count();
    println!("over 1000 steps: {moved} particles moved, {processed} particle-steps processed");
    assert_eq!(moved, 0, "a sleeping pool must stay exactly still");
    assert_eq!(processed, 0, "a sleeping pool must cost nothing");
}

/// Steps `world` for `duration` s in 0.01 s frames; returns how far each particle fell at most
/// below where it started (m).
fn fall_over(world: &mut FluidWorld, duration: f64) -> Vec<f32> {
    let start = world.time();
    let y0: std::collections::BTreeMap<ParticleId, f32> =
        world.particles().map(|p| (p.id, p.position.y)).collect();
    let mut min_y = y0.clone();
    while world.time() < start + duration {
        world.step_frame(0.01).expect("step");
        for p in world.particles() {
            let m = min_y.get_mut(&p.id).expect("same particles");
            *m = m.min(p.position.y);
        }
    }
    y0.iter().map(|(id, y)| y - min_y[id]).collect()
}

/// A settled column, fully asleep; remove its bottom half: the rest must fall, nothing may stay
/// frozen in the air.
#[test]
fn drain_no_hanging() {
    let s = 0.02;
    let mut w = pool(
        s,
        Vector::new(0.2, 0.6, 0.2),
        0.4,
        SleepMode::Adaptive(AdaptiveSleep::default()),
    );
    let t_sleep = settle_to_sleep(&mut w, 0.5, 6.0);
    let bottom: Vec<ParticleId> = w
        .particles()
        .filter(|p| p.position.y < 0.2)
        .map(|p| p.id)
        .collect();
    let n0 = w.num_particles();
    w.remove_particles(&bottom).expect("ids exist");
    assert_eq!(w.num_particles(), n0 - bottom.len());
    // free fall over the 0.2 m gap takes 0.2 s
    let fell = fall_over(&mut w, 0.4);
    let least = fell.iter().copied().fold(f32::INFINITY, f32::min);
    let frozen = fell.iter().filter(|&&f| f < 0.15).count();
    println!(
        "asleep at {t_sleep:.2} s; removed {} of {n0}; within 0.4 s every remaining particle fell \
         at least {least:.3} m ({frozen} fell less than 0.15 m)",
        bottom.len()
    );
    // the gap under the remaining water is 0.2 m (minus the first layer's half spacing)
    assert_eq!(
        frozen, 0,
        "{frozen} particles did not fall into the drained gap"
    );
}

/// As `drain_no_hanging`, with the bottom half removed in two calls between the same two steps
/// (the second call comes after the first has invalidated the neighbour lists, as a drain that
/// runs after an emitter in the same frame): again every remaining particle must fall into the
/// gap (free fall over 0.2 m takes 0.2 s). Before the fix the second call woke nobody.
#[test]
fn drain_twice_no_hanging() {
    let s = 0.02;
    let mut w = pool(
        s,
        Vector::new(0.2, 0.6, 0.2),
        0.4,
        SleepMode::Adaptive(AdaptiveSleep::default()),
    );
    let t_sleep = settle_to_sleep(&mut w, 0.5, 6.0);
    let band = |w: &FluidWorld, lo: f32, hi: f32| -> Vec<ParticleId> {
        w.particles()
            .filter(|p| p.position.y >= lo && p.position.y < hi)
            .map(|p| p.id)
            .collect()
    };
    let first = band(&w, 0.0, 0.1);
    let second = band(&w, 0.1, 0.2);
    w.remove_particles(&first).expect("ids exist");
    w.remove_particles(&second).expect("ids exist");
    let fell = fall_over(&mut w, 0.4);
    let frozen = fell.iter().filter(|&&f| f < 0.15).count();
    println!(
        "asleep at {t_sleep:.2} s; removed {} + {}; {frozen} of {} fell less than 0.15 m",
        first.len(),
        second.len(),
        fell.len()
    );
    assert_eq!(
        frozen, 0,
        "{frozen} particles did not fall into the drained gap"
    );
}

/// A blob dropped onto the middle of a sleeping pool wakes the region it hits; 0.1 s after the
/// impact at least half of the particles more than 20 spacings from it still sleep; once the
/// motion dies the whole pool sleeps again.
#[test]
fn blob_wakes() {
    let s = 0.025;
    let size = Vector::new(1.25, 0.5, 1.25);
    let mut w = pool(
        s,
        size,
        0.125,
        SleepMode::Adaptive(AdaptiveSleep::default()),
    );
    // with the force-balance test (`sleep_acceleration`) the last particles of this pool
    // fall asleep after about 9.4 s
    let t_sleep = settle_to_sleep(&mut w, 0.5, 16.0);
    let centre = Vector::new(0.5 * size.x, 0.125, 0.5 * size.z);
    let far_ids: Vec<ParticleId> = w
        .particles()
        .filter(|p| {
            let d = p.position - centre;
            (d.x * d.x + d.z * d.z).sqrt() > 20.0 * s
        })
        .map(|p| p.id)
        .collect();
    // a 0.1 m cube of water 0.1 m above the surface, falling
    let lo = centre + Vector::new(-0.05, 0.1, -0.05);
    w.add_block_with_velocity(lo, lo + Vector::splat(0.1), Vector::new(0.0, -1.0, 0.0))
        .expect("blob");
    let blob_bottom = lo.y + 0.5 * s;
    // impact: 0.1 m at 1 m/s with gravity, about 0.07 s
    let t_impact =
        w.time() + ((1.0f64 + 2.0 * 9.81 * (blob_bottom - 0.125) as f64).sqrt() - 1.0) / 9.81;
    while w.time() < t_impact + 0.1 {
        w.step_frame(0.01).expect("step");
    }
    let far_asleep = far_ids
        .iter()
        .filter(|&&id| w.particle(id).expect("live").state == ParticleState::Asleep)
        .count();
    let StateCounts {
        awake: a,
        intermediate: i,
        asleep: z,
    } = w.state_counts();
    println!(
        "pool asleep at {t_sleep:.2} s; 0.1 s after impact: {a} awake, {i} intermediate, {z} \
         asleep; {far_asleep} of {} far particles asleep",
        far_ids.len()
    );
    assert!(a > 0, "the impact must wake the pool");
    assert!(
        2 * far_asleep >= far_ids.len(),
        "fewer than half of the far particles sleep 0.1 s after impact"
    );
    let t_wake = w.time();
    let mut t_all = None;
    while w.time() < t_wake + 8.0 {
        w.step_frame(0.02).expect("step");
        if w.state_counts().asleep == w.num_particles() {
            t_all = Some(w.time());
            break;
        }
    }
    let t_all = t_all.expect("the pool must fall asleep again within 8 s");
    println!(
        "whole pool asleep again {:.2} s after the impact",
        t_all - t_impact
    );
}

/// Classification on a hand-built configuration: a free cube of fluid (just released, so
/// pressures are zero and speeds tiny) with one moving particle at its centre. Paper mode: the
/// surface (large distance to the neighbours' mass centre) and the moving particle are Awake,
/// their other neighbours Intermediate, the still particles deep inside Asleep; above the flood
/// threshold the mover's neighbours are Awake too.
#[test]
fn classification_paper_mode() {
    for (speed, flood) in [(0.15f32, false), (0.5, true)] {
        classify_cube(speed, flood);
    }
}

fn classify_cube(speed: f32, flood: bool) {
    let s = 0.1;
    let mut w = FluidWorld::builder()
        .spacing(s)
        .speed_of_sound(SpeedOfSound::Fixed(10.0))
        .sleep(SleepMode::Paper(PaperSleep::default()))
        .build()
        .expect("valid parameters");
    let n = 11;
    let ids = w
        .add_block(Vector::splat(10.0), Vector::splat(10.0 + n as f32 * s))
        .expect("block");
    let at = |i: usize, j: usize, k: usize| ids.get(i + n * (j + n * k)).expect("in the block");
    let mover = at(5, 5, 5);
    let deep = at(3, 3, 3); // 3 layers in, 3.5 spacings from the mover
    let surface = at(0, 5, 5);
    let below = at(1, 5, 5);
    // e / (m g s) = v^2 / (2 g s): 0.011 at 0.15 m/s (between E = 0.005 and the flood
    // threshold 0.02), 0.13 at 0.5 m/s
    w.set_velocity(mover, Vector::new(0.0, 0.0, speed))
        .expect("id");
    w.substep(1e-4).expect("first step computes densities");
    w.substep(1e-4).expect("second step classifies");
    let st = |id| w.particle(id).expect("live").state;
    println!(
        "mover at {speed} m/s: surface {:?}, below surface {:?}, mover {:?}, its neighbour {:?}, \
         deep {:?}",
        st(surface),
        st(below),
        st(mover),
        st(at(5, 5, 6)),
        st(deep)
    );
    assert_eq!(st(surface), ParticleState::Awake, "free surface: d_i >= D");
    assert_eq!(st(mover), ParticleState::Awake, "moving: e_i >= E");
    assert_eq!(
        st(below),
        ParticleState::Intermediate,
        "neighbour of the surface"
    );
    if flood {
        assert_eq!(
            st(at(5, 5, 6)),
            ParticleState::Awake,
            "flooded by the mover"
        );
        assert_eq!(
            st(deep),
            ParticleState::Intermediate,
            "neighbour of a flooded one"
        );
    } else {
        assert_eq!(
            st(at(5, 5, 6)),
            ParticleState::Intermediate,
            "neighbour of the mover"
        );
        assert_eq!(st(deep), ParticleState::Asleep, "deep and still");
    }
}

/// Adaptive classification on a hand-built configuration: a small pool asleep as a whole (its
/// free surface included, which the paper's criterion would keep awake), then one surface
/// particle kicked: it is Awake, its neighbours Intermediate, a particle deep and still and the
/// far surface stay Asleep.
#[test]
fn classification_adaptive_mode() {
    let s = 0.025;
    let mut w = pool(
        s,
        Vector::new(0.5, 0.4, 0.5),
        0.2,
        SleepMode::Adaptive(AdaptiveSleep::default()),
    );
    settle_to_sleep(&mut w, 0.5, 6.0);
    let top = w
        .particles()
        .map(|p| p.position.y)
        .fold(f32::NEG_INFINITY, f32::max);
    let nearest = |target: Vector| {
        w.particles()
            .min_by(|a, b| {
                (a.position - target)
                    .length()
                    .total_cmp(&(b.position - target).length())
            })
            .expect("particles")
    };
    let kicked = nearest(Vector::new(0.25, top, 0.25));
    let beside = nearest(kicked.position + Vector::new(s, 0.0, 0.0));
    let deep = nearest(Vector::new(0.25, 0.03, 0.25));
    let far_surface = nearest(Vector::new(0.05, top, 0.05));
    assert_eq!(
        far_surface.state,
        ParticleState::Asleep,
        "a quiet surface sleeps"
    );
    // halfway between wake_speed and flood_speed (in sqrt(g s)): Awake, no flood
    let t = AdaptiveSleep::default();
    assert!(
        t.flood_speed > t.wake_speed,
        "the test needs a band between the two"
    );
    let kick = 0.5 * (t.wake_speed + t.flood_speed) * (9.81f32 * s).sqrt();
    w.set_velocity(kicked.id, Vector::new(0.0, kick, 0.0))
        .expect("id");
    w.substep(1e-4).expect("step");
    w.substep(1e-4).expect("step");
    let st = |id| w.particle(id).expect("live").state;
    println!(
        "kicked {:?}, beside it {:?}, deep {:?}, far surface {:?}",
        st(kicked.id),
        st(beside.id),
        st(deep.id),
        st(far_surface.id)
    );
    assert_eq!(
        st(kicked.id),
        ParticleState::Awake,
        "speed above wake_speed"
    );
    assert_eq!(
        st(beside.id),
        ParticleState::Intermediate,
        "neighbour of an Awake one"
    );
    assert_eq!(st(deep.id), ParticleState::Asleep, "deep and still");
    assert_eq!(
        st(far_surface.id),
        ParticleState::Asleep,
        "far, quiet surface"
    );
}

/// Algorithm 2's invariants, checked on a sleeping corner dam break against a brute-force
/// neighbour search (a hash of support-sized cells) after every 10th step:
///
/// - no particle is Asleep within the support of an Awake particle, including one that woke in
///   this step (a particle the flood fill woke gets its list after the classification, and its
///   sleeping neighbours are marked Intermediate in the same step, docs/sleeping.md);
/// - every Intermediate particle has an Awake particle within its support.
///
/// Distances are taken after the step's integration, so each side gets the margin
/// `2 max_speed dt` the particles can have moved since the classification. At least five of the
/// checks must see 100 or more Awake and 100 or more Asleep particles together.
#[test]
fn classification_invariants() {
    use sleepy_sph::scene::Scene;
    use std::collections::HashMap;
    for (sleep, until) in [
        // the force-balance test off (`sleep_acceleration` at f32::MAX): with it, nothing of
        // this sloshing scene sleeps within 8 s, and the invariants need Awake and Asleep
        // particles side by side
        (
            SleepMode::Adaptive(AdaptiveSleep {
                sleep_acceleration: f32::MAX,
                ..AdaptiveSleep::default()
            }),
            3.5,
        ),
        (SleepMode::Paper(PaperSleep::default()), 1.0),
    ] {
        // the shipped corner dam break (scenes/corner_dam_break_50k.toml) at 3000 particles
        let mut scene = Scene::corner_dam_break();
        scene.set_particle_count(3000).expect("particles");
        scene.sleep = sleep;
        let mut world = scene.build().expect("scene").fluid;
        let support = world.kernel().support();
        let mut was_awake: HashMap<ParticleId, bool> = HashMap::new();
        let (mut checks, mut mixed, mut pairs, mut newly_awake) = (0, 0, 0u64, 0u64);
        while world.time() < until {
            let s = world.substep(1.0).expect("step");
            if world.steps() % 10 != 0 {
                was_awake = world
                    .particles()
                    .map(|p| (p.id, p.state == ParticleState::Awake))
                    .collect();
                continue;
            }
            let margin = 2.0 * s.max_speed * s.dt + 1e-6;
            let ps: Vec<_> = world.particles().collect();
            // cells at least as large as the largest distance asked for: the 27 around a
            // particle's own cell hold all its candidates
            let size = support + margin;
            let cell = |x: Vector| {
                [
                    (x.x / size).floor() as i32,
                    (x.y / size).floor() as i32,
                    (x.z / size).floor() as i32,
                ]
            };
            let mut cells: HashMap<[i32; 3], Vec<usize>> = HashMap::new();
            for (k, p) in ps.iter().enumerate() {
                cells.entry(cell(p.position)).or_default().push(k);
            }
            let near = |k: usize, r: f32, f: &mut dyn FnMut(usize)| {
                let c = cell(ps[k].position);
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            let Some(v) = cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else {
                                continue;
                            };
                            for &j in v {
                                if j != k && (ps[j].position - ps[k].position).length() < r {
                                    f(j);
                                }
                            }
                        }
                    }
                }
            };
            let (mut n_awake, mut n_asleep) = (0, 0);
            for (k, p) in ps.iter().enumerate() {
                match p.state {
                    ParticleState::Awake => {
                        n_awake += 1;
                        if was_awake.get(&p.id) != Some(&true) {
                            newly_awake += 1;
                        }
                        near(k, support - margin, &mut |j| {
                            pairs += 1;
                            assert_ne!(
                                ps[j].state,
                                ParticleState::Asleep,
                                "{sleep:?}: particle {} asleep {} from Awake {} at t = {}",
                                ps[j].id,
                                (ps[j].position - p.position).length(),
                                p.id,
                                world.time()
                            );
                        });
                    }
                    ParticleState::Intermediate => {
                        let mut found = false;
                        near(k, support + margin, &mut |j| {
                            found |= ps[j].state == ParticleState::Awake;
                        });
                        assert!(
                            found,
                            "{sleep:?}: Intermediate {} has no Awake neighbour at t = {}",
                            p.id,
                            world.time()
                        );
                    }
                    ParticleState::Asleep => n_asleep += 1,
                }
            }
            checks += 1;
            // the check means something only where both states are plentiful
            if n_awake >= 100 && n_asleep >= 100 {
                mixed += 1;
            }
            was_awake = ps
                .iter()
                .map(|p| (p.id, p.state == ParticleState::Awake))
                .collect();
        }
        println!(
            "{sleep:?}: {checks} checks, {mixed} with 100 or more of each state, {pairs} pairs, \
             {newly_awake} particles checked in the step that woke them"
        );
        assert!(
            mixed >= 5,
            "{sleep:?}: only {mixed} of {checks} checks saw Awake and Asleep particles together"
        );
    }
}

/// A settled column held by a gate (a wall of boundary samples), fully asleep; remove the gate:
/// the column must collapse as a dam break does. Analytic expectation for a column 0.2 m wide
/// and 0.3 m high, by Martin & Moyce's (1952) Table 6 scaling: 0.3 s after the release the
/// residual height at the back wall is under half the initial height, so every particle that
/// started in the top third has fallen, and the surge front is beyond 1.5 column widths.
/// Before removing a boundary woke the fluid it held, nothing moved at all (the pool slept on,
/// hanging in the air against the missing gate).
#[test]
fn gate_removed_water_flows() {
    let s = 0.02;
    let (a, h) = (0.2f32, 0.3f32);
    let size = Vector::new(0.8, 0.4, 0.1);
    let mut w = FluidWorld::builder()
        .spacing(s)
        .sleep(SleepMode::Adaptive(AdaptiveSleep::default()))
        .build()
        .expect("valid parameters");
    w.add_box_tank(Vector::ZERO, size, BoundaryOptions::default())
        .expect("tank");
    // the gate: a lattice plane 0.6 spacing behind the column's face x = a, across the tank
    let inset = sleepy_sph::boundary::SAMPLE_INSET * s;
    let mut gate = Vec::new();
    for j in 0..=(size.y / s).round() as i32 {
        for k in 0..=(size.z / s).round() as i32 {
            gate.push(Vector::new(a + inset, j as f32 * s, k as f32 * s));
        }
    }
    let gate = w
        .add_boundary(
            sleepy_sph::boundary::BoundarySamples::from_points(gate, s),
            sleepy_sph::math::Pose::IDENTITY,
            BoundaryOptions::default(),
        )
        .expect("gate");
    w.add_block(Vector::ZERO, Vector::new(a, h, size.z))
        .expect("column");
    let t_sleep = settle_to_sleep(&mut w, 0.5, 6.0);
    let top: Vec<(ParticleId, f32)> = w
        .particles()
        .filter(|p| p.position.y > 2.0 * h / 3.0)
        .map(|p| (p.id, p.position.y))
        .collect();
    w.remove_boundary(gate).expect("gate exists");
    let start = w.time();
    while w.time() < start + 0.3 {
        w.step_frame(0.01).expect("step");
    }
    let front = w.particles().map(|p| p.position.x).fold(0.0f32, f32::max);
    let still_high = top
        .iter()
        .filter(|(id, y0)| w.particle(*id).expect("live").position.y > y0 - 0.05)
        .count();
    println!(
        "asleep at {t_sleep:.2} s; 0.3 s after the gate went: front at x = {front:.3} m, {} of {} \
         top-third particles fell less than 0.05 m; states {:?}",
        still_high,
        top.len(),
        w.state_counts()
    );
    assert!(
        front > 1.5 * a,
        "the water did not flow out: front at {front} m"
    );
    assert_eq!(
        still_high, 0,
        "{still_high} particles stayed up where the gate held them"
    );
}

/// A wake is classified in the substep that follows it (issue 12, defect 1): a particle in the
/// middle of a sleeping pool is kicked (`set_velocity`, which wakes it), and the next substep
/// keeps the neighbour lists (no full rebuild), keeps the kicked particle Awake (it has not
/// felt its kick yet, whatever the criteria say), and marks every sleeping particle within the
/// kernel support of an Awake one Intermediate, so that none keeps a stale density next to
/// moving fluid. Before: the wake invalidated the lists, the step skipped classification and
/// rebuilt everything, and the kicked particle's neighbours stayed Asleep. (Paper mode does not
/// put this pool fully to sleep, docs/sleeping.md: its run settles for 3 s and kicks the
/// sleeping particle nearest the centre.)
#[test]
fn wake_is_classified_in_the_same_step() {
    // a gentle kick, and one above the flood threshold (2 sqrt(g s) = 0.99 m/s adaptive,
    // 0.1 m/s paper): the particles the flood fill wakes join without a list, and their own
    // sleeping neighbours must be Intermediate in the same step too (issue 12, defect 4)
    let modes = [
        SleepMode::Adaptive(AdaptiveSleep::default()),
        SleepMode::Paper(PaperSleep::default()),
    ];
    for (sleep, kick) in modes.iter().flat_map(|m| [(*m, 0.05f32), (*m, 1.5)]) {
        let mode = if matches!(sleep, SleepMode::Adaptive(_)) {
            "adaptive"
        } else {
            "paper"
        };
        let name = format!("{mode}, kick {kick} m/s");
        let mut w = pool(0.025, Vector::new(0.3, 0.3, 0.3), 0.15, sleep);
        if matches!(sleep, SleepMode::Adaptive(_)) {
            settle_to_sleep(&mut w, 0.5, 6.0);
        } else {
            while w.time() < 3.0 {
                w.substep(1.0).expect("settling step");
            }
        }
        let support = w.kernel().support();
        let centre = Vector::new(0.15, 0.075, 0.15);
        let kicked = w
            .particles()
            .filter(|p| p.state == ParticleState::Asleep)
            .min_by(|a, b| {
                (a.position - centre)
                    .length()
                    .total_cmp(&(b.position - centre).length())
            })
            .expect("a sleeping particle")
            .id;
        w.set_velocity(kicked, Vector::new(0.0, kick, 0.0))
            .expect("live");
        let s = w.substep(1.0).expect("step");
        let ps: Vec<_> = w.particles().collect();
        let awake: Vec<_> = ps
            .iter()
            .filter(|p| p.state == ParticleState::Awake)
            .collect();
        let margin = 2.0 * s.max_speed * s.dt + 1e-6;
        let stale = ps
            .iter()
            .filter(|p| {
                p.state == ParticleState::Asleep
                    && awake
                        .iter()
                        .any(|a| (a.position - p.position).length() < support - margin)
            })
            .count();
        println!(
            "{name}: {} particles; after the kick: rebuilt {}, {} awake, {} intermediate, \
             {stale} asleep within the support of an awake one",
            ps.len(),
            s.rebuilt_neighbors,
            s.awake,
            s.intermediate
        );
        let state = w.particle(kicked).expect("live").state;
        assert_eq!(state, ParticleState::Awake, "{name}: the kicked particle");
        assert!(
            !s.rebuilt_neighbors,
            "{name}: a wake must not rebuild the lists"
        );
        assert!(
            s.intermediate >= 20,
            "{name}: its sleeping neighbours must be Intermediate"
        );
        assert_eq!(stale, 0, "{name}: sleeping particles next to awake ones");
    }
}

/// Paper mode can sleep next to walls: its centroid distance `d_i` counts boundary samples
/// with their Akinci masses `psi` (docs/sleeping.md, "The two criteria"), so a particle of the
/// layer touching a wall has its neighbours' mass centre about where it is and is not taken for
/// surface. In a pool settled with damping, every particle below the top layer's Intermediate
/// ring (more than the kernel support and half a spacing below the top) must be asleep, those
/// touching the side walls and the floor included; most of the top layer (where `d_i >= D`)
/// stays Awake, as the paper's criterion (iii) says. Before (fluid
/// neighbours only), the layers touching the walls counted as surface and stayed Awake with
/// their Intermediate rings: measured at commit 5b99a38, 537 of the 724 particles below the
/// top layer's ring active, all 324 touching a wall among them (now 0 of 720).
#[test]
fn paper_mode_sleeps_at_walls() {
    let s = 0.025;
    let (side, depth) = (0.3f32, 0.2f32);
    let mut w = pool(
        s,
        Vector::new(side, 0.4, side),
        depth,
        SleepMode::Paper(PaperSleep::default()),
    );
    let ids: Vec<ParticleId> = w.particles().map(|p| p.id).collect();
    while w.time() < 1.5 {
        w.substep(1.0).expect("step");
        if w.time() < 0.8 {
            for &id in &ids {
                let v = w.particle(id).expect("live").velocity;
                w.set_velocity(id, v * DAMPING).expect("live");
            }
        }
    }
    let top = w
        .particles()
        .map(|p| p.position.y)
        .fold(f32::NEG_INFINITY, f32::max);
    // below the top layer's Intermediate ring: the kernel support and half a layer
    let deep_below = w.kernel().support() + 0.5 * s;
    let (mut deep, mut deep_active, mut wall, mut wall_active) = (0, 0, 0, 0);
    let mut top_awake = (0, 0);
    for p in w.particles() {
        let x = p.position;
        let at_wall = x.x < s || x.z < s || x.x > side - s || x.z > side - s || x.y < s;
        if x.y > top - 0.5 * s {
            top_awake.0 += (p.state == ParticleState::Awake) as usize;
            top_awake.1 += 1;
        }
        if x.y < top - deep_below {
            deep += 1;
            let active = p.state != ParticleState::Asleep;
            deep_active += active as usize;
            if at_wall {
                wall += 1;
                wall_active += active as usize;
            }
        }
    }
    println!(
        "{:?}; below the surface layers: {deep_active} of {deep} active, at the walls \
         {wall_active} of {wall}; top layer Awake {} of {}",
        w.state_counts(),
        top_awake.0,
        top_awake.1
    );
    assert!(
        wall > 0 && deep > wall,
        "the pool has wall and core particles"
    );
    assert_eq!(
        deep_active, 0,
        "paper mode: {deep_active} of {deep} particles below the surface layers still active \
         ({wall_active} of {wall} touching a wall)"
    );
    assert!(
        top_awake.0 * 2 > top_awake.1,
        "the free surface (d_i >= D) must stay Awake: {} of {}",
        top_awake.0,
        top_awake.1
    );
}

/// Splash droplets (one particle, and a pair side by side) resting on a tank's floor fall
/// asleep with the adaptive criteria. With no more than a neighbour and a free-slip wall
/// (no friction, so no viscosity between them and the wall's samples) nothing damps their
/// common bounce on the wall's pressure: they oscillate for ever at up to 0.3 m/s with an
/// acceleration far above `sleep_acceleration`, which kept them Awake (and a world with one
/// never slept as a whole: the harbour, docs/sleeping.md). The acceleration test is for
/// compressed fluid; a droplet of fewer than four neighbours is exempt from it and sleeps on
/// its speed alone.
#[test]
fn droplets_on_floor_sleep() {
    let spacing = 0.02;
    let mut world = FluidWorld::builder()
        .spacing(spacing)
        .sleep(SleepMode::Adaptive(AdaptiveSleep::default()))
        .speed_of_sound(SpeedOfSound::Fixed(10.0))
        .build()
        .expect("valid parameters");
    world
        .add_box_tank(
            Vector::ZERO,
            Vector::new(0.4, 0.4, 0.4),
            BoundaryOptions::default(),
        )
        .expect("tank");
    let y = 0.5 * spacing;
    let ids: Vec<ParticleId> = world
        .add_particles(
            &[
                Vector::new(0.1, y, 0.1),
                Vector::new(0.3, y, 0.3),
                Vector::new(0.3 + spacing, y, 0.3),
            ],
            |_| Vector::ZERO,
        )
        .expect("three particles")
        .collect();
    let mut asleep_at = [None; 3];
    while world.time() < 2.0 {
        world.substep(1.0).expect("step");
        for (k, id) in ids.iter().enumerate() {
            let p = world.particle(*id).expect("live");
            assert!(
                p.position.y > -0.5 * spacing,
                "droplet particle {k} went through the floor: {:?}",
                p.position
            );
            if p.state == ParticleState::Asleep && asleep_at[k].is_none() {
                asleep_at[k] = Some(world.time());
            }
        }
    }
    for (k, id) in ids.iter().enumerate() {
        let p = world.particle(*id).expect("live");
        println!(
            "droplet particle {k}: asleep from {:?} s, at the end {:?} at {:?}",
            asleep_at[k], p.state, p.position
        );
        assert_eq!(
            p.state,
            ParticleState::Asleep,
            "{k}: still {:?} after 2 s",
            p.state
        );
    }
}
