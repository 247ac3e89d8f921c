//! Property test of the scene-file parser (issue 16, "Bad input"; docs/stability.md).
//!
//! [`CASES`] inputs, each one of:
//!
//! - a shipped scene (every `scenes/*.toml`, plus an inline scene with the emitter, drain,
//!   kinematic, probe-rate and paper-sleep keys no shipped file uses), shrunk to a few hundred
//!   particles, with one to three edits of its TOML tree: a key dropped, a value replaced (a
//!   random number, zero, a negative, NaN, ±inf, a huge or subnormal number, a string, a bool,
//!   an array, a table, a date), one element of a vector replaced, or an unknown key added (a
//!   typo of a known key or a new name);
//! - a shipped scene's text (as shipped, comments and all) truncated, with a line dropped,
//!   duplicated or swapped, or a character inserted;
//! - a random TOML document of the scene's tables and keys with random values.
//!
//! For every input: [`Scene::parse`] does not panic; a rejection is a [`SceneError`] that names
//! the field: its `path` is made of the scene keys or keys the text has, or, for
//! text that is not TOML at all, it gives the line of the syntax error, or, for an error about
//! the whole file, its message quotes a key. For a single edit that gives a key a value it can
//! never take (NaN, ±inf, a value of the wrong type) or adds an unknown key, the error must
//! name that very key. A scene that parses is then built ([`Scene::build`]: Rapier bodies,
//! tanks sampled, blocks filled; nothing stepped) and its derived figures computed (counts,
//! memory estimate, speed of sound, time step at rest), without a panic (a panic is caught and
//! turned into a failure); a build error names a field as above. A parsed scene whose memory
//! estimate is over [`BUILD_BUDGET`] is not built (a mutated spacing may ask for billions of
//! particles; `sleepy-sph run` and `check` refuse those against the available memory,
//! tests/cli.rs) and is counted, unless some block, tank or collider certainly needs more than
//! 2³² particles or samples: then the build must refuse it, naming it, before allocating.
//!
//! The inputs come from a fixed seed, so CI sees the same ones every run.

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use sleepy_sph::scene::{Scene, SceneError};
use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;
use toml::{Table, Value};

/// Inputs tried (issue 16 asks for at least 10,000 per target).
const CASES: u32 = 10_000;

/// Largest memory estimate ([`Scene::memory_estimate`]) of a parsed scene that is built, bytes.
const BUILD_BUDGET: u64 = 16 << 20;

/// Particles of a shrunk shipped scene (`fluid.particles`).
const SHRUNK_PARTICLES: i64 = 300;

// ---------------------------------------------------------------------------------------------
// the scene file's vocabulary (scenes/README.md, src/scene/schema.rs)

#[derive(Debug, Clone, Copy, PartialEq)]
enum Ty {
    F,
    I,
    S,
    B,
    V,
    E(&'static [&'static str]),
    Sub(&'static str),
    Arr(&'static str),
}

use Ty::*;

const TABLES: &[(&str, &[(&str, Ty)])] = &[
    (
        "",
        &[
            ("name", S),
            ("description", S),
            ("preset", E(&["fast", "balanced", "accurate"])),
            ("duration", F),
            ("gravity", V),
            ("fluid", Sub("fluid")),
            ("solver", Sub("solver")),
            ("sleep", Sub("sleep")),
            ("rapier", Sub("rapier")),
            ("tank", Arr("tank")),
            ("block", Arr("block")),
            ("body", Arr("body")),
            ("emitter", Arr("emitter")),
            ("drain", Arr("drain")),
            ("probe", Arr("probe")),
            ("output", Sub("output")),
        ],
    ),
    (
        "fluid",
        &[
            ("spacing", F),
            ("particles", I),
            ("rest_density", F),
            ("gamma", F),
            ("speed_of_sound", F),
            ("speed_of_sound_factor", F),
            ("stiffness", F),
            ("viscosity_alpha", F),
            ("kinematic_viscosity", F),
            ("negative_pressure", E(&["clamp", "none", "repulsive"])),
            ("repulsion_k", F),
            (
                "repulsion_reference",
                E(&["mean_neighbor_distance", "rest_spacing"]),
            ),
        ],
    ),
    (
        "solver",
        &[
            ("cfl_factor", F),
            ("force_factor", F),
            ("viscous_factor", F),
            ("max_dt", F),
            ("fixed_dt", F),
            ("domain_min", V),
            ("domain_max", V),
            ("max_substeps_per_frame", I),
            ("neighbor_skin", F),
            ("simd", E(&["auto", "scalar"])),
        ],
    ),
    (
        "sleep",
        &[
            ("mode", E(&["off", "paper", "adaptive"])),
            ("wake_speed", F),
            ("sleep_speed", F),
            ("pressure_change", F),
            ("surface_change", F),
            ("time_until_sleep", F),
            ("flood_speed", F),
            ("energy", F),
            ("pressure", F),
            ("surface_distance", F),
            ("flood_energy", F),
        ],
    ),
    (
        "rapier",
        &[
            ("coupling", E(&["per_frame", "lockstep"])),
            ("fluid_friction", F),
            ("solver_iterations", I),
        ],
    ),
    (
        "tank",
        &[
            ("min", V),
            ("max", V),
            ("closed", B),
            ("fluid_friction", F),
            ("friction", F),
        ],
    ),
    ("block", &[("min", V), ("max", V), ("velocity", V)]),
    (
        "body",
        &[
            ("name", S),
            ("type", E(&["dynamic", "fixed", "kinematic"])),
            ("position", V),
            ("rotation", V),
            ("linear_velocity", V),
            ("angular_velocity", V),
            ("linear_damping", F),
            ("angular_damping", F),
            ("gravity_scale", F),
            ("can_sleep", B),
            ("ccd", B),
            ("coupled", B),
            ("motion", Sub("motion")),
            ("collider", Arr("collider")),
        ],
    ),
    (
        "motion",
        &[
            ("linear_velocity", V),
            ("angular_velocity", V),
            ("amplitude", V),
            ("frequency", F),
        ],
    ),
    (
        "collider",
        &[
            (
                "shape",
                E(&["cuboid", "ball", "capsule", "cylinder", "cone"]),
            ),
            ("half_extents", V),
            ("radius", F),
            ("half_height", F),
            ("position", V),
            ("rotation", V),
            ("density", F),
            ("friction", F),
            ("restitution", F),
        ],
    ),
    (
        "emitter",
        &[
            ("position", V),
            ("velocity", V),
            ("radius", F),
            ("start", F),
            ("stop", F),
        ],
    ),
    ("drain", &[("min", V), ("max", V)]),
    (
        "probe",
        &[
            ("name", S),
            ("kind", E(&["height", "pressure", "body"])),
            ("x", F),
            ("z", F),
            ("point", V),
            ("body", S),
        ],
    ),
    (
        "output",
        &[
            ("fps", F),
            ("probe_rate", F),
            ("format", E(&["vtk", "ply", "none"])),
            ("preview", B),
            ("preview_every", I),
            ("preview_width", I),
            ("preview_height", I),
            (
                "preview_view",
                E(&["front", "back", "side", "top", "oblique"]),
            ),
            ("preview_color", E(&["state", "speed"])),
        ],
    ),
];

fn table_keys(table: &str) -> &'static [(&'static str, Ty)] {
    TABLES
        .iter()
        .find(|t| t.0 == table)
        .map(|t| t.1)
        .unwrap_or_else(|| panic!("no table {table}"))
}

fn is_known_key(k: &str) -> bool {
    TABLES
        .iter()
        .any(|t| t.1.iter().any(|(name, _)| *name == k))
}

/// Unknown keys an edit may add: typos of known keys and new names.
const UNKNOWN_KEYS: &[&str] = &[
    "spacng",
    "Spacing",
    "radiuss",
    "half_extent",
    "duraton",
    "gravity_",
    "wake-speed",
    "velocity2",
    "colour",
    "zz_unknown",
];

/// The inline scene with the keys the shipped files do not use (emitter, drain, kinematic
/// motion, probe rate, paper sleeping, the repulsive force, a fixed speed of sound).
const EXTRA_SCENE: &str = r#"
name = "extra"
duration = 0.5
gravity = [0.0, -9.81, 0.0]

[fluid]
spacing = 0.05
rest_density = 1000.0
gamma = 7.0
speed_of_sound = 20.0
kinematic_viscosity = 1e-6
negative_pressure = "repulsive"
repulsion_k = 0.001
repulsion_reference = "rest_spacing"

[solver]
cfl_factor = 0.4
force_factor = 0.25
viscous_factor = 0.125
max_dt = 0.005
max_substeps_per_frame = 500
neighbor_skin = 0.1
simd = "scalar"
domain_min = [-1.0, -1.0, -1.0]
domain_max = [2.0, 3.0, 2.0]

[sleep]
mode = "paper"
energy = 0.005
pressure = 20.0
surface_distance = 0.35
flood_energy = 0.02

[rapier]
coupling = "per_frame"
fluid_friction = 1.0
solver_iterations = 4

[[tank]]
min = [0.0, 0.0, 0.0]
max = [0.5, 0.5, 0.5]
closed = true
fluid_friction = 0.1
friction = 0.5

[[block]]
min = [0.0, 0.0, 0.0]
max = [0.25, 0.3, 0.25]
velocity = [0.1, 0.0, 0.0]

[[body]]
name = "paddle"
type = "kinematic"
coupled = false
position = [0.4, 0.3, 0.4]
rotation = [0.0, 0.1, 0.0]
linear_damping = 0.1
angular_damping = 0.1
gravity_scale = 1.0
can_sleep = false
ccd = true
[body.motion]
amplitude = [0.05, 0.0, 0.0]
frequency = 5.0
[[body.collider]]
shape = "capsule"
radius = 0.02
half_height = 0.05
position = [0.0, 0.0, 0.0]
rotation = [0.0, 0.0, 0.0]
density = 800.0
friction = 0.5
restitution = 0.2

[[body]]
name = "belt"
type = "kinematic"
[body.motion]
linear_velocity = [0.1, 0.0, 0.0]
angular_velocity = [0.0, 0.0, 0.0]
[[body.collider]]
shape = "cuboid"
half_extents = [0.05, 0.01, 0.05]

[[emitter]]
position = [0.25, 0.4, 0.25]
velocity = [0.0, -1.5, 0.0]
radius = 0.06
start = 0.0
stop = 0.2

[[drain]]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]

[[probe]]
name = "column"
kind = "height"
x = 0.125
z = 0.125

[[probe]]
kind = "pressure"
point = [0.1, 0.05, 0.1]

[[probe]]
kind = "body"
body = "paddle"

[output]
fps = 40
probe_rate = 200
format = "ply"
preview = true
preview_every = 2
preview_width = 64
preview_height = 48
preview_view = "oblique"
preview_color = "speed"
"#;

// ---------------------------------------------------------------------------------------------
// the bases

struct Base {
    /// Label (the file name).
    name: String,
    /// The file as shipped, shrunk to a few hundred particles, comments kept (text edits work
    /// on it).
    text: String,
    /// Its TOML tree (tree edits work on it).
    tree: Table,
}

/// Every shipped scene and the inline one, each checked to parse and build once shrunk.
fn bases() -> Vec<Base> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .expect("scenes/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let mut out: Vec<Base> = files
        .iter()
        .map(|p| Base {
            name: p.file_name().unwrap().to_string_lossy().into_owned(),
            text: std::fs::read_to_string(p).expect("read scene"),
            tree: Table::new(),
        })
        .collect();
    out.push(Base {
        name: "inline extra scene".into(),
        text: EXTRA_SCENE.into(),
        tree: Table::new(),
    });
    for b in &mut out {
        b.text = shrink(&b.text);
        let tree: Table = b.text.parse().expect("a shipped scene is TOML");
        let scene = Scene::parse(&b.text, &b.name)
            .unwrap_or_else(|e| panic!("the shrunk {} must parse: {e}", b.name));
        let built = scene
            .build()
            .unwrap_or_else(|e| panic!("the shrunk {} must build: {e}", b.name));
        println!(
            "base {}: {} fluid particles, {} boundary samples, {} bodies",
            b.name,
            built.fluid.num_particles(),
            built.fluid.num_boundary_particles(),
            built.bodies.len()
        );
        b.tree = tree;
    }
    out
}

/// The scene text with `particles = N` set to [`SHRUNK_PARTICLES`] and a fixed `spacing`
/// three times coarser (martin_moyce: two spacings across), comments kept.
fn shrink(text: &str) -> String {
    text.lines()
        .map(|l| {
            let t = l.trim_start();
            let value = |key: &str| {
                t.strip_prefix(key)
                    .and_then(|r| r.trim_start().strip_prefix('='))
                    .map(|r| r.split('#').next().unwrap_or("").trim().to_string())
            };
            if value("particles").is_some() {
                format!("particles = {SHRUNK_PARTICLES}")
            } else if let Some(s) = value("spacing").and_then(|v| v.parse::<f64>().ok()) {
                if s < 0.01 {
                    format!("spacing = {}", 3.0 * s)
                } else {
                    l.to_string()
                }
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

// ---------------------------------------------------------------------------------------------
// paths in a TOML tree

#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

/// `body[0].collider[1].radius`, as a scene error writes it.
fn path_text(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// The schema table a tree path's last key belongs to (`body[0].collider[1]` -> `collider`).
fn table_of(path: &[Seg]) -> &'static str {
    let mut table = "";
    for seg in path {
        if let Seg::Key(k) = seg {
            match table_keys(table).iter().find(|(n, _)| n == k) {
                Some((_, Sub(t))) | Some((_, Arr(t))) => table = t,
                _ => {}
            }
        }
    }
    table
}

/// The schema type of the key a path ends in.
fn type_of(path: &[Seg]) -> Option<Ty> {
    let Some(Seg::Key(k)) = path.last() else {
        return None;
    };
    let parent = table_of(&path[..path.len() - 1]);
    table_keys(parent)
        .iter()
        .find(|(n, _)| n == k)
        .map(|(_, t)| *t)
}

/// Every key of the tree (at any depth, tables and arrays of tables included).
fn key_paths(t: &Table) -> Vec<Vec<Seg>> {
    fn walk(t: &Table, prefix: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
        for (k, v) in t {
            prefix.push(Seg::Key(k.clone()));
            out.push(prefix.clone());
            match v {
                Value::Table(sub) => walk(sub, prefix, out),
                Value::Array(a) => {
                    for (i, e) in a.iter().enumerate() {
                        if let Value::Table(sub) = e {
                            prefix.push(Seg::Index(i));
                            walk(sub, prefix, out);
                            prefix.pop();
                        }
                    }
                }
                _ => {}
            }
            prefix.pop();
        }
    }
    let mut out = Vec::new();
    walk(t, &mut Vec::new(), &mut out);
    out
}

/// Every table of the tree (the root, sub-tables, elements of arrays of tables).
fn table_paths(t: &Table) -> Vec<Vec<Seg>> {
    let mut out = vec![Vec::new()];
    for p in key_paths(t) {
        match get(t, &p) {
            Some(Value::Table(_)) => out.push(p),
            Some(Value::Array(a)) => {
                for (i, e) in a.iter().enumerate() {
                    if e.is_table() {
                        let mut q = p.clone();
                        q.push(Seg::Index(i));
                        out.push(q);
                    }
                }
            }
            _ => {}
        }
    }
    out
}

fn get<'a>(t: &'a Table, path: &[Seg]) -> Option<&'a Value> {
    let (Seg::Key(k), rest) = path.split_first()? else {
        return None;
    };
    let mut v = t.get(k)?;
    for seg in rest {
        v = match (seg, v) {
            (Seg::Key(k), Value::Table(t)) => t.get(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get(*i)?,
            _ => return None,
        };
    }
    Some(v)
}

/// The table at `path` (the root for an empty path).
fn table_mut<'a>(t: &'a mut Table, path: &[Seg]) -> Option<&'a mut Table> {
    let mut cur = t;
    let mut i = 0;
    while i < path.len() {
        let Seg::Key(k) = &path[i] else { return None };
        let v = cur.get_mut(k)?;
        cur = match (v, path.get(i + 1)) {
            (Value::Table(sub), _) => sub,
            (Value::Array(a), Some(Seg::Index(j))) => {
                i += 1;
                a.get_mut(*j)?.as_table_mut()?
            }
            _ => return None,
        };
        i += 1;
    }
    Some(cur)
}

// ---------------------------------------------------------------------------------------------
// the inputs

/// A value an edit writes.
#[derive(Debug, Clone)]
enum Val {
    /// A random finite float.
    Num(f64),
    /// A random integer.
    Int(i64),
    Zero,
    /// Minus a random positive float.
    Negative(f64),
    Nan,
    Inf,
    NegInf,
    /// 1e30, f32::MAX, 1e300, f64::MAX, i64::MAX.
    Huge(usize),
    /// f32's and f64's subnormals.
    Subnormal(usize),
    Str(String),
    Bool(bool),
    /// An array of this many small numbers (never 3: then a vector would be valid).
    Array(usize),
    /// An array of strings.
    StrArray,
    Table,
    Date,
    /// A value of the key's own type (random magnitude), for random documents.
    Typed(f64, usize),
}

impl Val {
    /// The TOML value for a key of type `ty` (None: not known).
    fn to_value(&self, ty: Option<Ty>) -> Value {
        match self {
            Val::Num(x) => Value::Float(*x),
            Val::Int(i) => Value::Integer(*i),
            Val::Zero => Value::Float(0.0),
            Val::Negative(x) => Value::Float(-x.abs().max(1e-3)),
            Val::Nan => Value::Float(f64::NAN),
            Val::Inf => Value::Float(f64::INFINITY),
            Val::NegInf => Value::Float(f64::NEG_INFINITY),
            Val::Huge(k) => match k % 5 {
                0 => Value::Float(1e30),
                1 => Value::Float(f32::MAX as f64),
                2 => Value::Float(1e300),
                3 => Value::Float(f64::MAX),
                _ => Value::Integer(i64::MAX),
            },
            Val::Subnormal(k) => match k % 3 {
                0 => Value::Float(1e-45),
                1 => Value::Float(1e-40),
                _ => Value::Float(5e-324),
            },
            Val::Str(s) => Value::String(s.clone()),
            Val::Bool(b) => Value::Boolean(*b),
            Val::Array(n) => Value::Array((0..*n).map(|i| Value::Float(i as f64)).collect()),
            Val::StrArray => Value::Array(vec![Value::String("a".into()); 3]),
            Val::Table => {
                let mut t = Table::new();
                t.insert("x".into(), Value::Integer(1));
                Value::Table(t)
            }
            Val::Date => Value::Datetime("1979-05-27T07:32:00Z".parse().expect("date")),
            Val::Typed(x, k) => {
                let f = |x: f64| x;
                match ty {
                    Some(F) | None => Value::Float(f(*x)),
                    Some(I) => Value::Integer(*x as i64),
                    Some(S) => Value::String(format!("s{k}")),
                    Some(B) => Value::Boolean(k % 2 == 0),
                    Some(V) => Value::Array(
                        (0..3)
                            .map(|i| Value::Float(*x * (1.0 + i as f64 * 0.5)))
                            .collect(),
                    ),
                    Some(E(vs)) => Value::String(vs[k % vs.len()].to_string()),
                    Some(Sub(_)) | Some(Arr(_)) => Value::Table(Table::new()),
                }
            }
        }
    }

    /// Whether a key of type `ty` can never take this value: the parser must name the key.
    fn never_valid_for(&self, ty: Ty) -> bool {
        match self {
            Val::Nan | Val::Inf | Val::NegInf => true,
            Val::Str(_) => !matches!(ty, S | E(_)),
            Val::Bool(_) => ty != B,
            Val::Array(_) | Val::StrArray | Val::Table | Val::Date => {
                !matches!(ty, Arr(_) | Sub(_)) || matches!(self, Val::Date)
            }
            _ => false,
        }
    }
}

fn val() -> impl Strategy<Value = Val> {
    prop_oneof![
        3 => (-1e6f64..1e6).prop_map(Val::Num),
        1 => (0.0f64..1.0).prop_map(Val::Num),
        2 => any::<i64>().prop_map(Val::Int),
        1 => (-5i64..50).prop_map(Val::Int),
        1 => Just(Val::Zero),
        2 => (0.0f64..1e4).prop_map(Val::Negative),
        2 => Just(Val::Nan),
        1 => Just(Val::Inf),
        1 => Just(Val::NegInf),
        2 => (0usize..5).prop_map(Val::Huge),
        1 => (0usize..3).prop_map(Val::Subnormal),
        2 => prop_oneof![
            "[a-z_]{0,12}",
            Just(String::new()),
            Just("nan".to_string()),
            Just("line\nbreak".to_string()),
            Just("a/b".to_string()),
            Just(".hidden".to_string()),
            Just("ünï".to_string()),
        ]
        .prop_map(Val::Str),
        1 => any::<bool>().prop_map(Val::Bool),
        1 => prop_oneof![Just(0usize), Just(1), Just(2), Just(4)].prop_map(Val::Array),
        1 => Just(Val::StrArray),
        1 => Just(Val::Table),
        1 => Just(Val::Date),
    ]
}

fn typed_val() -> impl Strategy<Value = Val> {
    prop_oneof![
        4 => ((-2.0f64..2.0), any::<usize>()).prop_map(|(x, k)| Val::Typed(x, k)),
        2 => ((-1e3f64..1e3), any::<usize>()).prop_map(|(x, k)| Val::Typed(x, k)),
        1 => val(),
    ]
}

/// An edit of a base's tree.
#[derive(Debug, Clone)]
enum Edit {
    /// Drop the key at (index into) the key paths.
    Drop(Index),
    /// Replace that key's value.
    Replace(Index, Val),
    /// Replace an element of a vector-valued key.
    Element(Index, Index, Val),
    /// Add an unknown key to a table.
    Unknown(Index, Index, Val),
}

/// An edit of a base's text.
#[derive(Debug, Clone)]
enum TextOp {
    Truncate(Index),
    DropLine(Index),
    DuplicateLine(Index),
    SwapLines(Index, Index),
    Insert(Index, char),
}

#[derive(Debug, Clone)]
enum Input {
    Tree(Index, Vec<Edit>),
    Text(Index, TextOp),
    /// Tables (index into [`TABLES`], skipping the root) with keys and values.
    Random(Vec<(Index, Vec<(Index, Val)>)>),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        2 => any::<Index>().prop_map(Edit::Drop),
        5 => (any::<Index>(), val()).prop_map(|(i, v)| Edit::Replace(i, v)),
        2 => (any::<Index>(), any::<Index>(), val()).prop_map(|(i, j, v)| Edit::Element(i, j, v)),
        2 => (any::<Index>(), any::<Index>(), val()).prop_map(|(i, j, v)| Edit::Unknown(i, j, v)),
    ]
}

fn input() -> impl Strategy<Value = Input> {
    prop_oneof![
        5 => (any::<Index>(), prop::collection::vec(edit(), 1..=1))
            .prop_map(|(b, e)| Input::Tree(b, e)),
        2 => (any::<Index>(), prop::collection::vec(edit(), 2..=3))
            .prop_map(|(b, e)| Input::Tree(b, e)),
        2 => (
            any::<Index>(),
            prop_oneof![
                any::<Index>().prop_map(TextOp::Truncate),
                any::<Index>().prop_map(TextOp::DropLine),
                any::<Index>().prop_map(TextOp::DuplicateLine),
                (any::<Index>(), any::<Index>()).prop_map(|(a, b)| TextOp::SwapLines(a, b)),
                (
                    any::<Index>(),
                    prop_oneof![
                        Just('='), Just('['), Just(']'), Just('"'), Just('\n'), Just('#'),
                        Just(','), Just('.'), Just('\0'), Just('é'), Just('{'),
                    ]
                )
                    .prop_map(|(i, c)| TextOp::Insert(i, c)),
            ]
        )
            .prop_map(|(b, op)| Input::Text(b, op)),
        1 => prop::collection::vec(
            (any::<Index>(), prop::collection::vec((any::<Index>(), typed_val()), 0..6)),
            0..8
        )
        .prop_map(Input::Random),
    ]
}

/// What one input is, for the check: the text, and the key a single strong edit must name.
struct Case {
    text: String,
    /// Unknown keys the input added (they may appear in paths and messages).
    added: Vec<String>,
    /// `(path, key)`: the error must name this key (a single edit giving a value it can never
    /// take, or adding an unknown key).
    must_name: Option<(String, String)>,
    kind: &'static str,
}

fn make_case(bases: &[Base], input: &Input) -> Case {
    match input {
        Input::Tree(b, edits) => {
            let base = &bases[b.index(bases.len())];
            let mut tree = base.tree.clone();
            let mut added = Vec::new();
            let mut must_name = None;
            for e in edits {
                let paths = key_paths(&tree);
                match e {
                    Edit::Drop(i) => {
                        if paths.is_empty() {
                            continue;
                        }
                        let p = &paths[i.index(paths.len())];
                        let (last, parent) = p.split_last().unwrap();
                        let Seg::Key(k) = last else { continue };
                        if let Some(t) = table_mut(&mut tree, parent) {
                            t.remove(k);
                        }
                    }
                    Edit::Replace(i, v) => {
                        if paths.is_empty() {
                            continue;
                        }
                        let p = paths[i.index(paths.len())].clone();
                        let ty = type_of(&p);
                        let (Seg::Key(k), parent) = p.split_last().unwrap() else {
                            continue;
                        };
                        if let Some(t) = table_mut(&mut tree, parent) {
                            t.insert(k.clone(), v.to_value(ty));
                        }
                        if edits.len() == 1 && ty.is_some_and(|ty| v.never_valid_for(ty)) {
                            must_name = Some((path_text(&p), k.clone()));
                        }
                    }
                    Edit::Element(i, j, v) => {
                        let vectors: Vec<_> = paths
                            .iter()
                            .filter(|p| {
                                matches!(get(&tree, p), Some(Value::Array(a))
                                    if !a.is_empty() && !a[0].is_table())
                            })
                            .cloned()
                            .collect();
                        if vectors.is_empty() {
                            continue;
                        }
                        let p = vectors[i.index(vectors.len())].clone();
                        let (Seg::Key(k), parent) = p.split_last().unwrap() else {
                            continue;
                        };
                        if let Some(Value::Array(a)) =
                            table_mut(&mut tree, parent).and_then(|t| t.get_mut(k))
                        {
                            let n = a.len();
                            a[j.index(n)] = v.to_value(Some(F));
                        }
                        let wrong = matches!(
                            v,
                            Val::Nan
                                | Val::Inf
                                | Val::NegInf
                                | Val::Str(_)
                                | Val::Bool(_)
                                | Val::Array(_)
                                | Val::StrArray
                                | Val::Table
                                | Val::Date
                        );
                        if edits.len() == 1 && wrong {
                            must_name = Some((path_text(&p), k.clone()));
                        }
                    }
                    Edit::Unknown(i, j, v) => {
                        let tables = table_paths(&tree);
                        let p = &tables[i.index(tables.len())];
                        let key = UNKNOWN_KEYS[j.index(UNKNOWN_KEYS.len())].to_string();
                        if let Some(t) = table_mut(&mut tree, p) {
                            if t.contains_key(&key) {
                                continue;
                            }
                            t.insert(key.clone(), v.to_value(None));
                            if edits.len() == 1 {
                                let mut q = p.clone();
                                q.push(Seg::Key(key.clone()));
                                must_name = Some((path_text(&q), key.clone()));
                            }
                            added.push(key);
                        }
                    }
                }
            }
            Case {
                text: toml::to_string(&tree).expect("serialise"),
                added,
                must_name,
                kind: if edits.len() == 1 {
                    "one tree edit"
                } else {
                    "several tree edits"
                },
            }
        }
        Input::Text(b, op) => {
            let text = &bases[b.index(bases.len())].text;
            let mut lines: Vec<&str> = text.lines().collect();
            let at_char = |i: &Index| {
                let n = text.chars().count().max(1);
                text.char_indices()
                    .nth(i.index(n))
                    .map_or(text.len(), |(b, _)| b)
            };
            let text = match op {
                TextOp::Truncate(i) => text[..at_char(i)].to_string(),
                TextOp::DropLine(i) => {
                    lines.remove(i.index(lines.len()));
                    lines.join("\n")
                }
                TextOp::DuplicateLine(i) => {
                    let k = i.index(lines.len());
                    lines.insert(k, lines[k]);
                    lines.join("\n")
                }
                TextOp::SwapLines(a, b) => {
                    let n = lines.len();
                    lines.swap(a.index(n), b.index(n));
                    lines.join("\n")
                }
                TextOp::Insert(i, c) => {
                    let mut t = text.clone();
                    t.insert(at_char(i), *c);
                    t
                }
            };
            Case {
                text,
                added: Vec::new(),
                must_name: None,
                kind: "text edit",
            }
        }
        Input::Random(tables) => {
            let mut root = Table::new();
            let names: Vec<&str> = TABLES.iter().skip(1).map(|t| t.0).collect();
            for (ti, keys) in tables {
                let name = names[ti.index(names.len())];
                let mut t = Table::new();
                for (ki, v) in keys {
                    let vocab = table_keys(name);
                    let (k, ty) = vocab[ki.index(vocab.len())];
                    if matches!(ty, Sub(_) | Arr(_)) {
                        continue;
                    }
                    t.insert(k.to_string(), v.to_value(Some(ty)));
                }
                match name {
                    "fluid" | "solver" | "sleep" | "rapier" | "output" => {
                        root.insert(name.into(), Value::Table(t));
                    }
                    "motion" | "collider" => {
                        let body = root
                            .entry("body")
                            .or_insert_with(|| Value::Array(vec![Value::Table(Table::new())]));
                        if let Some(Value::Table(b)) =
                            body.as_array_mut().and_then(|a| a.last_mut())
                        {
                            if name == "motion" {
                                b.insert(name.into(), Value::Table(t));
                            } else {
                                b.entry(name)
                                    .or_insert_with(|| Value::Array(Vec::new()))
                                    .as_array_mut()
                                    .expect("array")
                                    .push(Value::Table(t));
                            }
                        }
                    }
                    _ => {
                        if let Value::Array(a) =
                            root.entry(name).or_insert_with(|| Value::Array(Vec::new()))
                        {
                            a.push(Value::Table(t));
                        }
                    }
                }
            }
            Case {
                text: toml::to_string(&root).expect("serialise"),
                added: Vec::new(),
                must_name: None,
                kind: "random document",
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// the checks

/// Splits an error path into its keys (`body[0].collider[1].radius` -> body, collider, radius).
fn path_keys(path: &str) -> Vec<&str> {
    path.split('.')
        .map(|p| p.split('[').next().unwrap_or(""))
        .filter(|k| !k.is_empty())
        .collect()
}

/// The names quoted in backticks in `message`.
fn quoted(message: &str) -> Vec<&str> {
    message.split('`').skip(1).step_by(2).collect()
}

/// Whether the error names a field: see the module documentation.
fn names_a_field(e: &SceneError, text: &str, added: &[String]) -> Result<(), String> {
    // a key of the vocabulary, one the input added, or one written in the text (a text edit
    // may cut a key short: the error then names the key as the file now has it)
    let known = |k: &str| is_known_key(k) || added.iter().any(|a| a == k) || text.contains(k);
    if !e.path.is_empty() {
        if let Some(k) = path_keys(&e.path).into_iter().find(|k| !known(k)) {
            return Err(format!(
                "its path `{}` has the key `{k}`, not in the file's vocabulary",
                e.path
            ));
        }
        return Ok(());
    }
    if text.parse::<Table>().is_err() {
        return match e.line {
            Some(_) => Ok(()),
            None => Err("a syntax error without a line".into()),
        };
    }
    if quoted(&e.message).iter().any(|q| known(q)) {
        return Ok(());
    }
    Err("no path, and the message quotes no key".into())
}

/// Whether the error names `key` at `path` (the path itself, a part of it, or its table with
/// the key quoted in the message).
fn names_key(e: &SceneError, path: &str, key: &str) -> bool {
    e.path == path
        || e.path.starts_with(&format!("{path}["))
        || e.path.starts_with(&format!("{path}."))
        || (path.starts_with(e.path.as_str()) && quoted(&e.message).contains(&key))
}

#[derive(Default, Debug)]
struct Tally {
    inputs: u64,
    by_kind: BTreeMap<&'static str, u64>,
    rejected: u64,
    syntax_errors: u64,
    named_exactly: u64,
    built: u64,
    build_errors: u64,
    over_budget: u64,
    over_limit_refused: u64,
}

#[test]
fn prop_scene_file() {
    let bases = bases();
    let tally = Mutex::new(Tally::default());
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: CASES,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    let result = runner.run(&input(), |input| {
        let case = make_case(&bases, &input);
        let mut t = tally.lock().unwrap();
        t.inputs += 1;
        *t.by_kind.entry(case.kind).or_default() += 1;
        let parsed = catch_unwind(AssertUnwindSafe(|| Scene::parse(&case.text, "prop.toml")))
            .map_err(|_| {
                TestCaseError::fail(format!("Scene::parse panicked on:\n{}", case.text))
            })?;
        let scene = match parsed {
            Err(e) => {
                t.rejected += 1;
                if e.path.is_empty() && case.text.parse::<Table>().is_err() {
                    t.syntax_errors += 1;
                }
                names_a_field(&e, &case.text, &case.added).map_err(|why| {
                    TestCaseError::fail(format!(
                        "the error `{e}` does not name a field ({why}); input:\n{}",
                        case.text
                    ))
                })?;
                if let Some((path, key)) = &case.must_name {
                    if !names_key(&e, path, key) {
                        return Err(TestCaseError::fail(format!(
                            "the error `{e}` does not name `{path}`, the key the input broke; \
                             input:\n{}",
                            case.text
                        )));
                    }
                    t.named_exactly += 1;
                }
                return Ok(());
            }
            Ok(s) => s,
        };
        if let Some((path, _)) = &case.must_name {
            return Err(TestCaseError::fail(format!(
                "accepted a scene whose `{path}` can never take its value; input:\n{}",
                case.text
            )));
        }
        let figures = catch_unwind(AssertUnwindSafe(|| {
            (
                scene.counts(),
                scene.memory_estimate(),
                scene.speed_of_sound(),
                scene.rest_time_step(),
                scene.fall_height(),
            )
        }))
        .map_err(|_| {
            TestCaseError::fail(format!("a scene's figures panicked on:\n{}", case.text))
        })?;
        if figures.1 > BUILD_BUDGET {
            t.over_budget += 1;
            // past 2^32 particles or samples for some object the build must refuse before it
            // allocates: built then (the totals over that many objects make one certain)
            let c = figures.0;
            let f = &scene.file;
            let colliders: usize = f.body.iter().map(|b| b.collider.len()).sum();
            let limit = u32::MAX as u64;
            let certain = c.block_particles / (f.block.len().max(1) as u64) > limit
                || c.boundary_samples / ((f.tank.len() + colliders).max(1) as u64) > limit;
            if !certain {
                return Ok(());
            }
            let built =
                catch_unwind(AssertUnwindSafe(|| scene.build().map(|_| ()))).map_err(|_| {
                    TestCaseError::fail(format!("Scene::build panicked on:\n{}", case.text))
                })?;
            match built {
                Ok(()) => {
                    return Err(TestCaseError::fail(format!(
                        "built a scene past 2^32 particles or samples ({c:?}):\n{}",
                        case.text
                    )));
                }
                Err(e) => {
                    t.over_limit_refused += 1;
                    names_a_field(&e, &case.text, &case.added).map_err(|why| {
                        TestCaseError::fail(format!(
                            "the build error `{e}` does not name a field ({why})"
                        ))
                    })?;
                    if e.path.is_empty() {
                        return Err(TestCaseError::fail(format!("`{e}` names no field")));
                    }
                }
            }
            return Ok(());
        }
        let built = catch_unwind(AssertUnwindSafe(|| {
            scene.build().map(|b| b.fluid.num_particles())
        }))
        .map_err(|_| TestCaseError::fail(format!("Scene::build panicked on:\n{}", case.text)))?;
        match built {
            Ok(_) => t.built += 1,
            Err(e) => {
                t.build_errors += 1;
                if e.path.is_empty() {
                    return Err(TestCaseError::fail(format!(
                        "the build error `{e}` names no field; input:\n{}",
                        case.text
                    )));
                }
                names_a_field(&e, &case.text, &case.added).map_err(|why| {
                    TestCaseError::fail(format!(
                        "the build error `{e}` does not name a field ({why}); input:\n{}",
                        case.text
                    ))
                })?;
            }
        }
        Ok(())
    });
    let t = tally.into_inner().unwrap();
    println!("prop_scene_file: {t:#?}");
    if let Err(e) = result {
        panic!("{e}");
    }
    println!(
        "prop_scene_file: {} inputs tried ({} rejected with an error naming the field, {} of them \
         syntax errors with a line; {} naming exactly the key a single edit broke), {} built, \
         {} refused by the build naming a field, {} parsed but over the {} MiB build budget \
         ({} of them past 2^32 particles or samples, refused by the build naming the object)",
        t.inputs,
        t.rejected,
        t.syntax_errors,
        t.named_exactly,
        t.built,
        t.build_errors,
        t.over_budget,
        BUILD_BUDGET >> 20,
        t.over_limit_refused
    );
    assert!(
        t.inputs >= CASES as u64,
        "only {} inputs were tried, {CASES} wanted",
        t.inputs
    );
    assert!(
        t.built > 0 && t.rejected > 0,
        "the inputs should both pass and fail: {t:?}"
    );
}
