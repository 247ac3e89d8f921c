//! The per-particle passes of a WCSPH step: density and pressure (eqs 2, 3), forces (eqs 4, 5,
//! 7 and the Akinci boundary terms), and symplectic Euler integration.
//!
//! Pressure acceleration:
//!
//! ```text
//! a_i = - sum_j m (p_i + p_j) / (rho_i rho_j) grad W_ij  -  sum_b psi_b p_i / rho_i^2 grad W_ib
//! ```
//!
//! This is the paper's eq 4 without its factor 1/2: as printed, eq 4 (Müller et al. 2003) is
//! half the SPH estimate of `grad p / rho` (`sum_j V_j (p_i + p_j) grad W_ij ≈ grad p`), so a
//! column at rest would carry twice the hydrostatic pressure. The pair term stays symmetric, so
//! momentum is conserved pair by pair.
//!
//! Every pass is a gather over the particle's own neighbour list, parallel over fixed chunks of
//! particles: no particle writes another's data, and each result depends only on the particle's
//! neighbour list order, never on the number of threads.

use super::eqs::{BoundaryView, Eqs, FluidView};
use super::lists::ActiveView;
use super::neighbors::{CHUNK, NeighborLists};
use super::scatter::Scatter;
use super::simd;
use crate::boundary::WallWeights;
use crate::fluid::Row;
use crate::math::Vector;
use rayon::prelude::*;

/// Which distance to the neighbours' mass centre the sleeping criteria need.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Centroid {
    None,
    /// Fluid neighbours weighted by their mass and boundary samples weighted by `psi` (the
    /// paper's `d_i`, "the normalized center of mass of its neighbors", with the walls' Akinci
    /// masses counted, so that a layer touching a wall is not surface), for every member that
    /// is Awake or Intermediate (`every_member`, the paper's criterion reads it there) or for
    /// those that are not Awake (the adaptive criteria compare it only there). The first value
    /// after a particle stops becomes its reference (`d_ref`, NaN until then; only the adaptive
    /// mode reads it).
    WithBoundary {
        /// Also for the Awake members.
        every_member: bool,
    },
}

/// Outputs of the density pass, written at the slots of the active particles.
pub(crate) struct DensityOut<'a> {
    pub density: &'a mut [f32],
    pub pressure: &'a mut [f32],
    /// Mean distance to fluid neighbours (written when the repulsive force uses it).
    pub mean_dist: &'a mut [f32],
    /// Distance to the neighbours' mass centre (written unless `centroid` is `None`).
    pub centroid_dist: &'a mut [f32],
    /// Reference distance of stopped particles (set where NaN, adaptive mode).
    pub centroid_ref: &'a mut [f32],
    /// Fluid neighbours within the support, saturated (written when not empty: sleeping on).
    pub neighbours: &'a mut [u8],
}

/// Density (eq 2 with Akinci boundary terms) and pressure (eq 3) of every particle of `active`
/// that is Awake or Intermediate, and the distances the repulsive force and the sleeping
/// criteria need.
#[allow(clippy::too_many_arguments)]
pub(crate) fn density_pass(
    eqs: &Eqs,
    rows: &[Row],
    brows: &[Row],
    lists: &NeighborLists,
    active: &[u32],
    state: &[u8],
    centroid: Centroid,
    walls: &WallWeights,
    out: DensityOut,
) {
    let w0 = eqs.kernel.w(0.0);
    let want_md = eqs.repulsive() && eqs.rep_mean;
    let dens = Scatter::new(out.density);
    let pres = Scatter::new(out.pressure);
    let mdist = Scatter::new(out.mean_dist);
    let cdist = Scatter::new(out.centroid_dist);
    let dref = Scatter::new(out.centroid_ref);
    let want_count = !out.neighbours.is_empty();
    let nbrs = Scatter::new(out.neighbours);
    let mass = eqs.mass;
    active.par_chunks(CHUNK).enumerate().for_each(|(c, ids)| {
        for (k, &i) in ids.iter().enumerate() {
            let i = i as usize;
            if state[i] > crate::fluid::ParticleState::Intermediate as u8 {
                continue;
            }
            let (fl, bl) = lists.of(c * CHUNK + k);
            let p = rows[i].pos();
            let want_c = match centroid {
                Centroid::None => false,
                Centroid::WithBoundary { every_member } => {
                    every_member || state[i] != crate::fluid::ParticleState::Awake as u8
                }
            };
            let extra = if want_md || want_c {
                simd::Extra::All
            } else if want_count {
                simd::Extra::Count
            } else {
                simd::Extra::None
            };
            let s = simd::density_sums(eqs, rows, brows, fl, bl, p, extra);
            let mut rho = mass * w0 + mass * s.wf + s.wb;
            if !walls.is_empty() {
                rho += walls.density(p);
            }
            // SAFETY: `active` names each slot once; nothing else touches these slots now.
            unsafe {
                dens.write(i, rho);
                pres.write(i, eqs.pressure(rho));
                if want_count {
                    nbrs.write(i, s.count.min(crate::fluid::UNCOUNTED as u32) as u8);
                }
                if want_md {
                    let md = if s.count > 0 {
                        s.sum_r / s.count as f32
                    } else {
                        eqs.kernel.h()
                    };
                    mdist.write(i, md);
                }
                match centroid {
                    Centroid::None => {}
                    Centroid::WithBoundary { .. } if want_c => {
                        let w = mass * s.count as f32 + s.psi;
                        let d = if w > 0.0 {
                            (s.cf * mass + s.cb).length() / w
                        } else {
                            f32::INFINITY
                        };
                        cdist.write(i, d);
                        let r = dref.get(i);
                        if r.is_nan() {
                            *r = d;
                        }
                    }
                    Centroid::WithBoundary { .. } => {}
                }
            }
        }
    });
}

/// Writes the pressure terms neighbours read into the rows of the active particles that are
/// Awake or Intermediate: `p / rho` and `1 / rho`.
pub(crate) fn pack_pass(
    rows: &mut [Row],
    density: &[f32],
    pressure: &[f32],
    active: &[u32],
    state: &[u8],
) {
    let rows = Scatter::new(rows);
    active.par_chunks(CHUNK).for_each(|ids| {
        for &i in ids {
            let i = i as usize;
            if state[i] > crate::fluid::ParticleState::Intermediate as u8 {
                continue;
            }
            let inv = 1.0 / density[i];
            // SAFETY: `active` names each slot once.
            let r = unsafe { rows.get(i) };
            r.0[3] = pressure[i] * inv;
            r.0[7] = inv;
        }
    });
}

/// Result of the force pass over one chunk.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ChunkForces {
    /// Largest |a| in the chunk.
    pub a_max: f32,
    /// Largest |v| in the chunk (before integration).
    pub v_max: f32,
    /// Largest coordinate magnitude `max(|x|, |y|, |z|)` in the chunk (before integration).
    pub x_max: f32,
    /// First particle (index) whose state or acceleration is not finite.
    pub bad: Option<u32>,
}

/// Accelerations of the Awake particles of `active`: pressure (eq 4, or eq 7 for pairs with a
/// negative pressure), viscosity (eq 5 in the `2 (d + 2)` form), gravity and the Akinci
/// boundary terms.
pub(crate) fn force_pass(
    eqs: &Eqs,
    fluid: FluidView,
    bview: BoundaryView,
    active: ActiveView,
    walls: &WallWeights,
    acc: &mut [Vector],
    out: &mut Vec<ChunkForces>,
) {
    let FluidView {
        rows,
        density,
        pressure,
        mean_dist,
    } = fluid;
    let ActiveView {
        slots: active,
        lists,
        state,
    } = active;
    out.clear();
    out.resize(active.len().div_ceil(CHUNK), ChunkForces::default());
    let accs = Scatter::new(acc);
    active
        .par_chunks(CHUNK)
        .zip(out.par_iter_mut())
        .enumerate()
        .for_each(|(c, (ids, o))| {
            let mut a_max2 = 0.0f32;
            let mut v_max2 = 0.0f32;
            let mut x_max = 0.0f32;
            for (k, &i) in ids.iter().enumerate() {
                let i = i as usize;
                if state[i] != crate::fluid::ParticleState::Awake as u8 {
                    continue;
                }
                let pos = c * CHUNK + k;
                let mut ai = force_on(
                    eqs, rows, bview, lists, density, pressure, mean_dist, i, pos,
                );
                if !walls.is_empty() {
                    // with the repulsive handling a negative pressure gets no wall term (eq 7
                    // is for pairs; a wall does not pull)
                    let pw = if eqs.repulsive() {
                        pressure[i].max(0.0)
                    } else {
                        pressure[i]
                    };
                    ai += walls.pressure_acc(rows[i].pos(), pw, density[i]);
                }
                // SAFETY: `active` names each slot once.
                unsafe { accs.write(i, ai) };
                let a2 = ai.length_squared();
                let finite = a2.is_finite() && rows[i].0.iter().all(|v| v.is_finite());
                if !finite {
                    if o.bad.is_none() {
                        o.bad = Some(pos as u32);
                    }
                } else {
                    a_max2 = a_max2.max(a2);
                    v_max2 = v_max2.max(rows[i].vel().length_squared());
                    x_max = x_max.max(rows[i].pos().abs().max_element());
                }
            }
            o.a_max = a_max2.sqrt();
            o.v_max = v_max2.sqrt();
            o.x_max = x_max;
        });
}

/// Acceleration of particle `i` (at position `pos` of the active set): its neighbour sums
/// and gravity.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn force_on(
    eqs: &Eqs,
    rows: &[Row],
    bview: BoundaryView,
    lists: &NeighborLists,
    density: &[f32],
    pressure: &[f32],
    mean_dist: &[f32],
    i: usize,
    pos: usize,
) -> Vector {
    let (fl, bl) = lists.of(pos);
    let a = simd::force_sums(
        eqs,
        rows,
        bview,
        mean_dist,
        fl,
        bl,
        i,
        pressure[i],
        density[i],
    );
    a + eqs.gravity
}

/// Symplectic Euler for the Awake particles of `active`: `v += a dt`, `x += v dt`. Returns the
/// largest new speed.
pub(crate) fn integrate_pass(
    rows: &mut [Row],
    acc: &[Vector],
    active: &[u32],
    state: &[u8],
    dt: f32,
) -> f32 {
    let rows = Scatter::new(rows);
    active
        .par_chunks(CHUNK)
        .map(|ids| {
            let mut v2max = 0.0f32;
            for &i in ids {
                let i = i as usize;
                if state[i] != crate::fluid::ParticleState::Awake as u8 {
                    continue;
                }
                // SAFETY: `active` names each slot once.
                let r = unsafe { rows.get(i) };
                let v = r.vel() + acc[i] * dt;
                let x = r.pos() + v * dt;
                r.set_vel(v);
                r.set_pos(x);
                v2max = v2max.max(v.length_squared());
            }
            v2max
        })
        .reduce(|| 0.0, f32::max)
        .sqrt()
}
