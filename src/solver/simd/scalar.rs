//! The portable scalar loops over a particle's neighbours: the reference the AVX2 loops of
//! [`super::avx2`] are compared with (`tests/simd.rs`), and the loops every machine without
//! AVX2 + FMA runs.

use super::super::eqs::{BoundaryPairInput, BoundaryView, DensitySums, Eqs, boundary_pair_acc};
use super::super::lists::{ChunkLists, FluidGrid};
use crate::fluid::Row;
use crate::grid::UniformGrid;
use crate::math::Vector;

/// Density sums of the particle at `p` (see [`DensitySums`]); computes every sum (the AVX2
/// version skips the centroid and distance sums unless `want_extra`).
pub(crate) fn density_sums(
    eqs: &Eqs,
    rows: &[Row],
    brows: &[Row],
    fl: &[u32],
    bl: &[u32],
    p: Vector,
    _want_extra: super::Extra,
) -> DensitySums {
    let mut s = DensitySums::default();
    for &j in fl {
        let d = p - rows[j as usize].pos();
        let r2 = d.length_squared();
        if r2 < eqs.support2 {
            let r = r2.sqrt();
            s.wf += eqs.kernel.w(r);
            s.sum_r += r;
            s.count += 1;
            s.cf += d;
        }
    }
    for &b in bl {
        let row = &brows[b as usize];
        let d = p - row.pos();
        let r2 = d.length_squared();
        if r2 < eqs.support2 {
            s.wb += row.0[3] * eqs.kernel.w(r2.sqrt());
            s.cb += d * row.0[3];
            s.psi += row.0[3];
        }
    }
    s
}

/// Acceleration of particle `i` from its fluid neighbours `fl` and boundary samples `bl`,
/// gravity excluded: pressure (eq 4, or eq 7 for pairs with a negative pressure), viscosity
/// (Monaghan's `2 (d + 2)` form, or Morris's), and the Akinci boundary terms.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn force_sums(
    eqs: &Eqs,
    rows: &[Row],
    bview: BoundaryView,
    mean_dist: &[f32],
    fl: &[u32],
    bl: &[u32],
    i: usize,
    p_i: f32,
    rho_i: f32,
) -> Vector {
    let ri = &rows[i];
    let xi = ri.pos();
    let vi = ri.vel();
    let inv_rho_i = 1.0 / rho_i;
    let kern = eqs.kernel;
    let rep = eqs.repulsive();
    let md_i = if rep && eqs.rep_mean {
        mean_dist[i]
    } else {
        0.0
    };
    // sum over fluid neighbours of coef * x_ij, split so that the 1/rho_i factor comes last
    let mut acc_p = Vector::ZERO;
    let mut acc_v = Vector::ZERO;
    for &j in fl {
        let rj = &rows[j as usize];
        let d = xi - rj.pos();
        let r2 = d.length_squared();
        if r2 >= eqs.support2 {
            continue;
        }
        let r = r2.sqrt();
        let g = kern.dw_dr(r) / r.max(1e-9 * kern.h());
        let inv_rho_j = rj.0[7];
        let p_over_rho_j = rj.0[3];
        let mut cp = p_i * inv_rho_j + p_over_rho_j;
        if rep && (p_i < 0.0 || p_over_rho_j < 0.0) {
            let inv_w = if eqs.rep_mean {
                eqs.inv_w_ref(0.5 * (md_i + mean_dist[j as usize]))
            } else {
                eqs.inv_w_rest
            };
            let f = kern.w(r) * inv_w;
            let f2 = f * f;
            // eq 4 for the non-negative pressure(s) of the pair, eq 7 for the negative one(s):
            // with k -> 0 this is `Clamp`, never a pair with its pressure push removed
            let pos = p_i.max(0.0) * inv_rho_j + p_over_rho_j.max(0.0);
            let neg = p_i.min(0.0) * inv_rho_j + p_over_rho_j.min(0.0);
            cp = pos - eqs.rep_k * neg * f2 * f2;
        }
        acc_p += d * (cp * g);
        let vij = vi - rj.vel();
        if eqs.morris {
            acc_v += vij * ((inv_rho_i + inv_rho_j) * r2 / (r2 + eqs.eps_h2) * g);
        } else {
            acc_v += d * ((inv_rho_i + inv_rho_j) * vij.dot(d) / (r2 + eqs.eps_h2) * g);
        }
    }
    let mut a = acc_p * (-eqs.mass * inv_rho_i) + acc_v * (0.5 * eqs.visc * eqs.mass);
    // boundary samples (Akinci 2012)
    let bi = BoundaryPairInput::new(eqs, xi, vi, p_i, rho_i, md_i);
    for &b in bl {
        a += boundary_pair_acc(eqs, &bi, bview, b as usize);
    }
    a
}

/// Builds the neighbour lists of the particles `ids` into `lists` (see
/// `NeighborLists::build`): for each, the fluid rows within `radius` (itself excluded) from
/// every grid, then the boundary rows, each particle's query reaching `radius + margin`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn build_lists(
    ids: &[u32],
    rows: &[Row],
    grids: &[FluidGrid],
    brows: &[Row],
    bgrid: &UniformGrid,
    radius: f32,
    margin: f32,
    lists: &mut ChunkLists,
) {
    let r2 = radius * radius;
    for &i in ids {
        let i = i as usize;
        let p = rows[i].pos();
        let reach = radius + margin;
        for g in grids {
            g.grid
                .for_each_span(p, reach.min(2.0 * g.grid.cell_size()), |a, b| {
                    for (j, r) in rows[g.offset + a..g.offset + b].iter().enumerate() {
                        let d = p - r.pos();
                        let j = g.offset + a + j;
                        if d.length_squared() < r2 && j != i {
                            lists.idx.push(j as u32);
                        }
                    }
                });
        }
        lists.off.push(lists.idx.len() as u32);
        bgrid.for_each_span(p, reach, |a, b| {
            for (j, r) in brows[a..b].iter().enumerate() {
                let d = p - r.pos();
                if d.length_squared() < r2 {
                    lists.idx.push((a + j) as u32);
                }
            }
        });
        lists.off.push(lists.idx.len() as u32);
    }
}
