//! The run folder a [`SceneRunner`] writes ([`SceneRunner::with_output`]) and continues
//! ([`SceneRunner::resume`]): particle frames, previews, the CSV tables, body meshes and
//! checkpoints, all through [`crate::io`].

use super::{FrameRecord, RunError, RunOutput, RunSummary, SceneRunner};
use crate::coupling::RapierCoupling;
use crate::io::{
    self, ColorBy, IoError, OrientedBox, PreviewOptions, SplatSize, View, ViewAxis, write_atomic,
};
use crate::math::{Pose, Rotation, Vector};
use crate::scene::inflow::EmitterState;
use crate::scene::schema::{ColorKind, FormatKind, ViewKind};
use crate::scene::{BuiltScene, Scene};
use crate::world::FluidSnapshot;
use rapier3d::parry::shape::TypedShape;
use rapier3d::pipeline::PhysicsWorld;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What `checkpoint.json` holds: the frame it was written after, the fluid, the emitters, and
/// the Rapier world with the coupling's registry.
#[derive(Deserialize)]
struct Checkpoint {
    frame: u64,
    fluid: FluidSnapshot,
    emitters: Vec<EmitterState>,
    physics: PhysicsWorld,
    coupling: RapierCoupling,
}

/// [`Checkpoint`] as written, borrowing the worlds.
#[derive(Serialize)]
struct CheckpointRef<'a> {
    frame: u64,
    fluid: FluidSnapshot,
    emitters: &'a [EmitterState],
    physics: &'a PhysicsWorld,
    coupling: &'a RapierCoupling,
}

/// A row of `bodies.csv`: a body's pose (position, rotation quaternion) and velocities.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct BodyRow {
    time: f64,
    body: String,
    x: f32,
    y: f32,
    z: f32,
    qx: f32,
    qy: f32,
    qz: f32,
    qw: f32,
    vx: f32,
    vy: f32,
    vz: f32,
    wx: f32,
    wy: f32,
    wz: f32,
    sleeping: bool,
}

const BODY_COLUMNS: [&str; 16] = [
    "time", "body", "x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "vz", "wx", "wy", "wz",
    "sleeping",
];

/// The run folder being written, with the tables so far (rewritten whole every frame).
pub(super) struct RunFolder {
    dir: PathBuf,
    checkpoint_every: Option<f64>,
    next_checkpoint: Option<f64>,
    /// Whether [`RunFolder::write_checkpoint`] writes: the folder was started with
    /// `checkpoint_every`, or resumed from its checkpoint.
    checkpoints: bool,
    /// The frame of the last `checkpoint.json` this folder wrote or was resumed from.
    last_checkpoint: Option<u64>,
    stats: Vec<FrameRecord>,
    body_rows: Vec<BodyRow>,
    probe_rows: Vec<Vec<f64>>,
    /// `probe_samples.csv`, appended frame by frame (with a probe rate and probes).
    samples: Option<SampleWriter>,
    /// Particle files and their times, for `particles.vtk.series`.
    series: Vec<(String, f64)>,
    preview: PreviewOptions,
    tank_boxes: Vec<OrientedBox>,
    particle_frames: u64,
    previews: u64,
}

fn to_strings(columns: &[&str]) -> Vec<String> {
    columns.iter().map(|s| s.to_string()).collect()
}

impl RunFolder {
    /// Starts the run folder of a runner at frame 0: `scene.toml`, the probe samples' header and
    /// the body meshes (frame 0's files follow from [`RunFolder::write_frame`]).
    pub(super) fn create(r: &SceneRunner, output: &RunOutput) -> Result<Self, RunError> {
        if let Some(c) = output.checkpoint_every {
            if !(c.is_finite() && c > 0.0) {
                return Err(RunError::Invalid {
                    field: "checkpoint_every".into(),
                    message: format!("must be a positive number of seconds, got {c}"),
                });
            }
        }
        let dir = output.dir.clone();
        std::fs::create_dir_all(&dir)
            .map_err(|e| RunError::file(&dir, format!("cannot create the output folder: {e}")))?;
        let src = r.scene.source().as_bytes();
        write_atomic(dir.join("scene.toml"), |w| w.write_all(src))?;
        let mut folder = Self::new(r, dir, output.checkpoint_every);
        folder.checkpoints = output.checkpoint_every.is_some();
        if r.probe_rate.is_some() && !r.probes.is_empty() {
            // the header now, the samples appended frame by frame (frame 0's is the first)
            folder.open_samples(r, &[])?;
        }
        write_body_meshes(&folder.dir, &r.built)?;
        Ok(folder)
    }

    fn new(r: &SceneRunner, dir: PathBuf, checkpoint_every: Option<f64>) -> Self {
        let (preview, tank_boxes) = preview_options(&r.scene);
        Self {
            next_checkpoint: checkpoint_every
                .map(|c| ((r.built.fluid.time() / c + 1e-9).floor() + 1.0) * c),
            checkpoint_every,
            checkpoints: false,
            last_checkpoint: None,
            dir,
            stats: Vec::with_capacity(r.frames as usize + 1),
            body_rows: Vec::new(),
            probe_rows: Vec::new(),
            samples: None,
            series: Vec::new(),
            preview,
            tank_boxes,
            particle_frames: 0,
            previews: 0,
        }
    }

    pub(super) fn dir(&self) -> &Path {
        &self.dir
    }

    fn samples_path(&self) -> PathBuf {
        self.dir.join("probe_samples.csv")
    }

    /// Writes `probe_samples.csv` with its header and `rows`, then opens it for appending.
    fn open_samples(&mut self, r: &SceneRunner, rows: &[Vec<f64>]) -> Result<(), RunError> {
        let mut header = vec!["time".to_string()];
        header.extend(r.probes.columns().iter().cloned());
        let path = self.samples_path();
        write_csv_rows(&path, &header, rows)?;
        self.samples = Some(SampleWriter::append(&path)?);
        Ok(())
    }

    /// Continues the run in `dir` from its `checkpoint.json`: restores the runner's worlds and
    /// emitters and reads the tables back up to the checkpoint's frame.
    pub(super) fn resume(r: &mut SceneRunner, dir: &Path) -> Result<Self, RunError> {
        let cp_path = dir.join("checkpoint.json");
        let text = std::fs::read_to_string(&cp_path)
            .map_err(|e| RunError::file(&cp_path, format!("cannot read the checkpoint: {e}")))?;
        let cp: Checkpoint = serde_json::from_str(&text)
            .map_err(|e| RunError::file(&cp_path, format!("not a checkpoint of this tool: {e}")))?;
        // the coupled colliders' boundary objects, re-created in the order of the first run,
        // then the saved Rapier world and registry, then the fluid
        let built = &mut r.built;
        built
            .coupling
            .sync(
                &mut built.fluid,
                &built.physics.bodies,
                &built.physics.colliders,
            )
            .map_err(|e| RunError::file(&cp_path, e))?;
        built.physics = cp.physics;
        built.coupling = cp.coupling;
        built
            .fluid
            .restore(&cp.fluid)
            .map_err(|e| RunError::file(&cp_path, e))?;
        if cp.emitters.len() != r.emitters.len() {
            return Err(RunError::file(&cp_path, "does not match scene.toml"));
        }
        r.emitters = cp.emitters;
        r.frame = cp.frame;
        // the state of the checkpoint's frame: its particles and probe values (its record is
        // read back below); the sample at t = 0 of the fresh build is not the run's
        r.particles.fill(&r.built.fluid);
        if !r.probes.is_empty() {
            r.probes.values(&r.built, &mut r.probe_values);
        }
        r.samples.clear();

        let mut folder = Self::new(r, dir.to_path_buf(), None);
        // no checkpoints on the schedule, but an interrupted resume writes one
        // (SceneRunner::write_checkpoint)
        folder.checkpoints = true;
        folder.last_checkpoint = Some(cp.frame);
        folder.stats = read_rows(&dir.join("stats.csv"), cp.frame, 1)?;
        if let Some(last) = folder.stats.last() {
            r.record = *last;
        }
        if !r.built.bodies.is_empty() {
            folder.body_rows = read_rows(&dir.join("bodies.csv"), cp.frame, r.built.bodies.len())?;
        }
        if !r.probes.is_empty() {
            folder.probe_rows = read_rows(&dir.join("probes.csv"), cp.frame, 1)?;
            if r.probe_rate.is_some() {
                let rows = read_samples(&folder.samples_path(), r.built.fluid.time())?;
                // the samples of the first run up to its checkpoint, then the new ones
                folder.open_samples(r, &rows)?;
            }
        }
        if r.scene.output.format != FormatKind::None {
            let ext = if r.scene.output.format == FormatKind::Vtk {
                "vtk"
            } else {
                "ply"
            };
            folder.series = folder
                .stats
                .iter()
                .enumerate()
                .map(|(k, row)| (format!("particles_{k:05}.{ext}"), row.time))
                .collect();
        }
        Ok(folder)
    }

    /// Writes the files of the runner's current frame (a checkpoint's snapshot makes the
    /// fluid's next step rebuild its neighbour lists, hence `&mut`).
    pub(super) fn write_frame(&mut self, r: &mut SceneRunner) -> Result<(), RunError> {
        let k = r.frame;
        let scene = &r.scene;
        let line = r.record;
        let frame = r.particles.data(line.time);
        let name = match scene.output.format {
            FormatKind::Vtk => Some(format!("particles_{k:05}.vtk")),
            FormatKind::Ply => Some(format!("particles_{k:05}.ply")),
            FormatKind::None => None,
        };
        if let Some(name) = name {
            let path = self.dir.join(&name);
            match scene.output.format {
                FormatKind::Vtk => io::write_vtk(&path, &frame)?,
                _ => io::write_ply(&path, &frame)?,
            }
            self.series.push((name, line.time));
            if scene.output.format == FormatKind::Vtk {
                io::write_vtk_series(self.dir.join("particles.vtk.series"), &self.series)?;
            }
            self.particle_frames += 1;
        }
        if scene.output.preview && (k % scene.output.preview_every as u64 == 0 || k == r.frames) {
            self.preview.boxes = self.tank_boxes.clone();
            self.preview.boxes.extend(body_boxes(&r.built));
            io::write_preview_png(
                self.dir.join(format!("preview_{k:05}.png")),
                &frame,
                &self.preview,
            )?;
            if k == r.frames {
                io::write_preview_png(self.dir.join("preview.png"), &frame, &self.preview)?;
            }
            self.previews += 1;
        }
        for b in &r.built.bodies {
            let rb = &r.built.physics.bodies[b.handle];
            // in the scene's coordinates (relative to `solver.origin`)
            let p = r.built.fluid.point_to_local(rb.translation());
            let (q, v, w) = (rb.rotation(), rb.linvel(), rb.angvel());
            self.body_rows.push(BodyRow {
                time: line.time,
                body: b.name.clone(),
                x: p.x,
                y: p.y,
                z: p.z,
                qx: q.x,
                qy: q.y,
                qz: q.z,
                qw: q.w,
                vx: v.x,
                vy: v.y,
                vz: v.z,
                wx: w.x,
                wy: w.y,
                wz: w.z,
                sleeping: rb.is_sleeping(),
            });
        }
        if !r.built.bodies.is_empty() {
            write_csv_rows(
                &self.dir.join("bodies.csv"),
                &to_strings(&BODY_COLUMNS),
                &self.body_rows,
            )?;
        }
        if !r.probes.is_empty() {
            let row = r
                .probes
                .frame_row(line.time, r.probe_values(), r.probe_maxima());
            self.probe_rows.push(row);
            write_csv_rows(
                &self.dir.join("probes.csv"),
                &r.probes.frame_header(r.probe_rate.is_some()),
                &self.probe_rows,
            )?;
            if let Some(f) = &mut self.samples {
                f.write(r.probe_samples())
                    .map_err(|e| RunError::file(&f.path, e))?;
            }
        }
        self.stats.push(line);
        write_csv_rows(
            &self.dir.join("stats.csv"),
            &to_strings(&FrameRecord::COLUMNS),
            &self.stats,
        )?;
        if let (Some(every), Some(at)) = (self.checkpoint_every, self.next_checkpoint) {
            if line.time >= at - 1e-9 && k < r.frames {
                self.checkpoint(r)?;
                self.next_checkpoint = Some(((line.time / every + 1e-9).floor() + 1.0) * every);
            }
        }
        Ok(())
    }

    /// Writes `checkpoint.json` (atomically) of the runner's current frame.
    fn checkpoint(&mut self, r: &mut SceneRunner) -> Result<(), RunError> {
        let cp = CheckpointRef {
            frame: r.frame,
            fluid: r.built.fluid.snapshot(),
            emitters: &r.emitters,
            physics: &r.built.physics,
            coupling: &r.built.coupling,
        };
        write_atomic(self.dir.join("checkpoint.json"), |w| {
            serde_json::to_writer(&mut *w, &cp).map_err(std::io::Error::from)
        })?;
        self.last_checkpoint = Some(r.frame);
        Ok(())
    }

    /// Writes `checkpoint.json` of the current frame off the schedule, if this folder takes
    /// checkpoints, the run is not over and the file does not hold this frame already; returns
    /// the frame the file holds (None: no checkpoint).
    pub(super) fn write_checkpoint(
        &mut self,
        r: &mut SceneRunner,
    ) -> Result<Option<u64>, RunError> {
        if !self.checkpoints || r.frame >= r.frames {
            return Ok(None);
        }
        if self.last_checkpoint != Some(r.frame) {
            self.checkpoint(r)?;
        }
        Ok(self.last_checkpoint)
    }

    /// Draws the statistics plots and says what was written.
    pub(super) fn finish(&self) -> Result<RunSummary, RunError> {
        let plots = io::plot_statistics(self.dir.join("stats.csv").as_path(), &self.dir)?;
        Ok(RunSummary {
            particle_frames: self.particle_frames,
            previews: self.previews,
            plots,
        })
    }
}

/// Writes a CSV table (atomically): `header`, then the rows.
fn write_csv_rows<T: Serialize>(path: &Path, header: &[String], rows: &[T]) -> Result<(), IoError> {
    write_atomic(path, |w| {
        let mut csv = csv::WriterBuilder::new().has_headers(false).from_writer(w);
        csv.write_record(header)?;
        for r in rows {
            csv.serialize(r)?;
        }
        csv.flush()
    })
}

/// Rows of a CSV written by the runner, `per_frame` for each frame up to and including frame
/// `last`.
fn read_rows<T: serde::de::DeserializeOwned>(
    path: &Path,
    last: u64,
    per_frame: usize,
) -> Result<Vec<T>, RunError> {
    let want = (last as usize + 1) * per_frame;
    let mut r = csv::Reader::from_path(path).map_err(|e| RunError::file(path, e))?;
    let rows: Vec<T> = r
        .deserialize()
        .take(want)
        .collect::<Result<_, _>>()
        .map_err(|e| RunError::file(path, e))?;
    if rows.len() != want {
        return Err(RunError::file(
            path,
            "has fewer rows than the checkpoint's frames",
        ));
    }
    Ok(rows)
}

/// `probe_samples.csv` opened for appending rows.
struct SampleWriter {
    path: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
}

impl SampleWriter {
    /// Opens `path` (written with its header) for appending.
    fn append(path: &Path) -> Result<Self, RunError> {
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| RunError::file(path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            file: std::io::BufWriter::new(file),
        })
    }

    /// Appends `rows` and flushes them to the file.
    fn write(&mut self, rows: &[Vec<f64>]) -> std::io::Result<()> {
        use std::io::Write;
        {
            let mut w = csv::WriterBuilder::new()
                .has_headers(false)
                .from_writer(&mut self.file);
            for r in rows {
                w.serialize(r).map_err(std::io::Error::other)?;
            }
            w.flush()?;
        }
        self.file.flush()
    }
}

/// The rows of `probe_samples.csv` up to the time `until` (a checkpoint's), for a resumed run;
/// later rows, written after the checkpoint, are dropped (and a row cut short by an interrupted
/// run with them).
fn read_samples(path: &Path, until: f64) -> Result<Vec<Vec<f64>>, RunError> {
    let mut r = csv::Reader::from_path(path).map_err(|e| RunError::file(path, e))?;
    let mut rows = Vec::new();
    for rec in r.deserialize::<Vec<f64>>() {
        let Ok(row) = rec else { break };
        if row.first().is_none_or(|&t| t > until + 1e-9) {
            break;
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The preview settings of the scene's `[output]`, with the tanks as grey boxes (returned apart
/// too: the bodies' boxes are added to them frame by frame).
fn preview_options(scene: &Scene) -> (PreviewOptions, Vec<OrientedBox>) {
    let view = match scene.output.preview_view {
        ViewKind::Front => View::Axis(ViewAxis::PosZ),
        ViewKind::Back => View::Axis(ViewAxis::NegZ),
        ViewKind::Side => View::Axis(ViewAxis::PosX),
        ViewKind::Top => View::Axis(ViewAxis::PosY),
        ViewKind::Oblique => View::Direction {
            forward: -Vector::new(1.0, 0.8, 1.4),
            up: Vector::Y,
        },
    };
    let color_by = match scene.output.preview_color {
        ColorKind::State => ColorBy::State,
        ColorKind::Speed => ColorBy::Speed { max: None },
    };
    let mut bounds: Option<(Vector, Vector)> = None;
    let mut boxes = Vec::new();
    for t in &scene.file.tank {
        let (lo, hi) = (
            Vector::new(t.min[0], t.min[1], t.min[2]),
            Vector::new(t.max[0], t.max[1], t.max[2]),
        );
        bounds = Some(match bounds {
            Some((a, b)) => (a.min(lo), b.max(hi)),
            None => (lo, hi),
        });
        let mut b = OrientedBox::new((lo + hi) * 0.5, (hi - lo) * 0.5, Rotation::IDENTITY);
        b.color = [150, 150, 150];
        boxes.push(b);
    }
    let options = PreviewOptions {
        width: scene.output.preview_size.0,
        height: scene.output.preview_size.1,
        view,
        bounds,
        splat: SplatSize::World(0.5 * scene.spacing()),
        color_by,
        boxes: boxes.clone(),
        ..PreviewOptions::default()
    };
    (options, boxes)
}

/// The bodies' colliders as boxes (their local bounding boxes) where Rapier has them now.
fn body_boxes(built: &BuiltScene) -> Vec<OrientedBox> {
    let mut out = Vec::new();
    for b in &built.bodies {
        for c in &b.colliders {
            let pose: Pose = *built.physics.colliders[c.handle].position();
            out.push(OrientedBox::new(
                pose.translation,
                c.half_extents,
                pose.rotation,
            ));
        }
    }
    out
}

/// Writes each body's colliders as one triangle mesh in the body's frame (`body_<name>.vtk`,
/// [`io::write_vtk_mesh`]); `bodies.csv` has the poses that place it.
fn write_body_meshes(out: &Path, built: &BuiltScene) -> Result<(), RunError> {
    for b in &built.bodies {
        let body_pose = b.initial_pose;
        let mut vertices: Vec<Vector> = Vec::new();
        let mut triangles: Vec<[u32; 3]> = Vec::new();
        for c in &b.colliders {
            let col = &built.physics.colliders[c.handle];
            let local = body_pose.inverse() * *col.position();
            let (v, idx) = match col.shape().as_typed_shape() {
                TypedShape::Cuboid(s) => s.to_trimesh(),
                TypedShape::Ball(s) => s.to_trimesh(16, 16),
                TypedShape::Capsule(s) => s.to_trimesh(16, 8),
                TypedShape::Cylinder(s) => s.to_trimesh(24),
                TypedShape::Cone(s) => s.to_trimesh(24),
                _ => continue,
            };
            let base = vertices.len() as u32;
            vertices.extend(v.into_iter().map(|p| local * p));
            triangles.extend(idx.into_iter().map(|t| t.map(|i| base + i)));
        }
        io::write_vtk_mesh(
            out.join(format!("body_{}.vtk", b.name)),
            &format!("sleepy-sph body {} (body frame)", b.name),
            &vertices,
            &triangles,
        )?;
    }
    Ok(())
}
