//! Statistics of steps and frames.

use crate::math::Vector;
use serde::Serialize;

/// Which condition set the time step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DtLimit {
    /// `cfl_factor * h / (c_s + |v|max)`.
    Cfl,
    /// `force_factor * sqrt(h / |a|max)`.
    Force,
    /// `viscous_factor * h^2 / nu`.
    Viscous,
    /// [`crate::SolverParams::max_dt`].
    MaxDt,
    /// [`crate::SolverParams::fixed_dt`] (no stability condition allowed less).
    Fixed,
    /// The end of the frame.
    FrameEnd,
}

/// Wall time spent in each stage of the substep (in the order they run), in seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimes {
    /// Classification of the sleeping strategy and the active set's upkeep after it.
    pub classify: f64,
    /// The step's set-up, re-sorting particles into cell order and building neighbour lists.
    pub neighbors: f64,
    /// Density and pressure.
    pub density: f64,
    /// Forces on the fluid and reactions on the boundary objects.
    pub forces: f64,
    /// The time step.
    pub time_step: f64,
    /// Integration.
    pub integrate: f64,
    /// The solid pass.
    pub solids: f64,
    /// The step's bookkeeping (measured forces, clock, counts).
    pub finish: f64,
}

impl StageTimes {
    /// Sum of all stages.
    pub fn total(&self) -> f64 {
        self.classify
            + self.neighbors
            + self.density
            + self.forces
            + self.time_step
            + self.integrate
            + self.solids
            + self.finish
    }

    /// Adds another set of stage times to this one.
    pub fn add(&mut self, o: &StageTimes) {
        self.classify += o.classify;
        self.neighbors += o.neighbors;
        self.density += o.density;
        self.forces += o.forces;
        self.time_step += o.time_step;
        self.integrate += o.integrate;
        self.solids += o.solids;
        self.finish += o.finish;
    }
}

/// Number of fluid particles in each sleeping state ([`crate::FluidWorld::state_counts`]).
/// With sleeping off every particle is Awake.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct StateCounts {
    /// Awake particles: moving, fully simulated.
    pub awake: usize,
    /// Intermediate particles: next to Awake ones, their density and pressure updated.
    pub intermediate: usize,
    /// Asleep particles: frozen, not processed.
    pub asleep: usize,
}

impl StateCounts {
    /// Total number of particles.
    pub fn total(&self) -> usize {
        self.awake + self.intermediate + self.asleep
    }
}

/// Density error of the fluid ([`crate::FluidWorld::density_error`]): the compression
/// `max(0, rho / rho0 - 1)` of each fluid particle (expansion counts as 0), as a fraction of
/// the rest density (0.01 is 1 %).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct DensityError {
    /// Mean compression over the fluid particles.
    pub mean: f32,
    /// Largest compression of a fluid particle.
    pub max: f32,
}

/// What one substep did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepStats {
    /// Time step taken, in seconds.
    pub dt: f32,
    /// Which condition set `dt`.
    pub dt_limit: DtLimit,
    /// Whether the particles were re-sorted and the neighbour lists rebuilt in this step.
    pub rebuilt_neighbors: bool,
    /// Largest particle speed after the step, m/s.
    pub max_speed: f32,
    /// Largest acceleration in the step, m/s².
    pub max_acceleration: f32,
    /// Awake particles in the step.
    pub awake: usize,
    /// Intermediate particles in the step.
    pub intermediate: usize,
    /// Asleep particles in the step.
    pub asleep: usize,
    /// Particles the step processed (density and pressure): Awake + Intermediate. The work
    /// counter of the sleeping strategy.
    pub processed: usize,
    /// Particles the solid pass put back out of a boundary object's solid in this step (the
    /// safety net behind sampled boundaries: a fast splash particle that passed the samples).
    pub solid_corrections: usize,
    /// Particles still inside a solid after the solid pass (squeezed between two solids closer
    /// than its stand-off); left where the last correction put them.
    pub solid_unresolved: usize,
    /// Particles removed in this step because they left the world's domain
    /// ([`crate::SolverParams::domain`]).
    pub escaped: usize,
    /// Particles the inflows added at the end of this step ([`crate::OpenBoundary`]).
    pub inflow: usize,
    /// Particles the outflows removed at the end of this step.
    pub outflow: usize,
    /// A fixed time step ([`crate::SolverParams::fixed_dt`]) was clamped in this step to the
    /// stability condition [`StepStats::dt_limit`] names.
    pub fixed_dt_clamped: bool,
    /// Particles that stopped in this step's classification (Awake to Intermediate or Asleep):
    /// the sleeping strategy zeroes their velocity.
    pub stopped: usize,
    /// Kinetic energy those particles carried, J: the energy sleeping removed in this step.
    pub sleep_energy_removed: f64,
    /// Momentum those particles carried, kg m/s: the momentum sleeping removed in this step.
    pub sleep_momentum_removed: Vector,
    /// Wall time per stage.
    pub times: StageTimes,
}

/// What one call to [`crate::FluidWorld::step_frame`] did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameReport {
    /// Substeps taken.
    pub substeps: u32,
    /// Simulated time covered, in seconds (equals the requested frame time unless
    /// `reached_substep_cap`).
    pub simulated: f64,
    /// The frame ended early because it reached [`crate::SolverParams::max_substeps_per_frame`].
    pub reached_substep_cap: bool,
    /// Smallest and largest substep.
    pub dt_min: f32,
    /// Largest substep.
    pub dt_max: f32,
    /// How many substeps rebuilt the neighbour lists.
    pub neighbor_rebuilds: u32,
    /// Particles put back out of solids, summed over the substeps
    /// ([`StepStats::solid_corrections`]).
    pub solid_corrections: u64,
    /// Particles left inside a solid, summed over the substeps
    /// ([`StepStats::solid_unresolved`]).
    pub solid_unresolved: u64,
    /// Particles removed because they left the domain, summed over the substeps
    /// ([`StepStats::escaped`]).
    pub escaped: u64,
    /// Particles the inflows added, summed over the substeps ([`StepStats::inflow`]).
    pub inflow: u64,
    /// Particles the outflows removed, summed over the substeps ([`StepStats::outflow`]).
    pub outflow: u64,
    /// Substeps whose fixed time step was clamped to a stability condition
    /// ([`StepStats::fixed_dt_clamped`]).
    pub fixed_dt_clamped: u32,
    /// Kinetic energy the sleeping strategy removed, J, summed over the substeps
    /// ([`StepStats::sleep_energy_removed`]).
    pub sleep_energy_removed: f64,
    /// Momentum the sleeping strategy removed, kg m/s, summed over the substeps
    /// ([`StepStats::sleep_momentum_removed`]).
    pub sleep_momentum_removed: Vector,
    /// Wall time per stage, summed over the substeps.
    pub times: StageTimes,
}

impl FrameReport {
    /// The report of a frame that has taken no substep yet.
    pub fn empty() -> Self {
        Self {
            substeps: 0,
            simulated: 0.0,
            reached_substep_cap: false,
            dt_min: f32::INFINITY,
            dt_max: 0.0,
            neighbor_rebuilds: 0,
            solid_corrections: 0,
            solid_unresolved: 0,
            escaped: 0,
            inflow: 0,
            outflow: 0,
            fixed_dt_clamped: 0,
            sleep_energy_removed: 0.0,
            sleep_momentum_removed: Vector::ZERO,
            times: StageTimes::default(),
        }
    }

    /// Counts one more substep.
    pub fn add(&mut self, s: &StepStats) {
        self.substeps += 1;
        self.simulated += s.dt as f64;
        self.dt_min = self.dt_min.min(s.dt);
        self.dt_max = self.dt_max.max(s.dt);
        self.neighbor_rebuilds += s.rebuilt_neighbors as u32;
        self.solid_corrections += s.solid_corrections as u64;
        self.solid_unresolved += s.solid_unresolved as u64;
        self.escaped += s.escaped as u64;
        self.inflow += s.inflow as u64;
        self.outflow += s.outflow as u64;
        self.fixed_dt_clamped += s.fixed_dt_clamped as u32;
        self.sleep_energy_removed += s.sleep_energy_removed;
        self.sleep_momentum_removed += s.sleep_momentum_removed;
        self.times.add(&s.times);
    }
}
