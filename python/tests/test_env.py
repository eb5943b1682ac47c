"""The navrl Python package against Gymnasium's checker, navrl's own bits and its error messages.

Run: pip install ./python && pytest python/tests (the CI runs it, .ci/run)."""

import json
import pathlib

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import navrl

GOLDEN = pathlib.Path(__file__).resolve().parents[2] / "tests" / "golden" / "env_trace.json"


def fnv1a64(h: int, data: bytes) -> int:
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def test_fnv1a_reference_values():
    # The same published vectors tests/suite/env_trace.rs checks on the Rust side.
    assert fnv1a64(0xCBF29CE484222325, b"a") == 0xAF63DC4C8601EC8C
    assert fnv1a64(0xCBF29CE484222325, b"foobar") == 0x85944171F73967E8


def trace(world: str, reward: str, seed: int, max_steps: int) -> tuple[str, int]:
    """tests/suite/env_trace.rs's digest of one episode, played through gymnasium.make."""
    env = gymnasium.make("navrl/World-v0", world=world, reward=reward, renderer="cpu", obs_dtype="float32")
    obs, _ = env.reset(seed=seed)
    h = fnv1a64(0xCBF29CE484222325, obs["depth"].astype("<f4").tobytes())
    if "goal" in obs:
        h = fnv1a64(h, obs["goal"].astype("<f4").tobytes())
    steps = 0
    for k in range(max_steps):
        obs, r, terminated, truncated, _ = env.step((7 * k + 3) % 10)
        steps += 1
        h = fnv1a64(h, obs["depth"][-1].astype("<f4").tobytes())
        h = fnv1a64(h, np.float32(r).astype("<f4").tobytes())
        h = fnv1a64(h, bytes([int(terminated), int(truncated)]))
        if "goal" in obs:
            h = fnv1a64(h, obs["goal"].astype("<f4").tobytes())
        if terminated or truncated:
            break
    return f"{h:016x}", steps


def test_same_seed_same_bits_as_the_rust_env():
    golden = json.loads(GOLDEN.read_text())
    for ep in golden["episodes"]:
        digest, steps = trace(ep["world"], ep["reward"], ep["seed"], golden["max_steps"])
        assert (digest, steps) == (ep["fnv1a64"], ep["steps"]), ep


@pytest.mark.parametrize("env_id", ["navrl/Obstacles-v0", "navrl/Navigation-v0", "navrl/ProceduralObstacles-v0"])
def test_gymnasium_env_checker(env_id):
    env = gymnasium.make(env_id, renderer="cpu")
    check_env(env.unwrapped, skip_render_check=True)
    check_env(gymnasium.make(env_id, renderer="cpu", obs_dtype="float32").unwrapped, skip_render_check=True)


def test_spaces_info_and_endings():
    env = gymnasium.make("navrl/Navigation-v0", renderer="cpu")
    assert env.action_space == gymnasium.spaces.Discrete(10)
    assert env.observation_space["depth"].shape == (4, 64, 80)
    assert env.observation_space["goal"].shape == (2,)
    obs, info = env.reset(seed=5)
    assert obs["depth"].dtype == np.uint8 and env.observation_space.contains(obs)
    assert set(info) == {"pose", "min_range"}
    ended = False
    for _ in range(400):
        obs, r, terminated, truncated, info = env.step(7)
        assert set(info) >= {"collision", "goal_reached", "pose", "min_range", "goal_distance"}
        assert isinstance(r, float) and isinstance(terminated, bool) and isinstance(truncated, bool)
        if terminated or truncated:
            ended = True
            # Straight ahead at 0.4 m/s ends in a collision or at the goal, never by the step limit here.
            assert terminated and (info["collision"] or info["goal_reached"]), info
            break
    assert ended


def test_uint8_depth_is_the_quantised_float_depth():
    a = gymnasium.make("navrl/Obstacles-v0", renderer="cpu")
    b = gymnasium.make("navrl/Obstacles-v0", renderer="cpu", obs_dtype="float32")
    oa, _ = a.reset(seed=2)
    ob, _ = b.reset(seed=2)
    for k in range(12):
        # navrl's replay quantisation: round(x * 255) half away from zero, x * 255 in float32.
        y = (ob["depth"] * np.float32(255)).astype(np.float64)
        assert np.array_equal(oa["depth"], np.floor(y + 0.5).clip(0, 255).astype(np.uint8)), k
        oa, *_ = a.step(k % 10)
        ob, *_ = b.step(k % 10)


def test_vector_env_equals_single_envs_across_autoresets():
    n = 3
    venv = gymnasium.make_vec("navrl/Obstacles-v0", num_envs=n, vectorization_mode="vector_entry_point", renderer="cpu")
    singles = [gymnasium.make("navrl/Obstacles-v0", renderer="cpu") for _ in range(n)]
    vobs, _ = venv.reset(seed=40)
    sobs = [e.reset(seed=40 + i)[0] for i, e in enumerate(singles)]
    resets = 0
    for k in range(80):
        actions = np.array([(k + 3 * i) % 10 for i in range(n)])
        vobs, vr, vterm, vtrunc, infos = venv.step(actions)
        for i, e in enumerate(singles):
            o, r, term, trunc, info = e.step(int(actions[i]))
            assert (vr[i], vterm[i], vtrunc[i]) == (np.float32(r), term, trunc), (k, i)
            if term or trunc:
                resets += 1
                assert infos["_final_obs"][i]
                assert np.array_equal(infos["final_obs"][i]["depth"], o["depth"])
                assert infos["final_info"]["collision"][i] == info["collision"]
                o, _ = e.reset()
            assert np.array_equal(vobs["depth"][i], o["depth"]), (k, i)
    assert resets >= 3  # the comparison crossed episode boundaries


def test_bad_options_name_the_option():
    with pytest.raises(navrl.NavrlError, match="widht"):
        gymnasium.make("navrl/Obstacles-v0", widht=80)
    with pytest.raises(navrl.NavrlError, match="env.width"):
        gymnasium.make("navrl/Obstacles-v0", width=3)
    with pytest.raises(navrl.NavrlError, match="needs a world with goals"):
        gymnasium.make("navrl/Obstacles-v0", reward="negative")
    with pytest.raises(navrl.NavrlError, match="no_such_world"):
        gymnasium.make("navrl/World-v0", world="no_such_world")
    with pytest.raises(navrl.NavrlError, match="test suite"):
        gymnasium.make("navrl/World-v0", world="procedural_obstacles_test")
    with pytest.raises(ValueError, match="obs_dtype"):
        gymnasium.make("navrl/Obstacles-v0", obs_dtype="int16")
    env = gymnasium.make("navrl/Obstacles-v0", renderer="cpu")
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(seed=0, options={"strat": 1})
    env.reset(seed=0)
    with pytest.raises(navrl.NavrlError, match="out of range"):
        env.unwrapped.step(10)


def test_config_and_listed_starts():
    # quick.toml's [env] as the base, an option over it.
    env = navrl.NavrlEnv(config="quick", renderer="cpu", width=40, height=32)
    assert env.observation_space["depth"].shape == (4, 32, 40)
    obs, info = env.reset(seed=1, options={"start": 2})
    other, info2 = env.reset(seed=9, options={"start": 2})
    # Listed start 2 both times: the same pose, whatever the seed.
    assert np.array_equal(info["pose"], info2["pose"])


def test_render_and_depth_wrapper():
    env = gymnasium.make("navrl/Obstacles-v0", renderer="cpu", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (64, 80, 3) and frame.dtype == np.uint8
    wrapped = navrl.DepthObservation(gymnasium.make("navrl/Obstacles-v0", renderer="cpu"))
    obs, _ = wrapped.reset(seed=0)
    assert obs.shape == (4, 64, 80) and wrapped.observation_space.contains(obs)
    with pytest.raises(ValueError, match="goal"):
        navrl.DepthObservation(gymnasium.make("navrl/Navigation-v0", renderer="cpu"))


def test_range_sectors_scale_sets_the_readings_and_the_space():
    # range_sectors_scale = 4: every reading is 4x the unscaled one, and the space says so.
    env = gymnasium.make("navrl/Obstacles-v0", renderer="cpu", range_sectors=8, range_sectors_scale=4.0, obs_dtype="float32")
    plain = gymnasium.make("navrl/Obstacles-v0", renderer="cpu", range_sectors=8, obs_dtype="float32")
    assert env.observation_space["sectors"].high.max() == 4.0
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=5)
    ref, _ = plain.reset(seed=5)
    for k in range(20):
        assert np.array_equal(obs["sectors"], np.float32(4.0) * ref["sectors"]), k
        assert env.observation_space["sectors"].contains(obs["sectors"])
        obs, _, term, trunc, _ = env.step(k % 10)
        ref, _, rterm, rtrunc, _ = plain.step(k % 10)
        assert (term, trunc) == (rterm, rtrunc)
        if term or trunc:
            obs, _ = env.reset(seed=50 + k)
            ref, _ = plain.reset(seed=50 + k)


def test_odometry_follows_the_sectors_and_reads_the_wheels():
    # odometry = true: (v / 0.4, w / (pi/6)) after the sectors; at rest after a reset, then the
    # wheels approach the command under the acceleration limits.
    env = gymnasium.make("navrl/Navigation-v0", renderer="cpu", range_sectors=8, odometry=True, obs_dtype="float32")
    assert env.observation_space["odometry"].shape == (2,) and env.observation_space["sectors"].shape == (8,)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert np.array_equal(obs["odometry"], np.zeros(2, np.float32))
    # action 5 = (0.4 m/s, +pi/6 rad/s): v reaches 0.4 in two steps (1 m/s^2 x 0.2 s per step)
    obs, *_ = env.step(5)
    assert abs(obs["odometry"][0] - 0.5) < 1e-5 and obs["odometry"][1] > 0.0
    obs, *_ = env.step(5)
    assert abs(obs["odometry"][0] - 1.0) < 1e-5 and abs(obs["odometry"][1] - 1.0) < 1e-5
    assert env.observation_space["odometry"].contains(obs["odometry"])


def test_range_sectors_reach_python_as_the_rust_env_computes_them():
    # 8 sectors on navigation: the goal keeps its two features, the sectors follow in their own key.
    env = gymnasium.make("navrl/Navigation-v0", renderer="cpu", range_sectors=8, obs_dtype="float32")
    assert env.observation_space["sectors"].shape == (8,) and env.observation_space["goal"].shape == (2,)
    check_env(env.unwrapped, skip_render_check=True)
    plain = gymnasium.make("navrl/Navigation-v0", renderer="cpu", obs_dtype="float32")
    obs, info = env.reset(seed=3)
    ref, _ = plain.reset(seed=3)
    seen_near = False
    for k in range(40):
        # The sectors add an input and change nothing else: same depth and goal.
        assert np.array_equal(obs["depth"], ref["depth"]) and np.array_equal(obs["goal"], ref["goal"]), k
        assert env.observation_space["sectors"].contains(obs["sectors"])
        # The sectors cover the ring: their minimum is the ring's nearest range, capped at 1 m.
        assert obs["sectors"].min() == np.float32(min(info["min_range"], 1.0)), (k, obs["sectors"], info["min_range"])
        seen_near |= bool((obs["sectors"] < 1.0).any())
        obs, r, term, trunc, info = env.step(k % 10)
        ref, rr, rterm, rtrunc, _ = plain.step(k % 10)
        assert (r, term, trunc) == (rr, rterm, rtrunc)
        if term or trunc:
            obs, info = env.reset(seed=100 + k)
            ref, _ = plain.reset(seed=100 + k)
    assert seen_near
    # The vector env splits the same features per env, final observations included.
    venv = gymnasium.make_vec("navrl/Obstacles-v0", num_envs=2, vectorization_mode="vector_entry_point", renderer="cpu", range_sectors=4)
    single = gymnasium.make("navrl/Obstacles-v0", renderer="cpu", range_sectors=4)
    vobs, _ = venv.reset(seed=9)
    sobs, _ = single.reset(seed=9)
    assert "goal" not in vobs and vobs["sectors"].shape == (2, 4)
    assert np.array_equal(vobs["sectors"][0], sobs["sectors"])
    ended = 0
    for k in range(60):
        vobs, _, vterm, vtrunc, infos = venv.step(np.array([k % 10, 0]))
        sobs, _, term, trunc, _ = single.step(k % 10)
        if term or trunc:
            ended += 1
            assert np.array_equal(infos["final_obs"][0]["sectors"], sobs["sectors"])
            sobs, _ = single.reset()
        assert np.array_equal(vobs["sectors"][0], sobs["sectors"]), k
    assert ended >= 1
