//! A CSV result file read back: the one reader of every table the program writes
//! (`history.csv`, `response.csv`, robustness runs, the comparison's shard files, the
//! four-bar's tables). Fields are split by the csv crate, so a quoted field reads as it
//! was written. An error names the file, the line and the column:
//! `PATH line N COLUMN = VALUE: rule` (the field-equals-value form of every input error).

use crate::experiment::results::{file_error, read_text};
use crate::experiment::{invalid, ExperimentError};
use std::path::Path;

/// A CSV file as its header and its rows, each as wide as the header.
pub(crate) struct Table {
    /// The file as messages show it.
    path: String,
    pub(crate) header: Vec<String>,
    /// (line number, fields) of each data row.
    rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    /// The file at `path`, any header ([`read_text`]'s limits).
    pub(crate) fn read(path: &Path) -> Result<Self, ExperimentError> {
        let mut r = csv::ReaderBuilder::new()
            .flexible(true)
            .from_reader(std::io::Cursor::new(read_text(path)?));
        let header: Vec<String> = r
            .headers()
            .map_err(|e| file_error(path, e))?
            .iter()
            .map(str::to_string)
            .collect();
        let p = path.display().to_string();
        let mut rows = Vec::new();
        for rec in r.records() {
            let rec = rec.map_err(|e| file_error(path, e))?;
            let n = rec.position().map_or(0, |q| q.line() as usize);
            let f: Vec<String> = rec.iter().map(str::to_string).collect();
            if f.len() != header.len() {
                let rule = format!("must have {} fields", header.len());
                return Err(invalid(&format!("{p} line {n}"), f.join(","), &rule));
            }
            rows.push((n, f));
        }
        Ok(Self {
            path: p,
            header,
            rows,
        })
    }

    /// The file at `path`, whose header must be `header`.
    pub(crate) fn with_header(
        path: &Path,
        header: &[impl AsRef<str>],
    ) -> Result<Self, ExperimentError> {
        let t = Self::read(path)?;
        if !t
            .header
            .iter()
            .map(String::as_str)
            .eq(header.iter().map(AsRef::as_ref))
        {
            let want: Vec<&str> = header.iter().map(AsRef::as_ref).collect();
            let rule = format!("must be {}", want.join(","));
            return Err(invalid(&format!("{} line 1", t.path), "(header)", &rule));
        }
        Ok(t)
    }

    /// The file as messages show it.
    pub(crate) fn path(&self) -> &str {
        &self.path
    }

    /// The data rows, in file order.
    pub(crate) fn rows(&self) -> impl Iterator<Item = Row<'_>> {
        self.rows.iter().map(|(n, f)| Row { t: self, n: *n, f })
    }

    /// The columns named `names`, every value parsed.
    pub(crate) fn columns<T: std::str::FromStr>(
        &self,
        names: &[&str],
    ) -> Result<Vec<Vec<T>>, ExperimentError> {
        let at: Vec<usize> = names
            .iter()
            .map(|n| {
                self.header.iter().position(|h| h == n).ok_or_else(|| {
                    let rule = format!("has no column {n} (columns: {})", self.header.join(","));
                    file_error(Path::new(&self.path), rule)
                })
            })
            .collect::<Result<_, _>>()?;
        at.iter()
            .map(|&k| self.rows().map(|r| r.get(k)).collect())
            .collect()
    }
}

/// One data row of a [`Table`].
pub(crate) struct Row<'a> {
    t: &'a Table,
    /// Its line in the file.
    pub(crate) n: usize,
    /// Its fields, as many as the header's.
    pub(crate) f: &'a [String],
}

impl Row<'_> {
    /// Column `k` holds `value`, which breaks `rule`.
    pub(crate) fn bad(
        &self,
        k: usize,
        value: impl std::fmt::Display,
        rule: &str,
    ) -> ExperimentError {
        let field = format!("{} line {} {}", self.t.path, self.n, self.t.header[k]);
        invalid(&field, value, rule)
    }

    /// The whole row breaks `rule`.
    pub(crate) fn bad_line(&self, rule: &str) -> ExperimentError {
        invalid(
            &format!("{} line {}", self.t.path, self.n),
            self.f.join(","),
            rule,
        )
    }

    /// Column `k`, parsed.
    pub(crate) fn get<T: std::str::FromStr>(&self, k: usize) -> Result<T, ExperimentError> {
        (self.f[k].parse()).map_err(|_| self.bad(k, &self.f[k], "is not a valid value"))
    }

    /// Column `k`, a number that must be finite and not negative.
    pub(crate) fn finite(&self, k: usize) -> Result<f64, ExperimentError> {
        let x: f64 = self.get(k)?;
        // -0 is refused too: a run writes 0
        if x.is_finite() && x.is_sign_positive() {
            Ok(x)
        } else {
            let rule = "must be finite and not negative (a run writes 0, never -0)";
            Err(self.bad(k, &self.f[k], rule))
        }
    }
}
