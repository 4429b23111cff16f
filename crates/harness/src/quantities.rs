//! Quantity comparisons: printed quantities (an inertia matrix, a kinetic energy, an angular
//! momentum, a torque) evaluated at the engine's own states and compared with the engine's own
//! reading of the same quantity.
//!
//! Some derivations print no equation of motion but quantities of a motion. A system declares
//! them as [`QuantityStage`]s, each a printed form (or the project's own, `StageKind::Project`)
//! with one or more [`Comparison`]s against an engine reading, each comparison with its own
//! tolerance from the data file's `[quantities.<key>]` table (`rel`, `abs`, each with its `why`,
//! and optionally the `runs` it applies to).
//!
//! For every run the harness steps the run's engine once more (the same model, timestep and
//! inputs as the ladder's engine trajectory, so the same states bit for bit) and records the
//! system's raw readings ([`crate::System::quantity_reading`], named by
//! [`crate::System::quantity_channels`]) after `mj_forward` at every output point. Each stage then
//! evaluates, at every point, its printed form from those readings (the engine's instantaneous
//! state) and the engine's value, through a [`Window`] that also gives time derivatives of a
//! channel along the run (finite differences). Per comparison component the largest
//! |printed - engine| is judged against `abs + rel * scale`, the scale being the engine value's
//! largest magnitude over the run. The verdict is one row per (system, quantity stage, run),
//! level `Q`, with the failing comparison component; the series (printed as `hand`, the engine
//! reading as `engine`) goes into the CSV and plots like an L2 series.

use crate::config::{QuantityTol, SystemConfig, Waveform};
use crate::engine::Engine;
use crate::metrics::{worst_failing, ComponentError, ErrorAcc};
use crate::report::{Level, ResultRow, Series, Summary, Verdict};
use crate::system::StageKind;
use crate::traj::Grid;
use serde::Serialize;

/// Most raw channels a system may record per point.
pub const MAX_CHANNELS: usize = 64;
/// Most compared values (components over a stage's comparisons) per stage.
pub const MAX_VALUES: usize = 32;

/// One engine reading a printed quantity is compared with: its name (`sensor`, `fd`), the key
/// of its tolerance in the data file, and its components.
#[derive(Debug, Clone, Copy)]
pub struct Comparison {
    pub name: &'static str,
    pub tolerance: &'static str,
    pub components: &'static [&'static str],
}

/// `eval(p, w, printed, engine)`: at point `w.k`, the printed form's value and the engine's, one
/// pair per component of each comparison in order (flattened).
pub type QuantityFn<P> = fn(p: &P, w: &Window, printed: &mut [f64], engine: &mut [f64]);

/// A printed quantity (or the project's own, `StageKind::Project`) and its comparisons.
pub struct QuantityStage<P> {
    pub name: &'static str,
    /// `Quantity` for a printed form, `Project` for the suite's own.
    pub kind: StageKind,
    pub seed_lines: &'static str,
    pub note: &'static str,
    pub comparisons: &'static [Comparison],
    pub eval: QuantityFn<P>,
}

impl<P: Send + Sync + 'static> QuantityStage<P> {
    pub fn bind(self, p: &P) -> BoundQuantity<'_> {
        let f = self.eval;
        BoundQuantity {
            name: self.name,
            kind: self.kind,
            seed_lines: self.seed_lines,
            note: self.note,
            comparisons: self.comparisons,
            eval: Box::new(move |w: &Window, a: &mut [f64], b: &mut [f64]| f(p, w, a, b)),
        }
    }
    /// Number of compared values (components over the comparisons).
    pub fn values(&self) -> usize {
        self.comparisons.iter().map(|c| c.components.len()).sum()
    }
}

type BoundEval<'a> = Box<dyn Fn(&Window, &mut [f64], &mut [f64]) + Send + Sync + 'a>;

/// A quantity stage with its parameters bound.
pub struct BoundQuantity<'a> {
    pub name: &'static str,
    pub kind: StageKind,
    pub seed_lines: &'static str,
    pub note: &'static str,
    pub comparisons: &'static [Comparison],
    pub eval: BoundEval<'a>,
}

/// The raw readings of a run around one point: `rows` holds `n` channels per point at the
/// times `t` (equally spaced), `k` is the current point.
#[derive(Debug, Clone, Copy)]
pub struct Window<'a> {
    pub t: &'a [f64],
    pub rows: &'a [f64],
    pub n: usize,
    pub k: usize,
}

impl<'a> Window<'a> {
    pub fn time(&self) -> f64 {
        self.t[self.k]
    }
    /// The readings at the current point.
    pub fn cur(&self) -> &'a [f64] {
        self.at(self.k)
    }
    pub fn at(&self, k: usize) -> &'a [f64] {
        &self.rows[k * self.n..(k + 1) * self.n]
    }
    pub fn len(&self) -> usize {
        self.t.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// Output spacing.
    pub fn dt(&self) -> f64 {
        if self.t.len() < 2 {
            f64::NAN
        } else {
            self.t[1] - self.t[0]
        }
    }
    /// d/dt of channel `ch` at the current point by second-order finite differences: central
    /// inside the run, one-sided (-3 f0 + 4 f1 - f2)/(2 dt) at its ends. Its error is
    /// f'''·dt²/6 inside and f'''·dt²/3 at the ends. NaN for fewer than three points.
    pub fn derivative(&self, ch: usize) -> f64 {
        let m = self.len();
        if m < 3 {
            return f64::NAN;
        }
        let dt = self.dt();
        let f = |k: usize| self.at(k)[ch];
        let k = self.k;
        if k == 0 {
            (-3.0 * f(0) + 4.0 * f(1) - f(2)) / (2.0 * dt)
        } else if k == m - 1 {
            (3.0 * f(k) - 4.0 * f(k - 1) + f(k - 2)) / (2.0 * dt)
        } else {
            (f(k + 1) - f(k - 1)) / (2.0 * dt)
        }
    }
}

/// One comparison of a stage on one run.
#[derive(Debug, Clone, Serialize)]
pub struct ComparisonResult {
    pub name: String,
    /// Key of its tolerance in the data file.
    pub tolerance_key: String,
    pub rel: f64,
    pub abs: f64,
    pub why_rel: String,
    pub why_abs: String,
    /// Per component: error statistics (`tolerance` = abs + rel * scale).
    pub components: Vec<ComponentError>,
    pub pass: bool,
}

/// A quantity stage's result on one run.
#[derive(Debug, Clone, Serialize)]
pub struct QuantityResult {
    /// Output points compared (the run's engine trajectory).
    pub points: usize,
    pub comparisons: Vec<ComparisonResult>,
    /// Comparisons of the stage that the data file does not make in this run.
    pub not_in_this_run: Vec<String>,
    pub pass: bool,
}

impl QuantityResult {
    /// Largest |printed - engine| over its tolerance.
    pub fn usage(&self) -> f64 {
        self.comparisons
            .iter()
            .flat_map(|c| &c.components)
            .map(|c| if c.tolerance > 0.0 { c.max_abs / c.tolerance } else { f64::INFINITY })
            .fold(0.0, f64::max)
    }
}

/// Checks that every comparison of the system names a tolerance of the data file.
pub fn check_config(stages: &[BoundQuantity], channels: usize, cfg: &SystemConfig) -> Result<(), String> {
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

/// The raw readings along the run's engine trajectory: times and flat rows, or the failure.
pub struct Readings {
    pub t: Vec<f64>,
    pub rows: Vec<f64>,
    pub n: usize,
    pub failure: Option<(f64, String)>,
}

/// Steps the engine from `y0` over the grid (as `Engine::simulate` does) and records the
/// system's readings after `mj_forward` at every output point, up to the system's stop event.
pub fn record(engine: &Engine, n: usize, waves: &[Waveform], y0: &[f64], grid: &Grid) -> Readings {
    let mut r = Readings { t: Vec::with_capacity(grid.len()), rows: Vec::with_capacity(grid.len() * n), n, failure: None };
    let mut data = match engine.data(waves) {
        Ok(d) => d,
        Err(e) => {
            r.failure = Some((0.0, e.to_string()));
            return r;
        }
    };
    let mut out = [0.0; MAX_CHANNELS];
    if let Err(e) = engine.forward_at(&mut data, 0.0, y0) {
        r.failure = Some((0.0, e.to_string()));
        return r;
    }
    let mut push = |r: &mut Readings, t: f64, data: &mujoco::Data| {
        engine.bound.quantity_reading(&engine.model, data, &mut out[..n]);
        r.t.push(t);
        r.rows.extend_from_slice(&out[..n]);
    };
    push(&mut r, 0.0, &data);
    let h = engine.model.timestep();
    let per = grid.steps_per_point(h);
    let (nx, mut y) = (y0.len().min(crate::system::MAX_X), [0.0; crate::system::MAX_X]);
    for step in 1..=per * grid.n {
        if let Err(e) = data.step() {
            r.failure = Some(((step - 1) as f64 * h, e.to_string()));
            return r;
        }
        engine.read(&data, &mut y[..nx]);
        if engine.bound.stop_event(&y[..nx / 2], &y[nx / 2..nx]).is_some() {
            return r;
        }
        if step % per == 0 {
            if let Err(e) = data.forward() {
                r.failure = Some((step as f64 * h, e.to_string()));
                return r;
            }
            push(&mut r, step as f64 * h, &data);
        }
    }
    r
}

fn row_for(system: &str, st: &BoundQuantity, run: &str, params: &str) -> ResultRow {
    let mut row = ResultRow::blank(system, st.name, st.kind, "quantity", st.seed_lines);
    row.run = run.into();
    row.params = params.into();
    row
}

/// Judges every quantity stage on one run's readings: one row per stage that has a comparison
/// in this run.
pub fn judge(system: &str, stages: &[BoundQuantity], cfg: &SystemConfig, run: &str, params: &str, rd: &Readings) -> Vec<ResultRow> {
    let applies = |t: &QuantityTol| t.runs.as_ref().is_none_or(|r| r.iter().any(|x| x == run));
    let mut rows = vec![];
    for st in stages {
        let active: Vec<(usize, &crate::quantities::Comparison, &QuantityTol)> = st
            .comparisons
            .iter()
            .enumerate()
            .map(|(i, c)| (i, c, &cfg.quantities[c.tolerance]))
            .filter(|(_, _, t)| applies(t))
            .collect();
        if active.is_empty() {
            continue;
        }
        let mut row = row_for(system, st, run, params);
        if let Some((t, m)) = &rd.failure {
            row.reason = Some(format!("engine failed at t = {t:.6} s: {m}"));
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
            let w = Window { t: &rd.t, rows: &rd.rows, n: rd.n, k };
            (st.eval)(&w, &mut printed[k * nv..(k + 1) * nv], &mut engine[k * nv..(k + 1) * nv]);
        }
        let mut names = vec![];
        let mut idx = vec![];
        let mut tolerance = vec![];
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
                names.push(name);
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
                Some(format!(
                    "{}: printed minus engine {:.3e} ({:.2e} of the engine's {:.3e}) > tolerance {:.3e} over {m} points",
                    w.component, w.max_abs, w.max_rel, w.scale, w.tolerance
                )),
            );
        }
        let pick = |v: &[f64]| -> Vec<f64> { (0..m).flat_map(|k| idx.iter().map(move |c| (k, *c))).map(|(k, c)| v[k * nv + c]).collect() };
        row.series = Some(Series {
            names,
            t: rd.t.clone(),
            hand: pick(&printed),
            engine: pick(&engine),
            tolerance,
            violation: vec![],
        });
        row.quantity = Some(QuantityResult {
            points: m,
            not_in_this_run: st
                .comparisons
                .iter()
                .filter(|c| !applies(&cfg.quantities[c.tolerance]))
                .map(|c| c.name.to_string())
                .collect(),
            comparisons,
            pass,
        });
        rows.push(row);
    }
    rows
}

/// Runs the quantity comparisons of one run (none for systems without quantities).
#[allow(clippy::too_many_arguments)]
pub fn validate_run(engine: &Engine, system: &str, n: usize, cfg: &SystemConfig, run: &str, params: &str, waves: &[Waveform], y0: &[f64], grid: &Grid) -> Result<Vec<ResultRow>, String> {
    let stages = engine.bound.quantities();
    if stages.is_empty() {
        return Ok(vec![]);
    }
    check_config(&stages, n, cfg)?;
    let rd = record(engine, n, waves, y0, grid);
    let steps = (rd.t.len().saturating_sub(1) * grid.steps_per_point(engine.model.timestep())) as u64;
    let mut rows = judge(system, &stages, cfg, run, params, &rd);
    for r in &mut rows {
        r.engine_steps = steps;
    }
    Ok(rows)
}

/// `summary.md`'s section on quantity comparisons: each comparison component's largest figure.
pub fn markdown(s: &Summary) -> String {
    use std::fmt::Write as _;
    let rows: Vec<&ResultRow> = s.results.iter().filter(|r| r.quantity.is_some()).collect();
    let mut o = String::new();
    if rows.is_empty() {
        return o;
    }
    let _ = writeln!(o, "\n## Quantity comparisons\n\nPrinted quantities evaluated at the engine's states against the engine's own reading (level Q): the largest |printed - engine| per component over the run, its share of the engine's largest magnitude, and the tolerance abs + rel * scale.\n");
    let _ = writeln!(o, "| system | stage | run | comparison | component | max abs | rel | tolerance | pass |\n|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        for c in &r.quantity.as_ref().expect("filtered").comparisons {
            for e in &c.components {
                let _ = writeln!(o, "| {} | `{}` | {} | {} | `{}` | {:.3e} | {:.2e} | {:.2e} | {} |", r.system, r.stage, r.run, c.name, e.component, e.max_abs, e.max_rel, e.tolerance, if e.pass { "yes" } else { "**no**" });
            }
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivative_is_second_order_inside_and_at_the_ends() {
        let t: Vec<f64> = (0..6).map(|k| k as f64 * 0.5).collect();
        // f = t^2 on channel 1 (channel 0 is noise): exact for second-order differences.
        let rows: Vec<f64> = t.iter().flat_map(|t| [7.0, t * t]).collect();
        for k in 0..t.len() {
            let w = Window { t: &t, rows: &rows, n: 2, k };
            assert!((w.derivative(1) - 2.0 * t[k]).abs() < 1e-12, "k = {k}: {}", w.derivative(1));
            assert_eq!(w.cur()[0], 7.0);
        }
        let short = Window { t: &t[..2], rows: &rows[..4], n: 2, k: 0 };
        assert!(short.derivative(1).is_nan());
    }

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

    static CMP: [Comparison; 1] = [Comparison { name: "e", tolerance: "k", components: &["v"] }];

    fn printed_twice(_: &f64, w: &Window, a: &mut [f64], b: &mut [f64]) {
        a[0] = 2.0 * w.cur()[0];
        b[0] = w.cur()[0];
    }
    fn printed_close(scale: &f64, w: &Window, a: &mut [f64], b: &mut [f64]) {
        a[0] = w.cur()[0] * (1.0 + scale);
        b[0] = w.cur()[0];
    }

    fn readings() -> Readings {
        Readings { t: vec![0.0, 0.1, 0.2], rows: vec![1.0, 2.0, 3.0], n: 1, failure: None }
    }

    #[test]
    fn a_printed_quantity_agrees_within_its_tolerance_and_disagrees_beyond_it() {
        let cfg = toml("");
        let p_ok = 1e-4;
        let p_bad = 1e-2;
        let st = |p: &'static f64, f: QuantityFn<f64>| QuantityStage { name: "q", kind: StageKind::Quantity, seed_lines: "1", note: "", comparisons: &CMP, eval: f }.bind(p);
        let p_ok: &'static f64 = Box::leak(Box::new(p_ok));
        let p_bad: &'static f64 = Box::leak(Box::new(p_bad));
        let rows = judge("s", &[st(p_ok, printed_close), st(p_bad, printed_close), st(p_ok, printed_twice)], &cfg, "a", "p", &readings());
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
        let st = vec![QuantityStage { name: "q", kind: StageKind::Quantity, seed_lines: "1", note: "", comparisons: &CMP, eval: printed_close }.bind(p)];
        assert!(judge("s", &st, &cfg, "a", "p", &readings()).is_empty());
        assert_eq!(judge("s", &st, &cfg, "b", "p", &readings()).len(), 1);
        static OTHER: [Comparison; 1] = [Comparison { name: "e", tolerance: "missing", components: &["v"] }];
        let st = vec![QuantityStage { name: "q", kind: StageKind::Quantity, seed_lines: "1", note: "", comparisons: &OTHER, eval: printed_close }.bind(p)];
        assert!(check_config(&st, 1, &cfg).unwrap_err().contains("[quantities.missing]"));
        assert!(SystemConfig::parse(&"x".repeat(0)).is_err());
    }

    #[test]
    fn an_engine_failure_makes_the_stage_not_comparable() {
        let cfg = toml("");
        let p: &'static f64 = Box::leak(Box::new(0.0));
        let st = vec![QuantityStage { name: "q", kind: StageKind::Quantity, seed_lines: "1", note: "", comparisons: &CMP, eval: printed_close }.bind(p)];
        let rd = Readings { failure: Some((0.5, "boom".into())), ..readings() };
        let rows = judge("s", &st, &cfg, "a", "p", &rd);
        assert_eq!(rows[0].verdict, Verdict::NotComparable);
        assert!(rows[0].reason.as_deref().unwrap().contains("boom"));
    }
}
