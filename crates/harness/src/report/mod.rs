//! Layer 7: reports. Each output is one [`Renderer`] of the [`Summary`], listed in
//! [`RENDERERS`]; the binary writes every file they render into a staged report set
//! ([`folder`]) and swaps it in whole.

pub mod csv;
pub mod findings;
pub mod folder;
pub mod html;
pub mod json;
pub mod junit;
pub mod markdown;
pub mod render;
pub mod text;
pub mod write;

pub use render::{Options, Renderer, Sink};
pub use write::write_atomic;

use crate::data::results::Summary;

/// Every renderer of the report set, in the order they are listed in the README. The baseline
/// (`analysis::baseline`) is a record the gate reads, written only on `--update-baseline`.
pub static RENDERERS: &[&dyn Renderer] = &[&json::Json, &markdown::Markdown, &html::Html, &junit::Junit, &csv::Csv];

/// Every file the renderers will write, in their order.
pub fn files(s: &Summary, o: &Options) -> Vec<String> {
    RENDERERS.iter().flat_map(|r| r.files(s, o)).collect()
}

#[cfg(test)]
mod tests {
    use crate::data::results::Series;

    #[test]
    fn csv_values_read_back_to_their_digits() {
        let v = [0.1 + 0.2, -1.0e-300, 6.02214076e23, f64::NAN, f64::INFINITY, -0.0];
        let s = Series {
            names: vec!["x".into()],
            units: vec!["m".into()],
            t: (0..v.len()).map(|k| k as f64 * 0.25).collect(),
            hand: v.to_vec(),
            engine: v.iter().map(|x| x * 3.0).collect(),
            tolerance: vec![1.5e-9],
            violation: vec![],
        };
        let text = String::from_utf8(s.to_csv().unwrap()).unwrap();
        assert_eq!(text.lines().next().unwrap(), "t [s],x hand [m],x engine [m],x error = hand - engine [m] (tolerance 1.5e-9)");
        let rows: Vec<Vec<&str>> = text.lines().skip(1).map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), v.len());
        for (k, row) in rows.iter().enumerate() {
            let back: f64 = row[1].parse().unwrap();
            let close = (back - v[k]).abs() <= 5e-10 * v[k].abs() || back == v[k];
            assert!(close || (back.is_nan() && v[k].is_nan()), "{} -> {}", v[k], row[1]);
            let err: f64 = row[3].parse().unwrap();
            let want = v[k] - 3.0 * v[k];
            assert!(
                (err - want).abs() <= 5e-3 * want.abs() || err == want || (err.is_nan() && want.is_nan()),
                "error {want} -> {}",
                row[3]
            );
            assert_eq!(row.len(), 4, "t, hand, engine, error: the constant tolerance is in the header");
        }
    }
}
