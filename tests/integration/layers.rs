//! The harness's layers import one way (`crates/harness/src/lib.rs` lists them): a module may
//! use its own layer and those below it, never one above. This reads every source file of the
//! harness and fails on any path that points up, naming the file, the line and both layers.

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
