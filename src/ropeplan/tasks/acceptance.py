"""Which generated Untangle states are trials: the trap test, by rule instead of by a person.

The authors accepted each generated Untangle state by looking at it ("is this good? (y/n)"; facts 5.1): a trial
is a cable tangled in the rack so that the robot cannot simply pull the tip to the goal. Without that person, about
half of the states whose cable runs through the rack's upper level are solved by MPPI alone, with no grasp change,
by every method, and the methods barely separate (docs/RESULTS.md). The scene's ``acceptance="trap"`` makes the rule
explicit: a state is a trial when **the goal is within the cable's reach** (:func:`out_of_reach`) **and MPPI
alone, holding the start grasp, does not bring the tip to the goal within ``trap_budget`` iterations** (the
point-reaching loop of :func:`~ropeplan.tasks.point_reaching.point_reaching` with no PlanGrasp call, seeded with the
trial's seed). A rejected state counts as a failed attempt: the trial generator draws the next one from the same
seeded generator, so a seed still gives one trial, the same on every machine of one type with the same software
(another CPU's floating point can change a verdict). The test starts from the restored snapshot of the state, which
is the state the trial starts from.

Measured on seeds 0-24 with an earlier form of the rule (budget 150 iterations, and the test run on the state before
its snapshot was restored; ``benchmarks/results/untangle_acceptance*.json``): MPPI alone solved 66 draws, in 27-132
iterations (median 49); all 25 seeds found a trap within 20 attempts; 9 keep the trial of the old distribution (all
six lower-level ones and three upper-level ones), and 17 of the 25 route the cable through the lower level (before:
6). Run for the whole 300-iteration limit, MPPI alone still reached the goal on 3 of 25 of those trials: seeds 2 and
6 at iterations 152 and 172 (past the budget), and seed 18 at 98, from the restored state, where the test from the
unrestored one had not (probably the solver's warm start, which a snapshot does not keep). Hence the
budget is now the trial's own limit and the test runs from the restored state.

The test costs one MPPI run per valid attempt (with the budget of 150: about 20 s for a trap on 2 cores, about 10 s
for a draw MPPI solves; 20-110 s per trial generation, median 34 s; with 300, about twice that for a trap), against
0.03-0.3 s from the cache. Its verdicts are
cached on disk, one small JSON file per (scene settings, seed, robot, loop configuration, MuJoCo and NumPy versions)
under ``$ROPEPLAN_CACHE_DIR`` (default ``~/.cache/ropeplan``, or ``$XDG_CACHE_HOME/ropeplan``), so the methods of a
benchmark that run the same seed pay for it once; the cache holds only verdicts, never states, and a different key
(other settings or software) runs the test again.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ropeplan.files import read_bounded, write_atomic
from ropeplan.progress import bar
from ropeplan.provenance import software_versions
from ropeplan.sim import Trial, TrialGenerationError, World, make_trial
from ropeplan.sim.robot import RobotModel, robot_key
from ropeplan.sim.trial import Acceptance
from ropeplan.tasks.bank import banked_trial, no_trial

if TYPE_CHECKING:
    from ropeplan.sim.scenes import Scene, UntangleScene
    from ropeplan.tasks.point_reaching import PointReachingConfig
    from ropeplan.tasks.record import TrialRecord

CACHE_ENV = "ROPEPLAN_CACHE_DIR"
TRAP_ATTEMPTS = 40
"""Attempts a trap trial may take: most Untangle draws are no trap (on seed 0, 4 of its first 12 attempts gave a
valid state and MPPI alone solved all four, in 47-115 iterations), so far more than the 8 of other trials."""
RULE_VERSION = 2  # bump when the test itself changes, so that cached verdicts of the old test are not used


def cache_dir() -> Path:
    """Where acceptance verdicts are cached (see the module's text)."""
    if given := os.environ.get(CACHE_ENV):
        return Path(given)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ropeplan"


def trap_loop() -> PointReachingConfig:
    """The loop configuration of the trap test: the point-reaching loop's, with MPPI predicting at the world's own
    physics step (``rollout_timestep=None``) and updating its plan before every control step (``replan_every=1``).
    Which states are trials is part of the task, so it does not move with the controller's speed settings: the
    trials stay those made before MPPI had them."""
    from ropeplan.tasks.point_reaching import PointReachingConfig

    loop = PointReachingConfig()
    return dataclasses.replace(loop, mppi=dataclasses.replace(loop.mppi, rollout_timestep=None, replan_every=1))


def mppi_alone(world: World, *, seed: int, iterations: int) -> TrialRecord:
    """MPPI alone from the world's state with the grasps it holds, for at most ``iterations`` (the trap test's
    run, with :func:`trap_loop`'s settings; the world is advanced). Returns its
    :class:`~ropeplan.tasks.point_reaching.TrialRecord`."""
    from ropeplan.tasks.point_reaching import METHODS, point_reaching

    config = dataclasses.replace(trap_loop(), max_iterations=iterations, planning_workers=1)
    return point_reaching(world, method=METHODS["no-signature"], seed=seed, config=config, planning=False)


def out_of_reach(world: World) -> str | None:
    """Why the cable cannot bring its keypoint to the goal whatever the robot does, or None: a point of the cable
    fixed to the environment (loc ``a``) lies farther from the goal than the cable between it and the keypoint
    (``|k - a|`` rope lengths), less the goal's radius.

    MPPI alone fails on such a state because no method can succeed, which is no trap. Without this check the rule
    kept exactly such states: 5 of its trials of seeds 0-24 (seeds 0, 4, 9, 12, 17, all five of its upper-level
    ones) had the goal 1.00-1.10 m from the 1 m cable's wall attachment; seed 0 (1.10 m), the one that ran, failed
    with ``signature`` (its tip stopped 17 cm short, also with a revised blocklist rule) and with ``no-signature``.
    Of the 25 trials of the old distribution (``acceptance="any"``), ``signature`` solved all 24 with the goal
    0.70-0.96 m away and failed the one at 1.01 m (seed 9). ``L - r`` (0.96 m on Untangle) lies in that gap.
    """
    scene = world.scene
    goal = np.asarray(scene.goal_point, dtype=float)
    for loc in scene.attachments:
        cable = abs(scene.keypoint_loc - loc) * scene.rope.length - scene.goal_radius
        distance = float(np.linalg.norm(goal - world.rope_point(loc)))
        if distance > cable:
            return (
                f"out of reach: the goal is {distance:.3f} m from the cable's attachment at loc {loc:g}, more than the "
                f"{cable:.3f} m of cable to the keypoint less the goal's radius"
            )
    return None


def trap_test(scene: Scene, seed: int, *, robot: RobotModel | None = None) -> Acceptance:
    """The ``accept`` test of :func:`~ropeplan.sim.make_trial` for ``scene``'s ``acceptance="trap"``: a state whose
    goal is out of the cable's reach (:func:`out_of_reach`, checked first) is rejected; otherwise MPPI alone decides,
    its verdicts cached (the reach check is not: it costs nothing)."""
    versions = software_versions()
    loop = json.loads(json.dumps(dataclasses.asdict(trap_loop())))
    # the key keeps the layout its verdicts were first cached with: the look-ahead's settings among PlanGrasp's
    ahead = loop.pop("lookahead")
    loop["plan_grasp"].update(tamp_horizon=0, tamp_weight=ahead["weight"], tamp_mppi=ahead["mppi"], tamp_fixture=None)
    # settings added after the verdicts of this rule were first cached, which do not change them (the test's MPPI
    # always predicts at the world's step; it plans nothing), are left out of the key, so those verdicts hold
    del (
        loop["mppi"]["rollout_timestep"],
        loop["mppi"]["replan_every"],
        loop["mppi"]["rollout_fine_steps"],
        loop["plan_grasp"]["lazy"],
        loop["plan_grasp"]["tamp_mppi"]["rollout_timestep"],
        loop["plan_grasp"]["tamp_mppi"]["replan_every"],
        loop["plan_grasp"]["tamp_mppi"]["rollout_fine_steps"],
        loop["plan_grasp"]["weights"]["relink"],
    )
    key = {
        "rule": RULE_VERSION,
        "scene": json.loads(json.dumps(dataclasses.asdict(scene))),
        "seed": int(seed),
        "robot": robot_key(robot),
        "loop": loop,
        "software": {k: versions.get(k) for k in ("mujoco", "numpy")},
    }
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:32]
    path = cache_dir() / "untangle-trap" / f"{digest}.json"

    def accept(world: World, attempt: int) -> str | None:
        if (beyond := out_of_reach(world)) is not None:
            return beyond
        verdicts = _read(path, key)
        if str(attempt) not in verdicts:
            record = mppi_alone(world, seed=int(seed), iterations=int(cast("UntangleScene", scene).trap_budget))
            verdict = (
                f"not a trap: MPPI alone reached the goal at iteration {record.iterations}" if record.success else None
            )
            verdicts[str(attempt)] = verdict
            _write(path, {"key": key, "verdicts": verdicts, "check": _check(key, verdicts)})
        return verdicts[str(attempt)]

    return accept


def retest(scene: Scene, seed: int, world: World) -> str | None:
    """The trap test of one draw (``world`` in its start state), run afresh, without the cache: None when it is a
    trap, else the reason it is not (what ``ropeplan trials verify`` asks of each banked seed)."""
    if getattr(scene, "acceptance", "any") != "trap":
        return None
    if (beyond := out_of_reach(world)) is not None:
        return beyond
    record = mppi_alone(world, seed=int(seed), iterations=int(cast("UntangleScene", scene).trap_budget))
    return f"not a trap: MPPI alone reached the goal at iteration {record.iterations}" if record.success else None


def make_task_trial(scene: Scene, seed: int, *, robot: RobotModel | None = None, bank: bool = True) -> Trial:
    """:func:`~ropeplan.sim.make_trial`, with the scene's acceptance test when it asks for one (``acceptance``
    other than ``"any"``); an Untangle scene with ``route_choice="by-seed"`` routes seed s through
    ``route_levels[s % len(route_levels)]``. With ``bank`` (the default) a seed the trial bank holds for this
    scene is made from its banked draw, without the test or the rejected draws (:mod:`ropeplan.tasks.bank`), and
    a seed the bank knows to have no trial raises :class:`~ropeplan.sim.TrialGenerationError` at once; another seed
    is generated, and a seed whose draws need the acceptance test says so on a terminal."""
    if getattr(scene, "route_choice", "drawn") == "by-seed":
        levels = cast("UntangleScene", scene).route_levels
        scene = dataclasses.replace(cast("UntangleScene", scene), route_levels=(levels[seed % len(levels)],))
    if bank and (banked := banked_trial(scene, seed, robot, rule=RULE_VERSION)) is not None:
        return banked
    if bank and (reason := no_trial(scene, seed, robot, rule=RULE_VERSION)) is not None:
        raise TrialGenerationError(
            f"{reason} (the trial bank's verdict: `ropeplan trials build` tests the draws again)"
        )
    if getattr(scene, "acceptance", "any") != "trap":
        return make_trial(scene, seed, robot=robot, max_attempts=8)
    test = trap_test(scene, seed, robot=robot)
    progress = bar(TRAP_ATTEMPTS, desc=f"{scene.name} seed {seed}: trap test of its draws", unit="draw")
    if progress is None:
        return make_trial(scene, seed, robot=robot, accept=test, max_attempts=TRAP_ATTEMPTS)
    if bank:
        progress.write(f"{scene.name} seed {seed}: not in the trial bank; verdicts are cached in {cache_dir()}")

    def shown(world: World, attempt: int) -> str | None:
        progress.update(attempt - progress.n)
        verdict = test(world, attempt)
        progress.set_postfix_str("a trap" if verdict is None else verdict[:40])
        return verdict

    try:
        return make_trial(scene, seed, robot=robot, accept=shown, max_attempts=TRAP_ATTEMPTS)
    finally:
        progress.close()


MAX_CACHE_BYTES = 1 << 20
"""The largest verdict file read (a real one has a few kilobytes)."""

_NOT_A_TRAP = re.compile(r"not a trap: MPPI alone reached the goal at iteration \d{1,6}")


def _check(key: dict[str, Any], verdicts: dict[str, str | None]) -> str:
    """The digest a verdict file carries of its key and verdicts: a file edited by hand (or damaged) no longer
    matches it, and its verdicts are not used."""
    return hashlib.sha256(json.dumps([key, verdicts], sort_keys=True).encode()).hexdigest()


def _read(path: Path, key: dict[str, Any]) -> dict[str, str | None]:
    """The cached verdicts of ``key`` in ``path`` (attempt -> None for a trap, else the reason it is not); ``{}``
    when there are none. A file that is not a whole, unedited verdict file of this key is named in a warning and
    not used: the test runs again and rewrites it."""
    try:
        raw = read_bounded(path, limit=MAX_CACHE_BYTES, what="a verdict cache", regular=True)
    except FileNotFoundError:
        return {}
    except OSError as exc:
        return _unusable(path, str(exc))
    try:
        data = json.loads(raw.decode("utf-8"))
    except (ValueError, RecursionError) as exc:
        return _unusable(path, f"not JSON: {type(exc).__name__}")
    if not isinstance(data, dict) or not isinstance(data.get("verdicts"), dict):
        return _unusable(path, 'expected an object {"key", "verdicts", "check"}')
    verdicts = data["verdicts"]
    if data.get("key") != key or data.get("check") != _check(key, verdicts):
        return _unusable(path, "its key or its verdicts do not match its check (edited or damaged)")
    if not all(
        k.isdigit() and (v is None or (isinstance(v, str) and _NOT_A_TRAP.fullmatch(v))) for k, v in verdicts.items()
    ):
        return _unusable(path, "a verdict is neither null nor a reason")
    return dict(verdicts)


def _unusable(path: Path, why: str) -> dict[str, str | None]:
    print(f"warning: {path}: verdict cache not used ({why}); the trap test runs again and rewrites it", file=sys.stderr)
    return {}


def _write(path: Path, data: dict[str, Any]) -> None:
    """Atomically (a temporary file renamed into place); a cache that cannot be written only costs time."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, json.dumps(data, indent=1))
    except OSError:
        pass


__all__ = ["CACHE_ENV", "cache_dir", "make_task_trial", "mppi_alone", "retest", "trap_loop", "trap_test"]
