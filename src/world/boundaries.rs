//! Boundary objects of a [`FluidWorld`]: static walls and moving bodies, their samples in the
//! solver's boundary rows, and the force the fluid puts on each.
//!
//! A boundary object is a [`BoundarySamples`] set in the object's local frame, placed at a pose.
//! Static objects are transformed once. A moving object ([`FluidWorld::set_boundary_motion`]) is
//! re-placed in its rows in place, without re-sorting, every time its pose is set; the rows are
//! re-sorted into the boundary grid only when the neighbour lists are rebuilt, and the lists are
//! rebuilt once the fluid's drift plus the boundary's drift could exceed the Verlet skin. So a
//! scene without moving objects pays nothing for this, and one with moving objects pays in
//! proportion to their samples.

use super::FluidWorld;
use crate::boundary::BoundaryMotion;
use crate::boundary::{BoundarySamples, Wall, WallWeightTable};
use crate::error::{SphError, SphResult};
use crate::fluid::{ParticleState, Row};
use crate::grid::GridScratch;
use crate::handles::{BoundaryHandle, WallHandle};
use crate::math::{Pose, Vector};
use crate::params::SpeedOfSound;
use rapier3d::geometry::SharedShape;

/// Options of a boundary object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryOptions {
    /// Boundary friction as a multiple of the fluid's kinematic viscosity: 0 is a free-slip
    /// wall (pressure only), 1 a wall that drags like fluid.
    pub friction: f32,
    /// Sum the force and torque the fluid puts on this object at every substep
    /// ([`FluidWorld::boundary_force`]). Costs a pass over the fluid particles next to the
    /// object; off for plain walls.
    pub measure_force: bool,
}

impl Default for BoundaryOptions {
    fn default() -> Self {
        Self {
            friction: 0.0,
            measure_force: false,
        }
    }
}

/// Force and torque the fluid put on a boundary object during the last substep.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoundaryForce {
    /// Force in N.
    pub force: Vector,
    /// Torque in N m about the object's centre of mass ([`BoundaryMotion::center_of_mass`]).
    pub torque: Vector,
}

#[derive(Debug, Clone)]
pub(super) struct BoundaryObject {
    pub samples: BoundarySamples,
    pub motion: BoundaryMotion,
    pub options: BoundaryOptions,
    /// Set once the object has been moved: its rows are updated in place.
    pub moving: bool,
    /// Slots of this object's samples in the boundary rows (valid while the rows are).
    pub rows: Vec<u32>,
    pub force: BoundaryForce,
    /// The solid the samples bound, in the object's frame: particles found inside are put back.
    pub solid: Option<SharedShape>,
    /// Largest speed of its samples as last placed, m/s (a conveyor's surface speed stays in
    /// the time step's CFL condition for as long as it runs, not only for the first substep).
    pub speed: f32,
    /// How far its samples have moved since the boundary rows were last rebuilt, at most, m
    /// (the sum of each placement's largest displacement).
    pub drift: f32,
}

impl FluidWorld {
    /// Adds a boundary object: samples in the object's frame, placed at `pose`.
    pub fn add_boundary(
        &mut self,
        samples: BoundarySamples,
        pose: Pose,
        options: BoundaryOptions,
    ) -> SphResult<BoundaryHandle> {
        self.add_boundary_with_motion(samples, BoundaryMotion::at_rest(pose), options)
    }

    /// Adds a boundary object with an initial motion (its pose, velocities, and the centre of
    /// mass its torque is taken about). The object is static until
    /// [`FluidWorld::set_boundary_motion`] is first called for it; its samples move with the
    /// given velocity for friction.
    pub fn add_boundary_with_motion(
        &mut self,
        samples: BoundarySamples,
        motion: BoundaryMotion,
        options: BoundaryOptions,
    ) -> SphResult<BoundaryHandle> {
        if !(options.friction.is_finite() && options.friction >= 0.0) {
            return Err(SphError::invalid(
                "boundary.friction",
                format!("must be finite and non-negative, got {}", options.friction),
            ));
        }
        if !motion.is_finite() {
            return Err(SphError::invalid(
                "boundary.pose",
                format!("pose and velocities must be finite, got {motion:?}"),
            ));
        }
        self.boundary.objects.push(Some(BoundaryObject {
            samples,
            motion,
            options,
            moving: false,
            rows: Vec::new(),
            force: BoundaryForce::default(),
            solid: None,
            speed: 0.0,
            drift: 0.0,
        }));
        self.boundary.dirty = true;
        self.active.lists_valid = false;
        Ok(BoundaryHandle::from_index(self.boundary.objects.len() - 1))
    }

    /// Removes a boundary object. The sleeping fluid within reach of its samples is woken
    /// ([`FluidWorld::wake_near_boundary`]), so water it held flows.
    pub fn remove_boundary(&mut self, handle: BoundaryHandle) -> SphResult<()> {
        self.object(handle)?;
        // the sleeping fluid it held must feel that it is gone: wake what its samples reach
        // (the rest follows through the classification, as behind a moving body)
        self.wake_near_boundary(handle)?;
        self.wake_resting_on(handle.index() as u32);
        self.boundary.objects[handle.index()] = None;
        self.boundary.n_solids = self
            .boundary
            .objects
            .iter()
            .flatten()
            .filter(|b| b.solid.is_some())
            .count();
        self.boundary.dirty = true;
        self.active.lists_valid = false;
        Ok(())
    }

    /// Replaces a boundary object's samples (in its frame), keeping its handle, motion, options
    /// and solid; they are placed before the next substep. Nothing is woken: for a change the
    /// sleeping fluid must feel (a wall that moved or shrank), call
    /// [`FluidWorld::wake_near_boundary`] before and after. Used by the Rapier coupling to grow
    /// the sampled part of a mesh or heightfield as the fluid spreads, where the samples already
    /// there stay as they were.
    pub fn set_boundary_samples(
        &mut self,
        handle: BoundaryHandle,
        samples: BoundarySamples,
    ) -> SphResult<()> {
        self.object(handle)?;
        let b = self.boundary.objects[handle.index()].as_mut().unwrap();
        b.samples = samples;
        b.rows.clear();
        self.boundary.dirty = true;
        self.active.lists_valid = false;
        Ok(())
    }

    /// Moves a boundary object: its samples are placed at `motion.pose` and move with its
    /// velocity (which boundary friction sees). Call it before every substep for an object
    /// that moves; the object is then treated as moving (its rows are updated in place).
    pub fn set_boundary_motion(
        &mut self,
        handle: BoundaryHandle,
        motion: BoundaryMotion,
    ) -> SphResult<()> {
        self.object(handle)?;
        if !motion.is_finite() {
            return Err(SphError::invalid(
                "boundary.motion",
                format!("must be finite, got {motion:?}"),
            ));
        }
        let b = self.boundary.objects[handle.index()].as_mut().unwrap();
        b.motion = motion;
        if !b.moving {
            b.moving = true;
            self.boundary.n_moving += 1;
        }
        if self.boundary.dirty || b.rows.len() != b.samples.len() {
            // the rows are rebuilt from the poses before the next substep
            return Ok(());
        }
        let mut moved2 = 0.0f32;
        let mut v2 = 0.0f32;
        let samples = b.rows.iter().zip(b.samples.points());
        for ((&slot, &local), n) in samples.zip(b.samples.normals()) {
            self.boundary.normals[slot as usize] = world_normal(motion.pose, n, b.options.friction);
            let row = &mut self.boundary.rows[slot as usize];
            let x = motion.pose * local;
            let v = motion.velocity_at(x);
            moved2 = moved2.max((x - row.pos()).length_squared());
            v2 = v2.max(v.length_squared());
            row.set_pos(x);
            row.set_vel(v);
        }
        // the boundary's drift is the largest of its objects' own: each sample moves with one
        // object (summing the objects' drifts would rebuild the lists as many times sooner as
        // there are moving objects)
        let b = self.boundary.objects[handle.index()].as_mut().unwrap();
        b.speed = v2.sqrt();
        b.drift += moved2.sqrt();
        self.boundary.drift = self.boundary.drift.max(b.drift);
        self.boundary.v_max = self.boundary.v_max.max(v2.sqrt());
        if moved2 > 0.0 {
            // sleeping fluid that pressed on it must feel that it moved
            self.wake_resting_on(handle.index() as u32);
        }
        Ok(())
    }

    /// Gives a boundary object the solid its samples bound (in the object's frame, e.g. a
    /// collider's shape), or takes it away. After every substep, a fluid particle found inside
    /// the solid (a fast splash particle can pass a single layer of samples, since a particle
    /// without pressure feels no boundary force) is put back a quarter spacing outside its
    /// surface and loses its velocity into it. Tanks made by [`FluidWorld::add_box_tank`] and
    /// [`FluidWorld::add_closed_box`] have walls two spacings thick as their solid.
    pub fn set_boundary_solid(
        &mut self,
        handle: BoundaryHandle,
        solid: Option<SharedShape>,
    ) -> SphResult<()> {
        self.object(handle)?;
        let b = self.boundary.objects[handle.index()].as_mut().unwrap();
        b.solid = solid;
        self.boundary.n_solids = self
            .boundary
            .objects
            .iter()
            .flatten()
            .filter(|b| b.solid.is_some())
            .count();
        Ok(())
    }

    /// Whether a boundary object has a solid ([`FluidWorld::set_boundary_solid`]).
    pub fn boundary_has_solid(&self, handle: BoundaryHandle) -> SphResult<bool> {
        Ok(self.object(handle)?.solid.is_some())
    }

    /// The current motion of a boundary object.
    pub fn boundary_motion(&self, handle: BoundaryHandle) -> SphResult<BoundaryMotion> {
        Ok(self.object(handle)?.motion)
    }

    /// Force and torque the fluid put on a boundary object during the last substep; zero
    /// unless the object was added with [`BoundaryOptions::measure_force`].
    pub fn boundary_force(&self, handle: BoundaryHandle) -> SphResult<BoundaryForce> {
        Ok(self.object(handle)?.force)
    }

    /// Number of boundary objects (removed ones excluded).
    pub fn num_boundaries(&self) -> usize {
        self.boundary.objects.iter().flatten().count()
    }

    fn object(&self, handle: BoundaryHandle) -> SphResult<&BoundaryObject> {
        self.boundary
            .objects
            .get(handle.index())
            .and_then(|b| b.as_ref())
            .ok_or_else(|| {
                SphError::invalid(
                    "boundary",
                    format!("no boundary object with handle {}", handle.index()),
                )
            })
    }

    /// Rebuilds every boundary row from the objects' samples and motions and re-sorts them into
    /// the boundary grid.
    pub(super) fn rebuild_boundary(&mut self) {
        let rho0 = self.fluid.rest_density;
        let n: usize = self
            .boundary
            .objects
            .iter()
            .flatten()
            .map(|b| b.samples.len())
            .sum();
        let mut rows = Vec::with_capacity(n);
        let mut normals = Vec::with_capacity(n);
        let mut depths = Vec::with_capacity(n);
        let mut owner = Vec::with_capacity(n);
        // the viscosity of boundaries needs nu, known once c_s is
        let nu = self
            .c_s
            .or(match self.fluid.speed_of_sound {
                SpeedOfSound::Fixed(c) => Some(c),
                _ => None,
            })
            .map(|c| self.fluid.kinematic_viscosity(c))
            .unwrap_or(0.0);
        let mut v2 = 0.0f32;
        let mut speeds = vec![0.0f32; self.boundary.objects.len()];
        for (k, b) in self.boundary.objects.iter().enumerate() {
            let Some(b) = b else { continue };
            let mut v2_object = 0.0f32;
            let samples = b.samples.points().iter().zip(b.samples.volumes());
            let samples = samples.zip(b.samples.depths());
            for (((p, v), &depth), n) in samples.zip(b.samples.normals()) {
                let mut row = Row::default();
                let x = b.motion.pose * *p;
                row.set_pos(x);
                // a static object may still have a surface velocity (a conveyor belt)
                let vel = b.motion.velocity_at(x);
                v2_object = v2_object.max(vel.length_squared());
                row.set_vel(vel);
                row.0[3] = rho0 * v;
                row.0[7] = b.options.friction * nu;
                rows.push(row);
                normals.push(world_normal(b.motion.pose, n, b.options.friction));
                // the mirrored no-slip velocity needs the line of the normal
                let has_normal = n[0] != 0.0 || n[1] != 0.0 || n[2] != 0.0;
                depths.push(if has_normal { depth } else { 0.0 });
                owner.push(k as u32);
            }
            speeds[k] = v2_object.sqrt();
            v2 = v2.max(v2_object);
        }
        for (b, &v) in self.boundary.objects.iter_mut().zip(&speeds) {
            if let Some(b) = b {
                b.speed = v;
            }
        }
        let mut order = Vec::new();
        // cells a little over half the search radius, so that a query reaching the radius plus
        // the boundary's drift stays within two cells
        self.boundary.grid.build(
            rows.len(),
            |i| rows[i].pos(),
            0.6 * self.search_radius(),
            &mut GridScratch::default(),
            &mut order,
        );
        self.boundary.rows = order.iter().map(|&i| rows[i as usize]).collect();
        self.boundary.normals = order.iter().map(|&i| normals[i as usize]).collect();
        self.boundary.depths = order.iter().map(|&i| depths[i as usize]).collect();
        self.boundary.owner = order.iter().map(|&i| owner[i as usize]).collect();
        // each object's slots, in the order of its samples
        for b in self.boundary.objects.iter_mut().flatten() {
            b.rows.clear();
        }
        let mut sample_slot = vec![0u32; rows.len()];
        for (slot, &i) in order.iter().enumerate() {
            sample_slot[i as usize] = slot as u32;
        }
        let mut first = 0usize;
        for b in self.boundary.objects.iter_mut().flatten() {
            let m = b.samples.len();
            b.rows.extend_from_slice(&sample_slot[first..first + m]);
            first += m;
        }
        self.boundary.measure = self
            .boundary
            .objects
            .iter()
            .map(|b| b.as_ref().is_some_and(|b| b.options.measure_force))
            .collect();
        self.boundary.n_measured = self.boundary.measure.iter().filter(|&&m| m).count();
        self.boundary.v_max = v2.sqrt();
        self.boundary.drift = 0.0;
        for b in self.boundary.objects.iter_mut().flatten() {
            b.drift = 0.0;
        }
        self.boundary.dirty = false;
    }

    /// Stores the forces of the last reaction pass on their objects.
    pub(super) fn store_boundary_forces(&mut self) {
        for (k, b) in self.boundary.objects.iter_mut().enumerate() {
            let Some(b) = b else { continue };
            if !b.options.measure_force {
                continue;
            }
            let s = &self.boundary.reactions[k];
            b.force = BoundaryForce {
                force: Vector::new(s[0] as f32, s[1] as f32, s[2] as f32),
                torque: Vector::new(s[3] as f32, s[4] as f32, s[5] as f32),
            };
        }
    }
}

impl FluidWorld {
    /// Adds a wall-weight wall ([`Wall`]; Harada et al. 2007): a plane or a solid box the
    /// fluid feels through its distance alone, without boundary samples. Free-slip. Returns the
    /// wall's handle.
    pub fn add_wall(&mut self, wall: Wall) -> SphResult<WallHandle> {
        if !wall.is_valid() {
            return Err(SphError::invalid(
                "wall",
                format!(
                    "needs a finite point and a unit normal (plane), or a finite pose and positive half extents (cuboid); got {wall:?}"
                ),
            ));
        }
        if self.boundary.walls.table.is_none() {
            self.boundary.walls.table = Some(WallWeightTable::new(
                self.fluid.spacing,
                self.fluid.particle_mass(),
            ));
        }
        self.boundary.wall_list.push(Some(wall));
        self.boundary.walls.walls.push(wall);
        Ok(WallHandle::from_index(self.boundary.wall_list.len() - 1))
    }

    /// Removes a wall-weight wall by the handle [`FluidWorld::add_wall`] returned. A handle
    /// already removed is an error.
    pub fn remove_wall(&mut self, handle: WallHandle) -> SphResult<()> {
        match self.boundary.wall_list.get_mut(handle.index()) {
            Some(w @ Some(_)) => {
                *w = None;
                self.boundary.walls.walls =
                    self.boundary.wall_list.iter().flatten().copied().collect();
                Ok(())
            }
            _ => Err(SphError::invalid(
                "wall",
                format!("no wall-weight wall with handle {}", handle.index()),
            )),
        }
    }

    /// Adds an open-top box tank of wall-weight walls (floor and four sides) whose wetted inner
    /// faces are `inner_min..inner_max`: the counterpart of [`FluidWorld::add_box_tank`]
    /// without samples.
    pub fn add_wall_box_tank(&mut self, inner_min: Vector, inner_max: Vector) -> SphResult<()> {
        self.check_box("tank", inner_min, inner_max)?;
        let planes = [
            (inner_min, Vector::X),
            (inner_max, -Vector::X),
            (inner_min, Vector::Y),
            (inner_min, Vector::Z),
            (inner_max, -Vector::Z),
        ];
        for (point, normal) in planes {
            self.add_wall(Wall::Plane { point, normal })?;
        }
        Ok(())
    }

    /// The wall-weight walls (removed ones excluded).
    pub fn walls(&self) -> &[Wall] {
        &self.boundary.walls.walls
    }
}

/// A sample's normal ([`BoundarySamples::normals`]) in the world frame of an object at `pose`.
#[inline]
/// Only free-slip objects (`friction == 0`) get their pressure projected (`w = n[3]`); others
/// keep the unprojected Akinci term (`w = 0`): see the [`crate::boundary`] module docs.
fn world_normal(pose: Pose, n: &[f32; 4], friction: f32) -> [f32; 4] {
    let v = pose.rotation * Vector::new(n[0], n[1], n[2]);
    let w = if friction > 0.0 { 0.0 } else { n[3] };
    [v.x, v.y, v.z, w]
}

/// The solid of a box tank: its walls ([`crate::boundary::box_tank_walls`]) as one compound.
pub(super) fn box_walls(
    inner_min: Vector,
    inner_max: Vector,
    thickness: f32,
    lid: bool,
) -> SharedShape {
    SharedShape::compound(
        crate::boundary::box_tank_walls(inner_min, inner_max, thickness, lid)
            .into_iter()
            .map(|(a, b)| {
                let h = 0.5 * (b - a);
                (
                    Pose::from_translation(0.5 * (a + b)),
                    SharedShape::cuboid(h.x, h.y, h.z),
                )
            })
            .collect(),
    )
}

impl FluidWorld {
    /// Wakes the sleeping fluid within the kernel support of a boundary object's samples (a
    /// moving body must not move through fluid that does not react; docs/coupling.md). With sleeping
    /// off it does nothing. Returns how many particles were woken; they join the active set at
    /// the next step.
    pub fn wake_near_boundary(&mut self, handle: BoundaryHandle) -> SphResult<usize> {
        let mut found = std::mem::take(&mut self.wake_scratch);
        let b = self.object(handle)?;
        if self.sleep == crate::params::SleepMode::Off || b.rows.len() != b.samples.len() {
            self.wake_scratch = found;
            return Ok(0);
        }
        let support = self.kernel.support();
        // resting particles have not moved since they were binned; stopped ones in the moving
        // part at most `drift`
        let reach = support + self.active.drift;
        let r2 = support * support;
        found.clear();
        {
            let rows = &self.particles.rows;
            let state = &self.particles.state;
            let grids = [
                (&self.active.resting_grid, 0usize),
                (&self.active.moving_grid, self.active.n_resting),
            ];
            for &slot in &b.rows {
                let x = self.boundary.rows[slot as usize].pos();
                for (grid, offset) in grids {
                    if grid.is_empty() {
                        continue;
                    }
                    let reach = reach.min(2.0 * grid.cell_size());
                    grid.for_each_span(x, reach, |a, e| {
                        for j in offset + a..offset + e {
                            let s = state[j];
                            if (s == ParticleState::Intermediate as u8
                                || s == ParticleState::Asleep as u8)
                                && (rows[j].pos() - x).length_squared() < r2
                            {
                                found.push(j as u32);
                            }
                        }
                    });
                }
            }
        }
        found.sort_unstable();
        found.dedup();
        let n = found.len();
        for &j in &found {
            self.wake(j as usize);
        }
        self.wake_scratch = found;
        Ok(n)
    }
}
