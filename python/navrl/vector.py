"""NavrlVectorEnv: N navrl environments stepped in one call, as a ``gymnasium.vector.VectorEnv``."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from navrl import _navrl
from navrl.env import EnvFacts, check_obs_dtype, env_options, observation_space, split_features


class NavrlVectorEnv(VectorEnv):
    """``num_envs`` environments of one world, stepped by navrl's ``VecEnv``: physics in
    parallel on ``threads`` worker threads (0: one per core), every view rendered in one call,
    the GIL released meanwhile. The keyword arguments are :class:`navrl.NavrlEnv`'s.

    Autoreset is same-step (``metadata["autoreset_mode"]``): an env whose episode ends is reset
    within that ``step``, which returns the new episode's first observation and puts the last
    one in ``infos["final_obs"]`` (and its info in ``infos["final_info"]``), as Gymnasium's
    ``SyncVectorEnv(autoreset_mode=SAME_STEP)`` does. ``reset(seed=s)`` gives env i the
    episodes of a ``NavrlEnv`` reset with seed ``s + i`` (the same bits, episode after episode).

    The envs share one renderer and so one scene: on a procedural world they play one layout,
    drawn at ``reset`` (for a layout per env, use ``gymnasium.vector.SyncVectorEnv`` over
    ``NavrlEnv``s), and camera height jitter is refused.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        world: str | None = None,
        *,
        reward: str | None = None,
        width: int | None = None,
        height: int | None = None,
        profile: str | None = None,
        renderer: str = "cpu",
        obs_dtype: str = "uint8",
        config: str | None = None,
        threads: int = 0,
        **options: Any,
    ):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        uint8 = check_obs_dtype(obs_dtype)
        self._venv = _navrl.VecEnv(int(num_envs), world, config, env_options(reward, width, height, profile, renderer, options), uint8, int(threads))
        self.facts = EnvFacts(**self._venv.facts())
        self.num_envs = int(num_envs)
        self.single_observation_space = observation_space(self.facts, uint8)
        self.single_action_space = spaces.Discrete(len(self.facts.actions))
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs = [None] * self.num_envs
        self._run_seed: int | None = None
        # Every env has every info key: one read-only mask serves them all.
        self._every = np.ones(self.num_envs, bool)
        self._every.flags.writeable = False

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}: a NavrlVectorEnv takes none")
        if seed is None:
            seeds = [int(s) for s in np.random.SeedSequence().generate_state(self.num_envs, np.uint64) >> np.uint64(1)]
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = [int(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset: {len(seeds)} seeds for {self.num_envs} envs")
        # Each env's later episodes draw their seeds as a NavrlEnv seeded alike would.
        self._rngs = [seeding.np_random(s)[0] for s in seeds]
        if self.facts.procedural:
            self._run_seed = seeds[0]
            self._venv.use_layout(_navrl.training_layout_seed(self._run_seed, 0))
        depth, goal = self._venv.reset_all(seeds)
        return self._observation(depth, goal), {}

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.dtype.kind not in "iu" or actions.size != self.num_envs:
            raise ValueError(f"step takes {self.num_envs} integer actions, got {actions.size} of dtype {actions.dtype}")
        depth, goal, reward, terminated, truncated, collided, reached, pose, min_range, goal_distance = self._venv.step(actions.ravel().tolist())
        every = self._every
        infos = {
            "collision": collided,
            "goal_reached": reached,
            "pose": pose,
            "min_range": min_range,
            "_collision": every,
            "_goal_reached": every,
            "_pose": every,
            "_min_range": every,
        }
        if self.facts.has_goal:
            infos["goal_distance"] = goal_distance
            infos["_goal_distance"] = every
        done = np.flatnonzero(terminated | truncated) if terminated.any() or truncated.any() else ()
        for i in done:
            final_obs = split_features(self.facts, {"depth": depth[i].copy()}, None if goal is None else goal[i].copy())
            final_info = {key: infos[key][i] for key in ("collision", "goal_reached", "pose", "min_range", "goal_distance") if key in infos}
            infos = self._add_info(infos, {"final_obs": final_obs, "final_info": final_info}, int(i))
            new_depth, new_goal = self._venv.reset_one(int(i), int(self._rngs[i].integers(2**63)))
            depth[i] = new_depth
            if goal is not None:
                goal[i] = new_goal
        return self._observation(depth, goal), reward, terminated, truncated, infos

    def bench_rust(self, steps: int, seed: int = 0) -> tuple[int, float]:
        """Steps the same envs from Rust alone (random actions, resets as needed): (steps, seconds)."""
        return self._venv.bench(int(steps), int(seed))

    def _observation(self, depth, features) -> dict:
        return split_features(self.facts, {"depth": depth}, features)

    def __repr__(self) -> str:
        return f"NavrlVectorEnv({self.num_envs} x world={self.facts.world!r}, {self.facts.width}x{self.facts.height})"
