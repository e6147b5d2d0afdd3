"""The Untangle trap test (``acceptance="trap"``): rejected states are redrawn, verdicts are cached."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

import ropeplan.tasks.acceptance as acceptance
from ropeplan.sim import UntangleScene, configure_scene, make_trial
from tests.scenes import UNTANGLE_ANY


def test_a_trap_scene_refuses_to_be_made_without_its_test():
    scene = UntangleScene(acceptance="trap")
    with pytest.raises(ValueError, match="acceptance='trap' needs the acceptance test"):
        make_trial(scene, 0)


@pytest.mark.parametrize(
    ("setting", "value", "match"),
    [("acceptance", "maybe", "acceptance: expected one of"), ("trap_budget", 0, "trap_budget: expected a positive")],
)
def test_the_acceptance_settings_are_checked(setting, value, match):
    with pytest.raises(ValueError, match=match):
        configure_scene(UntangleScene(), {setting: value})


def test_a_rejected_attempt_is_redrawn_from_the_same_generator_and_the_state_is_restored():
    plain = make_trial(UNTANGLE_ANY, 6)
    seen = []

    starts = {}

    def accept(world, attempt):
        seen.append(attempt)
        starts[attempt] = world.snapshot().state.tobytes()
        world.data.qpos[:] += 0.1  # the test may move the world; the trial must not keep that
        return "not a trap (test)" if attempt == plain.attempts else None

    trial = make_trial(UNTANGLE_ANY, 6, accept=accept)
    # the test sees only states that passed the checks: the plain trial's, rejected, then the next valid draw
    assert seen[0] == plain.attempts and len(seen) == 2 and trial.attempts == seen[1] > plain.attempts
    assert trial.rejected[-1] == f"attempt {plain.attempts}: not a trap (test)"
    assert trial.world.snapshot().state.tobytes() == trial.initial.state.tobytes()
    assert starts[trial.attempts] == trial.initial.state.tobytes()  # the test saw the state the trial starts from
    assert trial.scene != plain.scene  # a new draw: another rack
    again = make_trial(UNTANGLE_ANY, 6, accept=lambda w, a: "not a trap (test)" if a == plain.attempts else None)
    assert again.scene == trial.scene and again.initial.state.tobytes() == trial.initial.state.tobytes()


def test_trap_verdicts_are_run_once_and_then_read_from_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(acceptance.CACHE_ENV, str(tmp_path))
    runs = []

    def fake_mppi_alone(world, *, seed, iterations):
        runs.append((seed, iterations))
        return SimpleNamespace(success=len(runs) == 1, iterations=44)

    monkeypatch.setattr(acceptance, "mppi_alone", fake_mppi_alone)
    scene = UntangleScene(acceptance="trap", trap_budget=120)
    first = acceptance.make_task_trial(scene, 6)
    assert runs == [(6, 120), (6, 120)]  # the first draw "reached the goal", the second did not
    assert first.rejected[-1].endswith("not a trap: MPPI alone reached the goal at iteration 44")
    (cached,) = list((tmp_path / "untangle-trap").glob("*.json"))
    data = json.loads(cached.read_text())
    assert data["key"]["seed"] == 6 and data["key"]["scene"]["trap_budget"] == 120
    assert list(data["verdicts"].values())[-1] is None
    second = acceptance.make_task_trial(scene, 6)
    assert len(runs) == 2  # nothing run again
    assert second.attempts == first.attempts and second.scene == first.scene
    acceptance.make_task_trial(UntangleScene(acceptance="trap", trap_budget=121), 6)
    assert len(runs) == 3 and len(list((tmp_path / "untangle-trap").glob("*.json"))) == 2  # another key


def test_a_goal_beyond_the_cables_reach_is_no_trap_and_costs_no_mppi(tmp_path, monkeypatch):
    # the trap rule's seed 0 before the reach check: the goal 1.096 m from the 1 m cable's wall attachment
    import numpy as np

    from ropeplan.sim.world import Snapshot, World

    data = np.load(Path(__file__).parent.parent / "data" / "untangle_trap0_iteration147.npz")
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in json.loads(str(data["scene"])).items()}
    fields.pop("rope")
    far = World(UntangleScene(**fields))
    far.restore(Snapshot(state=data["state"], eq_data=data["eq_data"], instability=None))
    why = acceptance.out_of_reach(far)
    assert why == (
        "out of reach: the goal is 1.096 m from the cable's attachment at loc 0, more than the 0.960 m of cable to "
        "the keypoint less the goal's radius"
    )
    monkeypatch.setenv(acceptance.CACHE_ENV, str(tmp_path))
    monkeypatch.setattr(acceptance, "mppi_alone", lambda *a, **k: pytest.fail("MPPI ran on an unreachable goal"))
    assert acceptance.trap_test(far.scene, 0)(far, 1) == why
    near = make_trial(UNTANGLE_ANY, 0).world  # the old trial 0: its goal 0.873 m away
    assert acceptance.out_of_reach(near) is None


def test_the_trap_test_predicts_at_the_worlds_step_whatever_the_loops_mppi(monkeypatch):
    """The trap test's MPPI predicts at the world's step (None) whatever a method's speed settings, so the trials do
    not move with them."""
    import ropeplan.tasks.point_reaching as point_reaching

    seen = []
    monkeypatch.setattr(point_reaching, "point_reaching", lambda world, **kw: seen.append(kw["config"]))
    acceptance.mppi_alone(SimpleNamespace(), seed=3, iterations=7)
    (config,) = seen
    assert config.mppi.rollout_timestep is None and config.max_iterations == 7
    assert config.mppi.replan_every == 1 and config.mppi.rollout_fine_steps == 0
    assert config.mppi == acceptance.trap_loop().mppi
