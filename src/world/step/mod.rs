//! One substep, stage by stage, in the order of the paper's Algorithm 2 (Nie, Chen & Xiang
//! 2014; see docs/architecture.md): classify, neighbours, density, forces (pressure,
//! viscosity, boundary, reactions), time step, integrate, solids, escape, finish. Each stage is a
//! method of [`FluidWorld`] in its own module and is timed by [`stage`] into its own field of
//! [`StageTimes`].

mod classify;
mod density;
mod escape;
mod finish;
mod forces;
mod integrate;
mod neighbours;
mod solids;
mod time_step;

use super::FluidWorld;
use crate::error::SphResult;
use crate::math::Vector;
use crate::stats::{DtLimit, StageTimes, StepStats};
use std::time::Instant;

/// Runs `f`, adding its wall time to `slot`.
fn stage<R>(slot: &mut f64, f: impl FnOnce() -> R) -> R {
    let t = Instant::now();
    let r = f();
    *slot += t.elapsed().as_secs_f64();
    r
}

impl FluidWorld {
    /// Advances the fluid by one substep of at most `max_dt` (see [`FluidWorld::substep`]).
    pub(super) fn substep_inner(&mut self, max_dt: f32) -> SphResult<StepStats> {
        let mut t = StageTimes::default();
        let c_s = stage(&mut t.neighbors, || self.prepare());
        self.check_fixed_dt(c_s)?;
        self.check_speeds()?;
        let eqs = self.eqs(c_s);
        stage(&mut t.classify, || self.classify_stage(&eqs));
        let rebuilt = stage(&mut t.neighbors, || self.neighbour_stage());
        stage(&mut t.density, || self.density_stage(&eqs));
        let a_max = stage(&mut t.forces, || self.force_stage(&eqs))?;
        stage(&mut t.forces, || self.prescribe_open_buffers());
        let (dt, limit) = stage(&mut t.time_step, || {
            self.time_step_stage(c_s, a_max, max_dt)
        });
        let v_max = stage(&mut t.integrate, || self.integrate_stage(dt, a_max))?;
        let solids = stage(&mut t.solids, || self.solid_stage(dt))?;
        let escaped = stage(&mut t.finish, || self.escape_stage())?;
        let open = stage(&mut t.finish, || self.open_flow_stage(dt))?;
        let counts = stage(&mut t.finish, || self.finish_stage(dt, v_max, &solids));
        let (stopped, m) = (self.active.stopped, self.particle_mass() as f64);
        Ok(StepStats {
            dt,
            dt_limit: limit,
            rebuilt_neighbors: rebuilt,
            max_speed: v_max,
            max_acceleration: a_max,
            awake: counts.awake,
            intermediate: counts.intermediate,
            asleep: counts.asleep,
            processed: counts.awake + counts.intermediate,
            solid_corrections: solids.moved,
            solid_unresolved: solids.unresolved,
            fixed_dt_clamped: self.solver.fixed_dt.is_some()
                && matches!(limit, DtLimit::Cfl | DtLimit::Force | DtLimit::Viscous),
            escaped,
            inflow: open.added,
            outflow: open.removed,
            stopped: stopped.count,
            sleep_energy_removed: stopped.half_v2 * m,
            sleep_momentum_removed: Vector::new(
                (stopped.v[0] * m) as f32,
                (stopped.v[1] * m) as f32,
                (stopped.v[2] * m) as f32,
            ),
            times: t,
        })
    }
}
