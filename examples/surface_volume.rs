//! The volume a reconstructed surface encloses against the volume of the particles it was
//! reconstructed from: the check behind docs/peers_splashsurf.md (splashsurf meshes of the
//! `--format ply` frames).
//!
//! ```text
//! cargo run --release --example surface_volume -- SCENE PARTICLES MESH [--tolerance 0.05] [--csv FILE]
//! cargo run --release --example surface_volume -- scenes/dam_break.toml \
//!     '/tmp/ss/run/particles_{}.ply' '/tmp/ss/surf/surface_{}.vtk' --csv /tmp/ss/volume.csv
//! ```
//!
//! `PARTICLES` is a particle frame as `sleepy-sph run --format ply` writes it (binary
//! little-endian PLY, `vertex` element with float `x y z` and, if written, float `density`);
//! `MESH` is a triangle mesh in legacy VTK (`UNSTRUCTURED_GRID` of triangles, as splashsurf
//! writes it, or `POLYDATA` polygons), read with vtkio. With `{}` in both, every particle file
//! whose name matches the pattern (digits in place of `{}`) is paired with the mesh of the same
//! index, as splashsurf's sequence mode names them.
//!
//! Per frame it prints the particles' volume `N · spacing³` (the spacing and rest density
//! come from `SCENE`; a particle's mass is `rest_density · spacing³`, so this is also total
//! mass / rest density), `Σ m / ρᵢ` from the frame's densities when the frame carries them,
//! the mesh's enclosed volume by the divergence theorem (`Σ (a · (b × c)) / 6` over the
//! triangles, in f64), their ratio, and whether the mesh is closed: edges used by one triangle
//! only (boundary edges; the volume of an open mesh depends on the origin) and by more than two
//! (non-manifold), and the number of connected pieces (the body of water and its drops). Then
//! min / median / max of the ratio and the frames outside `1 ± tolerance`; the exit code is 1
//! if there are any.

use sleepy_sph::scene::Scene;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use vtkio::Vtk;
use vtkio::model::{CellType, DataSet, VertexNumbers};

type Res<T> = Result<T, String>;

/// Positions (and densities, if present) of a particle frame.
struct Particles {
    positions: Vec<[f32; 3]>,
    densities: Option<Vec<f32>>,
    time: Option<f64>,
}

/// Size in bytes of a PLY scalar type.
fn ply_type_size(t: &str) -> Option<usize> {
    Some(match t {
        "char" | "uchar" | "int8" | "uint8" => 1,
        "short" | "ushort" | "int16" | "uint16" => 2,
        "int" | "uint" | "int32" | "uint32" | "float" | "float32" => 4,
        "double" | "float64" => 8,
        _ => return None,
    })
}

/// Reads a binary little-endian PLY point cloud: the `vertex` element's `x y z` and `density`
/// (which must be `float`); other properties are skipped by size.
fn read_ply(path: &Path) -> Res<Particles> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let err = |m: String| format!("{}: {m}", path.display());
    let end = b"end_header\n";
    let header_len = bytes
        .windows(end.len())
        .position(|w| w == end)
        .ok_or_else(|| err("no `end_header` line".into()))?
        + end.len();
    let header =
        std::str::from_utf8(&bytes[..header_len]).map_err(|_| err("header is not text".into()))?;
    let mut lines = header.lines();
    if lines.next() != Some("ply") {
        return Err(err("not a PLY file".into()));
    }
    let mut count = None;
    let mut in_vertex = false;
    let mut seen_element = false;
    let mut props: Vec<(String, String)> = Vec::new();
    let mut time = None;
    for line in lines {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["format", f, _] if *f != "binary_little_endian" => {
                return Err(err(format!(
                    "format {f}: only binary_little_endian is read"
                )));
            }
            ["comment", c] if c.starts_with("time=") => time = c[5..].parse().ok(),
            ["element", name, n] => {
                if *name == "vertex" {
                    if seen_element {
                        return Err(err("`vertex` must be the first element".into()));
                    }
                    count = Some(n.parse::<usize>().map_err(|e| err(e.to_string()))?);
                }
                in_vertex = *name == "vertex";
                seen_element = true;
            }
            ["property", "list", ..] if in_vertex => {
                return Err(err("list properties in `vertex` are not read".into()));
            }
            ["property", t, name] if in_vertex => props.push((t.to_string(), name.to_string())),
            _ => {}
        }
    }
    let n = count.ok_or_else(|| err("no `vertex` element".into()))?;
    let mut offsets = HashMap::new();
    let mut stride = 0;
    for (t, name) in &props {
        let size = ply_type_size(t).ok_or_else(|| err(format!("unknown type {t}")))?;
        offsets.insert(name.as_str(), (stride, t.as_str()));
        stride += size;
    }
    let float_at = |name: &str| -> Res<Option<usize>> {
        match offsets.get(name) {
            None => Ok(None),
            Some((o, "float" | "float32")) => Ok(Some(*o)),
            Some((_, t)) => Err(err(format!("property {name} is {t}, expected float"))),
        }
    };
    let xyz = [float_at("x")?, float_at("y")?, float_at("z")?];
    let [Some(ox), Some(oy), Some(oz)] = xyz else {
        return Err(err("`vertex` lacks float x, y or z".into()));
    };
    let od = float_at("density")?;
    let body = &bytes[header_len..];
    if body.len() < n * stride {
        return Err(err(format!(
            "{} bytes of data, {n} vertices of {stride} bytes need {}",
            body.len(),
            n * stride
        )));
    }
    let f = |rec: &[u8], o: usize| f32::from_le_bytes(rec[o..o + 4].try_into().unwrap());
    let records = body.chunks_exact(stride).take(n);
    let positions = records
        .clone()
        .map(|r| [f(r, ox), f(r, oy), f(r, oz)])
        .collect();
    let densities = od.map(|o| records.map(|r| f(r, o)).collect());
    Ok(Particles {
        positions,
        densities,
        time,
    })
}

/// A triangle mesh.
struct Mesh {
    points: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
}

/// Splits legacy-style cell lists (`n i_1 .. i_n` each) into triangles; a polygon with more
/// than three corners is fanned, anything with fewer is an error.
fn triangles_of(cells: VertexNumbers, what: &str) -> Res<Vec<[u32; 3]>> {
    let (_, v) = cells.into_legacy();
    let mut out = Vec::with_capacity(v.len() / 4);
    let mut i = 0;
    while i < v.len() {
        let k = v[i] as usize;
        let c = v
            .get(i + 1..i + 1 + k)
            .ok_or_else(|| format!("{what}: truncated cell list"))?;
        if k < 3 {
            return Err(format!("{what}: a cell of {k} vertices"));
        }
        for j in 1..k - 1 {
            out.push([c[0], c[j], c[j + 1]]);
        }
        i += 1 + k;
    }
    Ok(out)
}

/// Reads a legacy VTK triangle mesh.
fn read_vtk_mesh(path: &Path) -> Res<Mesh> {
    let what = path.display().to_string();
    let vtk = Vtk::import(path).map_err(|e| format!("{what}: {e}"))?;
    let (points, triangles) = match vtk.data {
        DataSet::UnstructuredGrid { pieces, .. } => {
            let piece = pieces
                .into_iter()
                .next()
                .ok_or_else(|| format!("{what}: no piece"))?
                .into_loaded_piece_data(None)
                .map_err(|e| format!("{what}: {e}"))?;
            if let Some(t) = piece.cells.types.iter().find(|t| **t != CellType::Triangle) {
                return Err(format!(
                    "{what}: a cell of type {t:?}, only triangles are read"
                ));
            }
            (piece.points, triangles_of(piece.cells.cell_verts, &what)?)
        }
        DataSet::PolyData { pieces, .. } => {
            let piece = pieces
                .into_iter()
                .next()
                .ok_or_else(|| format!("{what}: no piece"))?
                .into_loaded_piece_data(None)
                .map_err(|e| format!("{what}: {e}"))?;
            let polys = piece
                .polys
                .ok_or_else(|| format!("{what}: POLYDATA without POLYGONS"))?;
            (piece.points, triangles_of(polys, &what)?)
        }
        _ => return Err(format!("{what}: neither UNSTRUCTURED_GRID nor POLYDATA")),
    };
    let coords: Vec<f64> = points
        .cast_into()
        .ok_or_else(|| format!("{what}: points are not numbers"))?;
    let points: Vec<[f64; 3]> = coords.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    if let Some(t) = triangles
        .iter()
        .find(|t| t.iter().any(|&i| i as usize >= points.len()))
    {
        return Err(format!(
            "{what}: triangle {t:?} beyond {} points",
            points.len()
        ));
    }
    Ok(Mesh { points, triangles })
}

/// What [`analyse`] finds in a mesh.
struct MeshReport {
    volume: f64,
    boundary_edges: usize,
    nonmanifold_edges: usize,
    pieces: usize,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        parent[i as usize] = parent[parent[i as usize] as usize];
        i = parent[i as usize];
    }
    i
}

/// Enclosed volume, edge use and connected pieces of a mesh.
fn analyse(mesh: &Mesh) -> MeshReport {
    // about the centre of the bounding box: the same volume for a closed mesh, less cancellation
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &mesh.points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let c: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    let rel = |i: u32| {
        let p = mesh.points[i as usize];
        [p[0] - c[0], p[1] - c[1], p[2] - c[2]]
    };
    let mut six_v = 0.0;
    let mut edges: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.triangles.len() * 2);
    let mut parent: Vec<u32> = (0..mesh.points.len() as u32).collect();
    for t in &mesh.triangles {
        let [a, b, d] = [rel(t[0]), rel(t[1]), rel(t[2])];
        let cross = [
            b[1] * d[2] - b[2] * d[1],
            b[2] * d[0] - b[0] * d[2],
            b[0] * d[1] - b[1] * d[0],
        ];
        six_v += a[0] * cross[0] + a[1] * cross[1] + a[2] * cross[2];
        for k in 0..3 {
            let (u, v) = (t[k], t[(k + 1) % 3]);
            *edges.entry((u.min(v), u.max(v))).or_insert(0) += 1;
            let (ru, rv) = (find(&mut parent, u), find(&mut parent, v));
            parent[ru as usize] = rv;
        }
    }
    let mut used = vec![false; mesh.points.len()];
    for t in &mesh.triangles {
        for &i in t {
            used[i as usize] = true;
        }
    }
    let pieces = (0..mesh.points.len() as u32)
        .filter(|&i| used[i as usize] && find(&mut parent, i) == i)
        .count();
    MeshReport {
        volume: six_v / 6.0,
        boundary_edges: edges.values().filter(|&&n| n == 1).count(),
        nonmanifold_edges: edges.values().filter(|&&n| n > 2).count(),
        pieces,
    }
}

/// The (index, particle file, mesh file) triples of the patterns.
fn pairs(particles: &str, mesh: &str) -> Res<Vec<(String, PathBuf, PathBuf)>> {
    if !particles.contains("{}") {
        return Ok(vec![(String::new(), particles.into(), mesh.into())]);
    }
    if !mesh.contains("{}") {
        return Err("with `{}` in PARTICLES, MESH needs one too".into());
    }
    let path = Path::new(particles);
    let name_pattern = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| s.contains("{}"))
        .ok_or("`{}` must be in the file name of PARTICLES")?;
    let (name_prefix, suffix) = name_pattern.split_once("{}").unwrap();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))? {
        let name = entry.map_err(|e| e.to_string())?.file_name();
        let name = name.to_string_lossy();
        let Some(index) = name
            .strip_prefix(name_prefix)
            .and_then(|s| s.strip_suffix(suffix))
        else {
            continue;
        };
        if index.is_empty() || !index.bytes().all(|b| b.is_ascii_digit()) {
            continue;
        }
        out.push((
            index.to_string(),
            dir.join(name.as_ref()),
            PathBuf::from(mesh.replace("{}", index)),
        ));
    }
    if out.is_empty() {
        return Err(format!("no file matches {particles}"));
    }
    out.sort_by_key(|(i, _, _)| i.parse::<u64>().unwrap_or(u64::MAX));
    Ok(out)
}

fn run() -> Res<bool> {
    let mut args = std::env::args().skip(1);
    let mut positional = Vec::new();
    let mut tolerance = 0.05;
    let mut csv_path = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--tolerance" => {
                tolerance = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .ok_or("--tolerance needs a number")?;
            }
            "--csv" => csv_path = Some(args.next().ok_or("--csv needs a file")?),
            "-h" | "--help" => {
                println!(
                    "usage: surface_volume SCENE PARTICLES MESH [--tolerance 0.05] [--csv FILE]"
                );
                return Ok(true);
            }
            _ => positional.push(a),
        }
    }
    let [scene, particles, mesh] = positional.as_slice() else {
        return Err(
            "usage: surface_volume SCENE PARTICLES MESH [--tolerance 0.05] [--csv FILE]".into(),
        );
    };
    let scene = Scene::load(scene).map_err(|e| e.to_string())?;
    let spacing = scene.fluid.spacing as f64;
    let rest_density = scene.fluid.rest_density as f64;
    let particle_volume = spacing.powi(3);
    let particle_mass = rest_density * particle_volume;
    println!(
        "scene {}: spacing {spacing:.6} m, particle volume {particle_volume:.6e} m^3, \
         mass {particle_mass:.6e} kg, rest density {rest_density} kg/m^3",
        scene.name
    );
    println!(
        "{:>6} {:>7} {:>7} {:>11} {:>11} {:>11} {:>7} {:>8} {:>8} {:>5} {:>5} {:>6}",
        "frame",
        "t_s",
        "N",
        "V_part_m3",
        "V_m/rho_m3",
        "V_mesh_m3",
        "ratio",
        "tris",
        "bnd_edg",
        "nonm",
        "piece",
        "flag"
    );
    let mut csv = String::from(
        "frame,time,particles,volume_particles,volume_mass_over_density,volume_mesh,ratio,\
         triangles,boundary_edges,nonmanifold_edges,pieces\n",
    );
    let mut ratios = Vec::new();
    let mut outside = Vec::new();
    let mut open = 0;
    for (index, ppath, mpath) in pairs(particles, mesh)? {
        let p = read_ply(&ppath)?;
        let m = read_vtk_mesh(&mpath)?;
        let r = analyse(&m);
        let n = p.positions.len();
        let v_part = n as f64 * particle_volume;
        let v_rho = p
            .densities
            .as_ref()
            .map(|d| d.iter().map(|&rho| particle_mass / rho as f64).sum::<f64>());
        let ratio = r.volume / v_part;
        let out = (ratio - 1.0).abs() > tolerance;
        let label = if index.is_empty() {
            ppath.display().to_string()
        } else {
            index.clone()
        };
        if out {
            outside.push((label.clone(), ratio));
        }
        if r.boundary_edges > 0 || r.nonmanifold_edges > 0 {
            open += 1;
        }
        let t = p.time.map_or("-".to_string(), |t| format!("{t:.3}"));
        let v_rho_s = v_rho.map_or("-".to_string(), |v| format!("{v:.5e}"));
        println!(
            "{label:>6} {t:>7} {n:>7} {v_part:>11.5e} {v_rho_s:>11} {:>11.5e} {ratio:>7.4} {:>8} {:>8} {:>5} {:>5} {:>6}",
            r.volume,
            m.triangles.len(),
            r.boundary_edges,
            r.nonmanifold_edges,
            r.pieces,
            if out { "OUT" } else { "ok" }
        );
        writeln!(
            csv,
            "{label},{t},{n},{v_part:e},{},{:e},{ratio},{},{},{},{}",
            v_rho.map_or(String::new(), |v| format!("{v:e}")),
            r.volume,
            m.triangles.len(),
            r.boundary_edges,
            r.nonmanifold_edges,
            r.pieces
        )
        .unwrap();
        ratios.push((ratio, label));
    }
    if let Some(path) = csv_path {
        std::fs::write(&path, csv).map_err(|e| format!("{path}: {e}"))?;
    }
    ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
    let k = ratios.len();
    let median = if k % 2 == 1 {
        ratios[k / 2].0
    } else {
        0.5 * (ratios[k / 2 - 1].0 + ratios[k / 2].0)
    };
    println!(
        "{k} frame(s): mesh / particle volume min {:.4} (frame {}), median {median:.4}, \
         max {:.4} (frame {}); {open} mesh(es) not closed",
        ratios[0].0,
        ratios[0].1,
        ratios[k - 1].0,
        ratios[k - 1].1
    );
    if outside.is_empty() {
        println!("all within 1 ± {tolerance}");
    } else {
        let list: Vec<String> = outside
            .iter()
            .map(|(l, r)| format!("{l} ({r:.4})"))
            .collect();
        println!(
            "{} outside 1 ± {tolerance}: {}",
            outside.len(),
            list.join(", ")
        );
    }
    Ok(outside.is_empty())
}

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
