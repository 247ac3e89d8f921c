//! The adaptive time step (README, "The physics, briefly").

use crate::params::SolverParams;
use crate::stats::DtLimit;

/// The largest `dt` meeting the CFL, force and viscous conditions with smoothing length `h`,
/// capped by `max_dt` (or, with a fixed step, that step) and `remaining`.
pub fn time_step(
    p: &SolverParams,
    h: f32,
    c_s: f32,
    v_max: f32,
    a_max: f32,
    nu: f32,
    remaining: f32,
) -> (f32, DtLimit) {
    let (mut dt, mut limit) = match p.fixed_dt {
        Some(fixed) => (fixed, DtLimit::Fixed),
        None => (p.max_dt, DtLimit::MaxDt),
    };
    let mut take = |cand: f32, l: DtLimit| {
        if cand < dt {
            dt = cand;
            limit = l;
        }
    };
    take(p.cfl_factor * h / (c_s + v_max), DtLimit::Cfl);
    if a_max > 0.0 {
        take(p.force_factor * (h / a_max).sqrt(), DtLimit::Force);
    }
    if nu > 0.0 {
        take(p.viscous_factor * h * h / nu, DtLimit::Viscous);
    }
    take(remaining, DtLimit::FrameEnd);
    (dt, limit)
}
