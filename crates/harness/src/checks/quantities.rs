//! Quantity comparisons (level Q): see [`crate::model::quantity`] for what a system declares.
//! Each quantity stage is judged on the readings the run's own engine trajectory recorded at
//! its output points (the one engine loop of the simulation, `Engine::simulate`).

use crate::checks::check::{Check, Figure, RunCx};
use crate::data::config::{QuantityTol, SystemConfig};
use crate::data::metrics::{worst_failing, ComponentError, ErrorAcc};
use crate::data::results::{ComparisonResult, Level, QuantityResult, Reason, ResultRow, RunOutcome, Series, Verdict};
use crate::model::quantity::{BoundQuantity, Comparison, Window, MAX_CHANNELS, MAX_VALUES};

/// Printed quantities against the engine's readings (module doc): rows of their own, one per
/// (quantity stage, run) that the data file compares.
pub struct Quantities;

impl Check for Quantities {
    fn name(&self) -> &'static str {
        "Q"
    }
    fn run(&self, cx: &RunCx, out: &mut RunOutcome) -> Result<(), String> {
        let stages = cx.prepared.bound.quantities();
        if stages.is_empty() {
            return Ok(());
        }
        let n = cx.sys.quantity_channels().len();
        check_config(&stages, n, cx.cfg)?;
        let traj = cx.engine_traj();
        let rd = Readings {
            t: &traj.t,
            rows: &traj.readings,
            n,
            channels: cx.sys.quantity_channels(),
            failure: traj.failure.as_ref().map(|f| (f.time, f.message.clone())),
        };
        let steps = (rd.t.len().saturating_sub(1) * cx.grid.steps_per_point(cx.run.timestep)) as u64;
        let mut rows = judge(cx.sys.id(), &stages, cx.cfg, cx.name, &cx.run.params, &rd, cx.opts.diagnosis);
        for r in &mut rows {
            r.engine_steps = steps;
        }
        out.rows.extend(rows);
        Ok(())
    }
    fn figures(&self, row: &ResultRow, out: &mut Vec<(&'static str, Figure)>) {
        if let Some(q) = &row.quantity {
            out.push(("q_usage", Figure::Usage(Some(q.usage().min(f64::MAX)))));
        }
    }
}

/// The system's raw readings along the run's engine trajectory: times and flat rows of `n`
/// channels, and the failure that ended it early.
pub struct Readings<'a> {
    pub t: &'a [f64],
    pub rows: &'a [f64],
    pub n: usize,
    /// The channels' names (the diagnosis names a formula's readings by them).
    pub channels: &'a [&'static str],
    pub failure: Option<(f64, String)>,
}

/// Checks that every comparison of the system names a tolerance of the data file.
pub fn check_config(stages: &[BoundQuantity], channels: usize, cfg: &SystemConfig) -> Result<(), String> {
    crate::model::derivation::parents(&stages.iter().map(|s| (s.name, s.kind, s.derivation)).collect::<Vec<_>>())?;
    if channels > MAX_CHANNELS {
        return Err(format!("{channels} quantity channels: at most {MAX_CHANNELS} are supported"));
    }
    for st in stages {
        let n: usize = st.comparisons.iter().map(|c| c.components.len()).sum();
        if n > MAX_VALUES {
            return Err(format!("quantity stage `{}` compares {n} values: at most {MAX_VALUES} are supported", st.name));
        }
        for c in st.comparisons {
            if !cfg.quantities.contains_key(c.tolerance) {
                return Err(format!(
                    "quantity stage `{}`: comparison `{}` needs a tolerance [quantities.{}] (rel, abs, each with a `why`)",
                    st.name, c.name, c.tolerance
                ));
            }
        }
    }
    Ok(())
}

fn row_for(system: &str, st: &BoundQuantity, run: &str, params: &str) -> ResultRow {
    let mut row = ResultRow::blank(system, st.name, st.kind, "quantity", st.seed_lines);
    row.run = run.into();
    row.params = params.into();
    row
}

/// A judged quantity stage as the stages derived from it are compared with it: its row's index,
/// its printed values (`nv` a point) and each compared value's name and column.
type Judged = (usize, Vec<f64>, usize, Vec<(String, usize)>);

/// Judges every quantity stage on one run's readings: one row per stage that has a comparison
/// in this run.
/// `diagnose`: a disagreeing recorded formula is searched ([`Options::diagnosis`](crate::checks::check::Options)).
pub fn judge(
    system: &str,
    stages: &[BoundQuantity],
    cfg: &SystemConfig,
    run: &str,
    params: &str,
    rd: &Readings<'_>,
    diagnose: bool,
) -> Vec<ResultRow> {
    let applies = |t: &QuantityTol| t.runs.as_ref().is_none_or(|r| r.iter().any(|x| x == run));
    let mut rows = vec![];
    // Each stage's parent (checked by `check_config`), and each judged stage's row and printed
    // values (by compared value's name) for the attribution of the stages derived from it.
    let decl: Vec<_> = stages.iter().map(|s| (s.name, s.kind, s.derivation)).collect();
    let parents = crate::model::derivation::parents(&decl).unwrap_or_else(|_| vec![None; stages.len()]);
    let mut seen: Vec<Option<Judged>> = vec![None; stages.len()];
    for (si, st) in stages.iter().enumerate() {
        let active: Vec<(usize, &Comparison, &QuantityTol)> =
            st.comparisons.iter().enumerate().map(|(i, c)| (i, c, &cfg.quantities[c.tolerance])).filter(|(_, _, t)| applies(t)).collect();
        if active.is_empty() {
            continue;
        }
        let mut row = row_for(system, st, run, params);
        if let Some((t, m)) = &rd.failure {
            row.reason = Some(Reason::EngineFailed { time: *t, message: m.clone() });
            rows.push(row);
            continue;
        }
        // Offsets of each comparison's components in the flattened values.
        let mut off = vec![0usize];
        for c in st.comparisons {
            off.push(off.last().copied().unwrap_or(0) + c.components.len());
        }
        let nv = *off.last().unwrap_or(&0);
        let m = rd.t.len();
        let (mut printed, mut engine) = (vec![0.0; m * nv], vec![0.0; m * nv]);
        for k in 0..m {
            let w = Window { t: rd.t, rows: rd.rows, n: rd.n, k };
            (st.eval)(&w, &mut printed[k * nv..(k + 1) * nv], &mut engine[k * nv..(k + 1) * nv]);
        }
        let mut names = vec![];
        let mut idx = vec![];
        let mut tolerance = vec![];
        let mut cols = vec![];
        let mut units = vec![];
        let mut comparisons = vec![];
        for (i, c, t) in &active {
            let mut comps = vec![];
            for (j, comp) in c.components.iter().enumerate() {
                let col = off[*i] + j;
                let mut acc = ErrorAcc::with_capacity(m);
                let mut scale = 0.0f64;
                for k in 0..m {
                    acc.add(rd.t[k], printed[k * nv + col] - engine[k * nv + col]);
                    let e = engine[k * nv + col].abs();
                    scale = if e.is_nan() { f64::INFINITY } else { scale.max(e) };
                }
                let name = format!("{}.{comp}", c.name);
                let ce = acc.finish(&name, scale, t.abs.value, t.rel.value);
                tolerance.push(ce.tolerance);
                cols.push((col, ce.tolerance, ce.scale, name.clone()));
                names.push(name);
                units.push(c.unit.to_string());
                idx.push(col);
                comps.push(ce);
            }
            let pass = comps.iter().all(|c| c.pass);
            comparisons.push(ComparisonResult {
                name: c.name.into(),
                tolerance_key: c.tolerance.into(),
                rel: t.rel.value,
                abs: t.abs.value,
                why_rel: t.rel.why.clone(),
                why_abs: t.abs.why.clone(),
                components: comps,
                pass,
            });
        }
        let all: Vec<ComponentError> = comparisons.iter().flat_map(|c| c.components.clone()).collect();
        let pass = comparisons.iter().all(|c| c.pass);
        if pass {
            row.verdict = Verdict::Agrees;
        } else if let Some(w) = worst_failing(&all) {
            row.fail(
                Level::Q,
                Some(w.component.clone()),
                Some(Reason::Quantity {
                    component: w.component.clone(),
                    max_abs: w.max_abs,
                    max_rel: w.max_rel,
                    scale: w.scale,
                    tolerance: w.tolerance,
                    points: m,
                }),
            );
        }
        if row.verdict == Verdict::Disagrees {
            let parent = parents[si].map(|p| match &seen[p] {
                Some((r, pv, pnv, pcols)) => {
                    let named: Vec<(usize, f64, f64, String, usize)> = cols
                        .iter()
                        .filter_map(|(c, tol, sc, name)| {
                            pcols.iter().find(|(n, _)| n == name).map(|(_, pc)| (*c, *tol, *sc, name.clone(), *pc))
                        })
                        .collect();
                    (Some(&rows[*r]), hand_vs_hand(&named, &printed, nv, pv, *pnv, m))
                }
                None => (None, Err(String::new())),
            });
            row.attribution = Some(match parent {
                None => crate::checks::attribution::classify(None),
                Some((Some(pr), cmp)) => crate::checks::attribution::classify(Some((pr, cmp))),
                // The parent compares nothing in this run: it has no verdict here.
                Some((None, _)) => {
                    let mut pr = row_for(system, &stages[parents[si].unwrap_or(0)], run, params);
                    pr.verdict = Verdict::NotComparable;
                    crate::checks::attribution::classify(Some((&pr, Err("its parent compares nothing in this run".into()))))
                }
            });
        }
        let carries = row.attribution.as_ref().is_some_and(|a| a.kind == crate::data::results::AttributionKind::Carries);
        seen[si] = Some((rows.len(), printed.clone(), nv, cols.iter().map(|(c, _, _, n)| (n.clone(), *c)).collect()));
        // The diagnosis of a disagreeing formula that is recorded (it says so where not), unless
        // it only carries its parent's departure.
        if let (Verdict::Disagrees, Some(record), true, false) = (row.verdict, &st.record, diagnose, carries) {
            let w = Window { t: rd.t, rows: rd.rows, n: rd.n, k: 0 };
            let (d, secs) = crate::checks::diagnosis::timed(|| {
                crate::checks::diagnosis::quantity_diag(record, &w, &printed, &engine, nv, &cols, rd.channels, st.seed_lines)
            });
            row.diag_run = Some(d);
            row.diagnosis_seconds += secs;
        }
        let pick = |v: &[f64]| -> Vec<f64> { (0..m).flat_map(|k| idx.iter().map(move |c| (k, *c))).map(|(k, c)| v[k * nv + c]).collect() };
        row.series =
            Some(Series { names, units, t: rd.t.to_vec(), hand: pick(&printed), engine: pick(&engine), tolerance, violation: vec![] });
        row.quantity = Some(QuantityResult {
            points: m,
            not_in_this_run: st.comparisons.iter().filter(|c| !applies(&cfg.quantities[c.tolerance])).map(|c| c.name.to_string()).collect(),
            comparisons,
            pass,
        });
        rows.push(row);
    }
    rows
}

/// A quantity stage's printed values against its parent's at the run's points, value by value
/// where both compare one of that name (`named`: the stage's column, tolerance, scale, name and
/// the parent's column), within the stage's tolerances.
fn hand_vs_hand(
    named: &[(usize, f64, f64, String, usize)],
    printed: &[f64],
    nv: usize,
    parent: &[f64],
    pnv: usize,
    m: usize,
) -> Result<crate::data::results::HandVsHand, String> {
    let usage = |(c, tol, _, _, pc): &(usize, f64, f64, String, usize)| -> f64 {
        let d =
            (0..m)
                .map(|k| (printed[k * nv + c] - parent[k * pnv + pc]).abs())
                .fold(0.0, |a: f64, d| if d.is_nan() { f64::INFINITY } else { a.max(d) });
        d / tol.max(f64::MIN_POSITIVE)
    };
    let worst = named.iter().max_by(|a, b| usage(a).total_cmp(&usage(b))).ok_or("it compares no value its parent compares")?;
    let max_abs = usage(worst) * worst.1.max(f64::MIN_POSITIVE);
    Ok(crate::data::results::HandVsHand {
        component: worst.3.clone(),
        max_abs,
        max_rel: max_abs / worst.2.max(f64::MIN_POSITIVE),
        tolerance: worst.1,
        within: named.iter().all(|n| usage(n) <= 1.0),
        samples: m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::results::StageKind;
    use crate::model::quantity::{QuantityFn, QuantityStage};

    /// The (empty) named parameters the test stages bind with: they record nothing.
    static LIFTED: std::sync::LazyLock<crate::model::sym::Lifted> =
        std::sync::LazyLock::new(|| crate::model::sym::Lifted::of(&0.0).unwrap());

    fn toml(runs: &str) -> SystemConfig {
        SystemConfig::parse(&format!(
            r#"
units = {{}}
[params.p]
[runs.a]
params = "p"
source = "t"
q0 = {{ x = 0.0 }}
qd0 = {{ x = 0.0 }}
horizon = 1.0
timestep = 0.1
[runs.b]
params = "p"
source = "t"
q0 = {{ x = 0.0 }}
qd0 = {{ x = 0.0 }}
horizon = 1.0
timestep = 0.1
[sampling]
samples = 1
seed = 1
q = {{ x = [0.0, 0.0] }}
qd = {{ x = [0.0, 0.0] }}
why = "t"
[tolerances]
l1_rel = {{ value = 0.0, why = "t" }}
l1_abs = {{ value = 0.0, why = "t" }}
l2_rel = {{ value = 0.0, why = "t" }}
l2_abs = {{ value = 0.0, why = "t" }}
l3_min_order = {{ value = 0.0, why = "t" }}
l3_floor = {{ value = 0.0, why = "t" }}
l4_rel = {{ value = 0.0, why = "t" }}
[quantities.k]
rel = {{ value = 1e-3, why = "t" }}
abs = {{ value = 1e-9, why = "t" }}
{runs}
"#
        ))
        .unwrap()
    }

    static CMP: [Comparison; 1] = [Comparison { name: "e", unit: "J", tolerance: "k", components: &["v"] }];

    fn printed_twice(_: &f64, w: &Window, a: &mut [f64], b: &mut [f64]) {
        a[0] = 2.0 * w.cur()[0];
        b[0] = w.cur()[0];
    }
    fn printed_close(scale: &f64, w: &Window, a: &mut [f64], b: &mut [f64]) {
        a[0] = w.cur()[0] * (1.0 + scale);
        b[0] = w.cur()[0];
    }

    fn readings() -> Readings<'static> {
        Readings { t: &[0.0, 0.1, 0.2], rows: &[1.0, 2.0, 3.0], n: 1, channels: &["x"], failure: None }
    }

    #[test]
    fn a_printed_quantity_agrees_within_its_tolerance_and_disagrees_beyond_it() {
        let cfg = toml("");
        let p_ok = 1e-4;
        let p_bad = 1e-2;
        let st = |p: &'static f64, f: QuantityFn<f64>| {
            QuantityStage {
                name: "q",
                kind: StageKind::Quantity,
                seed_lines: "1",
                note: "",
                comparisons: &CMP,
                eval: f,
                record: None,
                derivation: Default::default(),
            }
            .bind(p, &LIFTED)
        };
        let p_ok: &'static f64 = Box::leak(Box::new(p_ok));
        let p_bad: &'static f64 = Box::leak(Box::new(p_bad));
        let rows =
            judge("s", &[st(p_ok, printed_close), st(p_bad, printed_close), st(p_ok, printed_twice)], &cfg, "a", "p", &readings(), true);
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[0].verdict, Verdict::Agrees);
        assert_eq!((rows[1].verdict, rows[1].level, rows[1].component.as_deref()), (Verdict::Disagrees, Some(Level::Q), Some("e.v")));
        let q = rows[2].quantity.as_ref().unwrap();
        assert!((q.comparisons[0].components[0].max_abs - 3.0).abs() < 1e-15 && !q.pass);
        let s = rows[2].series.as_ref().unwrap();
        assert_eq!((s.hand.clone(), s.engine.clone()), (vec![2.0, 4.0, 6.0], vec![1.0, 2.0, 3.0]));
    }

    #[test]
    fn a_comparison_limited_to_some_runs_makes_no_row_elsewhere_and_missing_tolerances_are_errors() {
        let cfg = toml("runs = [\"b\"]");
        let p: &'static f64 = Box::leak(Box::new(0.0));
        let st = vec![QuantityStage {
            name: "q",
            kind: StageKind::Quantity,
            seed_lines: "1",
            note: "",
            comparisons: &CMP,
            eval: printed_close,
            record: None,
            derivation: Default::default(),
        }
        .bind(p, &LIFTED)];
        assert!(judge("s", &st, &cfg, "a", "p", &readings(), true).is_empty());
        assert_eq!(judge("s", &st, &cfg, "b", "p", &readings(), true).len(), 1);
        static OTHER: [Comparison; 1] = [Comparison { name: "e", unit: "J", tolerance: "missing", components: &["v"] }];
        let st = vec![QuantityStage {
            name: "q",
            kind: StageKind::Quantity,
            seed_lines: "1",
            note: "",
            comparisons: &OTHER,
            eval: printed_close,
            record: None,
            derivation: Default::default(),
        }
        .bind(p, &LIFTED)];
        assert!(check_config(&st, 1, &cfg).unwrap_err().contains("[quantities.missing]"));
        assert!(SystemConfig::parse(&"x".repeat(0)).is_err());
    }

    #[test]
    fn an_engine_failure_makes_the_stage_not_comparable() {
        let cfg = toml("");
        let p: &'static f64 = Box::leak(Box::new(0.0));
        let st = vec![QuantityStage {
            name: "q",
            kind: StageKind::Quantity,
            seed_lines: "1",
            note: "",
            comparisons: &CMP,
            eval: printed_close,
            record: None,
            derivation: Default::default(),
        }
        .bind(p, &LIFTED)];
        let rd = Readings { failure: Some((0.5, "boom".into())), ..readings() };
        let rows = judge("s", &st, &cfg, "a", "p", &rd, true);
        assert_eq!(rows[0].verdict, Verdict::NotComparable);
        assert!(matches!(&rows[0].reason, Some(Reason::EngineFailed { message, .. }) if message.contains("boom")));
    }

    /// A printed value twice the reading it should equal, written over `Num`.
    fn doubled<N: crate::model::sym::Num>(_: &N, w: &Window, a: &mut [N], b: &mut [f64])
    where
        f64: crate::model::sym::Lit<N>,
    {
        a[0] = w.get::<N>(0) * 2.0;
        b[0] = w.cur()[0];
    }

    /// A quantity stage printed as its parent (the same values, disagreeing) only carries the
    /// parent's departure, and its recorded formula is not searched; the parent is.
    /// A recorded quantity stage named `name` whose formula doubles the printed value, bound to
    /// a parameter of 0.7.
    fn doubled_stage(name: &'static str) -> crate::model::quantity::BoundQuantity<'static> {
        let p: &'static f64 = Box::leak(Box::new(0.7));
        let l = Box::leak(Box::new(crate::model::sym::Lifted::of(p).unwrap()));
        QuantityStage {
            name,
            kind: StageKind::Quantity,
            seed_lines: "1",
            note: "",
            comparisons: &CMP,
            eval: doubled,
            record: None,
            derivation: Default::default(),
        }
        .terms(doubled)
        .bind(p, l)
    }

    #[test]
    fn a_quantity_that_repeats_its_parent_carries_its_departure() {
        use crate::data::results::AttributionKind;
        let st = vec![doubled_stage("q.first"), doubled_stage("q.again")];
        let rows = judge("s", &st, &toml(""), "a", "p", &readings(), true);
        assert!(rows.iter().all(|r| r.verdict == Verdict::Disagrees));
        let (a0, a1) = (rows[0].attribution.as_ref().unwrap(), rows[1].attribution.as_ref().unwrap());
        assert_eq!((a0.kind, a0.parent.as_deref()), (AttributionKind::Introduces, None));
        assert_eq!((a1.kind, a1.parent.as_deref()), (AttributionKind::Carries, Some("q.first")), "{a1:?}");
        assert!(rows[0].diag_run.is_some() && rows[1].diag_run.is_none(), "only the stage that introduces is searched");
    }

    /// A recorded quantity formula that disagrees is searched at the run's points: halving its
    /// term repairs it, and the search says so (the other edits do not).
    #[test]
    fn a_recorded_quantity_formula_is_searched_for_its_repair() {
        let st = vec![doubled_stage("q")];
        let rows = judge("s", &st, &toml(""), "a", "p", &readings(), true);
        assert_eq!(rows[0].verdict, Verdict::Disagrees);
        let d = rows[0].diag_run.as_ref().expect("a recorded formula that disagrees is searched");
        assert_eq!(d.search, None, "{d:?}");
        let repairs: Vec<&str> = d.candidates.iter().filter(|c| c.repairs).map(|c| c.repair.edit.as_str()).collect();
        assert_eq!(repairs, ["scale"], "{:#?}", d.candidates);
        let fix = d.candidates.iter().find(|c| c.repairs).unwrap();
        assert!(fix.repair.replacement.starts_with("1/2"), "{:?}", fix.repair);
        assert!(fix.repair.l1_after <= 1.0 && fix.repair.l1_before > 1.0, "{:?}", fix.repair);
    }
}
