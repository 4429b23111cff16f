//! The `validate` binary as a user runs it.

use std::process::Command;

fn validate(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_validate")).args(args).output().expect("runs")
}

#[test]
fn list_prints_one_id_per_line() {
    let o = validate(&["list"]);
    assert_eq!(o.status.code(), Some(0));
    let out = String::from_utf8(o.stdout).unwrap();
    let ids: Vec<&str> = out.lines().map(|l| l.split_whitespace().next().unwrap()).collect();
    let expected: Vec<&str> = xval_systems::all().iter().map(|s| s.id()).collect();
    assert_eq!(ids, expected);
}

#[test]
fn prefix_selects_a_system_and_writes_the_summary() {
    let d = tempfile::tempdir().unwrap();
    let o = validate(&["hw_p1", "--out", d.path().to_str().unwrap(), "--jobs", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(d.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["mujoco_version"], 222);
    assert!(s["wall_seconds"].as_f64().unwrap() > 0.0);
    let results = s["results"].as_array().unwrap();
    assert_eq!(results.len(), 10 * 2, "hw_p1: 10 stages x 2 runs");
    for r in results {
        assert_eq!(r["system"], "hw_p1_cart_spring_pendulum");
        for k in ["stage", "run", "verdict", "level", "component", "engine_steps", "l1", "l2", "l3"] {
            assert!(r.get(k).is_some(), "field {k}");
        }
        assert!(["agrees", "disagrees", "not_comparable"].contains(&r["verdict"].as_str().unwrap()));
    }
    // Nothing but the report is left in the folder.
    let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(names.iter().all(|n| !n.to_string_lossy().starts_with('.')), "{names:?}");
}

#[test]
fn unknown_id_is_an_error_but_the_others_are_validated() {
    let d = tempfile::tempdir().unwrap();
    let o = validate(&["hw_p1", "no_such_system", "--out", d.path().to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no_such_system"));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(d.path().join("summary.json")).unwrap()).unwrap();
    assert!(!s["results"].as_array().unwrap().is_empty());
    assert_eq!(s["errors"][0]["system"], "no_such_system");
}

#[test]
fn out_that_is_a_file_is_refused_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("file");
    std::fs::write(&f, "x").unwrap();
    let o = validate(&["all", "--out", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a directory"));
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "x");
}

#[test]
fn bad_flags_exit_2() {
    assert_eq!(validate(&["all", "--jobs", "0"]).status.code(), Some(2));
    assert_eq!(validate(&["all", "--no-such-flag"]).status.code(), Some(2));
    assert_eq!(validate(&["list", "all"]).status.code(), Some(2));
}
