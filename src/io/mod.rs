//! Output of particle frames and run statistics: VTK and PLY files, PNG previews and plots.
//!
//! Everything here works on plain data ([`FrameData`], [`StatsRow`]) and knows nothing of the
//! solver's internals, so a caller copies what it wants to write into slices first.
//!
//! | writer | format |
//! | --- | --- |
//! | [`write_vtk`] | legacy VTK (`.vtk`), binary big-endian `POLYDATA`, one `VERTEX` cell per particle, point arrays `velocity` (`VECTORS`) and `id`, `density`, `pressure`, `state` (`FIELD`); read by ParaView, VisIt and splashsurf |
//! | [`write_vtk_mesh`] | legacy VTK (`.vtk`) `POLYDATA` of a triangle mesh (`POLYGONS`), e.g. a body's colliders |
//! | [`write_vtk_series`] | ParaView's `.vtk.series` JSON index that gives each file its simulated time |
//! | [`write_ply`] | binary little-endian PLY, `element vertex N` with `float x y z` (then optional scalars); read by splashsurf |
//! | [`write_preview_png`] | orthographic splat view ([`render_preview`]) as an RGB PNG |
//! | [`write_stats_csv`] | the statistics table as CSV with a header row |
//! | [`plot_statistics`] | PNG line plots of the statistics table |
//! | [`plot_scatter`] | a PNG scatter plot with labelled points (the trade-off study) |
//!
//! Every file is written through [`write_atomic`]: the bytes go to a temporary file in the same
//! directory, which is flushed, synced and renamed over the target only once complete, so an
//! interrupted run leaves either the old file or the new one, never half a file. Failures come
//! back as an [`IoError`] that names the path; nothing here panics on bad input or a bad path.
//!
//! ```no_run
//! use sleepy_sph::io::{FrameData, PreviewOptions, write_ply, write_preview_png, write_vtk};
//! use sleepy_sph::math::Vector;
//!
//! let ids = [0u32, 1];
//! let pos = [Vector::ZERO, Vector::new(0.1, 0.0, 0.0)];
//! let vel = [Vector::ZERO; 2];
//! let rho = [1000.0f32; 2];
//! let p = [0.0f32; 2];
//! let frame = FrameData::new(0.0, &ids, &pos, &vel, &rho, &p);
//! write_vtk("out/frame_0000.vtk", &frame)?;
//! write_ply("out/frame_0000.ply", &frame)?;
//! write_preview_png("out/frame_0000.png", &frame, &PreviewOptions::default())?;
//! # Ok::<(), sleepy_sph::io::IoError>(())
//! ```

mod atomic;
mod plot;
mod ply;
mod preview;
mod scatter;
mod vtk;

use crate::math::Vector;
use std::path::{Path, PathBuf};

pub use atomic::write_atomic;
pub use plot::{
    PLOT_FILES, StatsInput, StatsRow, plot_statistics, read_stats_csv, write_stats_csv,
};
pub use ply::{PlyOptions, write_ply, write_ply_with};
pub use preview::{
    ColorBy, OrientedBox, PreviewImage, PreviewOptions, Segment, SplatSize, StateColors, View,
    ViewAxis, encode_png, render_preview, speed_color, write_png, write_preview_png,
};
pub use scatter::{ScatterPoint, plot_scatter};
pub use vtk::{write_vtk, write_vtk_mesh, write_vtk_series};

/// Sleep state code of an awake particle in [`FrameData::states`].
pub const STATE_AWAKE: u8 = 0;
/// Sleep state code of an intermediate particle in [`FrameData::states`].
pub const STATE_INTERMEDIATE: u8 = 1;
/// Sleep state code of a sleeping particle in [`FrameData::states`].
pub const STATE_ASLEEP: u8 = 2;

/// One frame of particle data, borrowed from the caller.
///
/// All slices are indexed by particle and must have the same length (checked by
/// [`FrameData::validate`], which every writer calls first).
#[derive(Debug, Clone, Copy)]
pub struct FrameData<'a> {
    /// Simulated time of the frame, in seconds.
    pub time: f64,
    /// Stable particle ids.
    pub ids: &'a [u32],
    /// Positions, m.
    pub positions: &'a [Vector],
    /// Velocities, m/s.
    pub velocities: &'a [Vector],
    /// Densities, kg/m³.
    pub densities: &'a [f32],
    /// Pressures, Pa.
    pub pressures: &'a [f32],
    /// Sleep states, if known: [`STATE_AWAKE`] (0), [`STATE_INTERMEDIATE`] (1) or
    /// [`STATE_ASLEEP`] (2).
    pub states: Option<&'a [u8]>,
}

impl<'a> FrameData<'a> {
    /// A frame without sleep states.
    pub fn new(
        time: f64,
        ids: &'a [u32],
        positions: &'a [Vector],
        velocities: &'a [Vector],
        densities: &'a [f32],
        pressures: &'a [f32],
    ) -> Self {
        Self {
            time,
            ids,
            positions,
            velocities,
            densities,
            pressures,
            states: None,
        }
    }

    /// The same frame with sleep states.
    pub fn with_states(mut self, states: &'a [u8]) -> Self {
        self.states = Some(states);
        self
    }

    /// Number of particles (the length of [`FrameData::positions`]).
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the frame has no particles.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Checks that all arrays have one entry per particle and that the time is finite.
    pub fn validate(&self) -> Result<(), IoError> {
        let n = self.positions.len();
        let check = |name: &str, len: usize| {
            if len == n {
                Ok(())
            } else {
                Err(IoError::invalid(
                    None,
                    format!("{name} has {len} entries but there are {n} positions"),
                ))
            }
        };
        check("ids", self.ids.len())?;
        check("velocities", self.velocities.len())?;
        check("densities", self.densities.len())?;
        check("pressures", self.pressures.len())?;
        if let Some(s) = self.states {
            check("states", s.len())?;
        }
        if !self.time.is_finite() {
            return Err(IoError::invalid(
                None,
                format!("time {} is not finite", self.time),
            ));
        }
        Ok(())
    }
}

/// What can go wrong in this module. Every variant tied to a file names it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// Creating, writing, syncing or renaming a file failed (missing or unwritable directory,
    /// full disk, …), or an encoder reported an error while writing it.
    #[error("cannot write {}: {source}", .path.display())]
    Write {
        /// The file that was to be written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Opening or reading a file failed.
    #[error("cannot read {}: {source}", .path.display())]
    Read {
        /// The file that was to be read.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its contents are not what was expected.
    #[error("cannot parse {}: {message}", .path.display())]
    Parse {
        /// The file that was read.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// Drawing a plot failed.
    #[error("cannot draw {}: {message}", .path.display())]
    Plot {
        /// The plot file that was to be written.
        path: PathBuf,
        /// What the plotting library reported.
        message: String,
    },
    /// The data or options handed in are unusable (arrays of different lengths, zero image
    /// size, non-finite values where finite ones are needed, no rows to plot, …).
    #[error("{}invalid input: {message}", path_prefix(.path.as_deref()))]
    Invalid {
        /// The file that was to be written, if the call writes one.
        path: Option<PathBuf>,
        /// What was wrong.
        message: String,
    },
}

fn path_prefix(path: Option<&Path>) -> String {
    match path {
        Some(p) => format!("{}: ", p.display()),
        None => String::new(),
    }
}

impl IoError {
    /// The file this error is about, if any.
    pub fn path(&self) -> Option<&Path> {
        match self {
            IoError::Write { path, .. }
            | IoError::Read { path, .. }
            | IoError::Parse { path, .. }
            | IoError::Plot { path, .. } => Some(path),
            IoError::Invalid { path, .. } => path.as_deref(),
        }
    }

    pub(crate) fn invalid(path: Option<&Path>, message: impl Into<String>) -> Self {
        IoError::Invalid {
            path: path.map(Path::to_path_buf),
            message: message.into(),
        }
    }

    /// Attaches `path` to an [`IoError::Invalid`] that has none.
    pub(crate) fn at(self, p: &Path) -> Self {
        match self {
            IoError::Invalid {
                path: None,
                message,
            } => IoError::Invalid {
                path: Some(p.to_path_buf()),
                message,
            },
            e => e,
        }
    }
}
