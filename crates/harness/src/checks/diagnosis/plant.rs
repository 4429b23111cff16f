//! Planted edits for the tests: a system wrapped so that some of its stages carry an edit of
//! their recorded terms, a stand-in for a wrong transcription (the suite itself never plants
//! one). The wrapper binds the system it wraps and restages the bound set
//! ([`crate::model::system::Restaged`]), so nothing outside it sees the edits and tests that
//! plant may run beside tests that validate the same system unplanted.

use crate::checks::diagnosis::edit::{Edit, Edited};
use crate::data::config::ParamTable;
use crate::data::results::StageKind;
use crate::model::forms::{EvalError, StageFn};
use crate::model::layout::Layout;
use crate::model::system::{BoundParams, BoundStage, DynSystem, Restaged};
use crate::model::terms::{RecordFn, Recorded};
use std::sync::Arc;

/// An edit planted into a stage at binding, as a test's stand-in for a wrong transcription
/// ([`Planted`]). The suite itself never plants one.
#[derive(Debug, Clone)]
pub struct Plant {
    pub system: String,
    pub stage: String,
    pub edit: Edit,
}

/// The edit planted in `stage` among `plants`, if any.
pub fn planted(plants: &[Plant], system: &str, stage: &str) -> Option<Edit> {
    plants.iter().find(|p| p.system == system && p.stage == stage).map(|p| p.edit.clone())
}

/// A stage with a planted edit: recorded at its first evaluation, then evaluated from the
/// planted recording (the planted stages are branch-free).
pub struct PlantedStage<'a> {
    pub record: RecordFn<'a>,
    pub edit: Edit,
    pub rec: std::sync::OnceLock<Option<Recorded>>,
    /// A closed form: recorded at t = 0 from the x(0) it is first asked about.
    pub closed: bool,
}

impl StageFn for PlantedStage<'_> {
    fn closed_form(&self, t: f64, x0: &[f64], x: &mut [f64], dx: &mut [f64]) -> Option<Result<(), EvalError>> {
        if !self.closed {
            return None;
        }
        let rec = self.rec.get_or_init(|| (self.record)(0.0, x0, &[]).ok().map(|r| r.planted(&self.edit)));
        Some(match rec {
            Some(r) => Edited::new(r, None).closed(t, x0, x, dx),
            None => Err(EvalError::NonFinite { component: 0 }),
        })
    }
    fn eval(&self, t: f64, y: &[f64], u: &[f64], dy: &mut [f64]) -> Result<(), EvalError> {
        if self.closed {
            return Err(EvalError::ClosedForm);
        }
        let rec = self.rec.get_or_init(|| (self.record)(t, y, u).ok().map(|r| r.planted(&self.edit)));
        match rec {
            Some(r) => Edited::new(r, None).eval(t, y, u, dy),
            None => Err(EvalError::NonFinite { component: 0 }),
        }
    }
}

/// A system with edits planted into some of its stages: a test's stand-in for a wrong
/// transcription. It is the system it wraps in every other respect; the edits are bound with the
/// parameters (module doc).
pub struct Planted<'s> {
    pub inner: &'s dyn DynSystem,
    pub plants: Vec<Plant>,
}

impl<'s> Planted<'s> {
    pub fn new(inner: &'s dyn DynSystem, plants: Vec<Plant>) -> Planted<'s> {
        Planted { inner, plants }
    }
}

impl DynSystem for Planted<'_> {
    fn id(&self) -> &'static str {
        self.inner.id()
    }
    fn title(&self) -> &'static str {
        self.inner.title()
    }
    fn layout(&self) -> &'static Layout {
        self.inner.layout()
    }
    fn stage_names(&self) -> Vec<&'static str> {
        self.inner.stage_names()
    }
    fn quantity_names(&self) -> Vec<&'static str> {
        self.inner.quantity_names()
    }
    fn positive(&self) -> &'static [&'static str] {
        self.inner.positive()
    }
    fn bind(&self, set: &str, table: &ParamTable) -> Result<Box<dyn BoundParams + '_>, String> {
        let inner = self.inner.bind(set, table)?;
        let (id, plants) = (self.inner.id(), self.plants.clone());
        Ok(Box::new(Restaged { inner, restage: Box::new(move |stages| stages.into_iter().map(|s| plant(&plants, id, s)).collect()) }))
    }
}

/// A bound stage with the edit `plants` holds for it, if any: evaluated from its planted
/// recording, and recorded as planted. A stage without a recording twin cannot carry one.
fn plant<'b>(plants: &[Plant], system: &str, s: BoundStage<'b>) -> BoundStage<'b> {
    let mut s = s;
    let Some(edit) = planted(plants, system, s.name) else { return s };
    let Some(rec) = s.terms.take() else { return s };
    let rec: Arc<RecordFn<'b>> = Arc::new(rec);
    let (r1, r2, e2) = (rec.clone(), rec, edit.clone());
    let closed = s.kind == StageKind::ClosedForm || s.form_name == "closed_form";
    let f: Box<dyn StageFn + 'b> =
        Box::new(PlantedStage { record: Box::new(move |t, y, u| r1(t, y, u)), edit, rec: Default::default(), closed });
    let terms: RecordFn<'b> = Box::new(move |t, y, u| r2(t, y, u).map(|r| r.planted(&e2)));
    BoundStage { f, terms: Some(terms), ..s }
}
