//! Planted edits for the tests: a system wrapped so that some of its stages carry an edit of
//! their recorded terms, a stand-in for a wrong transcription (the suite itself never plants one).

use crate::data::config::ParamTable;
use crate::model::layout::Layout;
use crate::model::system::{BoundParams, DynSystem};
use crate::model::terms::Plant;

/// A system with edits planted into some of its stages: a test's stand-in for a wrong
/// transcription. It is the system it wraps in every other respect; the edits are bound with the
/// parameters ([`DynSystem::bind_with`]), so nothing outside the wrapper can see them and tests
/// that plant may run beside tests that validate the same system unplanted.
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
    fn bind_with(&self, set: &str, table: &ParamTable, plants: &[Plant]) -> Result<Box<dyn BoundParams + '_>, String> {
        let all: Vec<Plant> = self.plants.iter().chain(plants).cloned().collect();
        self.inner.bind_with(set, table, &all)
    }
}
