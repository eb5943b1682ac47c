//! Configuration files: TOML parsed into raw serde structs, then resolved.
//!
//! This module holds what every TOML reader in navrl shares (worlds and agent
//! configs alike): parse errors that carry the file, line and column, and
//! validation errors that point at the line of the offending key.

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::error::{Error, Result};

/// Reads `path` and parses it as TOML into `T`; returns the value and the text
/// (kept so that later validation errors can name the line of a field).
pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<(T, String)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io("reading", path, e))?;
    let value = parse_toml(path, &text)?;
    Ok((value, text))
}

/// Parses TOML `text` (from `path`, for messages) into `T`.
///
/// Syntax errors, wrong types and unknown keys (with `deny_unknown_fields`)
/// all become [`Error::Parse`] with a 1-based line and column.
pub fn parse_toml<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T> {
    toml::from_str(text).map_err(|e| {
        let offset = e.span().map(|s| s.start).unwrap_or(0);
        let (line, column) = line_column(text, offset);
        Error::Parse { path: path.to_path_buf(), line, column, message: e.message().trim().to_string() }
    })
}

/// 1-based (line, column) of byte `offset` in `text`.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Best-effort 1-based line of the dotted key `field` (e.g. `agent.gamma`,
/// `obstacles.table.size`) in TOML `text`.
///
/// Looks for the last path segment as a key, preferring a match inside a table
/// header that names the earlier segments. Array indices (`starts[3]`) are
/// ignored. Returns `None` when the key is not written in the file (a default).
pub fn locate_key(text: &str, field: &str) -> Option<usize> {
    let segments: Vec<&str> =
        field.split('.').map(|s| s.split('[').next().unwrap_or(s)).filter(|s| !s.is_empty()).collect();
    let key = *segments.last()?;
    let mut table = String::new();
    let mut fallback = None;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('[') {
            table = line.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            if segments.len() >= 1 && table.rsplit('.').next() == Some(key) {
                fallback.get_or_insert(i + 1);
            }
            continue;
        }
        let Some((lhs, _)) = line.split_once('=') else { continue };
        if lhs.trim().trim_matches('"') != key {
            continue;
        }
        let parents = &segments[..segments.len() - 1];
        if parents.iter().all(|p| table.split('.').any(|t| t == *p)) {
            return Some(i + 1);
        }
        fallback.get_or_insert(i + 1);
    }
    fallback
}

/// An [`Error::Invalid`] for `field` of the file at `path` whose text is `text`.
pub fn invalid(path: &Path, text: &str, field: &str, message: impl Into<String>) -> Error {
    Error::Invalid {
        path: path.to_path_buf(),
        line: locate_key(text, field),
        field: field.to_string(),
        message: message.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Raw {
        agent: RawAgent,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct RawAgent {
        gamma: f64,
    }

    #[test]
    fn unknown_key_names_line_and_column() {
        let text = "[agent]\ngamma = 0.99\ngamam = 1.0\n";
        let err = parse_toml::<Raw>(Path::new("x.toml"), text).unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with("x.toml:3:1:"), "{msg}");
        assert!(msg.contains("gamam"), "{msg}");
    }

    #[test]
    fn wrong_type_names_line() {
        let text = "[agent]\n\ngamma = \"high\"\n";
        let err = parse_toml::<Raw>(Path::new("c.toml"), text).unwrap_err();
        assert!(err.to_string().starts_with("c.toml:3:"), "{err}");
    }

    #[test]
    fn locate_prefers_key_in_named_table() {
        let text = "[env]\ngamma = 1\n[agent]\nlr = 2\ngamma = 3\n";
        assert_eq!(locate_key(text, "agent.gamma"), Some(5));
        assert_eq!(locate_key(text, "env.gamma"), Some(2));
        assert_eq!(locate_key(text, "agent.tau"), None);
        let err = invalid(Path::new("a.toml"), text, "agent.gamma", "must lie in (0, 1]");
        assert_eq!(err.to_string(), "a.toml:5: field `agent.gamma`: must lie in (0, 1]");
    }

    #[test]
    fn line_column_counts_from_one() {
        assert_eq!(line_column("ab\ncd", 0), (1, 1));
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
    }
}
