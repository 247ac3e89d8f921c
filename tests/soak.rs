//! Soak runs (issue 16): long runs that must not drift. A settled pool with sleeping on stays
//! asleep and exactly still for 100,000 substeps; a 5,000-particle pool with sleeping off
//! keeps its kinetic energy and its water level within the bounds stated at each test.

use sleepy_sph::math::Vector;
use sleepy_sph::{AdaptiveSleep, BoundaryOptions, FluidWorld, ParticleId, SleepMode};

const S: f32 = 0.02;

/// A pool `nx × ny × nz` particles in a tank as wide, settled with velocity damping (×0.98 per
/// substep) for `damp` seconds.
fn settled_pool(n: [u32; 3], sleep: SleepMode, damp: f64) -> FluidWorld {
    let size = Vector::new(n[0] as f32 * S, n[1] as f32 * S, n[2] as f32 * S);
    let mut w = FluidWorld::builder()
        .spacing(S)
        .sleep(sleep)
        .build()
        .expect("valid parameters");
    w.add_box_tank(
        Vector::ZERO,
        Vector::new(size.x, size.y + 0.2, size.z),
        BoundaryOptions::default(),
    )
    .expect("tank");
    w.add_block(Vector::ZERO, size).expect("block");
    let ids: Vec<ParticleId> = w.particles().map(|p| p.id).collect();
    while w.time() < damp {
        w.substep(1.0).expect("settling step");
        for &id in &ids {
            let v = w.particle(id).expect("live").velocity;
            w.set_velocity(id, v * 0.98).expect("live");
        }
    }
    w
}

fn positions(w: &FluidWorld) -> Vec<(ParticleId, [u32; 3])> {
    let mut v: Vec<_> = w
        .particles()
        .map(|p| (p.id, p.position.to_array().map(f32::to_bits)))
        .collect();
    v.sort_by_key(|p| p.0);
    v
}

/// A pool asleep stays asleep and bit for bit still over 100,000 substeps, processing no
/// particle (the world at rest costs nothing, however long it runs).
#[test]
fn soak_sleeping_pool() {
    let mut w = settled_pool(
        [15, 10, 15],
        SleepMode::Adaptive(AdaptiveSleep::default()),
        0.5,
    );
    let n = w.num_particles();
    let mut t_asleep = None;
    while w.time() < 8.0 {
        if w.substep(1.0).expect("step").asleep == n {
            t_asleep = Some(w.time());
            break;
        }
    }
    let t_asleep = t_asleep.expect("the pool falls asleep within 8 s");
    let before = positions(&w);
    let mut processed = 0usize;
    for _ in 0..100_000 {
        let s = w.substep(1.0).expect("step");
        processed += s.processed;
        assert_eq!(s.asleep, n);
    }
    println!(
        "{n} particles asleep at {t_asleep:.2} s; 100,000 substeps to t = {:.1} s, {processed} \
         particle-steps processed",
        w.time()
    );
    assert_eq!(processed, 0, "a sleeping pool must cost nothing");
    assert_eq!(
        before,
        positions(&w),
        "a sleeping pool must stay exactly still"
    );
}

/// A 5,000-particle pool (25 × 8 × 25) with sleeping off, settled with damping for 0.5 s,
/// then stepped 100,000 substeps undamped (48 s simulated): nothing feeds energy in, so the
/// motion left from the settling must die out, not grow, and the water must neither rise nor
/// sink. Sampled every 1000 substeps. Bounds: the largest rms speed over the second half of
/// the run at most that over the first half (no growth) and at most 0.1 % of the free-fall
/// speed `sqrt(2 g H)` from the pool's depth (measured on the AMD EPYC: 8.6e-4 m/s, 0.049 %, AVX2; 7.6e-4 m/s scalar;
/// the first half starts at 2.9e-2 m/s, the settling's residue); the mean particle height
/// within 0.05 spacing of its value after the damped settling (measured: it sinks 0.024
/// spacing within the first 10,000 substeps as the column finishes compacting, then stays
/// there to 1e-4 spacing).
#[test]
fn soak_pool_sleeping_off() {
    let mut w = settled_pool([25, 8, 25], SleepMode::Off, 0.5);
    let n = w.num_particles();
    let depth = 8.0 * S;
    let v_free = (2.0 * 9.81 * depth as f64).sqrt();
    let mean_y =
        |w: &FluidWorld| w.particles().map(|p| p.position.y as f64).sum::<f64>() / n as f64;
    let rms = |w: &FluidWorld| {
        (w.particles()
            .map(|p| p.velocity.length_squared() as f64)
            .sum::<f64>()
            / n as f64)
            .sqrt()
    };
    let y0 = mean_y(&w);
    let t0 = w.time();
    let (mut first_half, mut second_half, mut worst_dy) = (0.0f64, 0.0f64, 0.0f64);
    for k in 1..=100_000u32 {
        w.substep(1.0).expect("step");
        if k % 1000 == 0 {
            let r = rms(&w);
            if k <= 50_000 {
                first_half = first_half.max(r);
            } else {
                second_half = second_half.max(r);
            }
            worst_dy = worst_dy.max((mean_y(&w) - y0).abs());
        }
        if k % 10_000 == 0 {
            println!(
                "substep {k}: rms speed {:.3e} m/s, mean height {:+.4} spacing",
                rms(&w),
                (mean_y(&w) - y0) / S as f64
            );
        }
    }
    println!(
        "{n} particles, 100,000 substeps over {:.1} s: largest rms speed {first_half:.2e} m/s \
         in the first half, {second_half:.2e} m/s ({:.3} % of sqrt(2 g H)) in the second; mean \
         height drift at most {:.4} spacing",
        w.time() - t0,
        100.0 * second_half / v_free,
        worst_dy / S as f64
    );
    assert!(
        second_half <= first_half,
        "the motion grew: rms {second_half:.3e} m/s in the second half, {first_half:.3e} in the first"
    );
    assert!(
        second_half <= 1e-3 * v_free,
        "rms speed {second_half:.3e} m/s in the second half, above 0.1 % of {v_free:.3} m/s"
    );
    assert!(
        worst_dy <= 0.05 * S as f64,
        "mean height drifted {:.4} spacing",
        worst_dy / S as f64
    );
}
