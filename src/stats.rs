//! Statistics of steps and frames.

pub use crate::solver::timestep::DtLimit;
use serde::Serialize;

/// Wall time spent in each stage of the pipeline, in seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimes {
    /// Re-sorting particles into cell order and building neighbour lists.
    pub neighbors: f64,
    /// Density and pressure.
    pub density: f64,
    /// Forces.
    pub forces: f64,
    /// Time step and integration.
    pub integrate: f64,
}

impl StageTimes {
    /// Sum of all stages.
    pub fn total(&self) -> f64 {
        self.neighbors + self.density + self.forces + self.integrate
    }

    /// Adds another set of stage times to this one.
    pub fn add(&mut self, o: &StageTimes) {
        self.neighbors += o.neighbors;
        self.density += o.density;
        self.forces += o.forces;
        self.integrate += o.integrate;
    }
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
    /// Wall time per stage, summed over the substeps.
    pub times: StageTimes,
}
