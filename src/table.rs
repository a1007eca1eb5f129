//! CSV files, written and read with the `csv` crate: every table the program writes
//! (`timeseries.csv`, `contacts.csv`, `ux_field.csv`, a sweep's `cases.csv` and
//! `aggregate.csv`, `figure.csv`, `fig7_profiles.csv`, `accuracy.csv`) goes through
//! [`Table`], which quotes a field only where it must (a comma, a quote, a line break);
//! [`read_rows`] reads one back as column → text maps with serde.

use crate::error::SimError;
use std::collections::HashMap;
use std::path::Path;

/// A CSV table being built in memory: a header and rows of the same width.
pub struct Table {
    w: csv::Writer<Vec<u8>>,
    what: String,
}

fn csv_err(what: &str, e: csv::Error) -> SimError {
    SimError::invalid(what, e.to_string())
}

impl Table {
    /// A table named `what` (for messages) with its header.
    pub fn new<S: AsRef<str>>(what: &str, header: &[S]) -> Result<Table, SimError> {
        let mut t = Table {
            w: csv::WriterBuilder::new().from_writer(Vec::new()),
            what: what.to_string(),
        };
        t.row(header)?;
        Ok(t)
    }

    /// Appends a row (as wide as the header: the writer refuses any other).
    pub fn row<S: AsRef<str>>(&mut self, fields: &[S]) -> Result<(), SimError> {
        self.w
            .write_record(fields.iter().map(|f| f.as_ref().as_bytes()))
            .map_err(|e| csv_err(&self.what, e))
    }

    /// The table's text.
    pub fn into_string(self) -> Result<String, SimError> {
        let what = self.what;
        let bytes = self
            .w
            .into_inner()
            .map_err(|e| SimError::invalid(&what, e.to_string()))?;
        String::from_utf8(bytes).map_err(|e| SimError::invalid(&what, e.to_string()))
    }

    /// Writes the table to `path`.
    pub fn write(self, path: &Path) -> Result<(), SimError> {
        let text = self.into_string()?;
        std::fs::write(path, text).map_err(|source| SimError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}

/// A number as written in the tables of sweeps and figures: Rust's shortest round-trip
/// form, empty for NaN or ±∞.
pub fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// The rows of a CSV text with a header, as column → text maps (quoted fields may hold
/// commas, quotes and line breaks). Rows of another width than the header are skipped.
pub fn read_rows(text: &str) -> Vec<HashMap<String, String>> {
    let mut r = csv::ReaderBuilder::new().flexible(true).from_reader(text.as_bytes());
    let headers = r.headers().cloned().unwrap_or_default();
    let mut rows = Vec::new();
    for rec in r.records().flatten() {
        if rec.len() != headers.len() {
            continue;
        }
        if let Ok(row) = rec.deserialize::<HashMap<String, String>>(Some(&headers)) {
            rows.push(row);
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_quoted_only_where_needed_and_read_back() {
        let mut t = Table::new("t.csv", &["a", "b", "c"]).unwrap();
        t.row(&["1.5", "x, y", "say \"hi\""]).unwrap();
        t.row(&["", "line\nbreak", "plain"]).unwrap();
        let text = t.into_string().unwrap();
        assert_eq!(text, "a,b,c\n1.5,\"x, y\",\"say \"\"hi\"\"\"\n,\"line\nbreak\",plain\n");
        let rows = read_rows(&text);
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0]["b"], "x, y");
        assert_eq!(rows[0]["c"], "say \"hi\"");
        assert_eq!(rows[1]["a"], "");
        assert_eq!(rows[1]["b"], "line\nbreak");
    }

    #[test]
    fn a_row_of_the_wrong_width_is_refused_by_name() {
        let mut t = Table::new("cases.csv", &["a", "b"]).unwrap();
        let e = t.row(&["1"]).unwrap_err().to_string();
        assert!(e.contains("cases.csv"), "{e}");
    }

    #[test]
    fn numbers_round_trip_and_non_finite_ones_are_empty() {
        for v in [0.1, 1.0 / 3.0, 6.02e23, -1e-300] {
            assert_eq!(num(v).parse::<f64>().unwrap().to_bits(), v.to_bits());
        }
        assert_eq!(num(f64::NAN), "");
        assert_eq!(num(f64::INFINITY), "");
    }
}
