//! Checks on a fresh full run's reports (`make test` points `XVAL_REPORTS` at the gate's report
//! folder and `XVAL_FINDINGS` at the findings the gate's run wrote), so they assert on what the
//! code computes now at no engine run of their own: the docs that describe the output
//! (`docs/SCHEMA.md`, `docs/FINDINGS.md`) and the limits the README promises of it.

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn reports() -> PathBuf {
    PathBuf::from(std::env::var("XVAL_REPORTS").expect("XVAL_REPORTS: a folder of a full run's reports"))
}

fn docs(name: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs").join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Every table of `docs/SCHEMA.md`: its heading path and the field names of its first column.
fn schema_tables(text: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut current: Option<String> = None;
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("### ") {
            let path = if h.trim() == "(top level)" { String::new() } else { h.trim().to_string() };
            out.entry(path.clone()).or_default();
            current = Some(path);
        } else if let (Some(path), Some(row)) = (&current, line.strip_prefix("| `")) {
            if let Some(name) = row.split('`').next() {
                out.get_mut(path).unwrap().insert(name.to_string());
            }
        } else if line.starts_with("## ") {
            current = None;
        }
    }
    out
}

/// Walks a JSON value and lists every (object path, key) the schema must document.
fn walk(v: &Value, path: &str, maps: &BTreeSet<String>, out: &mut BTreeSet<(String, String)>) {
    match v {
        Value::Object(m) if maps.contains(&format!("{path}.*")) => {
            for x in m.values() {
                walk(x, &format!("{path}.*"), maps, out);
            }
        }
        Value::Object(m) => {
            for (k, x) in m {
                out.insert((path.to_string(), k.clone()));
                let child = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                walk(x, &child, maps, out);
            }
        }
        Value::Array(a) => {
            for x in a {
                match x {
                    // A pair whose second element is an object: `a[][1]`.
                    Value::Array(pair) if pair.len() == 2 && pair[1].is_object() => walk(&pair[1], &format!("{path}[][1]"), maps, out),
                    _ => walk(x, &format!("{path}[]"), maps, out),
                }
            }
        }
        _ => {}
    }
}

#[test]
#[ignore = "needs a full run's reports: XVAL_REPORTS=<dir> (make test sets it)"]
fn full_run_summary_fields_are_all_documented_in_the_schema() {
    let tables = schema_tables(&docs("SCHEMA.md"));
    assert!(tables.len() > 20, "docs/SCHEMA.md: {} tables read", tables.len());
    let maps: BTreeSet<String> = tables.keys().filter(|k| k.ends_with(".*")).cloned().collect();
    let summary: Value = serde_json::from_slice(&std::fs::read(reports().join("summary.json")).unwrap()).unwrap();
    let mut fields = BTreeSet::new();
    walk(&summary, "", &maps, &mut fields);
    assert!(fields.len() > 100, "{} fields", fields.len());
    let missing: Vec<String> = fields
        .iter()
        .filter(|(path, key)| !tables.get(path).is_some_and(|t| t.contains(key)))
        .map(|(path, key)| format!("`{key}` of `{}`", if path.is_empty() { "(top level)" } else { path }))
        .collect();
    assert!(missing.is_empty(), "summary.json fields docs/SCHEMA.md does not document:\n{}", missing.join("\n"));
}

#[test]
fn the_schema_walk_reads_pairs_maps_and_arrays() {
    let tables = schema_tables("### (top level)\n| `a` | x |\n### a[]\n| `b` | y |\n### a[].m.*\n| `v` |\n## other\n| `zzz` |\n");
    assert_eq!(tables[""], BTreeSet::from(["a".to_string()]));
    let maps: BTreeSet<String> = BTreeSet::from(["a[].m.*".to_string()]);
    let v: Value = serde_json::from_str(r#"{"a":[{"b":1,"m":{"any":{"v":2}},"p":[["x",{"q":3}]]}]}"#).unwrap();
    let mut f = BTreeSet::new();
    walk(&v, "", &maps, &mut f);
    let want: BTreeSet<(String, String)> = [("", "a"), ("a[]", "b"), ("a[]", "m"), ("a[].m.*", "v"), ("a[]", "p"), ("a[].p[][1]", "q")]
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    assert_eq!(f, want);
}

#[test]
#[ignore = "needs a full run's findings: XVAL_FINDINGS=<file> (make test sets it)"]
fn full_run_findings_doc_is_current() {
    let fresh = std::fs::read_to_string(std::env::var("XVAL_FINDINGS").expect("XVAL_FINDINGS: the findings of a full run")).unwrap();
    let doc = docs("FINDINGS.md");
    let part = |t: &str| -> String {
        let (a, b) =
            (t.find(xval::report::findings::BEGIN).expect("begin marker"), t.find(xval::report::findings::END).expect("end marker"));
        t[a..b].to_string()
    };
    if let Err(e) = xval::report::findings::same(&part(&doc), &part(&fresh)) {
        panic!("docs/FINDINGS.md is not what the run finds ({e}); `make findings` rewrites it");
    }
}

#[test]
#[ignore = "needs a full run's reports: XVAL_REPORTS=<dir> (make test sets it)"]
fn full_run_summary_md_keeps_every_line_within_300_characters() {
    let md = std::fs::read_to_string(reports().join("summary.md")).unwrap();
    let long: Vec<String> = md
        .lines()
        .enumerate()
        .filter(|(_, l)| l.chars().count() > 300)
        .map(|(k, l)| format!("line {}: {} characters", k + 1, l.chars().count()))
        .collect();
    assert!(long.is_empty(), "summary.md:\n{}", long.join("\n"));
}
