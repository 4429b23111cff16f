//! The declared approximations of the 17 course systems (issue 17): every such stage is judged by
//! its amplitude ladder, so it `approximates` or `disagrees` on every run, never `agrees`. Read
//! from the committed baseline, which `make test`'s gate holds the full run to (a run whose
//! verdicts differ from it fails the gate), so this costs no engine run of its own.

use std::collections::BTreeSet;

fn baseline() -> serde_json::Value {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/baseline.json");
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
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

#[test]
fn every_declared_approximation_approximates_or_disagrees_never_agrees() {
    let declared = declared();
    // At least the stages issue 17 names: lab 4's linear stages, lab 5's small-angle,
    // products-dropped, linear-tire and no-slip stages, and 7.2e's linear closed form.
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
    let b = baseline();
    let mut seen = BTreeSet::new();
    for e in b["entries"].as_array().unwrap() {
        let key = (e["system"].as_str().unwrap().to_string(), e["stage"].as_str().unwrap().to_string());
        if !declared.contains(&key) {
            continue;
        }
        let v = e["verdict"].as_str().unwrap();
        assert!(v == "approximates" || v == "disagrees", "{key:?} run {}: {v}", e["run"]);
        // The ladder's orders are recorded (and gated) for every declared stage.
        assert!(e.get("amp_l1_order").is_some() && e.get("amp_l2_order").is_some(), "{key:?} {}: no ladder figures", e["run"]);
        seen.insert(key);
    }
    assert_eq!(seen, declared, "every declared stage has results in the baseline");
}

/// Nothing the suite does not declare is judged by the ladder: every other stage keeps the
/// exact-dynamics verdicts (`agrees` is possible only for them).
#[test]
fn only_declared_stages_approximate() {
    let declared = declared();
    for e in baseline()["entries"].as_array().unwrap() {
        let key = (e["system"].as_str().unwrap().to_string(), e["stage"].as_str().unwrap().to_string());
        if e["verdict"] == "approximates" {
            assert!(declared.contains(&key), "{key:?} approximates but declares no approximation");
        }
    }
}
