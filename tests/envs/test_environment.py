"""The Gymnasium environments: the API (check_env), the trials they start, their steps, rewards and episode ends."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ropeplan.envs
from ropeplan.envs import ENV_IDS, RopeEnv
from ropeplan.sim import Instability, InstabilityKind, configure_scene, scene_by_name
from ropeplan.sim.render import RenderingUnavailable
from ropeplan.tasks.acceptance import make_task_trial
from ropeplan.tasks.registry import robot_model
from tests.scenes import ANY

# Untangle seed 0: its first generated state fails the trial checks, so a reset to it also replays the generator's
# redraw (trial.attempts == 2)
SEED = 0
# what check_env says of every one of our environments, by design: the joint velocities have no known bound (the
# only infinite bounds of the observation space), and by default the action Box is the actuators' ranges
# (normalized_actions=True gives [-1, 1])
UNBOUNDED = ("minimum value is -infinity", "maximum value is infinity")
RAW_ACTIONS = ("symmetric and normalized space",)
EXPECTED_WARNINGS = UNBOUNDED + RAW_ACTIONS


@pytest.fixture(scope="module")
def untangle():
    env = gymnasium.make("ropeplan/Untangle-v0", scene_settings=ANY)
    yield env
    env.close()


def _checked(env: gymnasium.Env, expected: tuple[str, ...] = EXPECTED_WARNINGS, **kwargs) -> list[str]:
    """check_env's warnings that are not among the expected ones."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, **kwargs)
    return [str(w.message) for w in caught if not any(e in str(w.message) for e in expected)]


@pytest.mark.parametrize("normalized", [False, True])
@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_every_environment_passes_check_env(env_id, normalized):
    # with the task's own trials: check_env resets with seeds 123 and None, and Untangle's default environment
    # draws its trials from the trial bank, so no reset runs the trap test
    env = gymnasium.make(env_id, normalized_actions=normalized)
    try:
        assert _checked(env, UNBOUNDED if normalized else EXPECTED_WARNINGS, skip_render_check=True) == []
        infinite = [k for k, box in env.observation_space.items() if not np.all(np.isfinite(getattr(box, "low", 0)))]
        assert infinite == ["qvel"]
    finally:
        env.close()


def test_untangle_draws_its_trials_from_the_bank_and_a_seed_draws_the_same_trial_again():
    from ropeplan.tasks.acceptance import RULE_VERSION
    from ropeplan.tasks.bank import banked_seeds, lookup

    env = gymnasium.make("ropeplan/Untangle-v0")
    other = gymnasium.make("ropeplan/Untangle-v0")
    try:
        scene = env.unwrapped.scene
        pool = banked_seeds(scene, robot_model("val"), rule=RULE_VERSION)
        assert env.unwrapped.trial_seeds == tuple(pool) and set(range(12)) <= set(pool)
        drawn = [env.reset(seed=s)[1]["trial_seed"] for s in (5, 6, 5)]
        assert drawn[0] == drawn[2] and all(d in pool for d in drawn)
        assert other.reset(seed=5)[1]["trial_seed"] == drawn[0]
        # the banked draw is the accepted attempt
        trial = env.unwrapped.trial
        assert trial.attempts == lookup(scene, trial.seed, robot_model("val"), rule=RULE_VERSION)["attempt"]
    finally:
        env.close()
        other.close()


def test_untangle_passes_check_env_with_its_render_mode():
    env = gymnasium.make("ropeplan/Untangle-v0", scene_settings=ANY, render_mode="rgb_array", width=160, height=120)
    try:
        try:
            unexpected = _checked(env)
        except RenderingUnavailable as exc:  # pragma: no cover - depends on the machine's GL
            pytest.skip(str(exc))
        assert unexpected == []
        env.reset(options={"trial": SEED})
        frame = env.render()
        assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 10
    finally:
        env.close()


def test_reset_with_a_seed_starts_the_trial_of_ropeplan_run(untangle):
    obs, info = untangle.reset(options={"trial": SEED})
    # what `ropeplan run untangle --seed 0 --scene acceptance=any` runs on: ropeplan.tasks.experiment.prepare
    # (less OMPL's seeding)
    scene = configure_scene(scene_by_name("untangle"), ANY)
    trial = make_task_trial(scene, SEED, robot=robot_model("val"))
    assert info["trial_seed"] == SEED and info["attempts"] == trial.attempts == 2
    world = untangle.unwrapped.world
    # the whole integration state (time, qpos, qvel, actuators, controls, warm start, active grasps) and the grasps'
    # anchors are the trial's, bit for bit
    now = world.snapshot()
    np.testing.assert_array_equal(now.state, trial.initial.state)
    np.testing.assert_array_equal(now.eq_data, trial.initial.eq_data)
    # positions are read after recomputing them from that state (a freshly generated world still shows the ones of
    # its last physics step's start, 0.02 s earlier, until it steps again)
    trial.world.restore(trial.initial)
    np.testing.assert_array_equal(obs["rope"], trial.world.rope_points())
    assert world.signature() == trial.signature
    assert info["signature"] == [list(e) for e in trial.signature.elements]
    np.testing.assert_array_equal(obs["goal"], trial.scene.goal_point)


def _replay(env: gymnasium.Env, actions: np.ndarray) -> list:
    obs, _ = env.reset(options={"trial": SEED})
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        out.append((obs, reward, terminated, truncated))
    return out


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(np.array_equal(a, b))


def test_a_seed_and_its_actions_replay_exactly_in_this_and_in_a_new_environment(untangle):
    untangle.action_space.seed(1)
    actions = np.array([untangle.action_space.sample() for _ in range(5)])
    first = _replay(untangle, actions)
    assert _same(first, _replay(untangle, actions))  # the kept trial, restored
    fresh = gymnasium.make("ropeplan/Untangle-v0", scene_settings=ANY)
    try:
        assert _same(first, _replay(fresh, actions))  # a trial generated anew
    finally:
        fresh.close()


def test_100_random_steps_on_untangle(untangle):
    obs, _ = untangle.reset(options={"trial": SEED})
    untangle.action_space.seed(SEED)
    start = obs["rope"]
    for k in range(1, 101):
        obs, reward, terminated, truncated, info = untangle.step(untangle.action_space.sample())
        assert obs in untangle.observation_space
        assert np.isfinite(reward) and reward == pytest.approx(-sum(info["cost_terms"].values()))
        assert info["iteration"] == k and not truncated  # the limit is 300
        assert terminated == info["is_success"] and info["reason"] in ("", "reached")
        if terminated:
            break
    assert np.abs(obs["rope"] - start).max() > 0.01  # the agent moved the cable


def test_the_reward_is_minus_the_point_reaching_cost_of_the_step(untangle):
    obs, _ = untangle.reset(options={"trial": SEED})
    env = untangle.unwrapped
    world = env.world
    action = np.zeros(untangle.action_space.shape, dtype=np.float32)
    grasps = world.grasp_locs()
    obs, reward, *_, info = untangle.step(action)
    # the keypoint (the tip, loc 1) term: its distance to the goal after the step; held grasps: the start's
    assert info["cost_terms"]["keypoint"] == pytest.approx(np.linalg.norm(obs["keypoint"] - obs["goal"]), rel=1e-9)
    assert info["grasps"] == grasps == {"left": None, "right": 1.0}
    assert info["cost_terms"]["smoothness"] == 0.0 and info["cost_terms"]["unstable"] == 0.0
    assert reward == pytest.approx(-sum(info["cost_terms"].values()))


def test_the_iteration_limit_truncates():
    env = gymnasium.make("ropeplan/Threading-v0", max_iterations=2)
    try:
        env.reset(options={"trial": SEED})
        zero = np.zeros(env.action_space.shape, dtype=np.float32)
        assert env.step(zero)[3] is False
        *_, terminated, truncated, info = env.step(zero)
        assert (terminated, truncated, info["reason"]) == (False, True, "iteration limit")
    finally:
        env.close()


def test_the_keypoint_at_the_goal_terminates_with_success(untangle, monkeypatch):
    untangle.reset(options={"trial": SEED})
    env = untangle.unwrapped
    monkeypatch.setattr(env, "target", lambda: env.world.keypoint())  # the goal moved onto the tip
    *_, terminated, truncated, info = untangle.step(np.zeros(untangle.action_space.shape, dtype=np.float32))
    assert (terminated, truncated, info["is_success"], info["reason"]) == (True, False, True, "reached")


def test_threading_aims_at_the_next_fixture_and_needs_the_signature_for_success(monkeypatch):
    env = gymnasium.make("ropeplan/Threading-v0")
    try:
        obs, info = env.reset(options={"trial": SEED})
        world = env.unwrapped.world
        np.testing.assert_allclose(obs["goal"], world.skeleton["loop1"].mean(axis=0))
        assert obs["subgoal"] == 0 and info["signature"] == [[0, 0, 0]]
        # the tip at the goal with no fixture threaded is not a success
        monkeypatch.setattr(env.unwrapped, "target", lambda: world.keypoint())
        *_, terminated, _, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        assert terminated is False and info["stage"] == 0
        assert set(info["cost_terms"]) >= {"field", "torso"}  # the threading cost
    finally:
        env.close()


def test_an_unstable_step_ends_the_episode_in_its_last_stable_state(untangle, monkeypatch):
    obs, _ = untangle.reset(options={"trial": SEED})
    world = untangle.unwrapped.world

    def diverge(ctrl, duration=None):
        world.data.qpos[:] = np.nan
        world.instability = Instability(InstabilityKind.NON_FINITE, float(world.data.time))
        return False

    monkeypatch.setattr(world, "control_step", diverge)
    after, reward, terminated, truncated, info = untangle.step(np.zeros(untangle.action_space.shape, np.float32))
    assert (terminated, truncated, info["is_success"]) == (True, False, False)
    assert info["reason"] == f"unstable: non-finite state at t = {world.data.time:.3f} s"
    assert _same(after, obs)  # the state before the step, put back
    assert info["cost_terms"]["unstable"] == 100.0 and reward <= -100.0
    with pytest.raises(RuntimeError, match="the episode has ended"):
        untangle.step(np.zeros(untangle.action_space.shape, np.float32))


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="task: expected one of"):
        RopeEnv("knots")
    with pytest.raises(ValueError, match="render_mode: expected None or one of"):
        RopeEnv("pulling", render_mode="human")
    with pytest.raises(ValueError, match="scene setting 'nope'"):
        RopeEnv("pulling", scene_settings={"nope": 1})
    env = RopeEnv("pulling")
    with pytest.raises(RuntimeError, match="step: call reset"):
        env.step(np.zeros(env.action_space.shape, np.float32))
    env.reset(options={"trial": 1})
    with pytest.raises(ValueError, match="action: expected 18 finite joint velocities"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="seed: expected an integer seed"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match=r"options\['trial'\]: expected an integer seed"):
        env.reset(options={"trial": 1.5})
    with pytest.raises(ValueError, match=r"options: expected keys among \['trial'\], got \['seed'\]"):
        env.reset(options={"seed": 1})
    with pytest.raises(ValueError, match="trial_seeds: expected at least one seed"):
        RopeEnv("pulling", trial_seeds=[])
    with pytest.raises(ValueError, match="trial_seeds: expected an integer seed"):
        RopeEnv("pulling", trial_seeds=[3, -2])
    with pytest.raises(ValueError, match="trial_seeds: expected seeds"):
        RopeEnv("pulling", trial_seeds="0-9")


def test_the_ids_are_registered_on_import_and_nothing_else_imports_gymnasium():
    assert {i: gymnasium.spec(i).kwargs for i in ENV_IDS} == {i: {"task": t} for i, t in ENV_IDS.items()}
    assert ropeplan.envs.RopeEnv is RopeEnv
    code = "import sys, ropeplan.cli, ropeplan.bench.runner; print('gymnasium' in sys.modules)"
    src = Path(ropeplan.envs.__file__).parents[2]
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "PYTHONPATH": str(src)},
    )
    assert out.stdout.strip() == "False"


def test_the_random_agent_example_runs(tmp_path, capsys):
    import runpy

    example = Path(__file__).resolve().parents[2] / "examples" / "random_agent.py"
    main = runpy.run_path(str(example))["main"]
    assert main(["--env", "ropeplan/Pulling-v0", "--seed", "1", "--steps", "3"]) == 0
    out = capsys.readouterr().out
    assert "ropeplan/Pulling-v0 trial 1" in out and "3 steps" in out


def test_gymnasiums_standard_wrappers_and_vector_envs_take_them():
    flat = gymnasium.wrappers.FlattenObservation(gymnasium.make("ropeplan/Untangle-v0", scene_settings=ANY))
    obs, _ = flat.reset(options={"trial": SEED})
    assert obs.ndim == 1 and obs in flat.observation_space
    scaled = gymnasium.wrappers.RescaleAction(
        gymnasium.make("ropeplan/Untangle-v0", scene_settings=ANY), np.float32(-1), np.float32(1)
    )
    scaled.reset(options={"trial": SEED})
    *_, info = scaled.step(np.ones(scaled.action_space.shape, np.float32))  # every actuator at its upper limit
    assert info["iteration"] == 1
    vec = gymnasium.make_vec("ropeplan/Untangle-v0", num_envs=2, vectorization_mode="sync", scene_settings=ANY)
    obs, info = vec.reset(seed=[SEED, SEED + 1])
    # each sub-environment draws its trial from its own seeded generator, as a single one seeded alike does
    alone = []
    for s in (SEED, SEED + 1):
        single = gymnasium.make("ropeplan/Untangle-v0", scene_settings=ANY)
        alone.append(single.reset(seed=s)[1]["trial_seed"])
        single.close()
    assert obs["rope"].shape == (2, 12, 3) and list(info["trial_seed"]) == alone
    for env in (flat, scaled, vec):
        env.close()
