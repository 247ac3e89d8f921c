//! Stage 8, finish: the step's bookkeeping once it has succeeded: drift and speeds for the
//! next step's neighbour and time-step checks, the measured forces handed to their objects,
//! the clock.

use super::super::FluidWorld;
use crate::solver::solids::SolidOutcome;
use crate::stats::StateCounts;

impl FluidWorld {
    /// Commits the substep of `dt` whose largest new speed is `v_max`; returns the state
    /// counts after it.
    pub(super) fn finish_stage(
        &mut self,
        dt: f32,
        v_max: f32,
        solids: &SolidOutcome,
    ) -> StateCounts {
        self.v_max = v_max;
        self.active.drift += v_max * dt;
        self.active.drift += solids.max_move;
        if self.boundary.n_measured > 0 {
            self.store_boundary_forces();
        }
        // the samples keep the velocities they were placed with until they are placed again:
        // each object's last placement speed stays in the next substep's CFL condition
        self.boundary.v_max = self
            .boundary
            .objects
            .iter()
            .flatten()
            .map(|b| b.speed)
            .fold(0.0, f32::max);
        self.last_dt = dt;
        self.time += dt as f64;
        self.steps += 1;
        self.state_counts()
    }
}
