//! Bad inputs to `navrl report` give errors naming the file and line, and the
//! CLI runs end to end in a temporary directory. All inputs here are tiny
//! SYNTHETIC files written by the tests.

use std::path::{Path, PathBuf};

use navrl::report::write_report;

use crate::common::{navrl, navrl_stdout, stderr};

const HEADER: &str = "episode,env_steps,return,length,collided,goal_reached,mean_loss,exploration,wall_time_s,steps_per_s\n";

fn run_dir(root: &Path, name: &str, csv: &str) -> PathBuf {
    let dir = root.join(name);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("episodes.csv"), csv).unwrap();
    std::fs::write(dir.join("summary.json"), r#"{"config": "quick", "algo": "d3qn", "reward": "simple", "world": "obstacles", "seed": 3}"#)
        .unwrap();
    dir
}

fn good_csv() -> String {
    let mut s = HEADER.to_string();
    for i in 0..120 {
        s += &format!(
            "{i},{},{},{},{},0,{},0.5,{},100.0\n",
            (i + 1) * 50,
            -5.0 + i as f64 * 0.1,
            50,
            i % 2,
            if i < 10 { "".into() } else { format!("{:.3}", 1.0 / (i as f64)) },
            i
        );
    }
    s
}

fn err(runs: &[PathBuf], evals: &[PathBuf], out: &Path) -> String {
    write_report(runs, evals, out).unwrap_err().to_string()
}

#[test]
fn missing_episodes_csv_names_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    std::fs::create_dir_all(&dir).unwrap();
    let e = err(std::slice::from_ref(&dir), &[], &tmp.path().join("out"));
    assert!(e.contains(&dir.join("episodes.csv").display().to_string()) && e.starts_with("reading"), "{e}");
    let e = err(&[tmp.path().join("nope")], &[], &tmp.path().join("out"));
    assert!(e.contains("nope") && e.contains("does not exist"), "{e}");
}

#[test]
fn malformed_rows_name_file_line_and_column() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let cases = [
        (format!("{HEADER}0,10,1.0,10,0,0,,0.5,1,10\n1,20,abc,10,0,0,,0.5,1,10\n"), ":3: field `return`: expected a number, found `abc`"),
        (format!("{HEADER}0,10,1.0,10,2,0,,0.5,1,10\n"), ":2: field `collided`: expected 0 or 1, found `2`"),
        (format!("{HEADER}0,10,1.0,10,0,0,,0.5\n1,20,1.0,10,0,0,,0.5,1,10\n"), ":2: field `row`: 8 fields, but the header has 10"),
        (format!("{HEADER}0,10,1.0,10,0,0,,0.5,1,10\n5,20,1.0,10,0,0,,0.5,1,10\n"), ":3: field `episode`: expected episode 1, found 5"),
        (format!("{HEADER}0,10,NaN,10,0,0,,0.5,1,10\n"), ":2: field `return`: `NaN` is not finite"),
        ("episode,env_steps\n0,1\n".to_string(), ":1: field `header`: missing column `return`"),
        (String::new(), ":1: field `header`: empty file"),
    ];
    for (k, (csv, want)) in cases.iter().enumerate() {
        let dir = run_dir(tmp.path(), &format!("r{k}"), csv);
        let e = err(std::slice::from_ref(&dir), &[], &out);
        let path = dir.join("episodes.csv").display().to_string();
        assert!(e.starts_with(&path) && e.contains(want), "case {k}: {e}\nwanted {path}{want}");
    }
}

#[test]
fn bad_eval_and_trajectory_files_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let json = tmp.path().join("eval.json");
    let e = err(&[], std::slice::from_ref(&json), &out);
    assert!(e.contains(&json.display().to_string()), "{e}");
    std::fs::write(&json, "{\n  \"agent\": \"a\",\n  \"policy\": 3\n}").unwrap();
    let e = err(&[], std::slice::from_ref(&json), &out);
    assert!(e.starts_with(&format!("{}:3:", json.display())), "JSON error with line: {e}");
    let eval = r#"{"agent": "a", "policy": "rainbow", "world": "w", "episodes": 2, "collision_pct": 150.0,
                  "goal_pct": 0.0, "avg_steps": 3.0}"#;
    std::fs::write(&json, eval).unwrap();
    let e = err(&[], std::slice::from_ref(&json), &out);
    assert!(e.contains("field `collision_pct`: 150 is not a percentage"), "{e}");
    let eval = eval.replace("150.0", "50.0").replace("3.0}", "3.0, \"trajectories_csv\": \"t.csv\"}");
    std::fs::write(&json, eval).unwrap();
    // A missing trajectories file (committed results keep only eval.json) is named in a note.
    let s = write_report(&[], std::slice::from_ref(&json), &out).unwrap();
    assert!(
        s.notes.iter().any(|n| n.contains(&tmp.path().join("t.csv").display().to_string())),
        "missing trajectories named: {:?}",
        s.notes
    );
    let header = "episode,step,x,y,yaw,action,collided,goal_reached,goal_x,goal_y\n";
    std::fs::write(tmp.path().join("t.csv"), format!("{header}0,0,0,0,0,,0,0,,\n0,2,1,0,0,3,0,0,,\n")).unwrap();
    let e = err(&[], std::slice::from_ref(&json), &out);
    assert!(e.contains("t.csv:3: field `step`: expected step 1 of episode 0, found 2"), "{e}");
    std::fs::write(tmp.path().join("t.csv"), format!("{header}0,0,0,0,0,,0,0,,\n0,1,1,0,0,3,0,0,,\n")).unwrap();
    let s = write_report(&[], std::slice::from_ref(&json), &out).unwrap();
    assert!(s.notes.iter().any(|n| n.contains("map of `w` drawn without obstacles")), "{:?}", s.notes);
}

#[test]
fn no_inputs_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    assert!(err(&[], &[], tmp.path()).contains("no run directories"));
}

#[test]
fn cli_writes_the_report_into_the_run_and_fails_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = run_dir(tmp.path(), "quick-20261213T000000", &good_csv());
    let stdout = navrl_stdout(tmp.path(), &[Path::new("report"), &dir]);
    let md = dir.join("figures").join("report.md");
    assert!(stdout.contains(&md.display().to_string()), "{stdout}");
    let text = std::fs::read_to_string(&md).unwrap();
    assert!(text.contains("![Loss Comparison](train_loss.png)"), "{text}");
    assert!(dir.join("figures/train_collision.svg").is_file());

    std::fs::write(dir.join("episodes.csv"), format!("{HEADER}0,1,x,1,0,0,,1,1,1\n")).unwrap();
    let o = navrl(tmp.path(), &[Path::new("report"), &dir, Path::new("--out"), &tmp.path().join("o")]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("episodes.csv:2: field `return`"), "{err}");
}
