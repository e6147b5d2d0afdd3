"""Threading's stage, read from the live G_L-signature.

Threading's subgoal j (0-based) is done when the state's signature is the goal signature of j: through fixture 1;
1 and 2; 1, 2 and 3 (:meth:`~ropeplan.sim.scenes.ThreadingScene.subgoals`). The stage is the number of subgoals
done. It follows the rules of the ``signature`` method's bookkeeping (``Episode.sync`` in
:mod:`ropeplan.tasks.threading`), without its planner's parts:

- a live signature equal to a later subgoal's completes it (and every one before it) at once;
- a live signature equal to an earlier subgoal's (or to the unthreaded one, stage 0) sends the stage back only after
  it has stayed there ``patience`` consecutive steps: the grasp loop runs along the arm, so an arm that reaches past
  a fixture changes the signature for a moment;
- any other signature (e.g. a fixture threaded backwards, or no grasp at all) leaves the stage as it is.
"""

from __future__ import annotations

from collections.abc import Sequence

from ropeplan.topology import GLSignature


class SubgoalTracker:
    """The stage of a Threading trial. Call :meth:`update` with the live signature after every step.

    Args:
        subgoals: the goal signatures, in order.
        unthreaded: the signature of a cable through no fixture (stage 0).
        patience: steps a fall-back must last before the stage follows it (at least 1).
    """

    def __init__(self, subgoals: Sequence[GLSignature], unthreaded: GLSignature, *, patience: int) -> None:
        if isinstance(patience, bool) or not isinstance(patience, int) or patience < 1:
            raise ValueError(f"patience: expected a positive integer, got {patience!r}")
        self.subgoals = tuple(subgoals)
        self.unthreaded = unthreaded
        self.patience = patience
        self.stage = 0
        self._fallen_for = 0

    @property
    def done(self) -> bool:
        """Every subgoal is done."""
        return self.stage == len(self.subgoals)

    def update(self, live: GLSignature) -> int:
        """Follow the live signature (see the module's rules); returns the stage."""
        implied = next((j + 1 for j, goal in enumerate(self.subgoals) if live == goal), None)
        if implied is None and live == self.unthreaded:
            implied = 0
        if implied is None or implied == self.stage:
            self._fallen_for = 0
        elif implied > self.stage:
            self._fallen_for = 0
            self.stage = implied
        else:
            self._fallen_for += 1
            if self._fallen_for >= self.patience:
                self._fallen_for = 0
                self.stage = implied
        return self.stage


__all__ = ["SubgoalTracker"]
