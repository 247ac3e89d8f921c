//! Two-way coupling with Rapier: the fluid feels Rapier's colliders, and dynamic bodies feel the
//! fluid (Akinci et al. 2012).
//!
//! A [`RapierCoupling`] keeps a registry of the coupled colliders. Each is sampled once, in its
//! local frame, into boundary particles ([`crate::boundary::sample_shape`], samples
//! [`crate::boundary::SAMPLE_INSET`] spacings behind the surface), and added to the
//! [`FluidWorld`] as a boundary object. Colliders of moving bodies are re-placed before every
//! fluid substep (fixed ones never); every force their samples put on the fluid is summed,
//! negated, into a force and a torque about the body's centre of mass and handed to Rapier as
//! the body's user force.
//!
//! Two levels of API:
//!
//! - [`RapierCoupling::step`] (with a [`PhysicsWorld`]) or [`RapierCoupling::step_sets`] (with
//!   Rapier's split sets, [`RapierSets`]) owns Rapier's step and advances Rapier and the fluid by
//!   one frame, in either [`CouplingMode`];
//! - [`RapierCoupling::step_fluid`], for programs that keep calling Rapier's step themselves:
//!   the fluid's part of a frame ([`CouplingMode::PerFrame`] only), before or after Rapier's step.
//!
//! Coupled dynamic bodies: the coupling owns their user force and torque (it resets them, then
//! adds the fluid's, never waking the body); push such bodies yourself with impulses. Sleeping
//! bodies are left untouched and their samples stay where they are.

mod displace;
mod registry;
mod sample_cache;
mod tank;
mod wake;

use crate::error::{SphError, SphResult};
use crate::math::{Pose, Vector};
use crate::stats::{FrameReport, StepStats};
use crate::world::{BoundaryHandle, BoundaryMotion, FluidWorld};
use rapier3d::dynamics::{
    CCDSolver, ImpulseJointSet, IntegrationParameters, IslandManager, MultibodyJointSet,
    RigidBodyHandle, RigidBodySet, SoftBodySet,
};
use rapier3d::geometry::{
    BroadPhaseBvh, ColliderHandle, ColliderSet, InteractionGroups, NarrowPhase,
};
use rapier3d::pipeline::{EventHandler, PhysicsHooks, PhysicsPipeline, PhysicsWorld};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A Rapier handle's `(index, generation)`: the ordered key of the coupling's maps, so that
/// sums run in a reproducible order.
type Raw = (u32, u32);

pub use displace::DISPLACE_GAP;
pub use registry::{CoupledCollider, PER_FRAME_MIN_DENSITY_RATIO};
pub use sample_cache::SamplingCounts;
pub use tank::box_tank_colliders;
pub use wake::{BodyWake, SleepingLoad};

/// How the fluid's substeps and Rapier's steps interleave.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum CouplingMode {
    /// Rapier steps with every fluid substep, with the fluid's time step and the force of that
    /// substep. Rapier runs (and its hooks and events fire) once per substep. The default: it
    /// costs about 1 % more per frame than `PerFrame` with a few bodies and stays stable for
    /// light bodies (docs/coupling.md, "Lockstep or PerFrame").
    #[default]
    Lockstep,
    /// Bodies move with their frame-start velocity across the fluid substeps; the summed
    /// impulse goes to Rapier once per frame, which then steps once with the frame's time step.
    /// Cheaper with large Rapier scenes, and the only mode for programs that step Rapier
    /// themselves ([`RapierCoupling::step_fluid`]); light bodies (below about the fluid's
    /// density, whose added mass exceeds their own) lag on water entry and can be thrown out
    /// at 60 Hz frames: use shorter frames for them.
    PerFrame,
}

/// Which colliders the fluid feels.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub enum CouplingSelection {
    /// Every collider that is not a sensor (the default).
    #[default]
    All,
    /// Exactly these colliders.
    Colliders(Vec<ColliderHandle>),
    /// The colliders whose collision groups interact with these (Rapier's `test`).
    Groups(InteractionGroups),
}

/// How the fluid feels a coupled collider.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum BoundaryModel {
    /// Boundary samples (Akinci et al. 2012): every shape, static or moving, with friction and
    /// forces on the body.
    #[default]
    Sampled,
    /// Wall-weight function (Harada et al. 2007), no samples: only for cuboids of fixed bodies
    /// (other colliders stay sampled). Free-slip, and no force readback.
    WallWeight,
}

/// Options of a [`RapierCoupling`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CouplingOptions {
    /// Boundary friction of coupled colliders, a multiple of the fluid's viscosity (see
    /// [`crate::BoundaryOptions::friction`]). Default 1: bodies drag fluid like fluid does.
    pub friction: f32,
    /// Also measure the fluid's force on fixed bodies (and on colliders without a body), for
    /// readback; off by default, since nothing moves them.
    pub measure_fixed: bool,
    /// Where the fluid can reach, world frame: large meshes and heightfields are only sampled
    /// inside this box. `None`: the fluid's bounding box when the collider is registered, grown
    /// by half its largest side and four spacings.
    pub region: Option<(Vector, Vector)>,
    /// Model of the cuboid colliders of fixed bodies (walls, tank sides, obstacles).
    pub fixed_cuboids: BoundaryModel,
    /// When the fluid wakes a dynamic body that Rapier put to sleep; `None`: never.
    pub body_wake: Option<BodyWake>,
    /// A collider with a solid that is coupled where fluid already is removes the particles
    /// inside it (and closer than [`DISPLACE_GAP`] spacings to its surface); so does a fixed or
    /// parentless collider the user moves, and a collider whose shape changes, at its new
    /// place or shape. Default on. Off, such a collider pushes the fluid it covers out through
    /// its solid instead, which jams it against the faces: a body moved or grown into deep
    /// water throws it out (measured in `tests/coupling_edges.rs`).
    pub displace_fluid: bool,
}

impl Default for CouplingOptions {
    fn default() -> Self {
        Self {
            friction: 1.0,
            measure_fixed: false,
            region: None,
            fixed_cuboids: BoundaryModel::Sampled,
            body_wake: Some(BodyWake::default()),
            displace_fluid: true,
        }
    }
}

/// The fluid's force and torque on a body, torque about its centre of mass.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BodyForce {
    /// Force in N.
    pub force: Vector,
    /// Torque in N m about the body's centre of mass.
    pub torque: Vector,
}

/// Rapier's split sets, borrowed for one coupled frame ([`RapierCoupling::step_sets`]).
pub struct RapierSets<'a> {
    /// Gravity for bodies and fluid alike.
    pub gravity: Vector,
    /// Rapier's parameters; `dt` is set by the coupling during the frame and restored after.
    pub integration_parameters: &'a mut IntegrationParameters,
    /// The physics pipeline.
    pub pipeline: &'a mut PhysicsPipeline,
    /// Islands.
    pub islands: &'a mut IslandManager,
    /// Broad phase.
    pub broad_phase: &'a mut BroadPhaseBvh,
    /// Narrow phase.
    pub narrow_phase: &'a mut NarrowPhase,
    /// Rigid bodies.
    pub bodies: &'a mut RigidBodySet,
    /// Colliders.
    pub colliders: &'a mut ColliderSet,
    /// Impulse joints.
    pub impulse_joints: &'a mut ImpulseJointSet,
    /// Multibody joints.
    pub multibody_joints: &'a mut MultibodyJointSet,
    /// Soft bodies.
    pub soft_bodies: &'a mut SoftBodySet,
    /// Continuous collision detection.
    pub ccd_solver: &'a mut CCDSolver,
}

/// What one coupled frame did.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledFrame {
    /// The fluid's substeps.
    pub fluid: FrameReport,
    /// Rapier steps taken (one per substep in `Lockstep`, one in `PerFrame`).
    pub rapier_steps: u32,
    /// Sleeping bodies the fluid woke ([`CouplingOptions::body_wake`]).
    pub bodies_woken: u32,
    /// Fluid particles removed because a collider coupled in this frame occupies them
    /// ([`CouplingOptions::displace_fluid`]).
    pub displaced_particles: usize,
}

/// The coupling between one [`FluidWorld`] and one Rapier world.
///
/// Serializable (serde), for checkpoints: save it with the Rapier world and the fluid's
/// [`crate::world::FluidSnapshot`]. To resume, rebuild the fluid world and the Rapier world as
/// they were first built, call [`RapierCoupling::sync`] with a new coupling (which re-creates
/// the colliders' boundary objects in the same order), then replace the Rapier world and this
/// coupling with the saved ones and restore the fluid snapshot.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RapierCoupling {
    mode: CouplingMode,
    selection: CouplingSelection,
    options: CouplingOptions,
    #[serde(with = "as_pairs")]
    coupled: BTreeMap<Raw, CoupledCollider>,
    /// Mean force over the last frame (`PerFrame`) or the last substep's (`Lockstep`), per body.
    #[serde(with = "as_pairs")]
    forces: BTreeMap<Raw, BodyForce>,
    /// Impulse and angular impulse summed over the current frame, per body.
    #[serde(with = "as_pairs")]
    impulses: BTreeMap<Raw, [f64; 6]>,
    /// The watched dynamic bodies (the fluid may wake them), per body.
    #[serde(with = "as_pairs", default)]
    watch: BTreeMap<Raw, wake::BodyWatch>,
    /// Samples per shape, so that identical colliders are sampled once (not saved).
    #[serde(skip)]
    sample_cache: sample_cache::SampleCache,
}

/// Maps with tuple keys as sequences of pairs (JSON keys must be strings).
mod as_pairs {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use std::collections::BTreeMap;

    pub fn serialize<S: Serializer, K: Serialize, V: Serialize>(
        m: &BTreeMap<K, V>,
        s: S,
    ) -> Result<S::Ok, S::Error> {
        s.collect_seq(m.iter())
    }

    pub fn deserialize<'de, D, K, V>(d: D) -> Result<BTreeMap<K, V>, D::Error>
    where
        D: Deserializer<'de>,
        K: Deserialize<'de> + Ord,
        V: Deserialize<'de>,
    {
        let v: Vec<(K, V)> = Vec::deserialize(d)?;
        Ok(v.into_iter().collect())
    }
}

impl RapierCoupling {
    /// A coupling in `mode` with every collider selected and default options.
    pub fn new(mode: CouplingMode) -> Self {
        Self {
            mode,
            selection: CouplingSelection::All,
            options: CouplingOptions::default(),
            coupled: BTreeMap::new(),
            forces: BTreeMap::new(),
            impulses: BTreeMap::new(),
            watch: BTreeMap::new(),
            sample_cache: Default::default(),
        }
    }

    /// Couples every (non-sensor) collider, now and added later.
    pub fn couple_all(mut self) -> Self {
        self.selection = CouplingSelection::All;
        self
    }

    /// Couples exactly these colliders (more can be added with [`RapierCoupling::couple`]).
    pub fn couple_only(mut self, handles: impl IntoIterator<Item = ColliderHandle>) -> Self {
        self.selection = CouplingSelection::Colliders(handles.into_iter().collect());
        self
    }

    /// Couples the colliders whose collision groups interact with `groups`.
    pub fn couple_groups(mut self, groups: InteractionGroups) -> Self {
        self.selection = CouplingSelection::Groups(groups);
        self
    }

    /// Sets the options.
    pub fn with_options(mut self, options: CouplingOptions) -> Self {
        self.options = options;
        self
    }

    /// Adds one collider to an explicit selection (turning `All` or `Groups` into an explicit
    /// list is not done: with those, use collision groups).
    pub fn couple(&mut self, handle: ColliderHandle) -> SphResult<()> {
        match &mut self.selection {
            CouplingSelection::Colliders(set) => {
                if !set.contains(&handle) {
                    set.push(handle);
                }
                Ok(())
            }
            _ => Err(SphError::invalid(
                "coupling.selection",
                "couple(handle) needs a selection made with couple_only",
            )),
        }
    }

    /// The mode.
    pub fn mode(&self) -> CouplingMode {
        self.mode
    }

    /// The options.
    pub fn options(&self) -> &CouplingOptions {
        &self.options
    }

    /// The fluid's force and torque on a body: in `PerFrame` the mean over the last frame
    /// (impulse / frame time), in `Lockstep` the last substep's. `None` for a body with no
    /// coupled collider whose force is measured.
    pub fn body_force(&self, body: RigidBodyHandle) -> Option<BodyForce> {
        self.forces.get(&body.into_raw_parts()).copied()
    }

    /// Every body's fluid force (see [`RapierCoupling::body_force`]), in handle order.
    pub fn body_forces(&self) -> impl Iterator<Item = (RigidBodyHandle, BodyForce)> + '_ {
        self.forces
            .iter()
            .map(|(h, f)| (RigidBodyHandle::from_raw_parts(h.0, h.1), *f))
    }

    /// How far the fluid's load on a body that Rapier put to sleep has moved since it fell
    /// asleep (what [`CouplingOptions::body_wake`] compares with its thresholds). `None` for
    /// an awake body, one not watched, or with `body_wake` off.
    pub fn sleeping_load(&self, body: RigidBodyHandle) -> Option<SleepingLoad> {
        self.watch
            .get(&body.into_raw_parts())
            .and_then(|w| w.sleeping_load())
    }

    /// The boundary object a coupled collider became in the fluid world.
    pub fn boundary_of(&self, collider: ColliderHandle) -> Option<BoundaryHandle> {
        self.coupled
            .get(&collider.into_raw_parts())
            .map(|c| c.boundary)
    }

    /// How many shapes the coupling has sampled, and how many colliders got the samples of an
    /// identical shape sampled before (boxes of the same size, colliders sharing a shape):
    /// each distinct shape is sampled once per coupling.
    pub fn sampling_counts(&self) -> SamplingCounts {
        self.sample_cache.counts
    }

    /// The coupled colliders, in handle order.
    pub fn coupled(&self) -> impl Iterator<Item = (ColliderHandle, &CoupledCollider)> + '_ {
        self.coupled
            .iter()
            .map(|(h, c)| (ColliderHandle::from_raw_parts(h.0, h.1), c))
    }

    /// One frame of Rapier and the fluid together, with a [`PhysicsWorld`] (its gravity is the
    /// fluid's too). In `Lockstep` the hooks and events fire once per fluid substep.
    pub fn step(
        &mut self,
        fluid: &mut FluidWorld,
        world: &mut PhysicsWorld,
        frame_dt: f32,
        hooks: &dyn PhysicsHooks,
        events: &dyn EventHandler,
    ) -> SphResult<CoupledFrame> {
        let sets = RapierSets {
            gravity: world.gravity,
            integration_parameters: &mut world.integration_parameters,
            pipeline: &mut world.physics_pipeline,
            islands: &mut world.islands,
            broad_phase: &mut world.broad_phase,
            narrow_phase: &mut world.narrow_phase,
            bodies: &mut world.bodies,
            colliders: &mut world.colliders,
            impulse_joints: &mut world.impulse_joints,
            multibody_joints: &mut world.multibody_joints,
            soft_bodies: &mut world.soft_bodies,
            ccd_solver: &mut world.ccd_solver,
        };
        self.step_sets(fluid, sets, frame_dt, hooks, events)
    }

    /// One frame of Rapier and the fluid together, with Rapier's split sets.
    pub fn step_sets(
        &mut self,
        fluid: &mut FluidWorld,
        mut sets: RapierSets,
        frame_dt: f32,
        hooks: &dyn PhysicsHooks,
        events: &dyn EventHandler,
    ) -> SphResult<CoupledFrame> {
        check_frame_dt(frame_dt)?;
        self.check_options()?;
        fluid.set_gravity(sets.gravity)?;
        let displaced = self.sync(fluid, sets.bodies, sets.colliders)?;
        let user_dt = sets.integration_parameters.dt;
        let result = match self.mode {
            CouplingMode::PerFrame => {
                let report =
                    self.fluid_frame(fluid, sets.bodies, sets.colliders, sets.gravity, frame_dt);
                match report {
                    Ok((fluid_report, bodies_woken)) => {
                        sets.integration_parameters.dt = frame_dt;
                        rapier_step(&mut sets, hooks, events);
                        Ok(CoupledFrame {
                            fluid: fluid_report,
                            rapier_steps: 1,
                            bodies_woken,
                            displaced_particles: 0,
                        })
                    }
                    Err(e) => Err(e),
                }
            }
            CouplingMode::Lockstep => {
                self.lockstep_frame(fluid, &mut sets, frame_dt, hooks, events)
            }
        };
        sets.integration_parameters.dt = user_dt;
        result.map(|mut f| {
            f.displaced_particles = displaced;
            f
        })
    }

    /// Checks the options before anything runs on them.
    fn check_options(&self) -> SphResult<()> {
        if let Some(w) = &self.options.body_wake {
            w.validate()?;
        }
        let f = self.options.friction;
        if !(f.is_finite() && f >= 0.0) {
            return Err(SphError::invalid(
                "coupling.friction",
                format!("must be finite and at least 0, got {f}"),
            ));
        }
        Ok(())
    }

    /// The fluid's part of one frame, for programs that call Rapier's step themselves
    /// (`PerFrame` only): the fluid advances `frame_dt` with the bodies moving at their current
    /// velocities, then the frame's mean fluid force is set as each coupled dynamic body's user
    /// force, for the Rapier step of the same `frame_dt` that the caller makes before or after
    /// this call. `gravity` is the one given to Rapier's step.
    pub fn step_fluid(
        &mut self,
        fluid: &mut FluidWorld,
        bodies: &mut RigidBodySet,
        colliders: &ColliderSet,
        gravity: Vector,
        frame_dt: f32,
    ) -> SphResult<FrameReport> {
        if self.mode != CouplingMode::PerFrame {
            return Err(SphError::invalid(
                "coupling.mode",
                "step_fluid needs CouplingMode::PerFrame (Lockstep must own Rapier's step: use step or step_sets)",
            ));
        }
        check_frame_dt(frame_dt)?;
        self.check_options()?;
        fluid.set_gravity(gravity)?;
        self.sync(fluid, bodies, colliders)?;
        Ok(self
            .fluid_frame(fluid, bodies, colliders, gravity, frame_dt)?
            .0)
    }

    /// One fluid substep of a coupled frame, at most `max_dt`: the coupled bodies placed where
    /// `starts` predicts them `at` seconds into the frame, the fluid near the awake ones woken,
    /// the substep, and its momentum exchange added to the impulses.
    fn coupled_substep(
        &mut self,
        fluid: &mut FluidWorld,
        starts: &[(Raw, FrameStart)],
        at: f32,
        max_dt: f32,
    ) -> SphResult<StepStats> {
        for (h, start) in starts {
            let c = &self.coupled[h];
            fluid.set_boundary_motion(c.boundary, start.at(at))?;
            if start.awake {
                fluid.wake_near_boundary(c.boundary)?;
            }
        }
        let s = fluid.substep(max_dt)?;
        self.accumulate(fluid, s.dt)?;
        if let Some(opts) = &self.options.body_wake {
            for w in self.watch.values_mut() {
                w.observe(s.dt as f64, opts);
            }
        }
        Ok(s)
    }

    /// Refreshes the watched bodies' sleep state, weight and size (start of a substep in
    /// `Lockstep`, of the frame in `PerFrame`).
    fn refresh_watch(&mut self, bodies: &RigidBodySet, colliders: &ColliderSet, gravity: Vector) {
        if self.options.body_wake.is_none() {
            self.watch.clear();
            return;
        }
        let pairs = self.coupled.iter().filter_map(|(h, c)| {
            let b = c.body?;
            c.measured
                .then(|| (b, ColliderHandle::from_raw_parts(h.0, h.1)))
        });
        wake::refresh(&mut self.watch, pairs, bodies, colliders, gravity);
    }

    /// PerFrame: fluid substeps over `frame_dt` with predicted body motion, then the mean force
    /// handed to the bodies.
    fn fluid_frame(
        &mut self,
        fluid: &mut FluidWorld,
        bodies: &mut RigidBodySet,
        colliders: &ColliderSet,
        gravity: Vector,
        frame_dt: f32,
    ) -> SphResult<(FrameReport, u32)> {
        self.refresh_watch(bodies, colliders, gravity);
        let starts = self.frame_starts(fluid, bodies, colliders);
        self.impulses.clear();
        let mut report = FrameReport::empty();
        let cap = fluid.solver_params().max_substeps_per_frame;
        let t = substeps_over(frame_dt, cap, &mut report, |t| {
            self.coupled_substep(fluid, &starts, t as f32, (frame_dt as f64 - t) as f32)
        })?;
        self.forces = self
            .impulses
            .iter()
            .map(|(h, j)| (*h, wrench_over(j, t.max(1e-30))))
            .collect();
        let woken = wake::wake_decided(&mut self.watch, bodies);
        self.apply_forces(bodies);
        Ok((report, woken))
    }

    /// Lockstep: per fluid substep, place the bodies where Rapier has them, step the fluid,
    /// hand the substep's force to the bodies, step Rapier with the substep's dt.
    fn lockstep_frame(
        &mut self,
        fluid: &mut FluidWorld,
        sets: &mut RapierSets,
        frame_dt: f32,
        hooks: &dyn PhysicsHooks,
        events: &dyn EventHandler,
    ) -> SphResult<CoupledFrame> {
        let mut report = FrameReport::empty();
        let mut rapier_steps = 0;
        let mut bodies_woken = 0;
        let cap = fluid.solver_params().max_substeps_per_frame;
        substeps_over(frame_dt, cap, &mut report, |t| {
            self.refresh_watch(sets.bodies, sets.colliders, sets.gravity);
            let starts = self.frame_starts(fluid, sets.bodies, sets.colliders);
            self.impulses.clear();
            let s = self.coupled_substep(fluid, &starts, 0.0, (frame_dt as f64 - t) as f32)?;
            self.forces = self
                .impulses
                .iter()
                .map(|(h, j)| (*h, wrench_over(j, s.dt as f64)))
                .collect();
            bodies_woken += wake::wake_decided(&mut self.watch, sets.bodies);
            self.apply_forces(sets.bodies);
            sets.integration_parameters.dt = s.dt;
            rapier_step(sets, hooks, events);
            rapier_steps += 1;
            Ok(s)
        })?;
        Ok(CoupledFrame {
            fluid: report,
            rapier_steps,
            bodies_woken,
            displaced_particles: 0,
        })
    }
}

/// Runs `substep` (given the time into the frame) until `frame_dt` is covered or `cap`
/// substeps have run (then `report.reached_substep_cap`); counts each substep in `report`.
/// Returns the time covered.
fn substeps_over(
    frame_dt: f32,
    cap: u32,
    report: &mut FrameReport,
    mut substep: impl FnMut(f64) -> SphResult<StepStats>,
) -> SphResult<f64> {
    let mut t = 0.0f64;
    let tiny = frame_dt as f64 * 1e-6;
    while (frame_dt as f64 - t) > tiny {
        if report.substeps >= cap {
            report.reached_substep_cap = true;
            break;
        }
        let s = substep(t)?;
        report.add(&s);
        t += s.dt as f64;
    }
    Ok(t)
}

fn check_frame_dt(frame_dt: f32) -> SphResult<()> {
    if frame_dt.is_finite() && frame_dt > 0.0 {
        Ok(())
    } else {
        Err(SphError::invalid(
            "frame_dt",
            format!("must be positive and finite, got {frame_dt}"),
        ))
    }
}

fn wrench_over(j: &[f64; 6], t: f64) -> BodyForce {
    BodyForce {
        force: Vector::new((j[0] / t) as f32, (j[1] / t) as f32, (j[2] / t) as f32),
        torque: Vector::new((j[3] / t) as f32, (j[4] / t) as f32, (j[5] / t) as f32),
    }
}

fn rapier_step(sets: &mut RapierSets, hooks: &dyn PhysicsHooks, events: &dyn EventHandler) {
    sets.pipeline.step(
        sets.gravity,
        sets.integration_parameters,
        sets.islands,
        sets.broad_phase,
        sets.narrow_phase,
        sets.bodies,
        sets.colliders,
        sets.impulse_joints,
        sets.multibody_joints,
        sets.soft_bodies,
        sets.ccd_solver,
        hooks,
        events,
    );
}

/// A collider's motion at the start of a frame, extrapolated with constant velocities.
#[derive(Debug, Clone, Copy)]
struct FrameStart {
    /// The body is awake in Rapier (it may move): the fluid around it is kept awake.
    awake: bool,
    pose: Pose,
    com: Vector,
    linvel: Vector,
    angvel: Vector,
}

impl FrameStart {
    fn at(&self, t: f32) -> BoundaryMotion {
        BoundaryMotion {
            pose: self.pose,
            linvel: self.linvel,
            angvel: self.angvel,
            center_of_mass: self.com,
        }
        .advanced(t)
    }
}
