//! Agent configuration files: TOML parsed into raw serde structs, then resolved. The TOML
//! helpers every reader shares are in [`crate::tomlfile`] (re-exported here).

use std::path::Path;

use crate::error::{Error, Result};

pub use crate::tomlfile::{invalid, line_column, locate_key, parse_toml, written};

pub mod agent;
pub mod memory;
pub mod train;

pub use agent::{AgentConfig, AlgoKind, PriorityKind, RawAgentConfig};
pub use train::{RawTrainConfig, TrainConfig};

pub use crate::env::{EnvConfig, RawEnvConfig};

/// An agent config file as written: `[env]`, `[agent]`, `[train]`.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    /// Name of the agent (default: the file stem, e.g. `simple_rainbow`).
    pub name: Option<String>,
    /// Where the config was found when its run started (`embedded:NAME` or
    /// `path:/abs/file.toml`): written by navrl into a run's `config.toml`.
    pub source: Option<String>,
    /// The environment: world, reward, image size, renderer, actions.
    pub env: RawEnvConfig,
    /// The algorithm and its hyperparameters.
    pub agent: RawAgentConfig,
    /// Budget, seed, checkpoints, logging.
    pub train: RawTrainConfig,
}

/// A resolved agent config: every value set and validated.
#[derive(Debug, Clone)]
pub struct Config {
    /// Name of the agent (the file stem unless `name` is written), used for run directories.
    pub name: String,
    /// The file it was read from (`<embedded>/configs/NAME.toml` for a shipped config).
    pub path: std::path::PathBuf,
    /// Where it was found, as a run's `config.toml` records it: `embedded:NAME` for a
    /// shipped config, `path:/abs/file.toml` for a file (a run's copy keeps its original's).
    pub source: String,
    /// The environment.
    pub env: EnvConfig,
    /// The algorithm and its hyperparameters.
    pub agent: AgentConfig,
    /// Budget, seed, checkpoints, logging.
    pub train: TrainConfig,
}

impl Config {
    /// Finds ([`crate::shipped::find`]) and resolves the agent config `name_or_path`:
    /// `quick` or `quick.toml` is `./quick.toml`, else `./configs/quick.toml`, else the
    /// shipped `quick`; anything with a `/` is a path. The source is where it was
    /// found, whatever `source` the file itself writes.
    pub fn find(name_or_path: &str) -> Result<Config> {
        let found = crate::shipped::find(crate::shipped::Kind::Config, name_or_path)?;
        let mut config = Config::parse(&found.path, &found.text)?;
        config.source = found.source.to_string();
        Ok(config)
    }

    /// Reads and resolves the agent config at `path` (e.g. a run's `config.toml`).
    pub fn load(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io("reading", path, e))?;
        Config::parse(path, &text)
    }

    /// Parses and resolves `text` (from `path`, for messages); the source is the
    /// file's `source` key if it has one, else `path`.
    pub fn parse(path: &Path, text: &str) -> Result<Config> {
        let raw: RawConfig = parse_toml(path, text)?;
        let name = match raw.name {
            Some(n) if n.trim().is_empty() => return Err(invalid(path, text, "name", "must not be empty")),
            Some(n) => n,
            None => path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "agent".into()),
        };
        let source = match raw.source {
            Some(s) if s.trim().is_empty() => return Err(invalid(path, text, "source", "must not be empty")),
            Some(s) => s,
            None => crate::shipped::Source::file(path).to_string(),
        };
        let config = Config {
            name,
            path: path.to_path_buf(),
            source,
            env: EnvConfig::resolve(raw.env, path, text, "env")?,
            agent: AgentConfig::resolve(raw.agent, path, text)?,
            train: TrainConfig::resolve(raw.train, path, text)?,
        };
        check_eval_world(&config, path, text)?;
        check_mirror(&config, path, text)?;
        memory::check(&config, path, text)?;
        Ok(config)
    }

    /// The resolved config as TOML, every default written out and its `source`
    /// recorded; parsing it again gives the same config (what a run directory's
    /// `config.toml` holds).
    pub fn to_toml(&self) -> Result<String> {
        self.serialise(Some(&self.source))
    }

    /// [`Config::to_toml`] without the `source` record: a starting point for a
    /// user's own config (`navrl show config`).
    pub fn to_toml_template(&self) -> Result<String> {
        self.serialise(None)
    }

    fn serialise(&self, source: Option<&str>) -> Result<String> {
        #[derive(serde::Serialize)]
        struct Out<'a> {
            name: &'a str,
            #[serde(skip_serializing_if = "Option::is_none")]
            source: Option<&'a str>,
            env: toml::Table,
            agent: &'a AgentConfig,
            train: &'a TrainConfig,
        }
        let out = Out { name: &self.name, source, env: env_table(&self.env), agent: &self.agent, train: &self.train };
        toml::to_string(&out).map_err(|e| Error::Argument(format!("serialising config {}: {e}", self.path.display())))
    }
}

/// Loads `train.eval_world` now, so that a missing or unsuitable world fails before
/// training starts instead of after the whole budget has run.
fn check_eval_world(config: &Config, path: &Path, text: &str) -> Result<()> {
    let Some(name) = &config.train.eval_world else { return Ok(()) };
    let world = crate::sim::World::load(name).map_err(|e| invalid(path, text, "train.eval_world", e.to_string()))?;
    if config.env.reward.needs_goal() && world.goals.is_empty() {
        let message = format!("the `{}` reward's agent navigates to goals; world `{}` has none", config.env.reward.name(), world.name);
        return Err(invalid(path, text, "train.eval_world", message));
    }
    Ok(())
}

/// Mirror augmentation needs every action's mirror image (v, −ω) in the action set.
fn check_mirror(config: &Config, path: &Path, text: &str) -> Result<()> {
    if config.agent.mirror_prob.is_some_and(|p| p > 0.0) {
        if let Err(e) = crate::env::mirror_actions(&config.env.actions) {
            let key = if written(text, "env.actions").is_some() { "env.actions" } else { "agent.mirror_prob" };
            return Err(invalid(path, text, key, format!("{e}: `agent.mirror_prob` mirrors every action")));
        }
    }
    Ok(())
}

/// The resolved `[env]` table, every key written (the env config is not serde-serialisable).
fn env_table(e: &EnvConfig) -> toml::Table {
    use toml::Value;
    let lower = |d: String| Value::String(d.to_lowercase());
    let float = |v: f32| Value::Float(short_f64(v));
    let mut t = toml::Table::new();
    t.insert("world".into(), Value::String(e.world.clone()));
    t.insert("reward".into(), Value::String(e.reward.name().into()));
    t.insert("width".into(), Value::Integer(e.width as i64));
    t.insert("height".into(), Value::Integer(e.height as i64));
    t.insert("renderer".into(), lower(format!("{:?}", e.renderer)));
    t.insert("depth_profile".into(), lower(format!("{:?}", e.depth_profile)));
    t.insert("depth_noise".into(), Value::Boolean(e.depth_noise));
    t.insert("depth_far_m".into(), float(e.depth_far_m));
    t.insert("no_return_far".into(), Value::Boolean(e.no_return_far));
    t.insert("frame_stack".into(), Value::Integer(e.frame_stack as i64));
    let actions = e.actions.iter().map(|&(v, w)| Value::Array(vec![float(v), float(w)])).collect();
    t.insert("actions".into(), Value::Array(actions));
    t.insert("turn_penalty".into(), float(e.turn_penalty));
    t.insert("collision_reward".into(), float(e.collision_reward));
    t.insert("proximity_penalty".into(), float(e.proximity_penalty));
    t.insert("proximity_margin_m".into(), float(e.proximity_margin_m));
    t.insert("substeps".into(), Value::Integer(e.physics.substeps as i64));
    t.insert("solver_iterations".into(), Value::Integer(e.physics.solver_iterations as i64));
    t.insert("collision_arc_deg".into(), float(e.collision_arc_deg));
    t.insert("start_sampling".into(), Value::String(e.start_sampling.name().into()));
    t.insert("start_clearance_m".into(), float(e.start_clearance_m));
    let dr = &e.randomise;
    t.insert("depth_dropout".into(), float(dr.depth_dropout));
    t.insert("depth_edge_holes".into(), float(dr.depth_edge_holes));
    t.insert("camera_height_jitter_m".into(), float(dr.camera_height_jitter_m));
    t.insert("camera_pitch_jitter_deg".into(), float(dr.camera_pitch_jitter_deg));
    t.insert("control_delay_max".into(), Value::Integer(dr.control_delay_max as i64));
    t.insert("velocity_noise".into(), float(dr.velocity_noise));
    t.insert("range_sectors".into(), Value::Integer(e.range_sectors as i64));
    t.insert("range_sectors_far_m".into(), float(e.range_sectors_far_m));
    t.insert("range_sectors_scale".into(), float(e.range_sectors_scale));
    t.insert("odometry".into(), Value::Boolean(e.odometry));
    t.insert("odometry_scale".into(), float(e.odometry_scale));
    t
}

/// `v` as the f64 of its shortest decimal form (0.2, not 0.20000000298023224), so that
/// the written file reads as a person would write it; reading it back gives `v` again.
fn short_f64(v: f32) -> f64 {
    match v.to_string().parse::<f64>() {
        Ok(d) if d as f32 == v => d,
        _ => v as f64,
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
    fn written_quotes_the_value_without_its_comment() {
        let text = "[agent]\nlr = 1e39 # too big\n";
        assert_eq!(written(text, "agent.lr").as_deref(), Some("1e39"));
        assert_eq!(written(text, "agent.gamma"), None);
    }

    #[test]
    fn floats_are_written_short_and_read_back_exactly() {
        assert_eq!(short_f64(0.2), 0.2);
        assert_eq!(short_f64(std::f32::consts::PI / 6.0).to_string(), "0.5235988");
        for v in [0.3f32, 1e-7, 8.0, -std::f32::consts::PI / 12.0, f32::MAX, f32::MIN_POSITIVE] {
            assert_eq!(short_f64(v) as f32, v, "{v}");
        }
    }

    #[test]
    fn line_column_counts_from_one() {
        assert_eq!(line_column("ab\ncd", 0), (1, 1));
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
    }
}
