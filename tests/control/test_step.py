"""One MPC step: command, control step, then grasp update and roll, but nothing after an unstable step."""

from __future__ import annotations

from types import SimpleNamespace

from ropeplan.control.step import mpc_step


class _World:
    def __init__(self, stable: bool) -> None:
        self.stable, self.calls = stable, []

    def control_step(self, ctrl, duration):
        self.calls.append(("control_step", ctrl, duration))
        return self.stable

    def update_grasps(self):
        self.calls.append(("update_grasps",))


class _MPPI:
    def __init__(self, world: _World) -> None:
        self.world = world

    def command(self, world, cost, backend):
        self.world.calls.append(("command", cost, backend))
        return SimpleNamespace(ctrl="u", duration=0.2)

    def roll(self):
        self.world.calls.append(("roll",))


def test_a_step_commands_steps_updates_the_grasps_and_rolls_in_that_order():
    world = _World(stable=True)
    step = mpc_step(world, _MPPI(world), "cost", "backend")
    assert step.stepped and step.command.ctrl == "u" and step.mpc_time >= 0
    names = [c[0] for c in world.calls]
    assert names == ["command", "control_step", "update_grasps", "roll"]
    assert world.calls[1] == ("control_step", "u", 0.2)


def test_without_grasp_dynamics_no_grasp_update_and_after_instability_nothing():
    world = _World(stable=True)
    mpc_step(world, _MPPI(world), "cost", "backend", grasp_dynamics=False)
    assert [c[0] for c in world.calls] == ["command", "control_step", "roll"]
    unstable = _World(stable=False)
    assert not mpc_step(unstable, _MPPI(unstable), "cost", "backend").stepped
    assert [c[0] for c in unstable.calls] == ["command", "control_step"]
