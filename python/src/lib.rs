//! `navrl._navrl`: navrl's [`Env`] and [`VecEnv`] for Python.
//!
//! This module only moves arrays across the boundary; the Gymnasium classes around it
//! (spaces, seeding, autoreset, info dicts) are written in Python, in `navrl/*.py`. An env is
//! configured as an agent config's `[env]` table is (docs/CONFIG.md): the Python options are
//! written into such a table and resolved by navrl's own parser, so a mistake gets navrl's
//! message, naming the option.

use std::path::Path;
use std::sync::{Mutex, MutexGuard};
use std::time::Instant;

use navrl::env::{Env, EnvConfig, FeatureLayout, RawEnvConfig, VecEnv};
use navrl::replay::quantise;
use navrl::shipped::{self, Kind};
use navrl::sim::World;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use rand::{Rng, SeedableRng};

create_exception!(
    _navrl,
    NavrlError,
    PyValueError,
    "A bad navrl option, config or world; the message names the file (or the options), line and field."
);

/// Where messages place a mistake in the options given from Python.
const OPTIONS_PATH: &str = "<navrl env options>";

fn navrl_err(e: impl std::fmt::Display) -> PyErr {
    NavrlError::new_err(e.to_string())
}

/// A Python option value as a TOML value (bool before int: Python's bool is an int).
fn toml_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        Ok(toml::Value::Boolean(v.extract()?))
    } else if v.is_instance_of::<PyInt>() {
        Ok(toml::Value::Integer(v.extract()?))
    } else if v.is_instance_of::<PyFloat>() {
        Ok(toml::Value::Float(v.extract()?))
    } else if v.is_instance_of::<PyString>() {
        Ok(toml::Value::String(v.extract()?))
    } else if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        Ok(toml::Value::Array(items.iter().map(|x| toml_value(key, x)).collect::<PyResult<_>>()?))
    } else if let Ok(x) = v.extract::<i64>() {
        Ok(toml::Value::Integer(x)) // numpy integers
    } else if let Ok(x) = v.extract::<f64>() {
        Ok(toml::Value::Float(x)) // numpy floats
    } else {
        Err(navrl_err(format!("env option `{key}`: a {} is not a bool, number, string or list", v.get_type().name()?)))
    }
}

/// The env config: the `[env]` table of agent config `config` (a name or path, if given),
/// with `world` and `options` written over it; the reward defaults as `navrl bench env`'s
/// (negative where the world has goals, else simple).
fn env_config(world: Option<&str>, config: Option<&str>, options: Option<&Bound<'_, PyDict>>) -> PyResult<EnvConfig> {
    let mut table = toml::Table::new();
    if let Some(c) = config {
        let found = shipped::find(Kind::Config, c).map_err(navrl_err)?;
        let doc: toml::Table = navrl::tomlfile::parse_toml(&found.path, &found.text).map_err(navrl_err)?;
        match doc.get("env") {
            Some(toml::Value::Table(t)) => table = t.clone(),
            _ => return Err(navrl_err(format!("{}: has no [env] table", found.path.display()))),
        }
    }
    if let Some(w) = world {
        table.insert("world".into(), w.into());
    }
    if let Some(opts) = options {
        for (k, v) in opts.iter() {
            let k: String = k.extract()?;
            let value = toml_value(&k, &v)?;
            table.insert(k, value);
        }
    }
    if !table.contains_key("reward") {
        let Some(name) = table.get("world").and_then(|w| w.as_str()) else {
            return Err(navrl_err("no world: pass world=\"obstacles\" (a shipped world's name) or a world file's path"));
        };
        let w = World::load(name).map_err(navrl_err)?;
        table.insert("reward".into(), if w.goals.is_empty() { "simple" } else { "negative" }.into());
    }
    let mut doc = toml::Table::new();
    doc.insert("env".into(), toml::Value::Table(table));
    let text = toml::to_string(&doc).map_err(navrl_err)?;
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct EnvOnly {
        env: RawEnvConfig,
    }
    let path = Path::new(OPTIONS_PATH);
    let raw: EnvOnly = navrl::tomlfile::parse_toml(path, &text).map_err(navrl_err)?;
    EnvConfig::resolve(raw.env, path, &text, "env").map_err(navrl_err)
}

/// Depth stacks on their way to numpy.
enum Depth {
    U8(Vec<u8>),
    F32(Vec<f32>),
}

impl Depth {
    fn into_py<'py>(self, py: Python<'py>, shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
        Ok(match self {
            Depth::U8(v) => PyArray1::from_vec(py, v).reshape(shape)?.into_any(),
            Depth::F32(v) => PyArray1::from_vec(py, v).reshape(shape)?.into_any(),
        })
    }
}

/// N depth stacks in uint8, quantised as the replay buffer stores them (`round(x · 255)`:
/// what a navrl agent trains on), kept a frame at a time: a step quantises its new frame only
/// (a whole stack is four times the work, and was most of a step's cost).
struct U8Stacks {
    pixels: usize,
    len: usize,
    data: Vec<u8>,
}

impl U8Stacks {
    fn new(n: usize, facts: &Facts) -> U8Stacks {
        U8Stacks { pixels: facts.width * facts.height, len: facts.frame_len(), data: vec![0; n * facts.frame_len()] }
    }

    /// Env `i` was reset: its whole stack `frames` `[stack, H, W]`.
    fn fill(&mut self, i: usize, frames: &[f32]) {
        quantise_into(&mut self.data[i * self.len..(i + 1) * self.len], frames);
    }

    /// Env `i` stepped: its stack shifts by one frame, as the env's own does, and `newest` comes last.
    fn push(&mut self, i: usize, newest: &[f32]) {
        let stack = &mut self.data[i * self.len..(i + 1) * self.len];
        stack.copy_within(self.pixels.., 0);
        quantise_into(&mut stack[self.len - self.pixels..], newest);
    }

    /// The stacks of envs `range`, concatenated.
    fn get(&self, range: std::ops::Range<usize>) -> Vec<u8> {
        self.data[range.start * self.len..range.end * self.len].to_vec()
    }
}

/// `dst[k] = quantise(src[k])`, as a loop the compiler vectorises.
fn quantise_into(dst: &mut [u8], src: &[f32]) {
    for (d, &x) in dst.iter_mut().zip(src) {
        *d = quantise(x);
    }
}

/// Facts of an env config and its world the Python side builds its spaces from.
#[derive(Clone)]
struct Facts {
    width: usize,
    height: usize,
    stack: usize,
    actions: Vec<(f32, f32)>,
    /// Goal features, then sectors, then odometry: the one vector that crosses to Python, split there.
    layout: FeatureLayout,
    /// A sector's largest reading ([`EnvConfig::range_sectors_scale`]).
    sectors_scale: f32,
    /// The odometry features' largest magnitude ([`EnvConfig::odometry_scale`]).
    odometry_scale: f32,
    max_steps: usize,
    world_name: String,
    procedural: bool,
    resample_every: u64,
}

impl Facts {
    fn new(cfg: &EnvConfig, world: &World) -> Facts {
        Facts {
            width: cfg.width,
            height: cfg.height,
            stack: cfg.frame_stack,
            actions: cfg.actions.clone(),
            layout: cfg.feature_layout(),
            sectors_scale: cfg.range_sectors_scale,
            odometry_scale: cfg.odometry_scale,
            max_steps: world.rules.max_steps,
            world_name: world.name.clone(),
            procedural: world.procedural.is_some(),
            resample_every: world.procedural.as_ref().map_or(1, |l| l.spec.resample_every),
        }
    }

    fn to_dict<'py>(&self, py: Python<'py>, renderer: String) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("width", self.width)?;
        d.set_item("height", self.height)?;
        d.set_item("stack", self.stack)?;
        d.set_item("actions", self.actions.clone())?;
        d.set_item("has_goal", self.layout.goal)?;
        d.set_item("sectors", self.layout.sectors)?;
        d.set_item("sectors_scale", self.sectors_scale)?;
        d.set_item("odometry", self.layout.odometry)?;
        d.set_item("odometry_scale", self.odometry_scale)?;
        d.set_item("max_steps", self.max_steps)?;
        d.set_item("world", &self.world_name)?;
        d.set_item("procedural", self.procedural)?;
        d.set_item("resample_every", self.resample_every)?;
        d.set_item("renderer", renderer)?;
        Ok(d)
    }

    fn frame_len(&self) -> usize {
        self.stack * self.height * self.width
    }
}

/// The smallest range of the 360-beam laser, m.
fn min_range(laser: &[f32]) -> f32 {
    laser.iter().copied().fold(f32::INFINITY, f32::min)
}

/// One environment: [`navrl::env::Env`].
#[pyclass(module = "navrl._navrl", name = "Env")]
struct PyEnv {
    /// A mutex only to make the class `Sync`, as pyo3 requires (a renderer is `Send` only);
    /// the stepping methods take `&mut self` and reach it without locking.
    env: Mutex<Env>,
    facts: Facts,
    /// The uint8 stack (`None`: depth goes out as float32).
    stacks: Option<U8Stacks>,
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (world=None, config=None, options=None, uint8=true))]
    fn new(world: Option<&str>, config: Option<&str>, options: Option<&Bound<'_, PyDict>>, uint8: bool) -> PyResult<PyEnv> {
        let cfg = env_config(world, config, options)?;
        let env = Env::new(&cfg).map_err(navrl_err)?;
        let facts = Facts::new(&cfg, env.world());
        let stacks = uint8.then(|| U8Stacks::new(1, &facts));
        Ok(PyEnv { env: Mutex::new(env), facts, stacks })
    }

    /// What the Python side builds its spaces from: width, height, stack, actions [(v, ω)],
    /// has_goal, sectors, sectors_scale, max_steps, world, procedural, resample_every, renderer.
    fn facts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.facts.to_dict(py, lock(&self.env).renderer_name())
    }

    /// Starts an episode drawn with `seed` (`Env::reset`): (depth, vector features (goal, then
    /// sectors) or None).
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
        let env = self.env.get_mut().unwrap_or_else(|e| e.into_inner());
        py.detach(|| env.reset(seed).map(|_| ())).map_err(navrl_err)?;
        self.after_reset(py)
    }

    /// Starts an episode from start `start` and goal `goal` of the world's lists.
    #[pyo3(signature = (start, goal, seed))]
    fn reset_to<'py>(
        &mut self,
        py: Python<'py>,
        start: usize,
        goal: Option<usize>,
        seed: u64,
    ) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
        let env = self.env.get_mut().unwrap_or_else(|e| e.into_inner());
        py.detach(|| env.reset_to(start, goal, seed).map(|_| ())).map_err(navrl_err)?;
        self.after_reset(py)
    }

    /// A procedural world switches to layout `seed` before the next reset.
    fn use_layout(&mut self, py: Python<'_>, seed: u64) -> PyResult<()> {
        let env = self.env.get_mut().unwrap_or_else(|e| e.into_inner());
        py.detach(|| env.use_layout(seed)).map_err(navrl_err)
    }

    /// One control step: (depth, features (goal, then sectors) or None, reward, terminated,
    /// truncated, collided, goal reached, (x, y, yaw), min range, goal distance or None).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: usize,
    ) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>, f32, bool, bool, bool, bool, (f32, f32, f32), f32, Option<f32>)> {
        let env = self.env.get_mut().unwrap_or_else(|e| e.into_inner());
        let (reward, terminated, truncated, info) =
            py.detach(|| env.step(action).map(|s| (s.reward, s.terminated, s.truncated, s.info))).map_err(navrl_err)?;
        if let Some(s) = &mut self.stacks {
            s.push(0, env.newest_frame());
        }
        let min_range = min_range(env.laser());
        let (depth, goal) = self.observation(py)?;
        let p = info.pose;
        Ok((depth, goal, reward, terminated, truncated, info.collided, info.goal_reached, (p.x, p.y, p.yaw), min_range, info.goal_distance))
    }

    /// The newest normalised frame `[H, W]` (float32, 0 = near or no return, as the agent sees it).
    fn newest_frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(PyArray1::from_slice(py, lock(&self.env).newest_frame()).reshape([self.facts.height, self.facts.width])?.into_any())
    }

    /// The current pose (x, y, yaw) and the laser's smallest range.
    fn pose(&self) -> ((f32, f32, f32), f32) {
        let env = lock(&self.env);
        let p = env.pose();
        ((p.x, p.y, p.yaw), min_range(env.laser()))
    }
}

impl PyEnv {
    /// The episode just reset: its uint8 stack is quantised anew, and its observation goes out.
    fn after_reset<'py>(&mut self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
        if let Some(s) = &mut self.stacks {
            s.fill(0, lock(&self.env).observation().frames);
        }
        self.observation(py)
    }

    fn observation<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
        let f = &self.facts;
        let env = lock(&self.env);
        let obs = env.observation();
        let depth = match &self.stacks {
            Some(s) => Depth::U8(s.get(0..1)),
            None => Depth::F32(obs.frames.to_vec()),
        };
        let depth = depth.into_py(py, &[f.stack, f.height, f.width])?;
        let features = (!f.layout.is_empty()).then(|| {
            let mut v = vec![0.0f32; f.layout.len()];
            f.layout.write(&obs, &mut v);
            PyArray1::from_vec(py, v).into_any()
        });
        Ok((depth, features))
    }
}

/// The arrays of one vector step.
struct VecStep {
    depth: Depth,
    goal: Option<Vec<f32>>,
    reward: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    collided: Vec<bool>,
    goal_reached: Vec<bool>,
    pose: Vec<f32>,
    min_range: Vec<f32>,
    goal_distance: Vec<f32>,
}

/// N environments stepped in one call: [`navrl::env::VecEnv`] (physics in parallel, every
/// view in one render call), with the GIL released while they step.
#[pyclass(module = "navrl._navrl", name = "VecEnv")]
struct PyVecEnv {
    /// As [`PyEnv::env`].
    venv: Mutex<VecEnv>,
    facts: Facts,
    /// The uint8 stacks (`None`: depth goes out as float32).
    stacks: Option<U8Stacks>,
    /// Its own worker threads (`threads` > 0), else rayon's global pool.
    pool: Option<rayon::ThreadPool>,
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (num_envs, world=None, config=None, options=None, uint8=true, threads=0))]
    fn new(
        num_envs: usize,
        world: Option<&str>,
        config: Option<&str>,
        options: Option<&Bound<'_, PyDict>>,
        uint8: bool,
        threads: usize,
    ) -> PyResult<PyVecEnv> {
        let cfg = env_config(world, config, options)?;
        let venv = VecEnv::new(&cfg, num_envs).map_err(navrl_err)?;
        let facts = Facts::new(&cfg, venv.world());
        let pool = match threads {
            0 => None,
            t => Some(rayon::ThreadPoolBuilder::new().num_threads(t).build().map_err(navrl_err)?),
        };
        let stacks = uint8.then(|| U8Stacks::new(num_envs, &facts));
        Ok(PyVecEnv { venv: Mutex::new(venv), facts, stacks, pool })
    }

    /// As [`PyEnv::facts`].
    fn facts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.facts.to_dict(py, lock(&self.venv).renderer_name())
    }

    /// Resets env i with `seeds[i]`: (depth [N, stack, H, W], features [N, goal + sectors] or None).
    fn reset_all<'py>(&mut self, py: Python<'py>, seeds: Vec<u64>) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
        let (venv, pool) = (self.venv.get_mut().unwrap_or_else(|e| e.into_inner()), &self.pool);
        py.detach(|| in_pool(pool, || venv.reset_all(&seeds))).map_err(navrl_err)?;
        let n = venv.len();
        refill(&mut self.stacks, venv, 0..n);
        let (depth, goal) = observations(&self.facts, &self.stacks, venv, 0..n);
        let f = &self.facts;
        Ok((
            depth.into_py(py, &[n, f.stack, f.height, f.width])?,
            goal.map(|g| PyArray1::from_vec(py, g).reshape([n, f.layout.len()]).map(|a| a.into_any())).transpose()?,
        ))
    }

    /// Resets env `i` alone with `seed`: its (depth [stack, H, W], features [goal + sectors] or None).
    fn reset_one<'py>(&mut self, py: Python<'py>, i: usize, seed: u64) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
        let venv = self.venv.get_mut().unwrap_or_else(|e| e.into_inner());
        py.detach(|| venv.reset(i, seed)).map_err(navrl_err)?;
        refill(&mut self.stacks, venv, i..i + 1);
        let (depth, goal) = observations(&self.facts, &self.stacks, venv, i..i + 1);
        let f = &self.facts;
        Ok((depth.into_py(py, &[f.stack, f.height, f.width])?, goal.map(|g| PyArray1::from_vec(py, g).into_any())))
    }

    /// Every env switches to layout `seed` of a procedural world (one renderer, one scene).
    fn use_layout(&mut self, py: Python<'_>, seed: u64) -> PyResult<()> {
        let venv = self.venv.get_mut().unwrap_or_else(|e| e.into_inner());
        py.detach(|| venv.use_layout(seed)).map_err(navrl_err)
    }

    /// Steps env i with `actions[i]`: (depth, goal or None, reward, terminated, truncated,
    /// collided, goal reached, pose [N, 3], min range, goal distance (NaN without a goal)).
    /// An env whose episode ended keeps stepping until it is reset.
    fn step<'py>(&mut self, py: Python<'py>, actions: Vec<i64>) -> PyResult<Bound<'py, PyTuple>> {
        let n = lock(&self.venv).len();
        if actions.len() != n {
            return Err(navrl_err(format!("step: {} actions for {n} envs", actions.len())));
        }
        let n_actions = self.facts.actions.len();
        let Some(actions) = actions.iter().map(|&a| usize::try_from(a).ok().filter(|&a| a < n_actions)).collect::<Option<Vec<usize>>>()
        else {
            return Err(navrl_err(format!("step: actions must lie in 0..{n_actions}, got {actions:?}")));
        };
        let (facts, stacks, pool) = (&self.facts, &mut self.stacks, &self.pool);
        let venv = self.venv.get_mut().unwrap_or_else(|e| e.into_inner());
        let s = py.detach(|| -> navrl::Result<VecStep> {
            let outs = in_pool(pool, || venv.step(&actions))?.to_vec();
            if let Some(st) = stacks.as_mut() {
                for i in 0..n {
                    st.push(i, venv.newest_frame(i));
                }
            }
            let (depth, goal) = observations(facts, stacks, venv, 0..n);
            let mut s = VecStep {
                depth,
                goal,
                reward: Vec::with_capacity(n),
                terminated: Vec::with_capacity(n),
                truncated: Vec::with_capacity(n),
                collided: Vec::with_capacity(n),
                goal_reached: Vec::with_capacity(n),
                pose: Vec::with_capacity(3 * n),
                min_range: Vec::with_capacity(n),
                goal_distance: Vec::with_capacity(n),
            };
            for (i, o) in outs.iter().enumerate() {
                s.reward.push(o.reward);
                s.terminated.push(o.terminated);
                s.truncated.push(o.truncated);
                s.collided.push(o.info.collided);
                s.goal_reached.push(o.info.goal_reached);
                s.pose.extend([o.info.pose.x, o.info.pose.y, o.info.pose.yaw]);
                s.min_range.push(min_range(venv.laser(i)));
                s.goal_distance.push(o.info.goal_distance.unwrap_or(f32::NAN));
            }
            Ok(s)
        });
        let s = s.map_err(navrl_err)?;
        let f = &self.facts;
        let items: Vec<Bound<'py, PyAny>> = vec![
            s.depth.into_py(py, &[n, f.stack, f.height, f.width])?,
            match s.goal {
                Some(g) => PyArray1::from_vec(py, g).reshape([n, f.layout.len()])?.into_any(),
                None => py.None().into_bound(py),
            },
            PyArray1::from_vec(py, s.reward).into_any(),
            PyArray1::from_vec(py, s.terminated).into_any(),
            PyArray1::from_vec(py, s.truncated).into_any(),
            PyArray1::from_vec(py, s.collided).into_any(),
            PyArray1::from_vec(py, s.goal_reached).into_any(),
            PyArray1::from_vec(py, s.pose).reshape([n, 3])?.into_any(),
            PyArray1::from_vec(py, s.min_range).into_any(),
            PyArray1::from_vec(py, s.goal_distance).into_any(),
        ];
        PyTuple::new(py, items)
    }

    /// The Rust loop `python -m navrl.bench` compares with: `steps` env steps (summed over the
    /// envs) of seeded random actions, each env reset when its episode ends, no Python in
    /// between; returns (steps, wall seconds).
    fn bench(&mut self, py: Python<'_>, steps: usize, seed: u64) -> PyResult<(usize, f64)> {
        let n_actions = self.facts.actions.len();
        let (venv, pool) = (self.venv.get_mut().unwrap_or_else(|e| e.into_inner()), &self.pool);
        let n = venv.len();
        let r = py
            .detach(|| {
                in_pool(pool, || -> navrl::Result<(usize, f64)> {
                    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
                    let mut episode_seed = seed.wrapping_mul(1_000_003);
                    venv.reset_all(&(0..n as u64).map(|i| episode_seed + i).collect::<Vec<_>>())?;
                    episode_seed += n as u64;
                    let mut actions = vec![0usize; n];
                    let rounds = steps.div_ceil(n);
                    let t0 = Instant::now();
                    for _ in 0..rounds {
                        for a in actions.iter_mut() {
                            *a = rng.random_range(0..n_actions);
                        }
                        let done: Vec<bool> = venv.step(&actions)?.iter().map(|o| o.terminated || o.truncated).collect();
                        for (i, d) in done.into_iter().enumerate() {
                            if d {
                                venv.reset(i, episode_seed)?;
                                episode_seed += 1;
                            }
                        }
                    }
                    Ok((rounds * n, t0.elapsed().as_secs_f64()))
                })
            })
            .map_err(navrl_err)?;
        // The envs were reset and stepped behind the stacks' back.
        refill(&mut self.stacks, venv, 0..n);
        Ok(r)
    }
}

/// The depth stacks and vector features (goal, then sectors) of envs `range`, concatenated.
fn observations(facts: &Facts, stacks: &Option<U8Stacks>, venv: &VecEnv, range: std::ops::Range<usize>) -> (Depth, Option<Vec<f32>>) {
    let f = facts.layout.len();
    let mut goal = (f > 0).then(|| vec![0.0f32; f * range.len()]);
    if let Some(g) = goal.as_mut() {
        for (chunk, i) in g.chunks_exact_mut(f).zip(range.clone()) {
            facts.layout.write(&venv.observation(i), chunk);
        }
    }
    let depth = match stacks {
        Some(s) => Depth::U8(s.get(range)),
        None => {
            let mut v = Vec::with_capacity(range.len() * facts.frame_len());
            for i in range {
                v.extend_from_slice(venv.observation(i).frames);
            }
            Depth::F32(v)
        }
    };
    (depth, goal)
}

/// Envs `range` were reset: their uint8 stacks are quantised anew.
fn refill(stacks: &mut Option<U8Stacks>, venv: &VecEnv, range: std::ops::Range<usize>) {
    if let Some(s) = stacks {
        for i in range {
            s.fill(i, venv.observation(i).frames);
        }
    }
}

/// The value behind a mutex, whether or not a panic poisoned it (a step's state is whole
/// between calls).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Runs `f` in `pool` if there is one, else on rayon's global pool.
fn in_pool<T: Send>(pool: &Option<rayon::ThreadPool>, f: impl FnOnce() -> T + Send) -> T {
    match pool {
        Some(p) => p.install(f),
        None => shared_pool().install(f),
    }
}

/// The pool every env without its own `threads` steps in: one thread per core, the first
/// thread to step an env among them, so that a step from that thread (Python's, usually)
/// runs its parallel sections without handing them to other threads and waiting.
fn shared_pool() -> &'static rayon::ThreadPool {
    static POOL: std::sync::OnceLock<rayon::ThreadPool> = std::sync::OnceLock::new();
    POOL.get_or_init(|| {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        rayon::ThreadPoolBuilder::new().num_threads(threads).use_current_thread().build().expect("building the thread pool")
    })
}

/// The seed of layout `index` of a run seeded `run_seed` on a procedural world: the layouts
/// `navrl train --seed RUN_SEED` trains on, in its order.
#[pyfunction]
fn training_layout_seed(run_seed: u64, index: u64) -> u64 {
    navrl::episodes::training_layout_seed(run_seed, index)
}

/// The shipped worlds: (name, one-line description).
#[pyfunction]
fn shipped_worlds() -> PyResult<Vec<(String, String)>> {
    Ok(shipped::list(Kind::World).map_err(navrl_err)?.into_iter().map(|e| (e.name, e.description)).collect())
}

#[pymodule]
fn _navrl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEnv>()?;
    m.add_class::<PyVecEnv>()?;
    m.add_function(wrap_pyfunction!(training_layout_seed, m)?)?;
    m.add_function(wrap_pyfunction!(shipped_worlds, m)?)?;
    m.add("NavrlError", m.py().get_type::<NavrlError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
