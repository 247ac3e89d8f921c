//! Orthographic splat previews of a frame, as RGB images and PNG files.

use super::{FrameData, IoError, STATE_ASLEEP, STATE_AWAKE, STATE_INTERMEDIATE, write_atomic};
use crate::math::{Rotation, Vector};
use std::io::{self, Write};
use std::path::Path;

/// Largest accepted image side, in pixels.
const MAX_SIDE: u32 = 16384;

/// A view along a coordinate axis. `PosZ` puts the camera on the +z side looking towards −z.
///
/// | view | screen right | screen up |
/// | --- | --- | --- |
/// | `PosZ` (front) | +x | +y |
/// | `NegZ` (back) | −x | +y |
/// | `PosX` (side) | −z | +y |
/// | `NegX` (side) | +z | +y |
/// | `PosY` (top) | +x | −z |
/// | `NegY` (bottom) | +x | +z |
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ViewAxis {
    /// Camera on the +x side, looking along −x.
    PosX,
    /// Camera on the −x side, looking along +x.
    NegX,
    /// Camera above (+y side), looking down along −y.
    PosY,
    /// Camera below (−y side), looking up along +y.
    NegY,
    /// Camera on the +z side, looking along −z (the default front view: x right, y up).
    #[default]
    PosZ,
    /// Camera on the −z side, looking along +z.
    NegZ,
}

/// Where the orthographic camera looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum View {
    /// Along a coordinate axis; see [`ViewAxis`].
    Axis(ViewAxis),
    /// Along `forward` (from the camera into the scene), with `up` projected to the screen's
    /// up direction. Neither may be zero and they must not be parallel.
    Direction {
        /// Viewing direction.
        forward: Vector,
        /// Approximate screen-up direction.
        up: Vector,
    },
}

impl Default for View {
    fn default() -> Self {
        View::Axis(ViewAxis::PosZ)
    }
}

impl View {
    /// Orthonormal camera basis `(right, up, forward)`.
    fn basis(&self) -> Result<(Vector, Vector, Vector), IoError> {
        let x = Vector::X;
        let y = Vector::Y;
        let z = Vector::Z;
        Ok(match *self {
            View::Axis(ViewAxis::PosZ) => (x, y, -z),
            View::Axis(ViewAxis::NegZ) => (-x, y, z),
            View::Axis(ViewAxis::PosX) => (-z, y, -x),
            View::Axis(ViewAxis::NegX) => (z, y, x),
            View::Axis(ViewAxis::PosY) => (x, -z, -y),
            View::Axis(ViewAxis::NegY) => (x, z, y),
            View::Direction { forward, up } => {
                let f = forward.normalize_or_zero();
                let r = f.cross(up).normalize_or_zero();
                if f == Vector::ZERO || r == Vector::ZERO || !f.is_finite() || !r.is_finite() {
                    return Err(IoError::invalid(
                        None,
                        "view direction and up must be finite, non-zero and not parallel",
                    ));
                }
                (r, r.cross(f), f)
            }
        })
    }
}

/// Size of the particle discs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SplatSize {
    /// Radius in pixels, whatever the zoom.
    Pixels(f32),
    /// Radius in metres (e.g. half the particle spacing), scaled with the zoom.
    World(f32),
}

impl Default for SplatSize {
    fn default() -> Self {
        SplatSize::Pixels(2.5)
    }
}

/// How particles are coloured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ColorBy {
    /// By sleep state with [`PreviewOptions::state_colors`] (as in Fig. 2 of Nie, Chen & Xiang
    /// 2014: awake blue, intermediate red, asleep black). A frame without states is drawn
    /// as all awake.
    #[default]
    State,
    /// By speed through [`speed_color`], from 0 to `max` m/s (`None`: the frame's largest
    /// speed).
    Speed {
        /// Speed mapped to the top of the colour map.
        max: Option<f32>,
    },
}

/// Colours of the sleep states, RGB.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateColors {
    /// State 0.
    pub awake: [u8; 3],
    /// State 1.
    pub intermediate: [u8; 3],
    /// State 2.
    pub asleep: [u8; 3],
    /// Any other state code.
    pub other: [u8; 3],
}

impl Default for StateColors {
    /// Blue, red, black (and grey for unknown codes).
    fn default() -> Self {
        Self {
            awake: [20, 80, 230],
            intermediate: [220, 30, 30],
            asleep: [0, 0, 0],
            other: [150, 150, 150],
        }
    }
}

impl StateColors {
    /// The colour of a state code.
    pub fn color(&self, state: u8) -> [u8; 3] {
        match state {
            STATE_AWAKE => self.awake,
            STATE_INTERMEDIATE => self.intermediate,
            STATE_ASLEEP => self.asleep,
            _ => self.other,
        }
    }
}

/// An oriented box (a rigid body), drawn as its 12 edges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedBox {
    /// Centre, m.
    pub center: Vector,
    /// Half extents along the box's own axes, m.
    pub half_extents: Vector,
    /// Orientation of the box's axes.
    pub rotation: Rotation,
    /// Outline colour, RGB.
    pub color: [u8; 3],
}

impl OrientedBox {
    /// A box with the default outline colour (dark green).
    pub fn new(center: Vector, half_extents: Vector, rotation: Rotation) -> Self {
        Self {
            center,
            half_extents,
            rotation,
            color: [0, 130, 70],
        }
    }

    /// The 8 corners; corner `i` has sign `+` on axis `k` iff bit `k` of `i` is set.
    pub fn corners(&self) -> [Vector; 8] {
        std::array::from_fn(|i| {
            let s = Vector::new(
                if i & 1 != 0 { 1.0 } else { -1.0 },
                if i & 2 != 0 { 1.0 } else { -1.0 },
                if i & 4 != 0 { 1.0 } else { -1.0 },
            );
            self.center + self.rotation * (s * self.half_extents)
        })
    }
}

/// A line segment drawn over the particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// One end, m.
    pub a: Vector,
    /// Other end, m.
    pub b: Vector,
    /// Colour, RGB.
    pub color: [u8; 3],
}

/// How [`render_preview`] draws a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PreviewOptions {
    /// Image width, pixels (1 ..= 16384).
    pub width: u32,
    /// Image height, pixels (1 ..= 16384).
    pub height: u32,
    /// Camera direction.
    pub view: View,
    /// World-space box `(min, max)` to frame; `None` frames the particles, boxes and segments.
    /// The box's projection is fitted into the image with uniform scale, centred.
    pub bounds: Option<(Vector, Vector)>,
    /// Free border around the framed region, pixels.
    pub margin_px: u32,
    /// Particle disc size.
    pub splat: SplatSize,
    /// Particle colouring.
    pub color_by: ColorBy,
    /// Colours for [`ColorBy::State`].
    pub state_colors: StateColors,
    /// Background colour, RGB.
    pub background: [u8; 3],
    /// Rigid bodies, drawn as outlines over the particles.
    pub boxes: Vec<OrientedBox>,
    /// Extra segments, drawn over the particles.
    pub segments: Vec<Segment>,
    /// Width of outlines and segments, pixels (at least 1).
    pub line_width_px: u32,
}

impl Default for PreviewOptions {
    /// 800×600, front view ([`ViewAxis::PosZ`]), automatic bounds, 16 px margin, 2.5 px discs
    /// coloured by state on a near-white background, no shapes, 1 px lines.
    fn default() -> Self {
        Self {
            width: 800,
            height: 600,
            view: View::default(),
            bounds: None,
            margin_px: 16,
            splat: SplatSize::default(),
            color_by: ColorBy::default(),
            state_colors: StateColors::default(),
            background: [250, 250, 250],
            boxes: Vec::new(),
            segments: Vec::new(),
            line_width_px: 1,
        }
    }
}

/// An 8-bit RGB image, rows from top to bottom.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PreviewImage {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl PreviewImage {
    /// An image filled with `color`.
    pub fn new(width: u32, height: u32, color: [u8; 3]) -> Self {
        let n = width as usize * height as usize;
        let mut data = Vec::with_capacity(3 * n);
        for _ in 0..n {
            data.extend_from_slice(&color);
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// Wraps raw RGB bytes; `data.len()` must be `3 * width * height`.
    pub(crate) fn from_raw(width: u32, height: u32, data: Vec<u8>) -> Self {
        debug_assert_eq!(data.len(), 3 * width as usize * height as usize);
        Self {
            width,
            height,
            data,
        }
    }

    /// Width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixel at column `x`, row `y` (0 is the top row), or `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Some([self.data[i], self.data[i + 1], self.data[i + 2]])
    }

    /// Raw RGB bytes, `3 * width * height`, row-major.
    pub fn as_raw(&self) -> &[u8] {
        &self.data
    }

    /// The raw RGB bytes.
    pub fn into_raw(self) -> Vec<u8> {
        self.data
    }

    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u64) < self.width as u64 && (y as u64) < self.height as u64 {
            let i = 3 * (y as usize * self.width as usize + x as usize);
            self.data[i..i + 3].copy_from_slice(&c);
        }
    }

    fn disc(&mut self, cx: f32, cy: f32, r: f32, c: [u8; 3]) {
        if r < 0.75 {
            self.put(cx.floor() as i64, cy.floor() as i64, c);
            return;
        }
        let (w, h) = (self.width as f32, self.height as f32);
        if cx + r < 0.0 || cy + r < 0.0 || cx - r > w || cy - r > h {
            return;
        }
        let y0 = (cy - r).floor().max(0.0) as i64;
        let y1 = (cy + r).ceil().min(h) as i64;
        let x0 = (cx - r).floor().max(0.0) as i64;
        let x1 = (cx + r).ceil().min(w) as i64;
        let r2 = r * r;
        for y in y0..y1 {
            let dy = y as f32 + 0.5 - cy;
            for x in x0..x1 {
                let dx = x as f32 + 0.5 - cx;
                if dx * dx + dy * dy <= r2 {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// A line from `a` to `b` in pixel coordinates, with a square brush of side `width`.
    fn line(&mut self, a: [f32; 2], b: [f32; 2], width: u32, c: [u8; 3]) {
        let pad = width as f32 + 1.0;
        let Some((a, b)) = clip(
            a,
            b,
            [-pad, -pad],
            [self.width as f32 + pad, self.height as f32 + pad],
        ) else {
            return;
        };
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let steps = dx.abs().max(dy.abs()).ceil().max(1.0) as u32;
        let off = (width as i64 - 1) / 2;
        for s in 0..=steps {
            let t = s as f32 / steps as f32;
            let x = (a[0] + t * dx).floor() as i64 - off;
            let y = (a[1] + t * dy).floor() as i64 - off;
            for j in 0..width as i64 {
                for i in 0..width as i64 {
                    self.put(x + i, y + j, c);
                }
            }
        }
    }
}

/// Liang–Barsky clipping of a segment to an axis-aligned rectangle.
fn clip(a: [f32; 2], b: [f32; 2], lo: [f32; 2], hi: [f32; 2]) -> Option<([f32; 2], [f32; 2])> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for k in 0..2 {
        for (p, q) in [(-d[k], a[k] - lo[k]), (d[k], hi[k] - a[k])] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
    }
    (t0 <= t1).then(|| {
        (
            [a[0] + t0 * d[0], a[1] + t0 * d[1]],
            [a[0] + t1 * d[0], a[1] + t1 * d[1]],
        )
    })
}

/// Maps `t` in `[0, 1]` (clamped; NaN counts as 0) to a viridis-like colour map: dark violet,
/// blue, green, yellow.
pub fn speed_color(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 9] = [
        [68.0, 1.0, 84.0],
        [71.0, 44.0, 122.0],
        [59.0, 81.0, 139.0],
        [44.0, 113.0, 142.0],
        [33.0, 144.0, 141.0],
        [39.0, 173.0, 129.0],
        [92.0, 200.0, 99.0],
        [170.0, 220.0, 50.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (STOPS.len() - 1) as f32;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    std::array::from_fn(|k| (a[k] + f * (b[k] - a[k])).round() as u8)
}

/// Screen mapping: world point to pixel coordinates (x right, y down).
struct Camera {
    right: Vector,
    up: Vector,
    forward: Vector,
    center: [f32; 2],
    scale: f32,
    half: [f32; 2],
}

impl Camera {
    fn project(&self, p: Vector) -> [f32; 2] {
        let u = p.dot(self.right) - self.center[0];
        let v = p.dot(self.up) - self.center[1];
        [self.half[0] + u * self.scale, self.half[1] - v * self.scale]
    }
}

/// Draws a frame as seen by an orthographic camera: particles as discs, farthest first
/// (painter's order), then the outlines of [`PreviewOptions::boxes`] and the
/// [`PreviewOptions::segments`] on top. Particles with non-finite positions are skipped.
pub fn render_preview(frame: &FrameData, opts: &PreviewOptions) -> Result<PreviewImage, IoError> {
    frame.validate()?;
    if opts.width == 0 || opts.height == 0 || opts.width > MAX_SIDE || opts.height > MAX_SIDE {
        return Err(IoError::invalid(
            None,
            format!(
                "image size {}x{} is outside 1..={MAX_SIDE}",
                opts.width, opts.height
            ),
        ));
    }
    let world_radius = match opts.splat {
        SplatSize::Pixels(r) if r.is_finite() && r >= 0.0 => 0.0,
        SplatSize::World(r) if r.is_finite() && r >= 0.0 => r,
        s => {
            return Err(IoError::invalid(
                None,
                format!("splat size {s:?} must be finite and non-negative"),
            ));
        }
    };
    let (right, up, forward) = opts.view.basis()?;

    // Screen-space extent of what is to be framed.
    let mut lo = [f32::INFINITY; 2];
    let mut hi = [f32::NEG_INFINITY; 2];
    let mut grow = |p: Vector, pad: f32| {
        if p.is_finite() {
            let uv = [p.dot(right), p.dot(up)];
            for k in 0..2 {
                lo[k] = lo[k].min(uv[k] - pad);
                hi[k] = hi[k].max(uv[k] + pad);
            }
        }
    };
    match opts.bounds {
        Some((min, max)) => {
            if !min.is_finite() || !max.is_finite() {
                return Err(IoError::invalid(None, "bounds must be finite"));
            }
            for i in 0..8 {
                grow(
                    Vector::new(
                        if i & 1 != 0 { max.x } else { min.x },
                        if i & 2 != 0 { max.y } else { min.y },
                        if i & 4 != 0 { max.z } else { min.z },
                    ),
                    0.0,
                );
            }
        }
        None => {
            for &p in frame.positions {
                grow(p, world_radius);
            }
            for b in &opts.boxes {
                for c in b.corners() {
                    grow(c, 0.0);
                }
            }
            for s in &opts.segments {
                grow(s.a, 0.0);
                grow(s.b, 0.0);
            }
        }
    }
    if lo[0] > hi[0] {
        lo = [-1.0; 2];
        hi = [1.0; 2];
    }
    let mut span = [hi[0] - lo[0], hi[1] - lo[1]];
    let floor = 1e-6 * span[0].max(span[1]).max(1e-3);
    for s in &mut span {
        *s = s.max(floor);
    }
    let (w, h) = (opts.width as f32, opts.height as f32);
    let m = (opts.margin_px as f32).min(0.45 * w.min(h));
    let scale = ((w - 2.0 * m) / span[0]).min((h - 2.0 * m) / span[1]);
    let cam = Camera {
        right,
        up,
        forward,
        center: [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])],
        scale,
        half: [0.5 * w, 0.5 * h],
    };
    let radius_px = match opts.splat {
        SplatSize::Pixels(r) => r,
        SplatSize::World(r) => r * scale,
    }
    .min(w.max(h));

    let max_speed = match opts.color_by {
        ColorBy::Speed { max: Some(m) } if m.is_finite() && m > 0.0 => m,
        ColorBy::Speed { .. } => frame
            .velocities
            .iter()
            .map(|v| v.length())
            .filter(|s| s.is_finite())
            .fold(0.0f32, f32::max),
        ColorBy::State => 0.0,
    };
    let max_speed = if max_speed > 0.0 { max_speed } else { 1.0 };
    let color_of = |i: usize| match opts.color_by {
        ColorBy::State => opts
            .state_colors
            .color(frame.states.map_or(STATE_AWAKE, |s| s[i])),
        ColorBy::Speed { .. } => speed_color(frame.velocities[i].length() / max_speed),
    };

    // Painter's order: farthest (largest depth along `forward`) first.
    let mut order: Vec<(f32, u32)> = frame
        .positions
        .iter()
        .enumerate()
        .filter(|(_, p)| p.is_finite())
        .map(|(i, p)| (p.dot(cam.forward), i as u32))
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0));

    let mut img = PreviewImage::new(opts.width, opts.height, opts.background);
    for &(_, i) in &order {
        let i = i as usize;
        let [x, y] = cam.project(frame.positions[i]);
        img.disc(x, y, radius_px, color_of(i));
    }

    let lw = opts.line_width_px.clamp(1, 64);
    const EDGES: [(usize, usize); 12] = [
        (0, 1),
        (2, 3),
        (4, 5),
        (6, 7),
        (0, 2),
        (1, 3),
        (4, 6),
        (5, 7),
        (0, 4),
        (1, 5),
        (2, 6),
        (3, 7),
    ];
    for b in &opts.boxes {
        let c = b.corners();
        if c.iter().all(|p| p.is_finite()) {
            for (i, j) in EDGES {
                img.line(cam.project(c[i]), cam.project(c[j]), lw, b.color);
            }
        }
    }
    for s in &opts.segments {
        if s.a.is_finite() && s.b.is_finite() {
            img.line(cam.project(s.a), cam.project(s.b), lw, s.color);
        }
    }
    Ok(img)
}

/// Renders a frame with [`render_preview`] and writes it as a PNG file (atomically).
pub fn write_preview_png(
    path: impl AsRef<Path>,
    frame: &FrameData,
    opts: &PreviewOptions,
) -> Result<(), IoError> {
    let path = path.as_ref();
    let img = render_preview(frame, opts).map_err(|e| e.at(path))?;
    write_png(path, &img)
}

/// Writes an image as an 8-bit RGB PNG file (atomically).
pub fn write_png(path: impl AsRef<Path>, img: &PreviewImage) -> Result<(), IoError> {
    write_atomic(path, |w| encode_png(img, w))
}

/// Encodes an image as an 8-bit RGB PNG stream.
pub fn encode_png(img: &PreviewImage, w: &mut dyn Write) -> io::Result<()> {
    let mut enc = png::Encoder::new(w, img.width, img.height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header()?;
    writer.write_image_data(&img.data)?;
    writer.finish()?;
    Ok(())
}
