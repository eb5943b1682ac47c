//! What every TOML reader in navrl shares (worlds and agent configs alike): parse errors that
//! carry the file, line and column, and validation errors that point at the line of the
//! offending key. A leaf: it imports only `error`, so `sim`, `env`, `planner` and `config` can
//! all use it.

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::error::{Error, Result};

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
    let segments: Vec<&str> = field.split('.').map(|s| s.split('[').next().unwrap_or(s)).filter(|s| !s.is_empty()).collect();
    let key = *segments.last()?;
    let mut table = String::new();
    let mut fallback = None;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('[') {
            table = line.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            if !segments.is_empty() && table.rsplit('.').next() == Some(key) {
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

/// The value of the dotted key `field` as written in TOML `text` (`1e39` for `lr = 1e39 # x`),
/// to quote in messages; `None` when the key is not written.
pub fn written(text: &str, field: &str) -> Option<String> {
    let line = text.lines().nth(locate_key(text, field)? - 1)?;
    let value = line.split_once('=')?.1;
    let value = value.split_once('#').map_or(value, |(v, _)| v);
    Some(value.trim().to_string())
}

/// An [`Error::Invalid`] for `field` of the file at `path` whose text is `text`.
pub fn invalid(path: &Path, text: &str, field: &str, message: impl Into<String>) -> Error {
    Error::Invalid { path: path.to_path_buf(), line: locate_key(text, field), field: field.to_string(), message: message.into() }
}
