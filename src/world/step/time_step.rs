//! Stage 5, time step: the largest stable substep (CFL on the speed of sound and the flow,
//! acceleration, viscosity; see `solver::timestep`).

use super::super::FluidWorld;
use crate::error::{SphError, SphResult};
use crate::params::FIXED_DT_MAX_OVER_CFL;
use crate::solver::timestep::time_step;
use crate::stats::DtLimit;

impl FluidWorld {
    /// The substep and the condition that set it.
    pub(super) fn time_step_stage(&self, c_s: f32, a_max: f32, max_dt: f32) -> (f32, DtLimit) {
        time_step(
            &self.solver,
            self.kernel.h(),
            c_s,
            self.v_max.max(self.boundary.v_max),
            a_max,
            self.fluid.kinematic_viscosity(c_s),
            max_dt,
        )
    }

    /// Refuses a step when a particle's speed cannot be squared in `f32` (a kick above about
    /// 1.8e19 m/s makes the largest speed, and with it the CFL condition, infinite): the error
    /// names the lowest such id and nothing of the substep has run.
    pub(super) fn check_speeds(&self) -> SphResult<()> {
        if self.v_max.is_finite() {
            return Ok(());
        }
        let p = &self.particles;
        let worst = (0..p.len())
            .filter(|&i| p.state[i] != crate::fluid::DEAD && !p.rows[i].vel().length().is_finite())
            .map(|i| p.id[i])
            .min();
        match worst {
            Some(id) => Err(SphError::NonFinite {
                id: crate::world::ParticleId::from_raw(id),
                what: "speed |v| overflows f32 (the CFL time step would be zero)".into(),
                step: self.steps,
                time: self.time,
            }),
            None => Ok(()),
        }
    }

    /// Refuses a fixed time step more than [`FIXED_DT_MAX_OVER_CFL`] times the acoustic CFL
    /// limit (checked before anything of the substep runs).
    pub(super) fn check_fixed_dt(&self, c_s: f32) -> SphResult<()> {
        let Some(fixed) = self.solver.fixed_dt else {
            return Ok(());
        };
        let cfl = self.solver.cfl_factor * self.kernel.h() / c_s;
        if fixed > FIXED_DT_MAX_OVER_CFL * cfl {
            return Err(SphError::invalid(
                "solver.fixed_dt",
                format!(
                    "{fixed} s is {:.1} times the acoustic CFL limit cfl_factor h / c_s = \
                     {cfl:.3e} s (c_s = {c_s} m/s); at most {FIXED_DT_MAX_OVER_CFL} times is \
                     accepted (and clamped to the stable step)",
                    fixed / cfl
                ),
            ));
        }
        Ok(())
    }
}
