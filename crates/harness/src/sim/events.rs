//! Located events: a run that ends where a function of the state crosses zero (Lab 2's "mass
//! fell off the edge"), found to within the step on both sides the same way.
//!
//! A system declares each event as a signed function g(q, q') of the notes' state; the event
//! happens at the first instant where g crosses zero from below (g < 0 before, g >= 0 after).
//! After every step both sides compare g at the step's ends; in the step where it crosses, the
//! state is interpolated by the cubic Hermite polynomial through the step's end states and
//! their derivatives (the stage's right-hand side on the hand side, MuJoCo's `qvel/qacc` after
//! `mj_forward` on the engine side), and the crossing of g along it is found by bisection. The
//! interpolant is O(h^4) accurate, as the RK4 step itself is, so the located time carries an
//! error of the same order as the states. Both sides' located times are compared with the
//! `event_time` tolerance.
//!
//! The older [`crate::System::stop_event`] (checked after every step, not located)
//! goes on working beside these.

use crate::data::config::{RunConfig, Waveform};
use crate::data::results::EventTimes;
use crate::model::events::{EventAction, EventSpec};
use crate::model::layout::StateLayout;
use crate::model::system::{BoundParams, DynSystem, MAX_X};

/// The stop checks both sides run after each step: the unlocated [`StopCheck::unlocated`] and
/// the located events' functions g. A plain closure is a `StopCheck` with no located events.
pub trait StopCheck: Sync {
    /// An unlocated stop event at the step's end state `[q, q']`.
    fn unlocated(&self, y: &[f64]) -> Option<&'static str>;
    /// The located events (none by default).
    fn events(&self) -> &[EventSpec] {
        &[]
    }
    /// g_i at state `[q, q']`.
    fn value(&self, _i: usize, _y: &[f64]) -> f64 {
        f64::NAN
    }
    /// The input laws after event `i`, where it switches the run's inputs (None: it stops it).
    fn after(&self, _i: usize) -> Option<&[Waveform]> {
        None
    }
}

impl<F: Fn(&[f64]) -> Option<&'static str> + Sync> StopCheck for F {
    fn unlocated(&self, y: &[f64]) -> Option<&'static str> {
        self(y)
    }
}

/// A bound system's stop checks (what the pipeline hands both sides).
pub struct SystemStops<'a> {
    pub bound: &'a dyn BoundParams,
    pub events: &'static [EventSpec],
    /// The system's state: a second-order stage of a first-order state integrates [x, x'], and
    /// the events see x only.
    pub layout: StateLayout,
    /// The run's switch: the event's index and the input laws after it.
    pub switch: Option<&'a (usize, Vec<Waveform>)>,
}

impl StopCheck for SystemStops<'_> {
    fn unlocated(&self, y: &[f64]) -> Option<&'static str> {
        let (q, qd) = self.layout.split(y);
        self.bound.stop_event(q, qd)
    }
    fn events(&self) -> &[EventSpec] {
        self.events
    }
    fn value(&self, i: usize, y: &[f64]) -> f64 {
        let (q, qd) = self.layout.split(y);
        self.bound.event_value(i, q, qd)
    }
    fn after(&self, i: usize) -> Option<&[Waveform]> {
        match self.switch {
            Some((k, w)) if *k == i && self.events[i].action == EventAction::Switch => Some(w),
            _ => None,
        }
    }
}

/// A run's switch, resolved against its system: the event's index and the input laws after it
/// (the run's own, with the switch's named inputs replaced).
pub fn run_switch(sys: &dyn DynSystem, run: &RunConfig, waves: &[Waveform]) -> Result<Option<(usize, Vec<Waveform>)>, String> {
    let Some(sw) = &run.switch else { return Ok(None) };
    let i = sys.events().iter().position(|e| e.name == sw.event && e.action == EventAction::Switch).ok_or_else(|| {
        let names: Vec<String> =
            sys.events().iter().filter(|e| e.action == EventAction::Switch).map(|e| format!("\"{}\"", e.name)).collect();
        format!(
            "switch: \"{}\" is not a switch event of this system (its switch events: {})",
            sw.event,
            if names.is_empty() { "none".into() } else { names.join(", ") }
        )
    })?;
    let names = StateLayout::of(sys.layout()).names();
    let mut after = waves.to_vec();
    for (name, w) in &sw.inputs {
        let k = sys
            .inputs()
            .iter()
            .position(|x| x.name == name.as_str())
            .ok_or_else(|| format!("switch: input `{name}` is not an input of this system"))?;
        let mut w = w.clone();
        w.resolve(&names).map_err(|e| format!("switch: input `{name}`: {e}"))?;
        after[k] = w;
    }
    Ok(Some((i, after)))
}

pub use crate::model::events::MAX_EVENTS;

/// g of every located event at a state, into `g`.
pub fn values(stop: &dyn StopCheck, y: &[f64], g: &mut [f64; MAX_EVENTS]) {
    for (i, gi) in g.iter_mut().enumerate().take(stop.events().len().min(MAX_EVENTS)) {
        *gi = stop.value(i, y);
    }
}

/// The first located event that crosses zero from below between `g0` (step start) and `g1`
/// (step end), if any, skipping a switch event that already happened (`done`).
pub fn crossed(stop: &dyn StopCheck, g0: &[f64; MAX_EVENTS], g1: &[f64; MAX_EVENTS], done: Option<usize>) -> Option<usize> {
    (0..stop.events().len().min(MAX_EVENTS)).find(|&i| Some(i) != done && g0[i] < 0.0 && g1[i] >= 0.0)
}

/// The cubic Hermite interpolant of a step of length h at fraction `s` in [0, 1], from the end
/// states `y0`, `y1` and their derivatives `f0`, `f1`.
pub fn hermite(y0: &[f64], f0: &[f64], y1: &[f64], f1: &[f64], h: f64, s: f64, out: &mut [f64]) {
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    for i in 0..out.len() {
        out[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i];
    }
}

/// The fraction s in [0, 1] of the step where event `i`'s g crosses zero along the Hermite
/// interpolant (g(s=0) < 0 <= g(s=1)), by bisection to round-off (60 halvings of [0, 1]).
pub fn locate(stop: &dyn StopCheck, i: usize, y0: &[f64], f0: &[f64], y1: &[f64], f1: &[f64], h: f64) -> f64 {
    let nx = y0.len();
    let mut y = [0.0; MAX_X];
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        hermite(y0, f0, y1, f1, h, mid, &mut y[..nx]);
        // A NaN g (a state where the event is undefined) is taken as "not yet crossed".
        if stop.value(i, &y[..nx]) >= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

type Stopped<'a> = Option<(f64, &'a str)>;

/// The comparison of a run's located events, if either side ended at one.
pub fn compare<'a>(
    specs: &[EventSpec],
    hand: Stopped<'a>,
    engine: Stopped<'a>,
    reference: Stopped<'a>,
    tolerance: Option<f64>,
) -> Option<EventTimes> {
    let is_located = |n: &str| specs.iter().any(|e| e.name == n);
    let name = [hand, engine].into_iter().flatten().find(|(_, n)| is_located(n))?.1.to_string();
    let at = |s: Stopped| s.filter(|(_, n)| *n == name).map(|(t, _)| t);
    let (hand, engine, reference) = (at(hand), at(engine), at(reference));
    let difference = hand.zip(engine).map(|(a, b)| (a - b).abs());
    let pass = tolerance.is_some_and(|t| difference.is_some_and(|d| d <= t));
    Some(EventTimes { name, hand, engine, reference, difference, tolerance, pass })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// g = y0 - 1 on a state [y, y'].
    struct Level;
    static LEVEL: [EventSpec; 1] = [EventSpec { name: "y reaches 1", action: EventAction::Stop }];
    impl StopCheck for Level {
        fn unlocated(&self, _y: &[f64]) -> Option<&'static str> {
            None
        }
        fn events(&self) -> &[EventSpec] {
            &LEVEL
        }
        fn value(&self, _i: usize, y: &[f64]) -> f64 {
            y[0] - 1.0
        }
    }

    #[test]
    fn event_times_are_compared() {
        let c = compare(&LEVEL, Some((1.0, "y reaches 1")), Some((1.0 + 1e-9, "y reaches 1")), None, Some(1e-8)).unwrap();
        assert!(c.pass && c.difference.unwrap() < 2e-9);
        let c = compare(&LEVEL, Some((1.0, "y reaches 1")), None, None, Some(1e-8)).unwrap();
        assert!(!c.pass && c.engine.is_none(), "one side missing the event fails");
        assert!(!compare(&LEVEL, Some((1.0, "y reaches 1")), Some((1.0, "y reaches 1")), None, None).unwrap().pass, "no tolerance fails");
        assert!(compare(&LEVEL, Some((1.0, "other")), None, None, Some(1.0)).is_none(), "unlocated stops are not compared here");
    }

    #[test]
    fn hermite_is_exact_for_cubics() {
        // y = t^3 - t on [0.5, 0.8]: y' = 3t^2 - 1.
        let (t0, h) = (0.5, 0.3);
        let y = |t: f64| t * t * t - t;
        let f = |t: f64| 3.0 * t * t - 1.0;
        let mut out = [0.0];
        for s in [0.0, 0.2, 0.5, 0.9, 1.0] {
            hermite(&[y(t0)], &[f(t0)], &[y(t0 + h)], &[f(t0 + h)], h, s, &mut out);
            assert!((out[0] - y(t0 + s * h)).abs() < 1e-15, "s = {s}");
        }
    }

    #[test]
    fn locates_a_quadratic_crossing_to_round_off() {
        // y = t^2 / 2 (y'' = 1) crosses 1 at t = sqrt 2; step [1.3, 1.5] holds it.
        let (t0, h) = (1.3, 0.2);
        let st = |t: f64| [0.5 * t * t, t];
        let der = |t: f64| [t, 1.0];
        let s = locate(&Level, 0, &st(t0), &der(t0), &st(t0 + h), &der(t0 + h), h);
        assert!((t0 + s * h - 2f64.sqrt()).abs() < 1e-14, "{}", t0 + s * h);
    }
}
