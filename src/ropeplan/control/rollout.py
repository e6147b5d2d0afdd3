"""Rollouts: simulate many control sequences from one world state, on all cores, with `mujoco.rollout`.

A backend takes ``K`` sequences of ``H`` velocity commands, each sample with its own control-step duration, and
returns what the costs need at every control-step boundary: rope points, tool points, robot-obstacle contact
counts, finger angles, and which samples went unstable. :class:`MujocoRollout` runs them through a persistent
``mujoco.rollout.Rollout`` thread pool (one thread per core, created once per world). Positions and contact counts
come from sensors that MuJoCo evaluates inside the rollout, so nothing is recomputed in Python. A GPU backend (MJX,
MuJoCo Warp) only has to implement :class:`RolloutBackend`.

Rollouts may run at a coarser physics step than the world (``timestep``; MPPI's ``rollout_timestep``): a copy of the
world's model at that step predicts, the world steps at its own. Samples then cost proportionally less, and the
rollouts are a prediction model, not the plant: MuJoCo keeps contacts and constraints stable at the coarser step by
softening them (a constraint's time constant is at least two steps).

Grasps inside rollouts follow the paper (facts 6.2): the grasp state is decided once, from the initial state, by
:meth:`ropeplan.sim.World.update_grasps`, and carried into every sample through ``mjSTATE_EQ_ACTIVE``. Samples are
grouped by their control-step length (in physics steps) and each group runs in one call, so no sample simulates
steps that nobody reads.

A sample is unstable when its simulated time stops advancing (MuJoCo stops a diverged sample), when its state is not
finite, or when a joint speed exceeds :data:`ropeplan.sim.world.MAX_SPEED`; with auto-reset disabled such samples
are never silently reset to a plausible pose.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout
from numpy.typing import NDArray

from ropeplan.sim.world import MAX_SPEED

WARMSTART = "qfrc_warmstart" if hasattr(mujoco.MjData, "qfrc_warmstart") else "qacc_warmstart"

if TYPE_CHECKING:
    from ropeplan.sim.world import World


@dataclass(frozen=True)
class RolloutResult:
    """What happened in each sample, at the H + 1 control-step boundaries (t = 0 is the start state).

    Attributes:
        rope: (K, H + 1, R, 3) rope points.
        tools: (K, H + 1, G, 3) tool points, grippers in the robot description's order.
        contacts: (K, H + 1) robot contacts with the obstacles and the floor.
        fingers: (K, H + 1, G) finger angles.
        torso: (K, H + 1, T) torso joint angles (T may be 0).
        grasping: (G,) bool, which grippers hold the rope during the rollout.
        grasp_locs: (G,) the held locs (NaN where not grasping).
        unstable: (K,) bool.
        controls: (K, H, nu) the commands that were simulated (after clipping).
        durations: (K,) the control-step durations (s).
        arms: (K, H + 1, B, 3) the origins of the robot skeleton's bodies
            (:attr:`~ropeplan.sim.World.arm_bodies`), or None where the result does not keep them (a result made
            by hand); with ``tools``, the arm paths of the G_L-signature's grasp loops.
    """

    rope: NDArray[np.float64]
    tools: NDArray[np.float64]
    contacts: NDArray[np.float64]
    fingers: NDArray[np.float64]
    torso: NDArray[np.float64]
    grasping: NDArray[np.bool_]
    grasp_locs: NDArray[np.float64]
    unstable: NDArray[np.bool_]
    controls: NDArray[np.float64]
    durations: NDArray[np.float64]
    arms: NDArray[np.float64] | None = None


def _physics_steps(durations: NDArray[np.float64], dt: float) -> NDArray[np.int_]:
    """Physics steps of ``dt`` per control step of each duration (at least one)."""
    return np.maximum(1, np.round(durations / dt).astype(int))


class RolloutBackend(Protocol):
    """Simulates control sequences from a world's current state without changing it."""

    def rollout(
        self,
        world: World,
        controls: NDArray[np.float64],
        durations: NDArray[np.float64],
        timestep: float | None = None,
        fine_steps: int = 0,
    ) -> RolloutResult:
        """Simulate ``controls`` (K, H, nu) with per-sample control-step ``durations`` (K,) seconds, at the physics
        step ``timestep`` (None: the world's own); with a ``timestep``, the first ``fine_steps`` control steps at
        the world's own step and the rest at ``timestep``."""
        ...

    def close(self) -> None: ...


class MujocoRollout:
    """`mujoco.rollout` on a persistent thread pool.

    Args:
        nthread: threads (default: one per core).
    """

    def __init__(self, nthread: int | None = None) -> None:
        self.nthread = max(1, int(nthread or os.cpu_count() or 1))
        self._pool = mj_rollout.Rollout(nthread=self.nthread)
        # one MjData per thread for each model rolled out (the world's and its coarse copy), kept with its model
        self._datas: dict[int, tuple[mujoco.MjModel, list[mujoco.MjData]]] = {}
        self._coarse: tuple[mujoco.MjModel, mujoco.MjModel] | None = None

    def close(self) -> None:
        self._pool.close()

    def __enter__(self) -> MujocoRollout:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _data_for(self, model: mujoco.MjModel) -> list[mujoco.MjData]:
        kept = self._datas.get(id(model))
        if kept is None or kept[0] is not model:
            if len(self._datas) >= 2:  # another world's models: drop the old ones
                self._datas.clear()
            kept = self._datas[id(model)] = (model, [mujoco.MjData(model) for _ in range(self.nthread)])
        return kept[1]

    def _model_for(self, world: World, timestep: float | None) -> mujoco.MjModel:
        """The world's model, or with another ``timestep`` a copy of it at that step (the grasp anchors, which the
        world changes as it grasps, copied over on every call)."""
        m = world.model
        if timestep is None or timestep == m.opt.timestep:
            return m
        if self._coarse is None or self._coarse[0] is not m or self._coarse[1].opt.timestep != timestep:
            coarse = copy.copy(m)
            coarse.opt.timestep = timestep
            self._coarse = (m, coarse)
        coarse = self._coarse[1]
        coarse.eq_data[:] = m.eq_data
        return coarse

    def rollout(
        self,
        world: World,
        controls: NDArray[np.float64],
        durations: NDArray[np.float64],
        timestep: float | None = None,
        fine_steps: int = 0,
    ) -> RolloutResult:
        controls, durations = _checked(world, controls, durations, timestep, fine_steps)
        fine = world.model
        coarse = self._model_for(world, timestep)
        horizon = controls.shape[1]
        # (model, first control step, end) of each stretch of the horizon: the world's step, then the coarse one
        split = horizon if coarse is fine else min(int(fine_steps), horizon)
        stretches = [(m, a, b) for m, a, b in ((fine, 0, split), (coarse, split, horizon)) if b > a]
        sens, st, end_time = self._simulate(world, controls, durations, stretches)
        first_dt = stretches[0][0].opt.timestep
        return _result(world, controls, sens, st, end_time, _physics_steps(durations, first_dt) * first_dt)

    def _simulate(
        self,
        world: World,
        controls: NDArray[np.float64],
        durations: NDArray[np.float64],
        stretches: list[tuple[mujoco.MjModel, int, int]],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Sensor readouts and full physics states (K, H + 1, ...) at the end of each control step, t = 0 the
        world's current state and sensors, and each sample's simulated end time."""
        d = world.data
        fine = world.model
        k_samples, horizon, _ = controls.shape
        full = mujoco.mjtState.mjSTATE_FULLPHYSICS
        x0 = np.empty(mujoco.mj_stateSize(fine, full))
        mujoco.mj_getState(fine, d, x0, full)
        spec = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_EQ_ACTIVE
        width = mujoco.mj_stateSize(fine, spec)
        # the solver's warm start is not part of the physics state; passing the world's makes every sample start
        # exactly as stepping the world would (and independent of what the thread's MjData ran before)
        warmstart = getattr(d, WARMSTART)
        sens = np.empty((k_samples, horizon + 1, fine.nsensordata))
        st = np.empty((k_samples, horizon + 1, x0.size))
        sens[:, 0], st[:, 0] = d.sensordata, x0
        end_time = np.full(k_samples, x0[0])
        for m, a, b in stretches:
            dt = m.opt.timestep
            per_step = _physics_steps(durations, dt)
            end_time += per_step * (b - a) * dt
            # samples with the same step length run in one call, so no sample is padded with steps nobody reads
            for steps in np.unique(per_step):
                group = np.flatnonzero(per_step == steps)
                nstep = int(steps) * (b - a)
                control = np.zeros((len(group), nstep, width))
                control[..., m.nu :] = d.eq_active
                control[..., world.actuator_ids] = np.repeat(controls[group, a:b], steps, axis=1)
                state = np.empty((len(group), nstep, x0.size))
                sensordata = np.empty((len(group), nstep, m.nsensordata))
                self._pool.rollout(
                    m,
                    self._data_for(m),
                    st[group, a],
                    control,
                    control_spec=spec,
                    state=state,
                    sensordata=sensordata,
                    initial_warmstart=np.tile(warmstart, (len(group), 1)),
                )
                ends = steps * np.arange(1, b - a + 1) - 1
                sens[group, a + 1 : b + 1] = sensordata[:, ends]
                st[group, a + 1 : b + 1] = state[:, ends]
        return sens, st, end_time


def _checked(
    world: World,
    controls: NDArray[np.float64],
    durations: NDArray[np.float64],
    timestep: float | None,
    fine_steps: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A rollout's arguments checked: ``controls`` (K, H, nu) and ``durations`` (K,) as float arrays."""
    if timestep is not None and not (np.isfinite(timestep) and timestep > 0):
        raise ValueError(f"timestep: expected a positive number of seconds or None, got {timestep!r}")
    controls = np.asarray(controls, dtype=np.float64)
    durations = np.asarray(durations, dtype=np.float64)
    n_act = len(world.robot.actuators)
    if controls.ndim != 3 or controls.shape[2] != n_act:
        raise ValueError(f"controls: expected shape (K, H, {n_act}), got {controls.shape}")
    k_samples = controls.shape[0]
    if durations.shape != (k_samples,):
        raise ValueError(f"durations: expected shape ({k_samples},), got {durations.shape}")
    if not (np.all(np.isfinite(controls)) and np.all(np.isfinite(durations))):
        raise ValueError("controls/durations: contain NaN or infinite values")
    if isinstance(fine_steps, bool) or not isinstance(fine_steps, (int, np.integer)) or fine_steps < 0:
        raise ValueError(f"fine_steps: expected a whole number of control steps >= 0, got {fine_steps!r}")
    return controls, durations


def _result(
    world: World,
    controls: NDArray[np.float64],
    sens: NDArray[np.float64],
    st: NDArray[np.float64],
    end_time: NDArray[np.float64],
    durations: NDArray[np.float64],
) -> RolloutResult:
    """The costs' view of simulated sensor readouts and states; a sample whose time fell behind ``end_time``, whose
    state is not finite or whose joints move too fast is unstable."""
    fine = world.model
    k_samples, horizon, _ = controls.shape
    layout = world.sensor_layout()
    n_rope = len(world.rope_bodies) + 1
    n_g = len(world.robot.grippers)
    qpos = st[..., 1 : 1 + fine.nq]
    qvel = st[..., 1 + fine.nq : 1 + fine.nq + fine.nv]
    time_ok = np.isclose(st[:, -1, 0], end_time, atol=0.5 * fine.opt.timestep)
    finite = np.all(np.isfinite(st), axis=(1, 2))
    with np.errstate(invalid="ignore"):
        slow = np.all(np.abs(qvel) < MAX_SPEED, axis=(1, 2))
    unstable = ~(time_ok & finite & slow)
    locs = world.grasp_locs()
    names = world.robot.gripper_names
    return RolloutResult(
        rope=sens[..., layout["rope"]].reshape(k_samples, horizon + 1, n_rope, 3),
        tools=sens[..., layout["tools"]].reshape(k_samples, horizon + 1, n_g, 3),
        contacts=sens[..., layout["contacts"]].sum(axis=-1),
        fingers=qpos[..., world.finger_qpos_index],
        torso=qpos[..., world.torso_qpos_index],
        grasping=np.array([locs[g] is not None for g in names]),
        grasp_locs=np.array([np.nan if locs[g] is None else locs[g] for g in names]),
        unstable=unstable,
        controls=controls,
        # the first control step's, the one the world executes
        durations=durations,
        arms=sens[..., layout["arms"]].reshape(k_samples, horizon + 1, -1, 3),
    )
