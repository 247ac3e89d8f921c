//! Scene files: a TOML description of a fluid scene (fluid and solver parameters, tanks, fluid
//! blocks, Rapier bodies, emitters, drains, probes, output settings) and its builder.
//!
//! [`Scene::load`] reads and checks a file; [`Scene::build`] makes the [`crate::FluidWorld`]
//! and the Rapier [`rapier3d::pipeline::PhysicsWorld`]; a [`SceneRunner`] runs the built scene frame by frame with all that
//! the file declares (emitters, drains, kinematic motions, probes) and, given a [`RunOutput`],
//! writes the run folder (particle frames, previews, `stats.csv`, `bodies.csv`, `probes.csv`,
//! body meshes, checkpoints). `sleepy-sph run` is that runner behind a command line, so a
//! program that runs a scene file gets what the command line gets.
//!
//! Every problem is a [`SceneError`] that names the field path as the user wrote it
//! (`body[1].collider[0].radius`) and its line, and nothing is built from a scene that has one.
//! The fields are documented for users in `scenes/README.md`; [`Scene::block_jitter`] is not a
//! file key.
//!
//! The scenes the library ships are the files under `scenes/`: [`Scene::default_scene`]
//! (`scenes/dam_break.toml`) and [`Scene::corner_dam_break`]
//! (`scenes/corner_dam_break_50k.toml`), whose resolved fields benchmarks and tests override
//! ([`Scene::set_particle_count`], [`Scene::sleep`], [`Scene::solver`], [`Scene::block_jitter`]).
//!
//! ```
//! use sleepy_sph::scene::Scene;
//!
//! let scene = Scene::parse(
//!     r#"
//!     duration = 0.1
//!     [fluid]
//!     spacing = 0.05
//!     [[tank]]
//!     min = [0, 0, 0]
//!     max = [1, 1, 0.5]
//!     [[block]]
//!     min = [0, 0, 0]
//!     max = [0.4, 0.6, 0.5]
//!     "#,
//!     "inline.toml",
//! )?;
//! let built = scene.build()?;
//! assert!(built.fluid.num_particles() > 0);
//! # Ok::<(), sleepy_sph::scene::SceneError>(())
//! ```

mod build;
mod inflow;
mod locate;
mod probes;
mod runner;
pub mod schema;

pub use build::{BuiltScene, SceneBody, SceneCollider};
pub use runner::{FrameRecord, RunError, RunOutput, RunSummary, SceneRunner};
pub use schema::SceneFile;

use crate::SphError;
use crate::math::Vector;
use crate::params::{
    AdaptiveSleep, Domain, FluidParams, NegativePressure, PaperSleep, RepulsionReference, SimdMode,
    SleepMode, SolverParams, SpeedOfSound, Viscosity,
};
use schema::*;
use std::fmt;
use std::path::{Path, PathBuf};

/// The built-in default scene (`scenes/dam_break.toml`): a dam break that carries a few boxes.
pub const DEFAULT_SCENE: &str = include_str!("../../scenes/dam_break.toml");

/// The paper's corner dam break (`scenes/corner_dam_break_50k.toml`, [`Scene::corner_dam_break`]).
pub const CORNER_DAM_BREAK_SCENE: &str = include_str!("../../scenes/corner_dam_break_50k.toml");

/// Bytes per fluid particle used by [`Scene::memory_estimate`]: the solver's arrays measured at
/// about 240 B per particle (README, 200k particles) plus peak-time headroom for the neighbour
/// lists' growth.
pub const BYTES_PER_FLUID_PARTICLE: u64 = 300;
/// Bytes per boundary sample used by [`Scene::memory_estimate`] (a 32-byte row plus its grid
/// entry and neighbour-list share).
pub const BYTES_PER_BOUNDARY_SAMPLE: u64 = 48;

/// A problem with a scene: where it is and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    /// The file (or a label for text given directly).
    pub file: String,
    /// 1-based line of the offending field (or of the table that lacks it), if known.
    pub line: Option<usize>,
    /// Field path as written in the file (`body[0].collider[1].radius`), empty for the whole file.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ", line {l}")?;
        }
        if !self.path.is_empty() {
            write!(f, ", `{}`", self.path)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SceneError {}

/// A field error before it is located in the source.
#[derive(Debug, Clone)]
pub(crate) struct FieldError {
    pub path: String,
    pub message: String,
}

pub(crate) fn ferr(path: impl Into<String>, message: impl Into<String>) -> FieldError {
    FieldError {
        path: path.into(),
        message: message.into(),
    }
}

/// Output settings resolved from `[output]` (command-line options may override them).
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSettings {
    /// Output frames per simulated second.
    pub fps: f32,
    /// Probe samples per simulated second (`None`: probes are read at the frames only).
    pub probe_rate: Option<f32>,
    /// Particle file format.
    pub format: FormatKind,
    /// Write PNG previews.
    pub preview: bool,
    /// A preview every this many frames.
    pub preview_every: u32,
    /// Preview size, pixels.
    pub preview_size: (u32, u32),
    /// Preview camera.
    pub preview_view: ViewKind,
    /// Preview colouring.
    pub preview_color: ColorKind,
}

/// A checked scene with its parameters resolved (preset, defaults, spacing from a particle
/// count, stiffness from the chosen field).
#[derive(Debug, Clone)]
pub struct Scene {
    /// The file as parsed.
    pub file: SceneFile,
    /// Label of the source (file path or given name).
    pub origin: String,
    /// Scene name.
    pub name: String,
    /// The preset in force.
    pub preset: Preset,
    /// Simulated seconds.
    pub duration: f64,
    /// Gravity, m/s².
    pub gravity: Vector,
    /// Fluid parameters.
    pub fluid: FluidParams,
    /// Solver parameters.
    pub solver: SolverParams,
    /// Sleeping strategy.
    pub sleep: SleepMode,
    /// Output settings.
    pub output: OutputSettings,
    /// Jitter of the blocks' lattice, in spacings: [`Scene::build`] moves each block particle
    /// by up to this much along each axis, by a fixed pseudo-random sequence (SplitMix64 from
    /// one seed, the same for every build), so that runs stay reproducible. 0 (the default)
    /// keeps the lattice. Not a scene-file key: benchmarks set it to break the lattice's
    /// symmetry (the chaos floor of the sleeping benchmark uses 1e-4).
    pub block_jitter: f32,
    /// Directory of the source file (for relative paths; the current one for inline text).
    pub dir: PathBuf,
    src: String,
}

/// Particle and sample counts of a scene, computed from its geometry before anything is built.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SceneCounts {
    /// Fluid particles of the blocks (exact: the lattice).
    pub block_particles: u64,
    /// Upper bound of the particles the emitters add over the run.
    pub emitted_particles: u64,
    /// Boundary samples of tanks and fixed bodies (estimated from surface areas).
    pub boundary_samples: u64,
}

impl Scene {
    /// Reads and checks a scene file.
    pub fn load(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| SceneError {
            file: path.display().to_string(),
            line: None,
            path: String::new(),
            message: format!("cannot read the scene file: {e}"),
        })?;
        let mut s = Scene::parse(&text, &path.display().to_string())?;
        if s.file.name.is_none() {
            if let Some(stem) = path.file_stem() {
                s.name = stem.to_string_lossy().into_owned();
            }
        }
        s.dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Ok(s)
    }

    /// The built-in default scene.
    pub fn default_scene() -> Scene {
        Scene::parse(
            DEFAULT_SCENE,
            "built-in default scene (scenes/dam_break.toml)",
        )
        .expect("the built-in scene is valid (tested)")
    }

    /// The paper's corner dam break (Nie, Chen & Xiang 2014, Fig. 5 and Table 2), the shipped
    /// file `scenes/corner_dam_break_50k.toml`: a closed box 1.0 × 1.0 m of floor (x by z) and
    /// 0.8 m high, a 0.5 × 0.5 × 0.5 m block of water in one corner, about 50k particles,
    /// adaptive sleeping, 6 s. The box is closed: with free-slip walls the jet that runs up the
    /// far corner reaches about 2.7 m and would leave an open tank.
    ///
    /// Benchmarks and tests vary it through the resolved fields:
    ///
    /// ```
    /// use sleepy_sph::SleepMode;
    /// use sleepy_sph::scene::Scene;
    ///
    /// let mut scene = Scene::corner_dam_break();
    /// scene.set_particle_count(3000)?;
    /// scene.sleep = SleepMode::Off;
    /// scene.block_jitter = 1e-4;
    /// let fluid = scene.build()?.fluid;
    /// assert_eq!(fluid.num_particles(), 14 * 14 * 14);
    /// # Ok::<(), sleepy_sph::scene::SceneError>(())
    /// ```
    pub fn corner_dam_break() -> Scene {
        Scene::parse(
            CORNER_DAM_BREAK_SCENE,
            "built-in corner dam break (scenes/corner_dam_break_50k.toml)",
        )
        .expect("the shipped corner dam break is valid (tested)")
    }

    /// Sets the spacing that puts about `particles` fluid particles in the blocks, as the file's
    /// `fluid.particles` does: `spacing = cbrt(blocks' volume / particles)`. The override of
    /// benchmarks and tests that run a shipped scene at another resolution; the rest of the
    /// scene stays as resolved. Errors name `fluid.particles` (zero, no blocks, a block or an
    /// emitter too small for the new spacing) and leave the scene unchanged.
    pub fn set_particle_count(&mut self, particles: u64) -> Result<(), SceneError> {
        let spacing = spacing_for_particles(&self.file, particles)
            .and_then(|s| {
                check_spacing(&self.file, s)?;
                Ok(s)
            })
            .map_err(|fe| self.error(&fe.path, fe.message))?;
        let fluid = FluidParams {
            spacing,
            ..self.fluid
        };
        fluid
            .validate()
            .map_err(|e| self.error("fluid.particles", e.to_string()))?;
        self.fluid = fluid;
        Ok(())
    }

    /// The source text of the scene (the file as read, or the text given to [`Scene::parse`]).
    pub fn source(&self) -> &str {
        &self.src
    }

    /// Parses and checks scene text; `origin` labels it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Scene, SceneError> {
        let at = |line: Option<usize>, path: String, message: String| SceneError {
            file: origin.to_string(),
            line,
            path,
            message,
        };
        let root = toml::de::DeTable::parse(text).map_err(|e| {
            let line = e.span().map(|s| locate::line_of(text, s.start));
            at(line, String::new(), e.message().trim().to_string())
        })?;
        let de = toml::de::Deserializer::from(root.clone());
        let file: SceneFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let path = if path == "." { String::new() } else { path };
            let inner = e.into_inner();
            let line = inner
                .span()
                .map(|s| locate::line_of(text, s.start))
                .or_else(|| locate::locate(&root, &path).map(|r| locate::line_of(text, r.start)));
            let (path, message) = date_time_error(path, inner.message().trim());
            at(line, path, message)
        })?;
        resolve(file, origin, text).map_err(|fe| {
            let line = locate::locate(&root, &fe.path).map(|r| locate::line_of(text, r.start));
            at(line, fe.path, fe.message)
        })
    }

    /// An error about this scene's field `path`, located in its source.
    pub fn error(&self, path: &str, message: impl Into<String>) -> SceneError {
        let line = toml::de::DeTable::parse(&self.src)
            .ok()
            .and_then(|root| locate::locate(&root, path))
            .map(|r| locate::line_of(&self.src, r.start));
        SceneError {
            file: self.origin.clone(),
            line,
            path: path.to_string(),
            message: message.into(),
        }
    }

    /// Spacing of the fluid, m.
    pub fn spacing(&self) -> f32 {
        self.fluid.spacing
    }

    /// Output frame interval, s.
    pub fn frame_dt(&self) -> f32 {
        1.0 / self.output.fps
    }

    /// Particle and sample counts from the geometry.
    pub fn counts(&self) -> SceneCounts {
        // in f64, saturating: a mutated scene may ask for more than u64 holds (the memory check
        // of `sleepy-sph run` must then refuse it, not wrap round to a small estimate)
        let s = self.fluid.spacing as f64;
        let block_particles = self
            .file
            .block
            .iter()
            .map(|b| block_lattice(b, s) as u64)
            .fold(0u64, u64::saturating_add);
        let emitted_particles = self
            .file
            .emitter
            .iter()
            .map(|e| {
                let start = e.start.unwrap_or(0.0);
                let stop = e.stop.unwrap_or(self.duration).min(self.duration);
                let speed = v3(e.velocity).length() as f64;
                let area = std::f64::consts::PI * (e.radius as f64).powi(2);
                ((stop - start).max(0.0) * speed * area / s.powi(3)).ceil() as u64
            })
            .chain(self.file.inflow.iter().map(|o| {
                // the buffer (at most twice the support, 2.4 spacings, deep or as given) and
                // what the opening lets in over the run
                let b = o.open_boundary();
                let area = 4.0 * (b.half_width as f64 + s) * (b.half_height as f64 + s);
                let depth = b.depth.map_or(5.0 * s, |d| d as f64 + s);
                let speed = v3(o.velocity).length() as f64;
                (area * (depth + speed * self.duration) / s.powi(3)).ceil() as u64
            }))
            .fold(0u64, u64::saturating_add);
        let mut area = 0.0f64;
        for t in &self.file.tank {
            area += tank_area(t);
        }
        for b in &self.file.body {
            for c in &b.collider {
                area += collider_area(c);
            }
        }
        SceneCounts {
            block_particles,
            emitted_particles,
            boundary_samples: (area / (s * s)).ceil() as u64,
        }
    }

    /// Estimated peak bytes of the fluid world: [`BYTES_PER_FLUID_PARTICLE`] per fluid particle
    /// (blocks and emitted) and [`BYTES_PER_BOUNDARY_SAMPLE`] per boundary sample (saturating
    /// at `u64::MAX`).
    pub fn memory_estimate(&self) -> u64 {
        let c = self.counts();
        c.block_particles
            .saturating_add(c.emitted_particles)
            .saturating_mul(BYTES_PER_FLUID_PARTICLE)
            .saturating_add(c.boundary_samples.saturating_mul(BYTES_PER_BOUNDARY_SAMPLE))
    }

    /// Height used by [`SpeedOfSound::Auto`]: from the lowest tank floor, block or body bottom
    /// to the highest block top or emitter (along y), m.
    pub fn fall_height(&self) -> f32 {
        let mut lo = f32::INFINITY;
        let mut hi = f32::NEG_INFINITY;
        for b in &self.file.block {
            lo = lo.min(b.min[1]);
            hi = hi.max(b.max[1]);
        }
        for e in &self.file.emitter {
            lo = lo.min(e.position[1]);
            hi = hi.max(e.position[1]);
        }
        for t in &self.file.tank {
            lo = lo.min(t.min[1]);
        }
        (hi - lo).max(0.0)
    }

    /// Speed of sound the run will use, m/s (for `auto`, from [`Scene::fall_height`]).
    pub fn speed_of_sound(&self) -> f32 {
        match self.fluid.speed_of_sound {
            SpeedOfSound::Fixed(c) => c,
            SpeedOfSound::Auto { factor } => {
                let g = self.gravity.length();
                let v = (2.0 * g * self.fall_height()).sqrt();
                factor * v.max(1e-3 * self.fluid.spacing.sqrt())
            }
        }
    }

    /// The time step at rest: `min(max_dt, cfl h / c_s, viscous h² / nu)`, s.
    pub fn rest_time_step(&self) -> f32 {
        let h = self.fluid.spacing;
        let c = self.speed_of_sound();
        let nu = self.fluid.kinematic_viscosity(c);
        let mut dt = self.solver.max_dt.min(self.solver.cfl_factor * h / c);
        if nu > 0.0 {
            dt = dt.min(self.solver.viscous_factor * h * h / nu);
        }
        dt
    }
}

/// The `toml` crate hands a date-time to serde as a table with one private key, so a date-time
/// where a table is expected reads "unknown field `$__toml_private_datetime`" at a path ending
/// in that key: said here as the wrong type at the field the user wrote.
fn date_time_error(path: String, message: &str) -> (String, String) {
    const KEY: &str = "$__toml_private_datetime";
    if !path.contains(KEY) && !message.contains(KEY) {
        return (path, message.to_string());
    }
    let path = path
        .strip_suffix(KEY)
        .map(|p| p.trim_end_matches('.').to_string())
        .unwrap_or(path);
    let expected = message
        .split_once(", expected ")
        .map_or(String::new(), |(_, keys)| format!(" with the keys {keys}"));
    (
        path,
        format!("invalid type: a date-time, expected a table{expected}"),
    )
}

pub(crate) fn v3(a: Vec3) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

/// Particles of a block's lattice at spacing `s` (as [`crate::FluidWorld::add_block`] fills it),
/// in f64 (infinite for a box too large for f32).
fn block_lattice(b: &BlockSpec, s: f64) -> f64 {
    let e = v3(b.max) - v3(b.min);
    let n = |e: f32| ((e as f64 / s) + 1e-4).floor().max(0.0);
    n(e.x) * n(e.y) * n(e.z)
}

/// Wetted area of a tank's inner faces, m².
fn tank_area(t: &TankSpec) -> f64 {
    if t.walls == Some(WallsKind::WallWeight) {
        return 0.0;
    }
    let e = v3(t.max) - v3(t.min);
    let (x, y, z) = (e.x as f64, e.y as f64, e.z as f64);
    2.0 * (x * y + y * z) + x * z * if t.closed == Some(true) { 2.0 } else { 1.0 }
}

/// Most fluid particles one block may fill, and most boundary samples one tank or coupled
/// collider may get: particle ids are `u32` (never reused), and 2³² boundary samples would
/// take some 200 GB. Beyond any machine: [`Scene::build`] refuses it before allocating
/// (`sleepy-sph run` and `check` refuse a scene earlier, against the available memory).
const MAX_PER_OBJECT: f64 = u32::MAX as f64;

/// Every block, tank and coupled collider within [`MAX_PER_OBJECT`] at `spacing`.
pub(crate) fn check_sizes(file: &SceneFile, spacing: f32) -> FResult<()> {
    let s = spacing as f64;
    let too_many = |path: String, n: f64, what: &str| {
        ferr(
            path,
            format!(
                "would have about {n:.3e} {what} at the spacing {spacing} m, more than the 2^32 \
                 a world can hold; use a larger fluid.spacing or a smaller size"
            ),
        )
    };
    for (i, b) in file.block.iter().enumerate() {
        let n = block_lattice(b, s);
        if n.is_nan() || n > MAX_PER_OBJECT {
            return Err(too_many(format!("block[{i}].max"), n, "fluid particles"));
        }
    }
    for (i, t) in file.tank.iter().enumerate() {
        let n = tank_area(t) / (s * s);
        if n.is_nan() || n > MAX_PER_OBJECT {
            return Err(too_many(format!("tank[{i}].max"), n, "boundary samples"));
        }
    }
    for (i, b) in file.body.iter().enumerate() {
        if !b.coupled.unwrap_or(true) {
            continue;
        }
        for (j, c) in b.collider.iter().enumerate() {
            let n = collider_area(c) / (s * s);
            if n.is_nan() || n > MAX_PER_OBJECT {
                let field = match c.shape {
                    ShapeKind::Cuboid => "half_extents",
                    _ => "radius",
                };
                return Err(too_many(
                    format!("body[{i}].collider[{j}].{field}"),
                    n,
                    "boundary samples",
                ));
            }
        }
    }
    Ok(())
}

fn collider_area(c: &ColliderSpec) -> f64 {
    use std::f64::consts::PI;
    let r = c.radius.unwrap_or(0.0) as f64;
    let hh = c.half_height.unwrap_or(0.0) as f64;
    match c.shape {
        ShapeKind::Cuboid => {
            let h = c.half_extents.unwrap_or([0.0; 3]).map(|v| 2.0 * v as f64);
            2.0 * (h[0] * h[1] + h[1] * h[2] + h[0] * h[2])
        }
        ShapeKind::Ball => 4.0 * PI * r * r,
        ShapeKind::Capsule => 4.0 * PI * r * r + 2.0 * PI * r * 2.0 * hh,
        ShapeKind::Cylinder => 2.0 * PI * r * r + 2.0 * PI * r * 2.0 * hh,
        ShapeKind::Cone => PI * r * r + PI * r * (r * r + 4.0 * hh * hh).sqrt(),
    }
}

// ---------------------------------------------------------------------------------------------
// validation and resolution

type FResult<T> = Result<T, FieldError>;

fn finite3(path: &str, v: Vec3) -> FResult<Vector> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(v3(v))
    } else {
        Err(ferr(path, format!("must be finite, got {v:?}")))
    }
}

fn positive(path: &str, v: Option<f32>) -> FResult<()> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => {
            Err(ferr(path, format!("must be positive and finite, got {x}")))
        }
        _ => Ok(()),
    }
}

fn non_negative(path: &str, v: Option<f32>) -> FResult<()> {
    match v {
        Some(x) if !(x.is_finite() && x >= 0.0) => Err(ferr(
            path,
            format!("must be non-negative and finite, got {x}"),
        )),
        _ => Ok(()),
    }
}

fn check_box(path: &str, min: Vec3, max: Vec3) -> FResult<(Vector, Vector)> {
    let lo = finite3(&format!("{path}.min"), min)?;
    let hi = finite3(&format!("{path}.max"), max)?;
    if (hi - lo).min_element() <= 0.0 {
        return Err(ferr(
            format!("{path}.max"),
            format!("must exceed min along every axis, got min {min:?}, max {max:?}"),
        ));
    }
    Ok((lo, hi))
}

/// Maps a library field name (`sleep.adaptive.wake_speed`) to the scene's (`sleep.wake_speed`).
fn scene_field(lib: &str) -> String {
    for (from, to) in [
        ("sleep.adaptive.", "sleep."),
        ("sleep.paper.", "sleep."),
        (
            "fluid.speed_of_sound.auto.factor",
            "fluid.speed_of_sound_factor",
        ),
        ("fluid.speed_of_sound.fixed", "fluid.speed_of_sound"),
        ("fluid.viscosity.artificial.alpha", "fluid.viscosity_alpha"),
        ("fluid.viscosity.kinematic.nu", "fluid.kinematic_viscosity"),
        ("fluid.negative_pressure.repulsive.k", "fluid.repulsion_k"),
        ("solver.domain", "solver.domain_max"),
    ] {
        if let Some(rest) = lib.strip_prefix(from) {
            return format!("{to}{rest}");
        }
    }
    lib.to_string()
}

fn lib_err(e: SphError) -> FieldError {
    match e {
        SphError::InvalidParameter { field, reason } => ferr(scene_field(&field), reason),
        e => ferr("", e.to_string()),
    }
}

/// The spacing that puts about `particles` particles in the blocks of `file` (checked boxes):
/// `cbrt(volume / particles)`.
fn spacing_for_particles(file: &SceneFile, particles: u64) -> FResult<f32> {
    if particles == 0 {
        return Err(ferr("fluid.particles", "must be at least 1"));
    }
    if particles > u32::MAX as u64 {
        return Err(ferr(
            "fluid.particles",
            format!("must be at most 2^32 (particle ids are u32), got {particles}"),
        ));
    }
    let volume: f64 = file
        .block
        .iter()
        .map(|b| {
            let e = v3(b.max) - v3(b.min);
            e.x as f64 * e.y as f64 * e.z as f64
        })
        .sum();
    if volume == 0.0 {
        return Err(ferr(
            "fluid.particles",
            "needs at least one [[block]] to size the spacing; give `spacing` instead",
        ));
    }
    Ok((volume / particles as f64).cbrt() as f32)
}

/// Every block is at least one `spacing` thick along every axis.
fn check_blocks(file: &SceneFile, spacing: f32) -> FResult<()> {
    for (i, b) in file.block.iter().enumerate() {
        let e = v3(b.max) - v3(b.min);
        if e.min_element() < spacing {
            return Err(ferr(
                format!("block[{i}].max"),
                format!(
                    "the block must be at least one spacing ({spacing} m) thick along every axis, got size {:?}",
                    e.to_array()
                ),
            ));
        }
    }
    Ok(())
}

/// The emitter's radius is at least half the spacing (the error is reported at `path`).
fn check_emitter_radius(e: &EmitterSpec, spacing: f32, path: &str) -> FResult<()> {
    if e.radius < 0.5 * spacing {
        return Err(ferr(
            path,
            format!(
                "must be at least half the spacing ({} m), got {}",
                0.5 * spacing,
                e.radius
            ),
        ));
    }
    Ok(())
}

/// What a new spacing must satisfy (blocks at least one spacing thick, no block, tank or coupled
/// collider too large for a world at it, emitters at least half a spacing in radius), for [`Scene::set_particle_count`]: errors name `fluid.particles` and say
/// what is too small.
fn check_spacing(file: &SceneFile, spacing: f32) -> FResult<()> {
    let too_small = |fe: FieldError| {
        ferr(
            "fluid.particles",
            format!(
                "gives the spacing {spacing} m, but `{}` {}",
                fe.path, fe.message
            ),
        )
    };
    check_blocks(file, spacing).map_err(too_small)?;
    check_sizes(file, spacing).map_err(too_small)?;
    for (i, e) in file.emitter.iter().enumerate() {
        check_emitter_radius(e, spacing, &format!("emitter[{i}].radius")).map_err(too_small)?;
    }
    Ok(())
}

fn resolve(file: SceneFile, origin: &str, src: &str) -> FResult<Scene> {
    let preset = file.preset.unwrap_or(Preset::Balanced);
    let (p_cfl, p_factor, p_sleep) = match preset {
        Preset::Fast => (0.5, 7.0, SleepKind::Adaptive),
        Preset::Balanced => (0.4, 10.0, SleepKind::Adaptive),
        Preset::Accurate => (0.3, 15.0, SleepKind::Off),
    };

    let duration = file.duration.unwrap_or(2.0);
    if !(duration.is_finite() && duration > 0.0) {
        return Err(ferr(
            "duration",
            format!("must be positive, got {duration}"),
        ));
    }
    let gravity = finite3("gravity", file.gravity.unwrap_or([0.0, -9.81, 0.0]))?;

    // geometry first: the spacing may come from the blocks' volume
    for (i, t) in file.tank.iter().enumerate() {
        check_box(&format!("tank[{i}]"), t.min, t.max)?;
        non_negative(&format!("tank[{i}].fluid_friction"), t.fluid_friction)?;
        non_negative(&format!("tank[{i}].friction"), t.friction)?;
        if t.walls == Some(WallsKind::WallWeight) {
            if t.closed == Some(true) {
                return Err(ferr(
                    format!("tank[{i}].walls"),
                    "wall_weight tanks are open-top: remove `closed` or use sampled walls",
                ));
            }
            if t.fluid_friction.is_some_and(|f| f != 0.0) {
                return Err(ferr(
                    format!("tank[{i}].walls"),
                    "wall_weight walls are free-slip: remove `fluid_friction` or use sampled walls",
                ));
            }
        }
    }
    for (i, b) in file.block.iter().enumerate() {
        check_box(&format!("block[{i}]"), b.min, b.max)?;
        if let Some(v) = b.velocity {
            finite3(&format!("block[{i}].velocity"), v)?;
        }
    }
    if file.block.is_empty() && file.emitter.is_empty() && file.inflow.is_empty() {
        return Err(ferr(
            "block",
            "the scene has no fluid: add a [[block]], an [[emitter]] or an [[inflow]]",
        ));
    }

    // fluid
    let f = &file.fluid;
    let spacing = match (f.spacing, f.particles) {
        (Some(_), Some(_)) => {
            return Err(ferr(
                "fluid.particles",
                "give either `spacing` or `particles`, not both",
            ));
        }
        (Some(s), None) => {
            positive("fluid.spacing", Some(s))?;
            s
        }
        (None, Some(n)) => spacing_for_particles(&file, n)?,
        (None, None) => {
            return Err(ferr(
                "fluid.spacing",
                "missing: give `spacing` (m) or `particles` (approximate count)",
            ));
        }
    };
    check_blocks(&file, spacing)?;
    positive("fluid.rest_density", f.rest_density)?;
    positive("fluid.gamma", f.gamma)?;
    let rest_density = f.rest_density.unwrap_or(1000.0);
    let gamma = f.gamma.unwrap_or(7.0);
    let given = [
        ("speed_of_sound", f.speed_of_sound.is_some()),
        ("speed_of_sound_factor", f.speed_of_sound_factor.is_some()),
        ("stiffness", f.stiffness.is_some()),
    ];
    if given.iter().filter(|g| g.1).count() > 1 {
        let last = given.iter().rev().find(|g| g.1).unwrap().0;
        return Err(ferr(
            format!("fluid.{last}"),
            "give at most one of `speed_of_sound`, `speed_of_sound_factor` and `stiffness`",
        ));
    }
    positive("fluid.speed_of_sound", f.speed_of_sound)?;
    positive("fluid.speed_of_sound_factor", f.speed_of_sound_factor)?;
    positive("fluid.stiffness", f.stiffness)?;
    let speed_of_sound = if let Some(c) = f.speed_of_sound {
        SpeedOfSound::Fixed(c)
    } else if let Some(b) = f.stiffness {
        SpeedOfSound::Fixed((b * gamma / rest_density).sqrt())
    } else {
        SpeedOfSound::Auto {
            factor: f.speed_of_sound_factor.unwrap_or(p_factor),
        }
    };
    if f.viscosity_alpha.is_some() && f.kinematic_viscosity.is_some() {
        return Err(ferr(
            "fluid.kinematic_viscosity",
            "give either `viscosity_alpha` or `kinematic_viscosity`, not both",
        ));
    }
    let viscosity = match f.kinematic_viscosity {
        Some(nu) => Viscosity::Kinematic { nu },
        None => Viscosity::Artificial {
            alpha: f.viscosity_alpha.unwrap_or(0.02),
        },
    };
    let np = f.negative_pressure.unwrap_or(NegativePressureKind::Clamp);
    if np != NegativePressureKind::Repulsive {
        if f.repulsion_k.is_some() {
            return Err(ferr(
                "fluid.repulsion_k",
                "only used with negative_pressure = \"repulsive\"",
            ));
        }
        if f.repulsion_reference.is_some() {
            return Err(ferr(
                "fluid.repulsion_reference",
                "only used with negative_pressure = \"repulsive\"",
            ));
        }
    }
    let negative_pressure = match np {
        NegativePressureKind::Clamp => NegativePressure::Clamp,
        NegativePressureKind::None => NegativePressure::None,
        NegativePressureKind::Repulsive => {
            // without a reference: the calibrated NegativePressure::REPULSIVE; without k: the
            // reference's calibrated k (docs/tensile.md)
            let reference = match f
                .repulsion_reference
                .unwrap_or(RepulsionReferenceKind::RestSpacing)
            {
                RepulsionReferenceKind::MeanNeighborDistance => {
                    RepulsionReference::MeanNeighborDistance
                }
                RepulsionReferenceKind::RestSpacing => RepulsionReference::RestSpacing,
            };
            NegativePressure::Repulsive {
                k: f.repulsion_k.unwrap_or(reference.calibrated_k()),
                reference,
            }
        }
    };
    let fluid = FluidParams {
        spacing,
        rest_density,
        gamma,
        speed_of_sound,
        viscosity,
        negative_pressure,
    };
    fluid.validate().map_err(lib_err)?;

    // solver
    let d = SolverParams::default();
    let s = &file.solver;
    let solver = SolverParams {
        cfl_factor: s.cfl_factor.unwrap_or(p_cfl),
        force_factor: s.force_factor.unwrap_or(d.force_factor),
        viscous_factor: s.viscous_factor.unwrap_or(d.viscous_factor),
        max_dt: s.max_dt.unwrap_or(d.max_dt),
        fixed_dt: s.fixed_dt,
        max_substeps_per_frame: s.max_substeps_per_frame.unwrap_or(d.max_substeps_per_frame),
        neighbor_skin: s.neighbor_skin.unwrap_or(d.neighbor_skin),
        simd: match s.simd {
            Some(SimdKind::Scalar) => SimdMode::Scalar,
            _ => SimdMode::Auto,
        },
        periodic: d.periodic,
        origin: match s.origin {
            Some(o) if o.iter().all(|c| c.is_finite()) => crate::math::DVec3::from_array(o),
            Some(o) => return Err(ferr("solver.origin", format!("must be finite, got {o:?}"))),
            None => d.origin,
        },
        // without both corners, derived from the scene when it is built (Scene::build)
        domain: match (s.domain_min, s.domain_max) {
            (Some(a), Some(b)) => {
                // named as the file's keys (the library's check names `solver.domain`)
                let lo = finite3("solver.domain_min", a)?;
                let hi = finite3("solver.domain_max", b)?;
                if !lo.cmplt(hi).all() {
                    return Err(ferr(
                        "solver.domain_max",
                        format!(
                            "must exceed domain_min along every axis, got domain_min {a:?}, domain_max {b:?}"
                        ),
                    ));
                }
                Some(Domain::new(lo, hi))
            }
            (None, None) => None,
            (Some(_), None) => {
                return Err(ferr(
                    "solver.domain_max",
                    "must be given with solver.domain_min",
                ));
            }
            (None, Some(_)) => {
                return Err(ferr(
                    "solver.domain_min",
                    "must be given with solver.domain_max",
                ));
            }
        },
    };
    solver.validate().map_err(lib_err)?;

    // sleep
    let sl = &file.sleep;
    let mode = sl.mode.unwrap_or(p_sleep);
    let adaptive_fields = [
        ("wake_speed", sl.wake_speed.is_some()),
        ("sleep_speed", sl.sleep_speed.is_some()),
        ("pressure_change", sl.pressure_change.is_some()),
        ("surface_change", sl.surface_change.is_some()),
        ("time_until_sleep", sl.time_until_sleep.is_some()),
        ("flood_speed", sl.flood_speed.is_some()),
    ];
    let paper_fields = [
        ("energy", sl.energy.is_some()),
        ("pressure", sl.pressure.is_some()),
        ("surface_distance", sl.surface_distance.is_some()),
        ("flood_energy", sl.flood_energy.is_some()),
    ];
    let wrong = |fields: &[(&str, bool)], needs: &str| -> FResult<()> {
        if let Some((name, _)) = fields.iter().find(|f| f.1) {
            return Err(ferr(
                format!("sleep.{name}"),
                format!(
                    "only used with sleep.mode = \"{needs}\" (mode is \"{}\")",
                    match mode {
                        SleepKind::Off => "off",
                        SleepKind::Paper => "paper",
                        SleepKind::Adaptive => "adaptive",
                    }
                ),
            ));
        }
        Ok(())
    };
    let sleep = match mode {
        SleepKind::Off => {
            wrong(&adaptive_fields, "adaptive")?;
            wrong(&paper_fields, "paper")?;
            SleepMode::Off
        }
        SleepKind::Adaptive => {
            wrong(&paper_fields, "paper")?;
            let a = AdaptiveSleep::default();
            SleepMode::Adaptive(AdaptiveSleep {
                wake_speed: sl.wake_speed.unwrap_or(a.wake_speed),
                sleep_speed: sl.sleep_speed.unwrap_or(a.sleep_speed),
                pressure_change: sl.pressure_change.unwrap_or(a.pressure_change),
                surface_change: sl.surface_change.unwrap_or(a.surface_change),
                time_until_sleep: sl.time_until_sleep.unwrap_or(a.time_until_sleep),
                flood_speed: sl.flood_speed.unwrap_or(a.flood_speed),
                // density_loss and sleep_acceleration are not scene-file keys yet
                ..a
            })
        }
        SleepKind::Paper => {
            wrong(&adaptive_fields, "adaptive")?;
            let p = PaperSleep::default();
            SleepMode::Paper(PaperSleep {
                energy: sl.energy.unwrap_or(p.energy),
                pressure: sl.pressure.unwrap_or(p.pressure),
                surface_distance: sl.surface_distance.unwrap_or(p.surface_distance),
                flood_energy: sl.flood_energy.unwrap_or(p.flood_energy),
            })
        }
    };
    sleep.validate().map_err(lib_err)?;

    // rapier
    non_negative("rapier.fluid_friction", file.rapier.fluid_friction)?;
    if file.rapier.solver_iterations == Some(0) {
        return Err(ferr("rapier.solver_iterations", "must be at least 1"));
    }

    // bodies
    let mut names: Vec<String> = Vec::new();
    for (i, b) in file.body.iter().enumerate() {
        let p = format!("body[{i}]");
        let name = b.name.clone().unwrap_or_else(|| format!("body{i}"));
        if name.is_empty() || name.contains([',', '"', '\n']) {
            return Err(ferr(
                format!("{p}.name"),
                "must be non-empty without commas, quotes or newlines",
            ));
        }
        if names.contains(&name) {
            return Err(ferr(
                format!("{p}.name"),
                format!("`{name}` is used by an earlier body"),
            ));
        }
        names.push(name);
        for (k, v) in [
            ("position", b.position),
            ("rotation", b.rotation),
            ("linear_velocity", b.linear_velocity),
            ("angular_velocity", b.angular_velocity),
        ] {
            if let Some(v) = v {
                finite3(&format!("{p}.{k}"), v)?;
            }
        }
        non_negative(&format!("{p}.linear_damping"), b.linear_damping)?;
        non_negative(&format!("{p}.angular_damping"), b.angular_damping)?;
        if let Some(g) = b.gravity_scale {
            if !g.is_finite() {
                return Err(ferr(format!("{p}.gravity_scale"), "must be finite"));
            }
        }
        let kind = b.kind.unwrap_or(BodyKind::Dynamic);
        match (&b.motion, kind) {
            (Some(_), BodyKind::Dynamic | BodyKind::Fixed) => {
                return Err(ferr(
                    format!("{p}.motion"),
                    "only a body with type = \"kinematic\" has a motion",
                ));
            }
            (Some(m), BodyKind::Kinematic) => {
                let mp = format!("{p}.motion");
                for (k, v) in [
                    ("linear_velocity", m.linear_velocity),
                    ("angular_velocity", m.angular_velocity),
                    ("amplitude", m.amplitude),
                ] {
                    if let Some(v) = v {
                        finite3(&format!("{mp}.{k}"), v)?;
                    }
                }
                positive(&format!("{mp}.frequency"), m.frequency)?;
                if m.amplitude.is_some() != m.frequency.is_some() {
                    return Err(ferr(
                        format!("{mp}.frequency"),
                        "an oscillation needs both `amplitude` and `frequency`",
                    ));
                }
                if m.amplitude.is_some() && m.linear_velocity.is_some() {
                    return Err(ferr(
                        format!("{mp}.amplitude"),
                        "give either `linear_velocity` or an oscillation, not both",
                    ));
                }
            }
            _ => {}
        }
        if b.collider.is_empty() {
            return Err(ferr(
                format!("{p}.collider"),
                "a body needs at least one [[body.collider]]",
            ));
        }
        for (j, c) in b.collider.iter().enumerate() {
            let cp = format!("{p}.collider[{j}]");
            let need = |field: &str, present: bool| -> FResult<()> {
                if present {
                    Ok(())
                } else {
                    Err(ferr(
                        format!("{cp}.{field}"),
                        format!("missing: required for shape = \"{}\"", c.shape.name()),
                    ))
                }
            };
            let forbid = |field: &str, present: bool| -> FResult<()> {
                if present {
                    Err(ferr(
                        format!("{cp}.{field}"),
                        format!("not used by shape = \"{}\"", c.shape.name()),
                    ))
                } else {
                    Ok(())
                }
            };
            match c.shape {
                ShapeKind::Cuboid => {
                    need("half_extents", c.half_extents.is_some())?;
                    forbid("radius", c.radius.is_some())?;
                    forbid("half_height", c.half_height.is_some())?;
                    let h = c.half_extents.unwrap();
                    if !h.iter().all(|v| v.is_finite() && *v > 0.0) {
                        return Err(ferr(
                            format!("{cp}.half_extents"),
                            format!("must be positive and finite, got {h:?}"),
                        ));
                    }
                }
                ShapeKind::Ball => {
                    need("radius", c.radius.is_some())?;
                    forbid("half_extents", c.half_extents.is_some())?;
                    forbid("half_height", c.half_height.is_some())?;
                }
                ShapeKind::Capsule | ShapeKind::Cylinder | ShapeKind::Cone => {
                    need("radius", c.radius.is_some())?;
                    need("half_height", c.half_height.is_some())?;
                    forbid("half_extents", c.half_extents.is_some())?;
                }
            }
            positive(&format!("{cp}.radius"), c.radius)?;
            positive(&format!("{cp}.half_height"), c.half_height)?;
            positive(&format!("{cp}.density"), c.density)?;
            non_negative(&format!("{cp}.friction"), c.friction)?;
            if let Some(r) = c.restitution {
                if !(0.0..=1.0).contains(&r) {
                    return Err(ferr(
                        format!("{cp}.restitution"),
                        format!("must be between 0 and 1, got {r}"),
                    ));
                }
            }
            for (k, v) in [("position", c.position), ("rotation", c.rotation)] {
                if let Some(v) = v {
                    finite3(&format!("{cp}.{k}"), v)?;
                }
            }
        }
    }

    // emitters and drains
    for (i, e) in file.emitter.iter().enumerate() {
        let p = format!("emitter[{i}]");
        finite3(&format!("{p}.position"), e.position)?;
        let v = finite3(&format!("{p}.velocity"), e.velocity)?;
        if v.length() <= 0.0 {
            return Err(ferr(format!("{p}.velocity"), "must not be zero"));
        }
        positive(&format!("{p}.radius"), Some(e.radius))?;
        check_emitter_radius(e, spacing, &format!("{p}.radius"))?;
        let start = e.start.unwrap_or(0.0);
        if !(start.is_finite() && start >= 0.0) {
            return Err(ferr(
                format!("{p}.start"),
                format!("must be non-negative, got {start}"),
            ));
        }
        if let Some(stop) = e.stop {
            if !(stop.is_finite() && stop > start) {
                return Err(ferr(
                    format!("{p}.stop"),
                    format!("must be after start ({start} s), got {stop}"),
                ));
            }
        }
    }
    for (i, d) in file.drain.iter().enumerate() {
        check_box(&format!("drain[{i}]"), d.min, d.max)?;
    }
    let support = crate::kernel::CubicSpline::new(spacing).support();
    let openings = (file.inflow.iter().map(|o| ("inflow", o.open_boundary())))
        .enumerate()
        .chain((file.outflow.iter().map(|o| ("outflow", o.open_boundary()))).enumerate());
    for (i, (kind, b)) in openings {
        // the library's `center` is the file's `position`
        b.validate(&format!("{kind}[{i}]"), spacing, support)
            .map_err(|e| match e {
                SphError::InvalidParameter { field, reason } => {
                    let field = match field.strip_suffix(".center") {
                        Some(head) => format!("{head}.position"),
                        None => field,
                    };
                    ferr(field, reason)
                }
                e => lib_err(e),
            })?;
    }

    // probes
    for (i, pr) in file.probe.iter().enumerate() {
        let p = format!("probe[{i}]");
        let (needs, kind): (&[&str], &str) = match pr.kind {
            ProbeKind::Height => (&["x", "z"], "height"),
            ProbeKind::Pressure => (&["point"], "pressure"),
            ProbeKind::Body => (&["body"], "body"),
        };
        for (field, present) in [
            ("x", pr.x.is_some()),
            ("z", pr.z.is_some()),
            ("point", pr.point.is_some()),
            ("body", pr.body.is_some()),
        ] {
            if needs.contains(&field) && !present {
                return Err(ferr(
                    format!("{p}.{field}"),
                    format!("missing: required for kind = \"{kind}\""),
                ));
            }
            if !needs.contains(&field) && present {
                return Err(ferr(
                    format!("{p}.{field}"),
                    format!("not used by kind = \"{kind}\""),
                ));
            }
        }
        for (k, v) in [("x", pr.x), ("z", pr.z)] {
            if let Some(v) = v {
                if !v.is_finite() {
                    return Err(ferr(format!("{p}.{k}"), "must be finite"));
                }
            }
        }
        if let Some(pt) = pr.point {
            finite3(&format!("{p}.point"), pt)?;
        }
        if let Some(b) = &pr.body {
            if !names.contains(b) {
                return Err(ferr(
                    format!("{p}.body"),
                    format!("no body named `{b}` (bodies: {})", names.join(", ")),
                ));
            }
        }
        if let Some(n) = &pr.name {
            if n.is_empty() || n.contains([',', '"', '\n']) {
                return Err(ferr(
                    format!("{p}.name"),
                    "must be non-empty without commas, quotes or newlines",
                ));
            }
        }
    }

    // output
    let o = &file.output;
    positive("output.fps", o.fps)?;
    let fps = o.fps.unwrap_or(30.0);
    if duration * fps as f64 > 1.0e6 {
        return Err(ferr(
            "output.fps",
            format!("{fps} frames per second over {duration} s is more than a million frames"),
        ));
    }
    positive("output.probe_rate", o.probe_rate)?;
    if let Some(r) = o.probe_rate {
        if duration * r as f64 > 1.0e7 {
            return Err(ferr(
                "output.probe_rate",
                format!(
                    "{r} samples per second over {duration} s is more than ten million samples"
                ),
            ));
        }
    }
    if o.preview_every == Some(0) {
        return Err(ferr("output.preview_every", "must be at least 1"));
    }
    for (k, v) in [
        ("preview_width", o.preview_width),
        ("preview_height", o.preview_height),
    ] {
        if let Some(v) = v {
            if !(1..=16384).contains(&v) {
                return Err(ferr(
                    format!("output.{k}"),
                    format!("must be 1 to 16384 pixels, got {v}"),
                ));
            }
        }
    }
    let output = OutputSettings {
        fps,
        probe_rate: o.probe_rate,
        format: o.format.unwrap_or(FormatKind::Vtk),
        preview: o.preview.unwrap_or(false),
        preview_every: o.preview_every.unwrap_or(1),
        preview_size: (
            o.preview_width.unwrap_or(800),
            o.preview_height.unwrap_or(600),
        ),
        preview_view: o.preview_view.unwrap_or(ViewKind::Front),
        preview_color: o.preview_color.unwrap_or(ColorKind::State),
    };

    let name = file.name.clone().unwrap_or_else(|| "scene".to_string());
    if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') {
        return Err(ferr(
            "name",
            "must be non-empty, without slashes, not starting with a dot",
        ));
    }
    Ok(Scene {
        file,
        origin: origin.to_string(),
        name,
        preset,
        duration,
        gravity,
        fluid,
        solver,
        sleep,
        output,
        block_jitter: 0.0,
        dir: PathBuf::from("."),
        src: src.to_string(),
    })
}
