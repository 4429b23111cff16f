//! The declared approximations of the 17 course systems: every such stage is judged by its
//! amplitude ladder, so it `approximates` or `disagrees` on every run, never `agrees`. Read from
//! a fresh full run's `summary.json` (`XVAL_REPORTS`, which `make test` points at the gate's
//! run), so it asserts on what the code computes now, at no engine run of its own.

use std::collections::BTreeSet;

/// The fresh full run's summary (`make test` sets `XVAL_REPORTS` to the gate's report folder).
pub(crate) fn full_run_summary() -> serde_json::Value {
    let dir = std::path::PathBuf::from(std::env::var("XVAL_REPORTS").expect("XVAL_REPORTS: a folder of a full run's reports"));
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// (system, stage) of every declared approximation of the course systems.
fn declared() -> BTreeSet<(String, String)> {
    let mut out = BTreeSet::new();
    for s in xval_systems::all() {
        let table: xval::data::config::ParamTable = Default::default();
        // The stage list does not depend on the parameters; a system's stages are read through a
        // bound set of its first run's parameters.
        let cfg = xval::data::config::SystemConfig::load(&xval_systems::data_dir().join(format!("{}.toml", s.id()))).unwrap();
        let run = cfg.runs.values().next().unwrap();
        let bound = s.bind(&run.params, cfg.params.get(&run.params).unwrap_or(&table)).unwrap();
        for st in bound.stages() {
            if st.approx.is_some() {
                out.insert((s.id().to_string(), st.name.to_string()));
            }
        }
    }
    out
}

fn key(r: &serde_json::Value) -> (String, String) {
    (r["system"].as_str().unwrap().to_string(), r["stage"].as_str().unwrap().to_string())
}

#[test]
#[ignore = "needs a full run's reports: XVAL_REPORTS=<dir> (make test sets it)"]
fn full_run_every_declared_approximation_approximates_or_disagrees_never_agrees() {
    let declared = declared();
    // At least these: lab 4's linear stages, lab 5's small-angle, products-dropped, linear-tire
    // and no-slip stages, and 7.2e's linear closed form.
    for (sys, stage) in [
        ("lab4_half_car", "state_linear"),
        ("lab4_half_car", "code.rhsLINEAR"),
        ("lab5_trailer", "coupled.small_th"),
        ("lab5_trailer", "coupled.products_dropped"),
        ("lab5_trailer", "state_slip"),
        ("lab5_trailer_noslip", "state_noslip"),
        ("text_p7_2e_torque_free_spin", "closed_form"),
    ] {
        assert!(declared.contains(&(sys.to_string(), stage.to_string())), "{sys} {stage} is not declared an approximation");
    }
    let s = full_run_summary();
    let mut seen = BTreeSet::new();
    for r in s["results"].as_array().unwrap() {
        let key = key(r);
        if !declared.contains(&key) {
            continue;
        }
        let v = r["verdict"].as_str().unwrap();
        assert!(v == "approximates" || v == "disagrees", "{key:?} run {}: {v}", r["run"]);
        // The ladder ran and its orders were fitted, for every declared stage on every run.
        let amp = &r["amplitude"];
        assert!(amp.is_object(), "{key:?} {}: no amplitude ladder", r["run"]);
        seen.insert(key);
    }
    assert_eq!(seen, declared, "every declared stage has results in the full run");
}

/// Nothing the suite does not declare is judged by the ladder: every other stage keeps the
/// exact-dynamics verdicts (`agrees` is possible only for them).
#[test]
#[ignore = "needs a full run's reports: XVAL_REPORTS=<dir> (make test sets it)"]
fn full_run_only_declared_stages_approximate() {
    let declared = declared();
    let s = full_run_summary();
    let results = s["results"].as_array().unwrap();
    assert!(!results.is_empty());
    for r in results {
        let key = key(r);
        if r["verdict"] == "approximates" {
            assert!(declared.contains(&key), "{key:?} approximates but declares no approximation");
        }
        if !declared.contains(&key) {
            assert!(r["amplitude"].is_null(), "{key:?} {}: an amplitude ladder on a stage that declares no approximation", r["run"]);
        }
    }
}
