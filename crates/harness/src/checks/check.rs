//! What a check is and what it sees: the [`Check`] trait, its findings and figures, and the
//! run and stage it judges ([`RunCx`], [`StageCx`]). Every check imports these from here, not
//! from the layer's root (which lists the checks), so no check imports a module that imports it.

use crate::data::config::{RunConfig, Sampling, SystemConfig, Tolerances, Waveform};
use crate::data::results::{Level, Reason, ResultRow, RunOutcome, SystemOutcome};
use crate::data::traj::{Grid, Trajectory};
use crate::model::layout::StateLayout;
use crate::model::system::{BoundStage, DynSystem};
use crate::sim::run::{Hand, Prepared, RunSim};
use crate::sim::samples::Draw;
use crate::sim::sweeps::SystemSim;

/// What a check found on one stage.
#[derive(Debug, Clone, PartialEq)]
pub enum Finding {
    /// The check does not apply here (no such section in the run, or the engine run it needs
    /// failed).
    Skipped,
    Pass,
    /// The stage departs at `level`, in `component`.
    Fail {
        level: Level,
        component: Option<String>,
        reason: Option<Reason>,
    },
    /// Nothing to compare the stage with (the engine failed).
    NotComparable(Reason),
    /// A declared approximation as accurate as its order promises (the amplitude ladder).
    Approximates,
    /// A failure of an exact-dynamics tolerance by a declared approximation: what it neglects,
    /// which the amplitude ladder judges instead ([`Check::exact_dynamics_only`]).
    Excused,
    /// A declared approximation that no ladder could judge, and why.
    Unjudged(Reason),
    /// A ladder that did not reach its asymptotic range by its last rung, and what it showed:
    /// a result of its own, never a departure ([`crate::checks::ladder`]).
    Unresolved(Reason),
}

impl Finding {
    /// Whether the finding decides the verdict, in `CHECKS`' order: a failure, or nothing to
    /// compare with. The others let the checks after it speak.
    pub fn decides(&self) -> bool {
        matches!(self, Finding::Fail { .. } | Finding::NotComparable(_))
    }
}

/// The verdict of a stage from its findings in `CHECKS`' order: the first that decides; else a
/// declared approximation that could not be judged is not comparable; else a ladder that did
/// not reach its asymptotic range leaves it unresolved; else it approximates
/// where a check found so; else it agrees.
pub fn verdict(findings: &[Finding]) -> Finding {
    if let Some(f) = findings.iter().find(|f| f.decides()) {
        return f.clone();
    }
    if let Some(Finding::Unjudged(why)) = findings.iter().find(|f| matches!(f, Finding::Unjudged(_))) {
        return Finding::NotComparable(why.clone());
    }
    if let Some(f) = findings.iter().find(|f| matches!(f, Finding::Unresolved(_))) {
        return f.clone();
    }
    match findings.contains(&Finding::Approximates) {
        true => Finding::Approximates,
        false => Finding::Pass,
    }
}

/// A figure the baseline gates: `Usage` is an error over its tolerance (larger is worse),
/// `Order` a fitted order (smaller is worse).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Figure {
    Usage(Option<f64>),
    Order(Option<f64>),
}

/// What the command line chose about the checks, passed to every check through [`RunCx`] and
/// [`Check::system`] (never kept in a static: two validations in one process may differ).
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Search the terms of every disagreeing stage (`validate --no-diagnosis` turns it off, to
    /// time the suite without it).
    pub diagnosis: bool,
}

impl Default for Options {
    fn default() -> Options {
        Options { diagnosis: true }
    }
}

/// One check (module doc).
pub trait Check: Sync {
    fn name(&self) -> &'static str;
    /// Measures one stage on its run, records the figures in `row` and says what it found.
    fn stage(&self, _cx: &StageCx, _row: &mut ResultRow) -> Finding {
        Finding::Skipped
    }
    /// Adds a run's own rows and results (not a stage's).
    fn run(&self, _cx: &RunCx, _out: &mut RunOutcome) -> Result<(), String> {
        Ok(())
    }
    /// Adds a system's results once all its runs are in `out`, from what the simulation
    /// measured of the system as a whole.
    fn system(&self, _sys: &dyn DynSystem, _cfg: &SystemConfig, _sim: &SystemSim, _opts: &Options, _out: &mut SystemOutcome) {}
    /// The figures of a row the baseline records (name, figure), none by default.
    fn figures(&self, _row: &ResultRow, _out: &mut Vec<(&'static str, Figure)>) {}
    /// Whether a declared approximation's failure here is its approximation's, judged by the
    /// amplitude ladder instead ([`amplitude`]): the exact-dynamics tolerances of L1, L2, L3, L4
    /// and the penalty ladder. Such a check still measures and records its figures.
    fn exact_dynamics_only(&self) -> bool {
        false
    }
    /// [`Check::stage`] as the verdict reads it: an exact-dynamics failure of a declared
    /// approximation is [`Finding::Excused`] (a failure to compare still decides).
    fn judge(&self, cx: &StageCx, row: &mut ResultRow) -> Finding {
        match self.stage(cx, row) {
            Finding::Fail { .. } if self.exact_dynamics_only() && cx.stage.approx.is_some() => Finding::Excused,
            f => f,
        }
    }
    /// After the verdict: what this check explains of the result (the diagnosis of one that
    /// disagrees), on the run's own data; [`Check::system`] may merge it over the runs.
    fn explain(&self, _cx: &StageCx, _row: &mut ResultRow) {}
}

/// The run's engine trajectory at its own timestep completed (else the stage is not
/// comparable, and the checks that compare with it are skipped).
pub struct EngineRan;

impl Check for EngineRan {
    fn name(&self) -> &'static str {
        "engine"
    }
    fn stage(&self, cx: &StageCx, _row: &mut ResultRow) -> Finding {
        match &cx.run.engine_traj().failure {
            Some(f) => Finding::NotComparable(Reason::EngineFailed { time: f.time, message: f.message.clone() }),
            None => Finding::Pass,
        }
    }
}

/// What the checks see of one (system, run): the prepared run and everything it simulated,
/// shared by its stages, with the caches the stages fill once for all of them.
pub struct RunCx<'a> {
    pub sys: &'a dyn DynSystem,
    pub cfg: &'a SystemConfig,
    pub name: &'a str,
    pub run: &'a RunConfig,
    pub layout: StateLayout,
    /// The state's component names.
    pub names: Vec<String>,
    pub tol: &'a Tolerances,
    pub sampling: &'a Sampling,
    pub grid: Grid,
    /// The L3 grid: a whole multiple of `grid`.
    pub coarse: Grid,
    pub waves: &'a [Waveform],
    pub y0: &'a [f64],
    /// The engine's readings along a curve known only during the checks (the diagnosis's
    /// edited closed forms): asked of the simulation, which holds the engine.
    pub probe: Draw<'a>,
    pub prepared: &'a Prepared<'a>,
    pub sim: &'a RunSim<'a>,
    pub opts: Options,
}

impl<'a> RunCx<'a> {
    pub fn new(sys: &'a dyn DynSystem, cfg: &'a SystemConfig, p: &'a Prepared<'a>, sim: &'a RunSim<'a>, opts: Options) -> RunCx<'a> {
        let layout = p.layout;
        let names = layout.names();
        RunCx {
            sys,
            cfg,
            name: p.name,
            run: p.run,
            layout,
            names,
            tol: &p.tol,
            sampling: p.sampling,
            grid: p.grid,
            coarse: p.coarse,
            waves: &p.waves,
            y0: &p.y0,
            probe: p.draw(sim.engine()),
            prepared: p,
            sim,
            opts,
        }
    }
    /// The engine's trajectory at the run's own timestep.
    pub fn engine_traj(&self) -> &Trajectory {
        self.sim.traj()
    }
}

/// One stage of a run.
pub struct StageCx<'a> {
    pub run: &'a RunCx<'a>,
    /// The stage's place in the system's stage list.
    pub index: usize,
    pub stage: &'a BoundStage<'a>,
    pub hand: &'a Hand,
}

#[cfg(test)]
mod verdict_tests {
    use super::*;

    #[test]
    fn the_first_deciding_finding_wins_and_approximates_only_where_nothing_decides() {
        let fail = Finding::Fail { level: Level::L5, component: None, reason: None };
        assert_eq!(verdict(&[Finding::Pass, Finding::Excused, Finding::Approximates, fail.clone()]), fail, "a later failure still decides");
        assert_eq!(verdict(&[Finding::Pass, Finding::Excused, Finding::Approximates, Finding::Skipped]), Finding::Approximates);
        assert_eq!(verdict(&[Finding::Pass, Finding::Skipped]), Finding::Pass);
        let why = |s: &str| Reason::Message(s.into());
        assert_eq!(verdict(&[Finding::Unjudged(why("no ladder")), Finding::Pass]), Finding::NotComparable(why("no ladder")));
        assert_eq!(verdict(&[Finding::NotComparable(why("engine")), fail]), Finding::NotComparable(why("engine")));
    }
}
