//! Set-ups and measures of the tensile-instability study (paper §4.2, Fig. 3), shared by
//! `tests/tensile.rs` and `examples/tensile_study.rs` (which includes this folder by path).
//! Public API only.
//!
//! - A small dam break under gravity from a jittered lattice, measured at 1 s: pairs closer than
//!   half a spacing and the spread of nearest-neighbour distances (clumping, paper Fig. 3a).
//! - A free spherical blob in zero gravity from a jittered lattice: radius of gyration over 1 s
//!   and particles left with no fluid neighbour (cohesion).
//! - The Martin & Moyce (1952) surge front, set up and measured exactly as `tests/martin_moyce.rs`
//!   does, with a chosen negative-pressure handling.

use super::Rng;
use sleepy_sph::math::Vector;
use sleepy_sph::{BoundaryOptions, FluidWorld, NegativePressure, SpeedOfSound};
use std::time::Instant;

/// Spacing of the dam break and the blob, in m.
pub const SPACING: f32 = 0.01;
/// Jitter of the start: each coordinate moves by a uniform amount in `[-JITTER, JITTER)`
/// spacings. Larger jitters feed the blob so much compression energy that it flies apart
/// whatever the handling (docs/tensile.md).
pub const JITTER: f32 = 0.01;
/// Dam-break column, in particles (x, y, z); the tank is `TANK` particles' widths.
pub const COLUMN: [usize; 3] = [12, 24, 6];
/// Inner size of the dam-break tank, in spacings (x, y, z).
pub const TANK: [f32; 3] = [48.0, 36.0, 6.0];
/// Radius of the blob, in spacings.
pub const BLOB_RADIUS: f32 = 6.0;
/// Speed of sound of the blob in m/s (zero gravity gives no automatic scale): about that of the
/// dam break (`Auto`, 10 x free fall over its height: 21.25 m/s), for a similar stiffness.
pub const BLOB_SOUND: f32 = 21.7;
/// Times at which the seeded dam break of `tests/tensile.rs` counts close pairs, s (the surge
/// has run up the far wall and fallen back by 0.6 s).
pub const CHECKPOINTS: [f64; 3] = [0.6, 0.8, 1.0];
/// Gravity of the dam break, m/s².
pub const G: f32 = 9.81;

/// Lattice points `min + (i + 1/2) s` for `i < n`, each coordinate jittered by
/// `rng.range(-jitter, jitter) * s`, keeping those where `keep` is true (before jitter).
pub fn jittered_lattice(
    min: Vector,
    n: [usize; 3],
    s: f32,
    jitter: f32,
    rng: &mut Rng,
    keep: impl Fn(Vector) -> bool,
) -> Vec<Vector> {
    let mut out = Vec::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let p = min + Vector::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5) * s;
                if keep(p) {
                    out.push(p + rng.vector(jitter * s));
                }
            }
        }
    }
    out
}

/// Spacing statistics of a particle set, distances in spacings.
#[derive(Debug, Clone, Copy)]
pub struct Clumping {
    /// Particles.
    pub n: usize,
    /// Pairs closer than half a spacing.
    pub close_pairs: usize,
    /// Smallest pair distance.
    pub min_pair: f32,
    /// Mean nearest-neighbour distance.
    pub nn_mean: f32,
    /// Standard deviation of the nearest-neighbour distance.
    pub nn_std: f32,
    /// 1st, 5th, 50th and 95th percentile of the nearest-neighbour distance.
    pub nn_p: [f32; 4],
    /// Standard deviation of the nearest-neighbour distance over the particles that have a
    /// fluid neighbour within the support (2 spacings): the spread without the spray.
    pub nn_std_bulk: f32,
    /// Particles with no other particle within the support (2 spacings).
    pub isolated: usize,
}

/// Pair and nearest-neighbour statistics by brute force (the sets here are a few thousand
/// particles).
pub fn clumping(pos: &[Vector], s: f32) -> Clumping {
    let n = pos.len();
    let mut nn = vec![f32::INFINITY; n];
    let mut close = 0;
    let half2 = (0.5 * s) * (0.5 * s);
    for i in 0..n {
        for j in i + 1..n {
            let r2 = (pos[i] - pos[j]).length_squared();
            if r2 < half2 {
                close += 1;
            }
            nn[i] = nn[i].min(r2);
            nn[j] = nn[j].min(r2);
        }
    }
    let mut d: Vec<f32> = nn.iter().map(|r2| r2.sqrt() / s).collect();
    d.sort_by(f32::total_cmp);
    let mean = d.iter().sum::<f32>() / n as f32;
    let var = d.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / n as f32;
    let pct = |q: f32| d[((q * (n - 1) as f32).round() as usize).min(n - 1)];
    let bulk: Vec<f32> = d.iter().copied().filter(|&x| x < 2.0).collect();
    let nb = bulk.len().max(1) as f32;
    let bmean = bulk.iter().sum::<f32>() / nb;
    let bvar = bulk.iter().map(|x| (x - bmean) * (x - bmean)).sum::<f32>() / nb;
    Clumping {
        n,
        close_pairs: close,
        min_pair: d[0],
        nn_mean: mean,
        nn_std: var.sqrt(),
        nn_p: [pct(0.01), pct(0.05), pct(0.5), pct(0.95)],
        nn_std_bulk: bvar.sqrt(),
        isolated: n - bulk.len(),
    }
}

/// Radius of gyration about the centre of mass (equal masses).
pub fn radius_of_gyration(pos: &[Vector]) -> f32 {
    let n = pos.len() as f32;
    let c = pos.iter().fold(Vector::ZERO, |a, p| a + *p) / n;
    (pos.iter().map(|p| (*p - c).length_squared()).sum::<f32>() / n).sqrt()
}

/// Positions of all particles.
pub fn positions(world: &FluidWorld) -> Vec<Vector> {
    world.particles().map(|p| p.position).collect()
}

/// Steps `world` to time `t` in frames of at most 0.05 s; returns the substeps taken.
pub fn run_to(world: &mut FluidWorld, t: f64) -> u32 {
    let mut substeps = 0;
    while world.time() < t - 1e-7 {
        let dt = (t - world.time()).min(0.05) as f32;
        let r = world.step_frame(dt).expect("step");
        assert!(!r.reached_substep_cap, "frame hit the substep cap");
        substeps += r.substeps;
    }
    substeps
}

/// Result of the dam break.
#[derive(Debug, Clone, Copy)]
pub struct DamBreak {
    /// Spacing statistics at 1 s.
    pub at_1s: Clumping,
    /// Substeps to 1 s.
    pub substeps: u32,
    /// Wall time in s.
    pub wall: f64,
}

/// The small dam break: a `COLUMN` of particles (jittered by `jitter` spacings, seed 1) in the
/// corner of an open free-slip tank `TANK`, gravity `G`, speed of sound automatic (10 x free
/// fall), run to 1 s.
pub fn dam_break(np: NegativePressure, jitter: f32) -> DamBreak {
    let t0 = Instant::now();
    let (at, substeps) = dam_break_at(np, jitter, 1, &[1.0]);
    DamBreak {
        at_1s: at[0],
        substeps,
        wall: t0.elapsed().as_secs_f64(),
    }
}

/// The same dam break from the jitter of random seed `seed`, with the spacing statistics at
/// each of the times `checkpoints` (ascending, s); also returns the substeps taken.
pub fn dam_break_at(
    np: NegativePressure,
    jitter: f32,
    seed: u64,
    checkpoints: &[f64],
) -> (Vec<Clumping>, u32) {
    let s = SPACING;
    let mut world = FluidWorld::builder()
        .spacing(s)
        .negative_pressure(np)
        .gravity(Vector::new(0.0, -G, 0.0))
        .build()
        .expect("valid parameters");
    world
        .add_box_tank(
            Vector::ZERO,
            Vector::new(TANK[0], TANK[1], TANK[2]) * s,
            BoundaryOptions::default(),
        )
        .expect("tank");
    let mut rng = Rng::new(seed);
    let pts = jittered_lattice(Vector::ZERO, COLUMN, s, jitter, &mut rng, |_| true);
    world.add_particles(&pts, |_| Vector::ZERO).expect("column");
    let mut substeps = 0;
    let mut out = Vec::new();
    for &t in checkpoints {
        substeps += run_to(&mut world, t);
        out.push(clumping(&positions(&world), s));
    }
    (out, substeps)
}

/// Result of the blob.
#[derive(Debug, Clone)]
pub struct Blob {
    /// Particles.
    pub n: usize,
    /// Radius of gyration in spacings at t = 0, 0.25, 0.5, 0.75, 1 s.
    pub rg: [f32; 5],
    /// Particles with no fluid neighbour within the kernel support (2 spacings) at 1 s.
    pub isolated: usize,
    /// Spacing statistics at 1 s.
    pub at_1s: Clumping,
    /// Substeps to 1 s.
    pub substeps: u32,
    /// Wall time in s.
    pub wall: f64,
}

/// The free blob: lattice points within `BLOB_RADIUS` spacings of the centre (jittered by
/// `jitter` spacings, seed 2), at rest, zero gravity, no boundary, speed of sound `BLOB_SOUND`, run to 1 s.
pub fn blob(np: NegativePressure, jitter: f32) -> Blob {
    let t0 = Instant::now();
    let s = SPACING;
    let mut world = FluidWorld::builder()
        .spacing(s)
        .negative_pressure(np)
        .speed_of_sound(SpeedOfSound::Fixed(BLOB_SOUND))
        .gravity(Vector::ZERO)
        .build()
        .expect("valid parameters");
    let n = (2.0 * BLOB_RADIUS).ceil() as usize;
    let c = Vector::splat(0.5 * n as f32 * s);
    let r2 = (BLOB_RADIUS * s) * (BLOB_RADIUS * s);
    let mut rng = Rng::new(2);
    let pts = jittered_lattice(Vector::ZERO, [n; 3], s, jitter, &mut rng, |p| {
        (p - c).length_squared() <= r2
    });
    world.add_particles(&pts, |_| Vector::ZERO).expect("blob");
    let mut rg = [0.0; 5];
    rg[0] = radius_of_gyration(&positions(&world)) / s;
    let mut substeps = 0;
    for (k, slot) in rg.iter_mut().enumerate().skip(1) {
        substeps += run_to(&mut world, 0.25 * k as f64);
        *slot = radius_of_gyration(&positions(&world)) / s;
    }
    let pos = positions(&world);
    let at_1s = clumping(&pos, s);
    Blob {
        n: pos.len(),
        rg,
        isolated: at_1s.isolated,
        at_1s,
        substeps,
        wall: t0.elapsed().as_secs_f64(),
    }
}

/// Martin & Moyce tolerance of `tests/martin_moyce.rs`: RMS of `Z_sim - Z_exp` over all rows
/// of Table 2.
pub const MM_TOLERANCE: f64 = 0.3;

/// The Martin & Moyce run of `tests/martin_moyce.rs` (same set-up, sample times, measures and
/// data files) with the given negative-pressure handling.
pub fn martin_moyce(np: NegativePressure) -> super::martin_moyce::Run {
    super::martin_moyce::run(super::martin_moyce::Setup {
        negative_pressure: np,
        ..Default::default()
    })
}
