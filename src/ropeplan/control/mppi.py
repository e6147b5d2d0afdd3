r"""Model predictive path integral control (MPPI) over MuJoCo rollouts, as the paper uses it (facts 6.1).

The controller keeps a mean sequence :math:`\mu \in \mathbb{R}^{H \times n_u}` of joint-velocity commands (all
arms, torso and grippers), a per-actuator variance :math:`\sigma^2`, and a mean control-step duration
:math:`\tau`. Each :meth:`MPPI.command` solves, approximately,

.. math:: \min_{U, \tau}\; \mathbb{E}\left[ C(\text{rollout}(s, U, \tau)) \right]

by sampling :math:`U_k \sim \mathcal{N}(\mu, \operatorname{diag}(\sigma^2))` (clipped to the actuators' ranges) and
:math:`\tau_k \sim \mathcal{N}(\tau, 0.03^2)` (clipped to [0.1, 0.3] s), simulating all samples, and weighting them
with :math:`w_k \propto \exp(-(C_k - \min C) / \lambda)`:

.. math:: \sigma^2 \leftarrow \textstyle\sum_k w_k \operatorname{mean}_t (U_{k,t} - \mu_t)^2, \quad
          \mu \leftarrow \mu + \sum_k w_k (U_k - \mu), \quad \tau \leftarrow \tau + \sum_k w_k (\tau_k - \tau).

It returns :math:`\mu_0` and :math:`\tau`; :meth:`MPPI.roll` shifts :math:`\mu` one step after execution and
:meth:`MPPI.reset` starts over (after a regrasp). Every random draw comes from the controller's seeded generator.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.control.costs import Cost
from ropeplan.control.rollout import RolloutBackend, RolloutResult
from ropeplan.sim.world import World
from ropeplan.timing import phase
from ropeplan.validation import as_seed, check_fields


@dataclass(frozen=True)
class MPPIConfig:
    """MPPI's parameters, with the paper's defaults except the sample count (docs/performance.md, "MPPI", says why
    32) and the duration spread.

    Attributes:
        horizon: H, control steps per sample (the paper's 15).
        samples: K, samples per command (the paper's 50).
        temperature: lambda of the softmax weights (0.15).
        noise_variance: initial per-actuator variance of the commands, (rad/s)^2; the paper's deg2rad(2) for
            Untangle and Pulling, deg2rad(1) for Threading (used as a variance, so a std of 0.19 or 0.13 rad/s).
        min_variance: floor of the adapted variance (the paper has none; without one the sampling can collapse).
        duration: initial mean control-step duration, s.
        duration_std: spread of the sampled durations, s. The paper samples N(mean, 0.03^2); here the default is 0
            (every sample at the mean): at dt = 0.02 s the spread splits the samples into ~6 groups of different
            step counts, which cost 35-50 % more wall time on 2 cores (samples cannot share one rollout call).
            Set 0.03 to reproduce the paper.
        duration_range: (min, max) duration, s.
        seed: seeds the controller's generator.
        rollout_timestep: the physics step of the samples' rollouts, s (None, the default: the world's). The world
            steps at its own (0.02 s); 0.2 / 7 s (seven steps a control step) predicts at 70 % of the cost
            (docs/performance.md: what whole trials keep). A control step is simulated as
            round(duration / rollout_timestep) steps.
        rollout_fine_steps: with a ``rollout_timestep``, the first this many control steps of every sample are
            simulated at the world's own step and only the rest at ``rollout_timestep`` (0, the default: all of
            them coarse). The command executed next is then predicted as the world will execute it, and the far
            part of the horizon costs less.
        replan_every: how many control steps each update of the plan serves (1, the default: the paper's, an
            update before every step). With n > 1 the samples are drawn and simulated before every n-th step only;
            the steps between execute the plan's next commands as it stands (rolled one step each), so MPPI costs
            1/n of the wall time per simulated second. The samples are simulated on the world's own model, so the
            plan's commands do in the world what they did in its rollouts; what is lost is the feedback of the
            updates skipped. After :meth:`reset` the next step updates; a cost changed in between is seen at the
            next update.
    """

    horizon: int = 15
    samples: int = 32
    temperature: float = 0.15
    noise_variance: float = float(np.deg2rad(2.0))
    min_variance: float = 1e-4
    duration: float = 0.2
    duration_std: float = 0.0
    duration_range: tuple[float, float] = (0.1, 0.3)
    seed: int = 0
    rollout_timestep: float | None = None
    rollout_fine_steps: int = 0
    replan_every: int = 1

    def __post_init__(self) -> None:
        if self.horizon < 1 or self.samples < 1:
            raise ValueError(f"horizon and samples must be positive, got {self.horizon} and {self.samples}")
        if isinstance(self.rollout_fine_steps, bool) or not isinstance(self.rollout_fine_steps, (int, np.integer)):
            raise ValueError(f"rollout_fine_steps: expected a whole number, got {self.rollout_fine_steps!r}")
        if not 0 <= self.rollout_fine_steps <= self.horizon:
            raise ValueError(
                f"rollout_fine_steps: expected 0 to the horizon ({self.horizon}), got {self.rollout_fine_steps}"
            )
        if isinstance(self.replan_every, bool) or not isinstance(self.replan_every, (int, np.integer)):
            raise ValueError(f"replan_every: expected a whole number of control steps, got {self.replan_every!r}")
        if not 1 <= self.replan_every <= self.horizon:
            raise ValueError(f"replan_every: expected 1 to the horizon ({self.horizon}), got {self.replan_every}")
        if not self.temperature > 0:
            raise ValueError(f"temperature: expected a positive number, got {self.temperature}")
        check_fields(self, positive=("temperature", "noise_variance", "min_variance"), non_negative=("duration_std",))
        as_seed(self.seed, "MPPIConfig.seed")
        if self.rollout_timestep is not None and not (
            isinstance(self.rollout_timestep, (int, float))
            and np.isfinite(self.rollout_timestep)
            and self.rollout_timestep > 0
        ):
            raise ValueError(
                f"rollout_timestep: expected a positive number of seconds or None, got {self.rollout_timestep!r}"
            )
        lo, hi = self.duration_range
        if not 0 < lo <= self.duration <= hi:
            raise ValueError(f"duration: {self.duration} must lie in duration_range {self.duration_range}")


@dataclass(frozen=True)
class MPPICommand:
    """One command: the velocity to execute, for how long, and what the samples cost.

    Attributes:
        ctrl: (nu,) the first mean command.
        duration: s.
        cost: the weighted mean sample cost.
        best_cost: the lowest sample cost.
        terms: each cost term's weighted mean over samples (which term drives the behaviour).
        unstable: how many samples went unstable.
        result: the rollouts (for drawing and diagnostics).
    """

    ctrl: NDArray[np.float64]
    duration: float
    cost: float
    best_cost: float
    terms: dict[str, float]
    unstable: int
    result: RolloutResult = field(repr=False)


class MPPI:
    """The sampling controller. ``ctrl_range`` is (nu, 2): the actuators' velocity limits."""

    def __init__(self, ctrl_range: ArrayLike, config: MPPIConfig | None = None) -> None:
        self.config = config or MPPIConfig()
        rng_ = np.asarray(ctrl_range, dtype=np.float64)
        if rng_.ndim != 2 or rng_.shape[1] != 2 or np.any(rng_[:, 0] > rng_[:, 1]):
            raise ValueError(f"ctrl_range: expected (nu, 2) with low <= high, got shape {rng_.shape}")
        self.low, self.high = rng_[:, 0], rng_[:, 1]
        self.nu = len(self.low)
        self.rng = np.random.default_rng(self.config.seed)
        self.reset()

    @classmethod
    def for_world(cls, world: World, config: MPPIConfig | None = None) -> MPPI:
        return cls(world.model.actuator_ctrlrange[world.actuator_ids], config)

    def reset(self) -> None:
        """Forget the plan: zero mean, initial variance and duration."""
        c = self.config
        self.mean = np.zeros((c.horizon, self.nu))
        self.variance = np.full(self.nu, c.noise_variance)
        self.duration = c.duration
        self._last: MPPICommand | None = None  # the last update's command, while the plan serves more steps
        self._served = 0  # control steps the last update has served

    def roll(self) -> None:
        """Shift the plan one step after the first command was executed; the last step becomes zero."""
        self.mean = np.roll(self.mean, -1, axis=0)
        self.mean[-1] = 0.0

    def sample(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(K, H, nu) commands and (K,) durations around the current plan."""
        c = self.config
        noise = self.rng.standard_normal((c.samples, c.horizon, self.nu)) * np.sqrt(self.variance)
        controls = np.clip(self.mean + noise, self.low, self.high)
        durations = np.clip(self.duration + c.duration_std * self.rng.standard_normal(c.samples), *c.duration_range)
        return controls, durations

    def update(
        self, controls: NDArray[np.float64], durations: NDArray[np.float64], costs: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Move the plan towards the low-cost samples; returns the sample weights."""
        c = self.config
        w = np.exp(-(costs - costs.min()) / c.temperature)
        w /= w.sum()
        diff = controls - self.mean
        self.variance = np.maximum(np.einsum("k,ktu->u", w, diff**2) / c.horizon, c.min_variance)
        self.mean = self.mean + np.einsum("k,ktu->tu", w, diff)
        self.duration = float(np.clip(self.duration + w @ (durations - self.duration), *c.duration_range))
        return w

    @phase("mppi")
    def command(self, world: World, cost: Cost, backend: RolloutBackend) -> MPPICommand:
        """Sample, simulate from the world's current state (which is not changed), score, update; return the
        command to execute now. Between updates (``config.replan_every`` > 1) the plan's next command, with the
        last update's costs and rollouts."""
        last = self._last
        if last is not None and self._served < self.config.replan_every:
            self._served += 1
            return replace(last, ctrl=self.mean[0].copy(), duration=self.duration)
        controls, durations = self.sample()
        c = self.config
        if c.rollout_fine_steps and c.rollout_timestep is not None:
            result = backend.rollout(world, controls, durations, c.rollout_timestep, fine_steps=c.rollout_fine_steps)
        else:
            result = backend.rollout(world, controls, durations, c.rollout_timestep)
        total, per_term = cost.evaluate(result)
        w = self.update(controls, result.durations, total)
        command = MPPICommand(
            ctrl=self.mean[0].copy(),
            duration=self.duration,
            cost=float(w @ total),
            best_cost=float(total.min()),
            terms={name: float(w @ v) for name, v in per_term.items()},
            unstable=int(result.unstable.sum()),
            result=result,
        )
        if self.config.replan_every > 1:
            self._last, self._served = command, 1
        return command
