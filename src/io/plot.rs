//! The statistics table (CSV) and its line plots (PNG, drawn with `plotters`).

use super::preview::{PreviewImage, write_png};
use super::{IoError, write_atomic};
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// One row of the statistics table, usually one per output frame.
///
/// CSV columns, in this order: `time, dt, substeps, awake, intermediate, asleep, step_time_s,
/// density_error_mean, density_error_max, kinetic_energy`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StatsRow {
    /// Simulated time, s.
    pub time: f64,
    /// Last (or typical) time step, s.
    pub dt: f64,
    /// Substeps taken since the previous row.
    pub substeps: u32,
    /// Awake particles.
    pub awake: u64,
    /// Intermediate particles.
    pub intermediate: u64,
    /// Sleeping particles.
    pub asleep: u64,
    /// Wall time of the frame (or step) in seconds.
    pub step_time_s: f64,
    /// Mean relative density error, (ρ − ρ₀)/ρ₀.
    pub density_error_mean: f64,
    /// Largest relative density error.
    pub density_error_max: f64,
    /// Total kinetic energy of the fluid, J.
    pub kinetic_energy: f64,
}

impl StatsRow {
    /// The CSV header, which is also the field order.
    pub const COLUMNS: [&'static str; 10] = [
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
    ];

    /// `awake + intermediate + asleep`.
    pub fn particles(&self) -> u64 {
        self.awake + self.intermediate + self.asleep
    }

    /// Fraction of particles that are awake (NaN if there are none).
    pub fn awake_fraction(&self) -> f64 {
        self.awake as f64 / self.particles() as f64
    }
}

/// Writes the statistics table as CSV (atomically): a header row with [`StatsRow::COLUMNS`],
/// then one line per row.
pub fn write_stats_csv(path: impl AsRef<Path>, rows: &[StatsRow]) -> Result<(), IoError> {
    write_atomic(path, |w| {
        let mut csv = csv::WriterBuilder::new().has_headers(false).from_writer(w);
        csv.write_record(StatsRow::COLUMNS)?;
        for r in rows {
            csv.serialize(r)?;
        }
        csv.flush()
    })
}

/// Reads a statistics table written by [`write_stats_csv`] (columns are matched by header
/// name, so their order may differ and extra columns are ignored).
pub fn read_stats_csv(path: impl AsRef<Path>) -> Result<Vec<StatsRow>, IoError> {
    let path = path.as_ref();
    let file = File::open(path).map_err(|source| IoError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let mut rdr = csv::Reader::from_reader(BufReader::new(file));
    rdr.deserialize()
        .collect::<Result<Vec<StatsRow>, _>>()
        .map_err(|e| {
            let message = e.to_string();
            match e.into_kind() {
                csv::ErrorKind::Io(source) => IoError::Read {
                    path: path.to_path_buf(),
                    source,
                },
                _ => IoError::Parse {
                    path: path.to_path_buf(),
                    message,
                },
            }
        })
}

/// Where [`plot_statistics`] gets its table.
#[derive(Debug, Clone, Copy)]
pub enum StatsInput<'a> {
    /// A CSV file written by [`write_stats_csv`].
    Csv(&'a Path),
    /// Rows in memory.
    Rows(&'a [StatsRow]),
}

impl<'a> From<&'a Path> for StatsInput<'a> {
    fn from(p: &'a Path) -> Self {
        StatsInput::Csv(p)
    }
}

impl<'a> From<&'a PathBuf> for StatsInput<'a> {
    fn from(p: &'a PathBuf) -> Self {
        StatsInput::Csv(p)
    }
}

impl<'a> From<&'a str> for StatsInput<'a> {
    fn from(p: &'a str) -> Self {
        StatsInput::Csv(Path::new(p))
    }
}

impl<'a> From<&'a [StatsRow]> for StatsInput<'a> {
    fn from(r: &'a [StatsRow]) -> Self {
        StatsInput::Rows(r)
    }
}

impl<'a> From<&'a Vec<StatsRow>> for StatsInput<'a> {
    fn from(r: &'a Vec<StatsRow>) -> Self {
        StatsInput::Rows(r)
    }
}

/// Size of each plot, pixels.
const PLOT_SIZE: (u32, u32) = (800, 480);

/// Names of the files [`plot_statistics`] writes, in order.
pub const PLOT_FILES: [&str; 4] = [
    "awake_fraction.png",
    "step_time.png",
    "kinetic_energy.png",
    "density_error.png",
];

/// Draws the statistics table as 800×480 PNG line plots against simulated time, in `out_dir`
/// (which must exist), and returns their paths:
///
/// - `awake_fraction.png`: fractions of awake, intermediate and asleep particles;
/// - `step_time.png`: `step_time_s` in milliseconds;
/// - `kinetic_energy.png`: `kinetic_energy` in J;
/// - `density_error.png`: `density_error_mean` and `density_error_max`.
///
/// Text is set in the Hack font shipped by the `epaint_default_fonts` crate, so no system
/// fonts are needed. Non-finite values are left out of the lines.
pub fn plot_statistics<'a>(
    input: impl Into<StatsInput<'a>>,
    out_dir: impl AsRef<Path>,
) -> Result<Vec<PathBuf>, IoError> {
    let out_dir = out_dir.as_ref();
    let owned;
    let rows: &[StatsRow] = match input.into() {
        StatsInput::Rows(r) => r,
        StatsInput::Csv(p) => {
            owned = read_stats_csv(p)?;
            &owned
        }
    };
    let paths: Vec<PathBuf> = PLOT_FILES.iter().map(|f| out_dir.join(f)).collect();
    if rows.is_empty() {
        return Err(IoError::invalid(
            Some(&paths[0]),
            "the statistics table has no rows",
        ));
    }
    register_font().map_err(|m| IoError::Plot {
        path: paths[0].clone(),
        message: m,
    })?;

    let t: Vec<f64> = rows.iter().map(|r| r.time).collect();
    let frac = |f: fn(&StatsRow) -> u64| -> Vec<f64> {
        rows.iter()
            .map(|r| f(r) as f64 / r.particles() as f64)
            .collect()
    };
    let blue = RGBColor(20, 80, 230);
    let red = RGBColor(220, 30, 30);
    let black = RGBColor(0, 0, 0);
    let green = RGBColor(0, 130, 70);

    let specs: [PlotSpec; 4] = [
        PlotSpec {
            title: "Sleep states",
            y_desc: "fraction of particles",
            fixed_y: Some((0.0, 1.0)),
            series: vec![
                ("awake", blue, frac(|r| r.awake)),
                ("intermediate", red, frac(|r| r.intermediate)),
                ("asleep", black, frac(|r| r.asleep)),
            ],
        },
        PlotSpec {
            title: "Wall time per step",
            y_desc: "step time (ms)",
            fixed_y: None,
            series: vec![(
                "step time",
                blue,
                rows.iter().map(|r| r.step_time_s * 1e3).collect(),
            )],
        },
        PlotSpec {
            title: "Kinetic energy",
            y_desc: "kinetic energy (J)",
            fixed_y: None,
            series: vec![(
                "kinetic energy",
                green,
                rows.iter().map(|r| r.kinetic_energy).collect(),
            )],
        },
        PlotSpec {
            title: "Density error",
            y_desc: "relative density error",
            fixed_y: None,
            series: vec![
                (
                    "mean",
                    blue,
                    rows.iter().map(|r| r.density_error_mean).collect(),
                ),
                (
                    "max",
                    red,
                    rows.iter().map(|r| r.density_error_max).collect(),
                ),
            ],
        },
    ];

    for (spec, path) in specs.iter().zip(&paths) {
        let img = draw_plot(spec, &t).map_err(|message| IoError::Plot {
            path: path.clone(),
            message,
        })?;
        write_png(path, &img)?;
    }
    Ok(paths)
}

struct PlotSpec {
    title: &'static str,
    y_desc: &'static str,
    fixed_y: Option<(f64, f64)>,
    series: Vec<(&'static str, RGBColor, Vec<f64>)>,
}

/// Registers the bundled font as plotters' "sans-serif" family, once.
pub(super) fn register_font() -> Result<(), String> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::HACK_REGULAR,
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("the bundled font could not be loaded".to_string())
    }
}

/// A range that contains all finite `values`, padded by 5 %, never empty.
pub(super) fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= f64::EPSILON * hi.abs().max(lo.abs()) {
        let d = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
        return (lo - d, hi + d);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// Compact tick label.
pub(super) fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".to_string()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

fn draw_plot(spec: &PlotSpec, t: &[f64]) -> Result<PreviewImage, String> {
    let (w, h) = PLOT_SIZE;
    let mut buf = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let finite_t = || t.iter().copied().filter(|v| v.is_finite());
        let t0 = finite_t().fold(f64::INFINITY, f64::min);
        let t1 = finite_t().fold(f64::NEG_INFINITY, f64::max);
        let x = if t0 < t1 {
            (t0, t1)
        } else {
            padded_range(finite_t())
        };
        let y = spec
            .fixed_y
            .unwrap_or_else(|| padded_range(spec.series.iter().flat_map(|s| s.2.iter().copied())));
        let mut chart = ChartBuilder::on(&root)
            .caption(spec.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(80)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(spec.y_desc)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .bold_line_style(RGBColor(205, 205, 205))
            .light_line_style(RGBColor(238, 238, 238))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(|e| e.to_string())?;
        for (name, color, values) in &spec.series {
            let color = *color;
            let points = t
                .iter()
                .zip(values)
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .map(|(a, b)| (*a, *b));
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        if spec.series.len() > 1 {
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 14))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(PreviewImage::from_raw(w, h, buf))
}
