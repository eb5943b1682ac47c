//! The library's one error type.
//!
//! Every variant names the operation and the file, line, field or shape
//! involved, so that a user can fix the input without reading the code.

use std::path::PathBuf;

/// Result with the library's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// Everything that can go wrong in the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed.
    ///
    /// The OS error is part of the message and deliberately not a `source()`:
    /// a chain printer (`{:#}` of anyhow) would print it twice otherwise.
    #[error("{op} {path}: {error}")]
    Io {
        /// What was being done ("reading", "writing", "renaming").
        op: &'static str,
        /// The file involved.
        path: PathBuf,
        /// The OS error.
        error: std::io::Error,
    },

    /// A TOML file (config or world) could not be parsed: syntax, types or unknown keys.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What was found and what was expected.
        message: String,
    },

    /// A parsed file has a value that is out of range or inconsistent.
    #[error("{path}{}: field `{field}`: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line of the offending key, when it could be located.
        line: Option<usize>,
        /// Dotted path of the field, or the entity (e.g. `starts[3]`, `obstacles.table`).
        field: String,
        /// What is wrong and what was expected.
        message: String,
    },

    /// Tensor shapes do not fit an operation.
    #[error("{op}: shape mismatch: {message}")]
    Shape {
        /// The operation (e.g. "conv2d forward").
        op: &'static str,
        /// The shapes involved and what was expected.
        message: String,
    },

    /// A checkpoint or weights file is missing a tensor, or has a wrong name, shape or dtype.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },

    /// The renderer could not be created or failed.
    #[error("renderer: {0}")]
    Render(String),

    /// A NaN or infinity appeared where only finite numbers are allowed.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where it appeared (e.g. "priority of replay slot 17", "loss at learner step 1200").
        what: String,
    },

    /// An argument to a library function is out of its domain.
    #[error("{0}")]
    Argument(String),

    // --- report (helper `report`) ---
    /// Drawing or encoding a figure failed.
    #[error("drawing figure {path}: {message}")]
    Plot {
        /// The figure file being produced.
        path: PathBuf,
        /// What the plotting backend or encoder reported.
        message: String,
    },
}

impl Error {
    /// An [`Error::Io`] for `path`.
    pub fn io(op: &'static str, path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        Error::Io { op, path: path.into(), error }
    }
}

/// How the record `found` (read from a file) differs from `expected`, field by field, for a
/// person, in field-name order: "`hidden` is 512 in the file, 16 here; `width` is 80 in the file, 36 here"
/// (instead of two Debug dumps to compare by eye).
pub fn differences<T: serde::Serialize>(found: &T, expected: &T) -> String {
    let (Ok(serde_json::Value::Object(f)), Ok(serde_json::Value::Object(e))) =
        (serde_json::to_value(found), serde_json::to_value(expected))
    else {
        return "the records differ".into();
    };
    let show = |v: Option<&serde_json::Value>| v.map_or("absent".to_string(), |v| v.to_string().trim_matches('"').to_string());
    let keys: std::collections::BTreeSet<&String> = f.keys().chain(e.keys()).collect();
    let parts: Vec<String> = keys
        .into_iter()
        .filter(|k| f.get(*k) != e.get(*k))
        .map(|k| format!("`{k}` is {} in the file, {} here", show(f.get(k)), show(e.get(k))))
        .collect();
    if parts.is_empty() {
        "the records differ".into()
    } else {
        parts.join("; ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_name_each_field_without_debug_output() {
        #[derive(serde::Serialize)]
        struct Net {
            algo: &'static str,
            width: usize,
            hidden: usize,
        }
        let text = differences(&Net { algo: "d3qn", width: 80, hidden: 512 }, &Net { algo: "d3qn", width: 36, hidden: 16 });
        assert_eq!(text, "`hidden` is 512 in the file, 16 here; `width` is 80 in the file, 36 here");
    }

    #[test]
    fn io_error_names_the_os_error_once_in_a_chain() {
        let os = std::io::Error::from(std::io::ErrorKind::NotFound);
        let os_text = os.to_string();
        let err = anyhow::Error::from(Error::io("reading", "x.toml", os));
        let text = format!("{err:#}");
        assert!(text.starts_with("reading x.toml: "), "{text}");
        assert_eq!(text.matches(&os_text).count(), 1, "{text}");
    }
}
