"""The trial bank keeps each seed's accepted draw: a banked trial is the trial the acceptance test accepted, made in
the time of one attempt, and a bank of another scene is never used."""

from __future__ import annotations

import dataclasses
import json
import time

import numpy as np
import pytest

from ropeplan.cli import main
from ropeplan.sim import make_trial
from ropeplan.tasks import bank
from ropeplan.tasks.acceptance import RULE_VERSION, make_task_trial
from tests.scenes import UNTANGLE_ANY


def test_a_draw_makes_the_accepted_attempt_alone():
    first = make_trial("threading", 3)
    again = make_trial("threading", 3, draw=first.draw)
    np.testing.assert_array_equal(again.initial.state, first.initial.state)
    assert again.attempts == first.attempts and again.draw == first.draw
    # the draw is JSON: a bank file holds it as it is
    assert json.loads(json.dumps(first.draw)) == first.draw
    with pytest.raises(ValueError, match="draw: expected an accepted attempt and its generator state"):
        make_trial("threading", 3, draw={"attempt": 1})


def test_a_draw_of_a_tested_scene_starts_from_the_state_its_test_ran_from():
    """A scene with an acceptance test: its trial starts from the restored snapshot the test ran from, whose
    positions are recomputed (the settled state holds them from its last step, about 1e-5 m away). The banked draw
    must start from the same, or its trial would go on differently from the accepted one's."""
    trap = dataclasses.replace(UNTANGLE_ANY, acceptance="trap")
    accepted = make_trial(trap, 0, accept=lambda world, attempt: None)  # a test that accepts every checked state
    banked = make_trial(trap, 0, draw=accepted.draw)
    np.testing.assert_array_equal(banked.initial.state, accepted.initial.state)
    np.testing.assert_array_equal(banked.world.rope_points(), accepted.world.rope_points())
    np.testing.assert_array_equal(banked.world.data.sensordata, accepted.world.data.sensordata)


def test_the_bank_keeps_the_accepted_draws_of_one_scene(tmp_path):
    scene = UNTANGLE_ANY
    path = bank.build(scene, [0, 1], lambda s, seed: make_trial(s, seed), rule=RULE_VERSION, directory=tmp_path)
    assert path == tmp_path / "untangle.json"
    for seed in (0, 1):
        made = make_trial(scene, seed)
        banked = bank.banked_trial(scene, seed, rule=RULE_VERSION, directory=tmp_path)
        assert banked is not None
        np.testing.assert_array_equal(banked.initial.state, made.initial.state)
    assert bank.lookup(scene, 2, rule=RULE_VERSION, directory=tmp_path) is None  # not built
    # another scene (another goal radius) is another bank: its seeds are not these
    assert bank.lookup(dataclasses.replace(scene, goal_radius=0.05), 0, rule=RULE_VERSION, directory=tmp_path) is None
    assert bank.lookup(scene, 0, rule=RULE_VERSION + 1, directory=tmp_path) is None  # another rule: another bank
    rows = bank.verify(scene, [0, 2], rule=RULE_VERSION, directory=tmp_path)
    assert rows[0]["in_bank"] and rows[0]["deviation_m"] == 0.0  # this machine made the bank
    assert rows[1] == {"seed": 2, "in_bank": False}


def test_the_banks_of_two_scenes_live_side_by_side(tmp_path):
    """A build for another scene (another rack size) into the same directory never replaces the bank there: it
    gets a file of its own, and each scene finds its own seeds."""
    first, other = UNTANGLE_ANY, dataclasses.replace(UNTANGLE_ANY, goal_radius=0.05)
    main = bank.build(first, [0], make_trial, rule=RULE_VERSION, directory=tmp_path)
    second = bank.build(other, [1], make_trial, rule=RULE_VERSION, directory=tmp_path)
    key = bank.bank_key(other, rule=RULE_VERSION)
    assert main == tmp_path / "untangle.json" and second == tmp_path / f"untangle-{key}.json"
    assert bank.banked_seeds(first, rule=RULE_VERSION, directory=tmp_path) == [0]
    assert bank.banked_seeds(other, rule=RULE_VERSION, directory=tmp_path) == [1]
    assert bank.bank_file(first, rule=RULE_VERSION, directory=tmp_path) == main
    bank.build(first, [2], make_trial, rule=RULE_VERSION, directory=tmp_path)  # adds to its own file
    assert bank.banked_seeds(first, rule=RULE_VERSION, directory=tmp_path) == [0, 2]
    assert bank.banked_seeds(other, rule=RULE_VERSION, directory=tmp_path) == [1]


def test_a_banked_seed_starts_without_the_trap_test(tmp_path, monkeypatch):
    trap = dataclasses.replace(UNTANGLE_ANY, acceptance="trap")
    # bank the first valid draw of seed 0 under the trap scene's key (as if the test had accepted it)
    bank.build(
        trap,
        [0],
        lambda s, seed: make_trial(dataclasses.replace(s, acceptance="any"), seed),
        rule=RULE_VERSION,
        directory=tmp_path,
    )
    monkeypatch.setattr(bank, "BANK_DIR", tmp_path)
    ran: list[int] = []
    monkeypatch.setattr("ropeplan.tasks.acceptance.mppi_alone", lambda *a, **k: ran.append(1))
    t0 = time.perf_counter()
    trial = make_task_trial(trap, 0)
    assert time.perf_counter() - t0 < 10.0 and ran == []  # one set-up, no MPPI
    np.testing.assert_array_equal(trial.initial.state, make_trial(UNTANGLE_ANY, 0).initial.state)


def test_a_seed_without_a_trial_is_kept_with_its_reason_and_fails_at_once(tmp_path, monkeypatch, capsys):
    from ropeplan.sim import TrialGenerationError

    trap = dataclasses.replace(UNTANGLE_ANY, acceptance="trap")

    def make(s, seed):
        if seed == 1:
            raise TrialGenerationError("no valid untangle trial for seed 1: attempt 1: not a trap")
        return make_trial(dataclasses.replace(s, acceptance="any"), seed)

    seen: list[tuple[int, str]] = []
    bank.build(
        trap, [0, 1], make, rule=RULE_VERSION, directory=tmp_path, on_seed=lambda r: seen.append((r.seed, r.how))
    )
    assert seen[1] == (1, "no valid untangle trial for seed 1: attempt 1: not a trap")
    assert bank.banked_seeds(trap, rule=RULE_VERSION, directory=tmp_path) == [0]
    assert bank.no_trial(trap, 1, rule=RULE_VERSION, directory=tmp_path) == seen[1][1]
    assert bank.no_trial(trap, 0, rule=RULE_VERSION, directory=tmp_path) is None
    assert bank.no_trial(trap, 1, rule=RULE_VERSION + 1, directory=tmp_path) is None  # another rule: another bank
    rows = bank.verify(trap, [1], rule=RULE_VERSION, directory=tmp_path)
    assert rows == [{"seed": 1, "in_bank": False, "no_trial": seen[1][1]}]
    args = ["trials", "verify", "untangle", "--seeds", "1", "--bank", str(tmp_path), "--no-retest"]
    assert main([*args, "--scene", "acceptance=trap"]) == 0  # a verdict agrees with the bank
    assert "seed 1: no trial, the bank's verdict (not tested again): no valid untangle" in capsys.readouterr().out
    # asking for the seed again fails at once, naming the reason, without testing a draw
    monkeypatch.setattr(bank, "BANK_DIR", tmp_path)
    ran: list[int] = []
    monkeypatch.setattr("ropeplan.tasks.acceptance.mppi_alone", lambda *a, **k: ran.append(1))
    with pytest.raises(TrialGenerationError, match=r"seed 1: attempt 1: not a trap \(the trial bank's verdict"):
        make_task_trial(trap, 1)
    assert ran == []
    # a later build that finds a trial replaces the verdict
    bank.build(trap, [1], lambda s, seed: make_trial(dataclasses.replace(s, acceptance="any"), seed), rule=RULE_VERSION)
    assert bank.no_trial(trap, 1, rule=RULE_VERSION) is None
    assert bank.banked_seeds(trap, rule=RULE_VERSION) == [0, 1]


def test_a_build_in_worker_processes_keeps_the_same_draws_as_one_in_this_process_and_verify_keeps_the_order(tmp_path):
    """The seeds' trials do not depend on the process that finds them: two workers write the bank one process
    writes, entry for entry, whichever seed finishes first."""
    scene = UNTANGLE_ANY
    seen: list[int] = []
    path = bank.build(scene, [0, 1, 2], make_trial, rule=RULE_VERSION, directory=tmp_path / "one")
    parallel = bank.build(
        scene,
        [0, 1, 2],
        make_trial,
        rule=RULE_VERSION,
        directory=tmp_path / "two",
        workers=2,
        on_seed=lambda r: seen.append(r.seed),
    )
    assert sorted(seen) == [0, 1, 2]
    one, two = bank.read_bank(path), bank.read_bank(parallel)
    assert one["seeds"] == two["seeds"] and len(one["seeds"]) == 3
    rows = bank.verify(scene, [2, 5, 0], rule=RULE_VERSION, directory=tmp_path / "two", workers=2)
    assert [r["seed"] for r in rows] == [2, 5, 0]  # in the order asked
    assert rows[0]["deviation_m"] == 0.0 and rows[1] == {"seed": 5, "in_bank": False}
    with pytest.raises(ValueError, match="workers: expected a whole number of processes of at least 1, got 0"):
        bank.build(scene, [0], make_trial, rule=RULE_VERSION, directory=tmp_path, workers=0)


def test_trials_build_checks_the_package_directory_before_testing_a_seed(tmp_path, monkeypatch, capsys):
    blocked = tmp_path / "trial_bank"
    blocked.write_text("not a directory")
    monkeypatch.setattr(bank, "BANK_DIR", blocked)
    monkeypatch.setattr(bank, "build", lambda *a, **k: pytest.fail("a seed was tested"))
    assert main(["trials", "build", "untangle", "--seeds", "0"]) == 2
    err = capsys.readouterr().err
    assert "--bank (default: the package's trial bank directory; give another)" in err and "is a file" in err


def test_trials_verify_reports_agreement_and_names_seeds_outside_the_bank(tmp_path, capsys):
    assert (
        main(["trials", "build", "untangle", "--seeds", "0", "--bank", str(tmp_path), "--scene", "acceptance=any"]) == 0
    )
    assert "seed 0: attempt" in capsys.readouterr().out
    args = ["trials", "verify", "untangle", "--bank", str(tmp_path), "--scene", "acceptance=any"]
    assert main([*args, "--seeds", "0"]) == 0
    assert "1 of 1 seeds agree with the bank" in capsys.readouterr().out
    assert main([*args, "--seeds", "0-1"]) == 1
    out = capsys.readouterr().out
    assert "seed 1: not in the bank" in out and "1 of 2 seeds agree" in out
    assert main(["trials", "verify", "untangle", "--seeds", "x"]) == 2
    assert "--seeds: expected N or N-M" in capsys.readouterr().err


@pytest.mark.parametrize("task", ["pulling", "threading"])
def test_the_packaged_banks_of_the_untested_tasks_give_the_generated_trials(task):
    """Pulling's and Threading's packaged banks hold seeds 0-99 of the protocol's scene; a trial made from the bank
    is the trial generation makes, bit for bit (same machine), and starts from the same rope points as the bank's
    to well under a micrometre on any machine (the bank's were made on another, possibly)."""
    from ropeplan.tasks.protocol import task_scene

    scene = task_scene(task, {})
    assert bank.banked_seeds(scene, rule=RULE_VERSION) == list(range(100))
    for seed in (0, 57, 99):
        banked = make_task_trial(scene, seed)
        generated = make_task_trial(scene, seed, bank=False)
        np.testing.assert_array_equal(banked.initial.state, generated.initial.state)
        np.testing.assert_array_equal(banked.initial.eq_data, generated.initial.eq_data)
        assert banked.draw == generated.draw and banked.signature == generated.signature
        entry = bank.lookup(scene, seed, rule=RULE_VERSION)
        assert np.abs(banked.world.rope_points() - np.asarray(entry["rope"])).max() < 1e-9


def test_a_long_no_trial_verdict_is_shown_by_its_first_draws():
    from ropeplan.commands.bank import _first_draws

    reason = "no valid untangle trial for seed 5: attempt 1: a | attempt 2: b | attempt 3: c | attempt 4: d"
    assert (
        _first_draws(reason) == "no valid untangle trial for seed 5: attempt 1: a | attempt 2: b | ... (2 more draws)"
    )
    assert _first_draws("no valid untangle trial for seed 5: attempt 1: a") == (
        "no valid untangle trial for seed 5: attempt 1: a"
    )
