//! Attribution along the derivation: a disagreeing stage against the stage it is derived from
//! (its parent, [`crate::model::derivation`]), hand against hand, at the L1 samples of the run.
//!
//! A stage that agrees with its parent within L1's tolerance, while the parent disagrees with
//! the engine, only carries the parent's departure forward: the diagnosis does not search it
//! (the search would find the parent's error again, as a harder one). Any other disagreeing
//! stage introduces a departure, and is searched: it departs from its parent, its parent holds,
//! or it has none. No engine is read here: both sides are the notes' own stages.

use crate::checks::check::RunCx;
use crate::data::results::{Attribution, AttributionKind, Because, HandVsHand, ResultRow, Verdict, L1};
use crate::model::forms::StageFn;
use crate::model::system::{MAX_INPUTS, MAX_X};
use crate::sim::integrate::inputs_at;
use crate::sim::samples::{first_order_kind, FirstOrderKind};

/// Attributes every disagreeing row of one run (`rows` in the stages' order, `parents` by
/// index into them): in derivation order, so a parent's own attribution is known first.
pub fn attribute_run(c: &RunCx, parents: &[Option<usize>], rows: &mut [ResultRow]) {
    for i in 0..rows.len() {
        if rows[i].verdict != Verdict::Disagrees {
            continue;
        }
        let parent = parents.get(i).copied().flatten().map(|p| {
            let f = || -> Result<HandVsHand, String> {
                let l1 = rows[i].l1.as_ref().ok_or("the stage has no L1 figures")?;
                hand_vs_hand(c, (i, &*c.sim.stages[i].f), (p, &*c.sim.stages[p].f), l1, rows[p].l1.as_ref())
            };
            (&rows[p], f())
        });
        let a = classify(parent);
        rows[i].attribution = Some(a);
    }
}

/// What a disagreeing result is, from its parent's result on the same run and the hand-vs-hand
/// comparison with it (`None`: the first stage of its branch).
pub fn classify(parent: Option<(&ResultRow, Result<HandVsHand, String>)>) -> Attribution {
    let introduces = |parent: Option<&ResultRow>, because, figures| Attribution {
        kind: AttributionKind::Introduces,
        parent: parent.map(|r| r.stage.clone()),
        origin: None,
        because,
        figures,
        not_comparable: None,
    };
    let Some((p, cmp)) = parent else { return introduces(None, Because::NoParent, None) };
    let figures = cmp.as_ref().ok().cloned();
    match (p.verdict, cmp) {
        (v, _) if v.holds() => introduces(Some(p), Because::ParentHolds, figures),
        (v, _) if v != Verdict::Disagrees => introduces(Some(p), Because::ParentNotComparable, figures),
        (_, Err(why)) => Attribution { not_comparable: Some(why), ..introduces(Some(p), Because::NotComparable, None) },
        (_, Ok(f)) if f.within => Attribution {
            kind: AttributionKind::Carries,
            origin: Some(match &p.attribution {
                Some(Attribution { kind: AttributionKind::Carries, origin: Some(o), .. }) => o.clone(),
                _ => p.stage.clone(),
            }),
            because: Because::AgreesWithParent,
            ..introduces(Some(p), Because::AgreesWithParent, Some(f))
        },
        (_, Ok(f)) => introduces(Some(p), Because::DepartsFromParent, Some(f)),
    }
}

/// Largest |a - b| per component, over the samples compared; a sample where exactly one side
/// cannot be evaluated counts as an infinite difference, one where neither can is skipped.
struct Diff {
    worst: [f64; MAX_X],
    samples: usize,
}

impl Diff {
    fn new() -> Diff {
        Diff { worst: [0.0; MAX_X], samples: 0 }
    }
    fn add(&mut self, a: Option<&[f64]>, b: Option<&[f64]>, n: usize) {
        match (a, b) {
            (None, None) => return,
            (Some(a), Some(b)) => {
                for i in 0..n {
                    let d = (a[i] - b[i]).abs();
                    self.worst[i] = if d.is_nan() { f64::INFINITY } else { self.worst[i].max(d) };
                }
            }
            _ => self.worst[..n].fill(f64::INFINITY),
        }
        self.samples += 1;
    }
    /// The figures against L1's per-component scales and tolerances.
    fn figures(&self, l1: &L1, n: usize) -> Result<HandVsHand, String> {
        if self.samples == 0 {
            return Err("no sample where both stages can be evaluated".into());
        }
        let comps = l1.components.get(..n).ok_or("the stage's L1 has fewer components than its state")?;
        let usage = |i: usize| self.worst[i] / comps[i].tolerance.max(f64::MIN_POSITIVE);
        let k = (0..n).max_by(|a, b| usage(*a).total_cmp(&usage(*b))).ok_or("no component")?;
        Ok(HandVsHand {
            component: comps[k].component.clone(),
            max_abs: self.worst[k],
            max_rel: self.worst[k] / comps[k].scale.max(f64::MIN_POSITIVE),
            tolerance: comps[k].tolerance,
            within: (0..n).all(|i| self.worst[i] <= comps[i].tolerance),
            samples: self.samples,
        })
    }
}

/// The stage `child` (index, form) against `parent` at the samples both can be evaluated on,
/// relative to the child's L1 (`l1`): the run's shared L1 states; for a first-order state, its
/// settled states, its second-order samples (two second-order stages) or a closed form's own
/// curve (the closed form's state and rate there, against the other's rate at that state; a
/// second-order stage's x'' against the closed form's by a central difference of its exact x',
/// relative to the second-order stage's L1). A second-order stage and a first-order one that
/// is no closed form give different equations (x'' and x'): not comparable.
pub fn hand_vs_hand(
    c: &RunCx,
    child: (usize, &dyn StageFn),
    parent: (usize, &dyn StageFn),
    l1: &L1,
    parent_l1: Option<&L1>,
) -> Result<HandVsHand, String> {
    let n = c.layout.len();
    let nu = c.waves.len();
    let mut u = [0.0; MAX_INPUTS];
    let (mut a, mut b) = ([0.0; MAX_X], [0.0; MAX_X]);
    let mut d = Diff::new();
    let engine = "the engine failed at the L1 samples, which draw the states compared";
    let measured = "not measured for this stage";
    // One side's rate at (t, y): the first `n` of `out` (y of `n`, or `[x, x']` of 2n, whose
    // x'' is moved to the front).
    let mut rate = |f: &dyn StageFn, t: f64, y: &[f64], out: &mut [f64; MAX_X]| -> bool {
        inputs_at(c.waves, t, &y[..n], &mut u[..nu]);
        let ok = f.eval(t, y, &u[..nu], &mut out[..y.len()]).is_ok();
        if y.len() == 2 * n {
            out.copy_within(n..2 * n, 0);
        }
        ok
    };
    if !c.layout.is_first_order() {
        let samples = c.sim.l1.samples.as_ref().ok_or(measured)?.as_ref().map_err(|_| engine)?;
        for s in samples {
            let ok_a = rate(child.1, s.t, &s.y[..n], &mut a);
            let ok_b = rate(parent.1, s.t, &s.y[..n], &mut b);
            d.add(ok_a.then_some(&a[..n]), ok_b.then_some(&b[..n]), n);
        }
        return d.figures(l1, n);
    }
    use FirstOrderKind::*;
    let kinds = (first_order_kind(child.1, c.y0, nu), first_order_kind(parent.1, c.y0, nu));
    match kinds {
        (SamplesTheState, SamplesTheState) => {
            let samples = c.sim.l1.settled.as_ref().ok_or(measured)?.as_ref().map_err(|_| engine)?;
            for s in samples {
                let ok_a = rate(child.1, s.t, &s.y[..n], &mut a);
                let ok_b = rate(parent.1, s.t, &s.y[..n], &mut b);
                d.add(ok_a.then_some(&a[..n]), ok_b.then_some(&b[..n]), n);
            }
        }
        (Second, Second) => {
            let samples = c.sim.l1.second.as_ref().ok_or(measured)?.as_ref().map_err(|_| engine)?;
            let mut y = [0.0; MAX_X];
            for s in samples {
                y[..n].copy_from_slice(&s.y[..n]);
                y[n..2 * n].copy_from_slice(&s.rate[..n]);
                let ok_a = rate(child.1, s.t, &y[..2 * n], &mut a);
                let ok_b = rate(parent.1, s.t, &y[..2 * n], &mut b);
                d.add(ok_a.then_some(&a[..n]), ok_b.then_some(&b[..n]), n);
            }
        }
        (Closed, Closed) | (Closed, SamplesTheState) | (SamplesTheState, Closed) => {
            // Along the closed form's curve (the child's where both are closed forms).
            let (on, other, on_is_child) = if kinds.0 == Closed { (child, parent, true) } else { (parent, child, false) };
            let curve = c.sim.l1.curve(on.0).ok_or(measured)?.as_ref().map_err(|_| "the engine failed along the closed form's curve")?;
            let (mut x, mut x2) = ([0.0; MAX_X], [0.0; MAX_X]);
            for s in curve {
                let ok_on = matches!(on.1.closed_form(s.t0, c.y0, &mut x[..n], &mut a[..n]), Some(Ok(())));
                let ok_other = match kinds {
                    (Closed, Closed) => matches!(other.1.closed_form(s.t0, c.y0, &mut x2[..n], &mut b[..n]), Some(Ok(()))),
                    _ => ok_on && rate(other.1, s.t0, &x[..n], &mut b),
                };
                let (ra, rb) = (ok_on.then_some(&a[..n]), ok_other.then_some(&b[..n]));
                match on_is_child {
                    true => d.add(ra, rb, n),
                    false => d.add(rb, ra, n),
                }
            }
        }
        (Closed, Second) | (Second, Closed) => {
            let (on, other, on_is_child) = if kinds.0 == Closed { (child, parent, true) } else { (parent, child, false) };
            let curve = c.sim.l1.curve(on.0).ok_or(measured)?.as_ref().map_err(|_| "the engine failed along the closed form's curve")?;
            // L1's own difference step for x'' (a hundredth of the timestep: its module doc).
            let dt = c.run.timestep / 100.0;
            let (mut y, mut x, mut vp, mut vm) = ([0.0; MAX_X], [0.0; MAX_X], [0.0; MAX_X], [0.0; MAX_X]);
            for s in curve {
                let at = |t: f64, x: &mut [f64], v: &mut [f64]| matches!(on.1.closed_form(t, c.y0, &mut x[..n], &mut v[..n]), Some(Ok(())));
                let (yx, yv) = y.split_at_mut(n);
                let ok_on = at(s.t0, yx, yv) && at(s.t0 + dt, &mut x, &mut vp) && at(s.t0 - dt, &mut x, &mut vm);
                for i in 0..n {
                    a[i] = (vp[i] - vm[i]) / (2.0 * dt);
                }
                let ok_other = ok_on && rate(other.1, s.t0, &y[..2 * n], &mut b);
                let (ra, rb) = (ok_on.then_some(&a[..n]), ok_other.then_some(&b[..n]));
                match on_is_child {
                    true => d.add(ra, rb, n),
                    false => d.add(rb, ra, n),
                }
            }
            // x'' is the second-order stage's L1 component.
            return match on_is_child {
                true => d.figures(parent_l1.ok_or("its parent has no L1 figures")?, n),
                false => d.figures(l1, n),
            };
        }
        _ => return Err("a second-order stage gives x'' and a first-order one x': different equations".into()),
    }
    d.figures(l1, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::results::StageKind;

    fn row(stage: &str, verdict: Verdict) -> ResultRow {
        let mut r = ResultRow::blank("s", stage, StageKind::Coupled, "coupled", "1");
        r.verdict = verdict;
        r
    }
    fn fig(within: bool) -> HandVsHand {
        HandVsHand { component: "x''".into(), max_abs: 1.0, max_rel: 0.5, tolerance: 2.0, within, samples: 64 }
    }

    #[test]
    fn a_stage_carries_only_what_a_disagreeing_parent_it_agrees_with_departs_by() {
        let p = row("a", Verdict::Disagrees);
        let a = classify(Some((&p, Ok(fig(true)))));
        assert_eq!((a.kind, a.because, a.origin.as_deref()), (AttributionKind::Carries, Because::AgreesWithParent, Some("a")));
        let a = classify(Some((&p, Ok(fig(false)))));
        assert_eq!((a.kind, a.because), (AttributionKind::Introduces, Because::DepartsFromParent));
        let ok = row("a", Verdict::Agrees);
        assert_eq!(classify(Some((&ok, Ok(fig(true))))).because, Because::ParentHolds, "a parent that agrees has nothing to carry");
        let a = classify(Some((&p, Err("x'' and x'".into()))));
        assert_eq!(
            (a.kind, a.because, a.not_comparable.as_deref()),
            (AttributionKind::Introduces, Because::NotComparable, Some("x'' and x'"))
        );
        assert_eq!(classify(None).because, Because::NoParent);
    }

    #[test]
    fn a_carried_departure_names_the_stage_that_introduced_it() {
        let mut p = row("b", Verdict::Disagrees);
        p.attribution = Some(Attribution { origin: Some("a".into()), ..classify(Some((&row("a", Verdict::Disagrees), Ok(fig(true))))) });
        let a = classify(Some((&p, Ok(fig(true)))));
        assert_eq!((a.parent.as_deref(), a.origin.as_deref()), (Some("b"), Some("a")));
    }
}
