//! The bad-input corpus in `tests/corpus/` (configs and worlds, written by its `gen.py`):
//! every file is refused by every command that reads it with exit 2 and an error naming the
//! file (and the offending key's line where the file's header names a key): never a panic
//! (exit 101) or an abort (134). Damaged checkpoints are covered by `tests/suite/robust_inputs.rs`
//! and `tests/suite/checkpoint_integrity.rs`.

use std::path::{Path, PathBuf};

use crate::common::{navrl, stderr};

fn corpus(kind: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus").join(kind);
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect();
    files.sort();
    files
}

/// The header value `# NAME: value` of `text`, if any.
fn header<'a>(text: &'a str, name: &str) -> Option<&'a str> {
    text.lines().take_while(|l| l.starts_with('#')).find_map(|l| l.strip_prefix(&format!("# {name}: ")))
}

/// Runs navrl and checks a clean refusal of `file`; `located`: the error must open with the
/// file (and the key's line), else it refuses an option's consequence (a map too big).
fn refused(dir: &Path, file: &Path, args: &[&str], located: bool) {
    let text = std::fs::read_to_string(file).unwrap();
    let out = navrl(dir, args);
    let err = stderr(&out);
    let name = file.file_name().unwrap().to_string_lossy();
    assert_eq!(out.status.code(), Some(2), "{name}, {args:?}: expected exit 2, got {:?}: {err}", out.status.code());
    assert!(!err.contains("panicked") && !err.contains("memory allocation"), "{name}, {args:?}: {err}");
    if !located {
        assert!(err.starts_with("error: ") && err.contains("would need about"), "{name}, {args:?}: {err}");
        return;
    }
    let path = file.display().to_string();
    assert!(err.starts_with(&format!("error: {path}")), "{name}, {args:?}: the error should open with the file: {err}");
    let key = header(&text, "key").unwrap_or_else(|| panic!("{name}: no `# key:` header"));
    if key != "-" {
        // The first non-header line that holds the key (a key name, or a literal such as a start).
        let line = text
            .lines()
            .enumerate()
            .skip_while(|(_, l)| l.starts_with('#'))
            .find(|(_, l)| l.trim_start().starts_with(key) || (key.starts_with('[') && l.contains(key)))
            .map(|(i, _)| i + 1)
            .unwrap_or_else(|| panic!("{name}: key `{key}` not in the file"));
        assert!(err.starts_with(&format!("error: {path}:{line}")), "{name}, {args:?}: expected line {line} (`{key}`): {err}");
    }
}

#[test]
fn every_bad_config_is_refused_with_its_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let files = corpus("configs");
    assert!(files.len() >= 50, "corpus: {} configs", files.len());
    for f in &files {
        let path = f.to_str().unwrap();
        refused(tmp.path(), f, &["train", "--config", path, "--quiet", "--out", "never"], true);
        refused(tmp.path(), f, &["show", "config", path], true);
        assert!(!tmp.path().join("never").exists(), "{path}: refused, yet a run was started");
    }
}

#[test]
fn every_bad_world_is_refused_with_its_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let files = corpus("worlds");
    assert!(files.len() >= 30, "corpus: {} worlds", files.len());
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let path = f.to_str().unwrap();
        let commands = header(&text, "commands").unwrap_or("map plan eval");
        for c in commands.split_whitespace() {
            let args: Vec<&str> = match c {
                "map" => vec!["render", "--world", path, "--out", "d.png", "--map", "m.png"],
                "plan" => vec!["plan", "--world", path],
                "eval" => vec!["eval", "--world", path, "--policy", "random", "--episodes", "1", "--out", "e"],
                other => panic!("{path}: unknown command `{other}` in its header"),
            };
            let located = !header(&text, "unlocated").is_some_and(|u| u.split_whitespace().any(|x| x == c));
            refused(tmp.path(), f, &args, located);
        }
        assert!(!tmp.path().join("d.png").exists() && !tmp.path().join("e").exists(), "{path}: refused, yet something was written");
    }
}

/// Every `key = value` line of every shipped config and world, its value replaced by each of
/// a set of hostile values, parsed in-process: an `Ok` or an `Err`, never a panic.
#[test]
fn hostile_values_in_every_shipped_key_never_panic() {
    const HOSTILE: [&str; 14] = [
        "-1",
        "0",
        "1e39",
        "-1e39",
        "nan",
        "inf",
        "-inf",
        "\"x\"",
        "[]",
        "[1e30, 1e30, 1e30]",
        "18446744073709551615",
        "true",
        "{}",
        "0.0000001",
    ];
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut cases = 0;
    for (dir, is_world) in [("configs", false), ("worlds", true)] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            let text = std::fs::read_to_string(&path).unwrap();
            for (i, line) in text.lines().enumerate() {
                let Some((key, _)) = line.split_once(" = ") else { continue };
                if key.starts_with('#') || key.contains(' ') {
                    continue;
                }
                for v in HOSTILE {
                    let mut lines: Vec<String> = text.lines().map(String::from).collect();
                    lines[i] = format!("{key} = {v}");
                    let mutated = lines.join("\n");
                    let p = path.clone();
                    let result = std::panic::catch_unwind(move || {
                        if is_world {
                            navrl::sim::World::parse(&p, &mutated).map(|_| ()).map_err(|e| e.to_string())
                        } else {
                            navrl::config::Config::parse(&p, &mutated).map(|_| ()).map_err(|e| e.to_string())
                        }
                    });
                    assert!(result.is_ok(), "{}: line {} `{key} = {v}` panicked", path.display(), i + 1);
                    if let Ok(Err(e)) = result {
                        assert!(
                            e.contains(&path.display().to_string()),
                            "{}: `{key} = {v}`: the error does not name the file: {e}",
                            path.display()
                        );
                    }
                    cases += 1;
                }
            }
        }
    }
    assert!(cases > 1000, "only {cases} mutations");
}
