//! One CSV per trajectory comparison: time, then per signal both sides' values, the error and
//! the tolerance.

use crate::data::results::Series;

impl Series {
    /// CSV: time, then for each signal its hand and engine values, the error and the tolerance.
    pub fn to_csv(&self) -> Result<Vec<u8>, csv::Error> {
        let mut w = csv::Writer::from_writer(vec![]);
        let mut head = vec!["t".to_string()];
        for n in &self.names {
            head.extend([format!("{n}_hand"), format!("{n}_engine"), format!("{n}_error"), format!("{n}_tolerance")]);
        }
        let with_violation = self.violation.len() == self.t.len() && !self.t.is_empty();
        if with_violation {
            head.push("violation_engine".into());
        }
        w.write_record(&head)?;
        let m = self.names.len();
        // Every value in its shortest round-trip form (ryu): exact, and no String per field.
        let mut buf = ryu::Buffer::new();
        let mut t = String::with_capacity(16);
        // A signal's tolerance is the same on every row: formatted once.
        let tol: Vec<String> = self.tolerance.iter().map(|v| float(&mut buf, *v).to_string()).collect();
        for k in 0..self.t.len() {
            use std::fmt::Write as _;
            t.clear();
            let _ = write!(t, "{:.9}", self.t[k]);
            w.write_field(&t)?;
            for (i, tol) in tol.iter().enumerate() {
                let (a, b) = (self.hand[k * m + i], self.engine[k * m + i]);
                for v in [a, b, a - b] {
                    w.write_field(float(&mut buf, v))?;
                }
                w.write_field(tol)?;
            }
            if with_violation {
                w.write_field(float(&mut buf, self.violation[k]))?;
            }
            w.write_record(None::<&[u8]>)?;
        }
        w.into_inner().map_err(|e| e.into_error().into())
    }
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
