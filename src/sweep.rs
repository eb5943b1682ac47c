//! Sweeps: a study (configs × seeds, with overrides, evaluations and a report) expanded into
//! runs that are each an ordinary `navrl train` run directory. The sweep file
//! (`sweeps/*.toml`, docs/FORMATS.md) is validated like every navrl file; the runs' state is
//! read from their directories only, so a sweep is idempotent: rerunning it continues
//! unfinished runs from their checkpoints and repeats nothing that is done. The schedulers
//! (this machine's processes, SLURM) live in `cli/sweep.rs`.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::tomlfile::{invalid, parse_toml};

/// The sweep file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    name: Option<String>,
    configs: Vec<String>,
    seeds: Vec<u64>,
    out: Option<String>,
    #[serde(default)]
    overrides: toml::Table,
    #[serde(default)]
    eval: Vec<RawEval>,
    report: Option<bool>,
    #[serde(default)]
    resources: RawResources,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEval {
    world: String,
    episodes: Option<usize>,
    act: Option<String>,
    configs: Option<Vec<String>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawResources {
    cores: Option<usize>,
    threads: Option<usize>,
    cpus_per_task: Option<usize>,
    time: Option<String>,
    mem: Option<String>,
    partition: Option<String>,
}

/// One evaluation run after each training.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalSpec {
    /// World name or path.
    pub world: String,
    /// Episodes (`None`: the world's own count).
    pub episodes: Option<usize>,
    /// `greedy`, `noisy` or `epsilon=E`.
    pub act: String,
    /// The configs whose runs it evaluates (`None`: every config).
    pub configs: Option<Vec<String>>,
}

impl EvalSpec {
    /// The evaluation's directory inside a run.
    pub fn dir(&self, run: &Path) -> PathBuf {
        let world = Path::new(&self.world).file_stem().map_or(self.world.clone(), |s| s.to_string_lossy().into_owned());
        run.join(format!("eval-{world}-{}", self.act.replace('=', "")))
    }
}

/// Compute each run gets, locally and on a cluster.
#[derive(Debug, Clone, PartialEq)]
pub struct Resources {
    /// Local backend: cores the sweep may use at once.
    pub cores: usize,
    /// Learner threads per run (written into each run's `agent.threads`).
    pub threads: usize,
    /// SLURM: `--cpus-per-task`.
    pub cpus_per_task: usize,
    /// SLURM: `--time`.
    pub time: String,
    /// SLURM: `--mem`.
    pub mem: String,
    /// SLURM: `--partition` (`None`: the cluster's default).
    pub partition: Option<String>,
}

/// One run of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Index in the sweep (the SLURM array task id).
    pub index: usize,
    /// The config's name.
    pub config: String,
    /// Its seed.
    pub seed: u64,
    /// The run directory.
    pub dir: PathBuf,
    /// The config file with the sweep's overrides, which the run trains from.
    pub config_file: PathBuf,
}

/// A validated sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep's name.
    pub name: String,
    /// The sweep file.
    pub path: PathBuf,
    /// Root of the run directories, the generated configs, the logs and the report.
    pub out: PathBuf,
    /// Every run, config-major.
    pub runs: Vec<RunSpec>,
    /// Evaluations after each training.
    pub evals: Vec<EvalSpec>,
    /// Whether `navrl report` runs over all runs at the end.
    pub report: bool,
    /// Compute per run.
    pub resources: Resources,
    /// The configs with the overrides applied, as TOML, by config name.
    configs: Vec<(String, String)>,
}

/// Where a run stands, read from its directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunState {
    /// Nothing written (or a directory without any checkpoint).
    Fresh,
    /// A checkpoint exists and the budget is not spent: `--resume` continues it.
    Partial,
    /// `summary.json` says the budget was spent.
    Trained,
}

impl Sweep {
    /// Loads and validates the sweep file `path`: every config is resolved with its
    /// overrides, every evaluation world is found, before anything runs.
    pub fn load(path: &Path) -> Result<Sweep> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io("reading", path, e))?;
        let raw: RawSweep = parse_toml(path, &text)?;
        let bad = |field: &str, m: String| invalid(path, &text, field, m);
        let name = raw.name.clone().unwrap_or_else(|| path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());
        if name.trim().is_empty() || name.contains(['/', '\\']) {
            return Err(bad("name", format!("must be a non-empty name without slashes, got {name:?}")));
        }
        if raw.configs.is_empty() {
            return Err(bad("configs", "lists no config; expected names or paths such as [\"quick\"]".into()));
        }
        if raw.seeds.is_empty() {
            return Err(bad("seeds", "lists no seed; expected e.g. [1, 2, 3]".into()));
        }
        let mut seeds = raw.seeds.clone();
        seeds.sort_unstable();
        if seeds.windows(2).any(|w| w[0] == w[1]) {
            return Err(bad("seeds", "lists a seed twice".into()));
        }
        let r = &raw.resources;
        let resources = Resources {
            cores: r.cores.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
            threads: r.threads.unwrap_or(1),
            cpus_per_task: r.cpus_per_task.unwrap_or(r.threads.unwrap_or(1)),
            time: r.time.clone().unwrap_or_else(|| "24:00:00".into()),
            mem: r.mem.clone().unwrap_or_else(|| "8G".into()),
            partition: r.partition.clone(),
        };
        for (k, v) in [
            ("resources.cores", resources.cores),
            ("resources.threads", resources.threads),
            ("resources.cpus_per_task", resources.cpus_per_task),
        ] {
            if !(1..=1024).contains(&v) {
                return Err(bad(k, format!("must lie in 1..=1024, got {v}")));
            }
        }
        if resources.threads > resources.cores {
            return Err(bad(
                "resources.threads",
                format!("{} threads per run exceed the {} cores of resources.cores", resources.threads, resources.cores),
            ));
        }
        let out = PathBuf::from(raw.out.clone().unwrap_or_else(|| format!("runs/sweeps/{name}")));

        // Every config must resolve before its overrides are looked at.
        let mut bases = Vec::new();
        for (i, c) in raw.configs.iter().enumerate() {
            bases.push(Config::find(c).map_err(|e| bad(&format!("configs[{i}]"), e.to_string()))?);
        }
        // Overrides: `"table.key" = value` for every config, `[overrides.<config>]` for one.
        let mut global = Vec::new();
        let mut per_config: Vec<(String, Vec<(String, toml::Value)>)> = Vec::new();
        for (k, v) in &raw.overrides {
            match v {
                toml::Value::Table(t) => {
                    if !bases.iter().any(|b| b.name == *k) {
                        return Err(bad(&format!("overrides.{k}"), format!("names no config of this sweep ({})", raw.configs.join(", "))));
                    }
                    per_config.push((k.clone(), t.iter().map(|(a, b)| (a.clone(), b.clone())).collect()));
                }
                _ => global.push((k.clone(), v.clone())),
            }
        }
        let mut configs = Vec::new();
        for (i, (c, base)) in raw.configs.iter().zip(&bases).enumerate() {
            let mut table: toml::Table =
                base.to_toml()?.parse().map_err(|e| Error::Argument(format!("config {c}: its resolved TOML does not parse: {e}")))?;
            let mine = per_config.iter().filter(|(n, _)| *n == base.name).flat_map(|(_, o)| o.iter());
            for (key, value) in global.iter().chain(mine) {
                set_dotted(&mut table, key, value.clone()).map_err(|m| bad(&format!("overrides.{key}"), m))?;
            }
            set_dotted(&mut table, "agent.threads", toml::Value::Integer(resources.threads as i64)).expect("agent is a table");
            table.remove("source");
            let text = toml::to_string(&table).map_err(|e| Error::Argument(format!("config {c}: {e}")))?;
            // The overridden config must resolve: any bad value fails here, before a run starts.
            let probe = out.join("configs").join(format!("{}.toml", base.name));
            Config::parse(&probe, &text).map_err(|e| bad("overrides", format!("config `{}` with the overrides: {e}", base.name)))?;
            if configs.iter().any(|(n, _): &(String, String)| *n == base.name) {
                return Err(bad(&format!("configs[{i}]"), format!("config `{}` is listed twice", base.name)));
            }
            configs.push((base.name.clone(), text));
        }
        let mut evals = Vec::new();
        for (i, e) in raw.eval.iter().enumerate() {
            crate::sim::World::load(&e.world).map_err(|err| bad(&format!("eval[{i}].world"), err.to_string()))?;
            let act = e.act.clone().unwrap_or_else(|| "greedy".into());
            act.parse::<crate::eval::ActMode>().map_err(|err| bad(&format!("eval[{i}].act"), err.to_string()))?;
            if e.episodes == Some(0) {
                return Err(bad(&format!("eval[{i}].episodes"), "must be at least 1".into()));
            }
            if let Some(cs) = &e.configs {
                if let Some(c) = cs.iter().find(|c| !bases.iter().any(|b| b.name == **c)) {
                    return Err(bad(&format!("eval[{i}].configs"), format!("`{c}` is not a config of this sweep")));
                }
            }
            evals.push(EvalSpec { world: e.world.clone(), episodes: e.episodes, act, configs: e.configs.clone() });
        }
        let runs = configs
            .iter()
            .flat_map(|(c, _)| raw.seeds.iter().map(move |&s| (c.clone(), s)))
            .enumerate()
            .map(|(index, (config, seed))| RunSpec {
                index,
                dir: out.join(format!("{config}-s{seed}")),
                config_file: out.join("configs").join(format!("{config}.toml")),
                config,
                seed,
            })
            .collect();
        Ok(Sweep { name, path: path.to_path_buf(), out, runs, evals, report: raw.report.unwrap_or(true), resources, configs })
    }

    /// Writes the overridden configs under `out/configs/` (atomically; unchanged files are
    /// left alone, so a rerun does not look like an edit to `--resume`).
    pub fn write_configs(&self) -> Result<()> {
        for (name, text) in &self.configs {
            let path = self.out.join("configs").join(format!("{name}.toml"));
            let header = format!("# written by `navrl sweep {}`: config `{name}` with the sweep's overrides\n", self.path.display());
            let want = format!("{header}{text}");
            if std::fs::read_to_string(&path).ok().as_deref() != Some(want.as_str()) {
                crate::fsutil::atomic_write(&path, want.as_bytes())?;
            }
        }
        Ok(())
    }

    /// Where run `run` stands.
    pub fn state(&self, run: &RunSpec) -> RunState {
        if crate::train::record::how_stopped(&run.dir).is_ok_and(|how| how == "budget") {
            return RunState::Trained;
        }
        let ckpt = run.dir.join("checkpoints");
        if crate::checkpoint::SLOTS.iter().any(|slot| ckpt.join(slot).exists()) {
            RunState::Partial
        } else {
            RunState::Fresh
        }
    }

    /// The evaluations of `run` not written yet.
    pub fn missing_evals(&self, run: &RunSpec) -> Vec<EvalSpec> {
        self.evals_of(run).into_iter().filter(|e| !e.dir(&run.dir).join("eval.json").exists()).collect()
    }

    /// The evaluations that apply to `run`.
    pub fn evals_of(&self, run: &RunSpec) -> Vec<EvalSpec> {
        self.evals.iter().filter(|e| e.configs.as_ref().is_none_or(|cs| cs.contains(&run.config))).cloned().collect()
    }

    /// The report's directory.
    pub fn report_dir(&self) -> PathBuf {
        self.out.join("report")
    }
}

/// Sets `table.key` (one dot: `train.env_steps`) in a resolved config.
fn set_dotted(t: &mut toml::Table, key: &str, value: toml::Value) -> std::result::Result<(), String> {
    let Some((table, field)) = key.split_once('.') else {
        return Err(format!("`{key}`: expected `table.key`, e.g. \"train.env_steps\""));
    };
    if !["env", "agent", "train"].contains(&table) || field.contains('.') {
        return Err(format!("`{key}`: expected `env.KEY`, `agent.KEY` or `train.KEY`"));
    }
    let Some(toml::Value::Table(inner)) = t.get_mut(table) else {
        return Err(format!("the config has no [{table}] table"));
    };
    inner.insert(field.to_string(), value);
    Ok(())
}
