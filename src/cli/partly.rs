//! `sleepy-sph bench --scene partly-active --active F`: cost follows the active set.
//!
//! A settled pool divided into two compartments (two box tanks side by side along x, far
//! enough apart that no fluid particle of one is within the kernel support of one of the
//! other, so the stirred compartment's waves cannot wake the rest). The first compartment
//! holds the fraction `F` of the particles and is kept moving by a body force (its horizontal
//! velocities relaxed towards a row of counter-rotating cells, [`Drive`]); the second stays at
//! rest, asleep. The settle ([`super::bench::settle`]) and the drive's warm-up run on all cores;
//! the timed substeps on the `--threads` pool (the global one). docs/sleeping.md, "Partly
//! active pool", has the figures.

use super::bench::{BenchOptions, BenchResult, Timed, settle};
use serde::Serialize;
use sleepy_sph::math::Vector;
use sleepy_sph::params::{SleepMode, SpeedOfSound};
use sleepy_sph::stats::StageTimes;
use sleepy_sph::{
    BoundaryOptions, FluidWorld, FluidWorldBuilder, ParticleId, ParticleIds, ParticleState,
    SphResult,
};
use std::time::{Duration, Instant};

/// Particle spacing, m (the harbour's at its base count; the geometry is drawn in spacings).
const SPACING: f32 = 0.02;
/// Water depth in spacings: shallower than the 20 spacings of hydrostatic head at paper mode's
/// absolute pressure threshold (`PaperSleep::pressure`). The over-pressured floor layer and
/// wall rings of a pool at equilibrium reach it from 12 to 16 spacings deep (docs/sleeping.md);
/// paper mode's own settle leaves the pool below it.
const DEPTH: usize = 14;
/// Height of the tank walls above the water, spacings.
const FREEBOARD: f32 = 10.0;
/// Largest speed of the stirring field, in `sqrt(g spacing)`: twice the adaptive
/// `wake_speed`, so that the field is above it over 82 % of each cell.
const DRIVE_SPEED: f32 = 2.0;
/// Relaxation time of the velocities towards the stirring field, s.
const DRIVE_TAU: f32 = 0.05;
/// Gravity, m/s² (the builder's default).
const G: f32 = 9.81;

/// The default of `--active`.
pub const DEFAULT_ACTIVE: f64 = 0.25;

/// The pool's layout in lattice columns.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Layout {
    /// Columns along x of the stirred compartment.
    nx1: usize,
    /// Columns along x of the resting compartment.
    nx2: usize,
    /// Columns along z (both compartments).
    nz: usize,
}

impl Layout {
    /// About `particles` particles `DEPTH` layers deep on a square-ish footprint, of which the
    /// fraction `active` (rounded to whole columns along x, at least one each) is stirred.
    fn new(particles: usize, active: f64) -> Self {
        let columns = particles as f64 / DEPTH as f64;
        let nz = (columns.sqrt().round() as usize).max(2);
        let nx = ((columns / nz as f64).round() as usize).max(2);
        let nx1 = ((active * nx as f64).round() as usize).clamp(1, nx - 1);
        Self {
            nx1,
            nx2: nx - nx1,
            nz,
        }
    }
}

/// The body force on the stirred compartment: before every substep the horizontal velocity of
/// each of its particles is relaxed towards the field of the stream function
/// `psi = A sin(pi x / Lx) sin(m pi z / Lz)` (a row of `m` counter-rotating, near-square cells
/// along z: divergence-free and tangent to every wall, so it drives no water into them, as a
/// solid-body rotation of a long compartment would), by the fraction `dt / DRIVE_TAU`.
#[derive(Debug, Clone)]
struct Drive {
    /// The stirred particles.
    ids: Vec<ParticleId>,
    /// Compartment length along x and z, m (its inner faces start at x = z = 0).
    lx: f32,
    lz: f32,
    /// Cells along z.
    cells: usize,
    /// Amplitude of the stream function, m²/s.
    amplitude: f32,
}

impl Drive {
    fn new(ids: &ParticleIds, layout: Layout) -> Self {
        let lx = layout.nx1 as f32 * SPACING;
        let lz = layout.nz as f32 * SPACING;
        let cells = ((layout.nz as f32 / layout.nx1 as f32).round() as usize).max(1);
        let pi = std::f32::consts::PI;
        let speed = DRIVE_SPEED * (G * SPACING).sqrt();
        // the larger of the two components' peaks is `speed`
        let amplitude = speed / (pi / lx).max(cells as f32 * pi / lz);
        Self {
            ids: (0..ids.len()).filter_map(|k| ids.get(k)).collect(),
            lx,
            lz,
            cells,
            amplitude,
        }
    }

    /// The stirring field at `p`, m/s.
    fn target(&self, p: Vector) -> Vector {
        let pi = std::f32::consts::PI;
        let (ax, az) = (pi * p.x / self.lx, self.cells as f32 * pi * p.z / self.lz);
        Vector::new(
            self.amplitude * self.cells as f32 * pi / self.lz * ax.sin() * az.cos(),
            0.0,
            -self.amplitude * pi / self.lx * ax.cos() * az.sin(),
        )
    }

    /// Relaxes the stirred particles' velocities for a substep of `dt` (through
    /// `set_velocity`, which wakes them).
    fn apply(&self, world: &mut FluidWorld, dt: f32) -> SphResult<()> {
        let k = (dt / DRIVE_TAU).min(1.0);
        for &id in &self.ids {
            let Some(p) = world.particle(id) else {
                continue;
            };
            let t = self.target(p.position);
            let v = p.velocity;
            let h = Vector::new(v.x + k * (t.x - v.x), v.y, v.z + k * (t.z - v.z));
            world.set_velocity(id, h)?;
        }
        Ok(())
    }
}

/// The pressure field of the settled pool (before the drive starts), in `rho0 g spacing`
/// (spacings of hydrostatic head).
#[derive(Debug, Clone, Serialize)]
pub struct SettledPressure {
    /// Largest pressure of any particle.
    pub head_max: f32,
    /// Height of that particle above the floor, spacings.
    pub head_max_height: f32,
    /// Its distance to the nearest side wall of its compartment, spacings.
    pub head_max_wall_distance: f32,
    /// Per layer one spacing thick, from the floor up.
    pub layers: Vec<LayerPressure>,
}

/// The pressures of one layer of the settled pool, in `rho0 g spacing`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct LayerPressure {
    /// Mean of the particles at least 3 spacings from every side wall (none in a pool too
    /// small to have such particles).
    pub interior_mean: Option<f32>,
    /// Largest of the particles within 1 spacing of a side wall (the wall ring).
    pub wall_max: Option<f32>,
}

/// What `sleepy-sph bench --scene partly-active` measured: the JSON of the other benchmarks
/// (`step_time_s`, `wall_s` and `processed_mean` of the timed substep calls only, the drive
/// excluded) and the figures of the partly active pool.
#[derive(Debug, Clone, Serialize)]
pub struct PartlyActiveResult {
    /// The figures every benchmark reports.
    #[serde(flatten)]
    pub bench: BenchResult,
    /// The requested stirred fraction `--active`.
    pub active_requested: f64,
    /// Particles of the stirred compartment / all particles.
    pub compartment_share: f64,
    /// Particles of the stirred compartment.
    pub stirred_particles: usize,
    /// Mean `processed / particles` over the timed substeps (Awake + Intermediate: `a`).
    pub processed_share: f64,
    /// Mean Awake share over the timed substeps.
    pub awake_share: f64,
    /// Mean Intermediate share over the timed substeps.
    pub intermediate_share: f64,
    /// Awake + Intermediate particles of the resting compartment after the timed substeps.
    pub resting_active: usize,
    /// Mean time step of the timed substeps, s.
    pub substep_dt_mean: f64,
    /// Stage times per timed substep, s.
    pub stage_times_per_step_s: StageTimes,
    /// Every particle asleep at the end of the settle (sleeping modes).
    pub settled: bool,
    /// Wall time of the untimed settle, s.
    pub settle_wall_s: f64,
    /// Simulated seconds of the untimed drive before the timing.
    pub drive_warmup_s: f64,
    /// Worker threads of the settle and the drive's warm-up.
    pub settle_threads: usize,
    /// The settled pool's pressures.
    pub settled_pressure: SettledPressure,
    /// Water depth, spacings.
    pub depth_spacings: usize,
    /// Gap between the compartments' facing inner faces, spacings.
    pub gap_spacings: f32,
    /// Largest speed of the stirring field, m/s.
    pub drive_speed: f32,
    /// Cells of the stirring field.
    pub drive_cells: usize,
    /// Compartment columns (x of the stirred one, x of the resting one, z).
    pub columns: [usize; 3],
}

/// Checks `--active`: a finite number strictly between 0 and 1.
pub fn check_active(active: f64) -> Result<(), String> {
    if active.is_finite() && active > 0.0 && active < 1.0 {
        Ok(())
    } else {
        Err(format!(
            "--active must be a number between 0 and 1 (exclusive), got {active}"
        ))
    }
}

/// The settled pool's pressure figures ([`SettledPressure`]).
fn settled_pressure(world: &FluidWorld, layout: Layout, gap: f32) -> SettledPressure {
    let s = SPACING;
    let unit = world.fluid_params().rest_density * G * s;
    let x2 = (layout.nx1 as f32) * s + gap;
    let mut out = SettledPressure {
        head_max: f32::NEG_INFINITY,
        head_max_height: 0.0,
        head_max_wall_distance: 0.0,
        layers: Vec::new(),
    };
    // per layer: interior sum and count, wall-ring max
    let mut acc: Vec<(f64, usize, Option<f32>)> = Vec::new();
    for p in world.particles() {
        let q = p.position;
        // the x range of the compartment the particle is in
        let (lo, hi) = if q.x < x2 {
            (0.0, layout.nx1 as f32 * s)
        } else {
            (x2, x2 + layout.nx2 as f32 * s)
        };
        let wall = (q.x - lo)
            .min(hi - q.x)
            .min(q.z)
            .min(layout.nz as f32 * s - q.z)
            / s;
        let head = p.pressure / unit;
        if head > out.head_max {
            out.head_max = head;
            out.head_max_height = q.y / s;
            out.head_max_wall_distance = wall;
        }
        let j = (q.y / s).max(0.0) as usize;
        if acc.len() <= j {
            acc.resize(j + 1, (0.0, 0, None));
        }
        let a = &mut acc[j];
        if wall >= 3.0 {
            a.0 += head as f64;
            a.1 += 1;
        } else if wall < 1.0 {
            a.2 = Some(a.2.map_or(head, |m: f32| m.max(head)));
        }
    }
    out.layers = acc
        .into_iter()
        .map(|(sum, n, wall_max)| LayerPressure {
            interior_mean: (n > 0).then(|| (sum / n as f64) as f32),
            wall_max,
        })
        .collect();
    out
}

/// Runs the benchmark: builds the divided pool, settles it and warms the drive up (untimed, on
/// all cores), then times `opts.steps` substeps on the current rayon pool.
pub fn run(opts: &BenchOptions) -> Result<PartlyActiveResult, Box<dyn std::error::Error>> {
    let active = opts.active;
    check_active(active)?;
    if !(opts.warmup_s.is_finite() && opts.warmup_s >= 0.0) {
        return Err(format!("--warmup must be non-negative, got {}", opts.warmup_s).into());
    }
    let layout = Layout::new(opts.particles, active);
    let s = SPACING;
    let depth = DEPTH as f32 * s;
    let mut world = FluidWorldBuilder::new()
        .solver(opts.solver)
        .sleep(opts.sleep)
        .spacing(s)
        .speed_of_sound(SpeedOfSound::Fixed(10.0 * (2.0 * G * depth).sqrt()))
        .build()?;
    // no fluid particle of one compartment within the support of one of the other: facing
    // particles are gap + s apart, a wall's samples and the fluid behind the other wall
    // gap - 0.1 s (the samples sit 0.6 s behind the inner face)
    let gap = world.kernel().support() + s;
    let height = depth + FREEBOARD * s;
    let (l1, l2, lz) = (
        layout.nx1 as f32 * s,
        layout.nx2 as f32 * s,
        layout.nz as f32 * s,
    );
    let x2 = l1 + gap;
    world.add_box_tank(
        Vector::ZERO,
        Vector::new(l1, height, lz),
        BoundaryOptions::default(),
    )?;
    world.add_box_tank(
        Vector::new(x2, 0.0, 0.0),
        Vector::new(x2 + l2, height, lz),
        BoundaryOptions::default(),
    )?;
    let stirred = world.add_block(Vector::ZERO, Vector::new(l1, depth, lz))?;
    world.add_block(Vector::new(x2, 0.0, 0.0), Vector::new(x2 + l2, depth, lz))?;
    let drive = Drive::new(&stirred, layout);

    // untimed: settle and warm the drive up on all cores
    let settle_threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settle_threads)
        .build()?;
    let sleeping = opts.sleep != SleepMode::Off;
    let wall0 = Instant::now();
    let (settle_s, settled, pressure, dt) = pool.install(|| -> SphResult<_> {
        let settle_s = settle(&mut world, sleeping)?;
        let settled = sleeping && world.state_counts().asleep == world.num_particles();
        let pressure = settled_pressure(&world, layout, gap);
        let mut dt = 0.0f32;
        let end = world.time() + opts.warmup_s as f64;
        while world.time() < end {
            drive.apply(&mut world, dt)?;
            dt = world.substep(1.0)?.dt;
        }
        Ok((settle_s, settled, pressure, dt))
    })?;
    let settle_wall_s = wall0.elapsed().as_secs_f64();
    drop(pool);

    // timed: the substep calls only
    let t_sim0 = world.time();
    let mut times = StageTimes::default();
    let (mut rebuilds, mut processed, mut awake, mut intermediate) = (0u32, 0usize, 0usize, 0usize);
    let mut wall = Duration::ZERO;
    let mut dt = dt;
    for _ in 0..opts.steps {
        drive.apply(&mut world, dt)?;
        let start = Instant::now();
        let st = world.substep(1.0)?;
        wall += start.elapsed();
        times.add(&st.times);
        rebuilds += st.rebuilt_neighbors as u32;
        processed += st.processed;
        awake += st.awake;
        intermediate += st.intermediate;
        dt = st.dt;
    }
    let simulated = world.time() - t_sim0;
    let timed = Timed {
        times,
        rebuilds,
        processed,
        wall: wall.as_secs_f64(),
        simulated,
    };
    let bench = BenchResult::measured("partly-active".into(), &world, opts, &timed, settle_s);
    let n = world.num_particles();
    let per_step = |sum: usize| sum as f64 / (n as f64 * opts.steps as f64);
    let resting_active = world
        .particles()
        .filter(|p| !stirred.contains(p.id) && p.state != ParticleState::Asleep)
        .count();
    let steps = opts.steps as f64;
    Ok(PartlyActiveResult {
        bench,
        active_requested: active,
        compartment_share: stirred.len() as f64 / n as f64,
        stirred_particles: stirred.len(),
        processed_share: per_step(processed),
        awake_share: per_step(awake),
        intermediate_share: per_step(intermediate),
        resting_active,
        substep_dt_mean: simulated / steps,
        stage_times_per_step_s: StageTimes {
            classify: times.classify / steps,
            neighbors: times.neighbors / steps,
            density: times.density / steps,
            forces: times.forces / steps,
            time_step: times.time_step / steps,
            integrate: times.integrate / steps,
            solids: times.solids / steps,
            finish: times.finish / steps,
        },
        settled,
        settle_wall_s,
        drive_warmup_s: opts.warmup_s as f64,
        settle_threads,
        settled_pressure: pressure,
        depth_spacings: DEPTH,
        gap_spacings: gap / s,
        drive_speed: DRIVE_SPEED * (G * s).sqrt(),
        drive_cells: drive.cells,
        columns: [layout.nx1, layout.nx2, layout.nz],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_shares() {
        let l = Layout::new(200_000, 0.1);
        assert_eq!((l.nx1 + l.nx2, l.nz), (119, 120));
        assert_eq!(l.nx1, 12);
        let l = Layout::new(3000, 0.25);
        assert!(
            (l.nx1 as f64 / (l.nx1 + l.nx2) as f64 - 0.25).abs() <= 0.05,
            "{l:?}"
        );
    }

    #[test]
    fn active_is_checked() {
        for bad in [0.0, 1.0, 1.5, -1.0, f64::NAN, f64::INFINITY] {
            assert!(check_active(bad).unwrap_err().contains("--active"), "{bad}");
        }
        assert!(check_active(0.5).is_ok());
    }
}
