//! Every system has a run without coincidences (issue 16): an error is only visible where the two
//! forms differ, and parameter values that coincide hide some (lab 2's f_n = 1 Hz makes
//! (2 pi f_n)^2 equal 4 pi^2 f_n; l0 = 1 m hides a missing or extra l0 factor; an unforced run
//! hides a wrong input term). A generic run has:
//! - no parameter equal to 0 or 1 (a factor of it would vanish or not show),
//! - no two parameters of equal size, and no simple ratio p/q between any two (|p|, |q| <= 6: a
//!   parameter replaced by another, or a factor 2 of one, would not show),
//! - every input non-zero over the run (here: on a grid of 1000 times over its horizon at its
//!   initial state, which covers the L1 samples' times; an input may depend on the state, so
//!   it is evaluated there).
//!
//! Integer settings that are not physical values (a count, a flag) are exempt: only the floats
//! of the parameter set are parameters here.

use xval::data::config::{ParamTable, SystemConfig};

/// The largest numerator and denominator of a ratio counted as simple.
const MAX_TERM: i64 = 6;
/// Two values count as coinciding within this relative distance (a data file's decimals).
const CLOSE: f64 = 1e-9;

fn floats(prefix: &str, v: &toml::Value, out: &mut Vec<(String, f64)>) {
    match v {
        toml::Value::Float(f) => out.push((prefix.to_string(), *f)),
        toml::Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| floats(&format!("{prefix}[{i}]"), x, out)),
        toml::Value::Table(t) => t.iter().for_each(|(k, x)| floats(&format!("{prefix}.{k}"), x, out)),
        _ => {}
    }
}

/// What makes a parameter set coincident, or nothing.
pub fn coincidences(table: &ParamTable) -> Vec<String> {
    let mut ps = vec![];
    for (k, v) in table {
        floats(k, v, &mut ps);
    }
    let mut why = vec![];
    for (n, v) in &ps {
        if *v == 0.0 || (v.abs() - 1.0).abs() <= CLOSE {
            why.push(format!("{n} = {v}"));
        }
    }
    for (i, (a, x)) in ps.iter().enumerate() {
        for (b, y) in &ps[i + 1..] {
            if *x == 0.0 || *y == 0.0 {
                continue;
            }
            let r = (x / y).abs();
            for q in 1..=MAX_TERM {
                let p = (r * q as f64).round();
                if p >= 1.0 && p <= MAX_TERM as f64 && (r - p / q as f64).abs() <= CLOSE * r {
                    why.push(format!("{a}/{b} = {p}/{q}"));
                    break;
                }
            }
        }
    }
    why
}

#[test]
fn every_system_has_a_run_without_coincidences() {
    let mut missing = vec![];
    for sys in xval_systems::all() {
        let path = xval_systems::data_dir().join(format!("{}.toml", sys.id()));
        let cfg = SystemConfig::load(&path).unwrap();
        let mut found = false;
        let mut seen = vec![];
        for (name, run) in &cfg.runs {
            let table = &cfg.params[&run.params];
            let mut why = coincidences(table);
            let p = xval::pipeline::prepare(sys, &cfg, name).unwrap();
            let nu = p.waves.len();
            let mut u = vec![0.0; nu];
            for k in 0..1000 {
                let t = run.horizon * k as f64 / 1000.0;
                xval::sim::integrate::inputs_at(&p.waves, t, &p.y0, &mut u);
                if let Some(i) = u.iter().position(|v| *v == 0.0) {
                    why.push(format!("input {} is 0 at t = {t}", sys.inputs()[i].name));
                    break;
                }
            }
            if why.is_empty() {
                found = true;
            }
            seen.push(format!("{name}: {}", why.join(", ")));
        }
        if !found {
            missing.push(format!("{}: {}", sys.id(), seen.join("; ")));
        }
    }
    assert!(missing.is_empty(), "systems without a generic run:\n{}", missing.join("\n"));
}

#[test]
fn the_rule_sees_the_issues_coincidences() {
    let t = |s: &str| -> ParamTable { s.parse().unwrap() };
    assert!(!coincidences(&t("m = 5.0\nf = 1.0\nl0 = 1.3")).is_empty(), "f = 1");
    assert!(!coincidences(&t("m = 2.0\nM = 4.0")).is_empty(), "M/m = 2");
    assert!(!coincidences(&t("a = 0.75\nb = 0.75")).is_empty(), "a = b");
    assert!(!coincidences(&t("a = 0.6\nb = 0.4")).is_empty(), "a/b = 3/2");
    assert!(coincidences(&t("m = 2.3\nf = 0.83\nl0 = 0.71\ng = 9.81")).is_empty());
}
