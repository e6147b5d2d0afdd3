"""Simulating grasp candidates in parallel on all cores, reproducibly.

Candidate simulation is mostly Python (IK iterations, OMPL's validity callbacks, the tracking loop), so threads
would serialise on the GIL; each worker is a process holding its own copy of the world, built from the scene's
data (scenes, robots and physics settings are plain frozen dataclasses). A candidate travels as its start snapshot's
arrays and comes back as its end snapshot, signature and the quantities the grasp cost needs.

Reproducibility: every candidate gets its own generator seed drawn from the trial's generator. By default OMPL's
global generator is seeded once per worker and a candidate's plans continue its worker's sequence; candidates are
then dealt to the workers round-robin and each worker is a single-process queue, so every worker sees the same
candidates in the same order on every run with the same seed, whatever the timing (:meth:`CandidatePool.simulate`;
the results differ from a sequential run, where all plans share one OMPL sequence). With seeded plans
(``ExecutionConfig.seeded_plans``) each motion query restarts OMPL's generator from a seed of the candidate's own
generator (:func:`ropeplan.planning.motion.restart_ompl`), and a candidate starts from its snapshot, whose
integration state includes the solver's warm start: its simulation then depends on its start, its seed and the
settings alone, not on the worker, what the worker ran before, or how many workers there are, and it is the same
as in a sequential run. Such candidates go to whichever worker is idle (:meth:`CandidatePool.stream`), and PlanGrasp
may leave out those that cannot be chosen (``PlanGraspConfig.lazy``).

A method's evaluation from the candidates' end states (the TAMP baseline's look-ahead) runs after all candidates are
simulated (:meth:`CandidatePool.continue_from`): a feasible candidate comes back with its exact end state
(:meth:`ropeplan.sim.World.keep`, about 0.4 MB pickled), and any idle worker continues from it, so a look-ahead gives
the value it would give run right after the candidate's simulation in its own worker, and the evaluator can skip
those that cannot change the choice (:class:`ropeplan.planning.lookahead.LookaheadSearch`). Look-aheads use no OMPL,
so the candidates' plans are the same either way.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ropeplan.control.rollout import RolloutBackend
from ropeplan.planning.execution import ExecutionConfig
from ropeplan.planning.failures import Failure
from ropeplan.planning.strategies import GraspCandidate
from ropeplan.process import available_cores
from ropeplan.sim.robot import RobotModel
from ropeplan.sim.scenes import Scene
from ropeplan.sim.world import KeptState, SimConfig, Snapshot, World
from ropeplan.timing import CLOCK
from ropeplan.topology import GLSignature


class SimulationSettings(Protocol):
    """What simulating a candidate reads of PlanGrasp's settings (:class:`~ropeplan.planning.plan_grasp.PlanGraspConfig`
    is one): how grasps are executed, and how often a video's states are kept along the motion (0: none)."""

    @property
    def execution(self) -> ExecutionConfig: ...

    @property
    def motion_frames(self) -> float: ...


_WORLD: World | None = None
_BACKEND: RolloutBackend | None = None


@dataclass(frozen=True)
class SimulatedCandidate:
    """What a worker sends back for one candidate."""

    feasible: bool
    reason: str
    end: Snapshot | None
    signature: GLSignature | None
    sim_time: float
    end_qpos: NDArray[np.float64] | None
    end_rope: NDArray[np.float64] | None
    phase_times: dict[str, float] = field(default_factory=dict)
    failure: Failure | None = None
    motion: tuple[Snapshot, ...] = ()
    kept: KeptState | None = None


def _init_worker(scene: Scene, robot: RobotModel | None, sim: SimConfig, ompl_seed: int, parent: int) -> None:
    global _WORLD
    from ropeplan.planning.motion import seed_ompl
    from ropeplan.process import die_with_parent

    die_with_parent(parent)  # a trial killed outright takes its workers with it
    seed_ompl(ompl_seed)
    _WORLD = World(scene, robot=robot, sim=sim)


def _simulate(
    start: Snapshot, candidate: GraspCandidate, seed: int, config: SimulationSettings, keep: bool
) -> SimulatedCandidate:
    """Simulate one candidate in this worker's world (``config`` is the PlanGraspConfig); with ``keep``, a feasible
    one's exact end state comes back too, for a look-ahead."""
    from ropeplan.planning.simulate import simulate_candidate

    world = _WORLD
    assert world is not None, "worker not initialised"
    CLOCK.reset()
    r = simulate_candidate(
        world,
        start,
        candidate,
        rng=np.random.default_rng(seed),
        config=config.execution,
        frames_every=config.motion_frames,
    )
    if not r.feasible:
        return SimulatedCandidate(
            False, r.reason, None, None, r.sim_time, None, None, phase_times=CLOCK.totals(), failure=r.failure
        )
    return SimulatedCandidate(
        True,
        r.reason,
        r.end,
        r.signature,
        r.sim_time,
        world.data.qpos[world.robot_qpos_index].copy(),
        world.rope_points(),
        phase_times=CLOCK.totals(),
        motion=r.motion,
        kept=world.keep() if keep else None,
    )


def _continue(kept: KeptState, job: Callable[[World, RolloutBackend], float]) -> tuple[float, dict[str, float]]:
    """``job`` continued from a candidate's kept end state in this worker's world (a look-ahead)."""
    from ropeplan.control import MujocoRollout

    global _BACKEND
    world = _WORLD
    assert world is not None, "worker not initialised"
    CLOCK.reset()
    world.resume(kept)
    if _BACKEND is None:
        _BACKEND = MujocoRollout(nthread=1)  # the workers already use every core
    return job(world, _BACKEND), CLOCK.totals()


UNSEEDED_WORKERS = 2
"""Candidate workers of a trial whose plans are not seeded: OMPL is seeded once per worker and the candidates are
dealt to the workers round-robin, so the count is part of the trial's random stream; a fixed count gives the same
trial whatever the machine's core count."""


def planning_worker_count(requested: int | None, *, seeded: bool) -> int:
    """The candidate workers a trial uses: ``requested`` when given; otherwise every core this process may run on
    when the trial's plans are seeded (``ExecutionConfig.seeded_plans``: a candidate's simulation does not depend on
    the worker or on their number, so neither does the trial), and :data:`UNSEEDED_WORKERS` when they are not. One
    worker simulates the candidates in the trial's own world, which is left exactly as it was."""
    if requested is not None:
        return requested
    return available_cores() if seeded else UNSEEDED_WORKERS


def trial_pool(world: World, requested: int | None, *, seeded: bool, seed: int) -> CandidatePool | None:
    """The candidate workers of a trial in ``world`` (:func:`planning_worker_count`; OMPL seeded from ``seed``), or
    None when that is one: the candidates then run in the trial's own world. The caller closes the pool."""
    workers = planning_worker_count(requested, seeded=seeded)
    if workers == 1:
        return None
    return CandidatePool(world.scene, world.robot_model, world.sim, workers=workers, seed=seed)


class CandidatePool:
    """Worker processes, each with its own world of ``scene``; use as a context manager or call :meth:`close`.

    Args:
        scene, robot, sim: what the trial's world was built from (``robot`` None means the default robot).
        workers: processes (default: one per core).
        seed: seeds OMPL in worker k with ``seed * 1000 + k``, for plans made without a seed of their own (a
            candidate's motion queries each restart OMPL from a seed of the candidate's generator, so its results do
            not depend on this seed or on the number of workers).
    """

    def __init__(
        self, scene: Scene, robot: RobotModel | None, sim: SimConfig, *, workers: int | None = None, seed: int = 0
    ) -> None:
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        ctx = multiprocessing.get_context("spawn")  # no fork of a process that runs MuJoCo threads
        self._executors = [
            ProcessPoolExecutor(
                1, mp_context=ctx, initializer=_init_worker, initargs=(scene, robot, sim, seed * 1000 + k, os.getpid())
            )
            for k in range(self.workers)
        ]

    def simulate(
        self,
        start: Snapshot,
        candidates: Sequence[GraspCandidate],
        seeds: Sequence[int],
        config: SimulationSettings,
        *,
        keep: bool = False,
    ) -> list[SimulatedCandidate]:
        """Simulate ``candidates`` from ``start`` with their ``seeds`` under ``config`` (a PlanGraspConfig), dealt to
        the workers round-robin (each worker a queue: the same worker sees the same candidates in the same order on
        every run, which keeps plans that continue a worker's OMPL sequence reproducible). With ``keep``, each
        feasible one comes back with its exact end state (``kept``), for :meth:`continue_from`."""
        futures: list[Future[SimulatedCandidate]] = [
            self._executors[i % self.workers].submit(_simulate, start, c, int(s), config, keep)
            for i, (c, s) in enumerate(zip(candidates, seeds, strict=True))
        ]
        return [self._timed(f.result()) for f in futures]

    def stream(
        self,
        start: Snapshot,
        jobs: Sequence[tuple[int, GraspCandidate, int]],
        config: SimulationSettings,
        *,
        skip: Callable[[int], bool],
        done: Callable[[int, SimulatedCandidate], None],
        keep: bool = False,
    ) -> None:
        """Simulate ``jobs`` (a caller's key, a candidate, its seed) from ``start``, in that order, each on the next
        idle worker. Before one is sent, ``skip(key)`` may drop it; each result comes back through ``done(key,
        result)`` as it arrives. A result does not depend on which worker made it or when; which ones ``skip``
        drops may."""
        self._dispatch(
            [(key, (_simulate, start, c, seed, config, keep)) for key, c, seed in jobs],
            skip=skip,
            done=lambda key, r: done(key, self._timed(r)),
        )

    def continue_from(
        self,
        states: Sequence[tuple[int, KeptState]],
        job: Callable[[World, RolloutBackend], float],
        *,
        skip: Callable[[int], bool],
        done: Callable[[int, float], None],
    ) -> None:
        """Run ``job`` (a picklable callable of a world and a rollout backend: a look-ahead) from each of ``states``
        (a caller's key and a kept end state), in that order, each on the next idle worker. Before one is sent,
        ``skip(key)`` may drop it; each value comes back through ``done(key, value)`` as it arrives. The values do not
        depend on which worker ran them or when; which ones ``skip`` drops may."""

        def finished(key: int, out: tuple[float, dict[str, float]]) -> None:
            value, phase_times = out
            CLOCK.add(phase_times)
            done(key, value)

        self._dispatch([(key, (_continue, kept, job)) for key, kept in states], skip=skip, done=finished)

    @staticmethod
    def _timed(r: SimulatedCandidate) -> SimulatedCandidate:
        CLOCK.add(r.phase_times)  # the workers' seconds, per phase
        return r

    def _dispatch(
        self,
        jobs: Sequence[tuple[int, tuple[Any, ...]]],
        *,
        skip: Callable[[int], bool],
        done: Callable[[int, Any], None],
    ) -> None:
        """Send each job (a key, a function and its arguments) to the next idle worker, in order, unless
        ``skip(key)``; ``done(key, value)`` as each returns."""
        queue = list(jobs)
        running: dict[Future[Any], tuple[int, int]] = {}

        def send(w: int) -> None:
            while queue:
                key, call = queue.pop(0)
                if not skip(key):
                    running[self._executors[w].submit(*call)] = (w, key)
                    return

        for w in range(self.workers):
            send(w)
        while running:
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for f in sorted(finished, key=lambda f: running[f][1]):
                w, key = running.pop(f)
                done(key, f.result())
                send(w)

    def close(self) -> None:
        for ex in self._executors:
            ex.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> CandidatePool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
