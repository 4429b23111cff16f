//! `csv/<system>/<stage>__<run>.csv.gz`: one gzip-compressed CSV per trajectory comparison,
//! time, then per signal both sides' values and the signed error (hand minus engine), with each
//! signal's unit and tolerance in its header.
//!
//! Which comparisons get one: by default those that disagree, are not comparable, or changed
//! against the baseline (the ones a person opens); `--csv all` writes every one.
//!
//! Size: a full run's CSVs were 313 MB, the default set's 103 MB, at 17 significant digits and
//! with a constant tolerance column. Values are now written to [`DIGITS`] significant digits
//! (the error to [`ERROR_DIGITS`]) and gzip-compressed (`zcat`, or pandas' `read_csv`
//! directly): the default set is about 13.8 MB, which keeps a run's reports within a CI
//! artifact's 30 MB.

use crate::data::results::{ResultRow, Series, Summary};
use crate::report::render::{Options, Renderer, Sink};
use std::io::Write as _;

/// Significant digits of the hand and engine values: a relative rounding of 5e-10, below the
/// smallest relative tolerance of any level (1e-9), so no error the suite judges is hidden.
pub const DIGITS: usize = 9;
/// Significant digits of the error column: its size and sign, to 5e-3 of itself (the column is
/// for reading and plotting; the suite's figures are in summary.json).
pub const ERROR_DIGITS: usize = 3;

/// The per-comparison CSVs.
pub struct Csv;

/// Whether a row gets a CSV under these options.
/// A comparison without points (a closed-form stage whose run has no same-step trajectory)
/// gets none: a CSV of a header alone says nothing.
pub fn wanted(r: &ResultRow, o: &Options) -> bool {
    r.series.as_ref().is_some_and(|s| !s.t.is_empty()) && (o.csv_all || !r.verdict.holds() || r.changed())
}

/// The file of a row's CSV, relative to the report folder.
pub fn path(r: &ResultRow) -> String {
    format!("csv/{}/{}.gz", r.system, r.csv_name())
}

impl Renderer for Csv {
    fn files(&self, s: &Summary, o: &Options) -> Vec<String> {
        s.results.iter().filter(|r| wanted(r, o)).map(path).collect()
    }
    fn render(&self, s: &Summary, o: &Options, sink: &Sink) -> std::io::Result<()> {
        use rayon::prelude::*;
        s.results.par_iter().filter(|r| wanted(r, o)).try_for_each(|r| {
            let text = r.series.as_ref().expect("wanted").to_csv().map_err(std::io::Error::other)?;
            // zlib's default level: 13.8 MB for the default set, where level 9 gave 13.5 MB at
            // twice the CPU (5 s more of a --jobs 1 run, measured) and level 3 gave 14.7 MB.
            let mut gz = flate2::write::GzEncoder::new(Vec::with_capacity(text.len() / 4), flate2::Compression::default());
            gz.write_all(&text)?;
            sink(&path(r), &gz.finish()?)
        })
    }
}

impl Series {
    /// CSV: time, then for each signal its hand and engine values and the signed error. The
    /// header names each column with its unit; a signal's tolerance (the same on every row) is
    /// in its error column's name.
    pub fn to_csv(&self) -> Result<Vec<u8>, csv::Error> {
        let mut w = csv::Writer::from_writer(vec![]);
        let mut buf = ryu::Buffer::new();
        let mut head = vec!["t [s]".to_string()];
        for (i, n) in self.names.iter().enumerate() {
            let u = self.units.get(i).map(|u| format!(" [{u}]")).unwrap_or_default();
            let tol = self.tolerance.get(i).map(|t| format!(" (tolerance {})", float(&mut buf, *t))).unwrap_or_default();
            head.extend([format!("{n} hand{u}"), format!("{n} engine{u}"), format!("{n} error = hand - engine{u}{tol}")]);
        }
        let with_violation = self.violation.len() == self.t.len() && !self.t.is_empty();
        if with_violation {
            head.push("engine constraint violation".into());
        }
        w.write_record(&head)?;
        let m = self.names.len();
        let mut t = String::with_capacity(16);
        let mut scratch = String::with_capacity(32);
        for k in 0..self.t.len() {
            use std::fmt::Write as _;
            // The time to the nanosecond, in its shortest form (0.0016, not 0.001600000).
            t.clear();
            let _ = write!(t, "{:.9}", self.t[k]);
            let tk: f64 = t.parse().unwrap_or(self.t[k]);
            w.write_field(float(&mut buf, tk))?;
            for i in 0..m {
                let (a, b) = (self.hand[k * m + i], self.engine[k * m + i]);
                for (v, d) in [(a, DIGITS), (b, DIGITS), (a - b, ERROR_DIGITS)] {
                    w.write_field(rounded(&mut buf, &mut scratch, v, d))?;
                }
            }
            if with_violation {
                w.write_field(float(&mut buf, self.violation[k]))?;
            }
            w.write_record(None::<&[u8]>)?;
        }
        w.into_inner().map_err(|e| e.into_error().into())
    }
}

/// `v` to `digits` significant digits, in its shortest form (`0.7853981634`, `-1.5e-9`).
fn rounded<'a>(buf: &'a mut ryu::Buffer, scratch: &mut String, v: f64, digits: usize) -> &'a str {
    use std::fmt::Write as _;
    if !v.is_finite() {
        return float(buf, v);
    }
    scratch.clear();
    let _ = write!(scratch, "{v:.*e}", digits - 1);
    float(buf, scratch.parse().unwrap_or(v))
}

/// A CSV field for a float: ryu's shortest round-trip digits, `NaN`/`inf`/`-inf` spelled out.
fn float(buf: &mut ryu::Buffer, v: f64) -> &str {
    if v.is_finite() {
        buf.format_finite(v)
    } else if v.is_nan() {
        "NaN"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}
