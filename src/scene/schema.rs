//! The serde description of a scene file. Every field is documented for users in
//! `scenes/README.md`; the doc comments here say the same in short.
//!
//! Optional fields are `Option`s so that validation can tell "not given" (take the preset's or
//! the library's default) from "given"; every struct denies unknown fields.

use serde::Deserialize;

/// A 3-vector as written in a scene file: `[x, y, z]`.
pub type Vec3 = [f32; 3];

/// Reads a [`Vec3`] as exactly three numbers: serde's own arrays stop after their length, so
/// `[1, 2, 3, 4]` would be taken as `[1, 2, 3]` without a word (found by tests/prop_scene.rs).
mod vec3 {
    use super::Vec3;
    use serde::Deserializer;
    use serde::de::{self, IgnoredAny, SeqAccess, Visitor};
    use std::fmt;

    struct Exact;

    impl<'de> Visitor<'de> for Exact {
        type Value = Vec3;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("an array of three numbers [x, y, z]")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec3, A::Error> {
            let mut v = [0.0f32; 3];
            for (i, x) in v.iter_mut().enumerate() {
                *x = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(i, &self))?;
            }
            let mut n = 3;
            while seq.next_element::<IgnoredAny>()?.is_some() {
                n += 1;
            }
            if n > 3 {
                return Err(de::Error::invalid_length(n, &self));
            }
            Ok(v)
        }
    }

    pub(super) fn exact<'de, D: Deserializer<'de>>(d: D) -> Result<Vec3, D::Error> {
        d.deserialize_seq(Exact)
    }

    pub(super) fn optional<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec3>, D::Error> {
        exact(d).map(Some)
    }
}

/// The whole scene file.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Name, used for the output folder (default: the file name).
    pub name: Option<String>,
    /// Free text.
    pub description: Option<String>,
    /// Named set of solver defaults (default `balanced`).
    pub preset: Option<Preset>,
    /// Simulated seconds (default 2).
    pub duration: Option<f64>,
    /// Gravity, m/s² (default `[0, -9.81, 0]`).
    #[serde(default, deserialize_with = "vec3::optional")]
    pub gravity: Option<Vec3>,
    /// Fluid parameters.
    #[serde(default)]
    pub fluid: FluidSection,
    /// Solver options.
    #[serde(default)]
    pub solver: SolverSection,
    /// Sleeping strategy.
    #[serde(default)]
    pub sleep: SleepSection,
    /// Rapier settings shared by all bodies.
    #[serde(default)]
    pub rapier: RapierSection,
    /// Box tanks and closed boxes (fluid walls and Rapier colliders).
    #[serde(default)]
    pub tank: Vec<TankSpec>,
    /// Fluid blocks.
    #[serde(default)]
    pub block: Vec<BlockSpec>,
    /// Rigid bodies with their colliders.
    #[serde(default)]
    pub body: Vec<BodySpec>,
    /// Emitters (inflow nozzles).
    #[serde(default)]
    pub emitter: Vec<EmitterSpec>,
    /// Drains (regions that remove fluid).
    #[serde(default)]
    pub drain: Vec<DrainSpec>,
    /// Inflows (open boundaries that feed fluid in).
    #[serde(default)]
    pub inflow: Vec<InflowSpec>,
    /// Outflows (open boundaries that let fluid out).
    #[serde(default)]
    pub outflow: Vec<OutflowSpec>,
    /// Probes written to `probes.csv`.
    #[serde(default)]
    pub probe: Vec<ProbeSpec>,
    /// Output settings.
    #[serde(default)]
    pub output: OutputSection,
}

/// Named sets of solver defaults; explicit fields override them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// Adaptive sleeping, CFL 0.5, speed of sound 7 × free-fall speed.
    Fast,
    /// Adaptive sleeping, CFL 0.4, speed of sound 10 × free-fall speed.
    Balanced,
    /// No sleeping, CFL 0.3, speed of sound 15 × free-fall speed.
    Accurate,
}

impl Preset {
    /// The name as written in a scene file.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Fast => "fast",
            Preset::Balanced => "balanced",
            Preset::Accurate => "accurate",
        }
    }
}

/// `[fluid]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSection {
    /// Particle spacing, m (exactly one of `spacing` and `particles`).
    pub spacing: Option<f32>,
    /// Approximate number of particles in all blocks: sets the spacing.
    pub particles: Option<u64>,
    /// Rest density, kg/m³ (1000).
    pub rest_density: Option<f32>,
    /// Tait exponent (7).
    pub gamma: Option<f32>,
    /// Fixed speed of sound, m/s (at most one of the three stiffness fields).
    pub speed_of_sound: Option<f32>,
    /// Speed of sound as a multiple of the free-fall speed over the scene's height.
    pub speed_of_sound_factor: Option<f32>,
    /// Tait stiffness `B`, Pa (gives `c_s = sqrt(B gamma / rho0)`).
    pub stiffness: Option<f32>,
    /// Artificial viscosity coefficient alpha (0.02); exclusive with `kinematic_viscosity`.
    pub viscosity_alpha: Option<f32>,
    /// Kinematic viscosity, m²/s.
    pub kinematic_viscosity: Option<f32>,
    /// Handling of negative pressure (`clamp`).
    pub negative_pressure: Option<NegativePressureKind>,
    /// Coefficient `k` of the repulsive force (with `negative_pressure = "repulsive"`).
    pub repulsion_k: Option<f32>,
    /// Reference distance of the repulsive force.
    pub repulsion_reference: Option<RepulsionReferenceKind>,
}

/// Values of `fluid.negative_pressure`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NegativePressureKind {
    /// Clamp at zero.
    Clamp,
    /// Keep negative pressures.
    None,
    /// The paper's repulsive force (eq 7).
    Repulsive,
}

/// Values of `fluid.repulsion_reference`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RepulsionReferenceKind {
    /// Mean distance to the fluid neighbours (the paper).
    MeanNeighborDistance,
    /// The rest spacing (Monaghan 2000).
    RestSpacing,
}

/// `[solver]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSection {
    /// CFL factor.
    pub cfl_factor: Option<f32>,
    /// Force condition factor.
    pub force_factor: Option<f32>,
    /// Viscous condition factor.
    pub viscous_factor: Option<f32>,
    /// Largest time step, s.
    pub max_dt: Option<f32>,
    /// Fixed time step, s.
    pub fixed_dt: Option<f32>,
    /// Lower corner of the domain, m.
    #[serde(default, deserialize_with = "vec3::optional")]
    pub domain_min: Option<Vec3>,
    /// Upper corner of the domain, m.
    #[serde(default, deserialize_with = "vec3::optional")]
    pub domain_max: Option<Vec3>,
    /// Most substeps per frame.
    pub max_substeps_per_frame: Option<u32>,
    /// Verlet skin, fraction of the support radius.
    pub neighbor_skin: Option<f32>,
    /// `auto` or `scalar`.
    pub simd: Option<SimdKind>,
    /// World position of the scene's coordinates, m (`f64`): every position in the file is
    /// relative to it.
    pub origin: Option<[f64; 3]>,
}

/// Values of `solver.simd`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SimdKind {
    /// AVX2 + FMA where available.
    Auto,
    /// Portable scalar loops.
    Scalar,
}

/// `[sleep]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SleepSection {
    /// `off`, `paper` or `adaptive` (default from the preset).
    pub mode: Option<SleepKind>,
    /// Adaptive: wake speed, sqrt(g spacing).
    pub wake_speed: Option<f32>,
    /// Adaptive: sleep speed, sqrt(g spacing).
    pub sleep_speed: Option<f32>,
    /// Adaptive: pressure change that wakes, rho0 g spacing.
    pub pressure_change: Option<f32>,
    /// Adaptive: surface-distance change that wakes, spacings.
    pub surface_change: Option<f32>,
    /// Adaptive: seconds slow before sleeping.
    pub time_until_sleep: Option<f32>,
    /// Adaptive: speed above which a particle wakes its neighbours.
    pub flood_speed: Option<f32>,
    /// Paper: energy threshold E, m g spacing.
    pub energy: Option<f32>,
    /// Paper: pressure threshold P, rho0 g spacing.
    pub pressure: Option<f32>,
    /// Paper: surface distance D, spacings.
    pub surface_distance: Option<f32>,
    /// Paper: flood-fill energy, m g spacing.
    pub flood_energy: Option<f32>,
}

/// Values of `sleep.mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SleepKind {
    /// Every particle awake.
    Off,
    /// The paper's criteria.
    Paper,
    /// The adaptive criteria.
    Adaptive,
}

/// `[rapier]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RapierSection {
    /// How fluid substeps and Rapier steps interleave (`per_frame`).
    pub coupling: Option<CouplingKind>,
    /// Fluid friction of coupled bodies, a multiple of the fluid viscosity (1).
    pub fluid_friction: Option<f32>,
    /// Rapier solver iterations (Rapier's default).
    pub solver_iterations: Option<u32>,
}

/// Values of `rapier.coupling`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CouplingKind {
    /// Rapier steps once per output frame with the frame's summed fluid impulse.
    PerFrame,
    /// Rapier steps with every fluid substep.
    Lockstep,
}

/// `[[tank]]`: a box tank whose wetted inner faces are `min..max`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankSpec {
    /// Inner lower corner, m.
    #[serde(deserialize_with = "vec3::exact")]
    pub min: Vec3,
    /// Inner upper corner, m.
    #[serde(deserialize_with = "vec3::exact")]
    pub max: Vec3,
    /// With a lid (default false: open top).
    pub closed: Option<bool>,
    /// Fluid friction of the walls (0: free slip).
    pub fluid_friction: Option<f32>,
    /// Rapier friction of the walls against bodies (0.5).
    pub friction: Option<f32>,
    /// How the fluid feels the walls: `sampled` (Akinci boundary samples, the default) or
    /// `wall_weight` (Harada's wall-weight planes, open-top and free-slip only).
    pub walls: Option<WallsKind>,
}

/// Values of `tank.walls`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallsKind {
    /// Boundary samples (Akinci et al. 2012) with the tank's solid behind them.
    Sampled,
    /// Wall-weight planes (Harada et al. 2007): no samples.
    WallWeight,
}

/// `[[block]]`: fluid on a lattice filling `min..max`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockSpec {
    /// Lower corner, m.
    #[serde(deserialize_with = "vec3::exact")]
    pub min: Vec3,
    /// Upper corner, m.
    #[serde(deserialize_with = "vec3::exact")]
    pub max: Vec3,
    /// Initial velocity, m/s.
    #[serde(default, deserialize_with = "vec3::optional")]
    pub velocity: Option<Vec3>,
}

/// Values of `body.type`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyKind {
    /// Moved by forces.
    Dynamic,
    /// Never moves.
    Fixed,
    /// Moved by its `motion`.
    Kinematic,
}

/// `[[body]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Name (default `body<i>`), used in CSV columns and probes.
    pub name: Option<String>,
    /// `dynamic` (default), `fixed` or `kinematic`.
    #[serde(rename = "type")]
    pub kind: Option<BodyKind>,
    /// Position of the body's origin, m.
    #[serde(default, deserialize_with = "vec3::optional")]
    pub position: Option<Vec3>,
    /// Rotation as a scaled axis (axis × angle in radians).
    #[serde(default, deserialize_with = "vec3::optional")]
    pub rotation: Option<Vec3>,
    /// Initial linear velocity, m/s.
    #[serde(default, deserialize_with = "vec3::optional")]
    pub linear_velocity: Option<Vec3>,
    /// Initial angular velocity, rad/s.
    #[serde(default, deserialize_with = "vec3::optional")]
    pub angular_velocity: Option<Vec3>,
    /// Rapier linear damping.
    pub linear_damping: Option<f32>,
    /// Rapier angular damping.
    pub angular_damping: Option<f32>,
    /// Rapier gravity scale.
    pub gravity_scale: Option<f32>,
    /// Whether Rapier may put the body to sleep (true).
    pub can_sleep: Option<bool>,
    /// Rapier continuous collision detection (false).
    pub ccd: Option<bool>,
    /// Whether the fluid and the body feel each other (true).
    pub coupled: Option<bool>,
    /// Prescribed motion of a kinematic body.
    pub motion: Option<MotionSpec>,
    /// The colliders attached to the body (at least one).
    #[serde(default)]
    pub collider: Vec<ColliderSpec>,
}

/// `[body.motion]`: a kinematic body's motion.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// Constant linear velocity, m/s.
    #[serde(default, deserialize_with = "vec3::optional")]
    pub linear_velocity: Option<Vec3>,
    /// Constant angular velocity, rad/s (about the body's origin).
    #[serde(default, deserialize_with = "vec3::optional")]
    pub angular_velocity: Option<Vec3>,
    /// Oscillation amplitude, m: `position + amplitude sin(2 pi frequency t)`.
    #[serde(default, deserialize_with = "vec3::optional")]
    pub amplitude: Option<Vec3>,
    /// Oscillation frequency, Hz.
    pub frequency: Option<f32>,
}

/// Values of `collider.shape`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// `half_extents`.
    Cuboid,
    /// `radius`.
    Ball,
    /// `half_height` (along y), `radius`.
    Capsule,
    /// `half_height` (along y), `radius`.
    Cylinder,
    /// `half_height` (along y), `radius`.
    Cone,
}

impl ShapeKind {
    /// The name as written in a scene file.
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Cuboid => "cuboid",
            ShapeKind::Ball => "ball",
            ShapeKind::Capsule => "capsule",
            ShapeKind::Cylinder => "cylinder",
            ShapeKind::Cone => "cone",
        }
    }
}

/// `[[body.collider]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColliderSpec {
    /// Shape kind.
    pub shape: ShapeKind,
    /// Cuboid half extents, m.
    #[serde(default, deserialize_with = "vec3::optional")]
    pub half_extents: Option<Vec3>,
    /// Radius, m.
    pub radius: Option<f32>,
    /// Half height along the local y axis, m.
    pub half_height: Option<f32>,
    /// Position relative to the body, m.
    #[serde(default, deserialize_with = "vec3::optional")]
    pub position: Option<Vec3>,
    /// Rotation relative to the body (scaled axis, radians).
    #[serde(default, deserialize_with = "vec3::optional")]
    pub rotation: Option<Vec3>,
    /// Density, kg/m³ (1000).
    pub density: Option<f32>,
    /// Rapier friction (0.5).
    pub friction: Option<f32>,
    /// Rapier restitution (0).
    pub restitution: Option<f32>,
}

/// `[[emitter]]`: a round nozzle that adds fluid.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmitterSpec {
    /// Centre of the nozzle, m.
    #[serde(deserialize_with = "vec3::exact")]
    pub position: Vec3,
    /// Velocity of the emitted fluid, m/s (its direction is the nozzle's axis).
    #[serde(deserialize_with = "vec3::exact")]
    pub velocity: Vec3,
    /// Nozzle radius, m.
    pub radius: f32,
    /// Start time, s (0).
    pub start: Option<f64>,
    /// Stop time, s (the end of the run).
    pub stop: Option<f64>,
}

/// `[[drain]]`: fluid inside `min..max` is removed after every frame.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrainSpec {
    /// Lower corner, m.
    #[serde(deserialize_with = "vec3::exact")]
    pub min: Vec3,
    /// Upper corner, m.
    #[serde(deserialize_with = "vec3::exact")]
    pub max: Vec3,
}

/// `[[inflow]]`: a rectangular opening through which fluid enters at a prescribed velocity
/// ([`crate::OpenBoundary`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InflowSpec {
    /// Centre of the opening, m.
    #[serde(deserialize_with = "vec3::exact")]
    pub position: Vec3,
    /// Velocity of the fluid through it, m/s (its direction is the opening's normal).
    #[serde(deserialize_with = "vec3::exact")]
    pub velocity: Vec3,
    /// Half the opening's width, m.
    pub half_width: f32,
    /// Half the opening's height, m.
    pub half_height: f32,
    /// Direction of the opening's height (+y; +x for a flow along y).
    #[serde(default, deserialize_with = "vec3::optional")]
    pub up: Option<Vec3>,
    /// Depth of the buffer behind the opening, m (twice the kernel support).
    pub depth: Option<f32>,
}

/// `[[outflow]]`: a rectangular opening through which fluid leaves ([`crate::OpenBoundary`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutflowSpec {
    /// Centre of the opening, m.
    #[serde(deserialize_with = "vec3::exact")]
    pub position: Vec3,
    /// Direction of the flow out through it.
    #[serde(deserialize_with = "vec3::exact")]
    pub direction: Vec3,
    /// Half the opening's width, m.
    pub half_width: f32,
    /// Half the opening's height, m.
    pub half_height: f32,
    /// Direction of the opening's height (+y; +x for a flow along y).
    #[serde(default, deserialize_with = "vec3::optional")]
    pub up: Option<Vec3>,
    /// Depth of the buffer beyond the opening, m (twice the kernel support).
    pub depth: Option<f32>,
}

/// An opening's builder with the file's optional `up` and `depth`.
fn open_boundary(
    mut b: crate::OpenBoundaryBuilder,
    up: Option<Vec3>,
    depth: Option<f32>,
) -> crate::OpenBoundary {
    if let Some(up) = up {
        b = b.up(super::v3(up));
    }
    if let Some(d) = depth {
        b = b.depth(d);
    }
    b.build()
}

impl InflowSpec {
    /// The library's open boundary.
    pub fn open_boundary(&self) -> crate::OpenBoundary {
        let b =
            crate::OpenBoundaryBuilder::inflow(super::v3(self.position), super::v3(self.velocity))
                .half_extents(self.half_width, self.half_height);
        open_boundary(b, self.up, self.depth)
    }
}

impl OutflowSpec {
    /// The library's open boundary.
    pub fn open_boundary(&self) -> crate::OpenBoundary {
        let b = crate::OpenBoundaryBuilder::outflow(
            super::v3(self.position),
            super::v3(self.direction),
        )
        .half_extents(self.half_width, self.half_height);
        open_boundary(b, self.up, self.depth)
    }
}

/// Values of `probe.kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProbeKind {
    /// Water height at a column `(x, z)`.
    Height,
    /// Pressure at a point.
    Pressure,
    /// A body's position and velocity.
    Body,
}

/// `[[probe]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSpec {
    /// Column name prefix in `probes.csv` (default from kind and index).
    pub name: Option<String>,
    /// `height`, `pressure` or `body`.
    pub kind: ProbeKind,
    /// Height probe: x of the column, m.
    pub x: Option<f32>,
    /// Height probe: z of the column, m.
    pub z: Option<f32>,
    /// Pressure probe: the point, m.
    #[serde(default, deserialize_with = "vec3::optional")]
    pub point: Option<Vec3>,
    /// Body probe: the body's name.
    pub body: Option<String>,
}

/// Values of `output.format`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FormatKind {
    /// Legacy VTK (ParaView).
    Vtk,
    /// Binary PLY (splashsurf).
    Ply,
    /// No particle files.
    None,
}

/// Values of `output.preview_view`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViewKind {
    /// From +z: x right, y up.
    Front,
    /// From −z.
    Back,
    /// From +x.
    Side,
    /// From above.
    Top,
    /// From (1, 0.8, 1.4), looking at the scene's centre.
    Oblique,
}

/// Values of `output.preview_color`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColorKind {
    /// Sleep state (awake blue, intermediate red, asleep black).
    State,
    /// Speed (viridis-like).
    Speed,
}

/// `[output]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Output frames per simulated second (30).
    pub fps: Option<f32>,
    /// Probe samples per simulated second (none: the probes are read once per frame only).
    pub probe_rate: Option<f32>,
    /// Particle file format (`vtk`).
    pub format: Option<FormatKind>,
    /// Write PNG previews (false; `--preview` turns it on).
    pub preview: Option<bool>,
    /// A preview every this many frames (1).
    pub preview_every: Option<u32>,
    /// Preview width, pixels (800).
    pub preview_width: Option<u32>,
    /// Preview height, pixels (600).
    pub preview_height: Option<u32>,
    /// Camera of the preview (`front`).
    pub preview_view: Option<ViewKind>,
    /// Colouring of the preview (`state`).
    pub preview_color: Option<ColorKind>,
}
