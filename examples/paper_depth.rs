//! At which depth does paper mode's absolute pressure threshold (`PaperSleep::pressure`,
//! `P = 20 rho0 g spacing`) keep the bottom of a pool at rest awake? docs/sleeping.md,
//! "Partly active pool", has the figures.
//!
//! For each depth (in spacings) a pool `SIDE x SIDE` spacings of floor, at the partly-active
//! benchmark's spacing and speed of sound (`10 sqrt(2 g depth)`):
//!
//! 1. settled with sleeping off as the benchmark settles it (velocities × 0.98 per substep for
//!    0.3 s, then 0.3 s undamped): the pressure of the floor layer (its interior, at least 3
//!    spacings from the side walls, and its wall ring, within 1 spacing of a side wall), in
//!    `rho0 g spacing`;
//! 2. those positions, at rest, in a paper-mode world, run for 0.1 s: the share of the floor
//!    layer that is Awake (interior and ring) and the share of all particles that is active;
//! 3. a paper-mode world settled on its own from the lattice (0.3 s damped, 0.3 s undamped, as
//!    the benchmark's settle starts): the floor layer's pressure and Awake share.
//!
//! `cargo run --release --example paper_depth [depths...]` (default 10 12 14 16 18 20 22).

use sleepy_sph::prelude::*;

const SPACING: f32 = 0.02;
const SIDE: usize = 16;
const G: f32 = 9.81;
const RHO0: f32 = 1000.0;

fn world(depth: usize, sleep: SleepMode) -> Result<FluidWorld, SphError> {
    let s = SPACING;
    let d = depth as f32 * s;
    let mut w = FluidWorld::builder()
        .spacing(s)
        .speed_of_sound(SpeedOfSound::Fixed(10.0 * (2.0 * G * d).sqrt()))
        .sleep(sleep)
        .build()?;
    let l = SIDE as f32 * s;
    w.add_box_tank(
        Vector::ZERO,
        Vector::new(l, d + 10.0 * s, l),
        BoundaryOptions::default(),
    )?;
    Ok(w)
}

/// 0.3 s with velocities × 0.98 after every substep, then `undamped` seconds.
fn settle(w: &mut FluidWorld, undamped: f64) -> Result<(), SphError> {
    let ids: Vec<ParticleId> = w.particles().map(|p| p.id).collect();
    while w.time() < 0.3 {
        w.substep(1.0)?;
        for &id in &ids {
            let v = w.particle(id).map(|p| p.velocity).unwrap_or_default();
            w.set_velocity(id, v * 0.98)?;
        }
    }
    let end = w.time() + undamped;
    while w.time() < end {
        w.substep(1.0)?;
    }
    Ok(())
}

/// Floor layer: (interior mean pressure, ring max pressure) in `rho0 g s`, (interior Awake
/// share, ring Awake share), and the active share of all particles.
fn floor(w: &FluidWorld) -> ((f32, f32), (f32, f32), f32) {
    let s = SPACING;
    let l = SIDE as f32 * s;
    let unit = RHO0 * G * s;
    let (mut pi, mut ni, mut ai, mut pr, mut nr, mut ar, mut active) = (
        0.0f32,
        0usize,
        0usize,
        f32::NEG_INFINITY,
        0usize,
        0usize,
        0usize,
    );
    let mut n = 0usize;
    for p in w.particles() {
        n += 1;
        let awake = p.state == ParticleState::Awake;
        active += (p.state != ParticleState::Asleep) as usize;
        let q = p.position;
        if q.y >= s {
            continue;
        }
        let wall = q.x.min(l - q.x).min(q.z).min(l - q.z) / s;
        let head = p.pressure / unit;
        if wall >= 3.0 {
            pi += head;
            ni += 1;
            ai += awake as usize;
        } else if wall < 1.0 {
            pr = pr.max(head);
            nr += 1;
            ar += awake as usize;
        }
    }
    (
        (pi / ni as f32, pr),
        (ai as f32 / ni as f32, ar as f32 / nr as f32),
        active as f32 / n as f32,
    )
}

fn main() -> Result<(), SphError> {
    let depths: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("depths in spacings"))
        .collect();
    let depths = if depths.is_empty() {
        vec![10, 12, 14, 16, 18, 20, 22]
    } else {
        depths
    };
    let s = SPACING;
    let l = SIDE as f32 * s;
    println!(
        "depth | equilibrium floor p (interior, ring max) | paper from it: floor Awake (interior, ring), active | paper settled alone: floor p (interior, ring max), floor Awake (interior, ring)"
    );
    for depth in depths {
        let block = Vector::new(l, depth as f32 * s, l);
        let mut off = world(depth, SleepMode::Off)?;
        off.add_block(Vector::ZERO, block)?;
        settle(&mut off, 0.3)?;
        let eq = floor(&off);
        let positions: Vec<Vector> = off.particles().map(|p| p.position).collect();
        let mut paper = world(depth, SleepMode::Paper(PaperSleep::default()))?;
        paper.add_particles(&positions, |_| Vector::ZERO)?;
        while paper.time() < 0.1 {
            paper.substep(1.0)?;
        }
        let pe = floor(&paper);
        let mut alone = world(depth, SleepMode::Paper(PaperSleep::default()))?;
        alone.add_block(Vector::ZERO, block)?;
        settle(&mut alone, 0.3)?;
        let pa = floor(&alone);
        println!(
            "{depth} | {:.1}, {:.1} | {:.2}, {:.2}, {:.2} | {:.1}, {:.1}, {:.2}, {:.2}",
            eq.0.0, eq.0.1, pe.1.0, pe.1.1, pe.2, pa.0.0, pa.0.1, pa.1.0, pa.1.1
        );
    }
    Ok(())
}
