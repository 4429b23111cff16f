//! The one rule both ladders follow (L3 on the timestep, the amplitude ladder on eps): a ladder
//! adds rungs until its order is asymptotic, and judges the order only there.
//!
//! An error with a leading term C x^p and a next term c x relative to it has the local slope
//! p + log2((1 + c x)/(1 + c x/2)) between rungs x and x/2: the slope's distance from p halves
//! with each halving of x. So the finest slopes tell whether the ladder is in its asymptotic
//! range: where the last three local slopes (the last four rungs; two slopes on a ladder of
//! three) agree within [`SETTLE`], the finest one lies within about that much of its limit, and
//! the fit over the last three rungs within 1.5 [`SETTLE`]. A ladder whose slopes still move adds a finer rung, up to its floor (the rungs
//! within the exact tolerance: the rounding floor or the engine's own error) or its budget.
//!
//! The verdict on the rungs a ladder has, against the least order it must show:
//! - fewer than two rungs outside the exact tolerance: nothing to fit, the floor was reached;
//! - settled: the fitted order of the last three rungs decides (or of every rung outside the
//!   tolerance, where the slopes wobble about the order rather than climb or fall to it);
//! - still rising, below the least order, at the budget: the ladder has not reached its
//!   asymptotic range, a result of its own ([`Outcome::Unresolved`]), never a failure;
//! - falling (the error flattens): the finest slope is an upper bound of the limit, and decides.

use crate::data::metrics::fit_order;

/// How closely the last two local slopes must agree for the order to count as settled (module
/// doc): half the ladders' margin on the predicted order (0.5, [`crate::checks::amplitude::MARGIN`]
/// and L3's `l3_min_order` 3.5 under RK4's 4), so a settled fit lies within the margin of its limit.
pub const SETTLE: f64 = 0.25;

/// One rung: its parameter (a timestep or an amplitude), its error, and whether the error is
/// within the exact tolerance (at the floor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub x: f64,
    pub err: f64,
    pub within: bool,
}

/// What the rungs show about their order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Fewer than two rungs outside the exact tolerance.
    Floor,
    /// Two rungs outside it: one slope, no test of the asymptote.
    Short,
    Settled,
    Rising,
    Falling,
}

/// The verdict of one ladder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    Pass,
    Fail,
    Unresolved,
}

/// The rungs outside the exact tolerance, in the ladder's order (largest x first).
fn outside(points: &[Point]) -> Vec<Point> {
    points.iter().copied().filter(|p| !p.within).collect()
}

/// The local slopes between consecutive rungs outside the exact tolerance.
pub fn slopes(points: &[Point]) -> Vec<f64> {
    outside(points).windows(2).map(|w| (w[0].err / w[1].err).ln() / (w[0].x / w[1].x).ln()).collect()
}

/// The rungs' shape (module doc): settled where the last three local slopes (the last two
/// where the ladder has only three rungs outside the tolerance) lie within [`SETTLE`] of each
/// other; else rising or falling by the last two.
pub fn shape(points: &[Point]) -> Shape {
    let s = slopes(points);
    match s.len() {
        0 => Shape::Floor,
        1 => Shape::Short,
        n => {
            let tail = &s[n.saturating_sub(3)..];
            let spread = tail.iter().fold(f64::NEG_INFINITY, |a, b| a.max(*b)) - tail.iter().fold(f64::INFINITY, |a, b| a.min(*b));
            match (spread <= SETTLE, s[n - 1] > s[n - 2]) {
                (true, _) => Shape::Settled,
                (false, true) => Shape::Rising,
                (false, false) => Shape::Falling,
            }
        }
    }
}

/// The fitted order of the last three rungs outside the exact tolerance (two where only two
/// are); `None` with fewer.
pub fn order(points: &[Point]) -> Option<f64> {
    let o = outside(points);
    let tail = &o[o.len().saturating_sub(3)..];
    match tail.len() >= 2 {
        true => fit_order(&tail.iter().map(|p| p.x).collect::<Vec<_>>(), &tail.iter().map(|p| p.err).collect::<Vec<_>>()),
        false => None,
    }
}

/// The fitted order of every rung outside the exact tolerance.
fn order_all(points: &[Point]) -> Option<f64> {
    let o = outside(points);
    match o.len() >= 2 {
        true => fit_order(&o.iter().map(|p| p.x).collect::<Vec<_>>(), &o.iter().map(|p| p.err).collect::<Vec<_>>()),
        false => None,
    }
}

/// Whether the slopes still climb: the last three (four rungs) each above the one before by more
/// than [`CLIMB`]. A plateau D + C x^p has slopes that fall toward 0 as x shrinks, and an
/// asymptotic onset slopes that rise toward p: rising slopes below the least order are an onset,
/// not a failure, however closely two of them agree.
fn climbing(points: &[Point]) -> bool {
    let s = slopes(points);
    s.len() >= 3 && s[s.len() - 3..].windows(2).all(|w| w[1] - w[0] > CLIMB)
}

/// The least rise per rung that counts as climbing: far above the slopes' rounding (errors
/// measured to about 1e-10 of themselves move a slope by 1e-9), far below an onset's rise
/// (0.1 and more per halving where the next term is comparable with the leading one).
pub const CLIMB: f64 = 0.01;

/// Whether the ladder should add a finer rung: its errors are finite, the finest is outside the
/// exact tolerance, and the order is not settled (or settled below `least` while still climbing).
pub fn wants_more(points: &[Point], least: f64) -> bool {
    let finite = points.iter().all(|p| p.err.is_finite());
    let floor = points.last().is_none_or(|p| p.within);
    let open = match shape(points) {
        Shape::Floor => false,
        Shape::Settled => climbing(points) && !order(points).is_some_and(|o| o >= least),
        _ => true,
    };
    finite && !floor && open
}

/// The verdict on the rungs a ladder has (module doc), against the least order `least`; and the
/// order it reports.
pub fn judge(points: &[Point], least: f64) -> (Outcome, Option<f64>) {
    if points.iter().any(|p| !p.err.is_finite()) {
        return (Outcome::Fail, None);
    }
    let o = order(points);
    let last_slope = slopes(points).last().copied();
    let meets = |v: Option<f64>| v.is_some_and(|v| v >= least);
    let outcome = match shape(points) {
        Shape::Floor => Outcome::Pass,
        _ if meets(o) => Outcome::Pass,
        // Settled slopes that wobble about the order (a max-norm error whose worst point moves
        // from rung to rung) are judged on every rung outside the floor as well.
        Shape::Settled if meets(order_all(points)) => Outcome::Pass,
        // Slopes rising toward their limit: any fit that already meets the order is a lower bound.
        Shape::Rising if meets(last_slope) || meets(order_all(points)) => Outcome::Pass,
        Shape::Falling if meets(last_slope) => Outcome::Pass,
        Shape::Rising => Outcome::Unresolved,
        Shape::Settled if climbing(points) => Outcome::Unresolved,
        _ => Outcome::Fail,
    };
    (outcome, o)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ladder(xs: &[f64], f: impl Fn(f64) -> f64) -> Vec<Point> {
        xs.iter().map(|x| Point { x: *x, err: f(*x), within: false }).collect()
    }
    const EPS: [f64; 7] = [1.0, 0.5, 0.25, 0.125, 0.0625, 0.03125, 0.015625];

    #[test]
    fn an_asymptotic_onset_is_climbed_to_and_judged_there() {
        // C eps^2 / (1 + 8 eps): slopes far below 2 at the top, rising toward it.
        let f = |e: f64| 0.9 * e * e / (1.0 + 8.0 * e);
        let mut n = 4;
        while n < EPS.len() && wants_more(&ladder(&EPS[..n], f), 1.5) {
            n += 1;
        }
        let pts = ladder(&EPS[..n], f);
        let (out, o) = judge(&pts, 1.5);
        assert!(n > 4, "the onset needs more than the first four rungs");
        assert_eq!(out, Outcome::Pass, "{pts:?} {o:?}");
        assert!((o.unwrap() - 2.0).abs() < 0.4, "{o:?}");
        // The four rungs of the old fixed ladder: slopes that agree within SETTLE yet still
        // climb, below the order: unresolved, not a failure.
        assert_eq!(judge(&ladder(&EPS[..4], f), 1.5).0, Outcome::Unresolved);
    }

    #[test]
    fn a_wrong_coefficient_settles_at_order_zero_and_fails() {
        let f = |e: f64| 0.3 + 0.01 * e * e;
        let pts = ladder(&EPS[..4], f);
        assert!(!wants_more(&pts, 1.5));
        let (out, o) = judge(&pts, 1.5);
        assert_eq!(out, Outcome::Fail);
        assert!(o.unwrap().abs() < 0.1);
    }

    #[test]
    fn a_ladder_still_rising_at_its_budget_is_unresolved() {
        let f = |e: f64| e * e / (1.0 + 30.0 * e);
        let pts = ladder(&EPS[..4], f);
        assert!(wants_more(&pts, 1.5));
        assert_eq!(judge(&pts, 1.5).0, Outcome::Unresolved);
    }

    #[test]
    fn the_floor_ends_a_ladder() {
        let mut pts = ladder(&[4.0, 2.0, 1.0], |h| 1e-6 * h.powi(4));
        pts[2].within = true;
        pts[1].within = true;
        assert_eq!(shape(&pts), Shape::Floor);
        assert!(!wants_more(&pts, 3.5));
        assert_eq!(judge(&pts, 3.5).0, Outcome::Pass);
        // An error that flattens below the order fails on its finest slope.
        let pts = ladder(&[4.0, 2.0, 1.0, 0.5], |h| 1e-6 * h.powi(4) + 1e-5);
        assert_eq!(judge(&pts, 3.5).0, Outcome::Fail);
        assert_eq!(judge(&ladder(&[2.0, 1.0], |_| f64::INFINITY), 3.5).0, Outcome::Fail);
    }
}
