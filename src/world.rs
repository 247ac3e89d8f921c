//! [`FluidWorld`]: the fluid, its boundaries, and the step.

use crate::error::{SphError, SphResult};
use crate::fluid::{DEAD, ParticleState};
use crate::fluid::{FluidParticles, NO_INDEX, Row};
use crate::grid::UniformGrid;
use crate::kernel::CubicSpline;
use crate::math::{DVec3, Pose, Vector};
use crate::params::SleepMode;
use crate::params::{Domain, FluidParams, NegativePressure, SolverParams, SpeedOfSound};
use crate::solver::eqs::Eqs;
use crate::solver::wcsph::ChunkForces;
use crate::stats::{DensityError, FrameReport, StateCounts, StepStats};
use std::sync::Arc;

mod active_set;
mod boundaries;
mod boundary_set;
mod open;
mod periodic;
mod resting;
mod snapshot;
mod step;

use active_set::ActiveSet;
use boundary_set::BoundarySet;

pub use crate::boundary::BoundaryMotion;
pub use crate::handles::{BoundaryHandle, OpenBoundaryHandle, ParticleId, ParticleIds, WallHandle};
pub use boundaries::{BoundaryForce, BoundaryOptions};
pub use snapshot::FluidSnapshot;

/// One particle as read back from a [`FluidWorld`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleData {
    /// Stable id (survives the internal reordering).
    pub id: ParticleId,
    /// Position in m.
    pub position: Vector,
    /// Velocity in m/s.
    pub velocity: Vector,
    /// Density in kg/m³ (as of the last step).
    pub density: f32,
    /// Pressure in Pa (as of the last step).
    pub pressure: f32,
    /// Sleeping state (always Awake with sleeping off).
    pub state: ParticleState,
}

/// Builder of a [`FluidWorld`]; parameters are validated by [`FluidWorldBuilder::build`].
#[derive(Debug, Clone)]
pub struct FluidWorldBuilder {
    fluid: FluidParams,
    solver: SolverParams,
    sleep: SleepMode,
    gravity: Vector,
    pool: Option<Arc<rayon::ThreadPool>>,
}

impl Default for FluidWorldBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl FluidWorldBuilder {
    /// Default water (spacing 2 cm), default solver settings, gravity `(0, -9.81, 0)`.
    pub fn new() -> Self {
        Self {
            fluid: FluidParams::default(),
            solver: SolverParams::default(),
            sleep: SleepMode::Off,
            gravity: Vector::new(0.0, -9.81, 0.0),
            pool: None,
        }
    }

    /// Sets the sleeping strategy (default [`SleepMode::Off`], standard WCSPH).
    pub fn sleep(mut self, sleep: SleepMode) -> Self {
        self.sleep = sleep;
        self
    }

    /// Sets all fluid parameters.
    pub fn fluid(mut self, fluid: FluidParams) -> Self {
        self.fluid = fluid;
        self
    }

    /// Sets the particle spacing in metres.
    pub fn spacing(mut self, spacing: f32) -> Self {
        self.fluid.spacing = spacing;
        self
    }

    /// Sets the speed of sound (and so the stiffness).
    pub fn speed_of_sound(mut self, c: SpeedOfSound) -> Self {
        self.fluid.speed_of_sound = c;
        self
    }

    /// Sets the handling of negative pressure.
    pub fn negative_pressure(mut self, n: NegativePressure) -> Self {
        self.fluid.negative_pressure = n;
        self
    }

    /// Sets all solver parameters.
    pub fn solver(mut self, solver: SolverParams) -> Self {
        self.solver = solver;
        self
    }

    /// Makes the axes marked in `axes` (x, y, z) periodic with period `min..max` along each
    /// (see [`crate::params::Periodic`]); checked by [`FluidWorldBuilder::build`].
    pub fn periodic(mut self, axes: [bool; 3], min: Vector, max: Vector) -> Self {
        self.solver.periodic = crate::params::Periodic {
            axes,
            min: min.to_array(),
            max: max.to_array(),
        };
        self
    }

    /// Puts the fluid's local coordinates at `origin` in the world frame
    /// ([`SolverParams::origin`]): every position the world takes or gives is relative to it,
    /// and the Rapier coupling converts Rapier's world poses. Checked by
    /// [`FluidWorldBuilder::build`] (finite, naming `solver.origin`).
    pub fn origin(mut self, origin: DVec3) -> Self {
        self.solver.origin = origin;
        self
    }

    /// Sets gravity in m/s².
    pub fn gravity(mut self, g: Vector) -> Self {
        self.gravity = g;
        self
    }

    /// Runs the fluid's parallel work on this pool (as Rapier's
    /// `PhysicsPipeline::set_thread_pool`); without one, on the pool of the calling thread,
    /// usually rayon's global pool.
    pub fn thread_pool(mut self, pool: Arc<rayon::ThreadPool>) -> Self {
        self.pool = Some(pool);
        self
    }

    /// Validates the parameters and builds an empty world.
    pub fn build(self) -> SphResult<FluidWorld> {
        self.fluid.validate()?;
        self.solver.validate()?;
        self.sleep.validate()?;
        check_gravity(self.gravity)?;
        if self.solver.periodic.is_on() {
            let support = CubicSpline::new(self.fluid.spacing).support();
            self.solver
                .periodic
                .validate(support * (1.0 + self.solver.neighbor_skin))?;
            if self.sleep != SleepMode::Off {
                return Err(SphError::invalid(
                    "sleep",
                    "must be off with periodic boundaries (solver.periodic)",
                ));
            }
        }
        Ok(FluidWorld {
            kernel: CubicSpline::new(self.fluid.spacing),
            fluid: self.fluid,
            solver: self.solver,
            sleep: self.sleep,
            gravity: self.gravity,
            pool: self.pool,
            particles: FluidParticles::default(),
            active: ActiveSet::default(),
            boundary: BoundarySet::default(),
            last_dt: 0.0,
            wake_scratch: Vec::new(),
            step_backup: Vec::new(),
            chunk_forces: Vec::new(),
            c_s: None,
            time: 0.0,
            steps: 0,
            v_max: 0.0,
            escaped: 0,
            ghosts: Default::default(),
            open: Vec::new(),
        })
    }
}

/// Gravity must be finite and at most [`crate::params::MAX_GRAVITY`] (its square enters the
/// speed of sound and the pressure).
fn check_gravity(g: Vector) -> SphResult<()> {
    if !g.is_finite() {
        return Err(SphError::invalid(
            "gravity",
            format!("must be finite, got {g:?}"),
        ));
    }
    if g.length() > crate::params::MAX_GRAVITY {
        return Err(SphError::invalid(
            "gravity",
            format!(
                "must be at most {} m/s² (a thousand g) in magnitude, got {g:?}",
                crate::params::MAX_GRAVITY
            ),
        ));
    }
    Ok(())
}

/// A weakly compressible SPH fluid with its boundaries.
///
/// Build one with [`FluidWorld::builder`], fill it with [`FluidWorld::add_block`], add walls
/// ([`FluidWorld::add_box_tank`], [`FluidWorld::add_boundary`]), then advance it with
/// [`FluidWorld::step_frame`].
///
/// Particles are kept in grid-cell order and re-sorted as they move; every particle has a
/// stable id, and readback ([`FluidWorld::particles`], [`FluidWorld::particle`]) gives ids with
/// the values.
#[derive(Debug)]
pub struct FluidWorld {
    fluid: FluidParams,
    solver: SolverParams,
    sleep: SleepMode,
    gravity: Vector,
    kernel: CubicSpline,
    pool: Option<Arc<rayon::ThreadPool>>,
    particles: FluidParticles,
    /// The particles with neighbour lists and the grids and lists that find them.
    active: ActiveSet,
    /// The boundary samples, objects and walls.
    boundary: BoundarySet,
    last_dt: f32,
    wake_scratch: Vec<u32>,
    /// The members' rows before integration, kept when solids may undo the step.
    step_backup: Vec<Row>,
    chunk_forces: Vec<ChunkForces>,
    c_s: Option<f32>,
    time: f64,
    steps: u64,
    /// Largest particle speed after the last substep, raised by kicks and added particles
    /// since (the next substep's CFL condition reads it).
    v_max: f32,
    /// Particles removed because they left the domain, since the world was built.
    escaped: u64,
    /// Ghost particles of the periodic axes (empty without them).
    ghosts: periodic::Ghosts,
    /// The inflows and outflows (`None` for removed ones).
    open: Vec<Option<open::OpenState>>,
}

impl FluidWorld {
    /// A builder with default parameters.
    pub fn builder() -> FluidWorldBuilder {
        FluidWorldBuilder::new()
    }

    /// Where the fluid's local coordinates start in the world frame ([`SolverParams::origin`]).
    pub fn origin(&self) -> DVec3 {
        self.solver.origin
    }

    /// The local coordinates of the world-frame point `world` (see [`SolverParams::origin`]):
    /// `world - origin`, rounded once to `f32`.
    pub fn to_local(&self, world: DVec3) -> Vector {
        (world - self.solver.origin).as_vec3()
    }

    /// The world-frame point of the local position `local`: `origin + local`, in `f64`.
    pub fn to_world(&self, local: Vector) -> DVec3 {
        self.solver.origin + local.as_dvec3()
    }

    /// A world-frame `f32` point (as Rapier gives them) in local coordinates. The difference is
    /// taken in `f64`, so a point near the origin keeps every bit Rapier has (with a zero origin
    /// the point itself).
    pub fn point_to_local(&self, world: Vector) -> Vector {
        self.to_local(world.as_dvec3())
    }

    /// A world-frame pose (as Rapier gives them) in local coordinates: its translation through
    /// [`FluidWorld::point_to_local`], its rotation unchanged.
    pub fn pose_to_local(&self, world: &Pose) -> Pose {
        Pose::from_parts(self.point_to_local(world.translation), world.rotation)
    }

    /// Fluid parameters.
    pub fn fluid_params(&self) -> &FluidParams {
        &self.fluid
    }

    /// Solver parameters.
    pub fn solver_params(&self) -> &SolverParams {
        &self.solver
    }

    /// Gravity in m/s².
    pub fn gravity(&self) -> Vector {
        self.gravity
    }

    /// Sets the gravity acceleration (m/s²) for the following steps. The speed of sound, once
    /// resolved from the first step's gravity ([`SpeedOfSound::Auto`]), is kept.
    pub fn set_gravity(&mut self, g: Vector) -> SphResult<()> {
        check_gravity(g)?;
        self.gravity = g;
        Ok(())
    }

    /// The kernel in use (smoothing length = spacing).
    pub fn kernel(&self) -> &CubicSpline {
        &self.kernel
    }

    /// Simulated time in seconds.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Substeps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The speed of sound in use, once known (set at the first step for
    /// [`SpeedOfSound::Auto`]).
    pub fn speed_of_sound(&self) -> Option<f32> {
        match self.fluid.speed_of_sound {
            SpeedOfSound::Fixed(c) => Some(c),
            SpeedOfSound::Auto { .. } => self.c_s,
        }
    }

    /// Kinematic viscosity in use, once the speed of sound is known.
    pub fn kinematic_viscosity(&self) -> Option<f32> {
        self.speed_of_sound()
            .map(|c| self.fluid.kinematic_viscosity(c))
    }

    /// Number of fluid particles.
    pub fn num_particles(&self) -> usize {
        self.particles.len() - self.active.n_dead
    }

    /// The sleeping strategy.
    pub fn sleep_mode(&self) -> &SleepMode {
        &self.sleep
    }

    /// Number of boundary samples of all boundary objects.
    pub fn num_boundary_particles(&self) -> usize {
        self.boundary
            .objects
            .iter()
            .flatten()
            .map(|b| b.samples.len())
            .sum()
    }

    /// Mass of one fluid particle in kg.
    pub fn particle_mass(&self) -> f32 {
        self.fluid.particle_mass()
    }

    /// Adds fluid particles on a cubic lattice of the fluid's spacing filling the box
    /// `min..max`: the first layer sits half a spacing inside each face. Returns the ids given to
    /// the new particles (consecutive).
    pub fn add_block(&mut self, min: Vector, max: Vector) -> SphResult<ParticleIds> {
        self.add_block_with_velocity(min, max, Vector::ZERO)
    }

    /// As [`FluidWorld::add_block`], with an initial velocity.
    pub fn add_block_with_velocity(
        &mut self,
        min: Vector,
        max: Vector,
        velocity: Vector,
    ) -> SphResult<ParticleIds> {
        if !min.is_finite() {
            return Err(SphError::invalid(
                "block.min",
                format!("must be finite, got {min:?}"),
            ));
        }
        if !max.is_finite() {
            return Err(SphError::invalid(
                "block.max",
                format!("must be finite, got {max:?}"),
            ));
        }
        if !velocity.is_finite() {
            return Err(SphError::invalid("block.velocity", "must be finite"));
        }
        let s = self.fluid.spacing;
        let ext = max - min;
        if ext.min_element() < s {
            return Err(SphError::invalid(
                "block.max",
                format!(
                    "must exceed block.min by at least one spacing ({s} m) along every axis, got {ext:?}"
                ),
            ));
        }
        let n = |e: f32| (e / s + 1e-4).floor() as usize;
        let (nx, ny, nz) = (n(ext.x), n(ext.y), n(ext.z));
        let points: Vec<Vector> = (0..nz)
            .flat_map(|k| {
                (0..ny).flat_map(move |j| {
                    (0..nx).map(move |i| {
                        min + Vector::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5) * s
                    })
                })
            })
            .collect();
        self.add_particles(&points, |_| velocity)
    }

    /// Adds particles at the given positions with velocities from `velocity(k)` for the `k`-th
    /// point. Returns their ids.
    pub fn add_particles(
        &mut self,
        positions: &[Vector],
        velocity: impl Fn(usize) -> Vector,
    ) -> SphResult<ParticleIds> {
        let vels: Vec<Vector> = (0..positions.len()).map(&velocity).collect();
        if let Some(k) = positions.iter().position(|p| !p.is_finite()) {
            return Err(SphError::invalid(
                format!("positions[{k}]"),
                "must be finite",
            ));
        }
        if let Some(k) = vels.iter().position(|v| !v.is_finite()) {
            return Err(SphError::invalid(
                format!("velocities[{k}]"),
                "must be finite",
            ));
        }
        if (positions.len() as u64) > self.particles.index_of_id.ids_left() {
            return Err(SphError::invalid(
                "positions",
                format!(
                    "{} particles would exceed the ids a world can issue: ids are u32 and never \
                     reused, {} are left",
                    positions.len(),
                    self.particles.index_of_id.ids_left()
                ),
            ));
        }
        let first = self.particles.index_of_id.next_id() as u32;
        let rho0 = self.fluid.rest_density;
        self.particles.reserve_exact(positions.len());
        if self.sleep != SleepMode::Off {
            self.particles.enable_sleep_data();
        }
        for (p, v) in positions.iter().zip(vels) {
            // the next substep's CFL condition must see the new particles' speeds
            self.v_max = self.v_max.max(v.length());
            let id = self.particles.push(*p, v, rho0);
            self.active.pending.push(id);
        }
        self.active.lists_valid = false;
        Ok(ParticleIds::new(first, first + positions.len() as u32))
    }

    /// Adds an open-top box tank whose wetted inner faces are `inner_min..inner_max`, sampled
    /// with boundary particles at the fluid's spacing (see [`crate::boundary::box_tank_boundary`]).
    pub fn add_box_tank(
        &mut self,
        inner_min: Vector,
        inner_max: Vector,
        options: BoundaryOptions,
    ) -> SphResult<BoundaryHandle> {
        self.check_box("tank", inner_min, inner_max)?;
        let s = self.fluid.spacing;
        let samples = crate::boundary::box_tank_boundary(inner_min, inner_max, s);
        let h = self.add_boundary(samples, Pose::IDENTITY, options)?;
        let walls = boundaries::box_walls(inner_min, inner_max, 2.0 * s, false);
        self.set_boundary_solid(h, Some(walls))?;
        Ok(h)
    }

    /// Adds a closed box (a tank with a lid) whose wetted inner faces are
    /// `inner_min..inner_max`, sampled like [`FluidWorld::add_box_tank`].
    pub fn add_closed_box(
        &mut self,
        inner_min: Vector,
        inner_max: Vector,
        options: BoundaryOptions,
    ) -> SphResult<BoundaryHandle> {
        self.check_box("box", inner_min, inner_max)?;
        let s = self.fluid.spacing;
        let samples = crate::boundary::closed_box_boundary(inner_min, inner_max, s);
        let h = self.add_boundary(samples, Pose::IDENTITY, options)?;
        let walls = boundaries::box_walls(inner_min, inner_max, 2.0 * s, true);
        self.set_boundary_solid(h, Some(walls))?;
        Ok(h)
    }

    fn check_box(&self, what: &str, inner_min: Vector, inner_max: Vector) -> SphResult<()> {
        if !inner_min.is_finite() {
            return Err(SphError::invalid(
                format!("{what}.inner_min"),
                format!("must be finite, got {inner_min:?}"),
            ));
        }
        if !inner_max.is_finite() {
            return Err(SphError::invalid(
                format!("{what}.inner_max"),
                format!("must be finite, got {inner_max:?}"),
            ));
        }
        let ext = inner_max - inner_min;
        if ext.min_element() <= 0.0 {
            return Err(SphError::invalid(
                format!("{what}.inner_max"),
                format!("inner_max must exceed inner_min along every axis, got extent {ext:?}"),
            ));
        }
        Ok(())
    }

    /// Every particle, in the internal (cell) order.
    pub fn particles(&self) -> impl Iterator<Item = ParticleData> + '_ {
        (0..self.particles.len())
            .filter(|&i| self.particles.state[i] != DEAD)
            .map(|i| self.data_at(i))
    }

    fn data_at(&self, i: usize) -> ParticleData {
        let p = &self.particles;
        ParticleData {
            id: ParticleId::from_raw(p.id[i]),
            position: if self.periodic_on() {
                self.wrap_position(p.rows[i].pos())
            } else {
                p.rows[i].pos()
            },
            velocity: p.rows[i].vel(),
            density: p.density[i],
            pressure: p.pressure[i],
            state: match p.state[i] {
                0 => ParticleState::Awake,
                1 => ParticleState::Intermediate,
                _ => ParticleState::Asleep,
            },
        }
    }

    /// Number of particles in each state after the last step (all Awake before the first).
    pub fn state_counts(&self) -> StateCounts {
        let n = self.num_particles();
        if self.steps == 0 {
            return StateCounts {
                awake: n,
                intermediate: 0,
                asleep: 0,
            };
        }
        let (a, i) = (self.active.counts.awake, self.active.counts.intermediate);
        StateCounts {
            awake: a,
            intermediate: i,
            asleep: n.saturating_sub(a + i),
        }
    }

    /// Removes particles (a drain or sink). Their sleeping neighbours are re-evaluated at the
    /// next step, so fluid that loses its support wakes and falls instead of hanging in the air.
    /// Unknown ids are an error and nothing is removed.
    pub fn remove_particles(&mut self, ids: &[ParticleId]) -> SphResult<()> {
        let mut slots = Vec::with_capacity(ids.len());
        for &id in ids {
            slots.push(self.index(id)?);
        }
        // the grids hold the slots as they were last binned; slots only move when the grids
        // are rebuilt, so they stay usable after additions and earlier removals (a particle
        // moved at most `drift` since it was binned, a sleeping one not at all)
        let reach = self.search_radius() + self.active.drift;
        let r2 = reach * reach;
        let mut near = std::mem::take(&mut self.wake_scratch);
        for &i in &slots {
            if self.particles.state[i] == DEAD {
                continue;
            }
            // wake the neighbours: they may have lost their support
            if self.sleep != SleepMode::Off {
                let x = self.particles.rows[i].pos();
                near.clear();
                let mut visit = |g: &UniformGrid, off: usize, rows: &[Row]| {
                    if g.is_empty() {
                        return;
                    }
                    g.for_each_span(x, reach.min(2.0 * g.cell_size()), |a, b| {
                        let (a, b) = ((a + off).min(rows.len()), (b + off).min(rows.len()));
                        for (k, r) in rows[a..b].iter().enumerate() {
                            if (r.pos() - x).length_squared() < r2 {
                                near.push((a + k) as u32);
                            }
                        }
                    });
                };
                visit(&self.active.resting_grid, 0, &self.particles.rows);
                visit(
                    &self.active.moving_grid,
                    self.active.n_resting,
                    &self.particles.rows,
                );
                for &j in &near {
                    let j = j as usize;
                    let st = self.particles.state[j];
                    if st == ParticleState::Asleep as u8 {
                        self.particles.state[j] = ParticleState::Intermediate as u8;
                        self.active.pending.push(self.particles.id[j]);
                    }
                }
            }
            let id = self.particles.id[i];
            self.particles.kill(i);
            self.particles.index_of_id.remove(id);
            self.active.n_dead += 1;
        }
        self.wake_scratch = near;
        self.active.needs_compaction = true;
        self.active.lists_valid = false;
        Ok(())
    }

    /// The particle with this id, if it exists.
    pub fn particle(&self, id: ParticleId) -> Option<ParticleData> {
        let i = self.particles.index_of_id.get(id.index())?;
        (i != NO_INDEX).then(|| self.data_at(i as usize))
    }

    /// Sets the domain particles must stay in ([`SolverParams::domain`]; `None`: anywhere).
    /// The error names `solver.domain` and changes nothing.
    pub fn set_domain(&mut self, domain: Option<Domain>) -> SphResult<()> {
        if let Some(d) = &domain {
            d.validate("solver.domain")?;
        }
        self.solver.domain = domain;
        Ok(())
    }

    /// Particles removed because they left the domain since the world was built (each
    /// substep's count is [`StepStats::escaped`]).
    pub fn escaped(&self) -> u64 {
        self.escaped
    }

    /// Sets a particle's velocity. The value is not checked here: a non-finite velocity is
    /// reported by the next step as [`SphError::NonFinite`].
    ///
    /// With sleeping on, a particle that is not Awake is woken (it joins the active set at the
    /// next step), so that a kick is never lost on a sleeping particle.
    pub fn set_velocity(&mut self, id: ParticleId, velocity: Vector) -> SphResult<()> {
        let i = self.index(id)?;
        self.particles.rows[i].set_vel(velocity);
        // the next substep's CFL condition must see the kick (a NaN is caught by the step)
        self.v_max = self.v_max.max(velocity.length());
        self.wake(i);
        Ok(())
    }

    /// Makes slot `i` Awake (with sleeping on). It joins the active set at the next step: in
    /// its classification stage, incrementally (its lists built, its sleeping neighbours
    /// marked Intermediate), while the lists stay valid; at the rebuild otherwise. A particle
    /// already Awake starts its count towards sleep again (the adaptive mode's timer): it has
    /// not felt the kick yet, and stopping it in the next steps would zero the kick.
    fn wake(&mut self, i: usize) {
        if self.sleep == SleepMode::Off {
            return;
        }
        if self.particles.state[i] == ParticleState::Awake as u8 {
            if !self.particles.sleep.timer.is_empty() {
                self.particles.sleep.timer[i] = 0.0;
            }
            return;
        }
        self.particles.state[i] = ParticleState::Awake as u8;
        if !self.particles.sleep.timer.is_empty() {
            self.particles.sleep.timer[i] = 0.0;
        }
        let id = self.particles.id[i];
        if self.active.lists_valid {
            self.active.woken.push(id);
        } else {
            self.active.pending.push(id);
        }
    }

    /// Sets a particle's position (checked by the next step, and woken, as
    /// [`FluidWorld::set_velocity`]).
    pub fn set_position(&mut self, id: ParticleId, position: Vector) -> SphResult<()> {
        let i = self.index(id)?;
        self.particles.rows[i].set_pos(position);
        self.wake(i);
        self.active.lists_valid = false;
        Ok(())
    }

    fn index(&self, id: ParticleId) -> SphResult<usize> {
        match self.particles.index_of_id.get(id.index()) {
            Some(i) => Ok(i as usize),
            None => Err(SphError::UnknownParticle(id)),
        }
    }

    /// Mean and max of the compression `max(0, rho / rho0 - 1)` over the fluid particles
    /// (see [`DensityError`]).
    pub fn density_error(&self) -> DensityError {
        let rho0 = self.fluid.rest_density;
        let n = self.num_particles();
        if n == 0 {
            return DensityError::default();
        }
        let mut sum = 0.0f64;
        let mut max = 0.0f32;
        for (k, &rho) in self.particles.density.iter().enumerate() {
            if self.particles.state[k] == DEAD {
                continue;
            }
            let e = (rho / rho0 - 1.0).max(0.0);
            sum += e as f64;
            max = max.max(e);
        }
        DensityError {
            mean: (sum / n as f64) as f32,
            max,
        }
    }

    /// Mean number of neighbours (fluid and boundary, closer than the support radius, self
    /// excluded) over the fluid particles, from the current neighbour lists.
    pub fn mean_neighbor_count(&self) -> f32 {
        if self.active.slots.is_empty() || !self.active.lists_valid {
            return 0.0;
        }
        let s2 = self.kernel.support() * self.kernel.support();
        let rows = &self.particles.rows;
        let mut total = 0usize;
        let mut n = 0usize;
        for (k, &i) in self.active.slots.iter().enumerate() {
            let i = i as usize;
            if self.particles.state[i] > ParticleState::Intermediate as u8 {
                continue;
            }
            n += 1;
            let (fl, bl) = self.active.lists.of(k);
            let p = rows[i].pos();
            total += fl
                .iter()
                .filter(|&&j| (p - self.ghosts.position(rows, j as usize)).length_squared() < s2)
                .count();
            total += bl
                .iter()
                .filter(|&&b| (p - self.boundary.rows[b as usize].pos()).length_squared() < s2)
                .count();
        }
        total as f32 / n.max(1) as f32
    }

    /// Bytes held by the world's particle, boundary, grid and neighbour arrays.
    pub fn heap_bytes(&self) -> usize {
        self.particles.heap_bytes()
            + self.boundary.rows.capacity() * 32
            + self.boundary.normals.capacity() * 16
            + self.boundary.depths.capacity() * 4
            + self.active.moving_grid.heap_bytes()
            + self.boundary.grid.heap_bytes()
            + self.active.lists.heap_bytes()
            + self.active.order.capacity() * 4
            + self.active.visited.capacity() * 8
    }

    /// Instruction set the neighbour loops use on this machine (`"avx2+fma"` or `"scalar"`).
    pub fn simd_in_use(&self) -> &'static str {
        crate::solver::simd_name(self.solver.simd)
    }

    fn in_pool<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R {
        match self.pool.clone() {
            Some(pool) => pool.install(|| f(self)),
            // on a worker of the global pool this runs in place; from any other thread it moves
            // the whole step onto one worker, so that the step's parallel passes do not each
            // hand work over from a foreign thread
            None => rayon::scope(|_| f(self)),
        }
    }

    /// Advances the fluid by `frame_dt` seconds, taking as many substeps as the time-step
    /// conditions require, up to [`SolverParams::max_substeps_per_frame`]. At that cap the frame
    /// ends early: the report's `reached_substep_cap` is set and `simulated` says how much time
    /// was covered (the world's clock has advanced by exactly that much).
    pub fn step_frame(&mut self, frame_dt: f32) -> SphResult<FrameReport> {
        if !(frame_dt.is_finite() && frame_dt > 0.0) {
            return Err(SphError::invalid(
                "frame_dt",
                format!("must be positive and finite, got {frame_dt}"),
            ));
        }
        let mut report = FrameReport::empty();
        let mut remaining = frame_dt as f64;
        // below this the remaining time is rounding noise
        let tiny = frame_dt as f64 * 1e-6;
        while remaining > tiny {
            if report.substeps >= self.solver.max_substeps_per_frame {
                report.reached_substep_cap = true;
                break;
            }
            let s = self.substep(remaining as f32)?;
            report.add(&s);
            remaining -= s.dt as f64;
        }
        if report.substeps == 0 {
            report.dt_min = 0.0;
        }
        Ok(report)
    }

    /// One substep with the largest stable time step, at most `max_dt` seconds.
    pub fn substep(&mut self, max_dt: f32) -> SphResult<StepStats> {
        if !(max_dt.is_finite() && max_dt > 0.0) {
            return Err(SphError::invalid(
                "max_dt",
                format!("must be positive and finite, got {max_dt}"),
            ));
        }
        self.in_pool(|w| w.substep_inner(max_dt))
    }

    fn resolve_speed_of_sound(&mut self) -> f32 {
        match self.fluid.speed_of_sound {
            SpeedOfSound::Fixed(c) => c,
            SpeedOfSound::Auto { factor } => {
                if let Some(c) = self.c_s {
                    return c;
                }
                let g = self.gravity.length();
                let up = if g > 0.0 {
                    -self.gravity / g
                } else {
                    Vector::Y
                };
                let p = &self.particles;
                let mut lo = f32::INFINITY;
                let mut hi = f32::NEG_INFINITY;
                let mut v_max = 0.0f32;
                // removed particles wait for the next compaction as dead rows far away: they
                // must not count (a removal before the first step made the height 1e18 m)
                for (r, _) in p.rows.iter().zip(&p.state).filter(|(_, s)| **s != DEAD) {
                    let h = r.pos().dot(up);
                    lo = lo.min(h);
                    hi = hi.max(h);
                    v_max = v_max.max(r.vel().length());
                }
                for b in &self.boundary.rows {
                    lo = lo.min(b.pos().dot(up));
                }
                let height = if hi > lo { hi - lo } else { 0.0 };
                let c = factor * (2.0 * g * height).sqrt().max(v_max).max(0.1);
                self.c_s = Some(c);
                c
            }
        }
    }

    fn search_radius(&self) -> f32 {
        self.kernel.support() * (1.0 + self.solver.neighbor_skin)
    }

    fn simd(&self) -> bool {
        crate::solver::use_simd(self.solver.simd)
    }

    fn eqs(&self, c_s: f32) -> Eqs {
        Eqs::new(
            &self.fluid,
            c_s,
            self.gravity,
            crate::solver::use_simd(self.solver.simd),
        )
    }
}
