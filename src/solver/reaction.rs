//! Reaction forces on boundary objects (Akinci 2012): every force a boundary sample puts on a
//! fluid particle is put back, negated, on the sample's object, as a force and a torque about
//! the object's reference point (its centre of mass).
//!
//! The pass is a gather over the Awake and Intermediate particles' boundary lists (Asleep ones
//! press through their recorded forces, `world/resting.rs`), like the force pass, and uses
//! the same pair term ([`super::wcsph::boundary_pair_acc`]); it skips every pair whose object
//! does not measure its force, so walls cost nothing. Sums are per chunk of particles (in
//! particle order), then over chunks in chunk order, in `f64`: the result does not depend on
//! the number of threads.

use super::eqs::{BoundaryPairInput, BoundaryView, Eqs, FluidView, boundary_pair_acc};
use super::lists::ActiveView;
use super::neighbors::CHUNK;
use crate::fluid::ParticleState;
use crate::math::Vector;
use rayon::prelude::*;

/// Force (0..3) and torque (3..6) on one object.
pub(crate) type Wrench = [f64; 6];

/// What the reaction pass reads about the boundary objects.
pub(crate) struct Objects<'a> {
    /// Object of each boundary row.
    pub owner: &'a [u32],
    /// Whether an object's force is summed.
    pub measure: &'a [bool],
    /// Reference point (centre of mass) of each object, world frame.
    pub centers: &'a [Vector],
}

/// Sums the fluid's force and torque on every measured object into `totals` (indexed by object,
/// resized and zeroed here). `scratch` keeps the per-chunk sums between calls.
pub(crate) fn reaction_pass(
    eqs: &Eqs,
    fluid: FluidView,
    bview: BoundaryView,
    objects: &Objects,
    active: ActiveView,
    scratch: &mut Vec<Vec<(u32, Wrench)>>,
    totals: &mut Vec<Wrench>,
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
    let nchunks = active.len().div_ceil(CHUNK);
    scratch.resize_with(nchunks, Vec::new);
    let want_md = eqs.repulsive() && eqs.rep_mean;
    scratch[..nchunks]
        .par_iter_mut()
        .enumerate()
        .for_each(|(c, sums)| {
            sums.clear();
            let begin = c * CHUNK;
            let end = (begin + CHUNK).min(active.len());
            for (k, &i) in active[begin..end].iter().enumerate() {
                let i = i as usize;
                // Intermediate particles do not move but press with their current pressure
                if state[i] > ParticleState::Intermediate as u8 {
                    continue;
                }
                let (_, bl) = lists.of(begin + k);
                if !bl
                    .iter()
                    .any(|&b| objects.measure[objects.owner[b as usize] as usize])
                {
                    continue;
                }
                let r = &rows[i];
                let md = if want_md { mean_dist[i] } else { 0.0 };
                let input =
                    BoundaryPairInput::new(eqs, r.pos(), r.vel(), pressure[i], density[i], md);
                for &b in bl {
                    let obj = objects.owner[b as usize];
                    if !objects.measure[obj as usize] {
                        continue;
                    }
                    let Some((f, t)) = pair_wrench(
                        eqs,
                        &input,
                        bview,
                        b as usize,
                        objects.centers[obj as usize],
                    ) else {
                        continue;
                    };
                    add_wrench(sums, obj, f, t);
                }
            }
        });
    sum_chunks(&scratch[..nchunks], objects.measure.len(), totals);
}

/// The force and torque (about `center`) that sample `b` takes from the particle of `input`:
/// minus the force the sample puts on it. `None` when there is none (beyond the support).
#[inline]
pub(crate) fn pair_wrench(
    eqs: &Eqs,
    input: &BoundaryPairInput,
    bview: BoundaryView,
    b: usize,
    center: Vector,
) -> Option<(Vector, Vector)> {
    let a = boundary_pair_acc(eqs, input, bview, b);
    if a == Vector::ZERO {
        return None;
    }
    let f = a * -eqs.mass;
    Some((f, (bview.rows[b].pos() - center).cross(f)))
}

/// Sums per-chunk wrenches into `totals` (one per object, resized and zeroed here), chunk by
/// chunk in order: the same result for any number of threads.
pub(crate) fn sum_chunks(chunks: &[Vec<(u32, Wrench)>], objects: usize, totals: &mut Vec<Wrench>) {
    totals.clear();
    totals.resize(objects, [0.0; 6]);
    for sums in chunks {
        for (obj, w) in sums {
            for (t, v) in totals[*obj as usize].iter_mut().zip(w) {
                *t += v;
            }
        }
    }
}

/// Adds a force and a torque to `obj`'s entry of a chunk's sums (entries in first-seen order).
pub(crate) fn add_wrench(sums: &mut Vec<(u32, Wrench)>, obj: u32, f: Vector, t: Vector) {
    let w = match sums.iter_mut().find(|(o, _)| *o == obj) {
        Some((_, w)) => w,
        None => {
            sums.push((obj, [0.0; 6]));
            &mut sums.last_mut().unwrap().1
        }
    };
    for (s, v) in w.iter_mut().zip([f.x, f.y, f.z, t.x, t.y, t.z]) {
        *s += v as f64;
    }
}
