"""Scenes from files: obstacles from an MJCF file, everything else from a small TOML file beside it.

A scene file (``ropeplan run --scene-file my_scene.toml``) looks like this (every key but ``obstacles``,
``attach``, ``goal`` and ``start`` has a default; docs/scenes.md describes each)::

    name = "hose_gate"
    task = "point_reaching"            # Alg. 1 to goal.point, or "threading" (Alg. 2 through goal.through)
    obstacles = "hose_gate.xml"         # MJCF with the obstacles, relative to this file; no robot, no rope
    # or a whole model and the body whose subtree holds the obstacles (the rest is left out):
    # obstacles = { file = "lab_scene.xml", body = "rack" }
    max_iterations = 150
    grasp_type = "connect"              # or "weld"

    [rope]                              # any field of ropeplan.sim.RopeConfig
    length = 1.4
    n_segments = 14

    [attach]
    point = [-0.75, 0.8, 0.1]           # where the rope's first body hangs (loc 0 is fixed here)

    [goal]
    point = [0.25, 0.4, 0.0]
    radius = 0.05
    keypoint_loc = 1.0
    through = ["gate"]                  # threading only: the obstacle loops to thread, in order

    [start]                             # the start: this gripper holds loc at tool, the rope laid along route
    gripper = "right"
    loc = 1.0
    tool = [0.15, 0.35, 0.1]
    route = [[-0.3, 0.75, 0.0], [-0.3, 0.45, 0.0]]
    linked = ["gate"]                   # optional: the obstacle loops the start's grasp loop links (checked)

    [randomize]                         # optional: +- uniform offsets per trial
    goal = [0.03, 0.03, 0.0]
    tool = [0.03, 0.03, 0.03]
    bodies = { pillar_b = [0.02, 0.0, 0.0] }

    [skeleton]                          # optional: obstacle loops given, instead of computed from the geoms
    loops = { gate = [[x, y, z], ...] }

Every value is checked when the file is read; a bad one is a :class:`SceneFileError` (a ``ValueError``) that names
the file and the field (``hose_gate.toml: start.tool: expected 3 numbers, got ...``).
"""

from __future__ import annotations

import math
import os
import re
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, fields, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ropeplan.files import FileTooLarge, read_bounded
from ropeplan.sim.rope import RopeConfig
from ropeplan.sim.scenes import Scene, _floor, _in_world
from ropeplan.topology import GLSignature, Skeleton
from ropeplan.topology.field import biot_savart_field

FILE_TASKS = ("point_reaching", "threading")
"""The tasks a scene file can name: ``point_reaching`` (the paper's Algorithm 1 towards ``goal.point``) and
``threading`` (Algorithm 2: through the obstacle loops of ``goal.through`` in order, then the tip to
``goal.point``; the goal signature is the one grasp loop linking every loop of ``goal.through`` once)."""

Vec3 = tuple[float, float, float]
_PREFIX = "scene-file:"


class SceneFileError(ValueError):
    """A scene file that cannot be read, or a field in it with a bad value (the message names both)."""


@dataclass(frozen=True)
class FileScene(Scene):
    """A scene read from a file (:func:`load_scene_file`); the obstacles are the MJCF's, under the ``obstacles``
    body, and the skeleton is computed from them (:mod:`ropeplan.sim.obstacle_loops`) unless the file gives one.

    Attributes (beyond :class:`~ropeplan.sim.scenes.Scene`'s):
        task: what the file is for (:data:`FILE_TASKS`).
        source: the scene file's path, for messages.
        obstacles_xml: the obstacles' MJCF text; obstacles_dir: where its relative asset paths start.
        model_body: the body of that MJCF whose subtree holds the obstacles, where the MJCF is a whole model
            (``obstacles = {file = ..., body = ...}``; see :func:`model_obstacles`); empty: the whole MJCF is
            obstacles.
        obstacles_file: the obstacles MJCF's name as the scene file gives it, for messages.
        model_place: where a whole model's frame lies in ropeplan's world (``obstacles = {..., pos = [x, y, z],
            yaw = degrees}``): the obstacles keep their pose in the model, and the model is turned by ``yaw`` about
            the vertical and moved by ``pos`` (m), as ``(x, y, z, yaw)``; zeros: the model's frame is the world's.
        start_gripper, start_loc, start_tool, start_route: the start grasp and the route the rope is laid along.
        start_linked: the obstacle loops the start's grasp loop must link (None: not checked).
        threading_order: for ``task = "threading"``, the obstacle loops to thread, in order (``goal.through``).
        given_loops: obstacle loops given by the file (name, points), or None.
        body_offsets: per body, the offset this trial moved it by (set by :meth:`randomized`).
        randomize_goal, randomize_tool: +- ranges of the goal's and the start tool's offsets.
        randomize_bodies: per body, +- ranges of its offset.
    """

    name: str = "file"
    task: str = "point_reaching"
    source: str = ""
    obstacles_xml: str = ""
    obstacles_dir: str = ""
    model_body: str = ""
    obstacles_file: str = ""
    model_place: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    start_gripper: str = "right"
    start_loc: float = 1.0
    start_tool: Vec3 = (0.15, 0.35, 0.1)
    start_route: tuple[Vec3, ...] = ()
    start_linked: tuple[str, ...] | None = None
    threading_order: tuple[str, ...] = ()
    given_loops: tuple[tuple[str, tuple[Vec3, ...]], ...] | None = None
    body_offsets: tuple[tuple[str, Vec3], ...] = ()
    randomize_goal: Vec3 = (0.0, 0.0, 0.0)
    randomize_tool: Vec3 = (0.0, 0.0, 0.0)
    randomize_bodies: tuple[tuple[str, Vec3], ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.task not in FILE_TASKS:
            raise ValueError(f"task: expected one of {list(FILE_TASKS)}, got {self.task!r}")
        if (self.task == "threading") != bool(self.threading_order):
            raise ValueError(
                "threading_order: a threading scene needs the obstacle loops to thread (goal.through), and only a "
                f"threading scene has them; got task {self.task!r} with {list(self.threading_order)}"
            )
        _in_world(self.start_tool, "start_tool")

    def obstacles_spec(self) -> mujoco.MjSpec:
        """The obstacles' MJCF as a spec, with this trial's body offsets applied."""
        spec = _obstacles_spec(
            self.obstacles_xml, self.obstacles_dir, self.model_body, self.obstacles_file, self.model_place
        )
        for body, offset in self.body_offsets:
            b = spec.body(body)
            b.pos = np.asarray(b.pos) + np.asarray(offset)
        return spec

    def build_environment(self, spec: mujoco.MjSpec) -> None:
        _floor(spec)
        frame = spec.worldbody.add_body(name=self.obstacle_body).add_frame()
        # attached with a prefix (MuJoCo warns about an empty one), then the file's own names are given back
        spec.attach(self.obstacles_spec(), prefix=_PREFIX, frame=frame)
        named = (("body", spec.bodies, spec.body), ("geom", spec.geoms, spec.geom), ("site", spec.sites, spec.site))
        for kind, elements, find in named:
            for element in elements:
                if element.name.startswith(_PREFIX):
                    name = element.name[len(_PREFIX) :]
                    if name and (find(name) is not None or _ROPE_NAME.fullmatch(name)):
                        raise _Refusal(self._taken(kind, name))
                    element.name = name

    def _taken(self, kind: str, name: str) -> str:
        """The refusal of an obstacle whose name the world already gives to its floor, robot or rope."""
        owner = "floor" if name == "floor" else "rope" if _ROPE_NAME.fullmatch(name) else "robot or scene"
        where = self.obstacles_file or "the obstacles MJCF"
        if self.model_body:
            other = f"or name a body whose subtree does not hold it instead of {self.model_body!r}"
        else:
            other = f'or, if it is a whole model, take only the obstacles: obstacles = {{file = "{where}", body = ...}}'
        return (
            f"obstacles: {where} has a {kind} named {name!r}, the name of a {kind} of ropeplan's {owner} (the world "
            f"has its own floor, robot and rope); rename the {kind} in {where}, {other}"
        )

    def skeleton(self) -> Skeleton:
        """The given or computed obstacle loops; in a threading scene, each loop of ``threading_order`` runs so that
        its field at its centre points the way the cable threads it (:func:`threading_oriented`)."""
        if self.given_loops is not None:
            loops = Skeleton({name: np.asarray(points) for name, points in self.given_loops})
        else:
            loops = _computed_skeleton(
                self.obstacles_xml,
                self.obstacles_dir,
                self.model_body,
                self.obstacles_file,
                self.body_offsets,
                self.model_place,
            )
        if self.task != "threading":
            return loops
        return threading_oriented(loops, self.threading_order, self.rope_root, self.goal_point)

    def subgoals(self) -> tuple[GLSignature, ...]:
        """The threading task's goal signatures in order: through the first loop of ``threading_order``, the first
        two, ..., all of them (as :meth:`ropeplan.sim.scenes.ThreadingScene.subgoals`).

        Raises:
            ValueError: for a scene whose task is not threading.
        """
        if self.task != "threading":
            raise ValueError(f"{self.source or self.name}: a {self.task} scene has no threading subgoals")
        names = list(self.skeleton())
        return tuple(
            GLSignature.through(names, self.threading_order[: k + 1]) for k in range(len(self.threading_order))
        )

    def start_signature(self) -> GLSignature | None:
        """The expected start signature (one grasp loop linked with ``start_linked``), or None."""
        if self.start_linked is None:
            return None
        return GLSignature.through(list(self.skeleton()), self.start_linked)

    def randomized(self, rng: np.random.Generator) -> FileScene:
        def draw(spread: Vec3) -> np.ndarray:
            return rng.uniform(-1.0, 1.0, size=3) * np.asarray(spread)

        goal = tuple(float(v) for v in np.asarray(self.goal_point) + draw(self.randomize_goal))
        tool = tuple(float(v) for v in np.asarray(self.start_tool) + draw(self.randomize_tool))
        offsets = tuple((body, tuple(float(v) for v in draw(spread))) for body, spread in self.randomize_bodies)
        return replace(self, goal_point=goal, start_tool=tool, body_offsets=offsets)  # type: ignore[arg-type]


def threading_oriented(
    skeleton: Skeleton, order: tuple[str, ...], start: Vec3, goal: Vec3, *, min_alignment: float = 0.3
) -> Skeleton:
    """``skeleton`` with each loop of ``order`` reversed where needed so that its Biot-Savart field at its centre
    points along the way the cable threads it: from the previous loop's centre (the first: ``start``, the rope's
    attachment) towards the next one's (the last: ``goal``). Threading's field cost and disc test push the tip
    along that field (:func:`ropeplan.control.costs.threading_cost`), as the built-in Threading scene's loops are
    listed for (:meth:`ropeplan.sim.scenes.ThreadingScene.skeleton`). A signature does not depend on a loop's
    direction (h counts |linking|), so the classes stay those of the unoriented skeleton.

    Raises:
        ValueError: (naming ``goal.through``) where the way through a loop runs within ``acos(min_alignment)`` of
            its plane, so that no direction can be told.
    """
    loops = {name: np.asarray(skeleton[name], dtype=np.float64) for name in skeleton}
    missing = [n for n in order if n not in loops]
    if missing:
        raise ValueError(
            f"goal.through: this trial's skeleton has no loop named {missing[0]!r} (its loops: {list(loops)}); a "
            "randomized body that touches another changes the loops' names"
        )
    centres = [loops[n].mean(axis=0) for n in order]
    way = [np.asarray(start, dtype=np.float64), *centres, np.asarray(goal, dtype=np.float64)]
    for k, name in enumerate(order):
        along = way[k + 2] - way[k]
        field_at = biot_savart_field(loops[name], centres[k][None])[0]
        cos = float(field_at @ along) / float(np.linalg.norm(field_at) * np.linalg.norm(along) + 1e-12)
        if abs(cos) < min_alignment:
            raise ValueError(
                f"goal.through: the way through {name!r} (from {np.round(way[k], 3).tolist()} to "
                f"{np.round(way[k + 2], 3).tolist()}) runs almost in the loop's plane (cos {cos:.2f}); move the loops, "
                "the attachment or the goal so the cable crosses each loop"
            )
        if cos < 0:
            loops[name] = loops[name][::-1].copy()
    return Skeleton(loops)


@lru_cache(maxsize=16)
def _computed_skeleton(
    xml: str,
    where: str,
    body: str,
    file: str,
    offsets: tuple[tuple[str, Vec3], ...],
    place: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
) -> Skeleton:
    from ropeplan.sim.obstacle_loops import skeleton_from_model

    scene = FileScene(
        obstacles_xml=xml,
        obstacles_dir=where,
        model_body=body,
        obstacles_file=file,
        body_offsets=offsets,
        model_place=place,
    )
    spec = mujoco.MjSpec()
    scene.build_environment(spec)  # the floor and the obstacles, as in the world
    return skeleton_from_model(spec.compile(), bodies=[scene.obstacle_body]).skeleton


_TOP = (
    "name",
    "search_path",
    "task",
    "obstacles",
    "max_iterations",
    "grasp_type",
    "rope",
    "attach",
    "goal",
    "start",
    "randomize",
    "skeleton",
)
_SECTIONS: dict[str, tuple[str, ...]] = {
    "attach": ("point",),
    "goal": ("point", "radius", "keypoint_loc", "through"),
    "start": ("gripper", "loc", "tool", "route", "linked"),
    "randomize": ("goal", "tool", "bodies"),
    "skeleton": ("loops",),
    "rope": tuple(f.name for f in fields(RopeConfig)),
}
_REQUIRED = {"obstacles": None, "attach": ("point",), "goal": ("point",), "start": ("tool",)}


def load_scene_file(path: str | Path) -> FileScene:
    """Read and check a scene file (the format is in this module's docstring).

    Raises:
        SceneFileError: naming the file and the field, for a file that cannot be read or is not TOML, an unknown or
            missing field, a value of the wrong type or out of range, or an obstacles MJCF that MuJoCo refuses.
    """
    p = Path(path)
    where = p.name
    try:
        data = tomllib.loads(read_bounded(p, limit=MAX_SCENE_BYTES, what="scene file").decode("utf-8"))
    except FileTooLarge as exc:
        raise SceneFileError(str(exc)) from None
    except OSError as exc:
        raise SceneFileError(f"{path}: cannot read the scene file ({exc.strerror or exc})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SceneFileError(f"{where}: not valid TOML ({exc})") from None
    except RecursionError:
        raise SceneFileError(f"{where}: not valid TOML (nested too deeply)") from None
    try:
        return _scene_from(data, p)
    except SceneFileError:
        raise
    except ValueError as exc:
        raise SceneFileError(f"{where}: {exc}") from None


def _scene_from(data: dict[str, Any], path: Path) -> FileScene:
    _check_layout(data)
    obstacles, model_body, model_place = _obstacles_field(data["obstacles"])
    allowed = _search_path(data, path)
    xml_path = _inside(path.parent / obstacles, allowed, "obstacles")
    xml = obstacles_text(xml_path, allowed)
    bodies = _obstacle_bodies(xml, str(xml_path.parent), model_body, obstacles)
    goal = _section(data, "goal")
    start = _section(data, "start")
    rnd = _section(data, "randomize") if "randomize" in data else {}
    kwargs: dict[str, Any] = {
        "name": _string(data.get("name", path.stem), "name"),
        "source": str(path),
        "obstacles_xml": xml,
        "obstacles_dir": str(xml_path.parent),
        "model_body": model_body,
        "obstacles_file": obstacles,
        "model_place": model_place,
        "rope_root": _vec(_section(data, "attach")["point"], "attach.point"),
        "goal_point": _vec(goal["point"], "goal.point"),
        **_start_fields(start),
        "randomize_goal": _spread(rnd.get("goal", [0, 0, 0]), "randomize.goal"),
        "randomize_tool": _spread(rnd.get("tool", [0, 0, 0]), "randomize.tool"),
        "randomize_bodies": _body_spreads(rnd, bodies, obstacles),
        **_optional_fields(data, goal),
    }
    if "skeleton" in data:
        kwargs["given_loops"] = _given_loops(_section(data, "skeleton"))
    task = _string(data.get("task", "point_reaching"), "task")
    if task not in FILE_TASKS:
        raise ValueError(f"task: expected one of {list(FILE_TASKS)}, got {task!r}")
    try:
        scene = FileScene(**kwargs)  # the task is set below, with the loops a threading task needs
    except ValueError as exc:
        raise ValueError(_field_name(str(exc))) from None
    if "linked" in start:
        scene = replace(scene, start_linked=_loop_names(scene, start["linked"], "start.linked"))
    return _with_task(scene, task, goal)


def _check_layout(data: dict[str, Any]) -> None:
    """The scene file's fields and sections are known ones, and the required ones are there."""
    unknown = [k for k in data if k not in _TOP]
    if unknown:
        raise ValueError(f"{unknown[0]}: unknown field; a scene file has {', '.join(_TOP)}")
    for key, required in _REQUIRED.items():
        if key not in data:
            raise ValueError(f"{key}: missing (a scene file needs obstacles, attach.point, goal.point, start.tool)")
        if required is not None:
            section = _section(data, key)
            for sub in required:
                if sub not in section:
                    raise ValueError(f"{key}.{sub}: missing")
    for key in _SECTIONS:
        if key in data:
            section = _section(data, key)
            bad = [k for k in section if k not in _SECTIONS[key]]
            if bad:
                raise ValueError(f"{key}.{bad[0]}: unknown field; [{key}] has {', '.join(_SECTIONS[key])}")


def _start_fields(start: dict[str, Any]) -> dict[str, Any]:
    """The ``[start]`` section's fields of a :class:`FileScene`, checked."""
    fields: dict[str, Any] = {
        "start_tool": _vec(start["tool"], "start.tool"),
        "start_route": tuple(
            _vec(w, f"start.route[{i}]") for i, w in enumerate(_list(start.get("route", []), "start.route"))
        ),
        "start_gripper": _string(start.get("gripper", "right"), "start.gripper"),
        "start_loc": _number(start.get("loc", 1.0), "start.loc"),
    }
    if not 0.0 <= fields["start_loc"] <= 1.0:
        raise ValueError(f"start.loc: expected a loc in [0, 1], got {fields['start_loc']!r}")
    if fields["start_gripper"] not in ("left", "right"):
        raise ValueError(f"start.gripper: expected 'left' or 'right', got {fields['start_gripper']!r}")
    return fields


def _optional_fields(data: dict[str, Any], goal: dict[str, Any]) -> dict[str, Any]:
    """The fields a scene file may leave to :class:`FileScene`'s defaults: the rope, the goal's radius and keypoint,
    the iteration limit and the grasp type."""
    fields: dict[str, Any] = {}
    if data.get("rope", {}):
        try:
            values: dict[str, Any] = {k: _rope_value(k, v) for k, v in _section(data, "rope").items()}
            fields["rope"] = RopeConfig(**values)
        except ValueError as exc:
            raise ValueError(f"rope.{exc}") from None
    if "radius" in goal:
        fields["goal_radius"] = _number(goal["radius"], "goal.radius")
    if "keypoint_loc" in goal:
        fields["keypoint_loc"] = _number(goal["keypoint_loc"], "goal.keypoint_loc")
    if "max_iterations" in data:
        value = data["max_iterations"]
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"max_iterations: expected an integer, got {value!r}")
        fields["max_iterations"] = value
    if "grasp_type" in data:
        fields["grasp_type"] = _string(data["grasp_type"], "grasp_type")
    return fields


def _body_spreads(rnd: dict[str, Any], bodies: set[str], obstacles: str) -> tuple[tuple[str, Vec3], ...]:
    """``randomize.bodies``: per obstacle body, the +- ranges of its offset."""
    spreads = rnd.get("bodies", {})
    if not isinstance(spreads, dict):
        raise ValueError(f"randomize.bodies: expected a table body name -> [dx, dy, dz], got {spreads!r}")
    for body in spreads:
        if body not in bodies:
            raise ValueError(f"randomize.bodies.{body}: no such body in {obstacles}; its bodies are {sorted(bodies)}")
    return tuple((b, _spread(v, f"randomize.bodies.{b}")) for b, v in spreads.items())


def _given_loops(skeleton: dict[str, Any]) -> tuple[tuple[str, tuple[Vec3, ...]], ...]:
    """``skeleton.loops``: the obstacle loops the file gives instead of computing them, each checked."""
    loops = skeleton.get("loops", {})
    if not isinstance(loops, dict) or not loops:
        raise ValueError("skeleton.loops: expected a table loop name -> [[x, y, z], ...] with at least one loop")
    given = tuple(
        (
            name,
            tuple(_vec(q, f"skeleton.loops.{name}[{i}]") for i, q in enumerate(_list(pts, f"skeleton.loops.{name}"))),
        )
        for name, pts in loops.items()
    )
    Skeleton({name: np.asarray(pts) for name, pts in given})  # checks each loop (3 distinct points, ...)
    return given


def _with_task(scene: FileScene, task: str, goal: dict[str, Any]) -> FileScene:
    """``scene`` with its task; a threading scene with the loops to thread, in order (``goal.through``)."""
    if task == "threading":
        if "through" not in goal:
            raise ValueError("goal.through: missing (a threading scene names the obstacle loops to thread, in order)")
        order = _loop_names(scene, goal["through"], "goal.through")
        if not order or len(set(order)) != len(order):
            raise ValueError(f"goal.through: expected distinct obstacle loop names, at least one, got {list(order)}")
        return replace(scene, task=task, threading_order=order)
    if "through" in goal:
        raise ValueError(f"goal.through: only a threading scene threads loops; this file's task is {task!r}")
    return scene


MAX_SCENE_BYTES = 1 << 20
"""The largest scene file (TOML) read."""
MAX_MJCF_BYTES = 16 << 20
"""The largest MJCF file (the obstacles and each file they include) read."""
MAX_INCLUDES = 100
"""The most ``<include>`` elements the obstacles may have, all files together (an include may include)."""

_ASSET_DIRS = {"mesh": "meshdir", "hfield": "meshdir", "skin": "meshdir", "texture": "texturedir"}
_FILE_ATTRIBUTES = ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback")


def _obstacles_spec(
    xml: str,
    where: str,
    body: str = "",
    file: str = "",
    place: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
) -> mujoco.MjSpec:
    """The obstacles' MJCF text as a spec whose relative mesh and texture files start at ``where``; with ``body``,
    only that body's subtree, placed by ``place`` (:func:`model_obstacles`; ``file`` names the MJCF in messages)."""
    spec = mujoco.MjSpec.from_string(xml)
    if where:
        spec.meshdir = str(Path(where) / (spec.meshdir or ""))
        spec.texturedir = str(Path(where) / (spec.texturedir or ""))
    return model_obstacles(spec, body, file or "the obstacles MJCF", place) if body else spec


class _Refusal(ValueError):
    """A refusal of the obstacles whose message is complete (not one of MuJoCo's, to be wrapped)."""


def _obstacles_field(value: object) -> tuple[str, str, tuple[float, float, float, float]]:
    """The ``obstacles`` field: the MJCF file, the body whose subtree holds the obstacles ("": the whole file) and
    where the model's frame lies in the world (x, y, z, yaw in degrees; zeros for a file of obstacles alone)."""
    if isinstance(value, str):
        return value, "", (0.0, 0.0, 0.0, 0.0)
    if not isinstance(value, dict):
        raise ValueError(
            'obstacles: expected the path of an MJCF file, or a table {file = "model.xml", body = "rack"} naming '
            f"a whole model and the body whose subtree holds the obstacles, got {value!r}"
        )
    bad = [k for k in value if k not in ("file", "body", "pos", "yaw")]
    if bad:
        raise ValueError(f"obstacles.{bad[0]}: unknown field; obstacles = {{...}} has file, body, pos, yaw")
    for key in ("file", "body"):
        if key not in value:
            raise ValueError(f'obstacles.{key}: missing (obstacles = {{file = "model.xml", body = "rack"}})')
    x, y, z = _vec(value.get("pos", [0.0, 0.0, 0.0]), "obstacles.pos")
    yaw = value.get("yaw", 0.0)
    if isinstance(yaw, bool) or not isinstance(yaw, (int, float)) or not math.isfinite(yaw):
        raise ValueError(f"obstacles.yaw: expected the model's turn about the vertical in degrees, got {yaw!r}")
    place = (float(x), float(y), float(z), float(yaw))
    return _string(value["file"], "obstacles.file"), _string(value["body"], "obstacles.body"), place


def _obstacle_bodies(xml: str, where: str, body: str, file: str) -> set[str]:
    """The names of the obstacles' bodies, once MuJoCo has loaded them and they fit into a world beside its floor.

    Raises:
        ValueError: naming ``obstacles`` and ``file``, where MuJoCo refuses the MJCF or the obstacles' subtree.
    """
    try:
        spec = _obstacles_spec(xml, where, body, file)
        model = spec.compile()
        FileScene(obstacles_xml=xml, obstacles_dir=where, model_body=body, obstacles_file=file).build_environment(
            mujoco.MjSpec()
        )
    except _Refusal:
        raise
    except ValueError as exc:
        raise ValueError(f"obstacles: MuJoCo cannot load {file} ({exc})") from None
    return {model.body(b).name for b in range(1, model.nbody)}


_ROPE_NAME = re.compile(r"rope_(geom_)?\d+")
"""The names of the rope's bodies and geoms (:func:`ropeplan.sim.rope.build_rope`)."""
_MODEL_PREFIX = "model:"
_LEFT_OUT = (
    "lights",
    "cameras",
    "keys",
    "actuators",
    "sensors",
    "tendons",
    "equalities",
    "excludes",
    "pairs",
    "flexes",
    "skins",
    "numerics",
    "texts",
    "tuples",
)
"""What a model's obstacles leave out of the elements that come with their subtree: what is not an obstacle
(lights, cameras), and what belongs to the whole model (keyframes, actuators, sensors, tendons, constraints, contact
pairs and exclusions, flexes, skins, custom data)."""


def model_obstacles(
    spec: mujoco.MjSpec, body: str, file: str, place: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
) -> mujoco.MjSpec:
    """The obstacles of a whole model: a new spec holding ``body``'s subtree, placed where it is in ``spec``'s world
    and then with that world's frame at ``place`` (x, y, z in m and a yaw about the vertical in degrees), with the
    default classes, materials, textures and meshes its geoms use and the compiler settings it was read
    with (each element keeps those of its file: angles, Euler sequences, mesh and texture folders). Everything else
    is left out: the other bodies (a robot, a rope, a floor, the rest of the lab), the lights and cameras (also
    those in the subtree), keyframes, actuators, sensors, tendons, constraints and unused assets. The elements keep
    their names.

    Raises:
        ValueError: naming ``obstacles.body`` and ``file``, for a body the model does not have (listing those it
            has), the world body, or a subtree with joints (obstacles are fixed).
    """
    root = spec.body(body)
    if root is None or body == "world":
        names = [b.name for b in spec.bodies[1:] if b.name]
        what = "the world body holds the whole model" if body == "world" else f"{file} has no body named {body!r}"
        raise _Refusal(
            f"obstacles.body: {what}; name the body whose subtree holds the obstacles, one of {names or '(none)'}"
        )
    joints = [j.name or f"#{k}" for k, j in enumerate(root.find_all(mujoco.mjtObj.mjOBJ_JOINT))]
    if joints:
        raise _Refusal(
            f"obstacles.body: body {body!r} of {file} moves (its subtree has joints: {joints}; a robot or a movable "
            "part); obstacles are fixed: name a body whose subtree has no joints"
        )
    pos, quat = _placed(*_world_pose(root), place)
    obstacles = mujoco.MjSpec()
    attached = obstacles.worldbody.add_frame().attach_body(root, _MODEL_PREFIX, "")
    attached.pos, attached.quat = pos, quat
    attached.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    for kind in _LEFT_OUT:
        for element in list(getattr(obstacles, kind)):
            obstacles.delete(element)
    _delete_unused_assets(obstacles)
    for element in [*obstacles.bodies, *obstacles.frames, *obstacles.geoms, *obstacles.sites]:
        if element.name.startswith(_MODEL_PREFIX):
            element.name = element.name[len(_MODEL_PREFIX) :]
    return obstacles


def _placed(
    pos: np.ndarray, quat: np.ndarray, place: tuple[float, float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """A pose in a model's frame as a pose in the world, the model's frame at ``place`` (x, y, z, yaw in degrees)."""
    x, y, z, yaw = place
    half = math.radians(yaw) / 2.0
    turn = np.array([math.cos(half), 0.0, 0.0, math.sin(half)])
    moved = np.zeros(3)
    mujoco.mju_rotVecQuat(moved, np.asarray(pos, dtype=np.float64), turn)
    turned = np.zeros(4)
    mujoco.mju_mulQuat(turned, turn, np.asarray(quat, dtype=np.float64))
    return moved + np.array([x, y, z]), turned


def _world_pose(body: mujoco.MjsBody) -> tuple[np.ndarray, np.ndarray]:
    """``body``'s position and orientation (a unit quaternion) in its spec's world: its own pose composed with
    those of the frames and bodies above it, each orientation resolved with its element's compiler settings."""
    chain: list[mujoco.MjsBody | mujoco.MjsFrame] = []
    element: mujoco.MjsBody | mujoco.MjsFrame | None = body
    while element is not None and not (isinstance(element, mujoco.MjsBody) and element.name == "world"):
        chain.append(element)
        element = element.frame if element.frame is not None else element.parent
    pos, quat = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    for element in reversed(chain):
        if element.alt.type == mujoco.mjtOrientation.mjORIENTATION_QUAT:
            local = np.asarray(element.quat, dtype=np.float64)
        else:
            local = np.asarray(
                mujoco.MjSpec.resolve_orientation(element.compiler.degree, element.compiler.eulerseq, element.alt)
            )
        offset = np.zeros(3)
        mujoco.mju_rotVecQuat(offset, np.asarray(element.pos, dtype=np.float64), quat)
        composed = np.zeros(4)
        mujoco.mju_mulQuat(composed, quat, local / np.linalg.norm(local))
        pos, quat = pos + offset, composed
    return pos, quat


def _delete_unused_assets(spec: mujoco.MjSpec) -> None:
    """Delete the meshes, height fields, materials and textures no geom or site of ``spec`` uses."""
    meshes = {g.meshname for g in spec.geoms}
    fields_used = {g.hfieldname for g in spec.geoms}
    materials = {g.material for g in spec.geoms} | {s.material for s in spec.sites}
    materials |= {m.material for m in spec.meshes if m.name in meshes}
    textures = {t for m in spec.materials if m.name in materials for t in m.textures}
    for kind, used in (("meshes", meshes), ("hfields", fields_used), ("materials", materials), ("textures", textures)):
        for asset in list(getattr(spec, kind)):
            if asset.name not in used or not asset.name:
                spec.delete(asset)


def _search_path(data: dict[str, Any], path: Path) -> tuple[Path, ...]:
    """The folders a scene file's references may lead into: its own, and those of its ``search_path`` (relative to
    it), their links resolved."""
    extra = _list(data.get("search_path", []), "search_path")
    dirs = [path.parent, *(path.parent / _string(d, f"search_path[{i}]") for i, d in enumerate(extra))]
    return tuple(Path(os.path.realpath(d)) for d in dirs)


def _inside(target: Path, allowed: tuple[Path, ...], where: str) -> Path:
    """``target`` with its links resolved, when it lies in one of the ``allowed`` folders."""
    real = Path(os.path.realpath(target))
    if not any(real == d or d in real.parents for d in allowed):
        raise ValueError(
            f"{where}: {target} is outside the scene's folder {allowed[0]} (a scene file reads only files beside it; "
            "list other folders in its search_path)"
        )
    return real


def obstacles_text(xml_path: Path, allowed: tuple[Path, ...]) -> str:
    """The obstacles' MJCF, self-contained: each ``<include>`` replaced by the included file's elements, and every
    mesh and texture folder made absolute, all resolved from the MJCF's own folder (never the working directory)
    and checked to lie in the ``allowed`` folders. A file with no references is returned as it is.

    Raises:
        ValueError: naming ``obstacles`` and the file, for one that cannot be read, is too large, is not XML, or a
            reference that leaves the allowed folders.
    """
    text = _read_mjcf(xml_path)
    if "file" not in text and "dir" not in text:
        return text
    root = _parse_mjcf(text, xml_path)
    changed = _inline_includes(root, xml_path.parent, allowed, [0])
    changed |= _absolute_asset_dirs(root, xml_path.parent, allowed)
    return ET.tostring(root, encoding="unicode") if changed else text


def _read_mjcf(path: Path) -> str:
    try:
        return read_bounded(path, limit=MAX_MJCF_BYTES, what="obstacles").decode("utf-8")
    except FileTooLarge as exc:
        raise ValueError(str(exc)) from None
    except UnicodeDecodeError:
        raise ValueError(f"obstacles: {path} is not UTF-8 text") from None
    except OSError as exc:
        raise ValueError(f"obstacles: cannot read {path} ({exc.strerror or exc})") from None


def _parse_mjcf(text: str, path: Path) -> ET.Element:
    try:
        return ET.fromstring(text)
    except ET.ParseError as exc:
        raise ValueError(f"obstacles: {path.name} is not valid XML ({exc})") from None


def _inline_includes(root: ET.Element, base: Path, allowed: tuple[Path, ...], count: list[int]) -> bool:
    """Replace each ``<include file=...>`` under ``root`` by the included file's elements (files relative to
    ``base``, the main MJCF's folder, as MuJoCo reads them); returns whether there was one."""
    found = False
    for parent in list(root.iter()):
        for i, child in enumerate(list(parent)):
            if child.tag != "include":
                continue
            count[0] += 1
            if count[0] > MAX_INCLUDES:
                raise ValueError(f"obstacles: more than {MAX_INCLUDES} <include> elements")
            name = child.get("file", "")
            included = _parse_mjcf(
                _read_mjcf(_inside(base / name, allowed, f"obstacles: <include file={name!r}>")), base / name
            )
            _inline_includes(included, base, allowed, count)
            parent.remove(child)
            for k, element in enumerate(list(included)):
                parent.insert(i + k, element)
            found = True
    return found


def _absolute_asset_dirs(root: ET.Element, base: Path, allowed: tuple[Path, ...]) -> bool:
    """Make the compiler's mesh and texture folders absolute (from ``base``), and check that every asset file they
    lead to lies in the ``allowed`` folders; returns whether the MJCF has asset files or folders."""
    compiler = root.find("compiler")
    settings = {} if compiler is None else dict(compiler.attrib)
    dirs = {kind: base / settings.get(kind, settings.get("assetdir", "")) for kind in ("meshdir", "texturedir")}
    for element in root.iter():
        if element.tag == "model" and element.get("file"):
            raise ValueError(
                f"obstacles: <model file={element.get('file')!r}>: a scene file does not read models for <attach> "
                "(MuJoCo would read them and their files from outside the scene's folders); write the model's "
                "bodies into the MJCF or <include> its file"
            )
        for attribute in _FILE_ATTRIBUTES if element.tag in _ASSET_DIRS else ():
            if name := element.get(attribute):
                where = f"obstacles: <{element.tag} {attribute}={name!r}>"
                _inside(dirs[_ASSET_DIRS[element.tag]] / name, allowed, where)
    if compiler is None or not any(k in settings for k in ("meshdir", "texturedir", "assetdir")):
        return False
    compiler.attrib.pop("assetdir", None)
    for kind, folder in dirs.items():
        compiler.set(kind, str(_inside(folder, allowed, f"obstacles: compiler {kind}")))
    return True


def _loop_names(scene: FileScene, value: object, where: str) -> tuple[str, ...]:
    """A list of the scene's obstacle-loop names (its skeleton's, computed or given)."""
    names = tuple(_string(n, f"{where}[{i}]") for i, n in enumerate(_list(value, where)))
    known = list(scene.skeleton())
    missing = [n for n in names if n not in known]
    if missing:
        raise ValueError(f"{where}: no obstacle loop named {missing[0]!r}; the skeleton's loops are {known}")
    return names


_FIELD_NAMES = {
    "rope_root": "attach.point",
    "goal_point": "goal.point",
    "goal_radius": "goal.radius",
    "keypoint_loc": "goal.keypoint_loc",
    "start_tool": "start.tool",
}


def _field_name(message: str) -> str:
    """A Scene's error message with its attribute name replaced by the scene file's field name."""
    name, sep, rest = message.partition(":")
    return f"{_FIELD_NAMES.get(name, name)}{sep}{rest}"


def _section(data: dict[str, Any], key: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ValueError(f"{key}: expected a table [{key}], got {value!r}")
    return value


def _list(value: object, where: str) -> list[object]:
    if not isinstance(value, list):
        raise ValueError(f"{where}: expected a list, got {value!r}")
    return value


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ValueError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _string(value: object, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{where}: expected a non-empty string, got {value!r}")
    return value


def _vec(value: object, where: str) -> Vec3:
    if not isinstance(value, list) or len(value) != 3:
        raise ValueError(f"{where}: expected 3 numbers [x, y, z], got {value!r}")
    x, y, z = (_number(v, where) for v in value)
    return (x, y, z)


def _spread(value: object, where: str) -> Vec3:
    spread = _vec(value, where)
    if min(spread) < 0.0:
        raise ValueError(f"{where}: expected non-negative +- ranges, got {list(spread)}")
    return spread


def _rope_value(key: str, value: object) -> float | int | tuple[float, ...]:
    if key == "rgba":
        if not isinstance(value, list) or len(value) != 4:
            raise ValueError(f"rgba: expected 4 numbers, got {value!r}")
        return tuple(_number(v, "rgba") for v in value)
    if key == "n_segments":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"n_segments: expected an integer, got {value!r}")
        return value
    return _number(value, key)


__all__ = ["FILE_TASKS", "FileScene", "SceneFileError", "load_scene_file", "model_obstacles", "threading_oriented"]
