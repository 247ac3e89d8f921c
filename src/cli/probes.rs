//! Probe values, emitters and drains of a running scene.

use sleepy_sph::FluidWorld;
use sleepy_sph::math::Vector;
use sleepy_sph::probes::{Probe, ProbeSampler, ProbeValue};
use sleepy_sph::scene::schema::{DrainSpec, EmitterSpec, ProbeKind};
use sleepy_sph::scene::{BuiltScene, Scene};

fn v3(a: [f32; 3]) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

/// Where a scene probe's values come from.
enum Source {
    /// Reading `i` of the library sampler (height and pressure probes).
    Sampler(usize),
    /// A body's pose and velocity, by name.
    Body(String),
}

/// The probes of a scene, measured with [`sleepy_sph::probes`]: height probes read
/// [`sleepy_sph::probes::water_height`] over the floor of the tank under the column, pressure
/// probes [`sleepy_sph::probes::pressure_at`] (0 gauge pressure where the point is dry), body
/// probes the body's position and velocity.
pub struct SceneProbes {
    sampler: ProbeSampler,
    sources: Vec<Source>,
    readings: Vec<ProbeValue>,
    columns: Vec<String>,
    /// Per column: whether `probes.csv` gets its interval maximum (heights and pressures).
    has_max: Vec<bool>,
}

/// y of the floor under the column `(x, z)`: the highest floor of the tanks whose footprint
/// holds the column, 0 where no tank does.
fn floor_under(scene: &Scene, x: f32, z: f32) -> f32 {
    scene
        .file
        .tank
        .iter()
        .filter(|t| x >= t.min[0] && x <= t.max[0] && z >= t.min[2] && z <= t.max[2])
        .map(|t| t.min[1])
        .fold(None, |a: Option<f32>, y| Some(a.map_or(y, |a| a.max(y))))
        .unwrap_or(0.0)
}

impl SceneProbes {
    /// The scene's probes, in file order.
    pub fn new(scene: &Scene) -> Self {
        let mut probes = Vec::new();
        let mut sources = Vec::new();
        let mut columns = Vec::new();
        let mut has_max = Vec::new();
        for (i, p) in scene.file.probe.iter().enumerate() {
            let base = p.name.clone().unwrap_or_else(|| match p.kind {
                ProbeKind::Height => format!("height{i}"),
                ProbeKind::Pressure => format!("pressure{i}"),
                ProbeKind::Body => p.body.clone().unwrap_or_default(),
            });
            match p.kind {
                ProbeKind::Height => {
                    let (x, z) = (p.x.unwrap_or(0.0), p.z.unwrap_or(0.0));
                    sources.push(Source::Sampler(probes.len()));
                    probes.push(Probe::Height {
                        x,
                        z,
                        floor: floor_under(scene, x, z),
                    });
                    columns.push(format!("{base}_height_m"));
                    has_max.push(true);
                }
                ProbeKind::Pressure => {
                    sources.push(Source::Sampler(probes.len()));
                    probes.push(Probe::Pressure {
                        point: v3(p.point.unwrap_or([0.0; 3])),
                    });
                    columns.push(format!("{base}_pressure_pa"));
                    has_max.push(true);
                }
                ProbeKind::Body => {
                    sources.push(Source::Body(p.body.clone().unwrap_or_default()));
                    for c in ["x", "y", "z", "vx", "vy", "vz"] {
                        columns.push(format!("{base}_{c}"));
                        has_max.push(false);
                    }
                }
            }
        }
        Self {
            sampler: ProbeSampler::new(probes),
            sources,
            readings: Vec::new(),
            columns,
            has_max,
        }
    }

    /// Whether the scene has no probes.
    pub fn is_empty(&self) -> bool {
        self.columns.is_empty()
    }

    /// The value columns, after `time`.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Header of `probes.csv`: `time`, then each value column, followed by its `_max` column
    /// (the maximum over the frame's interval) for heights and pressures when `with_max`.
    pub fn frame_header(&self, with_max: bool) -> Vec<String> {
        let mut h = vec!["time".to_string()];
        for (c, &m) in self.columns.iter().zip(&self.has_max) {
            h.push(c.clone());
            if with_max && m {
                h.push(format!("{c}_max"));
            }
        }
        h
    }

    /// A `probes.csv` row: `time`, the values, and after each height and pressure its maximum
    /// in `max` when `max` is given.
    pub fn frame_row(&self, time: f64, values: &[f64], max: Option<&[f64]>) -> Vec<f64> {
        let mut row = vec![time];
        for (k, (&v, &m)) in values.iter().zip(&self.has_max).enumerate() {
            row.push(v);
            if let (Some(max), true) = (max, m) {
                row.push(max[k]);
            }
        }
        row
    }

    /// The probe values in [`SceneProbes::columns`] order, into `out` (cleared first): one
    /// pass over the particles for all height and pressure probes.
    pub fn values(&mut self, built: &BuiltScene, out: &mut Vec<f64>) {
        out.clear();
        self.sampler.sample(&built.fluid, &mut self.readings);
        for s in &self.sources {
            match s {
                Source::Sampler(i) => out.push(match self.readings[*i] {
                    ProbeValue::Height(h) => h as f64,
                    // a dry pressure probe reads the atmosphere: 0 gauge pressure
                    ProbeValue::Pressure(p) => p.unwrap_or(0.0) as f64,
                    ProbeValue::Velocity(_) => unreachable!("the scene has no velocity probes"),
                }),
                Source::Body(name) => match built.bodies.iter().find(|b| &b.name == name) {
                    Some(b) => {
                        let rb = &built.physics.bodies[b.handle];
                        let (t, v) = (rb.translation(), rb.linvel());
                        out.extend([t.x, t.y, t.z, v.x, v.y, v.z].map(|c| c as f64));
                    }
                    None => out.extend([f64::NAN; 6]),
                },
            }
        }
    }
}

/// Running maximum of the probe values over an output interval.
#[derive(Debug, Clone, Default)]
pub struct IntervalMax {
    max: Vec<f64>,
}

impl IntervalMax {
    /// Starts a new interval.
    pub fn reset(&mut self) {
        self.max.clear();
    }

    /// Takes `values` into the interval's maximum.
    pub fn add(&mut self, values: &[f64]) {
        if self.max.len() != values.len() {
            self.max = values.to_vec();
        } else {
            for (m, &v) in self.max.iter_mut().zip(values) {
                // NaN (a missing body) stays NaN
                *m = if v.is_nan() || m.is_nan() {
                    f64::NAN
                } else {
                    m.max(v)
                };
            }
        }
    }

    /// The maximum so far.
    pub fn get(&self) -> &[f64] {
        &self.max
    }
}

/// The first probe sample time after `t` at `rate` samples per second (sample `j` is at
/// `j / rate`); a time within 1e-4 of an interval before a sample counts as that sample.
pub fn next_sample_time(t: f64, rate: f64) -> f64 {
    ((t * rate + 1e-4).floor() + 1.0) / rate
}

/// Whether the clock at `t` has reached the sample at `at` (within 1e-4 of an interval).
pub fn reached_sample(t: f64, at: f64, rate: f64) -> bool {
    t >= at - 1e-4 / rate
}

/// `probe_samples.csv` opened for appending rows.
pub struct SampleWriter {
    file: std::io::BufWriter<std::fs::File>,
}

impl SampleWriter {
    /// Opens `path` (written with its header) for appending.
    pub fn append(path: &std::path::Path) -> Result<Self, String> {
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Self {
            file: std::io::BufWriter::new(file),
        })
    }

    /// Appends `rows` and flushes them to the file.
    pub fn write(&mut self, rows: &[Vec<f64>]) -> std::io::Result<()> {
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
pub fn read_samples(path: &std::path::Path, until: f64) -> Result<Vec<Vec<f64>>, String> {
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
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

/// State of one emitter: the fluid's travel since the last layer.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct EmitterState {
    travelled: f64,
    disc: Vec<Vector>,
}

/// Points of a disc of `radius` on a square lattice of `spacing`, in the plane normal to `dir`.
fn disc_points(dir: Vector, radius: f32, spacing: f32) -> Vec<Vector> {
    let d = dir.normalize();
    let a = if d.x.abs() < 0.9 {
        Vector::X
    } else {
        Vector::Y
    };
    let u = d.cross(a).normalize();
    let w = d.cross(u);
    let n = (radius / spacing).ceil() as i32;
    let mut pts = Vec::new();
    for j in -n..=n {
        for i in -n..=n {
            let (x, y) = (i as f32 * spacing, j as f32 * spacing);
            if x * x + y * y <= radius * radius {
                pts.push(u * x + w * y);
            }
        }
    }
    pts
}

/// Adds the layers of fluid the emitters let out over `[t, t + dt)`: each emitter adds a disc of
/// particles whenever the previously emitted layer has moved one spacing, placed where that
/// layer's travel puts it. Returns the number of particles added.
pub fn emit(
    world: &mut FluidWorld,
    emitters: &[EmitterSpec],
    states: &mut [EmitterState],
    duration: f64,
    t: f64,
    dt: f64,
) -> sleepy_sph::SphResult<usize> {
    let s = world.fluid_params().spacing;
    let mut added = 0;
    for (e, st) in emitters.iter().zip(states.iter_mut()) {
        let start = e.start.unwrap_or(0.0);
        let stop = e.stop.unwrap_or(duration);
        let a = t.max(start);
        let b = (t + dt).min(stop);
        if b <= a {
            continue;
        }
        let v = v3(e.velocity);
        let speed = v.length() as f64;
        if st.disc.is_empty() {
            st.disc = disc_points(v, e.radius, s);
            // the first layer leaves at the start
            st.travelled = s as f64;
        }
        st.travelled += speed * (b - a);
        let dir = v.normalize();
        let mut points = Vec::new();
        while st.travelled >= s as f64 {
            st.travelled -= s as f64;
            // this layer has already moved `travelled` beyond the nozzle
            let offset = dir * st.travelled as f32;
            let c = v3(e.position) + offset;
            points.extend(st.disc.iter().map(|p| c + *p));
        }
        if !points.is_empty() {
            world.add_particles(&points, |_| v)?;
            added += points.len();
        }
    }
    Ok(added)
}

/// Removes the fluid inside the drains; returns how many particles went.
pub fn drain(world: &mut FluidWorld, drains: &[DrainSpec]) -> sleepy_sph::SphResult<usize> {
    if drains.is_empty() {
        return Ok(0);
    }
    let ids: Vec<u32> = world
        .particles()
        .filter(|p| {
            drains.iter().any(|d| {
                let (lo, hi) = (v3(d.min), v3(d.max));
                p.position.cmpge(lo).all() && p.position.cmple(hi).all()
            })
        })
        .map(|p| p.id)
        .collect();
    if !ids.is_empty() {
        world.remove_particles(&ids)?;
    }
    Ok(ids.len())
}
