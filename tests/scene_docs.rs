//! `scenes/README.md` states the defaults of the scene-file keys; these tests read its tables
//! and check every documented default against the code, so that neither can change without
//! the other.
//!
//! - `[sleep]`: the adaptive rows are exactly the fields of `AdaptiveSleep` (one row per field,
//!   no other row) with the values of `AdaptiveSleep::default()`, and the paper rows likewise for
//!   `PaperSleep`; a scene with only `mode = "adaptive"` (or `"paper"`) gets those values.
//! - `[solver]`: one row per field of `SolverParams` that is a scene key, each default equal to
//!   `SolverParams::default()` and to what a scene without a `[solver]` table gets; a default
//!   of "preset" is the `balanced` row of the presets table.
//! - Presets: each row's sleep mode, CFL factor and speed-of-sound factor are what a scene with
//!   that preset gets; `balanced` (the documented default) is what a scene without one gets.
//! - Top level, `[fluid]` and `[rapier]`: the documented defaults of `duration`, `gravity`,
//!   `rest_density`, `gamma`, `viscosity_alpha`, `negative_pressure`, `coupling` and
//!   `fluid_friction` are what a scene that leaves them out gets.

use serde_json::Value;
use sleepy_sph::coupling::CouplingMode;
use sleepy_sph::scene::Scene;
use sleepy_sph::{
    AdaptiveSleep, NegativePressure, PaperSleep, SleepMode, SolverParams, SpeedOfSound, Viscosity,
};
use std::collections::BTreeMap;

const README: &str = include_str!("../scenes/README.md");

/// The body rows (header and separator dropped) of the first table after the line `heading`,
/// as trimmed cells. Panics if the heading is missing or the next heading comes first.
fn table(heading: &str) -> Vec<Vec<String>> {
    let mut lines = README.lines().skip_while(|l| l.trim() != heading);
    assert!(
        lines.next().is_some(),
        "scenes/README.md has no line `{heading}`"
    );
    let mut rows = Vec::new();
    for line in lines {
        let line = line.trim();
        if line.starts_with('|') {
            let inner = line.trim_start_matches('|').trim_end_matches('|');
            rows.push(inner.split('|').map(|c| c.trim().to_string()).collect());
        } else if !rows.is_empty() {
            break;
        } else {
            assert!(
                !line.starts_with('#'),
                "scenes/README.md: no table under `{heading}` before `{line}`"
            );
        }
    }
    assert!(
        rows.len() > 2,
        "scenes/README.md: the table under `{heading}` has no rows"
    );
    rows.into_iter().skip(2).collect()
}

/// A key cell (`` `wake_speed` ``) without its backticks.
fn key(cell: &str) -> String {
    cell.trim_matches('`').to_string()
}

/// A default cell as a JSON value: a number, a quoted string (`` `"auto"` ``) or a vector
/// (`` `[0, -9.81, 0]` ``).
fn value(cell: &str, what: &str) -> Value {
    // an optional setting without a default (`Option` in the code, `null` serialised)
    if cell == "none" {
        return Value::Null;
    }
    serde_json::from_str(cell.trim_matches('`'))
        .unwrap_or_else(|e| panic!("scenes/README.md, {what}: default {cell} is not a value: {e}"))
}

/// A default cell as a number.
fn number(cell: &str, what: &str) -> f32 {
    value(cell, what)
        .as_f64()
        .unwrap_or_else(|| panic!("scenes/README.md, {what}: default {cell} is not a number"))
        as f32
}

/// Compares two JSON values, numbers as `f32` (the code's `f32` fields, serialised as `f64`,
/// against the decimal the README writes).
fn same(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            x.as_f64().map(|v| v as f32) == y.as_f64().map(|v| v as f32)
        }
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q))
        }
        _ => a == b,
    }
}

/// A value as the README would write it (numbers as `f32`).
fn show(v: &Value) -> String {
    match v {
        Value::Number(n) => n.as_f64().map_or(n.to_string(), |x| (x as f32).to_string()),
        Value::Array(a) => format!("[{}]", a.iter().map(show).collect::<Vec<_>>().join(", ")),
        _ => v.to_string(),
    }
}

/// The fields of a parameter struct and their values, through its `Serialize`.
fn fields<T: serde::Serialize>(t: &T) -> BTreeMap<String, Value> {
    match serde_json::to_value(t).expect("parameters serialise") {
        Value::Object(m) => m.into_iter().collect(),
        v => panic!("parameters serialise to an object, got {v}"),
    }
}

/// A small valid scene with `extra` added at the top level (before any table) and `tables`
/// appended.
fn scene(extra: &str, tables: &str) -> Scene {
    let text = format!(
        "{extra}\n[fluid]\nspacing = 0.05\n[[tank]]\nmin = [0, 0, 0]\nmax = [1, 1, 0.5]\n[[block]]\nmin = [0, 0, 0]\nmax = [0.4, 0.6, 0.5]\n{tables}\n"
    );
    Scene::parse(&text, "inline.toml").unwrap_or_else(|e| panic!("{extra} {tables}: {e}"))
}

/// `key -> default` of the `[sleep]` rows of one mode.
fn sleep_rows(mode: &str) -> BTreeMap<String, String> {
    table("## `[sleep]`")
        .into_iter()
        .filter(|r| r.get(1).map(String::as_str) == Some(mode))
        .map(|r| (key(&r[0]), r[2].clone()))
        .collect()
}

/// Checks that `rows` documents exactly the fields of `defaults`, each with its value.
fn check_rows(section: &str, rows: &BTreeMap<String, String>, defaults: &BTreeMap<String, Value>) {
    for (field, code) in defaults {
        let doc = rows.get(field).unwrap_or_else(|| {
            panic!(
                "scenes/README.md, {section}: no row for `{field}` (default {} in the code)",
                show(code)
            )
        });
        let doc_value = value(doc, &format!("{section} `{field}`"));
        assert!(
            same(&doc_value, code),
            "scenes/README.md, {section}: `{field}` is documented as {doc}, the code's default is {}",
            show(code)
        );
    }
    for field in rows.keys() {
        assert!(
            defaults.contains_key(field),
            "scenes/README.md, {section}: row `{field}` is not a field of the parameters"
        );
    }
}

#[test]
fn adaptive_sleep_table_is_the_code_default() {
    let rows = sleep_rows("adaptive");
    let defaults = fields(&AdaptiveSleep::default());
    check_rows("[sleep], mode adaptive", &rows, &defaults);

    // the documented values, read back as the parameters, are what a scene gets
    let documented: AdaptiveSleep = serde_json::from_value(Value::Object(
        rows.iter().map(|(k, v)| (k.clone(), value(v, k))).collect(),
    ))
    .expect("the adaptive rows read as AdaptiveSleep");
    assert_eq!(documented, AdaptiveSleep::default());
    assert_eq!(
        scene("", "[sleep]\nmode = \"adaptive\"").sleep,
        SleepMode::Adaptive(documented),
        "a scene with sleep.mode = \"adaptive\" and no thresholds"
    );
}

#[test]
fn paper_sleep_table_is_the_code_default() {
    let rows = sleep_rows("paper");
    let defaults = fields(&PaperSleep::default());
    check_rows("[sleep], mode paper", &rows, &defaults);

    let documented: PaperSleep = serde_json::from_value(Value::Object(
        rows.iter().map(|(k, v)| (k.clone(), value(v, k))).collect(),
    ))
    .expect("the paper rows read as PaperSleep");
    assert_eq!(documented, PaperSleep::default());
    assert_eq!(
        scene("", "[sleep]\nmode = \"paper\"").sleep,
        SleepMode::Paper(documented),
        "a scene with sleep.mode = \"paper\" and no thresholds"
    );
}

/// `preset -> (sleep.mode, cfl_factor, speed_of_sound_factor)` of the presets table.
fn presets() -> BTreeMap<String, (String, f32, f32)> {
    table("### Presets")
        .into_iter()
        .map(|r| {
            let name = key(&r[0]);
            let what = format!("preset {name}");
            let mode = key(&r[1]).trim_matches('"').to_string();
            (name, (mode, number(&r[2], &what), number(&r[3], &what)))
        })
        .collect()
}

#[test]
fn presets_table_is_what_a_scene_gets() {
    let rows = presets();
    assert_eq!(
        rows.keys().map(String::as_str).collect::<Vec<_>>(),
        ["accurate", "balanced", "fast"],
        "scenes/README.md: the presets table lists every preset once"
    );
    for (name, (mode, cfl, factor)) in &rows {
        let s = scene(&format!("preset = \"{name}\""), "");
        let got_mode = match s.sleep {
            SleepMode::Off => "off",
            SleepMode::Paper(_) => "paper",
            SleepMode::Adaptive(_) => "adaptive",
        };
        assert_eq!(got_mode, mode, "preset {name}: sleep.mode");
        assert_eq!(
            s.solver.cfl_factor, *cfl,
            "preset {name}: solver.cfl_factor"
        );
        assert_eq!(
            s.fluid.speed_of_sound,
            SpeedOfSound::Auto { factor: *factor },
            "preset {name}: fluid.speed_of_sound_factor"
        );
    }

    // the top-level table names the default preset; a scene without one gets it
    let top: BTreeMap<String, String> = table_rows("## Top level");
    let default_preset = value(&top["preset"], "top level `preset`");
    let default_preset = default_preset
        .as_str()
        .expect("the default preset is a string");
    let with = scene(&format!("preset = \"{default_preset}\""), "");
    let without = scene("", "");
    assert_eq!(without.sleep, with.sleep, "default preset: sleep");
    assert_eq!(without.solver, with.solver, "default preset: solver");
    assert_eq!(without.fluid, with.fluid, "default preset: fluid");
}

/// `key -> default` of a table whose columns are key, type, default, meaning.
fn table_rows(heading: &str) -> BTreeMap<String, String> {
    table(heading)
        .into_iter()
        .map(|r| (key(&r[0]), r[2].clone()))
        .collect()
}

#[test]
fn solver_table_is_the_code_default() {
    // SolverParams fields that are not scene-file keys
    const NOT_SCENE_KEYS: [&str; 2] = ["periodic", "domain"];
    // `domain` is given in a scene file by its two corners; without them the scene derives it
    // when it is built (checked below)
    const CORNERS: [&str; 2] = ["domain_min", "domain_max"];
    let mut rows = table_rows("## `[solver]`");
    for corner in CORNERS {
        assert_eq!(
            rows.remove(corner).as_deref(),
            Some("derived"),
            "scenes/README.md, [solver]: `{corner}` documented as derived"
        );
    }
    let derived = scene("", "").build().expect("scene builds");
    assert!(
        derived.fluid.solver_params().domain.is_some(),
        "a scene without domain corners gets a derived domain"
    );
    let code = fields(&SolverParams::default());
    let resolved = fields(&scene("", "").solver);
    let balanced = presets()["balanced"].1;
    for (field, default) in &code {
        if NOT_SCENE_KEYS.contains(&field.as_str()) {
            assert!(
                !rows.contains_key(field),
                "`{field}` is documented as a scene key: update NOT_SCENE_KEYS"
            );
            continue;
        }
        let doc = rows.get(field).unwrap_or_else(|| {
            panic!(
                "scenes/README.md, [solver]: no row for `{field}` (default {} in the code)",
                show(default)
            )
        });
        if doc == "preset" {
            assert!(
                same(&resolved[field], &Value::from(balanced as f64)),
                "[solver] `{field}`: a scene without a preset gets {}, the balanced preset's is {balanced}",
                show(&resolved[field])
            );
            continue;
        }
        let doc_value = value(doc, &format!("[solver] `{field}`"));
        assert!(
            same(&doc_value, default),
            "scenes/README.md, [solver]: `{field}` is documented as {doc}, the code's default is {}",
            show(default)
        );
        assert!(
            same(&doc_value, &resolved[field]),
            "[solver] `{field}`: documented as {doc}, a scene without it gets {}",
            show(&resolved[field])
        );
    }
    for field in rows.keys() {
        assert!(
            code.contains_key(field),
            "scenes/README.md, [solver]: row `{field}` is not a field of SolverParams"
        );
    }
}

#[test]
fn top_level_fluid_and_rapier_defaults_are_what_a_scene_gets() {
    let s = scene("", "");

    let top = table_rows("## Top level");
    assert_eq!(
        s.duration as f32,
        number(&top["duration"], "top level `duration`"),
        "duration"
    );
    let gravity = value(&top["gravity"], "top level `gravity`");
    assert!(
        same(
            &gravity,
            &Value::from(vec![
                s.gravity.x as f64,
                s.gravity.y as f64,
                s.gravity.z as f64
            ])
        ),
        "gravity: documented {gravity}, a scene gets {:?}",
        s.gravity
    );

    let fluid = table_rows("## `[fluid]`");
    let f = &s.fluid;
    assert_eq!(
        f.rest_density,
        number(&fluid["rest_density"], "[fluid] `rest_density`"),
        "fluid.rest_density"
    );
    assert_eq!(
        f.gamma,
        number(&fluid["gamma"], "[fluid] `gamma`"),
        "fluid.gamma"
    );
    assert_eq!(
        f.viscosity,
        Viscosity::Artificial {
            alpha: number(&fluid["viscosity_alpha"], "[fluid] `viscosity_alpha`")
        },
        "fluid.viscosity_alpha"
    );
    let np = value(&fluid["negative_pressure"], "[fluid] `negative_pressure`");
    let expected = match np.as_str() {
        Some("clamp") => NegativePressure::Clamp,
        Some("none") => NegativePressure::None,
        Some("repulsive") => NegativePressure::REPULSIVE,
        _ => panic!("[fluid] `negative_pressure`: unknown default {np}"),
    };
    assert_eq!(f.negative_pressure, expected, "fluid.negative_pressure");

    let rapier = table_rows("## `[rapier]`");
    let built = s.build().expect("the small scene builds");
    let mode = value(&rapier["coupling"], "[rapier] `coupling`");
    let expected = match mode.as_str() {
        Some("per_frame") => CouplingMode::PerFrame,
        Some("lockstep") => CouplingMode::Lockstep,
        _ => panic!("[rapier] `coupling`: unknown default {mode}"),
    };
    assert_eq!(built.coupling.mode(), expected, "rapier.coupling");
    assert_eq!(
        built.coupling.options().friction,
        number(&rapier["fluid_friction"], "[rapier] `fluid_friction`"),
        "rapier.fluid_friction"
    );
}
