"""NavrlEnv: one navrl environment as a ``gymnasium.Env``."""

from __future__ import annotations

from typing import Any, NamedTuple

import gymnasium
import numpy as np
from gymnasium import spaces

from navrl import _navrl

OBS_DTYPES = ("uint8", "float32")


class EnvFacts(NamedTuple):
    """What the Rust env reports about itself (``_navrl.Env.facts``)."""

    width: int
    height: int
    stack: int
    actions: list
    has_goal: bool
    sectors: int
    sectors_scale: float
    odometry: bool
    odometry_scale: float
    max_steps: int
    world: str
    procedural: bool
    resample_every: int
    renderer: str


def env_options(reward, width, height, profile, renderer, options: dict) -> dict:
    """The ``[env]`` keys (docs/CONFIG.md) the keyword arguments stand for."""
    opts = dict(options)
    pairs = (("reward", reward), ("width", width), ("height", height), ("depth_profile", profile), ("renderer", renderer))
    for key, value in pairs:
        if value is not None:
            if key in opts:
                raise TypeError(f"`{key}` given twice")
            opts[key] = value
    return opts


def check_obs_dtype(obs_dtype: str) -> bool:
    """Whether depth is uint8 (else float32); anything else is an error."""
    if obs_dtype not in OBS_DTYPES:
        raise ValueError(f"obs_dtype must be one of {OBS_DTYPES}, got {obs_dtype!r}")
    return obs_dtype == "uint8"


def observation_space(facts: EnvFacts, uint8: bool) -> spaces.Dict:
    """``depth`` [stack, H, W] (channel 0 the oldest frame); where the world has goals, ``goal``
    = (distance / the world's diagonal, bearing / π); with ``range_sectors`` = n, ``sectors`` [n]
    = the laser's nearest range per sector, min(range, far) / far; with ``odometry``, ``odometry``
    [2] = the wheels' (v / v_max, ω / ω_max) times ``odometry_scale`` (docs/CONFIG.md)."""
    shape = (facts.stack, facts.height, facts.width)
    if uint8:
        depth = spaces.Box(0, 255, shape, np.uint8)
    else:
        depth = spaces.Box(0.0, 1.0, shape, np.float32)
    parts = {"depth": depth}
    if facts.has_goal:
        parts["goal"] = spaces.Box(np.array([0.0, -1.0], np.float32), np.array([1.0, 1.0], np.float32), dtype=np.float32)
    if facts.sectors:
        parts["sectors"] = spaces.Box(0.0, facts.sectors_scale, (facts.sectors,), np.float32)
    if facts.odometry:
        parts["odometry"] = spaces.Box(-facts.odometry_scale, facts.odometry_scale, (2,), np.float32)
    return spaces.Dict(parts)


def split_features(facts: EnvFacts, obs: dict, features) -> dict:
    """Adds ``goal``, ``sectors`` and ``odometry`` to ``obs`` from the one features array the Rust
    side sends (goal first, then sectors, then odometry; the last axis)."""
    if features is not None:
        g = 2 if facts.has_goal else 0
        s = g + facts.sectors
        if g:
            obs["goal"] = features[..., :g]
        if facts.sectors:
            obs["sectors"] = features[..., g:s]
        if facts.odometry:
            obs["odometry"] = features[..., s : s + 2]
    return obs


class NavrlEnv(gymnasium.Env):
    """A navrl world: depth-image observations, the paper's ten (v, ω) actions, its rewards.

    ``world`` is a shipped world's name (``obstacles``, ``circuit``, ``navigation``, ...) or a
    world file's path. ``reward`` is simple, behaviour, negative or positive (default:
    negative where the world has goals, else simple); ``width``/``height`` the image size;
    ``profile`` the depth range profile (gazebo or xtion). ``renderer`` is ``cpu`` unless
    given (``auto`` or ``wgpu`` for a GPU): navrl's CPU renderer is the fast one at these image
    sizes, and probing for a GPU loads the Vulkan driver into the process, whose LLVM (Mesa's
    software driver) has crashed PyTorch's triton when both were loaded. ``config`` takes the ``[env]`` table
    of a navrl agent config (a shipped name such as ``quick`` or a path) as the base. Any other
    keyword is an ``[env]`` key of docs/CONFIG.md, e.g. ``renderer="cpu"`` or
    ``no_return_far=True``; a bad one raises ``navrl.NavrlError`` naming it.

    ``terminated`` and ``truncated`` are navrl's own: a collision (where the world ends
    episodes on one) or the goal terminates, the world's step limit truncates. ``reset(seed=s)``
    starts the same episode as navrl's ``Env::reset(s)``; later resets without a seed draw
    theirs from the env's ``np_random``. On a procedural world, layouts follow
    ``navrl train --seed s``'s sequence (a new one every ``resample_every`` episodes).
    ``reset(options={"start": i, "goal": j})`` starts from the world's listed start i (and goal j).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        world: str | None = None,
        *,
        reward: str | None = None,
        width: int | None = None,
        height: int | None = None,
        profile: str | None = None,
        renderer: str = "cpu",
        obs_dtype: str = "uint8",
        config: str | None = None,
        render_mode: str | None = None,
        **options: Any,
    ):
        uint8 = check_obs_dtype(obs_dtype)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self._env = _navrl.Env(world, config, env_options(reward, width, height, profile, renderer, options), uint8)
        self.facts = EnvFacts(**self._env.facts())
        self.observation_space = observation_space(self.facts, uint8)
        self.action_space = spaces.Discrete(len(self.facts.actions))
        self.render_mode = render_mode
        self._run_seed: int | None = None
        self._episodes = 0

    @property
    def actions(self) -> list:
        """The discrete actions as (v m/s, ω rad/s)."""
        return list(self.facts.actions)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            episode_seed = self._run_seed = int(seed)
            self._episodes = 0
        else:
            episode_seed = int(self.np_random.integers(2**63))
            if self._run_seed is None:
                self._run_seed = episode_seed
        options = dict(options or {})
        start, goal = options.pop("start", None), options.pop("goal", None)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}: navrl takes `start` and `goal`")
        if self.facts.procedural:
            index = self._episodes // self.facts.resample_every
            self._env.use_layout(_navrl.training_layout_seed(self._run_seed, index))
        if start is None:
            if goal is not None:
                raise ValueError("reset option `goal` needs `start` too")
            depth, goal_features = self._env.reset(episode_seed)
        else:
            depth, goal_features = self._env.reset_to(int(start), None if goal is None else int(goal), episode_seed)
        self._episodes += 1
        pose, min_range = self._env.pose()
        info = {"pose": np.array(pose, np.float32), "min_range": float(min_range)}
        return self._observation(depth, goal_features), info

    def step(self, action):
        depth, goal_features, reward, terminated, truncated, collided, reached, pose, min_range, goal_distance = self._env.step(int(action))
        info = {
            "collision": collided,
            "goal_reached": reached,
            "pose": np.array(pose, np.float32),
            "min_range": float(min_range),
        }
        if goal_distance is not None:
            info["goal_distance"] = float(goal_distance)
        return self._observation(depth, goal_features), float(reward), terminated, truncated, info

    def render(self):
        """The newest depth frame as a grey [H, W, 3] uint8 image (near dark), with render_mode="rgb_array"."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() without a render_mode: make the env with render_mode='rgb_array'")
            return None
        frame = np.asarray(self._env.newest_frame())
        grey = np.floor(frame * np.float32(255) + 0.5).clip(0, 255).astype(np.uint8)
        return np.repeat(grey[:, :, None], 3, axis=2)

    def _observation(self, depth, features) -> dict:
        return split_features(self.facts, {"depth": depth}, features)

    def __repr__(self) -> str:
        return f"NavrlEnv(world={self.facts.world!r}, {self.facts.width}x{self.facts.height}, renderer={self.facts.renderer!r})"


class DepthObservation(gymnasium.ObservationWrapper):
    """Only the depth stack, as a ``Box`` image (for Stable-Baselines3's ``CnnPolicy`` and
    other image-only learners); refuses a world with goals, whose goal features it would drop."""

    def __init__(self, env: gymnasium.Env):
        super().__init__(env)
        if "goal" in env.observation_space.spaces or "sectors" in env.observation_space.spaces:
            raise ValueError("DepthObservation would drop the goal features or range sectors: use a Dict-observation policy")
        self.observation_space = env.observation_space["depth"]

    def observation(self, observation):
        return observation["depth"]
