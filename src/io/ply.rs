//! Binary PLY point clouds, the particle input that splashsurf reads.

use super::{FrameData, IoError, write_atomic};
use std::io::{self, Write};
use std::path::Path;

/// Which per-particle properties [`write_ply_with`] writes after `x y z`.
///
/// splashsurf reads only the `float` properties `x`, `y` and `z` of the `vertex` element and
/// skips the rest, so extra properties are harmless to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlyOptions {
    /// `float vx vy vz`.
    pub velocity: bool,
    /// `uint id`.
    pub id: bool,
    /// `float density`.
    pub density: bool,
    /// `float pressure`.
    pub pressure: bool,
    /// `uchar state` (written only if the frame has states).
    pub state: bool,
}

impl Default for PlyOptions {
    /// Every property.
    fn default() -> Self {
        Self {
            velocity: true,
            id: true,
            density: true,
            pressure: true,
            state: true,
        }
    }
}

impl PlyOptions {
    /// Only `x y z`: the plainest form, for tools that accept nothing else.
    pub fn positions_only() -> Self {
        Self {
            velocity: false,
            id: false,
            density: false,
            pressure: false,
            state: false,
        }
    }
}

/// Writes a frame as a binary little-endian PLY file with every property of
/// [`PlyOptions::default`]; see [`write_ply_with`].
pub fn write_ply(path: impl AsRef<Path>, frame: &FrameData) -> Result<(), IoError> {
    write_ply_with(path, frame, &PlyOptions::default())
}

/// Writes a frame as a binary little-endian PLY file: one `vertex` element per particle with
/// `property float x`, `y`, `z`, then the properties chosen in `options`, in this order:
/// `float vx vy vz`, `uint id`, `float density`, `float pressure`, `uchar state`.
/// The header carries a `comment time=…` line with the frame's simulated time.
pub fn write_ply_with(
    path: impl AsRef<Path>,
    frame: &FrameData,
    options: &PlyOptions,
) -> Result<(), IoError> {
    let path = path.as_ref();
    frame.validate().map_err(|e| e.at(path))?;
    write_atomic(path, |w| write_ply_body(w, frame, options))
}

fn write_ply_body(w: &mut dyn Write, frame: &FrameData, o: &PlyOptions) -> io::Result<()> {
    let states = frame.states.filter(|_| o.state);
    let mut header = String::from("ply\nformat binary_little_endian 1.0\n");
    header.push_str("comment written by sleepy-sph\n");
    header.push_str(&format!("comment time={:e}\n", frame.time));
    header.push_str(&format!("element vertex {}\n", frame.len()));
    header.push_str("property float x\nproperty float y\nproperty float z\n");
    if o.velocity {
        header.push_str("property float vx\nproperty float vy\nproperty float vz\n");
    }
    if o.id {
        header.push_str("property uint id\n");
    }
    if o.density {
        header.push_str("property float density\n");
    }
    if o.pressure {
        header.push_str("property float pressure\n");
    }
    if states.is_some() {
        header.push_str("property uchar state\n");
    }
    header.push_str("end_header\n");
    w.write_all(header.as_bytes())?;

    let mut rec = Vec::with_capacity(37);
    for i in 0..frame.len() {
        rec.clear();
        let p = frame.positions[i];
        for c in [p.x, p.y, p.z] {
            rec.extend_from_slice(&c.to_le_bytes());
        }
        if o.velocity {
            let v = frame.velocities[i];
            for c in [v.x, v.y, v.z] {
                rec.extend_from_slice(&c.to_le_bytes());
            }
        }
        if o.id {
            rec.extend_from_slice(&frame.ids[i].to_le_bytes());
        }
        if o.density {
            rec.extend_from_slice(&frame.densities[i].to_le_bytes());
        }
        if o.pressure {
            rec.extend_from_slice(&frame.pressures[i].to_le_bytes());
        }
        if let Some(s) = states {
            rec.push(s[i]);
        }
        w.write_all(&rec)?;
    }
    Ok(())
}
