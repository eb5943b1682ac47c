//! The commands as a user types them, from a folder that is not the source tree:
//! configs and worlds by name come from the binary (nothing else is there to find),
//! files on disk win over the shipped ones, and `list`, `show` and `completions` work.

use std::path::Path;

use crate::common::{navrl, navrl_stderr, navrl_stdout};

/// The only entries of `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

#[test]
fn train_eval_and_render_from_an_empty_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();

    let err = navrl_stderr(dir, &["train", "--config", "quick", "--session-episodes", "3"]);
    assert!(err.contains("training quick (rainbow, simple reward) on obstacles"), "{err}");
    let runs = dir.join("runs");
    let run = runs.join(&entries(&runs)[0]);
    let out = navrl_stdout(dir, &["train", "--resume", run.to_str().unwrap(), "--session-episodes", "1"]);
    assert!(out.contains("stopped quick: 4 episodes"), "the first session stopped after 3: {out}");
    // The run records the shipped config, and that survives resume (above) and eval reading it back.
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains("\nsource = \"embedded:quick\"\n"), "{config}");
    let out = navrl_stdout(dir, &["eval", "--checkpoint", run.to_str().unwrap(), "--world", "circuit", "--episodes", "2"]);
    assert!(out.starts_with("quick (rainbow, act greedy) on circuit, 2 episodes"), "{out}");

    let out = navrl_stdout(dir, &["eval", "--world", "circuit", "--episodes", "4", "--policy", "random"]);
    assert!(out.starts_with("random (random) on circuit, 4 episodes"), "{out}");
    assert!(runs.join("random/eval-circuit/eval.json").is_file());

    let out = navrl_stdout(dir, &["render", "--world", "obstacles", "--out", "x.png"]);
    assert!(out.contains("world obstacles start 0"), "{out}");
    assert!(image::open(dir.join("x.png")).is_ok());

    assert_eq!(entries(dir), ["runs", "x.png"], "nothing but the outputs was written");
}

#[test]
fn files_on_disk_win_over_the_shipped_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let shipped = navrl_stdout(dir, &["show", "config", "quick"]);
    assert!(shipped.starts_with("# config quick resolved from <embedded>/configs/quick.toml"), "{shipped}");
    assert!(!shipped.contains("source ="), "a starting point carries no source record:\n{shipped}");
    assert!(shipped.contains("initial_random_steps = 1000") && shipped.contains("rolling_window = 100"), "defaults filled in");

    // `show config` output is itself a config: saved under configs/, it is found by name and listed.
    std::fs::create_dir(dir.join("configs")).unwrap();
    std::fs::write(dir.join("configs/quick.toml"), shipped.replace("name = \"quick\"", "name = \"mine\"")).unwrap();
    let out = navrl_stdout(dir, &["show", "config", "quick.toml"]);
    assert!(out.starts_with("# config mine resolved from configs/quick.toml"), "{out}");
    let list = navrl_stdout(dir, &["list", "configs"]);
    assert!(list.lines().any(|l| l.contains("quick") && l.contains("configs/quick.toml (over the shipped one)")), "{list}");
    assert!(list.lines().any(|l| l.contains("simple_rainbow") && l.contains("shipped")), "{list}");

    // ./NAME.toml comes before ./configs/NAME.toml; a path is read as given.
    std::fs::write(dir.join("quick.toml"), shipped.replace("name = \"quick\"", "name = \"loose\"")).unwrap();
    assert!(navrl_stdout(dir, &["show", "config", "quick"]).starts_with("# config loose resolved from quick.toml"));
    assert!(navrl_stdout(dir, &["show", "config", "./configs/quick.toml"]).starts_with("# config mine resolved from ./configs/quick.toml"));

    // A world in ./worlds wins too, also where a config names it.
    let world = navrl_stdout(dir, &["show", "world", "obstacles"]);
    assert!(world.starts_with("# world obstacles: the file <embedded>/worlds/obstacles.toml as written"), "{world}");
    std::fs::create_dir(dir.join("worlds")).unwrap();
    let moved = world.replacen("[-2, -0.1, 0]", "[-1.5, -0.1, 0]", 1);
    assert_ne!(moved, world, "the first start of obstacles.toml moved");
    std::fs::write(dir.join("worlds/obstacles.toml"), moved).unwrap();
    let out = navrl_stdout(dir, &["render", "--world", "obstacles", "--out", "x.png"]);
    assert!(out.contains("pose (-1.500, -0.100, 0.0°)"), "{out}");
    let out = navrl_stdout(dir, &["train", "--config", "quick", "--session-episodes", "1", "--quiet"]);
    assert!(out.contains("stopped loose: 1 episodes"), "{out}");
    let run = dir.join("runs").join(&entries(&dir.join("runs"))[0]);
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    let recorded = format!("source = \"path:{}\"", dir.join("quick.toml").display());
    assert!(config.contains(&recorded), "{recorded} in:\n{config}");
}

#[test]
fn unknown_names_fail_with_the_shipped_list() {
    let tmp = tempfile::tempdir().unwrap();
    let out = navrl(tmp.path(), &["train", "--config", "simple_rainbw", "--session-episodes", "1"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("config `simple_rainbw` not found"), "{err}");
    assert!(err.contains("shipped configs: behaviour_d3qn,") && err.contains("simple_rainbow,"), "{err}");
    let out = navrl(tmp.path(), &["render", "--world", "circuits", "--out", "x.png"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("world `circuits` not found") && err.contains("navigation_eval"), "{err}");
    let out = navrl(tmp.path(), &["show", "config", "missing/quick.toml"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("(os error 2)").count(), 1, "the OS error once: {err}");
    assert!(err.contains("reading missing/quick.toml"), "{err}");
}

#[test]
fn a_broken_config_on_disk_names_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/quick.toml")).unwrap();
    std::fs::write(tmp.path().join("quick.toml"), text.replace("[agent]", "[agent]\ngamam = 0.9")).unwrap();
    let out = navrl(tmp.path(), &["show", "config", "quick"]);
    let err = String::from_utf8_lossy(&out.stderr);
    let line = text.lines().position(|l| l == "[agent]").unwrap() + 2;
    assert!(err.contains(&format!("quick.toml:{line}:1:")) && err.contains("gamam"), "{err}");
}

#[test]
fn lists_show_every_shipped_config_and_world_with_a_description() {
    let tmp = tempfile::tempdir().unwrap();
    let out = navrl_stdout(tmp.path(), &["list"]);
    for kind in ["configs", "worlds"] {
        for file in entries(&Path::new(env!("CARGO_MANIFEST_DIR")).join(kind)) {
            let name = file.strip_suffix(".toml").unwrap();
            let line = out.lines().find(|l| l.split_whitespace().next() == Some(name));
            let line = line.unwrap_or_else(|| panic!("{name} not listed:\n{out}"));
            assert!(line.split_whitespace().count() > 3, "{name} has a description: {line}");
        }
    }
    let worlds = navrl_stdout(tmp.path(), &["list", "worlds"]);
    assert!(worlds.starts_with("worlds (") && !worlds.contains("simple_rainbow"), "{worlds}");
    assert!(worlds.contains("Circuit evaluation world"), "{worlds}");
}

#[test]
fn completions_cover_the_subcommands_and_options() {
    let tmp = tempfile::tempdir().unwrap();
    for shell in ["bash", "zsh", "fish"] {
        let script = navrl_stdout(tmp.path(), &["completions", shell]);
        for word in ["train", "eval", "render", "list", "show", "completions", "--config", "--session-episodes"] {
            let bare = word.trim_start_matches('-');
            assert!(script.contains(word) || script.contains(bare), "{shell}: {word} missing");
        }
    }
    assert!(navrl_stdout(tmp.path(), &["completions", "bash"]).contains("complete -F _navrl"));
    assert!(!navrl(tmp.path(), &["completions", "tcsh"]).status.success());
}
