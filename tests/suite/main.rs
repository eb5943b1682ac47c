//! The integration tests, one binary: each file below is a module (its doc comment says what
//! it covers), `common` holds what they share (running the built `navrl`, fixtures).
//! `cargo test --release --test suite train_cli::` runs one file, as a filter on test paths.
//!
//! Two tests keep a binary of their own, since they measure the process they run in:
//! `tests/nn_alloc.rs` (a counting global allocator) and `tests/replay_memory.rs` (resident
//! memory).

mod common;

mod agent_ensemble;
mod agent_learning;
mod agent_mirror;
mod checkpoint_integrity;
mod cli_anywhere;
mod config_agent;
mod config_files;
mod config_reference;
mod env_cli;
mod env_config;
mod env_odometry;
mod env_sectors;
mod env_step;
mod env_trace;
mod eval_agent;
mod eval_select;
mod layers;
mod nn_checkpoint;
mod nn_golden;
mod nn_net;
mod onnx_export;
mod planner_baseline;
mod planner_cli;
mod planner_search;
mod render_agreement;
mod render_cli;
mod render_reference;
mod render_worlds;
mod replay_buffer;
mod replay_math;
mod report_figures;
mod report_inputs;
mod robust_corpus;
mod robust_inputs;
mod sim_physics;
mod sim_procedural;
mod sim_world;
mod sweep_cli;
mod train_cli;
mod train_nonfinite;
mod train_prune;
mod train_resume;
mod train_snapshots;

/// A file in tests/suite/ that no `mod` line above names would never be compiled: each is one.
#[test]
fn every_file_of_the_suite_is_a_module() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/suite");
    let main = std::fs::read_to_string(dir.join("main.rs")).unwrap();
    let mut files = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        let Some(module) = name.strip_suffix(".rs") else { panic!("tests/suite/{name}: only .rs files belong here") };
        if module != "main" {
            assert!(main.lines().any(|l| l == format!("mod {module};")), "tests/suite/{name} has no `mod {module};` in main.rs");
            files += 1;
        }
    }
    assert!(files >= 30, "only {files} files seen in {}", dir.display());
}
