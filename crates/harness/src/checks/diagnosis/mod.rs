//! The diagnosis: what is wrong with a stage that disagrees at L1, computed from its terms.
//!
//! A stage written over [`crate::model::sym::Num`] is recorded ([`crate::model::terms`]) at
//! the run's first L1 sample; the recording is used only if it reproduces the stage at every
//! sample (a code branch taken differently elsewhere would not). Every equation is split into
//! summands, and a fixed vocabulary of single edits is tried at the run's shared L1 samples,
//! against the engine's rates there (no engine call: the samples are L1's own):
//! negate, delete or scale a summand (the factor fitted by least squares, then the nearest
//! simple fraction p/q), multiply or divide it by a parameter, replace a leaf by another of its
//! kind, swap sin/cos/tan, change an integer power, multiply by sin or cos of a coordinate.
//! An edit repairs the run when the edited stage passes L1 at the stage's own tolerance;
//! [`Check::system`] keeps those that repair every failing run, simplest first among those that
//! leave the least residual (a near fit inside a loose tolerance comes after an exact one), and
//! verifies the first by L2 on one failing run. Nothing here knows any system: no hint, no list.
//!
//! Where no single edit repairs, the edit that removes the most squared residual is given with
//! the fraction it removes. Either way the residual's region is given: the simplest sign
//! condition, on a state component or on a sub-expression of the failing equation, that holds
//! exactly at the samples where the residual exceeds its tolerance.

use crate::checks::check::{Check, StageCx};
use crate::checks::l1_residual::{level1_any, shared_samples, L1Run, SampleRef};
use crate::checks::l2_trajectory::level2;
use crate::data::config::SystemConfig;
use crate::data::results::{
    AfterL1, Ambiguity, Candidate, Cond, Diagnosis, Level, Region, Repair, RunDiag, Searched, SystemOutcome, Verdict,
};
use crate::math::{lagrange_accel, Point};
use crate::model::forms::StageFn;
use crate::model::forms::TermsKind;
use crate::model::sym::{render, without_factor, Fun, Leaf, Node};
use crate::model::system::{BoundStage, DynSystem, Slot, MAX_DOF, MAX_INPUTS, MAX_X};
pub mod edit;
pub mod plant;

use crate::checks::diagnosis::edit::{energy_part, leaf_hd, leaf_value, sweep_own, Edit, EditOp, Edited};
use crate::model::terms::Recorded;
use crate::sim::integrate::inputs_at;
use crate::sim::samples::{first_order_kind, CurveProbe, FirstOrderKind};
use num_dual::HyperDual64;
use std::collections::BTreeMap;

/// The diagnosis (module doc).
pub struct Diagnose;

/// Runs `f` and says how long it took: the diagnosis's thread time, which the rows and the
/// system's outcome carry and the pipeline sums into `diagnosis_seconds` (its cost, measured
/// inside the run, where the with/without comparison of two whole runs drowns in drift).
pub(crate) fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = std::time::Instant::now();
    let out = f();
    (out, t.elapsed().as_secs_f64())
}

/// A recording reproduces the stage where every rate agrees to this relative size: both are the
/// same operations on the same numbers (the tape sweeps them in the recorded order), so they
/// agree to rounding; 1e-9 leaves room for the sums of a coupled form's solve.
const REPRODUCES: f64 = 1e-9;

/// Denominators tried for a fitted scale factor p/q.
const MAX_DEN: i64 = 12;

impl Check for Diagnose {
    fn name(&self) -> &'static str {
        "diagnosis"
    }
    fn explain(&self, cx: &StageCx, row: &mut crate::data::results::ResultRow) {
        if row.verdict != Verdict::Disagrees || !cx.run.opts.diagnosis || carries(row) {
            return;
        }
        if row.level != Some(Level::L1) {
            let what = AfterL1 { level: row.level, component: row.component.clone(), reason: row.reason.clone() };
            row.diagnosis = Some(Diagnosis { after_l1: Some(what), search: Searched::L1Holds, ..Default::default() });
            return;
        }
        let (mut d, secs) = timed(|| run_diag(cx, row));
        row.diagnosis_seconds += secs;
        // A stage that departs from a parent that departs too: also the step of the derivation
        // that went wrong, the edit that maps the parent's equations to the stage's.
        let departs = row.attribution.as_ref().filter(|a| a.because == crate::data::results::Because::DepartsFromParent);
        let parent = departs.and_then(|a| a.parent.as_deref()).and_then(|p| cx.run.sim.stages.iter().find(|s| s.name == p));
        if let Some(parent) = parent {
            let (step, secs) = timed(|| step_diag(cx, row, &*parent.f));
            d.step = step.map(Box::new);
            row.diagnosis_seconds += secs;
        }
        row.diag_run = Some(d);
    }
    fn system(
        &self,
        _sys: &dyn DynSystem,
        _cfg: &SystemConfig,
        _sim: &crate::sim::sweeps::SystemSim,
        opts: &crate::checks::check::Options,
        out: &mut SystemOutcome,
    ) {
        if !opts.diagnosis {
            return;
        }
        let ((), secs) = timed(|| merge(out));
        out.diagnosis_seconds += secs;
        // A printed quantity whose formula is not written over Num: its terms are not
        // recorded, and the diagnosis says so instead of staying silent.
        for r in out.rows.iter_mut().filter(|r| r.verdict == Verdict::Disagrees && r.diagnosis.is_none() && !carries(r)) {
            r.diagnosis = Some(Diagnosis {
                search: Searched::StageNotRecorded(format!("{:?}", r.kind).to_lowercase()),
                runs: vec![r.run.clone()],
                ..Default::default()
            });
        }
    }
}

/// Whether a row only carries its parent's departure ([`crate::checks::attribution`]): it has
/// no diagnosis of its own.
pub fn carries(row: &crate::data::results::ResultRow) -> bool {
    row.attribution.as_ref().is_some_and(|a| a.kind == crate::data::results::AttributionKind::Carries)
}

/// The leaf names the reports use: coordinates by name (`th`, `th'`, `th''`), the notes' state
/// components as x1.., inputs by name, parameters by their data-file names.
fn leaf_name<'a>(names: &'a [String], inputs: &'a [String], n: usize, kind: TermsKind) -> impl Fn(&Leaf) -> String + 'a {
    move |l: &Leaf| match l {
        Leaf::T => "t".into(),
        Leaf::Q(i) => names.get(*i).cloned().unwrap_or_else(|| format!("q{i}")),
        Leaf::Qd(i) => names.get(n + i).cloned().unwrap_or_else(|| format!("q{i}'")),
        Leaf::Qdd(i) => format!("{}'", names.get(n + i).cloned().unwrap_or_else(|| format!("q{i}'"))),
        Leaf::X(k) if kind == TermsKind::State => format!("x{}", k + 1),
        Leaf::X(k) => names.get(*k).cloned().unwrap_or_else(|| format!("x{k}")),
        Leaf::Dx(k) => format!("{}'", names.get(*k).cloned().unwrap_or_else(|| format!("x{k}"))),
        Leaf::U(i) => inputs.get(*i).cloned().unwrap_or_else(|| format!("u{i}")),
        Leaf::Param(p) => p.clone(),
        Leaf::X0(k) => format!("{}(0)", names.get(*k).cloned().unwrap_or_else(|| format!("x{k}"))),
        Leaf::Ch(i) => format!("ch{i}"),
    }
}

/// The canonical rate component equation `eq` of a recording gives (non-residual forms), or
/// names (residual forms: the coordinate's own equation).
/// (An energy's outputs T, V and Q move every rate together: they map to none, `usize::MAX`.)
pub fn eq_component(r: &Recorded, eq: usize) -> usize {
    match r.kind {
        TermsKind::Coupled | TermsKind::Explicit => r.n + eq,
        TermsKind::State => Slot::index(r.n, r.order[eq]),
        TermsKind::FirstOrder | TermsKind::FirstOrderCoupled | TermsKind::Closed | TermsKind::Quantity => eq,
        TermsKind::Energy => usize::MAX,
    }
}

/// The edited equation's name in the reports: the rate it gives (or the coordinate whose
/// equation it is, for residual forms), or T, V and `Q_<coordinate>` for an energy.
pub fn eq_name(r: &Recorded, eq: usize, deriv: &[String], names: &[String]) -> String {
    match (r.kind, eq) {
        (TermsKind::Energy, 0) => "T".into(),
        (TermsKind::Energy, 1) => "V".into(),
        (TermsKind::Energy, i) => format!("Q_{}", names.get(i - 2).map_or("?", |s| s.as_str())),
        // A second-order stage of a first-order state: x'' (L1's name for its component).
        (TermsKind::Explicit, i) if deriv.len() == r.n => format!("{}''", names.get(i).map_or("?", |s| s.as_str())),
        _ => deriv.get(eq_component(r, eq)).cloned().unwrap_or_default(),
    }
}

/// This run's search: candidates, their L1 on this run, the region, and L2 of the simplest repair.
fn run_diag(cx: &StageCx, row: &crate::data::results::ResultRow) -> RunDiag {
    let c = cx.run;
    let st = cx.stage;
    let l1run = L1Run::of(c);
    let Some(l1) = row.l1.as_ref() else { return RunDiag { search: Some(Searched::NoL1), ..Default::default() } };
    let nx = c.layout.len();
    let tol: Vec<f64> = l1.components.iter().take(nx).map(|k| k.tolerance).collect();
    let l1_before = worst_rel(l1);
    let samples = match shared_samples(&l1run, &*st.f) {
        Some(Ok(s)) => s,
        Some(Err(e)) => return RunDiag { search: Some(Searched::EngineFailed(e.message.clone())), l1_before, ..Default::default() },
        None => return run_diag_direct(cx, &l1run, l1),
    };
    let nu = c.waves.len();
    // The stage's own rates at the samples, and which samples fail.
    let mut base = vec![[0.0; MAX_X]; samples.len()];
    let mut u = [0.0; MAX_INPUTS];
    for (k, s) in samples.iter().enumerate() {
        inputs_at(c.waves, s.t, s.y, &mut u[..nu]);
        if st.f.eval(s.t, s.y, &u[..nu], &mut base[k][..nx]).is_err() {
            base[k][..nx].fill(f64::NAN);
        }
    }
    let bad: Vec<bool> = samples.iter().zip(&base).map(|(s, b)| (0..nx).any(|i| !((b[i] - s.eng[i]).abs() <= tol[i]))).collect();
    let sse_before = sse(&samples, &base, &tol, nx);
    let mut out = RunDiag { search: None, l1_before, sse_before, ..Default::default() };
    let inputs: Vec<String> = c.sys.inputs().iter().map(|i| i.name.to_string()).collect();
    let rec = match record(st, c, &samples, &base) {
        Ok((rec, None)) => rec,
        Ok((rec, Some(e))) => {
            // A branch elsewhere: its sub-expressions still locate the residual.
            out.search = Some(e);
            out.regions = regions(&samples, &bad, c, Some(&rec), &inputs);
            return out;
        }
        Err(e) => {
            out.search = Some(e);
            out.regions = regions(&samples, &bad, c, None, &inputs);
            return out;
        }
    };
    out.regions = regions(&samples, &bad, c, Some(&rec), &inputs);
    out.residual_form = rec.kind.residual();
    let failing: Vec<usize> = (0..nx).filter(|i| !l1.components[*i].pass).collect();
    let scale: Vec<f64> = l1.components.iter().take(nx).map(|k| k.scale).collect();
    let search = Search { rec: &rec, samples: &samples, c: cx, tol: &tol, scale: &scale, base: &base, nu };
    let sweeps = search.sweeps();
    let judge = |e: &Edit| search.judge(&sweeps, e);
    let fit = |eq: usize, s: u32, sign: f64| search.fit_scale(&sweeps, eq, s, sign);
    stage_candidates(cx, &rec, &l1run, &failing, &judge, &fit, StageSearch::Confirmed, out)
}

/// The step from a stage's parent to the stage: the same search at the run's shared L1
/// samples with the parent's rates in place of the engine's, within L1's tolerances. Neither
/// confirmed by L1 nor integrated: both sides are hand. `None` where the stage's samples are
/// its own (a closed or second-order stage) or the recording cannot be searched.
fn step_diag(cx: &StageCx, row: &crate::data::results::ResultRow, parent: &dyn StageFn) -> Option<RunDiag> {
    let c = cx.run;
    let st = cx.stage;
    let l1run = L1Run::of(c);
    let l1 = row.l1.as_ref()?;
    let nx = c.layout.len();
    let samples = shared_samples(&l1run, &*st.f)?.ok()?;
    let nu = c.waves.len();
    if c.layout.is_first_order() && !crate::sim::samples::samples_the_state(parent, c.y0, nu) {
        return None;
    }
    let tol: Vec<f64> = l1.components.iter().take(nx).map(|k| k.tolerance).collect();
    let scale: Vec<f64> = l1.components.iter().take(nx).map(|k| k.scale).collect();
    let (mut base, mut target) = (vec![[0.0; MAX_X]; samples.len()], vec![[0.0; MAX_X]; samples.len()]);
    let mut u = [0.0; MAX_INPUTS];
    for (k, s) in samples.iter().enumerate() {
        inputs_at(c.waves, s.t, s.y, &mut u[..nu]);
        if st.f.eval(s.t, s.y, &u[..nu], &mut base[k][..nx]).is_err() {
            base[k][..nx].fill(f64::NAN);
        }
        if parent.eval(s.t, s.y, &u[..nu], &mut target[k][..nx]).is_err() {
            target[k][..nx].fill(f64::NAN);
        }
    }
    let to_parent: Vec<SampleRef> = samples.iter().zip(&target).map(|(s, p)| SampleRef { t: s.t, y: s.y, eng: &p[..nx] }).collect();
    let worst = (0..nx)
        .map(|i| to_parent.iter().zip(&base).map(|(s, b)| (b[i] - s.eng[i]).abs() / scale[i].max(f64::MIN_POSITIVE)).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    let figure = Some("against its parent".to_string());
    let out = RunDiag { search: None, l1_before: worst, sse_before: sse(&to_parent, &base, &tol, nx), figure, ..Default::default() };
    let rec = match record(st, c, &to_parent, &base) {
        Ok((rec, None)) => rec,
        Ok((_, Some(e))) | Err(e) => return Some(RunDiag { search: Some(e), ..out }),
    };
    let failing: Vec<usize> =
        (0..nx).filter(|i| to_parent.iter().zip(&base).any(|(s, b)| !((b[*i] - s.eng[*i]).abs() <= tol[*i]))).collect();
    let search = Search { rec: &rec, samples: &to_parent, c: cx, tol: &tol, scale: &scale, base: &base, nu };
    let sweeps = search.sweeps();
    let judge = |e: &Edit| search.judge(&sweeps, e);
    let fit = |eq: usize, s: u32, sign: f64| search.fit_scale(&sweeps, eq, s, sign);
    Some(stage_candidates(
        cx,
        &rec,
        &l1run,
        &failing,
        &judge,
        &fit,
        StageSearch::Step,
        RunDiag { residual_form: rec.kind.residual(), ..out },
    ))
}

/// What a stage's search checks its candidates against besides its screen.
#[derive(Clone, Copy, PartialEq)]
enum StageSearch {
    /// The engine's rates at the shared samples: repairs confirmed by L1, the first integrated by L2.
    Confirmed,
    /// L1 itself judges each candidate (a direct search): no confirmation.
    Direct,
    /// The parent's rates ([`step_diag`]): no confirmation, no L2.
    Step,
}

/// The search for a closed or second-order stage, whose L1 samples are its own (a closed form
/// is judged along its own curve x(t), which an edit moves): each candidate is judged by L1
/// itself on the edited stage, and the squared residual is L1's (rms^2 times the samples, over
/// the tolerance). The scale factor is fitted by least squares on that figure, a parabola
/// through three factors refined once.
fn run_diag_direct(cx: &StageCx, l1run: &L1Run, l1: &crate::data::results::L1) -> RunDiag {
    let c = cx.run;
    let st = cx.stage;
    let nx = c.layout.len();
    let tol: Vec<f64> = l1.components.iter().take(nx).map(|k| k.tolerance).collect();
    let sse_of = |l: &crate::data::results::L1| -> f64 {
        let v: f64 =
            l.components.iter().take(nx).zip(&tol).map(|(k, t)| (k.rms / t.max(f64::MIN_POSITIVE)).powi(2) * l.samples as f64).sum();
        if v.is_finite() && l.error.is_none() {
            v
        } else {
            1e300
        }
    };
    let out = RunDiag { search: None, l1_before: worst_rel(l1), sse_before: sse_of(l1), ..Default::default() };
    let Some(rec_fn) = &st.terms else {
        return RunDiag { search: Some(Searched::FormNotRecorded(st.form_name.into())), ..out };
    };
    // Recorded at t = 0: a closed form from x(0), a second-order stage at [x(0), x'(0)].
    let nu = c.waves.len();
    let mut u = [0.0; MAX_INPUTS];
    inputs_at(c.waves, 0.0, c.y0, &mut u[..nu]);
    let y = st.f.augmented_initial(0.0, c.y0, &u[..nu]).unwrap_or_else(|| c.y0.to_vec());
    let rec = match rec_fn(0.0, &y, &u[..nu]) {
        Ok(r) => r,
        Err(e) => return RunDiag { search: Some(Searched::Message(e)), ..out },
    };
    // The recording must give the stage's own L1, component by component.
    let own = l1_of(cx, l1run, &Edited::new(&rec, None).like(&*st.f));
    let same = |a: f64, b: f64| a == b || (a - b).abs() <= REPRODUCES * (1.0 + a.abs().max(b.abs())) || (a.is_nan() && b.is_nan());
    if own.components.len() != l1.components.len() || !own.components.iter().zip(&l1.components).all(|(a, b)| same(a.max_abs, b.max_abs)) {
        return RunDiag { search: Some(Searched::DoesNotReproduce), ..out };
    }
    let judge_l1 = |e: &Edit| l1_of(cx, l1run, &Edited::new(&rec, Some(e.clone())).like(&*st.f));
    // A closed form must also start where the run starts: L1 follows the form's own curve, on
    // which x = 0 (a term deleted) satisfies the dynamics too, but is no solution of this run.
    let starts = |e: &Edit| {
        let mut x = [0.0; MAX_X];
        match Edited::new(&rec, Some(e.clone())).closed_form(0.0, c.y0, &mut x[..nx], &mut [0.0; MAX_X][..nx]) {
            None => true,
            Some(Ok(())) => (0..nx).all(|i| (x[i] - c.y0[i]).abs() <= REPRODUCES * (1.0 + c.y0[i].abs())),
            Some(Err(_)) => false,
        }
    };
    let raw = |e: &Edit| {
        let l = judge_l1(e);
        (l.pass, sse_of(&l), worst_rel(&l))
    };
    let judge = |e: &Edit| if starts(e) { raw(e) } else { (false, 1e300, f64::INFINITY) };
    // A closed form's factor is the one that gives x(0) = x(0) of the run where the summand
    // moves x(0) (the dynamics alone do not fix the size of a linear system's solution); else
    // the least-squares factor of L1's residual.
    let x_at0 = |e: &Edit| {
        let mut x = [0.0; MAX_X];
        Edited::new(&rec, Some(e.clone())).closed_form(0.0, c.y0, &mut x[..nx], &mut [0.0; MAX_X][..nx]).map(|r| r.map(|_| x))
    };
    let fit = |eq: usize, s: u32, sign: f64| {
        let at = |k: f64| Edit { eq, summand: s, sign, op: EditOp::Scale(k) };
        if let (Some(Ok(a)), Some(Ok(b))) = (x_at0(&at(0.0)), x_at0(&at(1.0))) {
            let (mut num, mut den) = (0.0, 0.0);
            for i in 0..nx {
                let g = b[i] - a[i];
                num += (c.y0[i] - a[i]) * g;
                den += g * g;
            }
            if den > 1e-24 * (1.0 + c.y0[..nx].iter().map(|v| v * v).sum::<f64>()) {
                return Some(num / den);
            }
        }
        parabola_fit(&|k: f64| raw(&at(k)).1)
    };
    let failing: Vec<usize> = (0..nx).filter(|i| !l1.components[*i].pass).collect();
    stage_candidates(cx, &rec, l1run, &failing, &judge, &fit, StageSearch::Direct, out)
}

/// The factor c minimising a squared residual `f(c)` that is quadratic in c (exactly, for a
/// form whose outputs are affine in c) or nearly so: the vertex of the parabola through c = 0,
/// 1, 2, refined once through three points close to it.
fn parabola_fit(f: &dyn Fn(f64) -> f64) -> Option<f64> {
    let vertex = |a: f64, h: f64| {
        let (l, m, r) = (f(a - h), f(a), f(a + h));
        let curv = l - 2.0 * m + r;
        (curv > 0.0 && l < 1e299 && r < 1e299).then(|| a + h * (l - r) / (2.0 * curv))
    };
    let c1 = vertex(1.0, 1.0)?;
    let c2 = vertex(c1, 0.05 * c1.abs().max(0.1)).unwrap_or(c1);
    c2.is_finite().then_some(c2)
}

/// The diagnosis of a printed quantity on one run (called by the quantities check for a row
/// that disagrees): its recorded formula is searched at the run's points against the engine's
/// readings there, each compared value within its own tolerance (`cols`: the compared values'
/// columns in the stage's flattened outputs, with their tolerance, scale and name). A value the
/// formula writes into several comparisons (one printed torque against three readings) is one
/// equation: an edit of it changes them all. No L2: a quantity is not integrated. The figures
/// `l1_before`/`l1_after` of a quantity's repairs are the largest |printed - engine| over its
/// tolerance (level Q's usage): a value's relative error means little where the engine's own
/// reading is round-off (the y and z of a torque about x).
#[allow(clippy::too_many_arguments)]
pub fn quantity_diag(
    record: &crate::model::quantity::BoundRecord,
    w0: &crate::model::quantity::Window,
    printed: &[f64],
    engine: &[f64],
    nv: usize,
    cols: &[(usize, f64, f64, String)],
    channels: &[&str],
    seed_lines: &str,
) -> RunDiag {
    use crate::model::quantity::Window;
    let (t, rows, n) = (w0.t, w0.rows, w0.n);
    let m = t.len();
    let mut sse_before = 0.0;
    let mut l1_before = 0.0f64;
    let mut failed = vec![false; cols.len()];
    let mut bad_points = 0;
    for k in 0..m {
        let mut bad = false;
        for (ci, (c, tol, _, _)) in cols.iter().enumerate() {
            let d = printed[k * nv + c] - engine[k * nv + c];
            let r = d / tol.max(f64::MIN_POSITIVE);
            sse_before += if r.is_finite() { r * r } else { 1e300 };
            l1_before = l1_before.max(if d.is_nan() { f64::INFINITY } else { d.abs() / tol.max(f64::MIN_POSITIVE) });
            let f = !(d.abs() <= *tol);
            failed[ci] |= f;
            bad |= f;
        }
        bad_points += usize::from(bad);
    }
    let mut out = RunDiag { search: None, l1_before, sse_before, figure: Some("Q usage".into()), ..Default::default() };
    if bad_points == m {
        out.regions = vec![Region::new(Cond::EveryPoint, 1.0)];
    }
    let rec = match record(&Window { t, rows, n, k: 0 }) {
        Ok(r) => r,
        Err(e) => return RunDiag { search: Some(Searched::Message(e)), ..out },
    };
    let leaf = |k: usize| {
        let rec = &rec;
        move |l: &Leaf, own: f64| match l {
            Leaf::Ch(i) => rows[k * n + i],
            Leaf::T => t[k],
            _ => leaf_value(rec, t[k], &[], &[], &[], l, own),
        }
    };
    let sweeps: Vec<Vec<f64>> = (0..m)
        .map(|k| {
            let mut v = vec![];
            sweep_own(&rec.tape, &leaf(k), &mut v);
            v
        })
        .collect();
    let outs = &rec.tape.outputs;
    let differ = (0..m)
        .filter(|k| {
            cols.iter().any(|(c, ..)| {
                let (a, b) = (sweeps[*k][outs[*c] as usize], printed[k * nv + c]);
                !(a == b || (a - b).abs() <= REPRODUCES * (1.0 + b.abs()))
            })
        })
        .count();
    if differ > 0 {
        return RunDiag { search: Some(Searched::DiffersAtPoints { differ, of: m }), ..out };
    }
    let judge = |e: &Edit| -> (bool, f64, f64) {
        let (mut pass, mut sse) = (true, 0.0);
        let mut max_rel = 0.0f64;
        let mut w = vec![];
        for (k, v) in sweeps.iter().enumerate() {
            let lf = leaf(k);
            let global = e.values(&rec, v, &lf, &mut w).is_some();
            let edited = (!global).then(|| e.output(&rec, v, &lf));
            for (c, tol, _, _) in cols {
                let node = outs[*c];
                let value = match edited {
                    None => w[node as usize],
                    Some(x) if node == outs[e.eq] => x,
                    Some(_) => v[node as usize],
                };
                let d = value - engine[k * nv + c];
                pass &= d.abs() <= *tol;
                let r = d / tol.max(f64::MIN_POSITIVE);
                sse += if r.is_finite() { r * r } else { 1e300 };
                max_rel = max_rel.max(if d.is_nan() { f64::INFINITY } else { d.abs() / tol.max(f64::MIN_POSITIVE) });
            }
        }
        (pass, sse, max_rel)
    };
    let fit = |eq: usize, s: u32, sign: f64| parabola_fit(&|k: f64| judge(&Edit { eq, summand: s, sign, op: EditOp::Scale(k) }).1);
    // One equation per printed value: the first compared column that holds it, named by every
    // comparison it meets; searched where one of them fails.
    let component = |eq: usize| -> Option<String> {
        let same: Vec<usize> = cols.iter().enumerate().filter(|(_, (c, ..))| outs[*c] == outs[eq]).map(|(i, _)| i).collect();
        let first = *same.first()?;
        (cols[first].0 == eq && same.iter().any(|i| failed[*i]))
            .then(|| same.iter().map(|i| cols[*i].3.clone()).collect::<Vec<_>>().join(", "))
    };
    let name = |l: &Leaf| match l {
        Leaf::Ch(i) => channels.get(*i).map_or_else(|| format!("ch{i}"), |s| s.to_string()),
        Leaf::Param(p) => p.clone(),
        Leaf::T => "t".into(),
        _ => "?".into(),
    };
    let scope = Scope { name: &name, component: &component, seed_lines, nu: 0, confirm: None, l2: None, global: true };
    candidates(&rec, &scope, &judge, &fit, out)
}

/// What the candidate search needs of where it runs: leaf and equation names (`None`: the
/// equation is not searched), the stage's seed lines, how many inputs there are, and an edit's
/// confirmation (L1's pass and figure) and L2 where there are such.
struct Scope<'a> {
    name: &'a dyn Fn(&Leaf) -> String,
    component: &'a dyn Fn(usize) -> Option<String>,
    seed_lines: &'a str,
    nu: usize,
    confirm: Option<&'a ConfirmFn<'a>>,
    l2: Option<&'a L2Fn<'a>>,
    /// The judge evaluates every equation: edits of shared nodes are tried too.
    global: bool,
}

/// An edit's confirmation: L1's pass and figure on the edited stage.
type ConfirmFn<'a> = dyn Fn(&Edit) -> (bool, f64) + 'a;
/// An edit's L2 on one run (`None`: not run).
type L2Fn<'a> = dyn Fn(&Edit) -> Option<bool> + 'a;

/// The scope of a stage's search on one run.
fn stage_scope<'a>(
    cx: &'a StageCx<'a>,
    rec: &'a Recorded,
    failing: &'a [usize],
    name: &'a dyn Fn(&Leaf) -> String,
    deriv: &'a [String],
) -> impl Fn(usize) -> Option<String> + 'a {
    let c = cx.run;
    move |eq: usize| {
        // A non-residual equation gives one rate: only a failing one can be repaired by it.
        // (A second-order stage of a first-order state gives x'', L1's component eq.)
        let _ = name;
        let rate = if deriv.len() == rec.n { eq } else { eq_component(rec, eq) };
        (rec.kind.residual() || rec.kind == TermsKind::Energy || failing.contains(&rate)).then(|| eq_name(rec, eq, deriv, &c.names))
    }
}

/// L1 of an edited stage. A closed form is judged along its own curve, which an edit moves: the
/// simulation reads the engine along the edited curve on request ([`crate::sim::samples::CurveProbe`]).
fn l1_of(cx: &StageCx, l1run: &L1Run, g: &dyn StageFn) -> crate::data::results::L1 {
    let c = cx.run;
    let closed = c.layout.is_first_order() && first_order_kind(g, c.y0, c.waves.len()) == FirstOrderKind::Closed;
    let curve = closed.then(|| c.probe.curve(g));
    level1_any(l1run, g, curve.as_ref())
}

/// The candidates of one run from a stage, with `judge` and `fit` (see [`candidates`]);
/// `confirm`: the judge was a screen, and repairs are confirmed by L1 itself.
#[allow(clippy::too_many_arguments)]
fn stage_candidates(
    cx: &StageCx,
    rec: &Recorded,
    l1run: &L1Run,
    failing: &[usize],
    judge: &dyn Fn(&Edit) -> (bool, f64, f64),
    fit: &dyn Fn(usize, u32, f64) -> Option<f64>,
    against: StageSearch,
    out: RunDiag,
) -> RunDiag {
    let confirm = against == StageSearch::Confirmed;
    let c = cx.run;
    let st = cx.stage;
    let inputs: Vec<String> = c.sys.inputs().iter().map(|i| i.name.to_string()).collect();
    let name = leaf_name(&c.names, &inputs, rec.n, rec.kind);
    let deriv = c.layout.derivative_names();
    let component = stage_scope(cx, rec, failing, &name, &deriv);
    let conf = |e: &Edit| {
        let l1e = l1_of(cx, l1run, &Edited::new(rec, Some(e.clone())).like(&*st.f));
        (l1e.pass, worst_rel(&l1e))
    };
    let l2 = |e: &Edit| l2_of(cx, rec, e);
    let scope = Scope {
        name: &name,
        component: &component,
        seed_lines: st.seed_lines,
        nu: c.waves.len(),
        confirm: confirm.then_some(&conf as &ConfirmFn),
        l2: (against != StageSearch::Step).then_some(&l2 as _),
        global: against == StageSearch::Direct,
    };
    candidates(rec, &scope, judge, fit, out)
}

/// The candidates of one run: every edit of every summand of the equations the scope searches,
/// judged by `judge` (pass, squared residual over the tolerance, L1's figure), the scale factor
/// fitted by `fit`; repairs confirmed where the scope confirms; the replacement texts; L2 of
/// the simplest repair where the scope has one.
fn candidates(
    rec: &Recorded,
    scope: &Scope,
    judge: &dyn Fn(&Edit) -> (bool, f64, f64),
    fit: &dyn Fn(usize, u32, f64) -> Option<f64>,
    mut out: RunDiag,
) -> RunDiag {
    let name = scope.name;
    let (l1_before, sse_before) = (out.l1_before, out.sse_before);
    let nu = scope.nu;
    // Where the judge evaluates every equation (not the screen), edits of shared nodes too.
    let uses: Option<Vec<u32>> = scope.global.then(|| {
        let mut u = vec![0u32; rec.tape.nodes.len()];
        for n in &rec.tape.nodes {
            for a in n.args() {
                u[a as usize] += 1;
            }
        }
        for o in &rec.tape.outputs {
            u[*o as usize] += 1;
        }
        u
    });
    let mut cands = vec![];
    for (eq, summands) in rec.summands.iter().enumerate() {
        let Some(component) = (scope.component)(eq) else { continue };
        for &(s, sign) in summands {
            let term = signed(sign, &render(&rec.tape.nodes, s, name));
            let size = rec.tape.size(s);
            for (op, repl) in edits(rec, s, name, nu, fit, eq, sign, uses.as_deref()) {
                let kind = op.kind();
                let e = Edit { eq, summand: s, sign, op };
                let (passes, sse_after, l1_after) = judge(&e);
                // The key names the edit by its operand path too (two occurrences of a leaf are
                // two edits); the same code records the same tape on every run, so keys match.
                let path = match &e.op {
                    EditOp::Global(_, d) => format!("{:?}@{d}", e.op.path().unwrap_or(&[])),
                    op => op.path().map(|p| format!("{p:?}")).unwrap_or_default(),
                };
                let key = format!("{component}|{}|{term}|{repl}|{path}", kind.name());
                cands.push((
                    e,
                    Candidate {
                        key,
                        rank: (kind as u8, size),
                        repair: Repair {
                            component: component.clone(),
                            edit: kind.name().into(),
                            term: term.clone(),
                            replacement: repl,
                            seed_lines: scope.seed_lines.into(),
                            l1_before,
                            l1_after,
                            ..Default::default()
                        },
                        repairs: passes,
                        sse_after,
                        full_text: false,
                    },
                ));
            }
        }
    }
    // A summand written twice alike in one equation gives one candidate per edit.
    let mut keys = std::collections::BTreeSet::new();
    cands.retain(|(_, c)| keys.insert(c.key.clone()));
    // The replacement as the summand reads after the edit, for what the reports show: the
    // repairs and the few that remove the most residual (a partial). Built only for those: a
    // large stage has thousands of candidates, and each text is a copy of its tape.
    let mut by_sse: Vec<f64> = cands.iter().map(|(_, c)| c.sse_after).collect();
    by_sse.sort_by(f64::total_cmp);
    let top = by_sse.get(19).copied().unwrap_or(f64::INFINITY);
    for (e, c) in cands.iter_mut().filter(|(_, c)| c.repairs || c.sse_after <= top) {
        let s = e.summand;
        let text = match &e.op {
            // Dividing by a factor the summand has, or multiplying by a divisor it has, reads
            // as that factor taken out (`- L th''` -> `- th''`).
            EditOp::Param(mul, p, _) => {
                let mut t = rec.tape.clone();
                without_factor(&mut t, s, &Node::Leaf(Leaf::Param(p.clone())), *mul)
                    .map(|new| signed(e.sign, &render(&t.nodes, new, &name)))
            }
            EditOp::ReplaceLeaf(..) | EditOp::SwapFun(..) | EditOp::Power(..) | EditOp::MulFun(..) => {
                let mut t = rec.tape.clone();
                rec.build_edit(&mut t, e).map(|new| signed(e.sign, &render(&t.nodes, new, &name)))
            }
            // The summand as it reads after the edit, and that its shared node changes everywhere.
            EditOp::Global(..) => {
                let mut t = rec.tape.clone();
                let tail = c.repair.replacement.split_once(", at every use of ").map(|(_, w)| w.to_string()).unwrap_or_default();
                rec.build_edit(&mut t, e).map(|new| format!("{}, at every use of {tail}", signed(e.sign, &render(&t.nodes, new, &name))))
            }
            _ => None,
        };
        if let Some(t) = text {
            c.repair.replacement = t;
        }
        c.full_text = true;
    }
    // The fast screen's repairs are confirmed by L1 itself on the edited stage (same samples,
    // same tolerance, the same figure up to rounding).
    for (e, cand) in cands.iter_mut() {
        if let (true, Some(conf)) = (cand.repairs, scope.confirm) {
            let (pass, l1_after) = conf(e);
            cand.repairs = pass;
            cand.repair.l1_after = l1_after;
        }
        cand.repair.removes = if sse_before > 0.0 { 1.0 - cand.sse_after / sse_before } else { 0.0 };
    }
    // L2 of this run's simplest repair (the merge uses it where it is the stage's simplest).
    // (ordered as the merge orders them: the least residual within a factor 2, then simplest)
    let best = cands.iter().filter(|(_, c)| c.repairs).map(|(_, c)| c.sse_after).fold(f64::INFINITY, f64::min);
    let tier = |c: &Candidate| u8::from(c.sse_after > 2.0 * best + 1e-12 * sse_before);
    if let Some((e, cand)) =
        cands.iter().filter(|(_, c)| c.repairs).min_by(|a, b| (tier(&a.1), a.1.rank, &a.1.key).cmp(&(tier(&b.1), b.1.rank, &b.1.key)))
    {
        out.l2 = scope.l2.and_then(|l2| l2(e)).map(|pass| (cand.key.clone(), pass));
    }
    out.candidates = cands.into_iter().map(|(_, c)| c).collect();
    out
}

fn signed(sign: f64, s: &str) -> String {
    match (sign < 0.0, s.strip_prefix('-')) {
        (true, Some(rest)) => format!("+ {rest}"),
        (true, None) => format!("- {s}"),
        (false, Some(rest)) => format!("- {rest}"),
        (false, None) => format!("+ {s}"),
    }
}

fn worst_rel(l1: &crate::data::results::L1) -> f64 {
    l1.components.iter().map(|c| c.max_rel).filter(|v| !v.is_nan()).fold(0.0, f64::max)
}

fn sse(samples: &[SampleRef], dy: &[[f64; MAX_X]], tol: &[f64], nx: usize) -> f64 {
    let mut s = 0.0;
    for (k, smp) in samples.iter().enumerate() {
        for i in 0..nx {
            let r = (dy[k][i] - smp.eng[i]) / tol[i].max(f64::MIN_POSITIVE);
            s += if r.is_finite() { r * r } else { 1e300 };
        }
    }
    s
}

/// Records the stage at the first sample and checks that the recording reproduces it at all
/// (else it comes with why it cannot be searched).
fn record(
    st: &BoundStage,
    c: &crate::checks::check::RunCx,
    samples: &[SampleRef],
    base: &[[f64; MAX_X]],
) -> Result<(Recorded, Option<Searched>), Searched> {
    let Some(rec_fn) = &st.terms else {
        return Err(Searched::FormNotRecorded(st.form_name.into()));
    };
    let s0 = samples.first().ok_or(Searched::NoSamples)?;
    let nu = c.waves.len();
    let mut u = [0.0; MAX_INPUTS];
    inputs_at(c.waves, s0.t, s0.y, &mut u[..nu]);
    let rec = rec_fn(s0.t, s0.y, &u[..nu]).map_err(Searched::Message)?;
    let ed = Edited::new(&rec, None);
    let nx = c.layout.len();
    let mut dy = [0.0; MAX_X];
    let mut differ = 0;
    for (k, s) in samples.iter().enumerate() {
        inputs_at(c.waves, s.t, s.y, &mut u[..nu]);
        let ok = ed.eval(s.t, s.y, &u[..nu], &mut dy[..nx]).is_ok();
        let same = ok
            && (0..nx)
                .all(|i| (dy[i] - base[k][i]).abs() <= REPRODUCES * (1.0 + base[k][i].abs()) || (base[k][i].is_nan() && dy[i].is_nan()));
        differ += usize::from(!same);
    }
    match differ {
        0 => Ok((rec, None)),
        d => Ok((rec, Some(Searched::DiffersAtSamples { differ: d, of: samples.len() }))),
    }
}

/// The search's shared state on one run.
struct Search<'a> {
    rec: &'a Recorded,
    samples: &'a [SampleRef<'a>],
    c: &'a StageCx<'a>,
    tol: &'a [f64],
    /// L1's scale per component (the engine rate's largest size).
    scale: &'a [f64],
    base: &'a [[f64; MAX_X]],
    nu: usize,
}

/// A sample's sweeps: the tape's values with the unknowns at 0 and at each unit vector
/// (residual forms), or once (the others), and the leaf values' inputs.
struct Sweeps {
    v: Vec<Vec<Vec<f64>>>,
    u: Vec<[f64; MAX_INPUTS]>,
    /// An energy's hyper-dual sweeps, one per Lagrange seed in [`lagrange_accel`]'s order.
    h: Vec<Vec<Vec<HyperDual64>>>,
}

impl Search<'_> {
    fn trials(&self) -> usize {
        if self.rec.kind.residual() {
            self.rec.n + 1
        } else {
            1
        }
    }
    fn trial(&self, j: usize) -> [f64; MAX_DOF] {
        let mut e = [0.0; MAX_DOF];
        if j > 0 {
            e[j - 1] = 1.0;
        }
        e
    }
    fn sweeps(&self) -> Sweeps {
        let mut v = vec![];
        let mut us = vec![];
        let mut h = vec![];
        for s in self.samples {
            let mut u = [0.0; MAX_INPUTS];
            inputs_at(self.c.run.waves, s.t, s.y, &mut u[..self.nu]);
            let per: Vec<Vec<f64>> = (0..self.trials())
                .map(|j| {
                    let e = self.trial(j);
                    let mut out = vec![];
                    sweep_own(&self.rec.tape, &|l, own| leaf_value(self.rec, s.t, s.y, &u[..self.nu], &e, l, own), &mut out);
                    out
                })
                .collect();
            v.push(per);
            us.push(u);
            if self.rec.kind == TermsKind::Energy {
                let r = self.rec;
                let n = r.n;
                let (q, qd) = s.y[..2 * n].split_at(n);
                let mut per = vec![];
                // The seeds' sweeps, stored; the solve's own result is not needed here.
                let _ = lagrange_accel(
                    &Point { t: s.t, q, qd },
                    &[0.0; MAX_DOF][..n],
                    |th, qh, qdh, _| {
                        let mut out = vec![];
                        sweep_own(&r.tape, &|l, own| leaf_hd(r, th, qh, qdh, &u[..self.nu], l, own), &mut out);
                        per.push(out);
                        HyperDual64::from(0.0)
                    },
                    &mut [0.0; MAX_DOF][..n],
                );
                h.push(per);
            }
        }
        Sweeps { v, u: us, h }
    }
    /// The edited stage's rates at sample k (only the edited equation changes).
    fn rates(&self, sw: &Sweeps, e: &Edit, k: usize, dy: &mut [f64; MAX_X]) -> bool {
        let r = self.rec;
        let n = r.n;
        let nx = self.c.run.layout.len();
        dy[..nx].copy_from_slice(&self.base[k][..nx]);
        let s = &self.samples[k];
        let u = sw.u[k];
        let leaf = |j: usize| {
            let e = self.trial(j);
            move |l: &Leaf, own: f64| leaf_value(r, s.t, s.y, &u[..self.nu], &e, l, own)
        };
        if r.kind == TermsKind::Energy {
            // Q at f64; T and V from the stored seeds' sweeps, in the order the solve asks.
            let v = &sw.v[k][0];
            let mut qf = [0.0; MAX_DOF];
            for (i, q) in qf[..n].iter_mut().enumerate() {
                *q = if e.eq == 2 + i { e.output(r, v, &leaf(0)) } else { v[r.tape.outputs[2 + i] as usize] };
            }
            let (q, qd) = s.y[..2 * n].split_at(n);
            dy[..n].copy_from_slice(qd);
            let (hs, uk) = (&sw.h[k], &u[..self.nu]);
            let mut j = 0;
            let seeds = |th, qh: &[HyperDual64], qdh: &[HyperDual64], part| {
                let leaf = |l: &Leaf, own: f64| leaf_hd(r, th, qh, qdh, uk, l, own);
                j += 1;
                energy_part(r, Some(e), &hs[j - 1], &leaf, part)
            };
            return lagrange_accel(&Point { t: s.t, q, qd }, &qf[..n], seeds, &mut dy[n..2 * n]).is_ok();
        }
        if !r.kind.residual() {
            let v = &sw.v[k][0];
            dy[eq_component(r, e.eq)] = e.output(r, v, &leaf(0));
            return true;
        }
        let mut a = nalgebra::SMatrix::<f64, MAX_DOF, MAX_DOF>::zeros();
        let mut b = nalgebra::SVector::<f64, MAX_DOF>::zeros();
        let v0 = &sw.v[k][0];
        let r0 = |i: usize| if i == e.eq { e.output(r, v0, &leaf(0)) } else { v0[r.tape.outputs[i] as usize] };
        for j in 0..n {
            let vj = &sw.v[k][j + 1];
            for i in 0..n {
                let rj = if i == e.eq { e.output(r, vj, &leaf(j + 1)) } else { vj[r.tape.outputs[i] as usize] };
                a[(i, j)] = rj - r0(i);
            }
        }
        for i in 0..n {
            b[i] = -r0(i);
        }
        let off = if r.kind == TermsKind::Coupled { n } else { 0 };
        crate::math::solve(a, b, n, "edited", &mut dy[off..off + n]).is_ok()
    }
    /// Whether the edit passes L1's tolerance at every sample, and its squared residual.
    /// Whether the edit passes L1's tolerance at every sample, its squared residual over the
    /// tolerance, and L1's figure for it (the worst component's largest residual over its scale).
    fn judge(&self, sw: &Sweeps, e: &Edit) -> (bool, f64, f64) {
        let nx = self.c.run.layout.len();
        let mut dy = [0.0; MAX_X];
        let (mut pass, mut sse) = (true, 0.0);
        let mut max_abs = [0.0f64; MAX_X];
        for (k, s) in self.samples.iter().enumerate() {
            if !self.rates(sw, e, k, &mut dy) {
                return (false, f64::INFINITY, f64::INFINITY);
            }
            for i in 0..nx {
                let d = dy[i] - s.eng[i];
                pass &= d.abs() <= self.tol[i];
                max_abs[i] = if d.is_nan() { f64::INFINITY } else { max_abs[i].max(d.abs()) };
                let r = d / self.tol[i].max(f64::MIN_POSITIVE);
                sse += if r.is_finite() { r * r } else { 1e300 };
            }
        }
        let rel = (0..nx).map(|i| if self.scale[i] > 0.0 { max_abs[i] / self.scale[i] } else { f64::INFINITY }).fold(0.0, f64::max);
        (pass, sse, rel)
    }
    /// The least-squares factor c for `Scale(c)` of summand (eq, s): the rates are affine in c
    /// for a non-residual form, so two evaluations give it. A residual form's rates (solved
    /// from the edited equations) and an energy's (through Lagrange's mass matrix) are not:
    /// there Gauss-Newton steps from that first estimate refine it.
    fn fit_scale(&self, sw: &Sweeps, eq: usize, s: u32, sign: f64) -> Option<f64> {
        let nx = self.c.run.layout.len();
        // (sum r g, sum g^2) of the linearisation between factors a and b, weighted by 1/tol.
        let step = |a: f64, b: f64| -> Option<(f64, f64)> {
            let (mut da, mut db) = ([0.0; MAX_X], [0.0; MAX_X]);
            let (ea, eb) = (Edit { eq, summand: s, sign, op: EditOp::Scale(a) }, Edit { eq, summand: s, sign, op: EditOp::Scale(b) });
            let (mut num, mut den) = (0.0, 0.0);
            for (k, smp) in self.samples.iter().enumerate() {
                if !self.rates(sw, &ea, k, &mut da) || !self.rates(sw, &eb, k, &mut db) {
                    return None;
                }
                for i in 0..nx {
                    let w = 1.0 / self.tol[i].max(f64::MIN_POSITIVE);
                    let g = (db[i] - da[i]) / (b - a) * w;
                    let r = (da[i] - smp.eng[i]) * w;
                    if g.is_finite() && r.is_finite() {
                        num += r * g;
                        den += g * g;
                    }
                }
            }
            (den > 0.0).then_some((num, den))
        };
        let (num, den) = step(0.0, 2.0)?;
        let mut c = -num / den;
        if self.rec.kind.residual() || self.rec.kind == TermsKind::Energy {
            for _ in 0..4 {
                let h = 1e-4 * c.abs().max(1.0);
                let Some((num, den)) = step(c, c + h) else { break };
                let next = c - num / den;
                let done = (next - c).abs() <= 1e-6 * c.abs().max(1.0);
                c = next;
                if done {
                    break;
                }
            }
        }
        c.is_finite().then_some(c)
    }
}

/// The nearest simple fraction p/q (q <= MAX_DEN) within 2 % of x, if any.
pub fn simple_fraction(x: f64) -> Option<(i64, i64)> {
    (1..=MAX_DEN).find_map(|q| {
        let p = (x * q as f64).round();
        let ok = p != 0.0 && ((p / q as f64) - x).abs() <= 0.02 * x.abs() && p.abs() <= 1000.0;
        ok.then_some((p as i64, q))
    })
}

/// Every candidate edit of summand `s` of equation `eq`: (op, kind index, replacement text).
///
/// With `uses` (the direct search, whose judge evaluates every equation), each edit inside a
/// sub-expression the recording shares also comes made at every use of the deepest shared node
/// above it ([`EditOp::Global`]): a printed derived value (a k) that several equations use is
/// one printed line, and its repair one edit.
#[allow(clippy::too_many_arguments)]
fn edits(
    rec: &Recorded,
    s: u32,
    name: &dyn Fn(&Leaf) -> String,
    nu: usize,
    fit: &dyn Fn(usize, u32, f64) -> Option<f64>,
    eq: usize,
    sign: f64,
    uses: Option<&[u32]>,
) -> Vec<(EditOp, String)> {
    let nodes = &rec.tape.nodes;
    let term = render(nodes, s, name);
    let mut out = vec![(EditOp::Negate, signed(-sign, &term)), (EditOp::Delete, "0".into())];
    if let Some(c) = fit(eq, s, sign) {
        if let Some((p, q)) = simple_fraction(c) {
            let f = p as f64 / q as f64;
            if f != 1.0 && f != -1.0 {
                let txt = if q == 1 { format!("{p}") } else { format!("{p}/{q}") };
                out.push((EditOp::Scale(f), format!("{txt} ({term})")));
            }
        }
    }
    for (pname, pv) in &rec.params {
        out.push((EditOp::Param(true, pname.clone(), *pv), format!("{pname} ({term})")));
        out.push((EditOp::Param(false, pname.clone(), *pv), format!("({term})/{pname}")));
    }
    // Inside the summand: leaves, functions and powers, each by its operand path.
    let n = rec.n;
    let nx_leaves = match rec.kind {
        TermsKind::Coupled | TermsKind::Explicit | TermsKind::Energy => n,
        TermsKind::State => 2 * n,
        _ => n,
    };
    let mut stack: Vec<(u32, Vec<u8>)> = vec![(s, vec![])];
    let mut seen = 0;
    while let Some((i, path)) = stack.pop() {
        // A bounded walk: a summand's first 400 nodes, 24 operands deep.
        seen += 1;
        if seen > 400 {
            break;
        }
        if path.len() > 24 {
            continue;
        }
        let node = &nodes[i as usize];
        match node {
            Node::Leaf(l) => {
                let others: Vec<Leaf> = match l {
                    Leaf::Q(_) => (0..n).map(Leaf::Q).collect(),
                    Leaf::Qd(_) => (0..n).map(Leaf::Qd).collect(),
                    Leaf::Qdd(_) => (0..n).map(Leaf::Qdd).collect(),
                    Leaf::X(_) => (0..nx_leaves).map(Leaf::X).collect(),
                    Leaf::Dx(_) => (0..n).map(Leaf::Dx).collect(),
                    Leaf::U(_) => (0..nu).map(Leaf::U).collect(),
                    Leaf::Param(_) => rec.params.iter().map(|(p, _)| Leaf::Param(p.clone())).collect(),
                    Leaf::X0(_) => (0..n).map(Leaf::X0).collect(),
                    // Another reading the formula itself takes (a channel is no kind of its own).
                    Leaf::Ch(_) => (0..n).map(Leaf::Ch).filter(|c| nodes.contains(&Node::Leaf(c.clone()))).collect(),
                    Leaf::T => vec![],
                };
                for o in others.into_iter().filter(|o| o != l) {
                    out.push((EditOp::ReplaceLeaf(path.clone(), o.clone()), format!("{} -> {}", name(l), name(&o))));
                }
                if !matches!(l, Leaf::Param(_) | Leaf::T | Leaf::X0(_)) {
                    out.push((EditOp::Power(path.clone(), 2), format!("{} -> {}^2", name(l), name(l))));
                }
            }
            Node::Fun(f, _) => {
                let to: &[Fun] = match f {
                    Fun::Sin => &[Fun::Cos, Fun::Tan],
                    Fun::Cos => &[Fun::Sin, Fun::Tan],
                    Fun::Tan => &[Fun::Sin, Fun::Cos],
                    _ => &[],
                };
                let here = render(nodes, i, name);
                for t in to {
                    let arg = here.strip_prefix(f.name()).unwrap_or(&here);
                    out.push((EditOp::SwapFun(path.clone(), *t), format!("{here} -> {}{arg}", t.name())));
                }
            }
            Node::Powi(_, k) => {
                let here = render(nodes, i, name);
                for to in [k - 1, k + 1] {
                    if to != 0 {
                        let base = render(nodes, node.args()[0], name);
                        let txt = if to == 1 { base } else { format!("{}^{to}", base) };
                        out.push((EditOp::Power(path.clone(), to), format!("{here} -> {txt}")));
                    }
                }
            }
            _ => {}
        }
        for (k, a) in node.args().into_iter().enumerate() {
            let mut p = path.clone();
            p.push(k as u8);
            stack.push((a, p));
        }
    }
    if let Some(uses) = uses {
        let mut global = vec![];
        for (op, txt) in &out {
            let Some(path) = op.path() else { continue };
            // The deepest node above the edit's target that is used more than once.
            let mut at = s;
            let mut deepest = None;
            for (d, k) in path.iter().enumerate() {
                if uses[at as usize] > 1 {
                    deepest = Some((d, at));
                }
                at = rec.tape.nodes[at as usize].args()[*k as usize];
            }
            if let Some((d, node)) = deepest {
                let here = render(nodes, node, name);
                let what = if here.len() <= 40 { format!("`{here}`") } else { "the shared sub-expression".into() };
                global.push((EditOp::Global(Box::new(op.clone()), d as u8), format!("{txt}, at every use of {what}")));
            }
        }
        out.extend(global);
    }
    // Times sin or cos of a coordinate (or a state component).
    let coords: Vec<Leaf> = match rec.kind {
        TermsKind::Coupled | TermsKind::Energy => (0..n).map(Leaf::Q).collect(),
        // A second-order stage of a first-order state records its x as coordinates.
        TermsKind::Explicit => (0..n).map(Leaf::Q).collect(),
        TermsKind::Closed => (0..n).map(Leaf::X0).collect(),
        // A quantity's leaves are engine readings, not coordinates.
        TermsKind::Quantity => vec![],
        _ => (0..nx_leaves).map(Leaf::X).collect(),
    };
    for l in coords {
        for f in [Fun::Sin, Fun::Cos] {
            out.push((EditOp::MulFun(f, l.clone()), format!("({term}) {}({})", f.name(), name(&l))));
        }
    }
    out
}

/// L2 of the edited stage on this run: integrated by RK4 at the run's timestep beside the
/// engine's own run, judged as L2 judges a stage. `None` where the engine run failed.
fn l2_of(cx: &StageCx, rec: &Recorded, e: &Edit) -> Option<bool> {
    let c = cx.run;
    let eng = c.engine_traj();
    if eng.failure.is_some() {
        return None;
    }
    let o = cx.stage;
    let ed = Edited::new(rec, Some(e.clone())).like(&*o.f);
    let st = BoundStage {
        name: o.name,
        kind: o.kind,
        seed_lines: o.seed_lines,
        note: o.note,
        form_name: o.form_name,
        f: Box::new(ed),
        approx: o.approx,
        terms: None,
        derivation: o.derivation,
    };
    let p = c.prepared;
    let stops = p.stops(c.sys.events());
    let h = crate::sim::run::hand_rk4(&st, c.waves, c.y0, &c.grid, c.run.timestep, &stops);
    Some(level2(c, &h.rk4, eng).pass)
}

/// The region where the residual lives: sign conditions (on a state component, or on a
/// sub-expression of the recording) that hold exactly at the failing samples, simplest first;
/// else the best one with the fraction of samples it classifies rightly.
fn regions(samples: &[SampleRef], bad: &[bool], c: &crate::checks::check::RunCx, rec: Option<&Recorded>, inputs: &[String]) -> Vec<Region> {
    let m = samples.len();
    let nbad = bad.iter().filter(|b| **b).count();
    if nbad == m {
        return vec![Region::new(Cond::EverySample, 1.0)];
    }
    if nbad == 0 {
        return vec![];
    }
    // Features: each state component, then each operation of the recording (by size).
    let mut feats: Vec<(String, usize, Vec<f64>)> =
        (0..c.layout.len()).map(|i| (c.names[i].clone(), 1, samples.iter().map(|s| s.y[i]).collect())).collect();
    if let Some(r) = rec {
        let name = leaf_name(&c.names, inputs, r.n, r.kind);
        let mut seen = std::collections::BTreeSet::new();
        let sw: Vec<Vec<f64>> = samples
            .iter()
            .map(|s| {
                let mut u = [0.0; MAX_INPUTS];
                inputs_at(c.waves, s.t, s.y, &mut u[..c.waves.len()]);
                let mut out = vec![];
                let zero = [0.0; MAX_DOF];
                sweep_own(&r.tape, &|l, own| leaf_value(r, s.t, s.y, &u[..c.waves.len()], &zero, l, own), &mut out);
                out
            })
            .collect();
        // Sizes in one pass (a shared operand counted at each use: an upper bound), so only
        // short sub-expressions are rendered (a condition reads as a few symbols).
        let mut size = vec![0usize; r.tape.nodes.len()];
        for (i, node) in r.tape.nodes.iter().enumerate() {
            size[i] = 1 + node.args().iter().map(|a| size[*a as usize]).sum::<usize>();
        }
        for (i, node) in r.tape.nodes.iter().enumerate() {
            if matches!(node, Node::Leaf(_) | Node::Lit(_)) || size[i] > 12 {
                continue;
            }
            // Only sub-expressions that vary with the state.
            let vals: Vec<f64> = sw.iter().map(|v| v[i]).collect();
            if vals.iter().all(|v| *v == vals[0]) {
                continue;
            }
            let txt = render(&r.tape.nodes, i as u32, &name);
            if txt.len() > 60 || !seen.insert(txt.clone()) {
                continue;
            }
            feats.push((txt, size[i], vals));
        }
    }
    let mut exact = vec![];
    let mut best: Option<Region> = None;
    for (txt, size, vals) in &feats {
        for pos in [true, false] {
            let right = vals.iter().zip(bad).filter(|(v, b)| ((**v > 0.0) == pos && **v != 0.0) == **b).count();
            let frac = right as f64 / m as f64;
            if right == m {
                exact.push((*size, Region::new(Cond::Sign { expr: txt.clone(), positive: pos }, 1.0)));
            } else if best.as_ref().is_none_or(|b| frac > b.fraction) {
                best = Some(Region::new(Cond::Sign { expr: txt.clone(), positive: pos }, frac));
            }
        }
    }
    // Simplest first, then in the order of the conditions as written (`x < 0` before `x > 0`).
    let key = |r: &Region| match &r.cond {
        Cond::Sign { expr, positive } => format!("{expr} {}", if *positive { ">" } else { "<" }),
        _ => String::new(),
    };
    exact.sort_by(|a, b| a.0.cmp(&b.0).then_with(|| key(&a.1).cmp(&key(&b.1))));
    match exact.is_empty() {
        false => exact.into_iter().take(3).map(|(_, r)| r).collect(),
        true => best.into_iter().filter(|b| b.fraction >= 0.8).collect(),
    }
}

/// Merges each stage's runs: repairs on every failing run, simplest first; the partial; the
/// region; L2 of the simplest repair from a run where it was its run's simplest.
fn merge(out: &mut SystemOutcome) {
    let mut by_stage: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, r) in out.rows.iter().enumerate() {
        if r.diag_run.is_some() {
            by_stage.entry(r.stage.clone()).or_default().push(i);
        }
    }
    for idx in by_stage.values() {
        let runs: Vec<&RunDiag> = idx.iter().filter_map(|i| out.rows[*i].diag_run.as_ref()).collect();
        let names: Vec<String> = idx.iter().map(|i| out.rows[*i].run.clone()).collect();
        let d = merge_stage(&runs, &names);
        for i in idx {
            out.rows[*i].diagnosis = Some(d.clone());
        }
    }
}

fn merge_stage(runs: &[&RunDiag], names: &[String]) -> Diagnosis {
    let mut d = Diagnosis { runs: names.to_vec(), figure: runs.first().and_then(|r| r.figure.clone()), ..Default::default() };
    // The step from the parent, over the runs that searched one.
    let (steps, with): (Vec<&RunDiag>, Vec<String>) =
        runs.iter().zip(names).filter_map(|(r, n)| r.step.as_deref().map(|s| (s, n.clone()))).unzip();
    if !steps.is_empty() {
        d.step = Some(Box::new(merge_stage(&steps, &with)));
    }
    if let Some(Some(e)) = runs.iter().map(|r| &r.search).find(|s| s.is_some()) {
        d.search = e.clone();
    } else {
        d.search = Searched::Searched;
    }
    d.candidates = runs.iter().map(|r| r.candidates.len()).max().unwrap_or(0);
    // Candidates by key, over the runs.
    let mut all: BTreeMap<&str, Vec<&Candidate>> = BTreeMap::new();
    for r in runs {
        for c in &r.candidates {
            all.entry(c.key.as_str()).or_default().push(c);
        }
    }
    let every = |v: &Vec<&Candidate>| v.len() == runs.len();
    let sse_before: f64 = runs.iter().map(|r| r.sse_before).sum();
    let l1_before = runs.iter().map(|r| r.l1_before).fold(0.0, f64::max);
    let combine = |v: &Vec<&Candidate>| {
        // The replacement's text from a run that built it (they read the same on every run).
        let mut rep = v.iter().find(|c| c.full_text).unwrap_or(&v[0]).repair.clone();
        rep.l1_before = l1_before;
        // Not measured on some run (NaN, null in the JSON): not measured.
        rep.l1_after = v.iter().map(|c| c.repair.l1_after).fold(0.0, |a, b| if a.is_nan() || b.is_nan() { f64::NAN } else { a.max(b) });
        let after: f64 = v.iter().map(|c| c.sse_after).sum();
        rep.removes = if sse_before > 0.0 { 1.0 - after / sse_before } else { 0.0 };
        rep
    };
    let mut repairs: Vec<(&(u8, usize), Repair, String)> =
        all.iter().filter(|(_, v)| every(v) && v.iter().all(|c| c.repairs)).map(|(k, v)| (&v[0].rank, combine(v), k.to_string())).collect();
    // Simplest first among those that leave the least residual: a repair that leaves several
    // times the best one's residual is a near fit inside the tolerance (a fraction p/q near the
    // true factor, say), listed after the exact ones. Within a factor 2 counts as as good (the
    // residual left is the stage's own agreement with the engine, not zero).
    let best_left = repairs.iter().map(|(_, r, _)| 1.0 - r.removes).fold(f64::INFINITY, f64::min);
    let tier = |r: &Repair| u8::from(1.0 - r.removes > 2.0 * best_left + 1e-12);
    repairs.sort_by(|a, b| (tier(&a.1), a.0, &a.2).cmp(&(tier(&b.1), b.0, &b.2)));
    if let Some((_, first, key)) = repairs.first_mut() {
        for (r, name) in runs.iter().zip(names) {
            if let Some((k, pass)) = &r.l2 {
                if k == key {
                    first.l2 = Some(if *pass { "agrees" } else { "disagrees" }.into());
                    first.l2_run = Some(name.clone());
                    break;
                }
            }
        }
    }
    // Repairs that leave the same residual on every run are the same edited dynamics.
    let mut groups: Vec<Vec<usize>> = vec![];
    for (i, (_, r, _)) in repairs.iter().enumerate() {
        match groups.iter_mut().find(|g| {
            let o = &repairs[g[0]].1;
            (o.l1_after - r.l1_after).abs() <= 1e-9 * o.l1_after.abs().max(1e-300) && (o.removes - r.removes).abs() <= 1e-12
        }) {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    for g in groups.iter().filter(|g| g.len() > 1) {
        let what: Vec<(String, String, String)> =
            g.iter().map(|i| (repairs[*i].1.term.clone(), repairs[*i].1.replacement.clone(), repairs[*i].1.edit.clone())).collect();
        d.ambiguity.push(Ambiguity::SameDynamics(what));
    }
    if repairs.len() > 1 && groups.len() > 1 {
        d.ambiguity.push(Ambiguity::Distinct(groups.len()));
    }
    // Two edits that read the same (`x^2^2 -> x^2` from either power) are listed once.
    let mut seen = std::collections::BTreeSet::new();
    d.repairs = repairs
        .into_iter()
        .map(|(_, r, _)| r)
        .filter(|r| seen.insert((r.component.clone(), r.edit.clone(), r.term.clone(), r.replacement.clone())))
        .collect();
    if d.repairs.is_empty() {
        d.partial = all
            .iter()
            .filter(|(_, v)| every(v))
            .map(|(_, v)| combine(v))
            .filter(|r| r.removes > 0.0)
            .max_by(|a, b| a.removes.total_cmp(&b.removes));
    }
    if runs.iter().any(|r| r.residual_form) && d.repairs.iter().any(|r| r.edit == "negate") {
        d.ambiguity.push(Ambiguity::ResidualSign);
    }
    // The region: a condition that holds on every failing run, else the first run's best.
    let first: Vec<&Region> = runs.first().map(|r| r.regions.iter().collect()).unwrap_or_default();
    let everywhere = |t: &Region| runs.iter().all(|r| r.regions.iter().any(|u| u.same(t)));
    d.residual_region = first.iter().find(|t| t.exact() && everywhere(t)).or(first.first()).map(|t| match runs.len() {
        1 => (*t).clone(),
        _ if everywhere(t) => (*t).clone(),
        _ => Region { on_run: Some(names[0].clone()), ..(*t).clone() },
    });
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fitted_factor_reads_as_the_nearest_simple_fraction() {
        assert_eq!(simple_fraction(0.5004), Some((1, 2)));
        assert_eq!(simple_fraction(-2.0), Some((-2, 1)));
        assert_eq!(simple_fraction(3.448), Some((7, 2)));
        assert_eq!(simple_fraction(0.0), None);
        assert_eq!(simple_fraction(1e-4), None);
    }

    #[test]
    fn a_summand_reads_with_its_sign() {
        assert_eq!(signed(1.0, "m g"), "+ m g");
        assert_eq!(signed(-1.0, "m g"), "- m g");
        assert_eq!(signed(-1.0, "-2 x"), "+ 2 x");
    }
}
