//! The harness's layers import one way (`crates/harness/src/lib.rs` lists them): a module may
//! use its own layer and those below it, never one above. This reads every source file of the
//! harness and fails on any path that points up, naming the file, the line and both layers; and
//! on any cycle among the modules of the harness or of the systems crate.

use std::path::{Path, PathBuf};

/// The layers, bottom first: the top-level modules of `crates/harness/src`.
const LAYERS: &[&str] = &["data", "math", "model", "sim", "checks", "pipeline", "analysis", "report"];

fn rank(layer: &str) -> Option<usize> {
    LAYERS.iter().position(|l| *l == layer)
}

/// Every `crate::<name>` a source text names outside comments, with its line number.
fn references(text: &str) -> Vec<(usize, String)> {
    let mut out = vec![];
    for (i, line) in text.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(k) = rest.find("crate::") {
            let after = &rest[k + "crate::".len()..];
            let name: String = after.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
            out.push((i + 1, name));
            rest = after;
        }
    }
    out
}

/// The upward imports of one file of layer `layer`.
fn violations(layer: &str, file: &Path, text: &str) -> Vec<String> {
    let Some(own) = rank(layer) else { return vec![] };
    references(text)
        .into_iter()
        .filter_map(|(line, to)| match rank(&to) {
            Some(r) if r > own => Some(format!("{}:{line}: layer `{layer}` imports `crate::{to}`, a layer above it", file.display())),
            Some(_) => None,
            // The crate root re-exports every layer: a path through it hides which one.
            None => Some(format!("{}:{line}: `crate::{to}` goes through the crate root; name the layer", file.display())),
        })
        .collect()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn harness_imports_point_down() {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("crates/harness/src");
    let mut files = vec![];
    rust_files(&src, &mut files);
    let mut bad = vec![];
    let mut per_layer = vec![0usize; LAYERS.len()];
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let first = rel.components().next().unwrap().as_os_str().to_string_lossy().into_owned();
        let layer = first.trim_end_matches(".rs");
        if rel == Path::new("lib.rs") {
            continue; // the crate root re-exports every layer
        }
        let r = rank(layer).unwrap_or_else(|| panic!("{}: a module outside the layers {LAYERS:?}", rel.display()));
        per_layer[r] += 1;
        bad.extend(violations(layer, rel, &std::fs::read_to_string(f).unwrap()));
    }
    assert!(per_layer.iter().all(|n| *n > 0), "every layer has files: {per_layer:?}");
    assert!(bad.is_empty(), "imports that point up:\n{}", bad.join("\n"));
}

#[test]
fn an_upward_import_is_caught_and_comments_are_not() {
    let text = "use crate::data::results::Summary;\n// see crate::report::html\nfn f() { crate::report::html::index_html(s); }\n";
    let v = violations("checks", Path::new("checks/x.rs"), text);
    assert_eq!(v, vec!["checks/x.rs:3: layer `checks` imports `crate::report`, a layer above it".to_string()]);
    assert!(violations("report", Path::new("report/x.rs"), text).is_empty());
    let root = violations("data", Path::new("data/x.rs"), "use crate::Summary;\n");
    assert_eq!(root.len(), 1, "{root:?}");
}

/// A source text without comments and without its test module (everything from the first
/// `#[cfg(test)]`: a test may use what the module's users do).
fn production_code(text: &str) -> String {
    let code: Vec<&str> = text.lines().map(|l| l.split("//").next().unwrap_or("")).collect();
    let code = code.join("\n");
    match code.find("#[cfg(test)]") {
        Some(k) => code[..k].to_string(),
        None => code,
    }
}

/// Whether `code` names `word` as a whole identifier followed by `::`.
fn names_path(code: &str, word: &str) -> bool {
    let pat = format!("{word}::");
    code.match_indices(&pat).any(|(k, _)| code[..k].chars().next_back().is_none_or(|c| !(c.is_alphanumeric() || c == '_' || c == ':')))
}

/// The modules of a folder tree as a graph: a node per file module (`layer` for a folder's
/// `mod.rs`, `layer::file` for a file in it, `file` at the top), an edge per path it names into
/// another (`crate::a::b`, a child by name in a `mod.rs` or the crate root, `super::` to the parent).
fn module_graph(root: &Path, crate_root: &str) -> std::collections::BTreeMap<String, std::collections::BTreeSet<String>> {
    let mut files = vec![];
    rust_files(root, &mut files);
    let node = |rel: &Path| -> String {
        let parts: Vec<String> = rel.with_extension("").components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect();
        match parts.as_slice() {
            [one] => one.clone(),
            [dir, m] if m == "mod" => dir.clone(),
            [dir, m] => format!("{dir}::{m}"),
            _ => parts.join("::"),
        }
    };
    let nodes: std::collections::BTreeSet<String> = files.iter().map(|f| node(f.strip_prefix(root).unwrap())).collect();
    let mut graph = std::collections::BTreeMap::new();
    for f in &files {
        let rel = f.strip_prefix(root).unwrap();
        let me = node(rel);
        let code = production_code(&std::fs::read_to_string(f).unwrap());
        let mut out = std::collections::BTreeSet::new();
        for (_, name) in references(&code) {
            // `crate::a::b`: the file module `a::b` where there is one, else `a`.
            let pat = format!("crate::{name}");
            let after = code.split(&pat).skip(1).filter_map(|t| t.strip_prefix("::")).map(|t| {
                let sub: String = t.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
                format!("{name}::{sub}")
            });
            let targets: Vec<String> = after.filter(|n| nodes.contains(n)).collect();
            if targets.is_empty() {
                out.insert(if nodes.contains(&name) { name.clone() } else { crate_root.to_string() });
            }
            out.extend(targets);
        }
        let is_root = me == crate_root || rel.file_name().is_some_and(|n| n == "mod.rs");
        let prefix = if me == crate_root { String::new() } else { format!("{me}::") };
        for n in &nodes {
            if let Some(child) = n.strip_prefix(&prefix).filter(|c| is_root && !c.contains("::")) {
                if names_path(&code, child) {
                    out.insert(n.clone());
                }
            }
        }
        if names_path(&code, "super") {
            out.insert(me.rsplit_once("::").map(|(p, _)| p.to_string()).unwrap_or_else(|| crate_root.to_string()));
        }
        out.remove(&me);
        graph.insert(me, out);
    }
    graph
}

/// One cycle of the graph, if it has any, as the path that closes it.
fn find_cycle(graph: &std::collections::BTreeMap<String, std::collections::BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit<'g>(
        g: &'g std::collections::BTreeMap<String, std::collections::BTreeSet<String>>,
        n: &'g str,
        path: &mut Vec<&'g str>,
        done: &mut std::collections::BTreeSet<&'g str>,
    ) -> Option<Vec<String>> {
        if let Some(k) = path.iter().position(|p| *p == n) {
            return Some(path[k..].iter().chain(std::iter::once(&n)).map(|s| s.to_string()).collect());
        }
        if done.contains(n) {
            return None;
        }
        path.push(n);
        for m in g.get(n).into_iter().flatten() {
            if let Some(c) = visit(g, m, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n);
        None
    }
    let mut done = std::collections::BTreeSet::new();
    graph.keys().find_map(|n| visit(graph, n, &mut vec![], &mut done))
}

#[test]
fn no_module_cycle_in_the_harness_or_among_the_systems() {
    let base = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for (dir, root) in [("crates/harness/src", "lib"), ("crates/systems/src", "lib")] {
        let g = module_graph(&base.join(dir), root);
        assert!(g.len() > 10, "{dir}: {} modules read", g.len());
        if let Some(c) = find_cycle(&g) {
            panic!("{dir}: modules that import each other: {}", c.join(" -> "));
        }
    }
}

#[test]
fn a_cycle_is_found_through_a_layer_root_and_super() {
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(d.path().join("checks")).unwrap();
    std::fs::write(d.path().join("lib.rs"), "pub mod checks;\n").unwrap();
    std::fs::write(d.path().join("checks/mod.rs"), "pub mod l1;\npub struct Cx { s: l1::Cache }\n").unwrap();
    std::fs::write(d.path().join("checks/l1.rs"), "use super::Cx;\npub struct Cache;\n").unwrap();
    let g = module_graph(d.path(), "lib");
    assert_eq!(find_cycle(&g).map(|c| c.len()), Some(3), "{g:?}");
    std::fs::write(
        d.path().join("checks/l1.rs"),
        "// super::Cx in a comment\npub struct Cache;\n#[cfg(test)]\nmod tests { use super::*; }\n",
    )
    .unwrap();
    assert_eq!(find_cycle(&module_graph(d.path(), "lib")), None);
    std::fs::write(d.path().join("checks/l1.rs"), "use crate::checks::Cx;\npub struct Cache;\n").unwrap();
    assert!(find_cycle(&module_graph(d.path(), "lib")).is_some(), "a path through the crate");
}

/// Whether `code` names `word` as a whole identifier.
fn names_word(code: &str, word: &str) -> bool {
    code.match_indices(word).any(|(k, _)| {
        let before = code[..k].chars().next_back();
        let after = code[k + word.len()..].chars().next();
        before.is_none_or(|c| !(c.is_alphanumeric() || c == '_')) && after.is_none_or(|c| !(c.is_alphanumeric() || c == '_'))
    })
}

/// The checks only judge: the simulation measures every engine figure a run needs before any
/// check runs, so no file under `checks/` names the engine module or its `Engine` (comments and
/// test modules aside). The diagnosis's readings along an edited closed form go through the
/// simulation's `CurveProbe`.
#[test]
fn no_check_holds_the_engine() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("crates/harness/src/checks");
    let mut files = vec![];
    rust_files(&dir, &mut files);
    let bad: Vec<String> = files
        .iter()
        .filter(|f| {
            let code = production_code(&std::fs::read_to_string(f).unwrap());
            names_word(&code, "Engine") || code.contains("sim::engine") || code.contains("mujoco::")
        })
        .map(|f| f.display().to_string())
        .collect();
    assert!(bad.is_empty(), "checks that name the engine:\n{}", bad.join("\n"));
    assert!(names_word("let e: &Engine = x;", "Engine") && !names_word("EngineL5 engine_side", "Engine"));
}
