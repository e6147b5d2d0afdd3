r"""The paper's tasks as Gymnasium environments: the agent is the controller, one action per control step.

``RopeEnv(task)`` runs a Pulling, Untangle or Threading trial with the agent in MPPI's place and no planner:

- **action**: the joint-velocity command of one control step, one entry per actuator in the robot description's
  control order (torso, then per gripper its arm and its fingers; rad/s), a ``Box`` in the actuators' ranges,
  executed for :data:`STEP_DURATION` = 0.2 s (MPPI's mean control-step duration, the paper's) with the world's
  wind-up clamp (:meth:`~ropeplan.sim.World.control_step`). An action outside the ranges is clipped to them. With
  ``normalized_actions=True`` the action is a ``Box(-1, 1)`` instead, mapped affinely onto the ranges
  (:math:`u = \ell + (a + 1)(h - \ell)/2`, so -1 is an actuator's lowest velocity and 1 its highest), as most
  reinforcement-learning libraries expect; clipped to [-1, 1] first.
  After the step, the paper's grasp dynamics (:meth:`~ropeplan.sim.World.update_grasps`) let the fingers grasp and
  release: a gripper opened past its threshold lets go, a closed one near the rope takes it. Threading's loop has
  no grasp dynamics (its grasps change only by planned hand-overs); here no planner hands over, so they are on in
  every task (``grasp_dynamics=False`` gives the loop's behaviour).
- **observation**: :mod:`ropeplan.envs.observation` (joint positions and velocities, rope points, keypoint, grasp
  state, the G_L-signature, the goal, Threading's stage).
- **reward**: minus the task's cost of the executed step: the MPPI cost of the loop (Pulling and Untangle:
  :func:`~ropeplan.control.costs.point_reaching_cost` towards the goal; Threading:
  :func:`~ropeplan.control.costs.threading_cost` towards the centre of the current stage's fixture, as the paper
  aims, then the point-reaching cost towards the goal), with the grasps held before the step as the grasp goal,
  evaluated on the step as a one-step sample (:mod:`ropeplan.envs.transition`). Each term's share is in
  ``info["cost_terms"]``. With H = 1 the ``smoothness`` term (the change between consecutive commands of a
  sample) is 0.
- **terminated**: on success, as the loops decide it (Pulling, Untangle: the keypoint inside the goal radius;
  Threading: every fixture threaded by the signature, :mod:`ropeplan.envs.subgoal`, the tip inside the goal radius
  and the final signature), or when the step made the simulation unstable: the world is then put back in its state
  before the step, that state is the observation, ``info["reason"]`` says why, the reward holds the cost's
  ``unstable`` term, and the episode cannot go on (reset it).
- **truncated**: at the iteration limit (the scene's, 300 or 325 as the paper's, or ``max_iterations``).
- **reset(seed=s)** seeds the environment's generator, as Gymnasium's environments do, and the generator draws the
  trial: a trial seed from :attr:`RopeEnv.trial_seeds` (for Untangle, whose trials need the trap test, the seeds
  of the trial bank, :mod:`ropeplan.tasks.bank`, so that a reset takes a second, not minutes; for Pulling and
  Threading, any seed). ``reset(options={"trial": k})`` starts the trial of ``ropeplan run TASK --seed k`` (the
  same scene settings and robot) whatever the pool. Generated trials are kept (the last :data:`TRIAL_CACHE`), so
  resetting to a trial again costs a snapshot restore, not a generation.
- **render_mode="rgb_array"**: :class:`~ropeplan.sim.render.WorldRenderer`'s picture (skeleton, grasp loops, goal,
  keypoint), offscreen through EGL by default.

Example:
    >>> import gymnasium, ropeplan.envs  # doctest: +SKIP
    >>> env = gymnasium.make("ropeplan/Untangle-v0")  # doctest: +SKIP
    >>> obs, info = env.reset(options={"trial": 7})  # doctest: +SKIP
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())  # doctest: +SKIP
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable, Mapping
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ropeplan.control import GraspGoal, MPPIConfig
from ropeplan.control.costs import Cost, point_reaching_cost, threading_cost
from ropeplan.envs.observation import Observer
from ropeplan.envs.subgoal import SubgoalTracker
from ropeplan.envs.transition import Readout, transition_result
from ropeplan.sim import (
    ThreadingScene,
    Trial,
    TrialGenerationError,
    World,
    make_world,
)
from ropeplan.sim.render import WorldRenderer
from ropeplan.tasks.acceptance import RULE_VERSION, make_task_trial
from ropeplan.tasks.bank import banked_seeds
from ropeplan.tasks.protocol import task_scene
from ropeplan.tasks.record import elements_of
from ropeplan.tasks.registry import TASKS, robot_model
from ropeplan.tasks.robots import DEFAULT_ROBOT, robot_entry
from ropeplan.tasks.threading import ThreadingConfig
from ropeplan.topology import GLSignature
from ropeplan.validation import MAX_SEED, as_seed

ENV_IDS = {"ropeplan/Pulling-v0": "pulling", "ropeplan/Untangle-v0": "untangle", "ropeplan/Threading-v0": "threading"}
"""The registered ids and their tasks (:mod:`ropeplan.envs` registers them on import)."""
STEP_DURATION = MPPIConfig().duration
"""Simulated seconds of one action (MPPI's mean control-step duration, 0.2 s)."""
TRIAL_CACHE = 4
"""How many generated trials an environment keeps for resets to their seeds."""
TRIAL_DRAWS = 8  # reset(): trial seeds drawn before giving up (a seed may have no valid trial)
RESET_OPTIONS = ("trial",)
"""The keys ``reset(options=...)`` reads."""


class RopeEnv(gymnasium.Env[dict[str, Any], NDArray[np.float32]]):
    """A Pulling, Untangle or Threading trial with the agent as the controller (see the module's text).

    Args:
        task: ``"pulling"``, ``"untangle"`` or ``"threading"``.
        robot: a robot of :mod:`ropeplan.tasks.robots` (``"val"``, the paper's; ``"openarm"``, extra ``openarm``)
            or a ``module:name`` spec.
        scene_settings: scene setting -> value, as ``ropeplan run --scene-setting`` takes them
            (:func:`ropeplan.sim.configure_scene`).
        max_iterations: the iteration limit (None: the scene's).
        grasp_dynamics: whether fingers grasp and release after each step (see the module's text).
        fallback_patience: Threading: steps a signature of an earlier stage must last before the stage falls back
            (:class:`~ropeplan.envs.subgoal.SubgoalTracker`; the ``signature`` method's 10).
        render_mode: None or ``"rgb_array"``.
        width: picture width (px).
        height: picture height (px).
        trial_seeds: the trial seeds ``reset()`` draws from (None: the banked seeds when the task's trials need the
            acceptance test and the bank holds some, else every seed in ``[0, MAX_SEED]``). A seed outside the bank
            of such a task costs the test at its first reset (minutes).
        normalized_actions: the action space is ``Box(-1, 1)``, mapped onto the actuators' ranges (module text),
            instead of the ranges themselves (rad/s).

    Raises:
        ValueError: naming the argument, for an unknown task, robot or render mode, a bad scene setting, an empty
            or out-of-range set of trial seeds, or a non-positive limit, patience or picture size.
    """

    # Gymnasium reads the metadata from the class (gymnasium.make, check_env), as a dict
    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": round(1.0 / STEP_DURATION)}  # noqa: RUF012

    def __init__(
        self,
        task: str = "untangle",
        *,
        robot: str = DEFAULT_ROBOT,
        scene_settings: Mapping[str, Any] | None = None,
        max_iterations: int | None = None,
        grasp_dynamics: bool = True,
        fallback_patience: int = ThreadingConfig().fallback_patience,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        trial_seeds: Iterable[int] | None = None,
        normalized_actions: bool = False,
    ) -> None:
        if task not in TASKS:
            raise ValueError(f"task: expected one of {list(TASKS)}, got {task!r}")
        robot_entry(robot)  # a registered robot or a spec
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = self.metadata["render_modes"]
            raise ValueError(f"render_mode: expected None or one of {modes}, got {render_mode!r}")
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}: expected a positive number of pixels, got {value!r}")
        if max_iterations is not None and (
            isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1
        ):
            raise ValueError(f"max_iterations: expected a positive integer or None, got {max_iterations!r}")
        if scene_settings is not None and not isinstance(scene_settings, Mapping):
            raise ValueError(f"scene_settings: expected a mapping name -> value, got {scene_settings!r}")
        self.task = task
        self.robot = robot
        self.scene = task_scene(task, scene_settings)  # the protocol's trials, as ropeplan run makes them
        self.max_iterations = self.scene.max_iterations if max_iterations is None else max_iterations
        self.trial_seeds = self._pool(trial_seeds)
        self.grasp_dynamics = bool(grasp_dynamics)
        self.render_mode = render_mode
        self.width, self.height = width, height
        self._subgoals: tuple[GLSignature, ...] = ()
        self._order: tuple[str, ...] = ()  # Threading's fixtures, in order
        if isinstance(self.scene, ThreadingScene):
            self._subgoals, self._order = self.scene.subgoals(), self.scene.threading_order
        # the unthreaded signature needs the skeleton's names, which a world of the scene has
        shape_world = make_world(self.scene, robot=robot_model(robot))
        self._unthreaded = GLSignature.through(list(shape_world.skeleton), [])
        self._tracker = SubgoalTracker(self._subgoals, self._unthreaded, patience=fallback_patience)
        self.observation_space = Observer(shape_world, len(self._subgoals)).space()
        ranges = shape_world.model.actuator_ctrlrange[shape_world.actuator_ids]
        self._low, self._high = ranges[:, 0].copy(), ranges[:, 1].copy()
        self.normalized_actions = bool(normalized_actions)
        if self.normalized_actions:
            self.action_space = spaces.Box(-1.0, 1.0, shape=self._low.shape, dtype=np.float32)
        else:
            low, high = self._low.astype(np.float32), self._high.astype(np.float32)
            self.action_space = spaces.Box(low, high, dtype=np.float32)
        self._trials: OrderedDict[int, Trial] = OrderedDict()
        self._trial: Trial | None = None
        self._observer: Observer | None = None
        self._renderer: WorldRenderer | None = None
        self._iteration = 0
        self._ended: str | None = None  # why the episode cannot go on (an unstable step)

    # ---- what the agent acts on ---------------------------------------------------------------------------------
    @property
    def world(self) -> World:
        """The current trial's world (after :meth:`reset`)."""
        if self._trial is None:
            raise RuntimeError("world: call reset() first")
        return self._trial.world

    @property
    def trial(self) -> Trial | None:
        """The current trial (None before the first :meth:`reset`)."""
        return self._trial

    @property
    def stage(self) -> int:
        """Threading's stage: the fixtures threaded (0 for the other tasks)."""
        return self._tracker.stage

    @property
    def fixture(self) -> str | None:
        """Threading: the fixture to thread next (None once all are, and for the other tasks)."""
        return None if self._tracker.done else self._order[self._tracker.stage]

    def target(self) -> NDArray[np.float64]:
        """(3,) the point the cost pulls the keypoint towards now: the fixture to thread next, or the goal."""
        fixture = self.fixture
        if fixture is not None:
            return np.asarray(self.world.skeleton[fixture].mean(axis=0), dtype=np.float64)
        return np.asarray(self.world.scene.goal_point, dtype=np.float64)

    def cost(self, grasps: Mapping[str, float | None]) -> Cost:
        """The task's cost now, with ``grasps`` (gripper -> loc or None) as the grasps to hold."""
        w = self.world
        goal = GraspGoal(dict(grasps))
        fixture = self.fixture
        if fixture is not None:
            return threading_cost(
                skeleton=w.skeleton,
                fixture=fixture,
                keypoint_loc=w.scene.keypoint_loc,
                grippers=w.robot.grippers,
                grasp_goal=goal,
            )
        return point_reaching_cost(
            goal_point=w.scene.goal_point, keypoint_loc=w.scene.keypoint_loc, grippers=w.robot.grippers, grasp_goal=goal
        )

    # ---- the Gymnasium API --------------------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start a trial drawn from :attr:`trial_seeds` by the environment's generator (seeded with ``seed``), or,
        with ``options={"trial": k}``, the trial of ``ropeplan run --seed k``; ``info["trial_seed"]`` says which.

        Raises:
            ValueError: for a seed or trial outside ``[0, MAX_SEED]``, or an option other than ``"trial"``.
            ropeplan.sim.TrialGenerationError: when the chosen trial seed has no valid trial (``ropeplan run``
                exits 3), or none of :data:`TRIAL_DRAWS` drawn seeds has one.
        """
        if seed is not None:
            seed = as_seed(seed)
        chosen = self._chosen_trial(options)
        super().reset(seed=seed)
        trial = self._trial_of(chosen) if chosen is not None else self._drawn_trial()
        world = trial.world
        world.restore(trial.initial)
        if self._trial is None or world is not self._trial.world:
            self._observer = Observer(world, len(self._subgoals))
            if self._observer.space() != self.observation_space:
                raise RuntimeError(f"reset: trial {trial.seed}'s world does not fit the observation space")
            if self._renderer is not None:
                self._renderer.close()
                self._renderer = None
        self._trial = trial
        self._iteration = 0
        self._ended = None
        self._tracker.stage = 0
        signature = world.signature()
        self._tracker.update(signature)
        info = {"trial_seed": trial.seed, "attempts": trial.attempts, "signature": elements_of(signature)}
        return self._observe(signature), info

    def step(self, action: NDArray[np.float32]) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Execute one control step of ``action`` (see the module's text).

        Raises:
            ValueError: for an action of the wrong shape or with non-finite values.
            RuntimeError: before :meth:`reset`, or after a step that went unstable.
        """
        if self._trial is None:
            raise RuntimeError("step: call reset() first")
        if self._ended is not None:
            raise RuntimeError(f"step: the episode has ended ({self._ended}); call reset()")
        command = np.asarray(action, dtype=np.float64)
        if command.shape != self._low.shape or not np.all(np.isfinite(command)):
            raise ValueError(f"action: expected {self._low.shape[0]} finite joint velocities, got {action!r}")
        if self.normalized_actions:
            command = self._low + (np.clip(command, -1.0, 1.0) + 1.0) * (0.5 * (self._high - self._low))
        command = np.clip(command, self._low, self._high)
        world = self.world
        grasps = world.grasp_locs()
        cost = self.cost(grasps)
        before, start = Readout.of(world), world.snapshot()
        stable = world.control_step(command, STEP_DURATION)
        if stable:
            if self.grasp_dynamics:
                world.update_grasps()
            after = Readout.of(world)
        else:
            self._ended = f"unstable: {world.instability}"
            world.restore(start)
            after = before
        self._iteration += 1
        names = world.robot.gripper_names
        locs = np.array([np.nan if grasps[g] is None else grasps[g] for g in names], dtype=np.float64)
        result = transition_result(
            before, after, grasp_locs=locs, control=command, duration=STEP_DURATION, unstable=not stable
        )
        total, terms = cost.evaluate(result)
        signature = world.signature()
        self._tracker.update(signature)
        distance = float(np.linalg.norm(world.keypoint() - self.target()))
        success = stable and self._succeeded(distance, signature)
        truncated = not success and stable and self._iteration >= self.max_iterations
        reason = self._ended or ("reached" if success else "iteration limit" if truncated else "")
        info = {
            "trial_seed": self._trial.seed,
            "iteration": self._iteration,
            "distance": distance,
            "is_success": success,
            "reason": reason,
            "stage": self._tracker.stage,
            "grasps": dict(world.grasp_locs()),
            "signature": elements_of(signature),
            "cost_terms": {name: float(v[0]) for name, v in terms.items()},
        }
        return self._observe(signature), -float(total[0]), success or not stable, truncated, info

    def render(self) -> NDArray[np.uint8] | None:
        """The current state's picture, (height, width, 3) uint8, for ``render_mode="rgb_array"`` (else None).

        Raises:
            RuntimeError: before :meth:`reset`.
            ropeplan.sim.render.RenderingUnavailable: without an offscreen OpenGL platform.
        """
        if self.render_mode is None:
            return None
        if self._renderer is None:
            self._renderer = WorldRenderer(self.world, width=self.width, height=self.height)
        return self._renderer.render()

    def close(self) -> None:
        """Close the renderer and drop the kept trials (safe to call twice)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._trials.clear()
        self._trial = None

    # ---- internals ----------------------------------------------------------------------------------------------
    def _succeeded(self, distance: float, signature: GLSignature) -> bool:
        if distance >= self.world.scene.goal_radius:
            return False
        return not self._subgoals or (self._tracker.done and signature == self._subgoals[-1])

    def _observe(self, signature: GLSignature) -> dict[str, Any]:
        assert self._observer is not None
        return self._observer.observe(signature=signature, goal=self.target(), subgoal=self._tracker.stage)

    def _trial_of(self, seed: int) -> Trial:
        """The trial of ``seed``, generated as ``ropeplan run`` generates it, or kept from before."""
        trial = self._trials.get(seed)
        if trial is None:
            trial = make_task_trial(self.scene, seed, robot=robot_model(self.robot))
            self._trials[seed] = trial
            while len(self._trials) > TRIAL_CACHE:
                self._trials.popitem(last=False)
        self._trials.move_to_end(seed)
        return trial

    def _pool(self, trial_seeds: Iterable[int] | None) -> tuple[int, ...] | None:
        """The trial seeds ``reset()`` draws from (None: every seed)."""
        if trial_seeds is None:
            if getattr(self.scene, "acceptance", "any") == "any":
                return None
            banked = banked_seeds(self.scene, robot_model(self.robot), rule=RULE_VERSION)
            return tuple(banked) or None
        if isinstance(trial_seeds, (str, bytes, Mapping)) or not isinstance(trial_seeds, Iterable):
            raise ValueError(f"trial_seeds: expected seeds in [0, {MAX_SEED}], got {trial_seeds!r}")
        pool = tuple(dict.fromkeys(as_seed(s, "trial_seeds") for s in trial_seeds))
        if not pool:
            raise ValueError("trial_seeds: expected at least one seed, got none")
        return pool

    @staticmethod
    def _chosen_trial(options: Mapping[str, Any] | None) -> int | None:
        """The trial seed ``options`` names (None: draw one)."""
        if options is None:
            return None
        if not isinstance(options, Mapping):
            raise ValueError(f"options: expected a mapping such as {{'trial': 7}}, got {options!r}")
        unknown = sorted(str(k) for k in options if k not in RESET_OPTIONS)
        if unknown:
            raise ValueError(f"options: expected keys among {list(RESET_OPTIONS)}, got {unknown}")
        trial = options.get("trial")
        if trial is None:
            return None
        return as_seed(trial, "options['trial']")

    def _drawn_trial(self) -> Trial:
        """A trial of a seed drawn from :attr:`trial_seeds` by ``np_random``; a seed with no valid trial is skipped
        for the next draw."""
        failures = []
        for _ in range(TRIAL_DRAWS):
            if self.trial_seeds is None:
                seed = int(self.np_random.integers(0, MAX_SEED, endpoint=True))
            else:
                seed = self.trial_seeds[int(self.np_random.integers(len(self.trial_seeds)))]
            try:
                return self._trial_of(seed)
            except TrialGenerationError as exc:
                failures.append(str(exc))
        raise TrialGenerationError(f"reset: no valid trial in {TRIAL_DRAWS} drawn seeds: " + " | ".join(failures))


__all__ = ["ENV_IDS", "RESET_OPTIONS", "STEP_DURATION", "TRIAL_CACHE", "TRIAL_DRAWS", "RopeEnv"]
