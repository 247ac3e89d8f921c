//! The library's module dependencies point one way (docs/architecture.md): this test reads
//! every `crate::…` and `super::…` path in the library's sources (`src/`, without the binary's
//! `main.rs` and `cli/`, comments stripped), resolves each to the module it names (through
//! `lib.rs`'s re-exports for items at the crate root), and fails on
//!
//! - a forbidden edge: `solver` naming `world`, `coupling`, `scene`, `io`, `probes`, `bench`
//!   or `scenes`; `boundary`, `kernel`, `grid`, `math`, `fluid`, `params`, `error` or `stats`
//!   naming `solver` or anything above it;
//! - a cycle between modules (a module and its own ancestors and descendants are one unit, so
//!   a child using its parent's items is not an edge).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Module path (`world::step::forces`) of a source file under `src/`.
fn module_of(rel: &Path) -> String {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|l| l == "mod" || l == "lib") {
        parts.pop();
    }
    parts.join("::")
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("src readable") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The source without comments (line comments, doc comments, block comments).
fn strip_comments(src: &str) -> String {
    let mut out = String::with_capacity(src.len());
    let mut in_block = 0usize;
    for line in src.lines() {
        let mut l = line;
        let mut kept = String::new();
        loop {
            if in_block > 0 {
                match l.find("*/") {
                    Some(k) => {
                        in_block -= 1;
                        l = &l[k + 2..];
                    }
                    None => break,
                }
            } else if let Some(k) = l.find("/*") {
                let before = &l[..k];
                if let Some(c) = before.find("//") {
                    kept.push_str(&before[..c]);
                    break;
                }
                kept.push_str(before);
                in_block += 1;
                l = &l[k + 2..];
            } else {
                match l.find("//") {
                    Some(c) => kept.push_str(&l[..c]),
                    None => kept.push_str(l),
                }
                break;
            }
        }
        out.push_str(&kept);
        out.push('\n');
    }
    out
}

/// Expands `use` groups into single paths: `crate::a::{b, c::{d, e}}` gives `crate::a::b`,
/// `crate::a::c::d`, `crate::a::c::e`; other text is scanned for paths as it is.
fn paths(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let bytes: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let rest: String = bytes[i..bytes.len().min(i + 7)].iter().collect();
        let at_word = i == 0 || !(bytes[i - 1].is_alphanumeric() || bytes[i - 1] == '_');
        if at_word && (rest.starts_with("crate::") || rest.starts_with("super::")) {
            let (p, next) = read_path(&bytes, i);
            out.extend(p);
            i = next;
        } else {
            i += 1;
        }
    }
    out
}

/// Reads a path (with groups) starting at `i`; returns the expanded paths and the end.
fn read_path(b: &[char], mut i: usize) -> (Vec<String>, usize) {
    let mut prefix = String::new();
    while i < b.len() {
        let c = b[i];
        if c.is_alphanumeric() || c == '_' || c == ':' {
            prefix.push(c);
            i += 1;
        } else if c == '{' {
            // a group: split at top-level commas
            let mut depth = 0;
            let start = i + 1;
            let mut j = i;
            while j < b.len() {
                if b[j] == '{' {
                    depth += 1;
                } else if b[j] == '}' {
                    depth -= 1;
                    if depth == 0 {
                        break;
                    }
                }
                j += 1;
            }
            let inner: String = b[start..j.min(b.len())].iter().collect();
            let mut out = Vec::new();
            let mut d = 0;
            let mut item = String::new();
            for ch in inner.chars().chain(std::iter::once(',')) {
                match ch {
                    '{' => {
                        d += 1;
                        item.push(ch)
                    }
                    '}' => {
                        d -= 1;
                        item.push(ch)
                    }
                    ',' if d == 0 => {
                        let t = item.trim();
                        if !t.is_empty() {
                            let t = if t == "self" { "" } else { t };
                            let full = format!("{prefix}{t}");
                            let chars: Vec<char> = full.chars().collect();
                            out.extend(read_path(&chars, 0).0);
                        }
                        item.clear();
                    }
                    _ => item.push(ch),
                }
            }
            return (out, j + 1);
        } else {
            break;
        }
    }
    (vec![prefix.trim_end_matches(':').to_string()], i)
}

/// The module a path names, seen from module `from`: the longest prefix that is a module.
fn resolve(
    path: &str,
    from: &str,
    modules: &BTreeSet<String>,
    root_items: &BTreeMap<String, String>,
) -> Option<String> {
    let mut segs: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
    let mut base: Vec<&str> = if from.is_empty() {
        Vec::new()
    } else {
        from.split("::").collect()
    };
    match segs.first() {
        Some(&"crate") => {
            base.clear();
            segs.remove(0);
        }
        Some(&"super") => {
            while segs.first() == Some(&"super") {
                segs.remove(0);
                base.pop();
            }
        }
        _ => return None,
    }
    if base.is_empty()
        && let Some(first) = segs.first()
        && !modules.contains(*first)
    {
        // an item re-exported at the crate root
        return root_items.get(*first).cloned();
    }
    let mut best = base.join("::");
    let mut cur = base.clone();
    for s in segs {
        cur.push(s);
        let m = cur.join("::");
        if modules.contains(&m) {
            best = m;
        } else {
            break;
        }
    }
    Some(best)
}

fn top(m: &str) -> &str {
    m.split("::").next().unwrap_or("")
}

/// Whether one of `a`, `b` contains the other.
fn related(a: &str, b: &str) -> bool {
    a == b || a.starts_with(&format!("{b}::")) || b.starts_with(&format!("{a}::")) || b.is_empty()
}

#[test]
fn module_dependencies_point_one_way() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut all = Vec::new();
    files(&src, &mut all);
    let lib_files: Vec<PathBuf> = all
        .into_iter()
        .filter(|p| {
            let rel = p.strip_prefix(&src).unwrap();
            rel != Path::new("main.rs") && !rel.starts_with("cli")
        })
        .collect();
    let modules: BTreeSet<String> = lib_files
        .iter()
        .map(|p| module_of(p.strip_prefix(&src).unwrap()))
        .collect();
    // the crate root's re-exports: `pub use a::b::{X, Y}` names X and Y as items of a::b
    let lib = strip_comments(&std::fs::read_to_string(src.join("lib.rs")).unwrap());
    let mut root_items = BTreeMap::new();
    for stmt in lib.split(';') {
        let t = stmt.trim();
        let Some(body) = t.strip_prefix("pub use ") else {
            continue;
        };
        for p in paths(&format!("crate::{body}")) {
            let item = p.rsplit("::").next().unwrap().to_string();
            if let Some(m) = resolve(&p, "", &modules, &BTreeMap::new()) {
                root_items.insert(item, m);
            }
        }
    }
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut problems = Vec::new();
    for f in &lib_files {
        let from = module_of(f.strip_prefix(&src).unwrap());
        let code = strip_comments(&std::fs::read_to_string(f).unwrap());
        for p in paths(&code) {
            match resolve(&p, &from, &modules, &root_items) {
                Some(to) if !related(&from, &to) => {
                    edges.entry(from.clone()).or_default().insert(to);
                }
                Some(_) => {}
                // a path this reader cannot place (e.g. `super::` inside an inline module):
                // write it as a `crate::` path
                None => problems.push(format!("unresolved: {p} in {from}")),
            }
        }
    }
    let low = [
        "boundary", "kernel", "grid", "math", "fluid", "id_map", "params", "error", "stats",
    ];
    let high = [
        "solver", "world", "coupling", "scene", "io", "probes", "bench", "scenes",
    ];
    for (from, tos) in &edges {
        for to in tos {
            let (f, t) = (top(from), top(to));
            if f == "solver" && high[1..].contains(&t) {
                problems.push(format!("forbidden: {from} -> {to} (solver names {t})"));
            }
            if low.contains(&f) && high.contains(&t) {
                problems.push(format!("forbidden: {from} -> {to} ({f} names {t})"));
            }
        }
    }
    // cycles: depth-first search over the module graph
    fn visit(
        m: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
        cycles: &mut Vec<String>,
    ) {
        if let Some(k) = stack.iter().position(|s| s == m) {
            let mut c = stack[k..].to_vec();
            c.push(m.to_string());
            cycles.push(c.join(" -> "));
            return;
        }
        if done.contains(m) {
            return;
        }
        stack.push(m.to_string());
        if let Some(tos) = edges.get(m) {
            for t in tos {
                visit(t, edges, stack, done, cycles);
            }
        }
        stack.pop();
        done.insert(m.to_string());
    }
    let mut done = BTreeSet::new();
    let mut cycles = Vec::new();
    for m in edges.keys() {
        visit(m, &edges, &mut Vec::new(), &mut done, &mut cycles);
    }
    for c in cycles {
        problems.push(format!("cycle: {c}"));
    }
    let n_edges: usize = edges.values().map(|t| t.len()).sum();
    println!("{} modules, {n_edges} edges", modules.len());
    for (from, tos) in &edges {
        println!(
            "  {from} -> {}",
            tos.iter().cloned().collect::<Vec<_>>().join(", ")
        );
    }
    assert!(
        n_edges > 20,
        "the scan found only {n_edges} edges: the parser is broken"
    );
    assert!(
        problems.is_empty(),
        "module dependencies (docs/architecture.md):\n{}",
        problems.join("\n")
    );
}
