"""``ropeplan signature``: the G_L-signature of example states or of a state given as JSON."""

from __future__ import annotations

import argparse
import json
import time

from ropeplan.commands.common import CommandError

MAX_STATE_BYTES = 64 << 20
"""The largest state file ``--input`` reads."""


def signature(args: argparse.Namespace) -> int:
    from ropeplan.topology import grasp_loop_signature
    from ropeplan.topology.examples import example_states
    from ropeplan.topology.linking import current_kernel

    if args.input is not None:
        from ropeplan.files import FileTooLarge, read_bounded
        from ropeplan.topology.state import state_from_json

        try:
            text = read_bounded(args.input, limit=MAX_STATE_BYTES, what="--input").decode("utf-8")
        except FileTooLarge as exc:
            raise CommandError(2, str(exc)) from None
        except (OSError, UnicodeDecodeError) as exc:
            raise CommandError(2, f"cannot read {args.input}: {exc}") from None
        try:
            given = state_from_json(text)
        except ValueError as exc:
            raise CommandError(2, f"{args.input}: {exc}") from None
        try:
            sig = grasp_loop_signature(**given)
        except ValueError as exc:
            raise CommandError(2, f"{args.input}: {exc}") from None
        print(sig.to_json() if args.json else f"{sig}\n  {sig.describe()}")
        return 0

    states = example_states()
    if args.json:
        print(json.dumps({name: s.signature().to_dict() for name, s in states.items()}, indent=2))
        return 0
    print("Untangle scene (8 obstacle loops: the rack's faces), signatures of four example states:")
    for name, state in states.items():
        t0 = time.perf_counter()
        sig = state.signature()
        ms = (time.perf_counter() - t0) * 1e3
        print(f"\n{name}: {state.description}")
        print(f"  G_L = {sig}")
        print(f"  {sig.describe()}")
        print(f"  {len(sig)} grasp loop(s), {sum(len(loop) for loop in sig.loops)} loop points, {ms:.2f} ms")
    print(f"\nlinking kernel: {current_kernel()} (first call includes any compilation)")
    return 0


__all__ = ["signature"]
