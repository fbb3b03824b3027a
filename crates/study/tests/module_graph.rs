//! The module graphs, read from the source: every `crate::…` and `super::…` path (in `use` lines
//! and in code, grouped imports included; comments and strings ignored) is an edge from the file's
//! module to the module it names. `mod` lines and `pub use` re-exports are a module's interface,
//! not a use, and are not edges.
//!
//! - `study`: the stages run one way, `spec → (crate root: the shared error type) → plan → exec →
//!   analysis → write → kinds`; a module may use its own stage and earlier ones only, and the
//!   graph of its modules (files) has no cycle.
//! - `clutch`: the graph of its modules has no cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The study library's stages, in order. `""` is the crate root (lib.rs).
const STAGES: [&str; 7] = ["spec", "", "plan", "exec", "analysis", "write", "kinds"];

/// A module path such as `["exec", "fan"]`; the root is `[]`.
type Module = Vec<String>;

/// Removes comments, string and char literals (keeping line structure), so only code remains.
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            i += 2;
            while i < b.len() && !b[i..].starts_with(b"*/") {
                i += 1;
            }
            i += 2;
        } else if b[i] == b'"' || (b[i] == b'r' && i + 1 < b.len() && (b[i + 1] == b'"' || b[i + 1] == b'#'))
        {
            // A string (raw strings: r"…", r#"…"#).
            let raw = b[i] == b'r';
            let mut hashes = 0;
            if raw {
                i += 1;
                while b[i] == b'#' {
                    hashes += 1;
                    i += 1;
                }
                if b[i] != b'"' {
                    // `r#ident` or an identifier ending in r: not a string.
                    out.push('r');
                    continue;
                }
            }
            i += 1;
            loop {
                if i >= b.len() {
                    break;
                }
                if !raw && b[i] == b'\\' {
                    i += 2;
                    continue;
                }
                if b[i] == b'"' && b[i + 1..].iter().take(hashes).filter(|c| **c == b'#').count() == hashes {
                    i += 1 + hashes;
                    break;
                }
                if b[i] == b'\n' {
                    out.push('\n');
                }
                i += 1;
            }
            out.push_str("\"\"");
        } else if b[i] == b'\''
            && i + 2 < b.len()
            && (b[i + 2] == b'\'' || (b[i + 1] == b'\\' && b[i + 3] == b'\''))
        {
            // A char literal ('a', '\n'); lifetimes ('a) are left alone.
            i += if b[i + 1] == b'\\' { 4 } else { 3 };
            out.push_str("' '");
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

fn ident(s: &str) -> &str {
    let end = s.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(s.len());
    &s[..end]
}

/// The paths after `prefix::` at one place: `a::b::c` gives [[a, b, c]], `{a::b, c}` gives
/// [[a, b], [c]] (nested groups expanded).
fn paths_at(s: &str) -> Vec<Vec<String>> {
    let s = s.trim_start();
    if let Some(rest) = s.strip_prefix('{') {
        // Split the group at top-level commas.
        let (mut depth, mut start, mut out) = (0, 0, Vec::new());
        for (i, c) in rest.char_indices() {
            match c {
                '{' => depth += 1,
                '}' if depth == 0 => {
                    if !rest[start..i].trim().is_empty() {
                        out.extend(paths_at(&rest[start..i]));
                    }
                    return out;
                }
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    if !rest[start..i].trim().is_empty() {
                        out.extend(paths_at(&rest[start..i]));
                    }
                    start = i + 1;
                }
                _ => {}
            }
        }
        return out;
    }
    let first = ident(s);
    if first.is_empty() {
        return vec![vec![]];
    }
    let rest = &s[first.len()..];
    match rest.trim_start().strip_prefix("::") {
        Some(more) => paths_at(more)
            .into_iter()
            .map(|mut p| {
                p.insert(0, first.to_string());
                p
            })
            .collect(),
        None => vec![vec![first.to_string()]],
    }
}

/// Every module of a crate's `src`: module path → file.
fn modules(src: &Path) -> BTreeMap<Module, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|x| x != "rs") {
                continue;
            }
            let rel = p.strip_prefix(src).unwrap();
            let mut m: Module =
                rel.iter().map(|s| s.to_string_lossy().trim_end_matches(".rs").to_string()).collect();
            if matches!(m.last().map(String::as_str), Some("mod" | "lib" | "main")) {
                m.pop();
            }
            if rel == Path::new("main.rs") {
                continue; // the binary: a crate of its own
            }
            out.insert(m, p);
        }
    }
    out
}

/// The file's code as logical lines: each `use` statement joined onto one line (rustfmt splits a
/// long grouped import over several), every other line as it is.
fn statements(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut pending: Option<String> = None;
    for line in code.lines() {
        if let Some(p) = pending.as_mut() {
            p.push(' ');
            p.push_str(line.trim());
            if line.contains(';') {
                out.push(pending.take().unwrap());
            }
            continue;
        }
        let t = line.trim_start();
        let is_use = t.starts_with("use ") || (t.starts_with("pub") && t.contains(" use "));
        if is_use && !line.contains(';') {
            pending = Some(t.to_string());
        } else {
            out.push(line.to_string());
        }
    }
    out.extend(pending);
    out
}

/// Whether a logical line is a re-export (`pub use`, `pub(crate) use`, ...).
fn is_reexport(line: &str) -> bool {
    let t = line.trim_start();
    t.starts_with("pub") && t.split_whitespace().nth(1) == Some("use")
}

/// The modules each module uses, module-level edges, self-edges dropped: (uses, re-exports).
/// A re-export is a dependency for the stage order but, being a module's interface, not a use
/// that can close a circle (a parent re-exports its children, which use each other's items).
type Edges = BTreeMap<Module, (BTreeSet<Module>, BTreeSet<Module>)>;

fn edges(src: &Path) -> Edges {
    let mods = modules(src);
    let mut out = BTreeMap::new();
    for (m, file) in &mods {
        let code = code_only(&std::fs::read_to_string(file).unwrap());
        assert!(
            !code.contains("crate as ") && !code.contains("self as "),
            "{}: an alias of the crate hides its paths from this scan",
            file.display()
        );
        // A file's `super` is its parent module, except for mod.rs/lib.rs, whose `super` is one more up.
        let is_dir_mod = file.file_name().is_some_and(|f| f == "mod.rs" || f == "lib.rs");
        let parent: Module =
            if is_dir_mod { m[..m.len().saturating_sub(1)].to_vec() } else { m[..m.len() - 1].to_vec() };
        let own: Module = m.clone();
        let (mut uses, mut reexports) = (BTreeSet::new(), BTreeSet::new());
        let children: Vec<&Module> =
            mods.keys().filter(|k| is_dir_mod && k.len() == own.len() + 1 && k.starts_with(&own)).collect();
        for line in statements(&code) {
            let t = line.trim_start();
            // `mod` lines declare; `use super::*;` is an inline test module's import of its file's module.
            if t.starts_with("mod ") || t.starts_with("pub mod ") || t == "use super::*;" {
                continue;
            }
            let set = if is_reexport(&line) { &mut reexports } else { &mut uses };
            let mut found = Vec::new();
            for (prefix, base) in
                [("crate::", Vec::new()), ("super::", parent.clone()), ("self::", own.clone())]
            {
                for (at, _) in line.match_indices(prefix) {
                    // `$crate::` inside macros is the root too; skip `foo_crate::`-like idents.
                    let before = line[..at].chars().last();
                    if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                        continue;
                    }
                    for p in paths_at(&line[at + prefix.len()..]) {
                        let mut full = base.clone();
                        full.extend(p);
                        found.push(full);
                    }
                }
            }
            // A module file may name its own children by a bare path (`results::header`, `spec::X`
            // in lib.rs, `pub use fan::Fan`).
            for child in &children {
                let name = format!("{}::", child[own.len()]);
                let named = line.match_indices(&name).any(|(at, _)| {
                    !line[..at].chars().last().is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':')
                });
                if named {
                    found.push((*child).clone());
                }
            }
            for full in found {
                // The longest module that prefixes the path.
                let target =
                    (0..=full.len()).rev().map(|k| full[..k].to_vec()).find(|k| mods.contains_key(k));
                if let Some(target) = target
                    && target != *m
                {
                    if std::env::var("GRAPH_DEBUG").is_ok() {
                        eprintln!("{} -> {}: {line}", show(m), show(&target));
                    }
                    set.insert(target);
                }
            }
        }
        out.insert(m.clone(), (uses, reexports));
    }
    out
}

/// The graph of the uses alone.
fn uses(e: &Edges) -> BTreeMap<Module, BTreeSet<Module>> {
    e.iter().map(|(m, (u, _))| (m.clone(), u.clone())).collect()
}

/// A cycle of the graph, if it has one.
fn cycle(g: &BTreeMap<Module, BTreeSet<Module>>) -> Option<Vec<Module>> {
    fn visit(
        n: &Module,
        g: &BTreeMap<Module, BTreeSet<Module>>,
        state: &mut BTreeMap<Module, u8>,
        path: &mut Vec<Module>,
    ) -> Option<Vec<Module>> {
        match state.get(n) {
            Some(2) => return None,
            Some(1) => {
                let at = path.iter().position(|p| p == n).unwrap();
                let mut c = path[at..].to_vec();
                c.push(n.clone());
                return Some(c);
            }
            _ => {}
        }
        state.insert(n.clone(), 1);
        path.push(n.clone());
        for m in g.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, g, state, path) {
                return Some(c);
            }
        }
        path.pop();
        state.insert(n.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    g.keys().find_map(|n| visit(n, g, &mut state, &mut Vec::new()))
}

fn show(m: &Module) -> String {
    if m.is_empty() { "crate".into() } else { m.join("::") }
}

fn stage(m: &Module) -> usize {
    let first = m.first().map_or("", String::as_str);
    STAGES.iter().position(|s| *s == first).unwrap_or_else(|| panic!("module {} is in no stage", show(m)))
}

fn src(krate: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(krate).join("src")
}

#[test]
fn study_stages_run_one_way() {
    let e = edges(&src("study"));
    assert!(e.len() > 15, "the scan found the modules: {:?}", e.keys().map(show).collect::<Vec<_>>());
    let mut backwards = Vec::new();
    for (m, (u, r)) in &e {
        for t in u.iter().chain(r) {
            if stage(t) > stage(m) {
                backwards.push(format!("{} uses {}", show(m), show(t)));
            }
        }
    }
    assert!(backwards.is_empty(), "a stage uses a later one: {backwards:#?}");
    let g = uses(&e);
    assert_eq!(cycle(&g), None, "the study modules have a cycle");
    // The scan sees edges at all (a scan that finds nothing would pass the checks above).
    assert!(g[&vec!["kinds".to_string(), "robustness".to_string()]].contains(&vec!["exec".to_string()]));
    assert!(g[&vec!["plan".to_string()]].contains(&vec!["spec".to_string()]));
}

#[test]
fn clutch_modules_have_no_cycle() {
    let g = uses(&edges(&src("clutch")));
    assert!(g.len() > 5);
    assert_eq!(cycle(&g), None, "the clutch modules have a cycle");
}

#[test]
fn the_scanner_reads_grouped_imports_and_ignores_comments_and_strings() {
    // A grouped import split over lines is one statement, and re-exports are told apart.
    let st = statements(
        "use crate::{\n    kinds::robustness,\n    exec,\n};\npub use crate::write::x;\nlet a = 1;",
    );
    assert_eq!(st[0], "use crate::{ kinds::robustness, exec, };");
    assert!(is_reexport(&st[1]) && !is_reexport(&st[0]) && st.len() == 3);
    assert_eq!(paths_at("{ kinds::robustness, exec, }"), vec![vec!["kinds", "robustness"], vec!["exec"]]);
    let code = code_only(
        "use crate::{a::b, c::{d, e}}; // crate::x\nlet s = \"crate::y\"; /* crate::z */ crate::f::g();",
    );
    assert!(!code.contains("crate::x") && !code.contains("crate::y") && !code.contains("crate::z"));
    let at = code.find("crate::").unwrap();
    let paths = paths_at(&code[at + 7..]);
    assert_eq!(paths, vec![vec!["a", "b"], vec!["c", "d"], vec!["c", "e"]]);
    let mut g = BTreeMap::new();
    g.insert(vec!["a".to_string()], BTreeSet::from([vec!["b".to_string()]]));
    g.insert(vec!["b".to_string()], BTreeSet::from([vec!["a".to_string()]]));
    assert!(cycle(&g).is_some(), "a two-module circle is found");
}
