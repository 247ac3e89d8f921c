//! [`SceneRunner`]: a built scene run frame by frame with everything its file declares.

mod output;

use crate::FluidWorld;
use crate::error::SphError;
use crate::io::{FrameData, IoError, StatsRow};
use crate::math::Vector;
use crate::scene::inflow::{self, EmitterState};
use crate::scene::probes::{self, IntervalMax, SceneProbes};
use crate::scene::{BuiltScene, Scene, SceneError};
use output::RunFolder;
use rapier3d::pipeline::PhysicsWorld;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What can go wrong while running a scene. Every variant tied to a file names it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The scene cannot be built (a [`SceneError`] names the field).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The fluid or the coupling refused a step, an emitter or a drain.
    #[error(transparent)]
    Fluid(#[from] SphError),
    /// Writing an output file failed.
    #[error(transparent)]
    Io(#[from] IoError),
    /// A file of the run folder (checkpoint, CSV table) cannot be read or does not fit the run.
    #[error("{}: {message}", .path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A run option is unusable.
    #[error("{field}: {message}")]
    Invalid {
        /// The option (`checkpoint_every`, `output`, ...).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// [`SceneRunner::step_frame`] after the last frame.
    #[error("the run is over: all {frames} frames are done")]
    Finished {
        /// The run's frames.
        frames: u64,
    },
}

impl RunError {
    pub(super) fn file(path: &Path, message: impl std::fmt::Display) -> Self {
        RunError::File {
            path: path.to_path_buf(),
            message: message.to_string(),
        }
    }
}

/// One output frame of a run: the state at the end of the frame and what the frame did. The
/// rows of `stats.csv`, in [`FrameRecord::COLUMNS`] order (the first ten are
/// [`StatsRow::COLUMNS`], so [`crate::io::plot_statistics`] reads the file).
///
/// Frame 0 is the state at t = 0 (no substeps); frame `k` ends at `k / fps` seconds, the last
/// at the scene's `duration`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Simulated time at the end of the frame, s.
    pub time: f64,
    /// Mean fluid time step over the frame, s (0 without substeps).
    pub dt: f64,
    /// Fluid substeps of the frame.
    pub substeps: u32,
    /// Awake particles.
    pub awake: u64,
    /// Intermediate particles.
    pub intermediate: u64,
    /// Sleeping particles.
    pub asleep: u64,
    /// Wall time per substep, s (0 without substeps).
    pub step_time_s: f64,
    /// Mean of `max(0, rho/rho0 - 1)`.
    pub density_error_mean: f64,
    /// Max of `max(0, rho/rho0 - 1)`.
    pub density_error_max: f64,
    /// Kinetic energy of the fluid, J.
    pub kinetic_energy: f64,
    /// Shortest substep of the frame, s.
    pub dt_min: f64,
    /// Longest substep of the frame, s.
    pub dt_max: f64,
    /// Wall time of the frame's simulation (stepping, emitters, drains, readback; not the output
    /// files), s.
    pub frame_wall_s: f64,
    /// Wall time of the neighbour search, s.
    pub neighbors_s: f64,
    /// Wall time of the density pass, s.
    pub density_s: f64,
    /// Wall time of the force passes, s.
    pub forces_s: f64,
    /// Wall time of the integration, s.
    pub integrate_s: f64,
    /// Wall time of the frame outside the stages of the columns above and of `classify_s`
    /// and `solids_s` (the time step and the step's bookkeeping, Rapier, the coupling,
    /// readback), s.
    pub other_s: f64,
    /// Fluid particles at the end of the frame.
    pub particles: u64,
    /// Particles the emitters added during the frame.
    pub emitted: u64,
    /// Particles the drains removed at the end of the frame.
    pub drained: u64,
    /// Kinetic energy the sleeping strategy removed during the frame (the velocities of the
    /// particles that stopped), J ([`crate::StepStats::sleep_energy_removed`]).
    #[serde(default)]
    pub sleep_energy_removed: f64,
    /// Substeps of the frame whose fixed time step (`solver.fixed_dt`) was clamped to a
    /// stability condition.
    #[serde(default)]
    pub fixed_dt_clamped: u64,
    /// Particles removed during the frame because they left the domain
    /// (`solver.domain_min` / `domain_max`, or the one derived from the scene).
    #[serde(default)]
    pub escaped: u64,
    /// Substeps of the frame that rebuilt the neighbour lists (and re-sorted the particles).
    #[serde(default)]
    pub neighbor_rebuilds: u32,
    /// Wall time of the sleeping classification and the active set's upkeep, s.
    #[serde(default)]
    pub classify_s: f64,
    /// Wall time of the solid pass (particles put back out of colliders), s.
    #[serde(default)]
    pub solids_s: f64,
    /// Particles the inflows (`[[inflow]]`) added during the frame.
    #[serde(default)]
    pub inflow: u64,
    /// Particles the outflows (`[[outflow]]`) removed during the frame.
    #[serde(default)]
    pub outflow: u64,
}

impl FrameRecord {
    /// The CSV header of `stats.csv`, which is also the field order.
    pub const COLUMNS: [&'static str; 29] = [
        "time",
        "dt",
        "substeps",
        "awake",
        "intermediate",
        "asleep",
        "step_time_s",
        "density_error_mean",
        "density_error_max",
        "kinetic_energy",
        "dt_min",
        "dt_max",
        "frame_wall_s",
        "neighbors_s",
        "density_s",
        "forces_s",
        "integrate_s",
        "other_s",
        "particles",
        "emitted",
        "drained",
        "sleep_energy_removed",
        "fixed_dt_clamped",
        "escaped",
        "neighbor_rebuilds",
        "classify_s",
        "solids_s",
        "inflow",
        "outflow",
    ];

    /// The columns [`crate::io::plot_statistics`] draws.
    pub fn stats_row(&self) -> StatsRow {
        StatsRow {
            time: self.time,
            dt: self.dt,
            substeps: self.substeps,
            awake: self.awake,
            intermediate: self.intermediate,
            asleep: self.asleep,
            step_time_s: self.step_time_s,
            density_error_mean: self.density_error_mean,
            density_error_max: self.density_error_max,
            kinetic_energy: self.kinetic_energy,
        }
    }

    fn at(time: f64) -> Self {
        Self {
            time,
            ..Self::default()
        }
    }
}

/// Where and how a [`SceneRunner`] writes its run folder ([`SceneRunner::with_output`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// The folder (created if missing; files of an earlier run in it are replaced).
    pub dir: PathBuf,
    /// Write `checkpoint.json` (the fluid, the emitters, the Rapier world and the coupling)
    /// every this many simulated seconds, for [`SceneRunner::resume`].
    pub checkpoint_every: Option<f64>,
}

impl RunOutput {
    /// Output into `dir`, without checkpoints.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self {
            dir: dir.into(),
            checkpoint_every: None,
        }
    }

    /// Writes a checkpoint every `seconds` of simulated time.
    pub fn checkpoint_every(mut self, seconds: f64) -> Self {
        self.checkpoint_every = Some(seconds);
        self
    }
}

/// What a run with output wrote ([`SceneRunner::finish`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunSummary {
    /// Particle files written by this runner (`particles_*.vtk` or `particles_*.ply`).
    pub particle_frames: u64,
    /// Previews written by this runner (`preview_*.png`).
    pub previews: u64,
    /// The statistics plots ([`crate::io::PLOT_FILES`]).
    pub plots: Vec<PathBuf>,
}

/// Particle arrays copied out of the world at the end of a frame, for the writers and the
/// kinetic energy.
#[derive(Debug, Clone, Default)]
pub(super) struct FrameBuf {
    ids: Vec<u32>,
    pos: Vec<Vector>,
    vel: Vec<Vector>,
    rho: Vec<f32>,
    p: Vec<f32>,
    state: Vec<u8>,
}

impl FrameBuf {
    pub(super) fn fill(&mut self, w: &FluidWorld) {
        self.ids.clear();
        self.pos.clear();
        self.vel.clear();
        self.rho.clear();
        self.p.clear();
        self.state.clear();
        for p in w.particles() {
            self.ids.push(p.id.index());
            self.pos.push(p.position);
            self.vel.push(p.velocity);
            self.rho.push(p.density);
            self.p.push(p.pressure);
            self.state.push(p.state as u8);
        }
    }

    pub(super) fn data(&self, time: f64) -> FrameData<'_> {
        FrameData::new(time, &self.ids, &self.pos, &self.vel, &self.rho, &self.p)
            .with_states(&self.state)
    }

    fn kinetic_energy(&self, mass: f32) -> f64 {
        0.5 * mass as f64
            * self
                .vel
                .iter()
                .map(|v| v.length_squared() as f64)
                .sum::<f64>()
    }
}

/// A scene run frame by frame, as `sleepy-sph run` runs it: the worlds of [`Scene::build`]
/// stepped through the coupling ([`BuiltScene::step`]) with the scene's emitters, drains,
/// kinematic motions and probes, and, with a [`RunOutput`], the run folder written frame by
/// frame.
///
/// Each frame ([`SceneRunner::step_frame`]), in this order:
///
/// 1. the emitters add the layers of fluid they let out over the frame (from their `start` to
///    their `stop`);
/// 2. the oscillating kinematic bodies get their pose at the end of the frame
///    (`position + amplitude sin(2 pi frequency t)`; velocity-driven ones move by Rapier);
/// 3. Rapier and the fluid advance to the frame's end (a frame cut short by the substep cap is
///    continued until it is covered); with `output.probe_rate`, up to each probe sample time in
///    turn, the probes read at each;
/// 4. the drains remove the fluid inside them;
/// 5. the frame's [`FrameRecord`] and the probe values are taken; with output, the frame's
///    files are written (see [`SceneRunner::with_output`]).
///
/// ```
/// use sleepy_sph::scene::{Scene, SceneRunner};
///
/// let scene = Scene::parse(
///     r#"
///     duration = 0.05
///     [fluid]
///     spacing = 0.05
///     [[tank]]
///     min = [0, 0, 0]
///     max = [0.5, 0.5, 0.5]
///     [[block]]
///     min = [0, 0, 0]
///     max = [0.25, 0.3, 0.25]
///     [[probe]]
///     name = "column"
///     kind = "height"
///     x = 0.125
///     z = 0.125
///     [output]
///     fps = 40
///     "#,
///     "inline.toml",
/// )?;
/// let mut runner = SceneRunner::new(scene)?;
/// assert_eq!((runner.frame(), runner.frames()), (0, 2));
/// while !runner.is_finished() {
///     let record = runner.step_frame()?;
///     println!("t {} s: {} substeps", record.time, record.substeps);
/// }
/// assert_eq!(runner.probe_columns(), ["column_height_m"]);
/// assert!(runner.probe_values()[0] > 0.25);
/// # Ok::<(), sleepy_sph::scene::RunError>(())
/// ```
pub struct SceneRunner {
    scene: Scene,
    built: BuiltScene,
    emitters: Vec<EmitterState>,
    probes: SceneProbes,
    probe_rate: Option<f64>,
    frames: u64,
    frame: u64,
    record: FrameRecord,
    probe_values: Vec<f64>,
    interval_max: IntervalMax,
    /// Probe samples of the last frame: time, then the values.
    samples: Vec<Vec<f64>>,
    particles: FrameBuf,
    output: Option<RunFolder>,
}

impl SceneRunner {
    /// Builds the scene ([`Scene::build`]) and takes frame 0, the state at t = 0 (its
    /// [`FrameRecord`], the probe values and, with a probe rate, the first sample). Nothing is
    /// written.
    pub fn new(scene: Scene) -> Result<Self, RunError> {
        let built = scene.build()?;
        let frame_dt = scene.frame_dt() as f64;
        let frames = (scene.duration / frame_dt - 1e-9).ceil().max(1.0) as u64;
        let probes = SceneProbes::new(&scene);
        let mut runner = Self {
            emitters: vec![EmitterState::default(); scene.file.emitter.len()],
            probe_rate: scene.output.probe_rate.map(|r| r as f64),
            probes,
            frames,
            frame: 0,
            record: FrameRecord::at(built.fluid.time()),
            probe_values: Vec::new(),
            interval_max: IntervalMax::default(),
            samples: Vec::new(),
            particles: FrameBuf::default(),
            output: None,
            scene,
            built,
        };
        let t0 = Instant::now();
        runner.finish_frame(FrameRecord::at(runner.built.fluid.time()), t0);
        if runner.probe_rate.is_some() && !runner.probes.is_empty() {
            // the first sample is the state at t = 0, as the first frame
            let mut row = vec![runner.built.fluid.time()];
            row.extend(&runner.probe_values);
            runner.samples.push(row);
        }
        Ok(runner)
    }

    /// Writes the run into `output.dir` from frame 0 on, frame by frame:
    ///
    /// - at once: `scene.toml` (the scene's source), `body_<name>.vtk` (each body's colliders
    ///   as one triangle mesh in the body's frame), and frame 0's files;
    /// - every frame: `particles_NNNNN.vtk` (with `particles.vtk.series`) or
    ///   `particles_NNNNN.ply` after `output.format`; with `output.preview`, a preview every
    ///   `output.preview_every` frames and at the last (`preview_NNNNN.png`, and `preview.png`
    ///   for the last frame); `stats.csv` ([`FrameRecord`] rows); `bodies.csv` (each body's
    ///   pose and velocity); `probes.csv` (the probe values, with a probe rate followed by each
    ///   height's and pressure's maximum over the frame's samples) and, with a probe rate,
    ///   `probe_samples.csv` (every sample);
    /// - with `output.checkpoint_every`, `checkpoint.json` at the first frame at or after each
    ///   multiple of it (not after the last frame), which [`SceneRunner::resume`] continues.
    ///
    /// Tables are rewritten whole (atomically) every frame, so an interrupted run leaves
    /// complete files. Only before the first step.
    pub fn with_output(mut self, output: RunOutput) -> Result<Self, RunError> {
        if self.frame != 0 || self.output.is_some() {
            return Err(RunError::Invalid {
                field: "output".into(),
                message: "the output must be given before the first frame is stepped".into(),
            });
        }
        let folder = RunFolder::create(&self, &output)?;
        self.output = Some(folder);
        self.write_frame()?;
        Ok(self)
    }

    /// Continues the run written in `dir` by a runner of this scene (normally loaded from
    /// `dir/scene.toml`) from its `checkpoint.json`: restores the fluid, the emitters, the
    /// Rapier world and the coupling, reads back the tables up to the checkpoint's frame, and
    /// writes the later frames into `dir` again, bit-identical to those of the run that wrote
    /// the checkpoint. No more checkpoints are taken on the schedule
    /// ([`SceneRunner::write_checkpoint`] still writes one, for a resumed run that stops early).
    /// Only on a runner fresh from [`SceneRunner::new`].
    pub fn resume(mut self, dir: impl AsRef<Path>) -> Result<Self, RunError> {
        if self.frame != 0 || self.output.is_some() {
            return Err(RunError::Invalid {
                field: "resume".into(),
                message: "only a runner fresh from SceneRunner::new resumes".into(),
            });
        }
        let folder = RunFolder::resume(&mut self, dir.as_ref())?;
        self.output = Some(folder);
        Ok(self)
    }

    /// Steps one frame (see the type's documentation) and returns its record. After the last
    /// frame ([`SceneRunner::is_finished`]) it fails with [`RunError::Finished`].
    pub fn step_frame(&mut self) -> Result<FrameRecord, RunError> {
        if self.is_finished() {
            return Err(RunError::Finished {
                frames: self.frames,
            });
        }
        let k = self.frame + 1;
        let t0 = Instant::now();
        self.interval_max.reset();
        self.samples.clear();
        let mut line = FrameRecord::at(self.built.fluid.time());
        let frame_dt = self.scene.frame_dt() as f64;
        let target = (k as f64 * frame_dt).min(self.scene.duration);
        let dt = target - self.built.fluid.time();
        if dt > 0.0 {
            let now = self.built.fluid.time();
            line.emitted = inflow::emit(
                &mut self.built.fluid,
                &self.scene.file.emitter,
                &mut self.emitters,
                self.scene.duration,
                now,
                dt,
            )? as u64;
            kinematic_targets(&mut self.built, target);
            let mut dt_min = f64::INFINITY;
            let mut dt_max = 0.0f64;
            let mut values = Vec::new();
            // a frame cut short by the substep cap is continued until it is covered; with a
            // probe rate the frame is stepped up to each sample time in turn (its last substep
            // shortened to land on it) and the probes are read there
            while self.built.fluid.time() < target - 1e-9 {
                let now = self.built.fluid.time();
                let (end, sample_at) = match self.probe_rate {
                    Some(rate) if !self.probes.is_empty() => {
                        let at = probes::next_sample_time(now, rate);
                        (at.min(target), Some((at, rate)))
                    }
                    _ => (target, None),
                };
                if sample_at.is_some() {
                    kinematic_targets(&mut self.built, end);
                }
                let r = self.built.step((end - now) as f32)?;
                if let Some((at, rate)) = sample_at {
                    let t = self.built.fluid.time();
                    if probes::reached_sample(t, at, rate) {
                        self.probes.values(&self.built, &mut values);
                        self.interval_max.add(&values);
                        let mut row = vec![t];
                        row.extend(&values);
                        self.samples.push(row);
                    }
                }
                let f = r.fluid;
                line.substeps += f.substeps;
                dt_min = dt_min.min(f.dt_min as f64);
                dt_max = dt_max.max(f.dt_max as f64);
                line.neighbors_s += f.times.neighbors;
                line.density_s += f.times.density;
                line.forces_s += f.times.forces;
                line.integrate_s += f.times.integrate;
                line.classify_s += f.times.classify;
                line.solids_s += f.times.solids;
                line.neighbor_rebuilds += f.neighbor_rebuilds;
                line.sleep_energy_removed += f.sleep_energy_removed;
                line.fixed_dt_clamped += f.fixed_dt_clamped as u64;
                line.escaped += f.escaped;
                line.inflow += f.inflow;
                line.outflow += f.outflow;
                if f.substeps == 0 {
                    break;
                }
            }
            line.drained = inflow::drain(&mut self.built.fluid, &self.scene.file.drain)? as u64;
            line.dt_min = dt_min;
            line.dt_max = dt_max;
            line.dt = if line.substeps > 0 {
                dt / line.substeps as f64
            } else {
                0.0
            };
        }
        self.frame = k;
        self.finish_frame(line, t0);
        self.write_frame()?;
        Ok(self.record)
    }

    /// Writes `checkpoint.json` of the last frame taken now, off the `checkpoint_every`
    /// schedule, for a run that stops early and is to be continued by [`SceneRunner::resume`]
    /// (`sleepy-sph run` on Ctrl-C, docs/stability.md). Only with output that takes
    /// checkpoints: a [`RunOutput`] with `checkpoint_every`, or a folder resumed from its
    /// checkpoint. Returns the frame the checkpoint holds, or `None` without such output or
    /// after the last frame (a finished run has nothing to resume). As a checkpoint on the
    /// schedule, it makes the next step rebuild the neighbour lists, as a resume does, so the
    /// frames after it are the same whether this runner goes on or the run is resumed.
    pub fn write_checkpoint(&mut self) -> Result<Option<u64>, RunError> {
        let Some(mut out) = self.output.take() else {
            return Ok(None);
        };
        let r = out.write_checkpoint(self);
        self.output = Some(out);
        r
    }

    /// Steps every remaining frame.
    pub fn run_to_end(&mut self) -> Result<(), RunError> {
        while !self.is_finished() {
            self.step_frame()?;
        }
        Ok(())
    }

    /// Ends a run: with output, draws the statistics plots into the run folder
    /// ([`crate::io::plot_statistics`] of `stats.csv`) and says what was written; without, an
    /// empty summary.
    pub fn finish(&mut self) -> Result<RunSummary, RunError> {
        let Some(out) = &self.output else {
            return Ok(RunSummary::default());
        };
        out.finish()
    }

    /// Completes the record of a frame whose stepping `line` holds (begun at `t0`): the state
    /// counts, density errors, kinetic energy and wall times; then reads the probes.
    fn finish_frame(&mut self, mut line: FrameRecord, t0: Instant) {
        let fluid = &self.built.fluid;
        line.time = fluid.time();
        let counts = fluid.state_counts();
        line.awake = counts.awake as u64;
        line.intermediate = counts.intermediate as u64;
        line.asleep = counts.asleep as u64;
        line.particles = fluid.num_particles() as u64;
        let err = fluid.density_error();
        line.density_error_mean = err.mean as f64;
        line.density_error_max = err.max as f64;
        self.particles.fill(fluid);
        line.kinetic_energy = self.particles.kinetic_energy(fluid.particle_mass());
        let step_wall = t0.elapsed().as_secs_f64();
        line.frame_wall_s = step_wall;
        line.other_s = (step_wall
            - (line.neighbors_s
                + line.density_s
                + line.forces_s
                + line.integrate_s
                + line.classify_s
                + line.solids_s))
            .max(0.0);
        line.step_time_s = if line.substeps > 0 {
            step_wall / line.substeps as f64
        } else {
            0.0
        };
        self.record = line;
        if !self.probes.is_empty() {
            self.probes.values(&self.built, &mut self.probe_values);
            if self.probe_rate.is_some() {
                // the maximum over the samples since the last frame and this frame's value
                self.interval_max.add(&self.probe_values);
            }
        }
    }

    /// Writes the current frame's files, if there is an output.
    fn write_frame(&mut self) -> Result<(), RunError> {
        let Some(mut out) = self.output.take() else {
            return Ok(());
        };
        let r = out.write_frame(self);
        self.output = Some(out);
        r
    }

    /// The scene being run (as given, with any overrides).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The built worlds.
    pub fn built(&self) -> &BuiltScene {
        &self.built
    }

    /// The built worlds, to change between frames (push a body, add fluid, ...).
    pub fn built_mut(&mut self) -> &mut BuiltScene {
        &mut self.built
    }

    /// The fluid.
    pub fn fluid(&self) -> &FluidWorld {
        &self.built.fluid
    }

    /// The Rapier world.
    pub fn physics(&self) -> &PhysicsWorld {
        &self.built.physics
    }

    /// The last frame taken: 0 after [`SceneRunner::new`], the checkpoint's frame after
    /// [`SceneRunner::resume`].
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// The run's frames: `ceil(duration * fps)` (at least 1).
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Whether the last frame has been taken.
    pub fn is_finished(&self) -> bool {
        self.frame >= self.frames
    }

    /// The record of the last frame taken.
    pub fn record(&self) -> &FrameRecord {
        &self.record
    }

    /// The probe value columns, in file order: `<name>_height_m`, `<name>_pressure_pa`, and
    /// `<body>_x`, `_y`, `_z`, `_vx`, `_vy`, `_vz` for a body probe (names default to the kind
    /// and index, `height0`, or the body's name).
    pub fn probe_columns(&self) -> &[String] {
        self.probes.columns()
    }

    /// The probe values at the last frame, in [`SceneRunner::probe_columns`] order: heights in
    /// m, gauge pressures in Pa (0 where dry), body positions in m and velocities in m/s.
    pub fn probe_values(&self) -> &[f64] {
        &self.probe_values
    }

    /// With `output.probe_rate`: each probe's maximum over the last frame's samples and its
    /// frame value (NaN stays NaN), in [`SceneRunner::probe_columns`] order.
    pub fn probe_maxima(&self) -> Option<&[f64]> {
        self.probe_rate.map(|_| self.interval_max.get())
    }

    /// With `output.probe_rate`: the samples taken during the last frame, each the time and then
    /// the values in [`SceneRunner::probe_columns`] order (after [`SceneRunner::new`], the
    /// sample at t = 0).
    pub fn probe_samples(&self) -> &[Vec<f64>] {
        &self.samples
    }

    /// The run folder, with output.
    pub fn output_dir(&self) -> Option<&Path> {
        self.output.as_ref().map(|o| o.dir())
    }
}

/// Sets the next pose of oscillating kinematic bodies for the end of the stretch at `t`.
fn kinematic_targets(built: &mut BuiltScene, t: f64) {
    for b in &built.bodies {
        let Some(m) = &b.motion else { continue };
        if let (Some(a), Some(f)) = (m.amplitude, m.frequency) {
            let s = (2.0 * std::f64::consts::PI * f as f64 * t).sin() as f32;
            let p = b.initial_pose.translation + Vector::new(a[0], a[1], a[2]) * s;
            if let Some(rb) = built.physics.bodies.get_mut(b.handle) {
                rb.set_next_kinematic_translation(p);
            }
        }
    }
}
