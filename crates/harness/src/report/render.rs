//! The renderer's contract: what a renderer is given and where its files go. Every renderer
//! imports it from here (not from the layer's root, which lists the renderers), so no module of
//! the layer imports one that imports it.

use crate::data::results::Summary;

/// What the command line chose about the report set.
#[derive(Debug, Clone, Copy, Default)]
pub struct Options {
    /// `--csv all`: a CSV for every comparison, not only those that disagree or changed.
    pub csv_all: bool,
}

/// Where a renderer puts a file: its path relative to the report folder, and its bytes.
pub type Sink<'a> = dyn Fn(&str, &[u8]) -> std::io::Result<()> + Sync + 'a;

/// One output of a run's summary: one file or several (`index.html` and a page per system).
pub trait Renderer: Sync {
    /// The files it will write, relative to the report folder, known before rendering so that
    /// `summary.json` lists every file of the set ([`Summary::files`]).
    fn files(&self, s: &Summary, o: &Options) -> Vec<String>;
    /// Renders every file of [`Renderer::files`] into `sink`.
    fn render(&self, s: &Summary, o: &Options, sink: &Sink) -> std::io::Result<()>;
}
