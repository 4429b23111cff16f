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
    let expected: Vec<&str> = xval_systems::all().iter().chain(&xval_systems::examples()).map(|s| s.id()).collect();
    assert_eq!(ids, expected);
}

/// The teaching example runs from the CLI by its exact id, and no prefix or `all` reaches it; an
/// empty id selects nothing and is an input error.
#[test]
fn example_by_exact_id_and_empty_id_refused() {
    let d = tempfile::tempdir().unwrap();
    let o = validate(&["example_pendulum", "--out", d.path().to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(d.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["systems"].as_array().unwrap().len(), 1);
    assert_eq!(s["systems"][0]["system"], "example_pendulum");
    assert_eq!(s["systems"][0]["first_departing"]["stage"], "planted.sign_error");
    let e = tempfile::tempdir().unwrap();
    let o = validate(&["", "hw_p4", "--out", e.path().to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("an empty system id selects no system"));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(e.path().join("summary.json")).unwrap()).unwrap();
    let systems: Vec<&str> = s["systems"].as_array().unwrap().iter().map(|x| x["system"].as_str().unwrap()).collect();
    assert_eq!(systems, vec!["hw_p4_vertical_slider_pendulum"], "the empty id added no system");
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
    // run_a, run_b and the generic run (issue 16: values without coincidences).
    assert_eq!(results.len(), 10 * 3, "hw_p1: 10 stages x 3 runs");
    for r in results {
        assert_eq!(r["system"], "hw_p1_cart_spring_pendulum");
        for k in ["stage", "run", "verdict", "level", "component", "engine_steps", "l1", "l2", "l3"] {
            assert!(r.get(k).is_some(), "field {k}");
        }
        assert!(["agrees", "approximates", "disagrees", "not_comparable"].contains(&r["verdict"].as_str().unwrap()));
    }
    // Nothing but the report set is left in the folder: its links, `.reports` and the one set
    // folder it points to (no temporary or probe file).
    let set = std::fs::read_link(d.path().join(".reports")).unwrap().to_string_lossy().into_owned();
    let mut names: Vec<String> =
        std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    let mut want: Vec<String> =
        ["csv", "details.md", "index.html", "junit.xml", "summary.json", "summary.md", "systems", ".reports", ".xval-reports", &set]
            .iter()
            .map(|s| s.to_string())
            .collect();
    want.sort();
    assert_eq!(names, want);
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

fn read(p: &std::path::Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

/// Same inputs, same bytes, whatever the thread count (the measured seconds, wall and thread,
/// are the fields excluded).
#[test]
fn reports_are_identical_across_job_counts() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    for (d, j) in [(&a, "1"), (&b, "2")] {
        let o = validate(&["hw_p1", "--quiet", "--out", d.path().to_str().unwrap(), "--jobs", j]);
        assert_eq!(o.status.code(), Some(0));
    }
    // Every `*seconds` field at any depth (the run's parts, its checks, the sweeps).
    fn untimed_json(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.retain(|k, _| !k.ends_with("seconds"));
                m.values_mut().for_each(untimed_json);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(untimed_json),
            _ => {}
        }
    }
    let strip = |s: String| {
        let mut v: serde_json::Value = serde_json::from_str(&s).unwrap();
        untimed_json(&mut v);
        v.to_string()
    };
    assert_eq!(strip(read(&a.path().join("summary.json"))), strip(read(&b.path().join("summary.json"))));
    // JUnit's `time` attributes are measurements; everything else is the same bytes.
    let untimed = |s: String| {
        let mut o = String::new();
        let mut rest = s.as_str();
        while let Some(i) = rest.find(" time=\"") {
            o.push_str(&rest[..i]);
            rest = &rest[i + 7..];
            rest = &rest[rest.find('"').unwrap() + 1..];
        }
        o + rest
    };
    assert_eq!(untimed(read(&a.path().join("junit.xml"))), untimed(read(&b.path().join("junit.xml"))));
    for f in [
        "index.html",
        "summary.md",
        "details.md",
        "systems/hw_p1_cart_spring_pendulum.html",
        "csv/hw_p1_cart_spring_pendulum/newton.state__run_b.csv.gz",
    ] {
        assert_eq!(std::fs::read(a.path().join(f)).unwrap(), std::fs::read(b.path().join(f)).unwrap(), "{f}");
    }
}

/// The committed baseline passes; a deliberately altered one fails with exit 1 and says what changed.
#[test]
fn baseline_gate_fails_on_an_altered_baseline() {
    let d = tempfile::tempdir().unwrap();
    let committed = concat!(env!("CARGO_MANIFEST_DIR"), "/reports/baseline.json");
    let out = d.path().join("out");
    let o = validate(&["hw_p1", "--quiet", "--out", out.to_str().unwrap(), "--baseline", committed]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));

    let mut b: serde_json::Value = serde_json::from_str(&read(std::path::Path::new(committed))).unwrap();
    let e = b["entries"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|e| e["system"] == "hw_p1_cart_spring_pendulum" && e["stage"] == "newton.state" && e["run"] == "run_a")
        .unwrap();
    e["verdict"] = "agrees".into();
    e["level"] = serde_json::Value::Null;
    e["component"] = serde_json::Value::Null;
    // As a record of an agreeing stage reads: within its tolerances (the baseline is refused otherwise).
    for k in ["l1_usage", "l2_usage", "l4_usage"] {
        if e.get(k).is_some_and(|v| v.is_number()) {
            e[k] = 0.5.into();
        }
    }
    let altered = d.path().join("altered.json");
    std::fs::write(&altered, serde_json::to_string(&b).unwrap()).unwrap();
    let o = validate(&["hw_p1", "--quiet", "--out", out.to_str().unwrap(), "--baseline", altered.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("newton.state run_a: agrees -> disagrees (L1 x'')"), "{err}");

    // --update-baseline rewrites it deliberately, after which the gate passes again.
    let o = validate(&["hw_p1", "--quiet", "--out", out.to_str().unwrap(), "--baseline", altered.to_str().unwrap(), "--update-baseline"]);
    assert_eq!(o.status.code(), Some(0));
    let o = validate(&["hw_p1", "--quiet", "--out", out.to_str().unwrap(), "--baseline", altered.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
}

/// SIGINT or SIGTERM mid-run: exit 130, the previous reports untouched, no temporary files.
#[test]
fn interrupted_run_leaves_previous_reports_whole() {
    for sig in ["-INT", "-TERM"] {
        let d = tempfile::tempdir().unwrap();
        // A report folder an earlier run wrote (marked as the suite's own), with its summary.
        std::fs::write(d.path().join(".xval-reports"), "").unwrap();
        std::fs::write(d.path().join("summary.json"), "previous").unwrap();
        let mut child =
            Command::new(env!("CARGO_BIN_EXE_validate")).args(["all", "--quiet", "--out", d.path().to_str().unwrap()]).spawn().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1500));
        let st = Command::new("kill").args([sig, &child.id().to_string()]).status().unwrap();
        assert!(st.success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(130), "{sig}");
        assert_eq!(read(&d.path().join("summary.json")), "previous", "{sig}");
        let mut left: Vec<_> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect();
        left.sort();
        assert_eq!(left, vec![".xval-reports".to_string(), "summary.json".to_string()], "{sig}");
    }
}

/// JUnit under a baseline: a disagreement the baseline expects passes, carrying the expected
/// verdict; a change fails with the before and after, the first exceedance and the link;
/// without a baseline every disagreement fails (today's meaning). Every case has a `time`.
#[test]
fn junit_tells_known_disagreements_from_changes() {
    let d = tempfile::tempdir().unwrap();
    let committed = concat!(env!("CARGO_MANIFEST_DIR"), "/reports/baseline.json");
    let out = d.path().join("out");
    let junit = |args: &[&str]| -> (Option<i32>, String) {
        let mut a = vec!["hw_p1", "--quiet", "--out", out.to_str().unwrap()];
        a.extend_from_slice(args);
        let o = validate(&a);
        (o.status.code(), read(&out.join("junit.xml")))
    };
    let failures = |x: &str| x.matches("<failure").count();
    let cases = |x: &str| x.matches("<testcase ").count();
    let timed = |x: &str| x.split("<testcase ").skip(1).all(|c| c[..c.find('>').unwrap()].contains(" time=\""));

    let (code, plain) = junit(&[]);
    assert_eq!(code, Some(0));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let disagree = s["results"].as_array().unwrap().iter().filter(|r| r["verdict"] == "disagrees").count();
    assert!(disagree > 0);
    assert_eq!(failures(&plain), disagree, "no baseline: every disagreement fails");
    assert!(timed(&plain), "every test case has a time");
    assert!(
        plain.contains("the trajectories part at t = ") && plain.contains("report: systems/hw_p1_cart_spring_pendulum.html#cmp-"),
        "failure bodies"
    );

    let (code, gated) = junit(&["--baseline", committed]);
    assert_eq!(code, Some(0));
    assert_eq!(failures(&gated), 0, "under the committed baseline the known disagreements pass");
    assert_eq!(cases(&gated), cases(&plain));
    assert!(gated.contains("name=\"expected_verdict\" value=\"disagrees (L1 x&apos;&apos;)\""), "the expected verdict is a property");

    let mut b: serde_json::Value = serde_json::from_str(&read(std::path::Path::new(committed))).unwrap();
    let e = b["entries"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|e| e["system"] == "hw_p1_cart_spring_pendulum" && e["stage"] == "newton.state" && e["run"] == "run_a")
        .unwrap();
    e["verdict"] = "agrees".into();
    e["level"] = serde_json::Value::Null;
    e["component"] = serde_json::Value::Null;
    // As a record of an agreeing stage reads: within its tolerances (the baseline is refused otherwise).
    for k in ["l1_usage", "l2_usage", "l4_usage"] {
        if e.get(k).is_some_and(|v| v.is_number()) {
            e[k] = 0.5.into();
        }
    }
    let altered = d.path().join("altered.json");
    std::fs::write(&altered, serde_json::to_string(&b).unwrap()).unwrap();
    let (code, changed) = junit(&["--baseline", altered.to_str().unwrap()]);
    assert_eq!(code, Some(1));
    assert_eq!(failures(&changed), 1, "only the change fails");
    assert!(changed.contains("before: agrees") && changed.contains("after: L1 x&apos;&apos;"), "{changed}");
    let md = read(&out.join("summary.md"));
    assert!(md.lines().take(12).any(|l| l.contains("1 change(s)")), "the first screen says what changed:\n{md}");
    assert!(md.lines().all(|l| l.chars().count() <= 300));
}
