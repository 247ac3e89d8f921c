//! Boundary sampling of Parry shapes (`sleepy_sph::boundary::sample_shape`).
//!
//! Every shape test checks, for every sample:
//! - **accuracy**: its distance to the inset surface is at most 1 % of the spacing, measured
//!   independently of the sampler (Parry's exact point projections on the original shape, or the
//!   face planes of a convex polyhedron), and it is on the inner side;
//! - **spacing**: its nearest neighbour is 0.8 to 1.3 spacings away;
//! - **count**: the number of samples is within 12 % of `inset surface area / spacing²` (the
//!   area computed analytically, or from an independently built inset polyhedron). The
//!   structured samplers (lattices, rings) round the number of rows and of points per ring of
//!   each patch to the nearest integer, which changes the local density by up to `1 / (2 rows)`
//!   per direction (up to 5 % each way for patches of ten spacings, the size of the smallest
//!   patches here), and a closed lattice has a few more points than cells; the mesh path sizes
//!   its sample set from an unbiased estimate of the area (about 1 %);
//! - **coverage** (hole detector): the same shape sampled at half the spacing (same inset in
//!   metres) has no point farther than 0.9 spacing from a sample (a square lattice of step `s`
//!   has covering radius 0.71 `s`, a hexagonal packing at one point per `s²` 0.62 `s`; a single
//!   missing sample would leave a hole of about 1.0 `s`).
//!
//! Each test prints `n, NN min/mean/max (in spacings), max distance error (in % of the
//! spacing), count ratio, coverage, time`.

use parry3d::math::Pose;
use parry3d::query::PointQuery;
use parry3d::shape::{
    Ball, Capsule, Compound, Cone, ConvexPolyhedron, Cuboid, Cylinder, HalfSpace, HeightField,
    RoundShape, Segment, Shape, SharedShape, TriMesh, TriMeshFlags,
};
use parry3d::utils::Array2;
use sleepy_sph::SphError;
use sleepy_sph::boundary::{SamplingOptions, sample_shape};
use sleepy_sph::math::Vector;
use std::f32::consts::PI;
use std::time::Instant;

const S: f32 = 0.05;

fn opts() -> SamplingOptions {
    SamplingOptions::new(S)
}

fn d() -> f32 {
    opts().inset
}

/// Nearest-neighbour distance of every point (brute force over a sorted sweep).
fn nearest_distances(points: &[Vector]) -> Vec<f32> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| points[a].x.total_cmp(&points[b].x));
    let mut nn = vec![f32::MAX; points.len()];
    for (k, &i) in order.iter().enumerate() {
        let p = points[i];
        for &j in &order[k + 1..] {
            let q = points[j];
            if q.x - p.x > nn[i] && q.x - p.x > 3.0 * S {
                break;
            }
            let dd = (p - q).length();
            nn[i] = nn[i].min(dd);
            nn[j] = nn[j].min(dd);
        }
    }
    // The sweep stops early for `i`, but every pair closer than 3 S is visited.
    nn
}

/// Largest distance from a point of `reference` to its nearest point of `points`.
fn covering_radius(points: &[Vector], reference: &[Vector]) -> f32 {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| points[a].x.total_cmp(&points[b].x));
    let xs: Vec<f32> = order.iter().map(|&i| points[i].x).collect();
    let mut worst = 0.0f32;
    for &r in reference {
        let mut best = f32::MAX;
        let start = xs.partition_point(|&x| x < r.x - 3.0 * S);
        for (k, &x) in xs.iter().enumerate().skip(start) {
            if x > r.x + 3.0 * S {
                break;
            }
            best = best.min((points[order[k]] - r).length());
        }
        worst = worst.max(best);
    }
    worst
}

struct Check {
    /// Inset surface area in m².
    area: f32,
    /// Whether to run the half-spacing coverage check.
    coverage: bool,
    count_tolerance: f32,
}

impl Check {
    fn area(area: f32) -> Self {
        Self {
            area,
            coverage: true,
            count_tolerance: 0.12,
        }
    }
}

/// Samples `shape`, checks the requirements listed in the file docs and returns the samples.
/// `error(q)` is the sample's distance to the inset surface (metres), or `f32::INFINITY` if it is
/// on the wrong side.
fn check(
    name: &str,
    shape: &dyn Shape,
    options: SamplingOptions,
    check: Check,
    error: impl Fn(Vector) -> f32,
) -> Vec<Vector> {
    let s = options.spacing;
    let t0 = Instant::now();
    let points = sample_shape(shape, &options).unwrap();
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    assert!(points.len() >= 2, "{name}: only {} samples", points.len());
    let nn = nearest_distances(&points);
    let (nn_min, nn_max) = nn
        .iter()
        .fold((f32::MAX, 0.0f32), |(a, b), &x| (a.min(x), b.max(x)));
    let nn_mean = nn.iter().sum::<f32>() / nn.len() as f32;
    let errors: Vec<f32> = points.iter().map(|&q| error(q)).collect();
    let (worst, max_err) = errors
        .iter()
        .enumerate()
        .fold((0, 0.0f32), |m, (i, &e)| if e > m.1 { (i, e) } else { m });
    let expected = check.area / (s * s);
    let ratio = points.len() as f32 / expected;
    let cover = if check.coverage {
        let fine = sample_shape(
            shape,
            &SamplingOptions {
                spacing: 0.5 * s,
                ..options
            },
        )
        .unwrap();
        covering_radius(&points, &fine) / s
    } else {
        f32::NAN
    };
    println!(
        "{name}: n {} | NN min {:.3} mean {:.3} max {:.3} | max dist error {:.4} % | \
         count {:.3} x area/s² ({expected:.0}) | coverage {cover:.3} | {ms:.1} ms",
        points.len(),
        nn_min / s,
        nn_mean / s,
        nn_max / s,
        100.0 * max_err / s,
        ratio,
    );
    assert!(
        max_err <= 0.01 * s,
        "{name}: sample {:?} is {} spacings off the inset surface",
        points[worst],
        max_err / s
    );
    for (i, &x) in nn.iter().enumerate() {
        assert!(
            (0.8 * s..=1.3 * s).contains(&x),
            "{name}: sample {:?} has its nearest neighbour {} spacings away",
            points[i],
            x / s
        );
    }
    assert!(
        (ratio - 1.0).abs() <= check.count_tolerance,
        "{name}: {} samples, expected about {expected:.0}",
        points.len()
    );
    if check.coverage {
        assert!(cover <= 0.9, "{name}: a hole of radius {cover} spacings");
    }
    points
}

/// Distance error for a closed solid whose distance to the surface Parry computes exactly.
fn solid_error(shape: &dyn PointQuery, inset: f32) -> impl Fn(Vector) -> f32 + '_ {
    move |q| {
        let proj = shape.project_local_point(q, false);
        if !proj.is_inside && inset > 0.0 {
            return f32::INFINITY;
        }
        ((proj.point - q).length() - inset).abs()
    }
}

fn triangles_area(vertices: &[Vector], indices: &[[u32; 3]]) -> f32 {
    indices
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum()
}

// ---------------------------------------------------------------------------------------------

#[test]
fn sampling_cuboid() {
    let he = Vector::new(0.5, 0.3, 0.2);
    let cuboid = Cuboid::new(he);
    let inner = (he - Vector::splat(d())) * 2.0;
    let area = 2.0 * (inner.x * inner.y + inner.y * inner.z + inner.z * inner.x);
    check(
        "cuboid",
        &cuboid,
        opts(),
        Check::area(area),
        solid_error(&cuboid, d()),
    );
}

#[test]
fn sampling_ball() {
    let ball = Ball::new(0.4);
    let r = 0.4 - d();
    check(
        "ball",
        &ball,
        opts(),
        Check::area(4.0 * PI * r * r),
        solid_error(&ball, d()),
    );
}

#[test]
fn sampling_capsule() {
    // A tilted capsule, to exercise the frame of an arbitrary segment.
    let capsule = Capsule::new(
        Vector::new(-0.2, -0.1, 0.05),
        Vector::new(0.25, 0.3, -0.1),
        0.2,
    );
    let hh = 0.5 * capsule.segment.length();
    let r = 0.2 - d();
    let area = 4.0 * PI * r * r + 2.0 * PI * r * 2.0 * hh;
    check(
        "capsule",
        &capsule,
        opts(),
        Check::area(area),
        solid_error(&capsule, d()),
    );
}

#[test]
fn sampling_cylinder() {
    let cylinder = Cylinder::new(0.3, 0.25);
    let (h, r) = (0.3 - d(), 0.25 - d());
    let area = 2.0 * PI * r * r + 2.0 * PI * r * 2.0 * h;
    check(
        "cylinder",
        &cylinder,
        opts(),
        Check::area(area),
        solid_error(&cylinder, d()),
    );
}

#[test]
fn sampling_cone() {
    let (hh, r) = (0.35, 0.3);
    let cone = Cone::new(hh, r);
    let slant = (r * r + 4.0 * hh * hh).sqrt();
    let sin_a = r / slant;
    let h = (hh - d() / sin_a) - (-hh + d());
    let rb = h * r / (2.0 * hh);
    let area = PI * rb * rb + PI * rb * (rb * rb + h * h).sqrt();
    check(
        "cone",
        &cone,
        opts(),
        Check::area(area),
        solid_error(&cone, d()),
    );
}

/// Planes `(normal, offset)` of a convex polyhedron's faces (`normal . x <= offset` inside).
fn planes(cp: &ConvexPolyhedron) -> Vec<(Vector, f32)> {
    cp.faces()
        .iter()
        .map(|f| {
            let v = cp.vertices_adj_to_face()[f.first_vertex_or_edge as usize];
            (f.normal, f.normal.dot(cp.points()[v as usize]))
        })
        .collect()
}

/// Distance from an inside point to the boundary of the convex polyhedron with these planes.
fn plane_depth(planes: &[(Vector, f32)], q: Vector) -> f32 {
    planes
        .iter()
        .map(|&(n, o)| o - n.dot(q))
        .fold(f32::MAX, f32::min)
}

/// The convex polyhedron with every plane moved inward by `d` (its vertices are the feasible
/// intersections of three planes).
fn eroded(planes: &[(Vector, f32)], d: f32) -> ConvexPolyhedron {
    let shifted: Vec<(Vector, f32)> = planes.iter().map(|&(n, o)| (n, o - d)).collect();
    let mut points = Vec::new();
    for i in 0..shifted.len() {
        for j in i + 1..shifted.len() {
            for k in j + 1..shifted.len() {
                let (a, b, c) = (shifted[i], shifted[j], shifted[k]);
                let m = parry3d::math::Mat3::from_cols(a.0, b.0, c.0).transpose();
                if m.determinant().abs() < 1e-6 {
                    continue;
                }
                let x = m.inverse() * Vector::new(a.1, b.1, c.1);
                if shifted.iter().all(|&(n, o)| n.dot(x) <= o + 1e-5) {
                    points.push(x);
                }
            }
        }
    }
    ConvexPolyhedron::from_convex_hull(&points).unwrap()
}

fn polyhedron_area(cp: &ConvexPolyhedron) -> f32 {
    let (v, i) = cp.to_trimesh();
    triangles_area(&v, &i)
}

/// An irregular convex polyhedron with edges of very different dihedral angles.
fn gem() -> ConvexPolyhedron {
    let mut pts = vec![
        Vector::new(0.0, 0.45, 0.0),
        Vector::new(0.0, -0.35, 0.05),
        Vector::new(0.05, 0.0, 0.4),
    ];
    for k in 0..7 {
        let a = 2.0 * PI * k as f32 / 7.0 + 0.3;
        let r = 0.45 + 0.08 * (3.0 * a).sin();
        pts.push(Vector::new(
            r * a.cos(),
            0.12 * (2.0 * a).cos(),
            0.8 * r * a.sin(),
        ));
    }
    ConvexPolyhedron::from_convex_hull(&pts).unwrap()
}

#[test]
fn sampling_convex() {
    let cp = gem();
    let pl = planes(&cp);
    let area = polyhedron_area(&eroded(&pl, d()));
    check("convex", &cp, opts(), Check::area(area), |q| {
        (plane_depth(&pl, q) - d()).abs()
    });
}

/// A closed L-shaped prism: the L polygon `[0,w]x[0,h]` minus `[a,w]x[b,h]`, extruded along
/// `z` over `[0, depth]`. It has a concave (reflex) edge, behind which the inset surface is a
/// quarter cylinder.
fn l_prism(w: f32, h: f32, a: f32, b: f32, depth: f32) -> (Vec<Vector>, Vec<[u32; 3]>) {
    let poly = [[0.0, 0.0], [w, 0.0], [w, b], [a, b], [a, h], [0.0, h]];
    let mut v = Vec::new();
    for z in [0.0, depth] {
        for p in poly {
            v.push(Vector::new(p[0], p[1], z));
        }
    }
    let caps = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]];
    let mut idx = Vec::new();
    for c in caps {
        idx.push([c[0], c[2], c[1]]); // bottom, facing -z
        idx.push([c[0] + 6, c[1] + 6, c[2] + 6]); // top, facing +z
    }
    for i in 0..6u32 {
        let j = (i + 1) % 6;
        idx.push([i, j, j + 6]);
        idx.push([i, j + 6, i + 6]);
    }
    (v, idx)
}

#[test]
fn sampling_trimesh() {
    let (w, h, a, b, depth) = (0.8, 0.7, 0.35, 0.3, 0.4);
    let (v, i) = l_prism(w, h, a, b, depth);
    // Without ORIENTED: the sampler must not rely on the mesh's own flags.
    let mesh = TriMesh::new(v.clone(), i.clone()).unwrap();
    let oracle = TriMesh::with_flags(v, i, TriMeshFlags::ORIENTED).unwrap();
    let dd = d();
    // The eroded L polygon: perimeter and area (a quarter arc of radius d at the reflex corner).
    let perimeter = (w - 2.0 * dd)
        + (b - 2.0 * dd)
        + (w - dd - a)
        + 0.5 * PI * dd
        + (h - dd - b)
        + (a - 2.0 * dd)
        + (h - 2.0 * dd);
    let poly_area =
        (w - 2.0 * dd) * (h - 2.0 * dd) - (w - a) * (h - b) + dd * dd * (1.0 - PI / 4.0);
    let area = 2.0 * poly_area + perimeter * (depth - 2.0 * dd);
    let pts = check(
        "trimesh (closed L prism)",
        &mesh,
        opts(),
        Check::area(area),
        solid_error(&oracle, dd),
    );
    // Samples on the arc behind the reflex edge exist.
    let corner = Vector::new(a, b, 0.0);
    let on_arc = pts
        .iter()
        .filter(|q| {
            let r = Vector::new(q.x - corner.x, q.y - corner.y, 0.0);
            q.x < a && q.y < b && (r.length() - dd).abs() < 0.01 * S
        })
        .count();
    assert!(on_arc > 0, "no sample on the arc behind the concave edge");
}

/// An open box (floor and four walls, no lid) with its normals pointing into the box: the solid
/// is outside, like the walls of a tank.
fn open_box(w: f32, h: f32, depth: f32) -> (Vec<Vector>, Vec<[u32; 3]>) {
    let c = |x: f32, y: f32, z: f32| Vector::new(x * w, y * h, z * depth);
    let v = vec![
        c(0.0, 0.0, 0.0),
        c(1.0, 0.0, 0.0),
        c(1.0, 0.0, 1.0),
        c(0.0, 0.0, 1.0),
        c(0.0, 1.0, 0.0),
        c(1.0, 1.0, 0.0),
        c(1.0, 1.0, 1.0),
        c(0.0, 1.0, 1.0),
    ];
    // Each quad (a, b, c, d) counter-clockwise seen from inside the box.
    let quads = [
        [0, 3, 2, 1], // floor, normal +y
        [0, 1, 5, 4], // z = 0 wall, normal +z
        [1, 2, 6, 5], // x = w wall, normal -x
        [2, 3, 7, 6], // z = depth wall, normal -z
        [3, 0, 4, 7], // x = 0 wall, normal +x
    ];
    let mut idx = Vec::new();
    for q in quads {
        idx.push([q[0], q[1], q[2]]);
        idx.push([q[0], q[2], q[3]]);
    }
    (v, idx)
}

#[test]
fn sampling_trimesh_open() {
    let (w, h, depth) = (0.9, 0.5, 0.6);
    let (v, i) = open_box(w, h, depth);
    let mesh = TriMesh::new(v.clone(), i.clone()).unwrap();
    let oracle = TriMesh::with_flags(v.clone(), i.clone(), TriMeshFlags::ORIENTED).unwrap();
    // Check the winding: the floor's normal points up, into the box.
    assert!(oracle.triangle(0).normal().unwrap().y > 0.99);
    let dd = d();
    let area = w * depth
        + 2.0 * (w + depth) * h
        + 0.5 * PI * dd * (2.0 * w + 2.0 * depth)
        + 0.5 * PI * dd * 4.0 * h
        + 4.0 * 0.5 * PI * dd * dd;
    let pts = check(
        "trimesh (open box)",
        &mesh,
        opts(),
        Check::area(area),
        solid_error(&oracle, dd),
    );
    // Behind the walls (outside the box), none above the open top.
    for q in &pts {
        let inside_box = q.x > 0.0 && q.x < w && q.y > 0.0 && q.z > 0.0 && q.z < depth;
        assert!(!inside_box, "sample {q:?} is on the fluid side");
        assert!(q.y <= h + 1e-4, "sample {q:?} above the open rim");
    }
}

fn bumpy_heights(n: usize, amp: f32) -> Array2<f32> {
    let mut data = Vec::with_capacity(n * n);
    // Column-major (i + j * nrows), i along z and j along x.
    for j in 0..n {
        for i in 0..n {
            let (u, v) = (j as f32 / (n - 1) as f32, i as f32 / (n - 1) as f32);
            data.push(amp * ((2.0 * PI * u).sin() * (1.5 * PI * v).cos() + 0.5 * (3.0 * u + v)));
        }
    }
    Array2::new(n, n, data)
}

#[test]
fn sampling_heightfield() {
    let hf = HeightField::new(bumpy_heights(31, 0.06), Vector::new(1.5, 1.0, 1.2));
    let (v, i) = hf.to_trimesh();
    let area = triangles_area(&v, &i);
    let dd = d();
    check("heightfield", &hf, opts(), Check::area(area), |q| {
        let proj = hf.project_local_point(q, false);
        if proj.point.y <= q.y {
            return f32::INFINITY; // not below the surface
        }
        ((proj.point - q).length() - dd).abs()
    });
}

#[test]
fn sampling_region() {
    // A 20 m x 20 m heightfield (160 000 samples in full); only a 1 m x 1 m patch is needed.
    let hf = HeightField::new(bumpy_heights(401, 0.3), Vector::new(20.0, 1.0, 20.0));
    let lo = Vector::new(2.0, -5.0, -3.0);
    let hi = Vector::new(3.0, 5.0, -2.0);
    let options = opts().with_region(lo, hi);
    let t0 = Instant::now();
    let pts = sample_shape(&hf, &options).unwrap();
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let nn = nearest_distances(&pts);
    let (nn_min, nn_max) = nn
        .iter()
        .fold((f32::MAX, 0.0f32), |(a, b), &x| (a.min(x), b.max(x)));
    println!(
        "region (heightfield): {} samples in {ms:.1} ms, NN {:.3}..{:.3}",
        pts.len(),
        nn_min / S,
        nn_max / S
    );
    assert!(pts.iter().all(|q| q.cmpge(lo).all() && q.cmple(hi).all()));
    // The patch is nearly flat over 1 m: about 1 m² / s² samples (its slope adds a few %).
    let expected = 1.0 / (S * S);
    assert!(
        (pts.len() as f32 / expected - 1.0).abs() < 0.15,
        "{} samples, expected about {expected}",
        pts.len()
    );
    assert!(nn_min >= 0.8 * S && nn_max <= 1.3 * S);
    for &q in &pts {
        let proj = hf.project_local_point(q, false);
        assert!(((proj.point - q).length() - d()).abs() <= 0.01 * S);
    }
    assert!(ms < 2000.0, "region sampling took {ms} ms");

    // The same surface as a triangle mesh (320 000 triangles).
    let (v, i) = hf.to_trimesh();
    let mesh = TriMesh::new(v, i).unwrap();
    let t0 = Instant::now();
    let pts_mesh = sample_shape(&mesh, &options).unwrap();
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    println!("region (trimesh): {} samples in {ms:.1} ms", pts_mesh.len());
    assert!(
        pts_mesh
            .iter()
            .all(|q| q.cmpge(lo).all() && q.cmple(hi).all())
    );
    assert!((pts_mesh.len() as f32 / expected - 1.0).abs() < 0.15);

    // A large cuboid floor restricted to a region.
    let floor = Cuboid::new(Vector::new(50.0, 0.5, 50.0));
    let pts = sample_shape(
        &floor,
        &opts().with_region(Vector::new(0.0, 0.0, 0.0), Vector::new(1.0, 1.0, 1.0)),
    )
    .unwrap();
    assert!(pts.iter().all(|q| (q.y - (0.5 - d())).abs() < 1e-5));
    assert!(
        (pts.len() as f32 / expected - 1.0).abs() < 0.1,
        "{}",
        pts.len()
    );
}

/// A compound of disjoint, rotated parts: every sample is inside exactly one part, at `inset`
/// from its surface, and at `inset` from the compound's surface.
#[test]
fn sampling_compound() {
    let parts = vec![
        (Pose::identity(), SharedShape::cuboid(0.3, 0.15, 0.2)),
        (
            Pose::new(Vector::new(0.9, 0.1, 0.0), Vector::new(0.3, 0.5, 0.1)),
            SharedShape::ball(0.25),
        ),
        (
            Pose::new(Vector::new(0.0, 0.7, 0.2), Vector::new(0.0, 0.0, 1.1)),
            SharedShape::capsule_y(0.2, 0.15),
        ),
        (
            Pose::new(Vector::new(-0.8, 0.0, 0.1), Vector::new(0.7, 0.0, 0.4)),
            SharedShape::cylinder(0.2, 0.2),
        ),
    ];
    let compound = Compound::new(parts.clone());
    let dd = d();
    let area = {
        let b = Vector::new(0.6, 0.3, 0.4) - Vector::splat(2.0 * dd);
        let r_ball = 0.25 - dd;
        let r_cap = 0.15 - dd;
        let (h_cyl, r_cyl) = (0.2 - dd, 0.2 - dd);
        2.0 * (b.x * b.y + b.y * b.z + b.z * b.x)
            + 4.0 * PI * r_ball * r_ball
            + 4.0 * PI * r_cap * r_cap
            + 2.0 * PI * r_cap * 0.4
            + 2.0 * PI * r_cyl * r_cyl
            + 2.0 * PI * r_cyl * 2.0 * h_cyl
    };
    check("compound", &compound, opts(), Check::area(area), |q| {
        let inside: Vec<f32> = parts
            .iter()
            .filter(|(pose, sh)| sh.contains_point(pose, q))
            .map(|(pose, sh)| sh.distance_to_point(pose, q, false).abs())
            .collect();
        if inside.len() != 1 {
            return f32::INFINITY;
        }
        let via_compound = compound.distance_to_local_point(q, false).abs();
        (inside[0] - dd).abs().max((via_compound - dd).abs())
    });
}

/// Distance from `q` to the outside of a union of boxes `(min, max)` (exact: the complement of
/// a union of boxes is a union of intersections of one half-space per box).
fn depth_in_union_of_boxes(boxes: &[(Vector, Vector)], q: Vector) -> f32 {
    if !boxes
        .iter()
        .any(|(lo, hi)| q.cmpge(*lo).all() && q.cmple(*hi).all())
    {
        return -1.0;
    }
    // Half-spaces outside box k: x_a < lo_a or x_a > hi_a, as (lo, hi) bounds.
    let outside = |(lo, hi): (Vector, Vector)| {
        let mut v = Vec::new();
        for a in 0..3 {
            let mut l = Vector::splat(f32::NEG_INFINITY);
            let mut h = Vector::splat(f32::INFINITY);
            h[a] = lo[a];
            v.push((l, h));
            l[a] = hi[a];
            h[a] = f32::INFINITY;
            v.push((l, h));
        }
        v
    };
    let mut regions = vec![(
        Vector::splat(f32::NEG_INFINITY),
        Vector::splat(f32::INFINITY),
    )];
    for &b in boxes {
        let mut next = Vec::new();
        for &(l, h) in &regions {
            for (l2, h2) in outside(b) {
                let (l3, h3) = (l.max(l2), h.min(h2));
                if l3.cmple(h3).all() {
                    next.push((l3, h3));
                }
            }
        }
        regions = next;
    }
    regions
        .iter()
        .map(|&(l, h)| (q - q.clamp(l, h)).length())
        .fold(f32::MAX, f32::min)
}

/// Overlapping and touching parts: an L of two overlapping boxes plus a box touching it face to
/// face. Samples stand only behind the union's outer surface (none on the internal faces, none
/// duplicated on the coplanar faces).
#[test]
fn sampling_compound_overlap() {
    let boxes = [
        (Vector::new(0.0, 0.0, 0.0), Vector::new(1.0, 0.25, 0.4)),
        (Vector::new(0.0, 0.0, 0.0), Vector::new(0.25, 0.8, 0.4)),
        (Vector::new(1.0, 0.0, 0.0), Vector::new(1.3, 0.25, 0.4)),
    ];
    let parts: Vec<(Pose, SharedShape)> = boxes
        .iter()
        .map(|&(lo, hi)| {
            let he = 0.5 * (hi - lo);
            (
                Pose::from_translation(0.5 * (lo + hi)),
                SharedShape::cuboid(he.x, he.y, he.z),
            )
        })
        .collect();
    let compound = Compound::new(parts);
    let dd = d();
    let check_options = Check {
        // The union's outer surface inset: the L prism's (see `sampling_trimesh`), with a box of
        // 1.3 x 0.25 as the bottom bar.
        area: {
            let (w, h, a, b, depth) = (1.3, 0.8, 0.25, 0.25, 0.4);
            let perimeter = (w - 2.0 * dd)
                + (b - 2.0 * dd)
                + (w - dd - a)
                + 0.5 * PI * dd
                + (h - dd - b)
                + (a - 2.0 * dd)
                + (h - 2.0 * dd);
            let poly =
                (w - 2.0 * dd) * (h - 2.0 * dd) - (w - a) * (h - b) + dd * dd * (1.0 - PI / 4.0);
            2.0 * poly + perimeter * (depth - 2.0 * dd)
        },
        // The arc behind the concave junction is not filled, and coplanar faces of different
        // parts have mismatched lattices.
        coverage: false,
        count_tolerance: 0.12,
    };
    check(
        "compound (overlap)",
        &compound,
        opts(),
        check_options,
        |q| (depth_in_union_of_boxes(&boxes, q) - dd).abs(),
    );
}

#[test]
fn sampling_round_cuboid() {
    let (he, b) = (Vector::new(0.35, 0.2, 0.25), 0.1);
    let rc = RoundShape {
        inner_shape: Cuboid::new(he),
        border_radius: b,
    };
    let e = b - d();
    let k = he * 2.0;
    let area = 2.0 * (k.x * k.y + k.y * k.z + k.z * k.x)
        + 2.0 * PI * e * (k.x + k.y + k.z)
        + 4.0 * PI * e * e;
    let inner = Cuboid::new(he);
    check("round cuboid", &rc, opts(), Check::area(area), |q| {
        // Distance to the round surface = distance to the inner cuboid - border radius.
        let proj = inner.project_local_point(q, false);
        if proj.is_inside {
            return f32::INFINITY;
        }
        ((proj.point - q).length() - e).abs()
    });

    // A border thinner than the inset: the samples are the inner cuboid inset by the rest.
    let thin = RoundShape {
        inner_shape: Cuboid::new(he),
        border_radius: 0.01,
    };
    let rest = d() - 0.01;
    let k = (he - Vector::splat(rest)) * 2.0;
    let area = 2.0 * (k.x * k.y + k.y * k.z + k.z * k.x);
    check(
        "round cuboid (thin border)",
        &thin,
        opts(),
        Check::area(area),
        solid_error(&inner, rest),
    );
}

#[test]
fn sampling_round_cylinder() {
    let (hh, r, b) = (0.25, 0.2, 0.12);
    let rc = RoundShape {
        inner_shape: Cylinder::new(hh, r),
        border_radius: b,
    };
    let e = b - d();
    let area = 2.0 * PI * r * r + 4.0 * PI * hh * (r + e) + 2.0 * 2.0 * PI * e * (r * PI / 2.0 + e);
    let inner = Cylinder::new(hh, r);
    check("round cylinder", &rc, opts(), Check::area(area), |q| {
        let proj = inner.project_local_point(q, false);
        if proj.is_inside {
            return f32::INFINITY;
        }
        ((proj.point - q).length() - e).abs()
    });
}

#[test]
fn sampling_round_cone() {
    let (hh, r, b) = (0.3, 0.25, 0.1);
    let rc = RoundShape {
        inner_shape: Cone::new(hh, r),
        border_radius: b,
    };
    let e = b - d();
    let phi = r.atan2(2.0 * hh);
    let slant = (r * r + 4.0 * hh * hh).sqrt();
    // Pappus: 2 pi * integral of rho along the profile.
    let integral = r * r / 2.0
        + e * (r * (phi + PI / 2.0) + e * (phi.sin() + 1.0))
        + slant * (r / 2.0 + e * phi.cos())
        + e * e * (1.0 - phi.sin());
    let area = 2.0 * PI * integral;
    let inner = Cone::new(hh, r);
    check("round cone", &rc, opts(), Check::area(area), |q| {
        let proj = inner.project_local_point(q, false);
        if proj.is_inside {
            return f32::INFINITY;
        }
        ((proj.point - q).length() - e).abs()
    });
}

#[test]
fn sampling_round_convex() {
    let cp = gem();
    let b = 0.08;
    let rc = RoundShape {
        inner_shape: cp.clone(),
        border_radius: b,
    };
    let e = b - d();
    // Steiner: area(P + ball(e)) = area(P) + e * sum(edge length * exterior angle) + 4 pi e².
    let (v, i) = cp.to_trimesh();
    let mesh = TriMesh::with_flags(v.clone(), i.clone(), TriMeshFlags::ORIENTED).unwrap();
    let mut edge_term = 0.0;
    let mut edges: Vec<(u32, u32, Vector)> = Vec::new();
    for t in &i {
        let n = (v[t[1] as usize] - v[t[0] as usize])
            .cross(v[t[2] as usize] - v[t[0] as usize])
            .normalize();
        for (a, c) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            edges.push((a.min(c), a.max(c), n));
        }
    }
    edges.sort_by_key(|x| (x.0, x.1));
    for w in edges.chunks(2) {
        assert_eq!((w[0].0, w[0].1), (w[1].0, w[1].1));
        let len = (v[w[0].0 as usize] - v[w[0].1 as usize]).length();
        edge_term += len * w[0].2.dot(w[1].2).clamp(-1.0, 1.0).acos();
    }
    let area = triangles_area(&v, &i) + e * edge_term + 4.0 * PI * e * e;
    check("round convex", &rc, opts(), Check::area(area), |q| {
        let proj = mesh.project_local_point(q, false);
        if proj.is_inside {
            return f32::INFINITY;
        }
        ((proj.point - q).length() - e).abs()
    });
}

/// Shapes thinner than `2 * inset` (documented clamping): layers merge into one mid-layer.
#[test]
fn sampling_thin() {
    let dd = d();
    // A plate 0.4 spacing thick: one layer at its mid-plane.
    let plate = Cuboid::new(Vector::new(0.4, 0.01, 0.3));
    let pts = sample_shape(&plate, &opts()).unwrap();
    assert!(pts.iter().all(|q| q.y.abs() < 1e-6));
    let nn = nearest_distances(&pts);
    assert!(nn.iter().all(|&x| (0.8 * S..=1.3 * S).contains(&x)));
    // A single open sheet of n x m lattice steps has (n + 1)(m + 1) points.
    let k = 2.0 * (Vector::new(0.4, 0.3, 0.0) - Vector::splat(dd));
    let expected = (k.x / S + 1.0) * (k.y / S + 1.0);
    assert!(
        (pts.len() as f32 / expected - 1.0).abs() < 0.05,
        "{} vs {expected}",
        pts.len()
    );

    // A small ball: its centre.
    let pts = sample_shape(&Ball::new(0.04), &opts()).unwrap();
    assert_eq!(pts, vec![Vector::ZERO]);

    // A thin capsule: its axis.
    let pts = sample_shape(&Capsule::new_x(0.3, 0.03), &opts()).unwrap();
    assert!(pts.iter().all(|q| q.y == 0.0 && q.z == 0.0));

    // The same plate as a triangle mesh: its medial sheet.
    let (v, i) = Cuboid::new(Vector::new(0.4, 0.01, 0.3)).to_trimesh();
    let mesh = TriMesh::new(v, i).unwrap();
    let pts = sample_shape(&mesh, &opts()).unwrap();
    let nn = nearest_distances(&pts);
    let (lo, hi) = nn
        .iter()
        .fold((f32::MAX, 0.0f32), |(a, b), &x| (a.min(x), b.max(x)));
    println!(
        "thin trimesh plate: {} samples, NN {:.3}..{:.3}",
        pts.len(),
        lo / S,
        hi / S
    );
    assert!(
        pts.iter().all(|q| q.y.abs() < 1e-3 * S),
        "off the mid-plane"
    );
    assert!(lo >= 0.8 * S && hi <= 1.3 * S);
    assert!((pts.len() as f32 / (0.8 * 0.6 / (S * S)) - 1.0).abs() < 0.15);
}

#[test]
fn sampling_inset_zero_and_determinism() {
    let cuboid = Cuboid::new(Vector::new(0.3, 0.2, 0.25));
    let options = opts().with_inset(0.0);
    check(
        "cuboid (inset 0)",
        &cuboid,
        options,
        Check::area(2.0 * (0.6 * 0.4 + 0.4 * 0.5 + 0.5 * 0.6)),
        solid_error(&cuboid, 0.0),
    );
    let cp = gem();
    let a = sample_shape(&cp, &opts()).unwrap();
    let b = sample_shape(&cp, &opts()).unwrap();
    assert_eq!(a, b, "sampling must be deterministic");
}

#[test]
fn sampling_halfspace() {
    let hs = HalfSpace::new(Vector::new(0.0, 1.0, 0.0));
    let lo = Vector::new(-0.5, -1.0, -0.5);
    let hi = Vector::new(0.5, 1.0, 0.5);
    let pts = sample_shape(&hs, &opts().with_region(lo, hi)).unwrap();
    assert!(pts.iter().all(|q| (q.y + d()).abs() < 1e-5));
    let nn = nearest_distances(&pts);
    assert!(nn.iter().all(|&x| (0.8 * S..=1.3 * S).contains(&x)));
    assert!((pts.len() as f32 * S * S - 1.0).abs() < 0.15);
}

#[test]
fn sampling_bad_options() {
    let ball = Ball::new(0.5);
    let field = |r: Result<Vec<Vector>, SphError>| match r {
        Err(SphError::InvalidParameter { field, .. }) => field,
        other => panic!("expected an invalid parameter, got {other:?}"),
    };
    for spacing in [0.0, -0.1, f32::NAN, f32::INFINITY] {
        let o = SamplingOptions { spacing, ..opts() };
        assert_eq!(field(sample_shape(&ball, &o)), "sampling.spacing");
    }
    for inset in [-0.01, f32::NAN] {
        assert_eq!(
            field(sample_shape(&ball, &opts().with_inset(inset))),
            "sampling.inset"
        );
    }
    let o = opts().with_region(Vector::new(1.0, 0.0, 0.0), Vector::new(0.0, 1.0, 1.0));
    assert_eq!(field(sample_shape(&ball, &o)), "sampling.region");
    let o = opts().with_region(Vector::ZERO, Vector::new(f32::NAN, 1.0, 1.0));
    assert_eq!(field(sample_shape(&ball, &o)), "sampling.region");
    let hs = HalfSpace::new(Vector::Y);
    assert_eq!(field(sample_shape(&hs, &opts())), "sampling.region");
    let seg = Segment::new(Vector::ZERO, Vector::X);
    assert_eq!(field(sample_shape(&seg, &opts())), "shape");
    let huge = Cuboid::new(Vector::splat(100.0));
    let o = SamplingOptions::new(1e-3);
    let err = sample_shape(&huge, &o).unwrap_err();
    assert_eq!(field(Err(err.clone())), "sampling.spacing");
    println!("{err}");
}

/// The 1 m cube as a triangle mesh (the relaxed mesh path) meets the same requirements as the
/// cuboid path (file docs: accuracy against Parry's exact projection on the cube, spacing, count
/// against the inset cube's area, coverage). Timings of both paths are a benchmark, not a test:
/// `cargo run --release --example sampling_bench`.
#[test]
fn sampling_cube_as_trimesh() {
    let cube = Cuboid::new(Vector::splat(0.5));
    let (v, i) = cube.to_trimesh();
    let mesh = TriMesh::new(v, i).unwrap();
    let side = 1.0 - 2.0 * d();
    check(
        "1 m cube as a trimesh",
        &mesh,
        opts(),
        Check::area(6.0 * side * side),
        solid_error(&cube, d()),
    );
}
