//! `summary.json`: the summary as serde writes it (fields documented in `docs/SCHEMA.md`), with
//! each chain link's diagnosis as its sentence ([`crate::report::text::sentence`]): the one
//! place a sentence is written is the text module, so the summary holds the diagnosis as data
//! and this renderer says it in words.

use crate::data::results::{
    BaselineRun, ChainLink, Departure, InputError, PrintedResult, ResultRow, RunInfo, Summary, SweepResult, SystemSummary,
};
use crate::report::render::{Options, Renderer, Sink};
use crate::report::text::sentence;
use serde::Serialize;

pub struct Json;

impl Renderer for Json {
    fn files(&self, _: &Summary, _: &Options) -> Vec<String> {
        vec!["summary.json".into()]
    }
    fn render(&self, s: &Summary, _: &Options, sink: &Sink) -> std::io::Result<()> {
        sink("summary.json", to_json(s).as_bytes())
    }
}

/// [`Summary`] as written: its fields in its order, the chains with their sentences.
#[derive(Serialize)]
struct View<'a> {
    schema_version: u32,
    mujoco_version: i32,
    wall_seconds: f64,
    diagnosis_seconds: f64,
    systems: Vec<SystemView<'a>>,
    results: &'a [ResultRow],
    runs: &'a [RunInfo],
    errors: &'a [InputError],
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    references: &'a [PrintedResult],
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    sweeps: &'a [SweepResult],
    #[serde(skip_serializing_if = "Option::is_none")]
    baseline: &'a Option<BaselineRun>,
    files: &'a [String],
}

#[derive(Serialize)]
struct SystemView<'a> {
    system: &'a str,
    title: &'a str,
    chain: Vec<LinkView<'a>>,
    first_departing: &'a Option<Departure>,
}

#[derive(Serialize)]
struct LinkView<'a> {
    #[serde(flatten)]
    link: &'a ChainLink,
    #[serde(skip_serializing_if = "Option::is_none")]
    diagnosis: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    attribution: Option<String>,
}

fn view(s: &Summary) -> View<'_> {
    let Summary {
        schema_version,
        mujoco_version,
        wall_seconds,
        diagnosis_seconds,
        systems,
        results,
        runs,
        errors,
        printed,
        sweeps,
        baseline,
        files,
        // Not written: the renderers' copy of the counts.
        counts: _,
    } = s;
    View {
        schema_version: *schema_version,
        mujoco_version: *mujoco_version,
        wall_seconds: *wall_seconds,
        diagnosis_seconds: *diagnosis_seconds,
        systems: systems
            .iter()
            .map(|x| {
                let SystemSummary { system, title, chain, first_departing } = x;
                SystemView {
                    system,
                    title,
                    chain: chain
                        .iter()
                        .map(|link| LinkView {
                            link,
                            diagnosis: link.diagnosis.as_ref().map(sentence),
                            attribution: link.attribution.as_ref().map(crate::report::text::attribution),
                        })
                        .collect(),
                    first_departing,
                }
            })
            .collect(),
        results,
        runs,
        errors,
        references: printed,
        sweeps,
        baseline,
        files,
    }
}

/// Non-finite figures (an infinite error of a failed rung) become `null` in JSON. Compact (no
/// indentation): it is for programs, and indentation was 40 % of its 5 MB (`jq .` shows it
/// indented).
pub fn to_json(s: &Summary) -> String {
    serde_json::to_string(&view(s)).expect("summary serialises") + "\n"
}
