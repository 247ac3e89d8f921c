//! A collider coupled where fluid already is takes its place: the particles inside its solid,
//! or closer to its surface than [`DISPLACE_GAP`] spacings, are removed, so that a body placed
//! at its waterline (as a boat in a harbour) starts in water at rest instead of being thrown
//! out by the water inside it.

use crate::error::SphResult;
use crate::world::{FluidWorld, ParticleId};
use parry3d::bounding_volume::BoundingVolume;
use rapier3d::geometry::Collider;

/// Particles outside a newly coupled solid but closer than this many spacings to its surface
/// are removed too. A quarter spacing: fluid laid on a lattice against a wall (its first layer
/// half a spacing from the wetted face) is kept, while a particle that would sit almost on the
/// samples is not.
pub const DISPLACE_GAP: f32 = 0.25;

/// Removes the fluid particles that the solid of `collider` occupies (see the module docs);
/// returns how many.
pub(super) fn displace_fluid(fluid: &mut FluidWorld, collider: &Collider) -> SphResult<usize> {
    let gap = DISPLACE_GAP * fluid.fluid_params().spacing;
    let shape = collider.shape();
    // the collider in the fluid's local coordinates (`SolverParams::origin`)
    let pose = &fluid.pose_to_local(collider.position());
    let aabb = shape.compute_aabb(pose).loosened(gap);
    let ids: Vec<ParticleId> = fluid
        .particles()
        .filter(|p| {
            let x = p.position;
            if !aabb.contains_local_point(x) {
                return false;
            }
            let proj = shape.project_point(pose, x, true);
            proj.is_inside || (proj.point - x).length() < gap
        })
        .map(|p| p.id)
        .collect();
    if !ids.is_empty() {
        fluid.remove_particles(&ids)?;
    }
    Ok(ids.len())
}
