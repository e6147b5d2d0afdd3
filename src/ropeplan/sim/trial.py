"""Trial generation: a randomised, settled and automatically checked initial state of a scene.

``make_trial(scene, seed)`` randomises the scene as the paper's scripts do (facts Sec. 5), poses the robot, lays the
rope along a route that gives the scene's intended topology, grasps, settles, and checks the result with no human
in the loop: the simulation is stable, nothing penetrates, the grasps hold, the rope does not touch the robot
except at its grasps, and the initial G_L-signature is the expected one. An attempt that fails a check is
discarded and the next attempt draws again from the same seeded generator, so the same seed always gives the
same trial, bit for bit.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from ropeplan.sim.robot import CONTACT, ROBOT_BIT, ROPE_BIT, RobotModel
from ropeplan.sim.rope import chain_quaternions, resample_chain
from ropeplan.sim.scene_file import FileScene
from ropeplan.sim.scenes import (
    RACK_LEVELS,
    RACK_Y,
    PullingScene,
    Scene,
    ThreadingScene,
    UntangleScene,
    scene_by_name,
)
from ropeplan.sim.world import SimConfig, Snapshot, World
from ropeplan.topology import GLSignature
from ropeplan.validation import as_seed

PENETRATION_TOL = 0.01  # m: deeper contacts mean the initial state is invalid
GRASP_TOL = 0.03  # m: a settled grasp must hold the rope point this close to the tool point


Acceptance = Callable[[World, int], "str | None"]
"""A further test of a generated state (``make_trial``'s ``accept``): (world, attempt number) -> None to accept,
or the reason to reject."""


class TrialGenerationError(RuntimeError):
    """No valid initial state was found within the allowed attempts."""


class _Rejected(Exception):
    """A set-up attempt that cannot produce the intended state (the reason is the message)."""


@dataclass
class Trial:
    """A generated trial: the randomised scene, the world in its initial state, and what was checked.

    Attributes:
        scene: the scene after randomisation (its values are the trial's geometry).
        seed: the seed it came from.
        world: the world, in the initial state.
        initial: a snapshot of the initial state (restore it to rerun the trial).
        signature: the initial G_L-signature (checked against the scene's expectation).
        attempts: how many attempts it took.
        rejected: why each attempt before it was rejected.
        draw: the accepted attempt's number and the state of the seed's generator before it (JSON-ready:
            ``make_trial(..., draw=trial.draw)`` makes the same trial from that attempt alone, with no test).
    """

    scene: Scene
    seed: int
    world: World
    initial: Snapshot
    signature: GLSignature
    attempts: int
    rejected: list[str] = field(default_factory=list)
    draw: dict[str, Any] = field(default_factory=dict)


def make_world(scene: Scene | str, *, robot: RobotModel | None = None, sim: SimConfig | None = None) -> World:
    """A world of the scene with the robot at q = 0 and the rope straight along +x from its root (not settled)."""
    return World(scene_by_name(scene) if isinstance(scene, str) else scene, robot=robot, sim=sim)


def make_trial(
    scene: Scene | str,
    seed: int,
    *,
    robot: RobotModel | None = None,
    sim: SimConfig | None = None,
    max_attempts: int = 8,
    accept: Acceptance | None = None,
    draw: Mapping[str, Any] | None = None,
) -> Trial:
    """Randomise, set up, settle and check an initial state of ``scene`` from ``seed``.

    ``accept`` is a further test of a state that passed the checks, made by a higher layer (the Untangle scene's
    ``acceptance="trap"``: :func:`ropeplan.tasks.acceptance.make_task_trial`): called with the world and the
    attempt's number, it returns None to accept or the reason to reject, and may move the world (the state is
    restored after it). A rejected attempt counts like one that failed a check.

    With ``draw`` (a :attr:`Trial.draw` of this scene and seed, as a trial bank keeps it:
    :mod:`ropeplan.tasks.bank`), only that attempt is made, from the generator's state it names, and ``accept`` is
    not asked: the trial is the one the draw was accepted as, in the time of one attempt.

    Raises:
        ValueError: for an unknown scene name or a seed outside ``[0, MAX_SEED]`` (:func:`ropeplan.validation.as_seed`),
            or a scene whose ``acceptance`` asks for a test and no ``accept`` is given.
        TrialGenerationError: when no attempt passed the checks (the message lists each attempt's problems).
    """
    base = scene_by_name(scene) if isinstance(scene, str) else scene
    seed = as_seed(seed)
    setup = _SETUPS.get(type(base))
    if setup is None:
        raise ValueError(f"scene: no trial set-up for {type(base).__name__}")
    acceptance = getattr(base, "acceptance", "any")
    if draw is not None:
        return _redraw(base, int(seed), draw, setup, robot=robot, sim=sim)
    if acceptance != "any" and accept is None:
        raise ValueError(
            f"scene: {base.name} with acceptance={acceptance!r} needs the acceptance test "
            "(make the trial with ropeplan.tasks.acceptance.make_task_trial)"
        )
    rng = np.random.default_rng(int(seed))
    rejected: list[str] = []
    for attempt in range(1, max_attempts + 1):
        before = rng.bit_generator.state
        randomized, world, problems = _attempt(base, rng, setup, robot, sim)
        if not problems and accept is not None:
            # the test starts from the restored snapshot, the very state the trial starts from: a run from the
            # state before the snapshot can differ (on Untangle seed 18, MPPI alone reached the goal at iteration
            # 98 from the restored state but not within 150 from the other)
            start = world.snapshot()
            world.restore(start)
            problem = accept(world, attempt)
            world.restore(start)
            problems = [] if problem is None else [problem]
        if not problems:
            return Trial(
                scene=randomized,
                seed=int(seed),
                world=world,
                initial=world.snapshot(),
                signature=world.signature(),
                attempts=attempt,
                rejected=rejected,
                draw={"attempt": attempt, "generator": _json_ready(before)},
            )
        rejected.append(f"attempt {attempt}: " + "; ".join(problems))
    raise TrialGenerationError(f"no valid {base.name} trial for seed {seed}: " + " | ".join(rejected))


def _attempt(
    base: Scene,
    rng: np.random.Generator,
    setup: Callable[[World, np.random.Generator], GLSignature],
    robot: RobotModel | None,
    sim: SimConfig | None,
) -> tuple[Scene, World, list[str]]:
    """One attempt: randomise the scene, set the world up and check it; the problems found (empty: valid)."""
    randomized = base.randomized(rng)
    world = World(randomized, robot=robot, sim=sim)
    try:
        problems = check_state(world, setup(world, rng))
    except _Rejected as exc:
        problems = [str(exc)]
    return randomized, world, problems


def _json_ready(state: Mapping[str, Any]) -> dict[str, Any]:
    """A NumPy bit generator's state with its integers as JSON can hold them (PCG64's are 128-bit)."""
    return json.loads(json.dumps(dict(state), default=int))


def _redraw(
    base: Scene,
    seed: int,
    draw: Mapping[str, Any],
    setup: Callable[[World, np.random.Generator], GLSignature],
    *,
    robot: RobotModel | None,
    sim: SimConfig | None,
) -> Trial:
    """The attempt ``draw`` names, made from its generator state (see :func:`make_trial`)."""
    try:
        attempt = int(draw["attempt"])
        rng = np.random.default_rng(seed)
        rng.bit_generator.state = dict(draw["generator"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"draw: expected an accepted attempt and its generator state, got {dict(draw)!r}") from exc
    randomized, world, problems = _attempt(base, rng, setup, robot, sim)
    if problems:
        raise TrialGenerationError(
            f"the drawn {base.name} trial of seed {seed} (attempt {attempt}): " + "; ".join(problems)
        )
    if getattr(base, "acceptance", "any") != "any":
        # as when the draw was accepted: the acceptance test ran from the restored snapshot and the trial starts
        # from it (restoring recomputes positions and sensors, which the settled state holds from its last step)
        start = world.snapshot()
        world.restore(start)
    return Trial(
        scene=randomized,
        seed=seed,
        world=world,
        initial=world.snapshot(),
        signature=world.signature(),
        attempts=attempt,
        draw={"attempt": attempt, "generator": _json_ready(draw["generator"])},
    )


def check_state(world: World, expected: GLSignature) -> list[str]:
    """The problems of a state (empty when valid): instability, penetration, slipped grasps, rope on the robot,
    a signature other than ``expected``."""
    if world.instability is not None:
        return [f"unstable: {world.instability}"]
    m, d = world.model, world.data
    problems = []
    deepest = min((d.contact[i].dist for i in range(d.ncon)), default=0.0)
    if world.robot_contacts() > 0:
        problems.append(f"the robot touches an obstacle ({world.robot_contacts()} contacts)")
    if deepest < -PENETRATION_TOL:
        c = d.contact[int(np.argmin([d.contact[i].dist for i in range(d.ncon)]))]
        names = [m.geom(int(g)).name or f"geom {int(g)}" for g in c.geom]
        problems.append(f"penetration {-deepest * 100:.1f} cm between {names[0]} and {names[1]}")
    grasped = []
    for g, loc in world.grasp_locs().items():
        if loc is None:
            continue
        err = world.grasp_error(g)
        if err is not None and err > GRASP_TOL:
            problems.append(f"{g} grasp off by {err * 100:.1f} cm")
        grasped.append(round(loc * world.scene.rope.n_segments))
    rope_body = {int(b): i for i, b in enumerate(world.rope_body_ids)}
    for i in range(d.ncon):
        c = d.contact[i]
        kinds = [int(m.geom_contype[c.geom[k]]) for k in range(2)]
        if ROPE_BIT in kinds and ROBOT_BIT in kinds:
            rope_geom = c.geom[kinds.index(ROPE_BIT)]
            idx = rope_body[int(m.geom_bodyid[rope_geom])]
            if not any(abs(idx - gi) <= 1 for gi in grasped):
                problems.append(f"rope segment {idx} touches the robot")
                break
    if not problems:
        sig = world.signature()
        if sig != expected:
            problems.append(f"signature {sig} instead of {expected}")
    return problems


# ---- helpers shared by the set-ups ---------------------------------------------------------------------------


def reach(world: World, gripper: str, target: NDArray[np.float64], *, iterations: int = 200) -> float:
    """Move ``gripper``'s arm joints so its tool point reaches ``target`` (damped least squares; teleports the
    joints). Returns the remaining distance. Used only to pose the robot for a trial's start."""
    m, d = world.model, world.data
    g = world.robot.gripper(gripper)
    jids = [m.joint(j).id for j in g.arm_joints]
    dofs = np.array([m.jnt_dofadr[j] for j in jids])
    site = m.site(g.tool_site).id
    jac = np.zeros((3, m.nv))
    q = world.joint_positions(g.arm_joints)
    err = np.inf
    for _ in range(iterations):
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        e = np.asarray(target) - d.site_xpos[site]
        err = float(np.linalg.norm(e))
        if err < 1e-3:
            break
        mujoco.mj_jacSite(m, d, jac, None, site)
        j = jac[:, dofs]
        dq = j.T @ np.linalg.solve(j @ j.T + 0.05**2 * np.eye(3), e)
        q = q + np.clip(dq, -0.2, 0.2)
        world.set_joint_positions(dict(zip(g.arm_joints, q, strict=True)))
        q = world.joint_positions(g.arm_joints)
    return err


def _tuck(world: World, gripper: str, rng: np.random.Generator) -> None:
    """Put an idle arm's tool in front of the robot on its own side, clear of the scene's obstacles."""
    side = -1.0 if gripper == "left" else 1.0
    target = np.array([side * rng.uniform(0.3, 0.4), rng.uniform(0.25, 0.32), rng.uniform(0.1, 0.25)])
    if (miss := reach(world, gripper, target)) > 0.02:
        raise _Rejected(f"{gripper} tool cannot be tucked at {np.round(target, 3).tolist()} (off by {miss:.3f} m)")


def lay_rope(world: World, route: NDArray[np.float64]) -> NDArray[np.float64]:
    """Lay the rope along ``route`` (K, 3), which must start at the rope's root; returns the chain's points."""
    m, d = world.model, world.data
    rope = world.scene.rope
    points = resample_chain(route, rope.n_segments, rope.segment_length)
    quats = chain_quaternions(points)
    for i, q in enumerate(quats):
        adr = m.jnt_qposadr[m.joint(f"rope_joint_{i}").id]
        d.qpos[adr : adr + 4] = q
        dof = m.jnt_dofadr[m.joint(f"rope_joint_{i}").id]
        d.qvel[dof : dof + 3] = 0.0
    mujoco.mj_forward(m, d)
    return points


def _fit_length(make_route: Callable[[float], NDArray[np.float64]], length: float) -> NDArray[np.float64] | None:
    """Find the sag ``s`` in [0, 1] m for which ``make_route(s)`` is ``length`` long (length grows with s)."""

    def route_length(s: float) -> float:
        r = make_route(s)
        return float(np.linalg.norm(np.diff(r, axis=0), axis=1).sum())

    lo, hi = 0.0, 1.0
    if route_length(lo) > length or route_length(hi) < length:
        return None
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if route_length(mid) < length else (lo, mid)
    return make_route(hi)


# ---- the scenes' set-ups -------------------------------------------------------------------------------------


def _setup_untangle(world: World, rng: np.random.Generator) -> GLSignature:
    """The cable runs from the wall into one rack level through its left face and out through its front face to
    the right gripper, which holds it at the scene's ``start_loc`` (the tip, or further back with the rest hanging
    beyond the gripper): the expected signature links exactly those two faces."""
    scene: UntangleScene = world.scene  # type: ignore[assignment]
    h = scene.half_width
    level = scene.route_level
    z0, z1 = RACK_LEVELS[(level or 2) - 1]
    zc = 0.5 * (z0 + z1) + rng.uniform(-0.05, 0.05)
    tool_target = np.array([rng.uniform(0.05, 0.2), rng.uniform(0.3, 0.4), zc + rng.uniform(-0.05, 0.05)])
    torso = {j: rng.uniform(-0.087, 0.087) for j in world.robot.torso_joints}
    world.set_joint_positions({**world.robot.home, **torso})
    _tuck(world, "left", rng)
    if (miss := reach(world, "right", tool_target)) > 0.01:
        raise _Rejected(f"right tool cannot reach {np.round(tool_target, 3).tolist()} (off by {miss:.3f} m)")
    tool = world.tool_position("right")
    root = np.asarray(scene.rope_root)
    y_in = rng.uniform(0.55, 0.7)
    x_out = rng.uniform(-0.5 * h, 0.2 * h)

    def route(sag: float) -> NDArray[np.float64]:
        if level == 0:  # in front of the rack, around its left front post
            front = RACK_Y[0] - 0.08
            return np.array([root, [-h - 0.08, front, zc], [x_out, front - 0.05, zc - sag], tool])
        enter = np.array([-h, y_in, zc])
        exit_ = np.array([x_out, RACK_Y[0], zc])
        return np.array(
            [
                root,
                [-h - 0.06, y_in, zc],
                enter,
                [-0.5 * h, 0.5 * (y_in + RACK_Y[0]), zc - sag * 0.3],
                exit_,
                [x_out + 0.3 * (tool[0] - x_out), 0.5 * (RACK_Y[0] + tool[1]), 0.5 * (zc + tool[2]) - sag],
                tool,
            ]
        )

    held = scene.start_loc * scene.rope.length
    path = _fit_length(route, held)
    if path is None:
        raise _Rejected(f"no route of {held:.2f} m (the cable up to loc {scene.start_loc:.2f}) through the rack")
    if scene.start_loc < 1.0:  # the rest of the cable hangs from the gripper
        path = np.vstack([path, tool + np.array([0.0, 0.0, -1.0])])
    lay_rope(world, path)
    world.grasp("right", scene.start_loc)
    world.settle(max_time=3.0)
    names = list(world.skeleton)
    linked = {f"rack{level}_left", f"rack{level}_front"} if level else set()
    return GLSignature.from_elements([[1 if n in linked else 0 for n in names]])


def _setup_threading(world: World, rng: np.random.Generator) -> GLSignature:
    """The cable hangs from its wall attachment in front of the wall, right of the fixtures; the right gripper
    holds it near the tip. One grasp loop, through no fixture: {(0, 0, 0)}."""
    scene: ThreadingScene = world.scene  # type: ignore[assignment]
    torso = dict(zip(world.robot.torso_joints, (rng.uniform(-0.3, 0.0), rng.uniform(-0.1, 0.1)), strict=False))
    world.set_joint_positions({**world.robot.home, **torso})
    _tuck(world, "left", rng)
    tool_target = np.array([rng.uniform(0.4, 0.55), rng.uniform(0.3, 0.42), rng.uniform(0.15, 0.35)])
    if (miss := reach(world, "right", tool_target)) > 0.01:
        raise _Rejected(f"right tool cannot reach {np.round(tool_target, 3).tolist()} (off by {miss:.3f} m)")
    tool = world.tool_position("right")
    root = np.asarray(scene.rope_root)
    loc = float(rng.uniform(0.93, 0.96))
    held = loc * scene.rope.length

    def route(sag: float) -> NDArray[np.float64]:
        low = np.array([0.5 * (root[0] + tool[0]) + 0.1, 0.45, min(root[2], tool[2]) - 0.2 - sag])
        return np.array([root, [root[0], root[1] - 0.08, root[2] - 0.1], low, tool])

    path = _fit_length(route, held)
    if path is None:
        raise _Rejected("no hanging route of the cable's length to the gripper")
    # continue past the grasp for the tail, pointing away from the wall
    path = np.vstack([path, tool + np.array([0.0, -1.0, 0.0])])
    lay_rope(world, path)
    world.grasp("right", loc)
    world.settle(max_time=3.0)
    return GLSignature.through(list(world.skeleton), [])


def _setup_pulling(world: World, rng: np.random.Generator) -> GLSignature:
    """The hose starts straight on the floor from the wall and is shoved six times at random locs towards random
    points of [0.5, 1.5] x [0.5, 1.5] (the paper's randomiser); the robot starts at q = 0 without a grasp."""
    scene: PullingScene = world.scene  # type: ignore[assignment]
    d = world.data
    root = np.asarray(scene.rope_root)
    lay_rope(world, np.array([root, root + [scene.rope.length + 1.0, 0.0, -0.05]]))
    world.settle(max_time=1.0)
    for _ in range(6):
        loc = float(rng.uniform(0.5, 1.0))
        i = min(int(loc * scene.rope.n_segments), scene.rope.n_segments - 1)
        body = world.rope_body_ids[i]
        target = d.xpos[body][:2] + rng.normal(0.0, 0.3, size=2)
        target = np.clip(target, 0.5, 1.5)
        for _ in range(round(1.5 / world.sim.timestep)):
            # a spring-damper on the point, capped at 12 N (the paper drags it with a soft connect constraint)
            p, v = d.xpos[body][:2], d.cvel[body][3:5]
            force = 40.0 * (target - p) - 6.0 * v
            norm = np.linalg.norm(force)
            d.xfrc_applied[body, :2] = force if norm < 12.0 else force * (12.0 / norm)
            if not world.step(1):
                raise _Rejected(f"unstable while shoving the hose: {world.instability}")
        d.xfrc_applied[:] = 0.0
    world.settle(max_time=3.0)
    return GLSignature()


def _setup_file(world: World, rng: np.random.Generator) -> GLSignature:
    """A scene file's start: the start gripper's tool at ``start.tool`` (the other arm tucked), the rope laid from
    its root along ``start.route`` to the tool (the route's inner points sagging until its length is the rope's up
    to the held loc, the rest continuing away from the robot), grasped there and settled. The expected signature is
    the file's ``start.linked``, or, when it gives none, whatever the settled state's is."""
    scene: FileScene = world.scene  # type: ignore[assignment]
    world.set_joint_positions(dict(world.robot.home))
    for g in world.robot.gripper_names:
        if g != scene.start_gripper:
            _tuck(world, g, rng)
    target = np.asarray(scene.start_tool, dtype=float)
    if (miss := reach(world, scene.start_gripper, target)) > 0.01:
        raise _Rejected(f"{scene.start_gripper} tool cannot reach {np.round(target, 3).tolist()} (off by {miss:.3f} m)")
    tool = world.tool_position(scene.start_gripper)
    root = np.asarray(scene.rope_root, dtype=float)
    inner = np.asarray(scene.start_route, dtype=float).reshape(-1, 3)
    held = scene.start_loc * scene.rope.length

    def route(sag: float) -> NDArray[np.float64]:
        return np.vstack([root, inner - [0.0, 0.0, sag], tool])

    path = _fit_length(route, held) if len(inner) else np.vstack([root, tool])
    if path is None:
        raise _Rejected(f"no route of {held:.2f} m (the rope up to loc {scene.start_loc}) along start.route")
    if scene.start_loc < 1.0:
        path = np.vstack([path, tool + np.array([0.0, 1.0, 0.0])])
    lay_rope(world, path)
    world.grasp(scene.start_gripper, scene.start_loc)
    world.settle(max_time=3.0)
    expected = scene.start_signature()
    return world.signature() if expected is None else expected


_SETUPS: dict[type[Scene], Callable[[World, np.random.Generator], GLSignature]] = {
    FileScene: _setup_file,
    UntangleScene: _setup_untangle,
    ThreadingScene: _setup_threading,
    PullingScene: _setup_pulling,
}

__all__ = ["CONTACT", "Trial", "TrialGenerationError", "check_state", "make_trial", "make_world", "reach"]
