//! Checkpoints check themselves (issue 15): a flipped byte or a NaN weight is refused on
//! load with an error naming the file, and a corrupt `latest` with an intact `previous`
//! resumes from `previous` with a warning.

use navrl::nn::checkpoint::{load_weights, save_weights};
use navrl::nn::params::{ParamKind, ParamLayout};
use navrl::train::{self, TrainOptions};

use crate::common::{flip_a_byte, tiny_resumable, train_opts};

#[test]
fn a_flipped_byte_in_the_weights_is_refused_by_eval_and_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    train::train(&tiny_resumable(tmp.path()), &train_opts(run.clone(), Some(1))).unwrap();
    let latest = run.join("checkpoints/latest");
    assert!(latest.join("manifest.json").is_file());
    navrl::eval::load_checkpoint(&run, "obstacles_eval").expect("an intact checkpoint loads");

    flip_a_byte(&latest.join("agent/learner/online.safetensors"));
    for target in [&run, &latest] {
        let err = navrl::eval::load_checkpoint(target, "obstacles_eval").expect_err("corrupt weights refused").to_string();
        assert!(err.contains("online.safetensors") && err.contains("corrupted"), "{err}");
    }
    let err = train::resume(&run, &train_opts(run.clone(), Some(1))).unwrap_err().to_string();
    assert!(err.contains("online.safetensors") && err.contains("corrupted"), "{err}");
}

#[test]
fn non_finite_weights_are_refused_naming_the_tensor() {
    let tmp = tempfile::tempdir().unwrap();
    let mut layout = ParamLayout::default();
    layout.push("conv1.weight".into(), vec![2, 3], ParamKind::Uniform { bound: 1.0 });
    layout.push("conv1.bias".into(), vec![2], ParamKind::Uniform { bound: 1.0 });
    let path = tmp.path().join("online.safetensors");
    let mut params = vec![0.5f32; layout.total];
    save_weights(&path, &layout, &params).unwrap();
    load_weights(&path, &layout, &mut params).expect("finite weights load");
    params[7] = f32::NAN;
    save_weights(&path, &layout, &params).unwrap();
    let err = load_weights(&path, &layout, &mut params).unwrap_err().to_string();
    assert!(err.contains("online.safetensors") && err.contains("`conv1.bias`") && err.contains("non-finite"), "{err}");
}

#[test]
fn a_corrupt_latest_falls_back_to_an_intact_previous_with_a_warning() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    train::train(&tiny_resumable(tmp.path()), &train_opts(run.clone(), Some(1))).unwrap();
    train::resume(&run, &train_opts(run.clone(), Some(1))).unwrap();
    flip_a_byte(&run.join("checkpoints/latest/agent/learner/target.safetensors"));

    let loaded = navrl::eval::load_checkpoint(&run, "obstacles_eval").unwrap();
    assert!(loaded.checkpoint.ends_with("checkpoints/previous"), "{}", loaded.checkpoint.display());
    let warning = loaded.warning.expect("a warning");
    assert!(warning.contains("target.safetensors") && warning.contains("previous"), "{warning}");

    let resumed = train::resume(&run, &train_opts(run.clone(), Some(1))).unwrap();
    assert_eq!(resumed.summary.episodes, 2, "resumed from previous (1 episode) and played 1 more");
    assert!(resumed.warnings.iter().any(|w| w.contains("target.safetensors") && w.contains("corrupted")), "{:?}", resumed.warnings);
    // The corrupt one is set aside, so the new checkpoint did not rotate it over the good previous.
    let ckpts = run.join("checkpoints");
    assert!(ckpts.join("corrupt-latest/loop.json").is_file());
    let previous: serde_json::Value = serde_json::from_slice(&std::fs::read(ckpts.join("previous/loop.json")).unwrap()).unwrap();
    assert_eq!(previous["episodes"], 1, "previous is still the intact checkpoint");
    train::checkpoint::verify_checkpoint(&ckpts.join("latest")).unwrap();
    train::checkpoint::verify_checkpoint(&ckpts.join("previous")).unwrap();
}

/// A `tmp-<pid>` of a process that cannot exist (above Linux's largest pid, 2^22).
const DEAD_TMP: &str = "checkpoints/tmp-4194305";

#[test]
fn unfinished_checkpoints_of_dead_sessions_are_removed_on_start_and_on_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    std::fs::create_dir_all(run.join(DEAD_TMP).join("agent")).unwrap();
    std::fs::write(run.join(DEAD_TMP).join("agent/junk"), b"25 MB once").unwrap();
    let first = train::train(&tiny_resumable(tmp.path()), &train_opts(run.clone(), Some(1))).unwrap();
    assert!(!run.join(DEAD_TMP).exists(), "removed on start");
    assert!(first.warnings.iter().any(|w| w.contains("tmp-4194305")), "{:?}", first.warnings);

    std::fs::create_dir_all(run.join(DEAD_TMP)).unwrap();
    let resumed = train::resume(&run, &train_opts(run.clone(), Some(1))).unwrap();
    assert!(!run.join(DEAD_TMP).exists(), "removed on resume");
    assert!(resumed.warnings.iter().any(|w| w.contains("tmp-4194305")), "{:?}", resumed.warnings);
    assert!(run.join("checkpoints/latest/manifest.json").is_file());
}

#[test]
fn a_network_mismatch_names_the_fields_that_differ() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    train::train(&tiny_resumable(tmp.path()), &train_opts(run.clone(), Some(1))).unwrap();
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    std::fs::write(run.join("config.toml"), config.replace("hidden = 16", "hidden = 24")).unwrap();
    let err = navrl::eval::load_checkpoint(&run, "obstacles_eval").expect_err("a mismatch").to_string();
    assert!(err.contains("learner.json") && err.contains("`hidden` is 16 in the file, 24 here"), "{err}");
    assert!(!err.contains("QNetConfig") && !err.contains("D3qn") && !err.contains("Rainbow"), "{err}");
}

#[test]
fn resume_refuses_an_edited_config_unless_allowed_listing_the_edits() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    train::train(&tiny_resumable(tmp.path()), &train_opts(run.clone(), Some(1))).unwrap();
    let path = run.join("config.toml");
    let config = std::fs::read_to_string(&path).unwrap();
    let lr = config.lines().find(|l| l.starts_with("lr = ")).unwrap().to_string();
    std::fs::write(&path, config.replace(&lr, "lr = 0.125")).unwrap();

    let err = train::resume(&run, &train_opts(run.clone(), Some(1))).unwrap_err().to_string();
    assert!(err.contains("was edited") && err.contains("agent.lr = 0.125, was ") && err.contains("--allow-config-change"), "{err}");
    assert!(!err.contains("agent.hidden"), "only the edited key is listed: {err}");

    let allowed = TrainOptions { allow_config_change: true, ..train_opts(run.clone(), Some(1)) };
    let resumed = train::resume(&run, &allowed).unwrap();
    assert_eq!(resumed.summary.episodes, 2);
    assert!(resumed.warnings.iter().any(|w| w.contains("agent.lr = 0.125")), "{:?}", resumed.warnings);
    // The next checkpoint records the edited config: resuming again needs no flag.
    train::resume(&run, &train_opts(run.clone(), Some(1))).unwrap();
}
