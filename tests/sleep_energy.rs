//! Energy and momentum at sleep transitions (issue 12, defect 5): the sleeping strategy zeroes
//! the velocity of a particle that stops, and `StepStats::sleep_energy_removed` /
//! `sleep_momentum_removed` count what that removes.

use sleepy_sph::math::Vector;
use sleepy_sph::{
    AdaptiveSleep, BoundaryOptions, FluidWorld, PaperSleep, ParticleId, SleepMode, SpeedOfSound,
};

const SPACING: f32 = 0.02;
/// Tank length (x), the slosh's direction.
const LENGTH: f32 = 0.5;
/// Tank width (z): a slice five particles thick.
const WIDTH: f32 = 0.1;
const DEPTH: f32 = 0.2;
const G: f64 = 9.81;

struct Outcome {
    e0: f64,
    removed: f64,
    momentum_removed: f64,
    t_asleep: Option<f64>,
    end_energy: f64,
}

fn energy(world: &FluidWorld, pe_rest: f64) -> (f64, f64) {
    let m = world.particle_mass() as f64;
    let (ke, pe) = world.particles().fold((0.0, 0.0), |(k, p), q| {
        (
            k + 0.5 * m * q.velocity.length_squared() as f64,
            p + m * G * q.position.y as f64,
        )
    });
    (ke, pe - pe_rest)
}

fn slosh(sleep: SleepMode, amplitude: f32, until: f64) -> Outcome {
    let mut world = FluidWorld::builder()
        .spacing(SPACING)
        .speed_of_sound(SpeedOfSound::Fixed(10.0 * (2.0 * 9.81 * DEPTH).sqrt()))
        .sleep(sleep)
        .build()
        .expect("valid parameters");
    world
        .add_box_tank(
            Vector::ZERO,
            Vector::new(LENGTH, DEPTH + 0.3, WIDTH),
            BoundaryOptions::default(),
        )
        .expect("tank");
    world
        .add_block(Vector::ZERO, Vector::new(LENGTH, DEPTH, WIDTH))
        .expect("block");
    let ids: Vec<ParticleId> = world.particles().map(|p| p.id).collect();
    // settle: damped
    while world.time() < 1.0 {
        world.substep(1.0).expect("settling step");
        for &id in &ids {
            let v = world.particle(id).expect("live").velocity;
            world.set_velocity(id, v * 0.98).expect("live");
        }
    }
    let (_, pe_rest) = energy(&world, 0.0);
    // the first sloshing mode: potential flow phi ~ cos(k x) cosh(k y), k = pi / L, with the
    // surface amplitude `amplitude`: u = U (-sin kx cosh ky, cos kx sinh ky) / cosh kh,
    // U = a omega / tanh(kh), omega^2 = g k tanh(kh)
    let k = std::f32::consts::PI / LENGTH;
    let th = (k * DEPTH).tanh();
    let omega = (9.81 * k * th).sqrt();
    let u = amplitude * omega / th;
    let ch = (k * DEPTH).cosh();
    for &id in &ids {
        let x = world.particle(id).expect("live").position;
        let v = Vector::new(
            -u * (k * x.x).sin() * (k * x.y).cosh() / ch,
            u * (k * x.x).cos() * (k * x.y).sinh() / ch,
            0.0,
        );
        world.set_velocity(id, v).expect("live");
    }
    let (ke0, pe0) = energy(&world, pe_rest);
    let e0 = ke0 + pe0;
    let mut removed = 0.0;
    let mut p_removed = Vector::ZERO;
    let mut t_asleep = None;
    let t0 = world.time();
    let mut next_print = t0;
    while world.time() < t0 + until && t_asleep.is_none() {
        let s = world.substep(1.0).expect("step");
        removed += s.sleep_energy_removed;
        p_removed += s.sleep_momentum_removed;
        if world.time() >= next_print {
            let (ke, pe) = energy(&world, pe_rest);
            println!(
                "t {:.2}: KE {:.3e} J, PE {:.3e} J, removed {:.3e} J ({:.2} % of E0), {:?}",
                world.time() - t0,
                ke,
                pe,
                removed,
                100.0 * removed / e0,
                world.state_counts()
            );
            next_print += 0.5;
        }
        if t_asleep.is_none() && s.asleep == world.num_particles() {
            t_asleep = Some(world.time() - t0);
        }
    }
    let (ke, pe) = energy(&world, pe_rest);
    Outcome {
        e0,
        removed,
        momentum_removed: p_removed.length() as f64,
        t_asleep,
        end_energy: ke + pe,
    }
}

/// Analytic reference: the first sloshing mode of a rectangular tank (linear potential flow,
/// `omega^2 = g k tanh(k h)`, `k = pi / L`) with a surface amplitude of two spacings, set as a
/// velocity field on the settled pool, so that its initial energy `E0` is the kinetic energy of
/// that field (the potential energy of the flat surface is the reference). The pool then settles
/// with the default adaptive sleeping; what the transitions remove (the kinetic energy of every
/// particle whose velocity sleeping zeroed, `StepStats::sleep_energy_removed`) must be at most
/// 2 % of `E0`, and the pool must come to rest asleep (so the transitions are exercised).
///
/// Measured on the 2-core AMD EPYC (AVX2): 0.54 % of E0, the whole pool asleep 3.9 s after the
/// kick; at one spacing of amplitude (every speed below `sleep_speed`, only the force-balance
/// test keeps it awake) 1.50 %; at four spacings 0.07 %. Before a kick restarted the count
/// towards sleep of a particle that was already Awake (`FluidWorld::set_velocity`), particles
/// about to sleep stopped in the first steps after the kick: 1.77 % at two spacings, 3.07 % at
/// one. Paper mode (printed, not asserted: its energy threshold `E` stops a particle at
/// 0.1 `sqrt(g spacing)`, 0.044 m/s here, whatever the flow around it does) removes 12.1 % at
/// two spacings, and its free surface never sleeps.
#[test]
fn slosh_energy_at_sleep_transitions() {
    let o = slosh(
        SleepMode::Adaptive(AdaptiveSleep::default()),
        2.0 * SPACING,
        8.0,
    );
    report("adaptive", &o);
    let paper = slosh(SleepMode::Paper(PaperSleep::default()), 2.0 * SPACING, 8.0);
    report("paper", &paper);
    let t = o
        .t_asleep
        .expect("the pool must fall asleep within 8 s of the kick");
    assert!(o.removed > 0.0, "no particle stopped before the pool slept");
    assert!(
        o.removed <= 0.02 * o.e0,
        "sleep transitions removed {:.3e} J, {:.2} % of the slosh's initial energy {:.3e} J \
         (bound 2 %); asleep at {t:.2} s",
        o.removed,
        100.0 * o.removed / o.e0,
        o.e0
    );
}

fn report(name: &str, o: &Outcome) {
    println!(
        "{name}: E0 {:.3e} J, removed at sleep transitions {:.3e} J ({:.2} % of E0), momentum \
         removed {:.3e} kg m/s, whole pool asleep at {:?} s after the kick, energy at the end \
         {:.3e} J (potential energy relative to the settled pool before the kick)",
        o.e0,
        o.removed,
        100.0 * o.removed / o.e0,
        o.momentum_removed,
        o.t_asleep,
        o.end_energy
    );
}
