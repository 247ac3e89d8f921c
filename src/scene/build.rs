//! Building a [`Scene`] into a [`FluidWorld`] and a Rapier [`PhysicsWorld`].

use super::schema::{BodyKind, CouplingKind, MotionSpec, ShapeKind, WallsKind};
use super::{Scene, SceneError, v3};
use crate::coupling::{
    CoupledFrame, CouplingMode, CouplingOptions, RapierCoupling, box_tank_colliders,
};
use crate::math::{Pose, Vector};
use crate::params::Domain;
use crate::world::{BoundaryOptions, FluidWorld};
use rapier3d::prelude::{
    ColliderBuilder, ColliderHandle, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
};

/// A collider of a scene body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneCollider {
    /// Its Rapier handle.
    pub handle: ColliderHandle,
    /// Shape kind.
    pub shape: ShapeKind,
    /// Half extents of the shape's local bounding box, m (the cuboid itself for a cuboid).
    pub half_extents: Vector,
}

/// A body of the scene, as inserted into the Rapier world.
#[derive(Debug, Clone)]
pub struct SceneBody {
    /// Name (from the file, or `body<i>`).
    pub name: String,
    /// Its Rapier handle.
    pub handle: RigidBodyHandle,
    /// Body type.
    pub kind: BodyKind,
    /// Whether the fluid and the body feel each other.
    pub coupled: bool,
    /// Its colliders.
    pub colliders: Vec<SceneCollider>,
    /// Prescribed motion (kinematic bodies).
    pub motion: Option<MotionSpec>,
    /// Pose at t = 0.
    pub initial_pose: Pose,
}

/// A scene built into worlds.
pub struct BuiltScene {
    /// The coupling between the two worlds: the coupled bodies' colliders (not the tank walls,
    /// which the fluid feels through the tank's own samples).
    pub coupling: RapierCoupling,
    /// The fluid, with the tanks and blocks (coupled bodies join at the first step).
    pub fluid: FluidWorld,
    /// The Rapier world: the bodies, and the tank walls as fixed cuboids.
    pub physics: PhysicsWorld,
    /// The bodies, in file order.
    pub bodies: Vec<SceneBody>,
    /// The fixed body holding the tank walls (none without tanks).
    pub tank_body: Option<RigidBodyHandle>,
}

impl BuiltScene {
    /// Advances Rapier and the fluid by `frame_dt` through the coupling, and nothing else: the
    /// scene's emitters, drains, kinematic motions and probes are the [`super::SceneRunner`]'s,
    /// which calls this for each stretch of a frame.
    pub fn step(&mut self, frame_dt: f32) -> crate::SphResult<CoupledFrame> {
        self.coupling
            .step(&mut self.fluid, &mut self.physics, frame_dt, &(), &())
    }
}

impl Scene {
    /// Builds the fluid world (tanks, blocks), the Rapier world (bodies, and the tanks' walls as
    /// fixed cuboid colliders so that bodies land on the floor) and the [`RapierCoupling`] of
    /// the coupled bodies' colliders (sampled into the fluid at the first step).
    ///
    /// A block, tank or coupled collider that would need more than 2³² particles or boundary
    /// samples at the spacing is refused, naming it, before anything is allocated.
    pub fn build(&self) -> Result<BuiltScene, SceneError> {
        super::check_sizes(&self.file, self.fluid.spacing)
            .map_err(|fe| self.error(&fe.path, fe.message))?;
        let lib = |path: &str, e: crate::SphError| self.error(path, e.to_string());
        let mut fluid = FluidWorld::builder()
            .fluid(self.fluid)
            .solver(self.solver)
            .sleep(self.sleep)
            .gravity(self.gravity)
            .build()
            .map_err(|e| lib("fluid", e))?;
        let s = self.fluid.spacing;

        let mut physics = PhysicsWorld::new();
        physics.gravity = self.gravity;
        physics.integration_parameters.dt = self.frame_dt();
        if let Some(n) = self.file.rapier.solver_iterations {
            physics.integration_parameters.num_solver_iterations = n as usize;
        }

        let mut tank_body = None;
        let origin = fluid.origin().as_vec3();
        for (i, t) in self.file.tank.iter().enumerate() {
            let opts = BoundaryOptions {
                friction: t.fluid_friction.unwrap_or(0.0),
                ..BoundaryOptions::default()
            };
            let (lo, hi) = (v3(t.min), v3(t.max));
            let closed = t.closed.unwrap_or(false);
            if t.walls == Some(WallsKind::WallWeight) {
                fluid.add_wall_box_tank(lo, hi)
            } else if closed {
                fluid.add_closed_box(lo, hi, opts).map(|_| ())
            } else {
                fluid.add_box_tank(lo, hi, opts).map(|_| ())
            }
            .map_err(|e| lib(&format!("tank[{i}]"), e))?;
            // the tank's colliders in scene (local) coordinates on a fixed body at the origin
            let body = *tank_body.get_or_insert_with(|| {
                physics.insert_body(RigidBodyBuilder::fixed().translation(origin))
            });
            let w = (4.0 * s).max(0.05);
            for c in box_tank_colliders(lo, hi, w, closed) {
                physics.insert_collider(c.friction(t.friction.unwrap_or(0.5)), Some(body));
            }
        }

        let jitter = self.block_jitter;
        if !(jitter.is_finite() && jitter >= 0.0) {
            return Err(self.error(
                "block",
                format!("block_jitter must be non-negative and finite, got {jitter}"),
            ));
        }
        let mut random = SplitMix64::new(JITTER_SEED);
        for (i, b) in self.file.block.iter().enumerate() {
            let (lo, hi) = (v3(b.min), v3(b.max));
            let velocity = b.velocity.map(v3).unwrap_or(Vector::ZERO);
            if jitter == 0.0 {
                fluid.add_block_with_velocity(lo, hi, velocity)
            } else {
                let points = jittered_lattice(lo, hi, s, jitter * s, &mut random);
                fluid.add_particles(&points, |_| velocity)
            }
            .map_err(|e| lib(&format!("block[{i}]"), e))?;
        }
        for (i, o) in self.file.inflow.iter().enumerate() {
            fluid
                .add_open_boundary(o.open_boundary())
                .map_err(|e| lib(&format!("inflow[{i}]"), e))?;
        }
        for (i, o) in self.file.outflow.iter().enumerate() {
            fluid
                .add_open_boundary(o.open_boundary())
                .map_err(|e| lib(&format!("outflow[{i}]"), e))?;
        }

        let mut bodies = Vec::with_capacity(self.file.body.len());
        for (i, b) in self.file.body.iter().enumerate() {
            let kind = b.kind.unwrap_or(BodyKind::Dynamic);
            // Rapier's world frame: the scene's position from the origin (`solver.origin`)
            let pose = Pose::new(
                fluid
                    .to_world(b.position.map(v3).unwrap_or(Vector::ZERO))
                    .as_vec3(),
                b.rotation.map(v3).unwrap_or(Vector::ZERO),
            );
            let motion = b.motion.clone();
            let builder = match kind {
                BodyKind::Dynamic => RigidBodyBuilder::dynamic(),
                BodyKind::Fixed => RigidBodyBuilder::fixed(),
                BodyKind::Kinematic => {
                    let oscillates = motion.as_ref().is_some_and(|m| m.amplitude.is_some());
                    if oscillates {
                        RigidBodyBuilder::kinematic_position_based()
                    } else {
                        RigidBodyBuilder::kinematic_velocity_based()
                    }
                }
            };
            let mut linvel = b.linear_velocity.map(v3).unwrap_or(Vector::ZERO);
            let mut angvel = b.angular_velocity.map(v3).unwrap_or(Vector::ZERO);
            if let Some(m) = &motion {
                if let Some(v) = m.linear_velocity {
                    linvel = v3(v);
                }
                if let Some(w) = m.angular_velocity {
                    angvel = v3(w);
                }
            }
            let builder = builder
                .pose(pose)
                .linvel(linvel)
                .angvel(angvel)
                .linear_damping(b.linear_damping.unwrap_or(0.0))
                .angular_damping(b.angular_damping.unwrap_or(0.0))
                .gravity_scale(b.gravity_scale.unwrap_or(1.0))
                .can_sleep(b.can_sleep.unwrap_or(true))
                .ccd_enabled(b.ccd.unwrap_or(false));
            let handle = physics.insert_body(builder);
            let mut colliders = Vec::with_capacity(b.collider.len());
            for c in &b.collider {
                let r = c.radius.unwrap_or(0.0);
                let hh = c.half_height.unwrap_or(0.0);
                let (builder, half) = match c.shape {
                    ShapeKind::Cuboid => {
                        let h = v3(c.half_extents.unwrap_or([0.0; 3]));
                        (ColliderBuilder::cuboid(h.x, h.y, h.z), h)
                    }
                    ShapeKind::Ball => (ColliderBuilder::ball(r), Vector::splat(r)),
                    ShapeKind::Capsule => {
                        (ColliderBuilder::capsule_y(hh, r), Vector::new(r, hh + r, r))
                    }
                    ShapeKind::Cylinder => {
                        (ColliderBuilder::cylinder(hh, r), Vector::new(r, hh, r))
                    }
                    ShapeKind::Cone => (ColliderBuilder::cone(hh, r), Vector::new(r, hh, r)),
                };
                let local = Pose::new(
                    c.position.map(v3).unwrap_or(Vector::ZERO),
                    c.rotation.map(v3).unwrap_or(Vector::ZERO),
                );
                let builder = builder
                    .position(local)
                    .density(c.density.unwrap_or(1000.0))
                    .friction(c.friction.unwrap_or(0.5))
                    .restitution(c.restitution.unwrap_or(0.0));
                let ch = physics.insert_collider(builder, Some(handle));
                colliders.push(SceneCollider {
                    handle: ch,
                    shape: c.shape,
                    half_extents: half,
                });
            }
            let coupled = b.coupled.unwrap_or(true);
            bodies.push(SceneBody {
                name: b.name.clone().unwrap_or_else(|| format!("body{i}")),
                handle,
                kind,
                coupled,
                colliders,
                motion,
                initial_pose: pose,
            });
        }
        let mode = match self.file.rapier.coupling {
            Some(CouplingKind::Lockstep) => CouplingMode::Lockstep,
            _ => CouplingMode::PerFrame,
        };
        let coupled: Vec<ColliderHandle> = bodies
            .iter()
            .filter(|b| b.coupled)
            .flat_map(|b| b.colliders.iter().map(|c| c.handle))
            .collect();
        let coupling =
            RapierCoupling::new(mode)
                .couple_only(coupled)
                .with_options(CouplingOptions {
                    friction: self.file.rapier.fluid_friction.unwrap_or(1.0),
                    ..CouplingOptions::default()
                });
        if self.solver.domain.is_none() {
            let domain = self.derived_domain(&physics);
            fluid
                .set_domain(Some(domain))
                .map_err(|e| lib("solver", e))?;
        }
        Ok(BuiltScene {
            coupling,
            fluid,
            physics,
            bodies,
            tank_body,
        })
    }
}

impl Scene {
    /// The domain of a scene that sets none (`solver.domain_min` / `domain_max`): the box of
    /// its tanks, blocks, colliders (as placed at t = 0) and emitters, grown on every side by
    /// half its largest extent and at least [`DOMAIN_MARGIN_SPACINGS`] spacings, and against
    /// gravity by [`DOMAIN_UP_EXTENTS`] extents more, so that a splash may fly well above and
    /// beside the tank but a particle that falls out of it is removed (and counted) rather
    /// than falling forever.
    pub fn derived_domain(&self, physics: &PhysicsWorld) -> Domain {
        let mut lo = Vector::splat(f32::INFINITY);
        let mut hi = Vector::splat(f32::NEG_INFINITY);
        let mut add = |a: Vector, b: Vector| {
            lo = lo.min(a.min(b));
            hi = hi.max(a.max(b));
        };
        for t in &self.file.tank {
            add(v3(t.min), v3(t.max));
        }
        for b in &self.file.block {
            add(v3(b.min), v3(b.max));
        }
        for e in &self.file.emitter {
            let p = v3(e.position);
            add(p - Vector::splat(e.radius), p + Vector::splat(e.radius));
        }
        let openings = self.file.inflow.iter().map(|o| o.open_boundary());
        for b in openings.chain(self.file.outflow.iter().map(|o| o.open_boundary())) {
            let r = b.half_width.max(b.half_height) + b.depth.unwrap_or(0.0);
            add(b.center - Vector::splat(r), b.center + Vector::splat(r));
        }
        for (_, c) in physics.colliders.iter() {
            let aabb = c.compute_aabb();
            if aabb.mins.is_finite() && aabb.maxs.is_finite() {
                add(aabb.mins, aabb.maxs);
            }
        }
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (Vector::ZERO, Vector::ZERO);
        }
        let extent = (hi - lo).max_element();
        let margin = (0.5 * extent).max(DOMAIN_MARGIN_SPACINGS * self.fluid.spacing);
        let (mut lo, mut hi) = (lo - Vector::splat(margin), hi + Vector::splat(margin));
        // a splash thrown up comes back down: against gravity the box reaches further (in the
        // default dam break the run-up at the far wall jets a metre above its 0.8-m tank)
        let up = DOMAIN_UP_EXTENTS * extent;
        for k in 0..3 {
            if self.gravity[k] < 0.0 {
                hi[k] += up;
            } else if self.gravity[k] > 0.0 {
                lo[k] -= up;
            }
        }
        Domain::new(lo, hi)
    }
}

/// How much further a derived domain reaches against gravity, in the scene's largest extents.
pub const DOMAIN_UP_EXTENTS: f32 = 2.0;

/// Least margin of a derived domain ([`Scene::derived_domain`]), in spacings.
pub const DOMAIN_MARGIN_SPACINGS: f32 = 20.0;

/// Seed of the blocks' jitter ([`Scene::block_jitter`]).
const JITTER_SEED: u64 = 0x5eed;

/// SplitMix64 (Steele, Lea & Flood 2014): a tiny deterministic generator, so that a jittered
/// scene is the same on every build and machine.
struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// Uniform in `[-1, 1)`, from the top 24 bits.
    fn symmetric(&mut self) -> f32 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    }
}

/// The lattice of [`FluidWorld::add_block`] filling `lo..hi` (x fastest, then y, then z), each
/// point moved by up to `amplitude` along each axis.
fn jittered_lattice(
    lo: Vector,
    hi: Vector,
    spacing: f32,
    amplitude: f32,
    random: &mut SplitMix64,
) -> Vec<Vector> {
    let ext = hi - lo;
    let n = |e: f32| (e / spacing + 1e-4).floor() as usize;
    let (nx, ny, nz) = (n(ext.x), n(ext.y), n(ext.z));
    let mut points = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = lo + Vector::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5) * spacing;
                let d = Vector::new(random.symmetric(), random.symmetric(), random.symmetric());
                points.push(p + d * amplitude);
            }
        }
    }
    points
}
