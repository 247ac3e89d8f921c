//! The scene's probes (`[[probe]]`), measured with [`crate::probes`]: height probes read
//! [`crate::probes::water_height`] over the floor of the tank under the column, pressure probes
//! [`crate::probes::pressure_at`] (0 gauge pressure where the point is dry), body probes the
//! body's position and velocity.

use super::schema::ProbeKind;
use super::{BuiltScene, Scene, v3};
use crate::probes::{Probe, ProbeSampler, ProbeValue};

/// Where a scene probe's values come from.
#[derive(Debug, Clone)]
enum Source {
    /// Reading `i` of the library sampler (height and pressure probes).
    Sampler(usize),
    /// A body's pose and velocity, by name.
    Body(String),
}

/// The probes of a scene, in file order, with their value columns.
#[derive(Debug, Clone)]
pub(crate) struct SceneProbes {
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
    pub(crate) fn new(scene: &Scene) -> Self {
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
    pub(crate) fn is_empty(&self) -> bool {
        self.columns.is_empty()
    }

    /// The value columns (`<name>_height_m`, `<name>_pressure_pa`, `<body>_x` ... `<body>_vz`).
    pub(crate) fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Header of `probes.csv`: `time`, then each value column, followed by its `_max` column
    /// (the maximum over the frame's interval) for heights and pressures when `with_max`.
    pub(crate) fn frame_header(&self, with_max: bool) -> Vec<String> {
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
    pub(crate) fn frame_row(&self, time: f64, values: &[f64], max: Option<&[f64]>) -> Vec<f64> {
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
    /// pass over the particles for all height and pressure probes. A body probe of a body that
    /// is not there reads NaN.
    pub(crate) fn values(&mut self, built: &BuiltScene, out: &mut Vec<f64>) {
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
                        // in the scene's coordinates (relative to `solver.origin`)
                        let t = built.fluid.point_to_local(rb.translation());
                        let v = rb.linvel();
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
pub(crate) struct IntervalMax {
    max: Vec<f64>,
}

impl IntervalMax {
    /// Starts a new interval.
    pub(crate) fn reset(&mut self) {
        self.max.clear();
    }

    /// Takes `values` into the interval's maximum.
    pub(crate) fn add(&mut self, values: &[f64]) {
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
    pub(crate) fn get(&self) -> &[f64] {
        &self.max
    }
}

/// The first probe sample time after `t` at `rate` samples per second (sample `j` is at
/// `j / rate`); a time within 1e-4 of an interval before a sample counts as that sample.
pub(crate) fn next_sample_time(t: f64, rate: f64) -> f64 {
    ((t * rate + 1e-4).floor() + 1.0) / rate
}

/// Whether the clock at `t` has reached the sample at `at` (within 1e-4 of an interval).
pub(crate) fn reached_sample(t: f64, at: f64, rate: f64) -> bool {
    t >= at - 1e-4 / rate
}
