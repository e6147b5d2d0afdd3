"""The environments vectorised: Sync and Async vector environments (worker processes, each with its own world),
normalised actions, and the example that measures steps per second."""

from __future__ import annotations

import functools
import importlib.util
import pickle
from pathlib import Path

import gymnasium
import numpy as np

import ropeplan.envs  # noqa: F401  (registers the environments)
from ropeplan.envs import RopeEnv

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "vector_envs.py"
# Pulling: the cheapest world (no skeleton, any seed is a trial in tens of milliseconds)
ENV_ID = "ropeplan/Pulling-v0"


def _rollout(envs: gymnasium.vector.VectorEnv, steps: int) -> list[dict[str, np.ndarray]]:
    """Observations of ``steps`` steps of the same seeded actions, after a seeded reset."""
    envs.action_space.seed(3)
    obs, _ = envs.reset(seed=11)  # environment k's generator is seeded with 11 + k: two different trials
    out = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = envs.step(envs.action_space.sample())
        assert np.all(np.isfinite(reward)) and not np.any(terminated | truncated)
        out.append(obs)
    return out


def test_sync_and_async_vector_environments_step_the_same_worlds():
    sync = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", normalized_actions=True)
    # spawn: each worker imports ropeplan afresh and builds its own world, nothing copied from this process
    asyn = gymnasium.make_vec(
        ENV_ID, num_envs=2, vectorization_mode="async", vector_kwargs={"context": "spawn"}, normalized_actions=True
    )
    try:
        assert sync.single_action_space == gymnasium.spaces.Box(-1.0, 1.0, shape=(18,), dtype=np.float32)
        assert asyn.single_observation_space == sync.single_observation_space
        first, second = _rollout(sync, 3), _rollout(asyn, 3)
        assert first[0]["rope"].shape == (2, 18, 3)
        assert not np.array_equal(first[0]["rope"][0], first[0]["rope"][1])  # two trials
        assert not np.array_equal(first[-1]["qpos"], first[0]["qpos"])  # the robots moved
        for a, b in zip(first, second, strict=True):  # a world in a worker steps exactly as one here
            for key in a:
                np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        assert all(sync.single_observation_space.contains({k: v[0] for k, v in obs.items()}) for obs in first)
    finally:
        sync.close()
        asyn.close()


def test_a_normalised_action_is_the_raw_action_it_maps_to():
    raw, norm = RopeEnv("pulling"), RopeEnv("pulling", normalized_actions=True)
    try:
        low, high = raw.action_space.low.astype(np.float64), raw.action_space.high.astype(np.float64)
        a = np.linspace(-1.0, 1.0, 18).astype(np.float32)  # both ends and values between
        raw.reset(options={"trial": 0})
        norm.reset(options={"trial": 0})
        got = norm.step(a)[0]
        want = raw.step(low + (a.astype(np.float64) + 1.0) * 0.5 * (high - low))[0]
        np.testing.assert_allclose(got["qpos"], want["qpos"], atol=1e-6)
        np.testing.assert_allclose(got["rope"], want["rope"], atol=1e-6)
    finally:
        raw.close()
        norm.close()


def test_the_factory_pickles_and_an_environment_makes_no_renderer_until_it_renders():
    factory = functools.partial(RopeEnv, "pulling", normalized_actions=True, render_mode="rgb_array")
    env = pickle.loads(pickle.dumps(factory))()
    try:
        assert env._renderer is None  # no GL context until render(): a parent that only reads the spaces has none
        env.reset(options={"trial": 0})
        assert env._renderer is None
    finally:
        env.close()


def test_the_example_steps_vectorised_environments_and_reports_steps_per_second():
    spec = importlib.util.spec_from_file_location("vector_envs", EXAMPLE)
    assert spec is not None and spec.loader is not None
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    result = example.measure(ENV_ID, num_envs=2, steps=3, mode="sync", seed=0)
    assert result["num_envs"] == 2 and result["steps"] == 3 and result["env_steps_per_s"] > 0
    assert result["obs_rope_shape"] == [2, 18, 3]
