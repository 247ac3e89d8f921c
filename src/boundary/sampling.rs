//! Boundary samples of any Parry shape: see [`sample_shape`].

use super::SAMPLE_INSET;
use crate::error::{SphError, SphResult};
use crate::math::Vector;
use parry3d::bounding_volume::Aabb;
use parry3d::math::Pose;
use parry3d::query::PointQueryWithLocation;
use parry3d::shape::{
    Cone, Cylinder, Shape, TriMesh, TriMeshFlags, TrianglePointLocation, TypedShape,
};
use rayon::prelude::*;
use std::collections::HashMap;
use std::f32::consts::{FRAC_PI_2, PI};
use std::hash::{BuildHasherDefault, Hasher};

/// Options of [`sample_shape`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplingOptions {
    /// Fluid particle spacing in metres; samples are about one spacing apart.
    pub spacing: f32,
    /// Distance in metres from the wetted surface to the samples, measured into the solid (for an
    /// open surface: behind its faces). [`SamplingOptions::new`] sets [`SAMPLE_INSET`]` * spacing`.
    pub inset: f32,
    /// Optional box `(min, max)` in the shape's local frame: only samples inside it are produced,
    /// and large meshes and heightfields are only processed near it.
    pub region: Option<(Vector, Vector)>,
}

impl SamplingOptions {
    /// Options for a fluid of the given spacing: inset [`SAMPLE_INSET`]` * spacing`, no region.
    pub fn new(spacing: f32) -> Self {
        Self {
            spacing,
            inset: SAMPLE_INSET * spacing,
            region: None,
        }
    }

    /// The same options with another inset (metres).
    pub fn with_inset(mut self, inset: f32) -> Self {
        self.inset = inset;
        self
    }

    /// The same options restricted to the box `min..max` of the local frame.
    pub fn with_region(mut self, min: Vector, max: Vector) -> Self {
        self.region = Some((min, max));
        self
    }
}

/// Samples `shape`'s boundary: points in the shape's local frame, one layer `options.inset`
/// behind the wetted surface (by default [`SAMPLE_INSET`]` * spacing`, see the
/// [`boundary`](super) module docs), about `options.spacing` apart, ready for
/// [`BoundarySamples::from_points`](super::BoundarySamples::from_points). Sample a collider once
/// and reuse the points.
///
/// Errors name the offending field: `sampling.spacing` (not positive and finite, or so small the
/// shape would need more than 20 million samples), `sampling.inset` (negative or not finite),
/// `sampling.region` (not finite, `min > max`, or missing for a half-space) and `shape` (a shape
/// without an inside to sample: segment, polyline, voxels, round triangle, custom shapes).
///
/// # Where the samples lie
///
/// For a closed solid the samples lie on its *inset surface*: the points inside the solid at
/// distance `inset` from its surface. For a cuboid it is the cuboid shrunk by `inset`, for a ball
/// of radius `r` the sphere of radius `r - inset`; behind a concave edge of a mesh it is a circular
/// arc of radius `inset` around the edge. For an open surface (a triangle mesh with boundary
/// edges, a heightfield, a triangle, a half-space) "inside" is the side opposite the face normals
/// (below a heightfield) and the samples lie `inset` behind the faces, up to the open border.
/// A closed mesh is taken as outward-facing; if its triangles all face inward (negative signed
/// volume) it is flipped first.
///
/// # How
///
/// - **Cuboid**: a lattice on the faces of the shrunk box, as
///   [`box_tank_samples`](super::box_tank_samples), each point once (edges and corners shared);
///   each axis has `round(length / spacing)` steps.
/// - **Ball, capsule, cylinder, cone, round cylinder, round cone**: the inset surface is a surface
///   of revolution. Its profile curve (lines and arcs) is split into runs at its sharp corners;
///   each run is sampled at equal arc-length steps close to the spacing (a run from a corner to
///   the axis, such as a disk, is stepped from the corner), and each node becomes a ring of
///   `round(2 pi rho / spacing)` points. Points are exactly on the inset surface.
/// - **Convex polyhedron, triangle mesh, heightfield, triangle, half-space, round cuboid, round
///   convex polyhedron**: the inset surface is the level set "signed distance to a triangle mesh
///   `= -inset`" (for round shapes: distance to the inner shape `= border_radius - inset`).
///   Candidates (about 11 per spacing²) come from seeds: a jittered lattice on every face,
///   offset along its normal, and fans of directions around every edge and vertex (the arcs and
///   patches behind concave edges and corners). A seed is kept only where the surface point it
///   came from is the closest one, so the kept candidates partition the inset surface and their
///   areas add up to its area. A Poisson-disk selection of as many samples as that area holds
///   spacing² is relaxed by 20 iterations of repulsion between neighbours, each move projected
///   back onto the level set with exact point-to-mesh projections (and a final exact projection
///   of every sample). Then samples closer than 0.81 spacing are thinned out, every candidate
///   farther than 0.85 spacing from all samples becomes one, and isolated samples (nearest
///   neighbour beyond 1.25 spacing, as in sharp corners of an open border) get a neighbour or
///   move closer to one. This costs about 30 to 100 µs per sample on one core (the projections
///   and the relaxation run in parallel with rayon).
/// - **Compound**: each part is sampled in its own frame and moved by its pose. A sample is
///   dropped if the surface point it stands behind is covered by another part (the surface is
///   inside the union there: overlaps, touching faces), and a sample closer than 0.82 spacing to
///   a sample of an earlier part is dropped (coplanar faces of parts side by side). The arcs that
///   the union's inset surface has at concave junctions between parts are not filled. A mesh part
///   covers others only if it has pseudo-normals ([`TriMeshFlags::ORIENTED`]).
///
/// Nearest neighbours are 0.8 to 1.3 spacings away (structured samplers: at least 0.82 along
/// every row and ring; meshes: at least 0.81, about 0.97 on average), and there is about one
/// sample per spacing² of inset surface. The structured samplers take well under a millisecond
/// for 10 000 samples. The output is deterministic (fixed-seed hashes; the parallel parts
/// collect in order).
///
/// # Thin shapes
///
/// Where two opposite layers of samples would be closer than 0.82 spacing (including shapes
/// thinner than `2 * inset`, whose inset surface does not exist there), they merge into one layer
/// midway: a thin cuboid gets a single mid-plane, a thin cylinder a mid-disk or an axis line, a
/// thin capsule or a needle cone its axis, a small ball its centre, a cone thinner than
/// `2 * inset` its incentre, and a thin part of a mesh bounded by two opposite faces (a plate) its
/// mid-sheet. Those samples are less than `inset` behind the surface. Parts of a mesh thinner
/// than `2 * inset` without two opposite faces (a thin wedge's edge, a spike) get no samples.
/// Along curved profiles, a node closer than 0.82 spacing to an earlier one is dropped (sharp
/// cone rims, flat cones).
///
/// # Region
///
/// [`SamplingOptions::region`] restricts the samples to an axis-aligned box of the local frame
/// (for large meshes and heightfields, only the triangles near it are processed). Samples outside
/// the box are dropped; pad it by the kernel support if fluid near its border must feel the wall.
pub fn sample_shape(shape: &dyn Shape, options: &SamplingOptions) -> SphResult<Vec<Vector>> {
    let params = Params::new(options)?;
    let mut out = Vec::new();
    sample_into(shape, &params, &mut out)?;
    Ok(out)
}

/// Smallest distance, in spacings, between two structured rows or rings of samples.
const MIN_GAP: f32 = 0.82;
/// Arcs of a profile shorter than this (in spacings) are treated as a corner at their middle.
const SHORT_ARC: f32 = 0.8;
/// Spacing of the candidate points on meshes, in spacings.
const CANDIDATE_STEP: f32 = 0.3;
/// Poisson-disk radius of the initial samples, in spacings, before it is adjusted to the area.
const SEED_RADIUS: f32 = 0.8;
/// Range of the relaxation's repulsion, in spacings.
const REPEL_RANGE: f32 = 1.6;
/// Step of the relaxation, in spacings per unit of force.
const REPEL_STEP: f32 = 0.5;
/// Samples of a mesh closer than this (in spacings) after the relaxation are thinned out...
const MIN_KEEP: f32 = 0.81;
/// ... and every candidate farther than this (in spacings) from all samples becomes one.
const FILL_RADIUS: f32 = 0.85;
/// A sample of a mesh whose nearest neighbour is farther than this (in spacings) gets a new one.
const ISOLATED: f32 = 1.25;
/// Iterations of the relaxation.
const REPEL_ITERATIONS: usize = 20;
/// A seed is kept if its closest surface point is within this distance (in spacings) of the
/// surface point it was made from.
const CANDIDATE_TOL: f32 = 2e-4;
/// Convergence tolerance of the level-set projection, in spacings.
const PROJECTION_TOL: f32 = 1e-4;
/// Most samples one call may produce.
const MAX_SAMPLES: f64 = 2e7;

#[derive(Debug, Clone, Copy)]
struct Params {
    s: f32,
    d: f32,
    region: Option<(Vector, Vector)>,
}

impl Params {
    fn new(o: &SamplingOptions) -> SphResult<Self> {
        if !(o.spacing.is_finite() && o.spacing > 0.0) {
            return Err(SphError::invalid(
                "sampling.spacing",
                format!("must be positive and finite, got {}", o.spacing),
            ));
        }
        if !(o.inset.is_finite() && o.inset >= 0.0) {
            return Err(SphError::invalid(
                "sampling.inset",
                format!("must be zero or positive and finite, got {}", o.inset),
            ));
        }
        if let Some((lo, hi)) = o.region {
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(SphError::invalid(
                    "sampling.region",
                    format!("must be finite, got {lo:?}..{hi:?}"),
                ));
            }
            if lo.cmpgt(hi).any() {
                return Err(SphError::invalid(
                    "sampling.region",
                    format!("min must not exceed max, got {lo:?}..{hi:?}"),
                ));
            }
        }
        Ok(Self {
            s: o.spacing,
            d: o.inset,
            region: o.region,
        })
    }

    fn in_region(&self, p: Vector) -> bool {
        match self.region {
            Some((lo, hi)) => p.cmpge(lo).all() && p.cmple(hi).all(),
            None => true,
        }
    }

    /// Errors if about `area / s²` samples would be too many.
    fn check_budget(&self, area: f32) -> SphResult<()> {
        let n = area as f64 / (self.s as f64 * self.s as f64);
        if n > MAX_SAMPLES {
            return Err(SphError::invalid(
                "sampling.spacing",
                format!(
                    "{} is too small for this shape: about {n:.3e} samples (limit {MAX_SAMPLES:.0e}); \
                     use a larger spacing or restrict `sampling.region`",
                    self.s
                ),
            ));
        }
        Ok(())
    }

    /// Area of the shape's bounding box (clipped to the region), an upper estimate of the area
    /// of a convex shape.
    fn check_aabb_budget(&self, shape: &dyn Shape) -> SphResult<()> {
        let aabb = shape.compute_local_aabb();
        let (mut lo, mut hi) = (aabb.mins, aabb.maxs);
        if let Some((rlo, rhi)) = self.region {
            lo = lo.max(rlo - Vector::splat(self.s));
            hi = hi.min(rhi + Vector::splat(self.s));
        }
        let e = (hi - lo).max(Vector::ZERO);
        self.check_budget(2.0 * (e.x * e.y + e.y * e.z + e.z * e.x))
    }
}

fn shape_name(shape: &TypedShape) -> &'static str {
    match shape {
        TypedShape::Segment(_) => "segment",
        TypedShape::Polyline(_) => "polyline",
        TypedShape::Voxels(_) => "voxels",
        TypedShape::RoundTriangle(_) => "round triangle",
        TypedShape::Custom(_) => "custom shape",
        _ => "shape",
    }
}

fn sample_into(shape: &dyn Shape, p: &Params, out: &mut Vec<Vector>) -> SphResult<()> {
    let start = out.len();
    let (s, d) = (p.s, p.d);
    let typed = shape.as_typed_shape();
    match typed {
        TypedShape::Cuboid(c) => {
            p.check_aabb_budget(shape)?;
            cuboid_lattice(c.half_extents, d, p, out);
        }
        TypedShape::Ball(b) => {
            p.check_aabb_budget(shape)?;
            revolve(&ball_profile(b.radius - d, s), s, &identity_frame(), out);
        }
        TypedShape::Capsule(c) => {
            p.check_aabb_budget(shape)?;
            let axis = c.segment.b - c.segment.a;
            let hh = 0.5 * axis.length();
            let frame = Frame::along(0.5 * (c.segment.a + c.segment.b), axis);
            revolve(&capsule_profile(hh, c.radius - d, s), s, &frame, out);
        }
        TypedShape::Cylinder(c) => {
            p.check_aabb_budget(shape)?;
            revolve(&cylinder_profile(c, d, s), s, &identity_frame(), out);
        }
        TypedShape::Cone(c) => {
            p.check_aabb_budget(shape)?;
            revolve(&cone_profile(c, d, s), s, &identity_frame(), out);
        }
        TypedShape::RoundCylinder(rc) => {
            p.check_aabb_budget(shape)?;
            let e = rc.border_radius - d;
            let profile = if e > 0.0 {
                round_cylinder_profile(&rc.inner_shape, e, s)
            } else {
                cylinder_profile(&rc.inner_shape, -e, s)
            };
            revolve(&profile, s, &identity_frame(), out);
        }
        TypedShape::RoundCone(rc) => {
            p.check_aabb_budget(shape)?;
            let e = rc.border_radius - d;
            let profile = if e > 0.0 {
                round_cone_profile(&rc.inner_shape, e, s)
            } else {
                cone_profile(&rc.inner_shape, -e, s)
            };
            revolve(&profile, s, &identity_frame(), out);
        }
        TypedShape::RoundCuboid(rc) => {
            p.check_aabb_budget(shape)?;
            let e = rc.border_radius - d;
            if e > 0.0 {
                let (v, i) = rc.inner_shape.to_trimesh();
                sample_mesh(v, i, e, p, out)?;
            } else {
                cuboid_lattice(rc.inner_shape.half_extents, -e, p, out);
            }
        }
        TypedShape::ConvexPolyhedron(cp) => {
            let (v, i) = cp.to_trimesh();
            sample_mesh(v, i, -d, p, out)?;
        }
        TypedShape::RoundConvexPolyhedron(rc) => {
            let (v, i) = rc.inner_shape.to_trimesh();
            sample_mesh(v, i, rc.border_radius - d, p, out)?;
        }
        TypedShape::TriMesh(m) => {
            sample_mesh(m.vertices().to_vec(), m.indices().to_vec(), -d, p, out)?;
        }
        TypedShape::HeightField(hf) => {
            let aabb = hf.root_aabb();
            let (mut lo, mut hi) = (aabb.mins, aabb.maxs);
            if let Some((rlo, rhi)) = p.region {
                let margin = Vector::splat(d + 3.0 * s);
                lo = rlo - margin;
                hi = rhi + margin;
            }
            let bounds = Aabb::new(lo - Vector::splat(s), hi + Vector::splat(s));
            let mut vertices = Vec::new();
            let mut indices = Vec::new();
            hf.map_elements_in_local_aabb(&bounds, &mut |_, tri| {
                let k = vertices.len() as u32;
                vertices.extend_from_slice(&[tri.a, tri.b, tri.c]);
                indices.push([k, k + 1, k + 2]);
            });
            sample_mesh(vertices, indices, -d, p, out)?;
        }
        TypedShape::Triangle(t) => {
            sample_mesh(vec![t.a, t.b, t.c], vec![[0, 1, 2]], -d, p, out)?;
        }
        TypedShape::HalfSpace(h) => {
            let Some((lo, hi)) = p.region else {
                return Err(SphError::invalid(
                    "sampling.region",
                    "a half-space is unbounded: give a region to sample",
                ));
            };
            let n = h.normal.normalize();
            let c = 0.5 * (lo + hi);
            let c = c - n * n.dot(c);
            let half = 0.5 * (hi - lo).length() + d + 3.0 * s;
            let (u, v) = tangents(n);
            let corners = vec![
                c + (-u - v) * half,
                c + (u - v) * half,
                c + (u + v) * half,
                c + (-u + v) * half,
            ];
            sample_mesh(corners, vec![[0, 1, 2], [0, 2, 3]], -d, p, out)?;
        }
        TypedShape::Compound(c) => sample_compound(c.shapes(), p, out)?,
        other => {
            return Err(SphError::invalid(
                "shape",
                format!(
                    "cannot sample a {}: only solids and surfaces (cuboid, ball, capsule, \
                     cylinder, cone, convex polyhedron, triangle mesh, heightfield, triangle, \
                     half-space, compound and their round variants) have an inside",
                    shape_name(&other)
                ),
            ));
        }
    }
    if p.region.is_some() {
        let mut k = start;
        for i in start..out.len() {
            if p.in_region(out[i]) {
                out[k] = out[i];
                k += 1;
            }
        }
        out.truncate(k);
    }
    Ok(())
}

/// Two unit vectors orthogonal to `n` and to each other, `(u, v, n)` right-handed.
fn tangents(n: Vector) -> (Vector, Vector) {
    let a = if n.x.abs() < 0.6 {
        Vector::X
    } else {
        Vector::Y
    };
    let u = n.cross(a).normalize();
    let v = n.cross(u);
    (u, v)
}

// ---------------------------------------------------------------------------------------------
// Cuboid lattice
// ---------------------------------------------------------------------------------------------

/// Number of steps for a straight run of length `len`: close to `len / s`, each step at least
/// [`MIN_GAP`]` * s`.
fn line_steps(len: f32, s: f32) -> usize {
    let mut n = (len / s).round() as usize;
    while n > 0 && len / (n as f32) < MIN_GAP * s {
        n -= 1;
    }
    n
}

/// Layers of one axis of a lattice on `[-half, half]`: `(count - 1, first, step)`; a single layer
/// at 0 when the two faces are closer than [`MIN_GAP`].
fn axis_layers(half: f32, s: f32) -> (usize, f32, f32) {
    let half = half.max(0.0);
    let n = line_steps(2.0 * half, s);
    if n == 0 {
        (0, 0.0, 0.0)
    } else {
        (n, -half, 2.0 * half / n as f32)
    }
}

/// The index range of an axis's layers that can fall inside `[lo, hi]`.
fn layer_range(layers: (usize, f32, f32), lo: f32, hi: f32) -> (usize, usize) {
    let (n, first, step) = layers;
    if n == 0 {
        return (0, 0);
    }
    let a = ((lo - first) / step).floor() - 1.0;
    let b = ((hi - first) / step).ceil() + 1.0;
    let a = a.clamp(0.0, n as f32) as usize;
    let b = b.clamp(0.0, n as f32) as usize;
    (a, b)
}

/// Lattice points on the faces of the box of half extents `he - d` (each point once).
fn cuboid_lattice(he: Vector, d: f32, p: &Params, out: &mut Vec<Vector>) {
    let s = p.s;
    let lx = axis_layers(he.x - d, s);
    let ly = axis_layers(he.y - d, s);
    let lz = axis_layers(he.z - d, s);
    let (lo, hi) = p
        .region
        .unwrap_or((Vector::splat(f32::MIN), Vector::splat(f32::MAX)));
    let rx = layer_range(lx, lo.x, hi.x);
    let ry = layer_range(ly, lo.y, hi.y);
    let rz = layer_range(lz, lo.z, hi.z);
    let coord = |l: (usize, f32, f32), i: usize| l.1 + i as f32 * l.2;
    let (nx, ny, nz) = (lx.0, ly.0, lz.0);
    for i in rx.0..=rx.1 {
        for j in ry.0..=ry.1 {
            let shell = i == 0 || i == nx || j == 0 || j == ny;
            let x = coord(lx, i);
            let y = coord(ly, j);
            if shell {
                for k in rz.0..=rz.1 {
                    out.push(Vector::new(x, y, coord(lz, k)));
                }
            } else {
                let ks: &[usize] = if nz == 0 { &[0] } else { &[0, nz] };
                for &k in ks {
                    if k >= rz.0 && k <= rz.1 {
                        out.push(Vector::new(x, y, coord(lz, k)));
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Surfaces of revolution
// ---------------------------------------------------------------------------------------------

/// A point of a profile: `[rho, y]` (distance from the axis, height along it).
type P2 = [f32; 2];

#[derive(Debug, Clone, Copy)]
enum Piece {
    Line(P2, P2),
    Arc { c: P2, r: f32, a0: f32, a1: f32 },
}

impl Piece {
    fn len(&self) -> f32 {
        match *self {
            Piece::Line(a, b) => dist2(a, b),
            Piece::Arc { r, a0, a1, .. } => r * (a1 - a0).abs(),
        }
    }

    fn at(&self, u: f32) -> P2 {
        match *self {
            Piece::Line(a, b) => [a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1])],
            Piece::Arc { c, r, a0, a1 } => {
                let a = a0 + u * (a1 - a0);
                [c[0] + r * a.cos(), c[1] + r * a.sin()]
            }
        }
    }
}

fn dist2(a: P2, b: P2) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// A profile curve split into runs at its sharp corners; each run is sampled at equal
/// arc-length steps and consecutive runs share their end node.
struct Profile {
    start: P2,
    runs: Vec<Vec<Piece>>,
    s: f32,
}

impl Profile {
    fn new(start: P2, s: f32) -> Self {
        Self {
            start,
            runs: vec![Vec::new()],
            s,
        }
    }

    fn end(&self) -> P2 {
        self.runs
            .iter()
            .rev()
            .find_map(|r| r.last())
            .map(|p| p.at(1.0))
            .unwrap_or(self.start)
    }

    fn push(&mut self, piece: Piece) {
        if piece.len() > 1e-6 * self.s {
            self.runs.last_mut().expect("a run").push(piece);
        }
    }

    fn line(&mut self, b: P2) -> &mut Self {
        let a = self.end();
        self.push(Piece::Line(a, b));
        self
    }

    fn corner(&mut self) -> &mut Self {
        if !self.runs.last().expect("a run").is_empty() {
            self.runs.push(Vec::new());
        }
        self
    }

    /// An arc around `c` from angle `a0` to `a1` (radians, in the `(rho, y)` plane). A short arc
    /// acts as a corner at its middle.
    fn arc(&mut self, c: P2, r: f32, a0: f32, a1: f32) -> &mut Self {
        let len = r * (a1 - a0).abs();
        if len <= 1e-6 * self.s {
            return self.corner();
        }
        if len < SHORT_ARC * self.s {
            let am = 0.5 * (a0 + a1);
            self.push(Piece::Arc { c, r, a0, a1: am });
            self.corner();
            self.push(Piece::Arc { c, r, a0: am, a1 });
        } else {
            self.push(Piece::Arc { c, r, a0, a1 });
        }
        self
    }

    /// The nodes of the profile: its start, then the nodes of each run, dropping any node closer
    /// than [`MIN_GAP`] to an earlier one.
    fn nodes(&self) -> Vec<P2> {
        let s = self.s;
        let runs: Vec<&Vec<Piece>> = self.runs.iter().filter(|r| !r.is_empty()).collect();
        if runs.is_empty() {
            return vec![self.start];
        }
        let on_axis = |p: P2| p[0] < 1e-4 * s;
        let (start_on_axis, end_on_axis) = (on_axis(self.start), on_axis(self.end()));
        let last = runs.len() - 1;
        let mut nodes: Vec<P2> = Vec::new();
        for (ri, run) in runs.iter().enumerate() {
            let lens: Vec<f32> = run.iter().map(Piece::len).collect();
            let total: f32 = lens.iter().sum();
            let point_at = |x: f32| -> P2 {
                let mut x = x;
                for (piece, &l) in run.iter().zip(&lens) {
                    if x <= l {
                        return piece.at(if l > 0.0 { x / l } else { 0.0 });
                    }
                    x -= l;
                }
                run.last().expect("a piece").at(1.0)
            };
            // A run from or to the axis (a disk, a cone's tip) whose other end is a corner is
            // stepped from the corner; its axis end gets a node only if it is far enough from
            // the last ring (the innermost ring then covers the axis).
            let free_start = ri == 0 && start_on_axis && !(ri == last && end_on_axis);
            let free_end = ri == last && end_on_axis && !(ri == 0 && start_on_axis);
            if ri == 0 && !free_start {
                nodes.push(self.start);
            }
            let prev = nodes.last().copied();
            let chord_ok = |pts: &[P2]| {
                let mut last = prev;
                pts.iter().all(|&q| {
                    let ok = last.is_none_or(|l| dist2(l, q) >= MIN_GAP * s);
                    last = Some(q);
                    ok
                })
            };
            let mut pts: Vec<P2> = Vec::new();
            if free_start || free_end {
                let k = (total / s + 1e-4).floor() as usize;
                let rem = total - k as f32 * s;
                // Distances from the corner end.
                let mut from_corner: Vec<f32> = (0..=k).map(|j| j as f32 * s).collect();
                if rem >= MIN_GAP * s {
                    from_corner.push(total);
                }
                pts = if free_start {
                    from_corner
                        .iter()
                        .rev()
                        .map(|&x| point_at((total - x).max(0.0)))
                        .collect()
                } else {
                    from_corner[1..]
                        .iter()
                        .map(|&x| point_at(x.min(total)))
                        .collect()
                };
                if !chord_ok(&pts) {
                    pts.clear();
                }
            }
            if pts.is_empty() {
                if free_start {
                    nodes.push(self.start);
                }
                let prev = nodes.last().copied();
                let mut n = (total / s).round() as usize;
                while n > 0 {
                    let candidate: Vec<P2> = (1..=n)
                        .map(|k| point_at(total * k as f32 / n as f32))
                        .collect();
                    let mut last = prev;
                    let ok = candidate.iter().all(|&q| {
                        let ok = last.is_none_or(|l| dist2(l, q) >= MIN_GAP * s);
                        last = Some(q);
                        ok
                    });
                    if ok {
                        pts = candidate;
                        break;
                    }
                    n -= 1;
                }
            }
            nodes.extend(pts);
        }
        // Drop nodes too close to an earlier kept node (acute corners, thin parts).
        let mut kept: Vec<P2> = Vec::with_capacity(nodes.len());
        let mut grid = PointHash::new(MIN_GAP * s);
        for q in nodes {
            let v = Vector::new(q[0], q[1], 0.0);
            let mut close = false;
            grid.for_each_near(v, |i| {
                if dist2(kept[i as usize], q) < MIN_GAP * s * 0.999 {
                    close = true;
                }
            });
            if !close {
                grid.insert(kept.len() as u32, v);
                kept.push(q);
            }
        }
        kept
    }
}

/// Maps the canonical frame of a surface of revolution (axis `y`) into the shape's frame.
struct Frame {
    origin: Vector,
    ex: Vector,
    ey: Vector,
    ez: Vector,
}

impl Frame {
    /// A frame centred on `origin` whose `y` axis is along `axis`.
    fn along(origin: Vector, axis: Vector) -> Self {
        let ey = axis.try_normalize().unwrap_or(Vector::Y);
        if (ey - Vector::Y).length() < 1e-7 {
            return Self {
                origin,
                ex: Vector::X,
                ey: Vector::Y,
                ez: Vector::Z,
            };
        }
        let (u, v) = tangents(ey);
        // (u, v, ey) right-handed, so (ex, ey, ez) = (v, ey, u) is right-handed too.
        Self {
            origin,
            ex: v,
            ey,
            ez: u,
        }
    }

    fn map(&self, x: f32, y: f32, z: f32) -> Vector {
        self.origin + self.ex * x + self.ey * y + self.ez * z
    }
}

fn identity_frame() -> Frame {
    Frame::along(Vector::ZERO, Vector::Y)
}

/// Rings of points around the `y` axis, one per profile node.
fn revolve(profile: &Profile, s: f32, frame: &Frame, out: &mut Vec<Vector>) {
    for [rho, y] in profile.nodes() {
        if rho < 1e-4 * s {
            out.push(frame.map(0.0, y, 0.0));
            continue;
        }
        let mut m = ((2.0 * PI * rho / s).round() as usize).max(1);
        while m > 1 && 2.0 * rho * (PI / m as f32).sin() < MIN_GAP * s {
            m -= 1;
        }
        for k in 0..m {
            let phi = 2.0 * PI * k as f32 / m as f32;
            out.push(frame.map(rho * phi.cos(), y, rho * phi.sin()));
        }
    }
}

/// Profile of a sphere of radius `r` (a single centre point when it cannot hold two samples).
fn ball_profile(r: f32, s: f32) -> Profile {
    if 2.0 * r < MIN_GAP * s {
        return Profile::new([0.0, 0.0], s);
    }
    let mut p = Profile::new([0.0, -r], s);
    p.arc([0.0, 0.0], r, -FRAC_PI_2, FRAC_PI_2);
    p
}

/// Profile of a capsule of half height `hh` and radius `r` along `y` (its axis when thin).
fn capsule_profile(hh: f32, r: f32, s: f32) -> Profile {
    if 2.0 * r < MIN_GAP * s {
        let top = hh + r.max(0.0);
        let mut p = Profile::new([0.0, -top], s);
        p.line([0.0, top]);
        return p;
    }
    let mut p = Profile::new([0.0, -hh - r], s);
    p.arc([0.0, -hh], r, -FRAC_PI_2, 0.0)
        .line([r, hh])
        .arc([0.0, hh], r, 0.0, FRAC_PI_2);
    p
}

/// Profile of a cylinder inset by `d`.
fn cylinder_profile(c: &Cylinder, d: f32, s: f32) -> Profile {
    let hh = (c.half_height - d).max(0.0);
    let r = (c.radius - d).max(0.0);
    if 2.0 * r < MIN_GAP * s {
        let mut p = Profile::new([0.0, -hh], s);
        p.line([0.0, hh]);
        return p;
    }
    if 2.0 * hh < MIN_GAP * s {
        let mut p = Profile::new([0.0, 0.0], s);
        p.line([r, 0.0]);
        return p;
    }
    let mut p = Profile::new([0.0, -hh], s);
    p.line([r, -hh])
        .corner()
        .line([r, hh])
        .corner()
        .line([0.0, hh]);
    p
}

/// Profile of a cone (apex at `+half_height`) inset by `d`.
fn cone_profile(c: &Cone, d: f32, s: f32) -> Profile {
    let (hh, r) = (c.half_height, c.radius);
    let slant = (r * r + 4.0 * hh * hh).sqrt();
    if slant <= 0.0 {
        return Profile::new([0.0, 0.0], s);
    }
    // Half-angle at the apex: sin = r / slant, tan = r / (2 hh).
    let sin_a = r / slant;
    let y_base = -hh + d;
    let y_apex = if sin_a > 0.0 {
        hh - d / sin_a
    } else {
        f32::MIN
    };
    let height = y_apex - y_base;
    if height <= 0.0 {
        // Thinner than 2 * inset: the incentre of the meridian triangle.
        let inradius = 2.0 * r * hh / (r + slant);
        return Profile::new([0.0, -hh + inradius], s);
    }
    let rb = height * r / (2.0 * hh);
    if 2.0 * rb < MIN_GAP * s {
        let mut p = Profile::new([0.0, y_base], s);
        p.line([0.0, y_apex]);
        return p;
    }
    let mut p = Profile::new([0.0, y_apex], s);
    p.line([rb, y_base]).corner().line([0.0, y_base]);
    p
}

/// Profile of the cylinder `c` grown by `e > 0` (a round cylinder's inset surface).
fn round_cylinder_profile(c: &Cylinder, e: f32, s: f32) -> Profile {
    let (hh, r) = (c.half_height, c.radius);
    let mut p = Profile::new([0.0, -hh - e], s);
    p.line([r, -hh - e])
        .arc([r, -hh], e, -FRAC_PI_2, 0.0)
        .line([r + e, hh])
        .arc([r, hh], e, 0.0, FRAC_PI_2)
        .line([0.0, hh + e]);
    p
}

/// Profile of the cone `c` grown by `e > 0` (a round cone's inset surface).
fn round_cone_profile(c: &Cone, e: f32, s: f32) -> Profile {
    let (hh, r) = (c.half_height, c.radius);
    // Outward normal of the slant in the (rho, y) plane.
    let phi = r.atan2(2.0 * hh);
    let n = [phi.cos() * e, phi.sin() * e];
    let mut p = Profile::new([0.0, -hh - e], s);
    p.line([r, -hh - e])
        .arc([r, -hh], e, -FRAC_PI_2, phi)
        .line([n[0], hh + n[1]])
        .arc([0.0, hh], e, phi, FRAC_PI_2);
    p
}

// ---------------------------------------------------------------------------------------------
// Spatial hash
// ---------------------------------------------------------------------------------------------

#[derive(Default)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }

    fn write_u64(&mut self, i: u64) {
        self.0 = mix(self.0 ^ i);
    }
}

type CellMap<K, V> = HashMap<K, V, BuildHasherDefault<CellHasher>>;

/// Points (by index) bucketed in cubic cells of twice the query radius, each cell a linked
/// list; `for_each_near` visits the 2 x 2 x 2 cells nearest to a point, so it finds every point
/// within the radius.
struct PointHash {
    inv: f32,
    heads: CellMap<u64, u32>,
    /// Per point index: the next point of its cell, or `u32::MAX`.
    next: Vec<u32>,
}

impl PointHash {
    /// A hash for queries within `radius`.
    fn new(radius: f32) -> Self {
        Self {
            inv: 0.5 / radius,
            heads: CellMap::default(),
            next: Vec::new(),
        }
    }

    fn cell(&self, p: Vector) -> [i64; 3] {
        let c = (p * self.inv).floor();
        [c.x as i64, c.y as i64, c.z as i64]
    }

    fn key(c: [i64; 3]) -> u64 {
        let m = (1u64 << 21) - 1;
        ((c[0] as u64 & m) << 42) | ((c[1] as u64 & m) << 21) | (c[2] as u64 & m)
    }

    fn insert(&mut self, i: u32, p: Vector) {
        let k = Self::key(self.cell(p));
        let i = i as usize;
        if self.next.len() <= i {
            self.next.resize(i + 1, u32::MAX);
        }
        let head = self.heads.entry(k).or_insert(u32::MAX);
        self.next[i] = *head;
        *head = i as u32;
    }

    /// Unlinks point `i`, inserted at `p`.
    fn remove(&mut self, i: u32, p: Vector) {
        let k = Self::key(self.cell(p));
        let Some(head) = self.heads.get_mut(&k) else {
            return;
        };
        if *head == i {
            *head = self.next[i as usize];
            return;
        }
        let mut j = *head;
        while j != u32::MAX {
            let n = self.next[j as usize];
            if n == i {
                self.next[j as usize] = self.next[i as usize];
                return;
            }
            j = n;
        }
    }

    fn for_each_near(&self, p: Vector, mut f: impl FnMut(u32)) {
        let x = p * self.inv;
        let c = x.floor();
        let frac = x - c;
        let c = [c.x as i64, c.y as i64, c.z as i64];
        let mut visit = |k: [i64; 3]| {
            if let Some(&head) = self.heads.get(&Self::key(k)) {
                let mut j = head;
                while j != u32::MAX {
                    f(j);
                    j = self.next[j as usize];
                }
            }
        };
        // The neighbouring cell on the side of `p`, per axis.
        let side = |k: usize, fr: f32| if fr < 0.5 { c[k] - 1 } else { c[k] + 1 };
        let o = [side(0, frac.x), side(1, frac.y), side(2, frac.z)];
        for ix in [c[0], o[0]] {
            for iy in [c[1], o[1]] {
                for iz in [c[2], o[2]] {
                    visit([ix, iy, iz]);
                }
            }
        }
    }
}

/// A number in `[0, 1)` from a hash.
fn unit(h: u64) -> f32 {
    (h >> 40) as f32 / (1u64 << 24) as f32
}

fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Greedy Poisson-disk selection: visits `points` in a fixed pseudo-random order and keeps each
/// point farther than `r` from every point kept before.
fn poisson(points: &[Vector], r: f32, seed: u64) -> Vec<Vector> {
    let mut order: Vec<u32> = (0..points.len() as u32).collect();
    order.sort_by_key(|&i| mix(i as u64 ^ seed));
    let mut kept: Vec<Vector> = Vec::new();
    let mut grid = PointHash::new(r);
    let r2 = r * r;
    for i in order {
        let q = points[i as usize];
        let mut close = false;
        grid.for_each_near(q, |j| {
            if (kept[j as usize] - q).length_squared() < r2 {
                close = true;
            }
        });
        if !close {
            grid.insert(kept.len() as u32, q);
            kept.push(q);
        }
    }
    kept
}

// ---------------------------------------------------------------------------------------------
// Level sets of the distance to a triangle mesh
// ---------------------------------------------------------------------------------------------

/// A welded, oriented triangle mesh with the data the level-set projection needs.
struct Surface {
    mesh: TriMesh,
    normals: Vec<Vector>,
    /// Per triangle, whether its edge `i` (0: AB, 1: BC, 2: AC, Parry's convention) is a border.
    rim_edge: Vec<[bool; 3]>,
    rim_vertex: Vec<bool>,
    /// Interior edges: the two vertices and the normals of the two triangles.
    creases: Vec<(Vector, Vector, Vector, Vector)>,
}

/// Merges vertices closer than `tol`.
fn weld(points: &[Vector], tol: f32) -> (Vec<Vector>, Vec<u32>) {
    let mut grid = PointHash::new(tol);
    let mut unique: Vec<Vector> = Vec::new();
    let mut remap = Vec::with_capacity(points.len());
    for &p in points {
        let mut found = None;
        grid.for_each_near(p, |j| {
            if found.is_none() && (unique[j as usize] - p).length() <= tol {
                found = Some(j);
            }
        });
        let id = found.unwrap_or_else(|| {
            let id = unique.len() as u32;
            grid.insert(id, p);
            unique.push(p);
            id
        });
        remap.push(id);
    }
    (unique, remap)
}

impl Surface {
    fn new(vertices: &[Vector], indices: &[[u32; 3]], s: f32) -> Option<Self> {
        let scale = vertices
            .iter()
            .fold(0.0f32, |m, v| m.max(v.abs().max_element()));
        let tol = 1e-4 * s + 4.0 * f32::EPSILON * scale;
        let (verts, remap) = weld(vertices, tol);
        let mut tris: Vec<[u32; 3]> = indices
            .iter()
            .map(|t| t.map(|i| remap[i as usize]))
            .filter(|t| {
                t[0] != t[1] && t[1] != t[2] && t[0] != t[2] && {
                    let [a, b, c] = t.map(|i| verts[i as usize]);
                    (b - a).cross(c - a).length() > 1e-12 * s * s
                }
            })
            .collect();
        if tris.is_empty() {
            return None;
        }
        let edges = |tris: &[[u32; 3]]| {
            let mut e: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(tris.len() * 3);
            for (k, t) in tris.iter().enumerate() {
                for (l, (a, b)) in [(t[0], t[1]), (t[1], t[2]), (t[0], t[2])]
                    .into_iter()
                    .enumerate()
                {
                    e.push((a.min(b), a.max(b), k as u32, l as u8));
                }
            }
            e.sort_unstable();
            e
        };
        let mut e = edges(&tris);
        let closed = e
            .chunk_by(|x, y| (x.0, x.1) == (y.0, y.1))
            .all(|g| g.len() >= 2);
        if closed {
            let volume: f32 = tris
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| verts[i as usize]);
                    a.dot(b.cross(c))
                })
                .sum();
            if volume < 0.0 {
                for t in &mut tris {
                    t.swap(1, 2);
                }
                e = edges(&tris);
            }
        }
        let normals: Vec<Vector> = tris
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| verts[i as usize]);
                (b - a).cross(c - a).normalize_or_zero()
            })
            .collect();
        let mut rim_edge = vec![[false; 3]; tris.len()];
        let mut rim_vertex = vec![false; verts.len()];
        let mut creases = Vec::new();
        for g in e.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
            if g.len() == 1 {
                let (a, b, k, l) = g[0];
                rim_edge[k as usize][l as usize] = true;
                rim_vertex[a as usize] = true;
                rim_vertex[b as usize] = true;
            } else {
                for w in g.windows(2) {
                    let (a, b, k1, _) = w[0];
                    let k2 = w[1].2;
                    creases.push((
                        verts[a as usize],
                        verts[b as usize],
                        normals[k1 as usize],
                        normals[k2 as usize],
                    ));
                }
            }
        }
        let mesh = TriMesh::with_flags(verts, tris, TriMeshFlags::ORIENTED).ok()?;
        Some(Self {
            mesh,
            normals,
            rim_edge,
            rim_vertex,
            creases,
        })
    }
}

/// The level set `signed distance = level` of a [`Surface`] (negative inside).
struct Level<'a> {
    surf: &'a Surface,
    level: f32,
    s: f32,
}

impl Level<'_> {
    /// One projection step from `q`: its closest surface point, its signed distance, the point
    /// at signed distance `level` on the normal line through them, and whether that point is
    /// valid (not beyond an open border).
    fn step(&self, q: Vector) -> Step {
        // Nearly every point queried is within `|level| + 0.25 spacing` of the surface; the
        // bound prunes the search.
        let mesh = &self.surf.mesh;
        let near = self.level.abs() + 0.3 * self.s;
        let Some((proj, (tri, loc))) = mesh
            .project_local_point_and_get_location_with_max_dist(q, false, near)
            .or_else(|| {
                mesh.project_local_point_and_get_location_with_max_dist(q, false, f32::MAX)
            })
        else {
            return Step {
                surface: Vector::splat(f32::MAX),
                normal: Vector::ZERO,
                sd: f32::MAX,
                next: q,
                ok: false,
            };
        };
        let tri = tri as usize;
        let delta = q - proj.point;
        let dist = delta.length();
        let n = self.surf.normals[tri];
        let out = if dist > 1e-6 * self.s {
            if proj.is_inside {
                -delta / dist
            } else {
                delta / dist
            }
        } else {
            n
        };
        let on_rim = match loc {
            TrianglePointLocation::OnEdge(i, _) => self.surf.rim_edge[tri][i as usize],
            TrianglePointLocation::OnVertex(i) => {
                let v = self.surf.mesh.indices()[tri][i as usize];
                self.surf.rim_vertex[v as usize]
            }
            _ => false,
        };
        let ok = !on_rim || {
            let c = out.dot(n);
            c > 0.0 && self.level.abs() * (1.0 - c * c).max(0.0).sqrt() <= 1e-3 * self.s
        };
        Step {
            surface: proj.point,
            normal: out,
            sd: if proj.is_inside { -dist } else { dist },
            next: proj.point + out * self.level,
            ok,
        }
    }

    /// Iterates [`Level::step`] from `q`: the point of the level set it converges to (and
    /// `false`), or, where the solid is thinner than `2 * |level|` (the steps bounce between two
    /// opposite sides), the midpoint of the bounce (and `true`); `None` beyond an open border or
    /// without convergence.
    fn project(&self, q: Vector) -> Option<(Vector, bool)> {
        let tol = PROJECTION_TOL * self.s;
        // (point, its closest surface point) of the previous step.
        let mut prev: Option<(Vector, Vector)> = None;
        // Offset planes `n . z = c` of the last faces met: near a convex edge or corner of the
        // level set, steps alternate between faces and converge slowly; the point of the
        // planes' intersection nearest to the current point is where they converge.
        let mut planes: Vec<(Vector, f32)> = Vec::with_capacity(3);
        let mut x = q;
        for _ in 0..12 {
            let st = self.step(x);
            if (st.next - x).length() <= tol {
                return st.ok.then_some((st.next, false));
            }
            if let Some((w, w_surface)) = prev {
                if (st.next - w).length() <= 10.0 * tol {
                    return self
                        .medial(x, st.next, st.surface, w_surface)
                        .map(|m| (m, true));
                }
            }
            prev = Some((x, st.surface));
            let plane = (st.normal, st.normal.dot(st.surface) + self.level);
            planes.retain(|(n, _)| n.dot(plane.0) < 1.0 - 1e-6);
            planes.push(plane);
            if planes.len() > 3 {
                planes.remove(0);
            }
            x = nearest_on_planes(x, &planes).unwrap_or(st.next);
        }
        None
    }

    /// The midpoint of a bounce `a <-> b` of the projection (`pa`, `pb` the closest surface
    /// points of `a` and `b`), if it is a thin-part sample: the two surface points on opposite
    /// sides (more than 120 degrees apart seen from it), inside and shallower than the level.
    fn medial(&self, a: Vector, b: Vector, pa: Vector, pb: Vector) -> Option<Vector> {
        if self.level >= 0.0 || (a - b).length() > 2.0 * self.level.abs() {
            return None;
        }
        let m = 0.5 * (a + b);
        let (u, v) = ((pa - m).normalize_or_zero(), (pb - m).normalize_or_zero());
        if u.dot(v) > -0.5 {
            return None;
        }
        let sd = self.step(m).sd;
        (sd < 0.0 && sd > self.level).then_some(m)
    }

    /// A candidate from a seed `x + level * dir` (`x` on the surface): kept if `x` is the
    /// closest surface point of the seed, hence the seed on the level set, or (clamped) if it
    /// lies in a thin part; dropped otherwise (a trimmed seed near a convex edge, whose place
    /// belongs to another feature).
    fn classify(&self, x: Vector, dir: Vector) -> Option<(Vector, bool)> {
        let q0 = x + dir * self.level;
        let st = self.step(q0);
        let tol = CANDIDATE_TOL * self.s + 8.0 * f32::EPSILON * x.abs().max_element();
        if (st.surface - x).length() <= tol && (st.next - q0).length() <= 1e-3 * self.s {
            return st.ok.then_some((st.next, false));
        }
        if self.level >= 0.0 {
            return None;
        }
        // In a thin part the projection cycles between the sides.
        self.project(q0).filter(|r| r.1)
    }
}

/// The point of the intersection of the planes `n . z = c` (unit normals, at most three)
/// nearest to `x`, if the planes are independent enough (not for parallel or opposite planes).
fn nearest_on_planes(x: Vector, planes: &[(Vector, f32)]) -> Option<Vector> {
    use parry3d::math::Mat3;
    if planes.len() < 2 {
        return None;
    }
    // z = x + sum_k l_k n_k with G l = c - n . x, G the Gram matrix of the normals.
    let n = |k: usize| planes.get(k).map(|p| p.0);
    let r = |k: usize| planes.get(k).map_or(0.0, |p| p.1 - p.0.dot(x));
    let g = |i: usize, j: usize| match (n(i), n(j)) {
        (Some(a), Some(b)) => a.dot(b),
        _ => (i == j) as u8 as f32,
    };
    let gram = Mat3::from_cols(
        Vector::new(g(0, 0), g(1, 0), g(2, 0)),
        Vector::new(g(0, 1), g(1, 1), g(2, 1)),
        Vector::new(g(0, 2), g(1, 2), g(2, 2)),
    );
    if gram.determinant().abs() < 1e-4 {
        return None;
    }
    let l = gram.inverse() * Vector::new(r(0), r(1), r(2));
    let mut z = x;
    for (k, &(nk, _)) in planes.iter().enumerate() {
        z += nk * l[k];
    }
    Some(z)
}

/// The result of [`Level::step`].
struct Step {
    surface: Vector,
    /// Unit outward direction from the surface point (its normal where it is on a face).
    normal: Vector,
    sd: f32,
    next: Vector,
    ok: bool,
}

/// Spherical interpolation between unit vectors `a` and `b` at angle `theta`.
fn slerp(a: Vector, b: Vector, theta: f32, u: f32) -> Vector {
    let st = theta.sin();
    (a * ((1.0 - u) * theta).sin() + b * (u * theta).sin()) / st
}

/// Dense candidates on the level set, each with the area it stands for: each face offset along
/// its normal (a jittered lattice of step `g`), fans of directions around every crease (the arcs
/// behind concave edges) and caps of directions around every vertex (the patches behind concave
/// corners). A seed is kept only where its surface point is the closest one (see
/// [`Level::classify`]), so the kept candidates partition the level set and their areas add up to
/// its area.
fn candidates(level: &Level, g: f32, p: &Params) -> Vec<(Vector, f32)> {
    let surf = level.surf;
    let t = level.level;
    // Seeds: surface point, direction, area, and whether it is on a face (rather than around
    // an edge or a vertex).
    let mut seeds: Vec<(Vector, Vector, f32, bool)> = Vec::new();
    let mut push = |x: Vector, dir: Vector, area: f32, face: bool| seeds.push((x, dir, area, face));
    let verts = surf.mesh.vertices();
    let crop = p.region.map(|(lo, hi)| {
        let m = Vector::splat(t.abs() + 2.0 * g);
        (lo - m, hi + m)
    });
    let near_region = |pts: &[Vector]| match crop {
        Some((lo, hi)) => {
            let a = pts.iter().fold(Vector::splat(f32::MAX), |m, &v| m.min(v));
            let b = pts.iter().fold(Vector::splat(f32::MIN), |m, &v| m.max(v));
            a.cmple(hi).all() && b.cmpge(lo).all()
        }
        None => true,
    };
    // Faces.
    for (k, tri) in surf.mesh.indices().iter().enumerate() {
        let n = surf.normals[k];
        let [a, b, c] = tri.map(|i| verts[i as usize]);
        if n == Vector::ZERO || !near_region(&[a, b, c]) {
            continue;
        }
        // A jittered lattice of step `g` in the triangle's plane: one point per lattice cell, at
        // a pseudo-random place in the cell, kept if inside the triangle.
        let e1 = (b - a).normalize();
        let e2 = n.cross(e1);
        let uv = |x: Vector| ((x - a).dot(e1), (x - a).dot(e2));
        let (pb, pc) = (uv(b), uv(c));
        let (umin, umax) = (pb.0.min(pc.0).min(0.0), pb.0.max(pc.0).max(0.0));
        let vmax = pc.1;
        let area2 = pb.0 * pc.1 - pb.1 * pc.0;
        let (i0, i1) = ((umin / g).floor() as i64, (umax / g).ceil() as i64);
        let j1 = (vmax / g).ceil() as i64;
        for j in 0..j1 {
            for i in i0..i1 {
                let h =
                    mix(((k as u64) << 40) ^ ((i as u64 & 0xfffff) << 20) ^ (j as u64 & 0xfffff));
                let (ru, rv) = (unit(h), unit(mix(h)));
                let (x, y) = ((i as f32 + ru) * g, (j as f32 + rv) * g);
                // Barycentric coordinates of (x, y) in (0, pb, pc).
                let wb = (x * pc.1 - y * pc.0) / area2;
                let wc = (pb.0 * y - pb.1 * x) / area2;
                if wb >= 0.0 && wc >= 0.0 && wb + wc <= 1.0 {
                    push(a + e1 * x + e2 * y, n, g * g, true);
                }
            }
        }
    }
    if t == 0.0 {
        return seeds
            .par_iter()
            .filter_map(|&(x, dir, area, _)| {
                let (q, _) = level.classify(x, dir)?;
                p.in_region(q).then_some((q, area))
            })
            .collect();
    }
    // Creases: directions between the two face normals, around each point of the edge.
    for &(a, b, n1, n2) in &surf.creases {
        if !near_region(&[a, b]) {
            continue;
        }
        let theta = n1.dot(n2).clamp(-1.0, 1.0).acos();
        if !(1e-4..=PI - 1e-3).contains(&theta) {
            continue;
        }
        // Strata of about g x g (fewer along the edge for a narrow arc).
        let width = theta * t.abs();
        let kk = ((width / g).ceil() as usize).max(1);
        let len = (b - a).length();
        let m = (len * width.min(g) / (g * g)).ceil().max(1.0) as usize;
        let area = (len / m as f32) * (width / kk as f32);
        let salt = mix(a.x.to_bits() as u64 ^ ((b.y.to_bits() as u64) << 32));
        for i in 0..m {
            for k in 0..kk {
                let h = mix(salt ^ ((i as u64) << 20) ^ k as u64);
                let x = a + (b - a) * ((i as f32 + unit(h)) / m as f32);
                let u = (k as f32 + unit(mix(h))) / kk as f32;
                push(x, slerp(n1, n2, theta, u), area, false);
            }
        }
    }
    // Corners: directions in a cap around the mean normal that contains all the normals of the
    // vertex's triangles (spread evenly on a spiral).
    let mut vertex_normals: Vec<Vec<Vector>> = vec![Vec::new(); verts.len()];
    for (k, tri) in surf.mesh.indices().iter().enumerate() {
        let n = surf.normals[k];
        if n == Vector::ZERO {
            continue;
        }
        for &i in tri {
            let list = &mut vertex_normals[i as usize];
            if list.iter().all(|m| m.dot(n) < 1.0 - 1e-7) {
                list.push(n);
            }
        }
    }
    let golden = PI * (3.0 - 5.0f32.sqrt());
    for (vi, list) in vertex_normals.iter().enumerate() {
        if list.len() < 3 || !near_region(&[verts[vi]]) {
            continue;
        }
        let mean = list.iter().copied().sum::<Vector>().try_normalize();
        let cos_rho = match mean {
            Some(m) => list.iter().map(|n| n.dot(m)).fold(1.0f32, f32::min),
            None => -1.0,
        };
        let cos_rho = if cos_rho <= 0.0 { -1.0 } else { cos_rho };
        let mean = mean.unwrap_or(Vector::Y);
        let solid_angle = 2.0 * PI * (1.0 - cos_rho);
        let cap_area = solid_angle * t * t;
        if cap_area <= 0.0 {
            continue;
        }
        let count = (cap_area / (g * g)).ceil().max(1.0) as usize;
        let (u, v) = tangents(mean);
        let x = verts[vi];
        let spin = unit(mix(vi as u64 ^ 0xc0ffee)) * 2.0 * PI;
        for k in 0..count {
            let z = 1.0 - (1.0 - cos_rho) * (k as f32 + 0.5) / count as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = spin + golden * k as f32;
            let dir = mean * z + (u * phi.cos() + v * phi.sin()) * r;
            push(x, dir, cap_area / count as f32, false);
        }
    }
    seeds
        .par_iter()
        .filter_map(|&(x, dir, area, face)| {
            let (q, clamped) = level.classify(x, dir)?;
            // A thin part's medial sheet gets the seeds of the faces on both sides (and those
            // of the edges and vertices around, which add no area).
            let area = match (clamped, face) {
                (false, _) => area,
                (true, true) => 0.5 * area,
                (true, false) => 0.0,
            };
            p.in_region(q).then_some((q, area))
        })
        .collect()
}

/// Relaxes the samples: each iteration moves every sample away from its neighbours closer than
/// [`REPEL_RANGE`] (weight `(1 - d / range)²`) and projects it back onto the level set. A sample
/// whose projection fails (beyond an open border, outside the region) goes to the candidate
/// nearest to where it was pushed, or stays.
fn repel(gens: &mut [Vector], cands: &[Vector], level: &Level, p: &Params) {
    let s = p.s;
    let range = REPEL_RANGE * s;
    for _ in 0..REPEL_ITERATIONS {
        let mut grid = PointHash::new(range);
        for (i, &g) in gens.iter().enumerate() {
            grid.insert(i as u32, g);
        }
        let current: &[Vector] = gens;
        let next: Vec<Option<Vector>> = current
            .par_iter()
            .enumerate()
            .map(|(i, &x)| {
                let mut f = Vector::ZERO;
                grid.for_each_near(x, |j| {
                    let d = x - current[j as usize];
                    let l2 = d.length_squared();
                    if j as usize != i && l2 < range * range && l2 > 0.0 {
                        let w = 1.0 - l2.sqrt() / range;
                        f += d * (w * w * s / l2);
                    }
                });
                let step = f * (REPEL_STEP * s);
                let len = step.length();
                let disp = if len > 0.25 * s {
                    step * (0.25 * s / len)
                } else {
                    step
                };
                if disp == Vector::ZERO {
                    return None;
                }
                // One projection step is exact unless the closest surface feature changes, which
                // the next iteration corrects (the last pass below projects fully). Beyond a
                // border, try shorter moves (sliding along it); in a thin part, project fully.
                [1.0, 0.5, 0.25].into_iter().find_map(|k| {
                    let y = x + disp * k;
                    let st = level.step(y);
                    let q = if (st.next - y).length() <= disp.length() * k + 1e-3 * s {
                        st.ok.then_some(st.next)
                    } else {
                        level.project(y).map(|r| r.0)
                    };
                    q.filter(|&q| p.in_region(q))
                })
            })
            .collect();
        let mut moved = 0.0f32;
        for (g, q) in gens.iter_mut().zip(next) {
            if let Some(q) = q {
                moved = moved.max((q - *g).length());
                *g = q;
            }
        }
        if moved < 1e-3 * s {
            break;
        }
    }
    // Last pass: exact projections; where one fails, the nearest candidate (exact by
    // construction).
    let mut cand_grid = PointHash::new(s);
    for (i, &c) in cands.iter().enumerate() {
        cand_grid.insert(i as u32, c);
    }
    let exact: Vec<Vector> = gens
        .par_iter()
        .map(|&x| {
            level
                .project(x)
                .map(|r| r.0)
                .filter(|&q| p.in_region(q))
                .unwrap_or_else(|| {
                    let mut best = (f32::MAX, x);
                    cand_grid.for_each_near(x, |c| {
                        let d2 = (cands[c as usize] - x).length_squared();
                        if d2 < best.0 {
                            best = (d2, cands[c as usize]);
                        }
                    });
                    best.1
                })
        })
        .collect();
    gens.copy_from_slice(&exact);
}

/// Gives every sample whose nearest neighbour is farther than [`ISOLATED`] (typically in a sharp
/// corner of an open border) a new neighbour: the candidate about one spacing from it that is
/// farthest from all samples, if that is at least [`MIN_KEEP`] from them, or else the nearest
/// place where its nearest neighbour is close enough.
fn befriend_isolated(gens: &mut Vec<Vector>, cands: &[Vector], s: f32) {
    let cell = 1.5 * s;
    let mut grid = PointHash::new(cell);
    for (i, &g) in gens.iter().enumerate() {
        grid.insert(i as u32, g);
    }
    let mut cand_grid = PointHash::new(cell);
    for (i, &c) in cands.iter().enumerate() {
        cand_grid.insert(i as u32, c);
    }
    let nearest = |grid: &PointHash, gens: &[Vector], x: Vector, skip: usize| {
        let mut best = f32::MAX;
        grid.for_each_near(x, |j| {
            if j as usize != skip {
                best = best.min((gens[j as usize] - x).length());
            }
        });
        best
    };
    for i in 0..gens.len() {
        let x = gens[i];
        if nearest(&grid, gens, x, i) <= ISOLATED * s {
            continue;
        }
        let mut best = (MIN_KEEP * s, None);
        cand_grid.for_each_near(x, |c| {
            let q = cands[c as usize];
            let d = (q - x).length();
            if (0.85 * s..=1.15 * s).contains(&d) {
                let m = nearest(&grid, gens, q, usize::MAX);
                if m > best.0 {
                    best = (m, Some(q));
                }
            }
        });
        if let Some(q) = best.1 {
            grid.insert(gens.len() as u32, q);
            gens.push(q);
            continue;
        }
        // No room for a neighbour (a narrow corner): move the sample, as little as possible, to
        // where its nearest neighbour is close enough.
        let mut best = (f32::MAX, None);
        cand_grid.for_each_near(x, |c| {
            let q = cands[c as usize];
            let d = (q - x).length();
            if d < best.0 && (MIN_KEEP * s..=1.2 * s).contains(&nearest(&grid, gens, q, i)) {
                best = (d, Some(q));
            }
        });
        if let Some(q) = best.1 {
            grid.remove(i as u32, x);
            grid.insert(i as u32, q);
            gens[i] = q;
        }
    }
}

/// Adds the points of `cands`, in order, that are at least `r` from every sample (those already
/// there and those added), until there are `target` samples.
fn add_spaced(gens: &mut Vec<Vector>, cands: &[Vector], r: f32, target: usize) {
    let mut grid = PointHash::new(r);
    for (i, &g) in gens.iter().enumerate() {
        grid.insert(i as u32, g);
    }
    for &q in cands {
        if gens.len() >= target {
            break;
        }
        let mut close = false;
        grid.for_each_near(q, |j| {
            if (gens[j as usize] - q).length_squared() < r * r {
                close = true;
            }
        });
        if !close {
            grid.insert(gens.len() as u32, q);
            gens.push(q);
        }
    }
}

/// Samples the level set `signed distance = level` of the mesh `vertices, indices`.
fn sample_mesh(
    vertices: Vec<Vector>,
    indices: Vec<[u32; 3]>,
    level: f32,
    p: &Params,
    out: &mut Vec<Vector>,
) -> SphResult<()> {
    let s = p.s;
    let (vertices, indices) = match p.region {
        Some((lo, hi)) => {
            let m = Vector::splat(level.abs() + 3.0 * s);
            let (lo, hi) = (lo - m, hi + m);
            let kept: Vec<[u32; 3]> = indices
                .into_iter()
                .filter(|t| {
                    let [a, b, c] = t.map(|i| vertices[i as usize]);
                    a.min(b).min(c).cmple(hi).all() && a.max(b).max(c).cmpge(lo).all()
                })
                .collect();
            (vertices, kept)
        }
        None => (vertices, indices),
    };
    // Keep only the referenced vertices.
    let mut remap = vec![u32::MAX; vertices.len()];
    let mut used = Vec::new();
    let indices: Vec<[u32; 3]> = indices
        .iter()
        .map(|t| {
            t.map(|i| {
                if remap[i as usize] == u32::MAX {
                    remap[i as usize] = used.len() as u32;
                    used.push(vertices[i as usize]);
                }
                remap[i as usize]
            })
        })
        .collect();
    let vertices = used;
    let area: f32 = indices
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    // The inset surface of a grown round shape is larger than the inner mesh.
    let grown = if level > 0.0 {
        area + 4.0 * PI * level * level + level * area.sqrt() * 8.0
    } else {
        area
    };
    p.check_budget(grown)?;
    let Some(surf) = Surface::new(&vertices, &indices, s) else {
        return Ok(());
    };
    let level = Level {
        surf: &surf,
        level,
        s,
    };
    let g = CANDIDATE_STEP * s;
    let dense = candidates(&level, g, p);
    let area: f32 = dense.iter().map(|c| c.1).sum();
    let target = (area / (s * s)).round().max(1.0);
    // The candidates in a fixed pseudo-random order.
    let mut order: Vec<u32> = (0..dense.len() as u32).collect();
    order.sort_by_key(|&i| mix(i as u64 ^ 0x5eed_0002));
    let cands: Vec<Vector> = order.iter().map(|&i| dense[i as usize].0).collect();
    // Initial samples: a maximal Poisson-disk set (about 0.9 sample per spacing²), cut down or
    // completed at a smaller radius to one sample per spacing² of area.
    let target = target as usize;
    let mut gens = Vec::new();
    add_spaced(&mut gens, &cands, SEED_RADIUS * s, usize::MAX);
    gens.truncate(target);
    for k in 1..=3 {
        if gens.len() >= target {
            break;
        }
        let r = SEED_RADIUS * s * (1.0 - 0.05 * k as f32);
        add_spaced(&mut gens, &cands, r, target);
    }
    repel(&mut gens, &cands, &level, p);
    // Guarantees: no two samples closer than MIN_KEEP, no candidate farther than FILL_RADIUS
    // from a sample.
    let mut gens = poisson(&gens, MIN_KEEP * s, 0);
    add_spaced(&mut gens, &cands, FILL_RADIUS * s, usize::MAX);
    befriend_isolated(&mut gens, &cands, s);
    out.extend(gens);
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Compounds
// ---------------------------------------------------------------------------------------------

fn sample_compound(
    parts: &[(Pose, parry3d::shape::SharedShape)],
    p: &Params,
    out: &mut Vec<Vector>,
) -> SphResult<()> {
    let s = p.s;
    let min_gap = MIN_GAP * s;
    let aabbs: Vec<Aabb> = parts
        .iter()
        .map(|(pose, sh)| sh.compute_aabb(pose))
        .collect();
    let mut accepted: Vec<Vector> = Vec::new();
    let mut grid = PointHash::new(min_gap);
    for (k, (pose, shape)) in parts.iter().enumerate() {
        let region = p.region.map(|(lo, hi)| {
            let corners = Aabb::new(lo, hi).vertices();
            let local: Vec<Vector> = corners
                .iter()
                .map(|&c| pose.inverse_transform_point(c))
                .collect();
            let a = local.iter().fold(Vector::splat(f32::MAX), |m, &v| m.min(v));
            let b = local.iter().fold(Vector::splat(f32::MIN), |m, &v| m.max(v));
            (a, b)
        });
        let sub = Params { region, ..*p };
        let mut local = Vec::new();
        sample_into(shape.as_ref(), &sub, &mut local)?;
        let first_new = accepted.len();
        for q in local {
            // The surface point this sample stands behind, nudged outward.
            let proj = shape.project_local_point(q, false);
            let delta = proj.point - q;
            let dist = delta.length();
            let probe = if dist > 1e-3 * s {
                proj.point + delta / dist * (0.02 * s)
            } else {
                q
            };
            let probe = pose.transform_point(probe);
            let covered = parts.iter().enumerate().any(|(j, (pj, sj))| {
                j != k && aabbs[j].contains_local_point(probe) && sj.contains_point(pj, probe)
            });
            if covered {
                continue;
            }
            let qc = pose.transform_point(q);
            let mut close = false;
            grid.for_each_near(qc, |i| {
                if (i as usize) < first_new && (accepted[i as usize] - qc).length() < min_gap {
                    close = true;
                }
            });
            if !close {
                grid.insert(accepted.len() as u32, qc);
                accepted.push(qc);
            }
        }
    }
    out.extend(accepted);
    Ok(())
}
