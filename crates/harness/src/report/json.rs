//! `summary.json`: the summary as serde writes it (field names documented in `reports/README.md`).

use crate::data::results::Summary;
use crate::report::Renderer;

pub struct Json;

impl Renderer for Json {
    fn file(&self) -> &'static str {
        "summary.json"
    }
    fn render(&self, s: &Summary) -> String {
        to_json(s)
    }
}

/// Non-finite figures (an infinite error of a failed rung) become `null` in JSON.
pub fn to_json(s: &Summary) -> String {
    serde_json::to_string_pretty(s).expect("summary serialises")
}
