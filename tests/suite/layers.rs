//! Dependencies between navrl's modules flow one way: each module imports only modules
//! lower in the order below (docs/ARCHITECTURE.md). Doc comments may name any module.

use std::path::Path;

/// The modules, lowest first.
#[rustfmt::skip]
const ORDER: &[&str] = &[
    "error", "fsutil", "resources", "tomlfile", "shipped", "tensor", "checkpoint", "sim", "planner", "render", "env", "nn", "replay",
    "config", "agent", "episodes", "eval", "export", "report", "train", "sweep", "cli",
];

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn every_import_points_down_the_documented_order() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut violations = Vec::new();
    let mut seen_modules = std::collections::BTreeSet::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let first = rel.components().next().unwrap().as_os_str().to_string_lossy().trim_end_matches(".rs").to_string();
        if first == "lib" || first == "main" {
            continue;
        }
        let rank = ORDER.iter().position(|m| *m == first).unwrap_or_else(|| panic!("module `{first}` ({}) is not in ORDER", rel.display()));
        seen_modules.insert(first.clone());
        for (n, line) in std::fs::read_to_string(f).unwrap().lines().enumerate() {
            let code = line.trim_start();
            if code.starts_with("//") {
                continue;
            }
            let code = code.split(" // ").next().unwrap();
            for (i, _) in code.match_indices("crate::") {
                let name: String =
                    code[i + 7..].chars().take_while(|c| c.is_ascii_lowercase() || *c == '_' || c.is_ascii_digit()).collect();
                if name == first || name.is_empty() {
                    continue;
                }
                match ORDER.iter().position(|m| *m == name) {
                    Some(r) if r < rank => {}
                    Some(_) => violations.push(format!("{}:{}: `{first}` imports `{name}`, which is not below it", rel.display(), n + 1)),
                    None => {} // a re-exported item (crate::Result, crate::Error)
                }
            }
        }
    }
    assert!(
        violations.is_empty(),
        "imports against the documented order (tests/suite/layers.rs ORDER, docs/ARCHITECTURE.md):\n{}",
        violations.join("\n")
    );
    assert!(seen_modules.len() >= 18, "the check saw only {seen_modules:?}");
}
