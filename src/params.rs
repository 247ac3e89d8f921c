//! Fluid and solver parameters, validated when a world is built.

use crate::error::{SphError, SphResult};
use crate::math::{DVec3, Vector};
use serde::{Deserialize, Serialize};

/// How the stiffness of the Tait equation is chosen.
///
/// The stiffness is `B = rho0 c_s^2 / gamma` (README, "The physics, briefly"), so it is set through a speed of sound
/// `c_s`. About ten times the highest speed in the flow keeps the density error near 1 %.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum SpeedOfSound {
    /// `c_s = factor * sqrt(2 |g| H)`, where `H` is the height from the lowest point of the
    /// fluid and boundaries to the highest fluid particle, measured along gravity when the first
    /// step runs (the free-fall speed over the scene's height). Frozen after that;
    /// [`crate::FluidWorld::speed_of_sound`] reports the value.
    Auto {
        /// Multiple of the free-fall speed; 10 by default.
        factor: f32,
    },
    /// A fixed speed of sound in m/s.
    Fixed(f32),
}

impl Default for SpeedOfSound {
    fn default() -> Self {
        SpeedOfSound::Auto { factor: 10.0 }
    }
}

/// Viscosity between fluid particles.
///
/// Both forms use the standard SPH Laplacian of Monaghan (2005) / Morris et al. (1997) in the
/// `2 (d + 2)` form, which is stable where the kernel's own Laplacian changes sign:
///
/// ```text
/// a_i += 2 (d + 2) nu  sum_j m (1/rho_i + 1/rho_j)/2 (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2)  grad W_ij
/// ```
///
/// with `d = 3`. The neighbour volume is the mean `m (1/rho_i + 1/rho_j) / 2` rather than
/// `m / rho_j`, so the pair forces are exactly opposite and viscosity conserves linear momentum
/// also where densities differ (near a free surface).
///
/// [`Viscosity::Kinematic`] uses instead the form of Morris, Fox & Zhu (1997), along `v_ij`:
///
/// ```text
/// a_i += nu sum_j m (1/rho_i + 1/rho_j) |x_ij|^2 / (|x_ij|^2 + 0.01 h^2) (1/r dW/dr) v_ij
/// ```
///
/// and the same form for boundary friction. On the cubic lattice of the spacing (h = spacing,
/// 26 neighbours) the `2 (d + 2)` form reproduces `nu lap v` of a shear flow only to a factor
/// 0.71 along the lattice axes and 1.47 at 45° (its discrete sum weights `x^2 y^2`); Morris's
/// form gives 1.013 in every direction, and passes the Couette test of docs/validation.md.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Viscosity {
    /// Monaghan's artificial viscosity written as a kinematic viscosity
    /// `nu = alpha h c_s / (2 (d + 2))`; it scales with the resolution.
    Artificial {
        /// Dimensionless coefficient (0.02 by default).
        alpha: f32,
    },
    /// A kinematic viscosity in m²/s, independent of resolution.
    Kinematic {
        /// Kinematic viscosity `nu` in m²/s.
        nu: f32,
    },
}

impl Default for Viscosity {
    fn default() -> Self {
        Viscosity::Artificial { alpha: 0.02 }
    }
}

/// Which distance the repulsive force of eq 7 normalises the kernel by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RepulsionReference {
    /// The paper's choice: the mean distance from a particle to its fluid neighbours (about
    /// 1.4 spacings inside the fluid), averaged over the pair, capped at 1.5 spacings (in spray
    /// the mean distance nears the support radius, where `W(dr) -> 0` and the force overflows).
    /// Measured weaker than [`RepulsionReference::RestSpacing`]: where particles clump the
    /// mean distance shrinks and the repulsion with it (docs/tensile.md).
    MeanNeighborDistance,
    /// Monaghan's (2000) choice: the rest spacing (the factor is 1 at one spacing, 256 at
    /// contact). The reference of [`NegativePressure::REPULSIVE`].
    RestSpacing,
}

/// What to do where the Tait pressure is negative (tensile instability, paper §4.2).
///
/// Measured in docs/tensile.md (`cargo run --release --example tensile_study`): `None` clumps
/// (pairs closer than half a spacing) and breaks a free blob into tight clumps; `Clamp` clumps a
/// little in a dam break but keeps a free blob together; [`NegativePressure::REPULSIVE`] leaves no
/// pair closer than half a spacing, with the same Martin & Moyce front as `Clamp`, but it is pure
/// repulsion and a free blob evaporates from its surface. `Clamp` stays the default for that
/// reason.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum NegativePressure {
    /// Keep negative pressures: the pressure force becomes attractive.
    None,
    /// Clamp pressure at zero (the default).
    #[default]
    Clamp,
    /// The paper's eq 7, made repulsive and pair-symmetric. In each pair term of the pressure
    /// force a non-negative pressure keeps its eq 4 term and a negative one is replaced by eq 7:
    /// `a_i = - sum_j m (p_i+ + p_j+ + k (|p_i-| + |p_j-|) (W(r_ij) / W(dr))^4) / (rho_i rho_j)
    /// grad W_ij` with `p+ = max(p, 0)`, `p- = min(p, 0)`. It pushes along `x_i - x_j`, is
    /// antisymmetric in the pair, and tends to `Clamp` as `k -> 0`. Against boundary samples
    /// the Akinci pressure term uses `|p_i|` scaled the same way when `p_i < 0`.
    /// [`NegativePressure::REPULSIVE`] is the calibrated setting.
    Repulsive {
        /// Dimensionless coefficient `k`.
        k: f32,
        /// Reference distance `dr`.
        reference: RepulsionReference,
    },
}

impl RepulsionReference {
    /// The `k` calibrated for this reference (docs/tensile.md): 0.001 for the rest spacing
    /// ([`NegativePressure::REPULSIVE`]), 1e-6 for the mean neighbour distance (whose factor
    /// `(W(r) / W(dr))^4` is about 700 times larger in the bulk).
    pub fn calibrated_k(self) -> f32 {
        match self {
            RepulsionReference::RestSpacing => 0.001,
            RepulsionReference::MeanNeighborDistance => 1e-6,
        }
    }
}

impl NegativePressure {
    /// The calibrated repulsive force: `k = 0.001` with the rest-spacing reference. Measured
    /// (docs/tensile.md): the smallest `k` of the sweep (1e-4 to 1e-2) that leaves no pair
    /// closer than half a spacing in the dam break of `tests/tensile.rs` at 1 s from every
    /// jitter tried (0, 0.01, 0.03, 0.1 spacing; 3e-4 and 5e-4 leave one or two), with the
    /// Martin & Moyce front as with `Clamp` (RMS 0.291 vs 0.293). `k >= 0.003` moves the front
    /// past the 0.3 tolerance (0.305, 0.349 at 0.01) and disperses a free blob faster.
    pub const REPULSIVE: NegativePressure = NegativePressure::Repulsive {
        k: 0.001,
        reference: RepulsionReference::RestSpacing,
    };
}

/// Physical parameters of the fluid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FluidParams {
    /// Rest distance between particles in metres. The smoothing length is `h = spacing`, the
    /// kernel support `2 * spacing`, the particle mass `rest_density * spacing^3`.
    pub spacing: f32,
    /// Rest density `rho0` in kg/m³.
    pub rest_density: f32,
    /// Exponent of the Tait equation: 7 for WCSPH, 1 for the paper's plain SPH variant.
    pub gamma: f32,
    /// How the stiffness is chosen.
    pub speed_of_sound: SpeedOfSound,
    /// Viscosity between fluid particles.
    pub viscosity: Viscosity,
    /// Handling of negative pressure.
    pub negative_pressure: NegativePressure,
}

impl Default for FluidParams {
    fn default() -> Self {
        Self {
            spacing: 0.02,
            rest_density: 1000.0,
            gamma: 7.0,
            speed_of_sound: SpeedOfSound::default(),
            viscosity: Viscosity::default(),
            negative_pressure: NegativePressure::default(),
        }
    }
}

/// Which instructions the neighbour loops use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SimdMode {
    /// AVX2 + FMA where the processor has them (checked at run time), portable scalar code
    /// elsewhere.
    #[default]
    Auto,
    /// Always the portable scalar code.
    Scalar,
}

/// Largest particle spacing, m. The neighbour loops pad their groups of eight with a sentinel
/// 1e18 m away, which must lie outside every particle's support.
pub const MAX_SPACING: f32 = 1.0e6;

/// A fixed time step ([`SolverParams::fixed_dt`]) more than this many times the acoustic CFL
/// limit `cfl_factor h / c_s` is refused: the clamping to the stable step would take every
/// substep, so the setting means nothing.
pub const FIXED_DT_MAX_OVER_CFL: f32 = 10.0;

/// Numerical parameters of the solver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverParams {
    /// Factor of the CFL condition `dt <= cfl_factor * h / (c_s + |v|max)` (0.4).
    pub cfl_factor: f32,
    /// Factor of the force condition `dt <= force_factor * sqrt(h / |a|max)` (0.25).
    pub force_factor: f32,
    /// Factor of the viscous condition `dt <= viscous_factor * h^2 / nu` (0.125).
    pub viscous_factor: f32,
    /// Upper bound on the time step in seconds (also the step when nothing else limits it).
    pub max_dt: f32,
    /// A fixed time step in seconds instead of the adaptive one (`None`, the default): every
    /// substep takes it (`max_dt` does not apply), unless the CFL, force or viscous condition
    /// allows less, in which case the substep is clamped to that condition and
    /// [`crate::StepStats::dt_limit`] names it (the command line warns). A fixed step more than
    /// [`FIXED_DT_MAX_OVER_CFL`] times the acoustic CFL limit `cfl_factor h / c_s` is refused
    /// by the first substep, before anything moves (an error naming `solver.fixed_dt`).
    pub fixed_dt: Option<f32>,
    /// Most substeps one call to [`crate::FluidWorld::step_frame`] may take. When reached,
    /// the frame ends early: the returned report says so and gives the time actually covered.
    pub max_substeps_per_frame: u32,
    /// Verlet skin of the neighbour lists as a fraction of the support radius. Lists are built
    /// with radius `support * (1 + skin)` and reused until some particle may have moved half the
    /// skin. 0 rebuilds every step.
    pub neighbor_skin: f32,
    /// Instruction set of the neighbour loops. Results are bit-identical across thread counts
    /// on one path; the two paths round differently.
    pub simd: SimdMode,
    /// Periodic boundaries (none by default).
    pub periodic: Periodic,
    /// Where particles may be (`None`: anywhere). A particle whose centre leaves the box is
    /// removed at the end of the substep and counted ([`crate::StepStats::escaped`]), so that
    /// a splash falling out of an open tank does not fall forever, growing the speed that sets
    /// the time step and the grid's box. Scene files get one derived from the scene
    /// (`scenes/README.md`).
    pub domain: Option<Domain>,
    /// Where the fluid's own coordinates start, in the world frame (`f64`; zero by default).
    ///
    /// Every position the fluid stores or takes ([`crate::FluidWorld::add_block`],
    /// [`crate::FluidWorld::particles`], boundaries, walls, the domain) is relative to this
    /// point, so that a fluid far from the world's zero keeps the precision it has at zero: in
    /// `f32` a coordinate near 10 km is rounded to about 1 mm, coarser than a slow particle
    /// moves in a substep. The Rapier coupling converts Rapier's world poses to these local
    /// coordinates (and back) at its boundary; [`crate::FluidWorld::to_world`] and
    /// [`crate::FluidWorld::to_local`] convert other positions. Set it near the fluid (e.g.
    /// the tank's corner), once, when the world is built (docs/stability.md, "Far from the
    /// origin").
    pub origin: DVec3,
}

/// An axis-aligned box particles must stay in ([`SolverParams::domain`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    /// Lower corner, m.
    pub min: Vector,
    /// Upper corner, m.
    pub max: Vector,
}

impl Domain {
    /// The box from `min` to `max`.
    pub fn new(min: Vector, max: Vector) -> Self {
        Self { min, max }
    }

    /// Whether `p` lies inside (a NaN position does not: the step reports it first).
    #[inline]
    pub fn contains(&self, p: Vector) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Checks that the corners are finite and `min < max` on every axis; the error names
    /// `field`.
    pub fn validate(&self, field: &str) -> SphResult<()> {
        if !(self.min.is_finite() && self.max.is_finite()) {
            return Err(SphError::invalid(
                field,
                format!(
                    "corners must be finite, got {:?} and {:?}",
                    self.min, self.max
                ),
            ));
        }
        if !self.min.cmplt(self.max).all() {
            return Err(SphError::invalid(
                field,
                format!(
                    "min must be below max on every axis, got {:?} and {:?}",
                    self.min, self.max
                ),
            ));
        }
        Ok(())
    }
}

impl Default for SolverParams {
    fn default() -> Self {
        Self {
            cfl_factor: 0.4,
            force_factor: 0.25,
            viscous_factor: 0.125,
            max_dt: 0.005,
            fixed_dt: None,
            max_substeps_per_frame: 2000,
            neighbor_skin: 0.1,
            simd: SimdMode::Auto,
            periodic: Periodic::default(),
            domain: None,
            origin: DVec3::ZERO,
        }
    }
}

fn positive(field: &str, v: f32) -> SphResult<()> {
    if !v.is_finite() {
        return Err(SphError::invalid(field, format!("must be finite, got {v}")));
    }
    if v <= 0.0 {
        return Err(SphError::invalid(
            field,
            format!("must be positive, got {v}"),
        ));
    }
    Ok(())
}

/// `v` within `lo..=hi` (finite); the error says why the range is what it is.
fn within(field: &str, v: f32, lo: f32, hi: f32, why: &str) -> SphResult<()> {
    if !(v.is_finite() && v >= lo && v <= hi) {
        return Err(SphError::invalid(
            field,
            format!("must be between {lo} and {hi} ({why}), got {v}"),
        ));
    }
    Ok(())
}

/// Largest rest density accepted, kg/m³ (a hundred times osmium's 22,590).
pub const MAX_REST_DENSITY: f32 = 1e6;
/// Smallest rest density accepted, kg/m³ (a thousandth of air's).
pub const MIN_REST_DENSITY: f32 = 1e-3;
/// Largest Tait exponent accepted (water's is 7; gases' between 1 and 5/3).
pub const MAX_GAMMA: f32 = 20.0;
/// Largest repulsion coefficient accepted (the calibrated one is 0.001, a scene's 0.1).
pub const MAX_REPULSION_K: f32 = 1e3;
/// Smallest particle spacing accepted, m (10 µm; below it the particle mass and the kernel's
/// normalisation leave f32's range).
pub const MIN_SPACING: f32 = 1e-5;
/// Largest fixed speed of sound accepted, m/s (ten times steel's).
pub const MAX_SPEED_OF_SOUND: f32 = 6e4;
/// Largest speed-of-sound factor accepted (the presets use 7 to 15).
pub const MAX_SOUND_FACTOR: f32 = 1e3;
/// Largest artificial viscosity α accepted (the default is 0.02; 1 is already syrup).
pub const MAX_ALPHA: f32 = 1e3;
/// Largest kinematic viscosity accepted, m²/s (water's is 1e-6, molten glass's about 10).
pub const MAX_NU: f32 = 1e3;
/// Largest gravity accepted, m/s² (a thousand g).
pub const MAX_GRAVITY: f32 = 1e4;

fn non_negative(field: &str, v: f32) -> SphResult<()> {
    if !v.is_finite() || v < 0.0 {
        return Err(SphError::invalid(
            field,
            format!("must be finite and non-negative, got {v}"),
        ));
    }
    Ok(())
}

impl FluidParams {
    /// Checks every field; the error names the first bad one (`fluid.spacing`, ...).
    pub fn validate(&self) -> SphResult<()> {
        positive("fluid.spacing", self.spacing)?;
        if self.spacing < MIN_SPACING {
            return Err(SphError::invalid(
                "fluid.spacing",
                format!("must be at least {MIN_SPACING} m, got {}", self.spacing),
            ));
        }
        if self.spacing > MAX_SPACING {
            return Err(SphError::invalid(
                "fluid.spacing",
                format!("must be at most {MAX_SPACING} m, got {}", self.spacing),
            ));
        }
        positive("fluid.rest_density", self.rest_density)?;
        within(
            "fluid.rest_density",
            self.rest_density,
            MIN_REST_DENSITY,
            MAX_REST_DENSITY,
            "kg/m³; beyond them the pressure or the particle mass leaves f32's range",
        )?;
        positive("fluid.gamma", self.gamma)?;
        within(
            "fluid.gamma",
            self.gamma,
            1.0,
            MAX_GAMMA,
            "the Tait exponent: 7 for water, 1 to 5/3 for gases; below 1 the stiffness ρ₀c²/γ and \
             (ρ/ρ₀)^γ overflow",
        )?;
        match self.speed_of_sound {
            SpeedOfSound::Auto { factor } => {
                positive("fluid.speed_of_sound.auto.factor", factor)?;
                within(
                    "fluid.speed_of_sound.auto.factor",
                    factor,
                    0.0,
                    MAX_SOUND_FACTOR,
                    "the presets use 7 to 15",
                )?
            }
            SpeedOfSound::Fixed(c) => {
                positive("fluid.speed_of_sound.fixed", c)?;
                within(
                    "fluid.speed_of_sound.fixed",
                    c,
                    0.0,
                    MAX_SPEED_OF_SOUND,
                    "m/s, ten times steel's",
                )?
            }
        }
        match self.viscosity {
            Viscosity::Artificial { alpha } => {
                non_negative("fluid.viscosity.artificial.alpha", alpha)?;
                within(
                    "fluid.viscosity.artificial.alpha",
                    alpha,
                    0.0,
                    MAX_ALPHA,
                    "the default is 0.02",
                )?
            }
            Viscosity::Kinematic { nu } => {
                non_negative("fluid.viscosity.kinematic.nu", nu)?;
                within(
                    "fluid.viscosity.kinematic.nu",
                    nu,
                    0.0,
                    MAX_NU,
                    "m²/s; water's is 1e-6, molten glass's about 10",
                )?
            }
        }
        if let NegativePressure::Repulsive { k, .. } = self.negative_pressure {
            non_negative("fluid.negative_pressure.repulsive.k", k)?;
            within(
                "fluid.negative_pressure.repulsive.k",
                k,
                0.0,
                MAX_REPULSION_K,
                "larger ones overflow the repulsive force",
            )?;
        }
        Ok(())
    }

    /// Particle mass `rest_density * spacing^3`.
    pub fn particle_mass(&self) -> f32 {
        self.rest_density * self.spacing.powi(3)
    }

    /// Kinematic viscosity for a given speed of sound.
    pub fn kinematic_viscosity(&self, speed_of_sound: f32) -> f32 {
        match self.viscosity {
            Viscosity::Artificial { alpha } => alpha * self.spacing * speed_of_sound / 10.0,
            Viscosity::Kinematic { nu } => nu,
        }
    }
}

impl SolverParams {
    /// Checks every field; the error names the first bad one (`solver.cfl_factor`, ...).
    pub fn validate(&self) -> SphResult<()> {
        positive("solver.cfl_factor", self.cfl_factor)?;
        positive("solver.force_factor", self.force_factor)?;
        positive("solver.viscous_factor", self.viscous_factor)?;
        positive("solver.max_dt", self.max_dt)?;
        if let Some(dt) = self.fixed_dt {
            positive("solver.fixed_dt", dt)?;
        }
        if let Some(d) = &self.domain {
            d.validate("solver.domain")?;
        }
        if !self.origin.is_finite() {
            return Err(SphError::invalid(
                "solver.origin",
                format!("must be finite, got {:?}", self.origin),
            ));
        }
        if self.max_substeps_per_frame == 0 {
            return Err(SphError::invalid(
                "solver.max_substeps_per_frame",
                "must be at least 1",
            ));
        }
        non_negative("solver.neighbor_skin", self.neighbor_skin)?;
        if self.neighbor_skin > 1.0 {
            return Err(SphError::invalid(
                "solver.neighbor_skin",
                format!(
                    "must be at most 1 (a fraction of the support), got {}",
                    self.neighbor_skin
                ),
            ));
        }
        Ok(())
    }
}

/// Periodic boundaries along chosen axes (docs/validation.md).
///
/// Along a periodic axis the fluid fills the period `min..max`: a particle near one face sees
/// the particles near the other face as neighbours (through ghost copies shifted by the
/// period), and positions are wrapped back into `[min, max)` whenever the neighbour lists are
/// rebuilt. Between rebuilds a particle may be outside by at most half the Verlet skin;
/// [`crate::FluidWorld::particles`] reports wrapped positions.
///
/// Boundary objects are not wrapped: a wall that crosses a periodic face must extend past it by
/// at least the kernel support (as the plates of `tests/couette.rs` do). Sleeping is refused
/// with periodic boundaries.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Periodic {
    /// Which of the axes x, y, z are periodic.
    pub axes: [bool; 3],
    /// Lower end of the period along each axis, m (read only for periodic axes).
    pub min: [f32; 3],
    /// Upper end of the period along each axis, m (read only for periodic axes).
    pub max: [f32; 3],
}

impl Periodic {
    /// No periodic axis.
    pub const NONE: Periodic = Periodic {
        axes: [false; 3],
        min: [0.0; 3],
        max: [0.0; 3],
    };

    /// Whether any axis is periodic.
    pub fn is_on(&self) -> bool {
        self.axes.iter().any(|&a| a)
    }

    /// The period along axis `a` (`max - min`), 0 for an axis that is not periodic.
    pub fn period(&self, a: usize) -> f32 {
        if self.axes[a] {
            self.max[a] - self.min[a]
        } else {
            0.0
        }
    }

    /// Checks the periodic axes: finite ends and a period of at least `2 * search_radius`
    /// (so that a particle never meets two images of one neighbour). The error names the field
    /// (`solver.periodic.max[0]`, ...).
    pub fn validate(&self, search_radius: f32) -> SphResult<()> {
        for a in 0..3 {
            if !self.axes[a] {
                continue;
            }
            for (name, v) in [("min", self.min[a]), ("max", self.max[a])] {
                if !v.is_finite() {
                    return Err(SphError::invalid(
                        format!("solver.periodic.{name}[{a}]"),
                        format!("must be finite, got {v}"),
                    ));
                }
            }
            let l = self.max[a] - self.min[a];
            if l.is_nan() || l < 2.0 * search_radius {
                return Err(SphError::invalid(
                    format!("solver.periodic.max[{a}]"),
                    format!(
                        "the period max - min must be at least twice the neighbour search radius \
                         ({} m = 2 x support x (1 + neighbor_skin)), got {l} m",
                        2.0 * search_radius
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Thresholds of the paper's sleeping criteria (eq 6), in scale-free units.
///
/// A particle is Awake if `e_i >= E` or `p_i >= P` or `d_i >= D`, with `e_i = m v_i^2 / 2`,
/// `p_i` its pressure and `d_i` the distance from it to the mass centre of its fluid neighbours.
/// The units: energies in `m g spacing` (so `E = 0.005` is the kinetic energy of a particle
/// moving at `0.1 sqrt(g spacing)`), pressures in `rho0 g spacing` (the hydrostatic pressure one
/// spacing deep), distances in spacings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PaperSleep {
    /// `E`, in `m g spacing`.
    pub energy: f32,
    /// `P`, in `rho0 g spacing`.
    pub pressure: f32,
    /// `D`, in spacings.
    pub surface_distance: f32,
    /// An Awake particle whose own kinetic energy is at least this (in `m g spacing`) makes its
    /// neighbours Awake (the flood fill, docs/sleeping.md).
    pub flood_energy: f32,
}

impl Default for PaperSleep {
    fn default() -> Self {
        Self {
            energy: 0.005,
            pressure: 20.0,
            surface_distance: 0.35,
            flood_energy: 0.02,
        }
    }
}

/// Thresholds of the adaptive sleeping criteria, in scale-free units.
///
/// A particle is Awake if its speed is at least `wake_speed` (in `sqrt(g spacing)`), or, for a
/// particle that is not Awake, its pressure has changed by at least `pressure_change` (in
/// `rho0 g spacing`) since it stopped, or its distance to the mass centre of its neighbours (fluid
/// and boundary samples, weighted by mass and `psi`) has grown by `surface_change` spacings since
/// it stopped, or its density has fallen by the fraction `density_loss` since it stopped (its
/// support went away: the pressure is clamped at zero below rest density, so the pressure change
/// cannot see that near a free surface). An Awake particle falls asleep only after its speed has
/// stayed below `sleep_speed`
/// for `time_until_sleep` seconds (as Rapier's bodies). The free surface may sleep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdaptiveSleep {
    /// Speed above which a particle is Awake, in `sqrt(g spacing)`.
    pub wake_speed: f32,
    /// Speed below which an Awake particle counts down to sleep, in `sqrt(g spacing)`.
    pub sleep_speed: f32,
    /// Change of pressure since stopping that wakes a particle, in `rho0 g spacing`.
    pub pressure_change: f32,
    /// Change of the distance to the neighbours' mass centre since stopping that wakes a
    /// particle, in spacings.
    pub surface_change: f32,
    /// Relative loss of density since stopping that wakes a particle (0.02 = 2 %).
    pub density_loss: f32,
    /// Seconds an Awake particle must stay slow before it falls asleep.
    pub time_until_sleep: f32,
    /// An Awake particle counts as slow only while its acceleration (the net of pressure,
    /// viscosity, boundary and gravity: zero at rest) is below this many `g`, so that fluid
    /// momentarily still in a compression wave (after an impact) does not fall asleep
    /// compressed and freeze the excess pressure. A particle with fewer than four fluid
    /// neighbours within the support is exempt (a splash droplet has no compression to freeze,
    /// and on a free-slip wall it bounces on the wall's pressure for ever, so it would never
    /// sleep). `f32::MAX` turns this test off (the criteria as they were before it, which let sloshing water sleep
    /// sooner).
    pub sleep_acceleration: f32,
    /// An Awake particle at least this fast (in `sqrt(g spacing)`) makes its neighbours Awake.
    pub flood_speed: f32,
}

impl Default for AdaptiveSleep {
    fn default() -> Self {
        Self {
            wake_speed: 1.0,
            sleep_speed: 0.6,
            pressure_change: 3.0,
            surface_change: 0.3,
            density_loss: 0.02,
            time_until_sleep: 0.1,
            sleep_acceleration: 0.1,
            flood_speed: 2.0,
        }
    }
}

/// The sleeping strategy (Nie, Chen & Xiang 2014).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum SleepMode {
    /// Every particle Awake: standard WCSPH, through the same code path.
    #[default]
    Off,
    /// The paper's criteria (eq 6) and flood fill.
    Paper(PaperSleep),
    /// Our criteria: pressure change instead of absolute pressure, hysteresis, a surface that
    /// may sleep.
    Adaptive(AdaptiveSleep),
}

impl SleepMode {
    /// Checks the thresholds; the error names the first bad one.
    pub fn validate(&self) -> SphResult<()> {
        match self {
            SleepMode::Off => Ok(()),
            SleepMode::Paper(p) => {
                non_negative("sleep.paper.energy", p.energy)?;
                non_negative("sleep.paper.pressure", p.pressure)?;
                non_negative("sleep.paper.surface_distance", p.surface_distance)?;
                non_negative("sleep.paper.flood_energy", p.flood_energy)
            }
            SleepMode::Adaptive(a) => {
                non_negative("sleep.adaptive.wake_speed", a.wake_speed)?;
                non_negative("sleep.adaptive.sleep_speed", a.sleep_speed)?;
                if a.sleep_speed > a.wake_speed {
                    return Err(SphError::invalid(
                        "sleep.adaptive.sleep_speed",
                        format!(
                            "must not exceed wake_speed ({}), got {}",
                            a.wake_speed, a.sleep_speed
                        ),
                    ));
                }
                non_negative("sleep.adaptive.pressure_change", a.pressure_change)?;
                non_negative("sleep.adaptive.surface_change", a.surface_change)?;
                non_negative("sleep.adaptive.density_loss", a.density_loss)?;
                non_negative("sleep.adaptive.time_until_sleep", a.time_until_sleep)?;
                non_negative("sleep.adaptive.sleep_acceleration", a.sleep_acceleration)?;
                non_negative("sleep.adaptive.flood_speed", a.flood_speed)
            }
        }
    }
}
