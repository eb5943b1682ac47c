//! docs/CONFIG.md lists exactly the keys the config parser accepts, table by table, and the
//! defaults it states for plain values are the ones the parser fills in.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use navrl::config::Config;

const MINIMAL: &str = "[env]\nworld = \"obstacles\"\nreward = \"simple\"\n[agent]\nalgo = \"rainbow\"\n[train]\nenv_steps = 10\n";

/// The keys the parser accepts in `table` ("" = top level): serde's unknown-field error lists them.
fn accepted(table: &str) -> BTreeSet<String> {
    let text = if table.is_empty() {
        format!("zzz_unknown = 1\n{MINIMAL}")
    } else {
        MINIMAL.replace(&format!("[{table}]\n"), &format!("[{table}]\nzzz_unknown = 1\n"))
    };
    let e = Config::parse(Path::new("probe.toml"), &text).unwrap_err().to_string();
    let list = e.split("expected one of ").nth(1).unwrap_or_else(|| panic!("no key list in: {e}"));
    list.split(", ").map(|k| k.trim().trim_matches('`').to_string()).collect()
}

/// `key -> default cell` of each table in docs/CONFIG.md, by section heading.
fn documented() -> BTreeMap<String, BTreeMap<String, String>> {
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/CONFIG.md")).unwrap();
    let mut out: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let mut section = None;
    for line in doc.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            section = if h.starts_with("Top level") {
                Some(String::new())
            } else {
                h.split('`').nth(1).map(|t| t.trim_matches(|c| c == '[' || c == ']').to_string())
            };
            continue;
        }
        let (Some(s), Some(row)) = (&section, line.strip_prefix("| `")) else { continue };
        let cells: Vec<&str> = row.split(" | ").collect();
        let key = cells[0].trim_end_matches('`').to_string();
        let prev = out.entry(s.clone()).or_default().insert(key.clone(), cells[1].trim().to_string());
        assert!(prev.is_none(), "docs/CONFIG.md lists `{key}` twice in [{s}]");
    }
    out
}

#[test]
fn every_accepted_key_is_documented_and_every_documented_key_is_accepted() {
    let doc = documented();
    for table in ["", "env", "agent", "train"] {
        let mut parser = accepted(table);
        if table.is_empty() {
            for t in ["env", "agent", "train"] {
                assert!(parser.remove(t), "the top level accepts [{t}]");
            }
        }
        let listed: BTreeSet<String> = doc.get(table).map(|m| m.keys().cloned().collect()).unwrap_or_default();
        let missing: Vec<_> = parser.difference(&listed).collect();
        let extra: Vec<_> = listed.difference(&parser).collect();
        assert!(missing.is_empty(), "[{table}]: accepted by the parser, missing from docs/CONFIG.md: {missing:?}");
        assert!(extra.is_empty(), "[{table}]: in docs/CONFIG.md, refused by the parser: {extra:?}");
    }
}

#[test]
fn plain_documented_defaults_are_the_parsers() {
    let resolve =
        |text: &str| -> toml::Table { Config::parse(Path::new("minimal.toml"), text).unwrap().to_toml().unwrap().parse().unwrap() };
    // A run's copy holds only its algorithm's keys: ε's schedule comes from a D3QN's.
    let mut resolved = resolve(MINIMAL);
    let d3qn = resolve(&MINIMAL.replace("rainbow", "d3qn"));
    for (key, value) in d3qn["agent"].as_table().unwrap() {
        if key.starts_with("epsilon") {
            resolved.get_mut("agent").and_then(|t| t.as_table_mut()).unwrap().insert(key.clone(), value.clone());
        }
    }
    let mut checked = 0;
    for (table, rows) in documented() {
        let Some(values) = resolved.get(&table).and_then(|v| v.as_table()) else { continue };
        for (key, cell) in rows {
            // Plain cells only: a number (spaces as thousands separators), a bool, or a `string`.
            let plain = cell.replace([' ', '\u{202f}'], "").replace('−', "-");
            let want: toml::Value = if let Some(s) = plain.strip_prefix('`').and_then(|s| s.strip_suffix('`')) {
                toml::Value::String(s.to_string())
            } else if let Ok(v) = format!("x = {plain}").parse::<toml::Table>() {
                v["x"].clone()
            } else {
                continue;
            };
            let got = values.get(&key).unwrap_or_else(|| panic!("[{table}] {key}: documented default {cell}, not in the resolved config"));
            let same = match (&want, got) {
                (toml::Value::Integer(a), toml::Value::Float(b)) => (*a as f64 - b).abs() <= 1e-9 * b.abs().max(1.0),
                (toml::Value::Float(a), toml::Value::Float(b)) => (a - b).abs() <= 1e-6 * b.abs().max(1e-12),
                (a, b) => a == b,
            };
            assert!(same, "[{table}] {key}: docs/CONFIG.md says {cell}, the parser fills in {got}");
            checked += 1;
        }
    }
    assert!(checked >= 30, "only {checked} plain defaults compared");
}
