//! The safety net behind sampled boundaries: a fluid particle that the Akinci pressure did not
//! stop and that ended a substep inside a boundary object's solid (a splash particle has no
//! pressure to be pushed back with, so a fast one can pass a single layer of samples) is put back
//! on the solid's surface, and its velocity into the solid, relative to the solid's own motion,
//! is removed.
//!
//! Only Awake particles that have a sample of such an object in their neighbour list are tested
//! (a particle inside a solid is within the support of its samples), so a scene pays only near
//! the objects that have a solid.

use super::neighbors::{CHUNK, NeighborLists};
use super::wcsph::Scatter;
use crate::fluid::{ParticleState, Row};
use crate::math::Pose;
use crate::world::BoundaryMotion;
use rapier3d::parry::shape::Shape;
use rayon::prelude::*;

/// The solid of one boundary object.
pub(crate) struct Solid<'a> {
    pub shape: &'a dyn Shape,
    pub pose: Pose,
    pub motion: BoundaryMotion,
}

/// Puts the Awake particles found inside a solid back on its surface, `standoff` outside it;
/// returns how many were moved and the largest displacement. Only particles closer than `near`
/// to a sample are tested.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solid_pass<'s>(
    rows: &mut [Row],
    brows: &[Row],
    owner: &[u32],
    solid_of: &(impl Fn(u32) -> Option<Solid<'s>> + Sync),
    lists: &NeighborLists,
    active: &[u32],
    state: &[u8],
    standoff: f32,
    near: f32,
) -> (usize, f32) {
    let near2 = near * near;
    let rows_w = Scatter::new(rows);
    active
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, ids)| {
            let mut moved = 0usize;
            let mut max_move = 0.0f32;
            let mut seen: [u32; 4] = [u32::MAX; 4];
            for (k, &i) in ids.iter().enumerate() {
                let i = i as usize;
                if state[i] != ParticleState::Awake as u8 {
                    continue;
                }
                let (_, bl) = lists.of(c * CHUNK + k);
                if bl.is_empty() {
                    continue;
                }
                // SAFETY: `active` names each slot once; only this particle's row is touched.
                let row = unsafe { rows_w.get(i) };
                // a particle that entered a solid is within `near` of its samples (which sit
                // behind the wetted surface); one at rest against a wall is farther
                let x = row.pos();
                if !bl
                    .iter()
                    .any(|&b| (brows[b as usize].pos() - x).length_squared() < near2)
                {
                    continue;
                }
                let mut n_seen = 0;
                for &b in bl {
                    let obj = owner[b as usize];
                    if seen[..n_seen].contains(&obj) {
                        continue;
                    }
                    if n_seen < seen.len() {
                        seen[n_seen] = obj;
                        n_seen += 1;
                    }
                    let Some(solid) = solid_of(obj) else {
                        continue;
                    };
                    let x = row.pos();
                    // most particles tested are outside: for convex shapes and compounds of
                    // them the containment test is cheaper than the projection and rejects
                    // them (the projection says "inside" only for a point some part contains)
                    if convex_parts(solid.shape) && !solid.shape.contains_point(&solid.pose, x) {
                        continue;
                    }
                    let proj = solid.shape.project_point(&solid.pose, x, false);
                    if !proj.is_inside {
                        continue;
                    }
                    let out = proj.point - x;
                    let depth = out.length();
                    let n = if depth > 1e-12 {
                        out / depth
                    } else {
                        continue;
                    };
                    let x_new = proj.point + n * standoff;
                    let v = row.vel();
                    let v_rel = v - solid.motion.velocity_at(x_new);
                    let vn = v_rel.dot(n);
                    if vn < 0.0 {
                        row.set_vel(v - n * vn);
                    }
                    row.set_pos(x_new);
                    moved += 1;
                    max_move = max_move.max((x_new - x).length());
                }
            }
            (moved, max_move)
        })
        .reduce(|| (0, 0.0), |a, b| (a.0 + b.0, a.1.max(b.1)))
}

/// Whether `shape` is convex or a compound of convex parts: then a point its projection calls
/// inside is one `contains_point` accepts, so the latter can reject points first.
fn convex_parts(shape: &dyn Shape) -> bool {
    shape.is_convex()
        || shape
            .as_compound()
            .is_some_and(|c| c.shapes().iter().all(|(_, s)| s.is_convex()))
}
