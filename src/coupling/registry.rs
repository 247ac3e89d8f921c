//! The registry of coupled colliders: which colliders the fluid feels, their boundary objects,
//! where their bodies are, and the forces that go back to the bodies.

use super::{CouplingMode, CouplingSelection, FrameStart, RapierCoupling, Raw};
use crate::ParticleState;
use crate::boundary::{BoundarySamples, SamplingOptions, Wall};
use crate::error::{SphError, SphResult};
use crate::math::{Pose, Vector};
use crate::world::{BoundaryHandle, BoundaryMotion, BoundaryOptions, FluidWorld, WallHandle};
use parry3d::bounding_volume::BoundingVolume;
use rapier3d::dynamics::{RigidBodyHandle, RigidBodySet};
use rapier3d::geometry::{Collider, ColliderHandle, ColliderSet, SharedShape, TypedShape};
use std::sync::Arc;

/// A collider the fluid feels.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct CoupledCollider {
    /// Its boundary object in the fluid world.
    pub boundary: BoundaryHandle,
    /// The body it is attached to, if any.
    pub body: Option<RigidBodyHandle>,
    /// Number of boundary samples.
    pub samples: usize,
    /// Whether the fluid's force on it is measured (and, for a dynamic body, applied).
    pub measured: bool,
    /// The wall-weight wall standing for it (fixed cuboids with
    /// [`super::BoundaryModel::WallWeight`]); its boundary object then has no samples.
    pub wall: Option<WallHandle>,
    /// The body is still (asleep, or at rest where it was last placed) and its samples were
    /// placed at rest.
    resting: bool,
    /// Where the samples were last placed (translation, rotation xyzw), to tell a body at rest
    /// (a kinematic body that does not move, which Rapier does not put to sleep) from a moving
    /// one.
    #[serde(default)]
    placed: Option<[f32; 7]>,
    /// The shape as sampled: a clone of the collider's shared shape. `Collider::set_shape`
    /// gives the collider another one, and `Collider::shape_mut` copies it (this clone shares
    /// it), so a collider whose shape is no longer this one has changed shape and is sampled
    /// again. Not saved: after a checkpoint is restored, the next sync takes the collider's.
    #[serde(skip)]
    shape: Option<SharedShape>,
    /// For a mesh, heightfield or compound sampled only near the fluid: the box of its local
    /// frame it was sampled in (min, max), grown when the fluid comes near its edge.
    #[serde(default)]
    sampled_region: Option<[f32; 6]>,
}

impl PartialEq for CoupledCollider {
    /// Equal when they stand for the same boundary object in the same state (the shape is
    /// compared by identity).
    fn eq(&self, o: &Self) -> bool {
        self.boundary == o.boundary
            && self.body == o.body
            && self.samples == o.samples
            && self.measured == o.measured
            && self.wall == o.wall
            && self.resting == o.resting
            && self.placed == o.placed
            && self.sampled_region == o.sampled_region
            && match (&self.shape, &o.shape) {
                (Some(a), Some(b)) => same_shape(a, b),
                (None, None) => true,
                _ => false,
            }
    }
}

/// Whether two shared shapes are the same shape object (not merely equal).
fn same_shape(a: &SharedShape, b: &SharedShape) -> bool {
    std::ptr::addr_eq(Arc::as_ptr(&a.0), Arc::as_ptr(&b.0))
}

impl RapierCoupling {
    /// Brings the registry up to date with Rapier's colliders: samples and adds the newly
    /// selected ones, removes the boundary objects of colliders that are gone or no longer
    /// selected, samples again those whose shape changed, re-places fixed and parentless ones
    /// the user moved, and grows the sampled part of meshes and heightfields the fluid has
    /// spread towards. Called by every step; call it yourself to sample colliders before the
    /// first step (sampling a large mesh takes a while). A newly coupled, moved or reshaped
    /// collider with a solid takes the place of the fluid already there
    /// ([`super::CouplingOptions::displace_fluid`]): returns the number of particles it
    /// removed.
    pub fn sync(
        &mut self,
        fluid: &mut FluidWorld,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
    ) -> SphResult<usize> {
        // removed or deselected
        let gone: Vec<Raw> = self
            .coupled
            .keys()
            .copied()
            .filter(|&(i, g)| {
                let h = ColliderHandle::from_raw_parts(i, g);
                colliders.get(h).is_none_or(|c| !self.selects(h, c))
            })
            .collect();
        for h in gone {
            let c = self.coupled.remove(&h).unwrap();
            fluid.remove_boundary(c.boundary)?;
            if let Some(w) = c.wall {
                fluid.remove_wall(w)?;
            }
            if let Some(b) = c.body
                && !self.coupled.values().any(|o| o.body == Some(b))
            {
                self.forces.remove(&b.into_raw_parts());
            }
        }
        // colliders whose shape changed
        let reshaped = self.resample_reshaped(fluid, bodies, colliders)?;
        // fixed or parentless colliders the user moved (Rapier never moves them itself)
        let mut displaced = self.replace_moved_fixed(fluid, bodies, colliders)?;
        displaced += reshaped;
        // added
        let mut region = None;
        for (h, c) in colliders.iter() {
            if self.coupled.contains_key(&h.into_raw_parts()) || !self.selects(h, c) {
                continue;
            }
            if region.is_none() {
                region = Some(
                    self.options
                        .region
                        .map(|(lo, hi)| (fluid.point_to_local(lo), fluid.point_to_local(hi)))
                        .or_else(|| fluid_region(fluid)),
                );
            }
            if self.mode == CouplingMode::PerFrame {
                check_added_mass(fluid, bodies, colliders, h, c)?;
            }
            let entry = self.register(fluid, bodies, h, c, region.unwrap())?;
            if self.options.displace_fluid && fluid.boundary_has_solid(entry.boundary)? {
                displaced += super::displace::displace_fluid(fluid, c)?;
            }
            self.coupled.insert(h.into_raw_parts(), entry);
        }
        // meshes and heightfields sampled near the fluid, as it spreads
        self.grow_regions(fluid, colliders)?;
        Ok(displaced)
    }

    /// Re-places the samples (or the wall-weight wall) of every coupled collider without a
    /// moving body, fixed or parentless, whose pose differs from where it was placed: Rapier
    /// never moves such a collider, but a user may (`Collider::set_position`, or the fixed
    /// body's `set_position`). The fluid near the old place and near the new one is woken, so
    /// that water left behind falls; the fluid the collider now occupies is removed as for a
    /// newly coupled one ([`super::CouplingOptions::displace_fluid`], returns how many), or
    /// with that option off pushed out by its solid (a violent start: particles jammed at its
    /// faces). Returns the number of particles removed.
    fn replace_moved_fixed(
        &mut self,
        fluid: &mut FluidWorld,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
    ) -> SphResult<usize> {
        let mut displaced = 0;
        for (h, c) in self.coupled.iter_mut() {
            let fixed = c
                .body
                .is_none_or(|b| bodies.get(b).is_none_or(|rb| rb.is_fixed()));
            let Some(col) = colliders.get(ColliderHandle::from_raw_parts(h.0, h.1)) else {
                continue;
            };
            if !fixed {
                continue;
            }
            let key = pose_key(col.position());
            match c.placed {
                None => c.placed = Some(key),
                Some(k) if k == key => {}
                Some(_) => {
                    c.placed = Some(key);
                    let pose = fluid.pose_to_local(col.position());
                    if let Some(w) = c.wall {
                        if let TypedShape::Cuboid(cuboid) = col.shape().as_typed_shape() {
                            fluid.remove_wall(w)?;
                            c.wall = Some(fluid.add_wall(Wall::Cuboid {
                                pose,
                                half_extents: cuboid.half_extents,
                            })?);
                        }
                        continue;
                    }
                    fluid.wake_near_boundary(c.boundary)?;
                    fluid.set_boundary_motion(
                        c.boundary,
                        BoundaryMotion {
                            pose,
                            linvel: Vector::ZERO,
                            angvel: Vector::ZERO,
                            center_of_mass: pose.translation,
                        },
                    )?;
                    fluid.wake_near_boundary(c.boundary)?;
                    if self.options.displace_fluid && fluid.boundary_has_solid(c.boundary)? {
                        displaced += super::displace::displace_fluid(fluid, col)?;
                    }
                    wake_covered(fluid, col)?;
                }
            }
        }
        Ok(displaced)
    }

    fn selects(&self, _h: ColliderHandle, c: &Collider) -> bool {
        if !c.is_enabled() {
            return false;
        }
        match &self.selection {
            CouplingSelection::All => !c.is_sensor(),
            CouplingSelection::Colliders(set) => set.contains(&_h),
            CouplingSelection::Groups(g) => !c.is_sensor() && g.test(c.collision_groups()),
        }
    }

    fn register(
        &mut self,
        fluid: &mut FluidWorld,
        bodies: &RigidBodySet,
        h: ColliderHandle,
        c: &Collider,
        region: Option<(Vector, Vector)>,
    ) -> SphResult<CoupledCollider> {
        let spacing = fluid.fluid_params().spacing;
        // Rapier's world pose in the fluid's local coordinates (`SolverParams::origin`)
        let pose = fluid.pose_to_local(c.position());
        let body = c.parent().and_then(|b| bodies.get(b).map(|rb| (b, rb)));
        let fixed = body.is_none_or(|(_, rb)| rb.is_fixed());
        if fixed
            && self.options.fixed_cuboids == super::BoundaryModel::WallWeight
            && let TypedShape::Cuboid(cuboid) = c.shape().as_typed_shape()
        {
            let wall = fluid.add_wall(Wall::Cuboid {
                pose,
                half_extents: cuboid.half_extents,
            })?;
            let boundary =
                fluid.add_boundary(BoundarySamples::default(), pose, BoundaryOptions::default())?;
            return Ok(CoupledCollider {
                boundary,
                body: body.map(|(b, _)| b),
                samples: 0,
                measured: false,
                wall: Some(wall),
                resting: false,
                placed: Some(pose_key(c.position())),
                shape: Some(c.shared_shape().clone()),
                sampled_region: None,
            });
        }
        let mut opts = SamplingOptions::new(spacing);
        if is_large(c)
            && let Some((lo, hi)) = region
        {
            opts.region = Some(local_box(&pose, lo, hi));
        }
        let samples = self
            .sample_cache
            .samples(c.shared_shape(), &opts)
            .map_err(|e| name_collider(e, h))?;
        let n = samples.len();
        let measured = match body {
            Some((_, rb)) => !rb.is_fixed() || self.options.measure_fixed,
            None => false,
        };
        let motion = BoundaryMotion {
            pose,
            linvel: Vector::ZERO,
            angvel: Vector::ZERO,
            center_of_mass: body.map_or(pose.translation, |(_, rb)| {
                fluid.point_to_local(rb.center_of_mass())
            }),
        };
        let boundary = fluid.add_boundary_with_motion(
            samples,
            motion,
            BoundaryOptions {
                friction: self.options.friction,
                measure_force: measured,
            },
        )?;
        // the solid behind the samples catches splash particles that pass them; meshes and
        // heightfields may be open surfaces with no inside (lone drops at 5-100 m/s onto a
        // heightfield or mesh floor do not pass its samples: tests/coupling_edges.rs)
        if !matches!(
            c.shape().as_typed_shape(),
            TypedShape::TriMesh(_) | TypedShape::HeightField(_) | TypedShape::Polyline(_)
        ) {
            fluid.set_boundary_solid(boundary, Some(c.shared_shape().clone()))?;
        }
        Ok(CoupledCollider {
            boundary,
            body: body.map(|(b, _)| b),
            samples: n,
            measured,
            wall: None,
            resting: false,
            // a fixed collider's pose as registered, to tell when a user moves it
            placed: fixed.then(|| pose_key(c.position())),
            shape: Some(c.shared_shape().clone()),
            sampled_region: opts
                .region
                .map(|(lo, hi)| [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z]),
        })
    }

    /// Samples again every coupled collider whose shape changed (`Collider::set_shape`,
    /// `Collider::shape_mut`): its boundary object is replaced by one of the new shape, the
    /// sleeping fluid the old samples reached is woken (so that water the old shape held flows)
    /// and so is the fluid within the new shape's reach; the fluid the new shape occupies is
    /// removed as for a newly coupled collider ([`super::CouplingOptions::displace_fluid`]),
    /// or with that option off pushed out by its solid. Returns the number of particles
    /// removed.
    pub(super) fn resample_reshaped(
        &mut self,
        fluid: &mut FluidWorld,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
    ) -> SphResult<usize> {
        let mut displaced = 0;
        let keys: Vec<Raw> = self.coupled.keys().copied().collect();
        for key in keys {
            let h = ColliderHandle::from_raw_parts(key.0, key.1);
            let Some(c) = colliders.get(h) else { continue };
            let entry = self.coupled.get_mut(&key).unwrap();
            match &entry.shape {
                // restored from a checkpoint: the shape is the collider's; a mesh or
                // heightfield whose sampled part had grown gets that part again (the resumed
                // world's new coupling sampled it near the fluid as first built)
                None => {
                    entry.shape = Some(c.shared_shape().clone());
                    if let Some(r) = entry.sampled_region {
                        let (lo, hi) =
                            (Vector::new(r[0], r[1], r[2]), Vector::new(r[3], r[4], r[5]));
                        resample_region(&mut self.sample_cache, fluid, entry, c, h, lo, hi)?;
                    }
                    continue;
                }
                Some(s) if same_shape(s, c.shared_shape()) => continue,
                Some(_) => {}
            }
            let old = self.coupled.remove(&key).unwrap();
            fluid.remove_boundary(old.boundary)?;
            if let Some(w) = old.wall {
                fluid.remove_wall(w)?;
            }
            if self.mode == CouplingMode::PerFrame {
                check_added_mass(fluid, bodies, colliders, h, c)?;
            }
            let region = self
                .options
                .region
                .map(|(lo, hi)| (fluid.point_to_local(lo), fluid.point_to_local(hi)))
                .or_else(|| fluid_region(fluid));
            let entry = self.register(fluid, bodies, h, c, region)?;
            fluid.wake_near_boundary(entry.boundary)?;
            if self.options.displace_fluid && fluid.boundary_has_solid(entry.boundary)? {
                displaced += super::displace::displace_fluid(fluid, c)?;
            }
            wake_covered(fluid, c)?;
            self.coupled.insert(key, entry);
        }
        Ok(displaced)
    }

    /// Grows the sampled part of every mesh, heightfield and compound sampled near the fluid
    /// when the fluid has come within reach of its edge (the support plus four spacings): it
    /// is sampled again over its old box joined with the fluid's region as at registration
    /// (the fluid's box grown by half its largest side and four spacings), so that fluid that
    /// spreads never runs off the sampled part. A scene without such colliders pays nothing;
    /// one with them, a pass over the particles' positions per step.
    pub(super) fn grow_regions(
        &mut self,
        fluid: &mut FluidWorld,
        colliders: &ColliderSet,
    ) -> SphResult<()> {
        if self.options.region.is_some()
            || !self.coupled.values().any(|c| c.sampled_region.is_some())
        {
            return Ok(());
        }
        let Some((flo, fhi)) = fluid_bounds(fluid) else {
            return Ok(());
        };
        let spacing = fluid.fluid_params().spacing;
        let reach = Vector::splat(fluid.kernel().support() + 4.0 * spacing);
        let mut grown_region = None;
        for (key, e) in self.coupled.iter_mut() {
            let Some(r) = e.sampled_region else { continue };
            let h = ColliderHandle::from_raw_parts(key.0, key.1);
            let Some(c) = colliders.get(h) else { continue };
            let pose = fluid.pose_to_local(c.position());
            let (rlo, rhi) = (Vector::new(r[0], r[1], r[2]), Vector::new(r[3], r[4], r[5]));
            let (llo, lhi) = local_box(&pose, flo - reach, fhi + reach);
            if llo.cmpge(rlo).all() && lhi.cmple(rhi).all() {
                continue;
            }
            let (glo, ghi) = *grown_region.get_or_insert_with(|| grow_bounds(flo, fhi, spacing));
            let (nlo, nhi) = local_box(&pose, glo, ghi);
            let (nlo, nhi) = (nlo.min(rlo), nhi.max(rhi));
            resample_region(&mut self.sample_cache, fluid, e, c, h, nlo, nhi)?;
        }
        Ok(())
    }

    /// The motion of every coupled collider that must be re-placed now: colliders of moving
    /// non-fixed bodies, and once (at rest) those of bodies that fell asleep or stopped. Only
    /// a moving body wakes the fluid it reaches (`FrameStart::awake`): a body that sleeps in
    /// Rapier, or stands still where it was last placed, lets the fluid around it sleep.
    pub(super) fn frame_starts(
        &mut self,
        fluid: &FluidWorld,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
    ) -> Vec<(Raw, FrameStart)> {
        let mut out = Vec::new();
        for (h, c) in self.coupled.iter_mut() {
            let Some(bh) = c.body else { continue };
            let ch = ColliderHandle::from_raw_parts(h.0, h.1);
            let (Some(rb), Some(col)) = (bodies.get(bh), colliders.get(ch)) else {
                continue;
            };
            if rb.is_fixed() {
                continue;
            }
            let pose = *col.position();
            let key = pose_key(&pose);
            let still = rb.is_sleeping()
                || (rb.linvel() == Vector::ZERO
                    && rb.angvel() == Vector::ZERO
                    && c.placed == Some(key));
            c.placed = Some(key);
            if still && c.resting {
                continue;
            }
            c.resting = still;
            let (linvel, angvel) = if still {
                (Vector::ZERO, Vector::ZERO)
            } else {
                (rb.linvel(), rb.angvel())
            };
            out.push((
                *h,
                FrameStart {
                    awake: !still,
                    pose: fluid.pose_to_local(&pose),
                    com: fluid.point_to_local(rb.center_of_mass()),
                    linvel,
                    angvel,
                },
            ));
        }
        out
    }

    /// Adds the last substep's impulse of every measured collider to its body's sum.
    pub(super) fn accumulate(&mut self, fluid: &FluidWorld, dt: f32) -> SphResult<()> {
        let dt = dt as f64;
        for w in self.watch.values_mut() {
            w.substep = [0.0; 6];
        }
        for c in self.coupled.values() {
            let (true, Some(b)) = (c.measured, c.body) else {
                continue;
            };
            let f = fluid.boundary_force(c.boundary)?;
            if let Some(w) = self.watch.get_mut(&b.into_raw_parts()) {
                for (s, v) in w.substep.iter_mut().zip([
                    f.force.x, f.force.y, f.force.z, f.torque.x, f.torque.y, f.torque.z,
                ]) {
                    *s += v as f64;
                }
            }
            let j = self.impulses.entry(b.into_raw_parts()).or_insert([0.0; 6]);
            for (s, v) in j.iter_mut().zip([
                f.force.x, f.force.y, f.force.z, f.torque.x, f.torque.y, f.torque.z,
            ]) {
                *s += v as f64 * dt;
            }
        }
        Ok(())
    }

    /// Sets each awake dynamic body's user force and torque to the fluid's (reset, then add,
    /// never waking it). Sleeping and non-dynamic bodies are not touched.
    pub(super) fn apply_forces(&self, bodies: &mut RigidBodySet) {
        for (&(i, g), f) in &self.forces {
            let h = RigidBodyHandle::from_raw_parts(i, g);
            let Some(rb) = bodies.get(h) else { continue };
            if !rb.is_dynamic() || rb.is_sleeping() {
                continue;
            }
            let rb = bodies.get_mut(h).unwrap();
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.add_force(f.force, false);
            rb.add_torque(f.torque, false);
        }
    }
}

/// Lightest dynamic body, as its density over the fluid's rest density, that
/// [`CouplingMode::PerFrame`] couples: below it a body is refused when it is registered (the
/// added-mass limit of the explicit once-per-frame exchange).
///
/// Measured (`tests/extremes_bodies.rs`, docs/coupling.md "The added-mass limit"): a flat box
/// 0.2 x 0.12 x 0.2 m dropped from 4 cm above a pool at the default spacing (0.02 m) and 1/60 s
/// frames is thrown out of the water at 25 m/s at 100 kg/m³ (ratio 0.10), rises to the tank's
/// rim at 150 and comes back below its release height plus 7 cm at 200. Shorter frames lower
/// the limit (with 1/240 s frames 100 kg/m³ stays bounded, 10 kg/m³ does not), but the refusal
/// does not know the frame length. [`CouplingMode::Lockstep`] has no such limit: the same box
/// stays bounded down to 1 kg/m³.
pub const PER_FRAME_MIN_DENSITY_RATIO: f32 = 0.2;

/// Refuses, in `PerFrame`, a dynamic body lighter than [`PER_FRAME_MIN_DENSITY_RATIO`] times
/// the fluid's rest density: its mass over the volume of its solid colliders (meshes,
/// heightfields and polylines have no volume and are left out; a body with none is not checked).
fn check_added_mass(
    fluid: &FluidWorld,
    bodies: &RigidBodySet,
    colliders: &ColliderSet,
    h: ColliderHandle,
    c: &Collider,
) -> SphResult<()> {
    let Some((b, rb)) = c.parent().and_then(|b| bodies.get(b).map(|rb| (b, rb))) else {
        return Ok(());
    };
    if !rb.is_dynamic() {
        return Ok(());
    }
    let volume: f32 = rb
        .colliders()
        .iter()
        .filter_map(|&ch| colliders.get(ch))
        .filter(|o| {
            !matches!(
                o.shape().as_typed_shape(),
                TypedShape::TriMesh(_) | TypedShape::HeightField(_) | TypedShape::Polyline(_)
            )
        })
        .map(|o| o.volume())
        .sum();
    if volume.is_nan() || volume <= 0.0 {
        return Ok(());
    }
    let rho0 = fluid.fluid_params().rest_density;
    let density = rb.mass() / volume;
    let ratio = density / rho0;
    // a body built at exactly the limit's density comes out a few ulps lighter (mass and
    // volume in f32): accept it
    if ratio >= PER_FRAME_MIN_DENSITY_RATIO * (1.0 - 1e-5) {
        return Ok(());
    }
    Err(SphError::invalid(
        format!(
            "rigid body {:?} (collider {:?}) density",
            b.into_raw_parts(),
            h.into_raw_parts()
        ),
        format!(
            "{density} kg/m^3 (mass {} kg over {volume} m^3 of colliders) is {ratio:.3} times \
             fluid.rest_density, below PER_FRAME_MIN_DENSITY_RATIO = {PER_FRAME_MIN_DENSITY_RATIO}, \
             the added-mass limit of CouplingMode::PerFrame (a lighter body is thrown out of the \
             water: measured with 1/60 s frames, docs/coupling.md); use CouplingMode::Lockstep \
             (measured bounded down to 1 kg/m^3) or a denser body",
            rb.mass()
        ),
    ))
}

/// A pose as the key that tells whether a collider moved: translation, rotation `xyzw`.
fn pose_key(pose: &Pose) -> [f32; 7] {
    let (t, r) = (pose.translation, pose.rotation);
    [t.x, t.y, t.z, r.x, r.y, r.z, r.w]
}

/// The fluid's bounding box; `None` without fluid.
fn fluid_bounds(fluid: &FluidWorld) -> Option<(Vector, Vector)> {
    let mut lo = Vector::splat(f32::INFINITY);
    let mut hi = Vector::splat(f32::NEG_INFINITY);
    for p in fluid.particles() {
        lo = lo.min(p.position);
        hi = hi.max(p.position);
    }
    if lo.x > hi.x || lo.x.is_nan() {
        return None;
    }
    Some((lo, hi))
}

/// A box grown by half its largest side and four spacings.
fn grow_bounds(lo: Vector, hi: Vector, spacing: f32) -> (Vector, Vector) {
    let grow = 0.5 * (hi - lo).max_element() + 4.0 * spacing;
    (lo - Vector::splat(grow), hi + Vector::splat(grow))
}

/// The fluid's bounding box grown by half its largest side and four spacings; `None` without
/// fluid.
fn fluid_region(fluid: &FluidWorld) -> Option<(Vector, Vector)> {
    let s = fluid.fluid_params().spacing;
    fluid_bounds(fluid).map(|(lo, hi)| grow_bounds(lo, hi, s))
}

/// Samples the part `lo..hi` (in the collider's frame) of a mesh or heightfield collider and
/// puts the samples in place of its boundary object's (keeping its handle), as grown and as
/// restored from a checkpoint.
fn resample_region(
    cache: &mut super::sample_cache::SampleCache,
    fluid: &mut FluidWorld,
    entry: &mut CoupledCollider,
    c: &Collider,
    h: ColliderHandle,
    lo: Vector,
    hi: Vector,
) -> SphResult<()> {
    let opts = SamplingOptions::new(fluid.fluid_params().spacing).with_region(lo, hi);
    let samples = cache
        .samples(c.shared_shape(), &opts)
        .map_err(|e| name_collider(e, h))?;
    entry.samples = samples.len();
    entry.sampled_region = Some([lo.x, lo.y, lo.z, hi.x, hi.y, hi.z]);
    fluid.set_boundary_samples(entry.boundary, samples)
}

/// Meshes, heightfields and compounds: sampled only near the fluid (they may be large).
fn is_large(c: &Collider) -> bool {
    matches!(
        c.shape().as_typed_shape(),
        TypedShape::TriMesh(_) | TypedShape::HeightField(_) | TypedShape::Compound(_)
    )
}

/// A sampling error with the collider named in its field.
fn name_collider(e: SphError, h: ColliderHandle) -> SphError {
    match e {
        SphError::InvalidParameter { field, reason } => SphError::InvalidParameter {
            field: format!("collider {:?}: {field}", h.into_raw_parts()),
            reason,
        },
        e => e,
    }
}

/// Wakes every particle that is not Awake within the support of the collider's bounding box,
/// however deep: the particles a collider now covers (moved there, or grown) are pushed out by
/// its solid only if they move.
fn wake_covered(fluid: &mut FluidWorld, col: &Collider) -> SphResult<()> {
    let pose = fluid.pose_to_local(col.position());
    let support = fluid.kernel().support();
    let aabb = col.shape().compute_aabb(&pose).loosened(support);
    let inside: Vec<_> = fluid
        .particles()
        .filter(|p| p.state != ParticleState::Awake && aabb.contains_local_point(p.position))
        .map(|p| (p.id, p.velocity))
        .collect();
    for (id, v) in inside {
        fluid.set_velocity(id, v)?;
    }
    Ok(())
}

/// The axis-aligned box, in the frame of `pose`, that holds the world box `lo..hi`.
fn local_box(pose: &Pose, lo: Vector, hi: Vector) -> (Vector, Vector) {
    let inv = pose.inverse();
    let mut a = Vector::splat(f32::INFINITY);
    let mut b = Vector::splat(f32::NEG_INFINITY);
    for k in 0..8 {
        let corner = Vector::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        let l = inv * corner;
        a = a.min(l);
        b = b.max(l);
    }
    (a, b)
}
