//! `summary.json`: the summary as serde writes it (field names documented in `reports/README.md`).

use crate::data::results::Summary;
use crate::report::{Options, Renderer, Sink};

pub struct Json;

impl Renderer for Json {
    fn files(&self, _: &Summary, _: &Options) -> Vec<String> {
        vec!["summary.json".into()]
    }
    fn render(&self, s: &Summary, _: &Options, sink: &Sink) -> std::io::Result<()> {
        sink("summary.json", to_json(s).as_bytes())
    }
}

/// Non-finite figures (an infinite error of a failed rung) become `null` in JSON. Compact (no
/// indentation): it is for programs, and indentation was 40 % of its 5 MB (`jq .` shows it
/// indented).
pub fn to_json(s: &Summary) -> String {
    serde_json::to_string(s).expect("summary serialises") + "\n"
}
