//! A small reader for the numeric CSV files navrl writes (docs/FORMATS.md).
//!
//! The files are plain comma-separated numbers with a header and no quoting,
//! so a full CSV crate is not needed. What matters is the error: every bad
//! cell is reported with the file, the 1-based line and the column name, so
//! that a user can open the file at the right place.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A parsed CSV file: the header and the data rows with their line numbers.
#[derive(Debug)]
pub struct Table {
    /// The file, for messages.
    pub path: PathBuf,
    header: Vec<String>,
    rows: Vec<(usize, Vec<String>)>,
    /// Set when the last line had no newline and the wrong number of fields:
    /// a row being written while we read (a live run). It is dropped.
    pub torn_last_line: Option<usize>,
}

/// One data row, borrowed from a [`Table`], with typed accessors.
pub struct Row<'a> {
    path: &'a Path,
    line: usize,
    fields: &'a [String],
}

impl Table {
    /// Reads `path`; the header must contain every name in `required`.
    pub fn read(path: &Path, required: &[&str]) -> Result<Table> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io("reading", path, e))?;
        Self::parse(path, &text, required)
    }

    /// Parses `text` (read from `path`).
    pub fn parse(path: &Path, text: &str, required: &[&str]) -> Result<Table> {
        let bad = |line: usize, field: &str, message: String| Error::Invalid {
            path: path.to_path_buf(),
            line: Some(line),
            field: field.to_string(),
            message,
        };
        let mut lines = text.split('\n').enumerate().map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)));
        let header: Vec<String> = match lines.next() {
            Some((_, h)) if !h.trim().is_empty() => h.split(',').map(|s| s.trim().to_string()).collect(),
            _ => return Err(bad(1, "header", format!("empty file; expected the header `{}`", required.join(",")))),
        };
        for name in required {
            if !header.iter().any(|h| h == name) {
                return Err(bad(1, "header", format!("missing column `{name}`; expected `{}`", required.join(","))));
            }
        }
        let ends_with_newline = text.ends_with('\n');
        let all: Vec<(usize, &str)> = lines.filter(|(_, l)| !l.trim().is_empty()).collect();
        let mut rows = Vec::with_capacity(all.len());
        let mut torn_last_line = None;
        for (k, (line, raw)) in all.iter().enumerate() {
            let fields: Vec<String> = raw.split(',').map(|s| s.trim().to_string()).collect();
            if fields.len() != header.len() {
                if k + 1 == all.len() && !ends_with_newline {
                    torn_last_line = Some(*line);
                    break;
                }
                return Err(bad(*line, "row", format!("{} fields, but the header has {}", fields.len(), header.len())));
            }
            rows.push((*line, fields));
        }
        Ok(Table { path: path.to_path_buf(), header, rows, torn_last_line })
    }

    /// Index of column `name` (present: checked by [`Table::read`] when required).
    pub fn column(&self, name: &str) -> Result<usize> {
        self.header.iter().position(|h| h == name).ok_or_else(|| Error::Invalid {
            path: self.path.clone(),
            line: Some(1),
            field: "header".into(),
            message: format!("missing column `{name}`"),
        })
    }

    /// The data rows in file order.
    pub fn rows(&self) -> impl Iterator<Item = Row<'_>> {
        self.rows.iter().map(|(line, fields)| Row { path: &self.path, line: *line, fields })
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no data rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

impl Row<'_> {
    /// 1-based line of this row in the file.
    pub fn line(&self) -> usize {
        self.line
    }

    fn error(&self, name: &str, message: String) -> Error {
        Error::Invalid { path: self.path.to_path_buf(), line: Some(self.line), field: name.to_string(), message }
    }

    /// A finite number in column `col` (named `name`).
    pub fn f64(&self, col: usize, name: &str) -> Result<f64> {
        self.opt_f64(col, name)?.ok_or_else(|| self.error(name, "empty; expected a number".into()))
    }

    /// A finite number, or `None` for an empty cell.
    pub fn opt_f64(&self, col: usize, name: &str) -> Result<Option<f64>> {
        let cell = self.fields[col].as_str();
        if cell.is_empty() {
            return Ok(None);
        }
        match cell.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            Ok(_) => Err(self.error(name, format!("`{cell}` is not finite"))),
            Err(_) => Err(self.error(name, format!("expected a number, found `{cell}`"))),
        }
    }

    /// A non-negative integer.
    pub fn u64(&self, col: usize, name: &str) -> Result<u64> {
        let cell = self.fields[col].as_str();
        cell.parse::<u64>().map_err(|_| self.error(name, format!("expected a non-negative integer, found `{cell}`")))
    }

    /// A non-negative integer, or `None` for an empty cell.
    pub fn opt_u64(&self, col: usize, name: &str) -> Result<Option<u64>> {
        if self.fields[col].is_empty() {
            Ok(None)
        } else {
            self.u64(col, name).map(Some)
        }
    }

    /// A flag written as 0 or 1, or `None` for an empty cell.
    pub fn opt_flag(&self, col: usize, name: &str) -> Result<Option<bool>> {
        if self.fields[col].is_empty() {
            Ok(None)
        } else {
            self.flag(col, name).map(Some)
        }
    }

    /// A flag written as 0 or 1.
    pub fn flag(&self, col: usize, name: &str) -> Result<bool> {
        match self.fields[col].as_str() {
            "0" => Ok(false),
            "1" => Ok(true),
            other => Err(self.error(name, format!("expected 0 or 1, found `{other}`"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_line_and_column_name() {
        let p = Path::new("x.csv");
        let t = Table::parse(p, "a,b\n1,2\n3,oops\n", &["a", "b"]).unwrap();
        let b = t.column("b").unwrap();
        let errs: Vec<String> = t.rows().filter_map(|r| r.f64(b, "b").err()).map(|e| e.to_string()).collect();
        assert_eq!(errs, vec!["x.csv:3: field `b`: expected a number, found `oops`"]);
    }

    #[test]
    fn torn_last_line_is_dropped_but_torn_middle_is_an_error() {
        let p = Path::new("x.csv");
        let t = Table::parse(p, "a,b\n1,2\n3", &["a"]).unwrap();
        assert_eq!((t.len(), t.torn_last_line), (1, Some(3)));
        let e = Table::parse(p, "a,b\n1\n3,4\n", &["a"]).unwrap_err().to_string();
        assert_eq!(e, "x.csv:2: field `row`: 1 fields, but the header has 2");
        let e = Table::parse(p, "a\n1\n", &["a", "b"]).unwrap_err().to_string();
        assert!(e.starts_with("x.csv:1: field `header`: missing column `b`"), "{e}");
    }
}
