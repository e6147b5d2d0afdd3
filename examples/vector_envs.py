"""Step several environments at once with Gymnasium's vector environments and report steps per second.

    python examples/vector_envs.py --env ropeplan/Pulling-v0 --num-envs 8 --steps 100 --mode both

``--mode sync`` steps them one after another in this process (``gymnasium.vector.SyncVectorEnv``); ``async`` runs
each in a worker process with its own MuJoCo world (``AsyncVectorEnv``, started with ``--context``, default
``spawn``: a worker imports ropeplan afresh and builds its own world, nothing of the parent's is copied). The
actions are random in ``[-1, 1]`` (``normalized_actions=True``). A finished episode starts the next trial at the
following step (Gymnasium's autoreset). Steps per second count environment steps: ``num_envs`` per vector step.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import gymnasium
import numpy as np

import ropeplan.envs  # noqa: F401  (registers the environments)


def make_vector(env_id: str, num_envs: int, mode: str, context: str, max_iterations: int | None) -> Any:
    """``num_envs`` environments of ``env_id`` in a Sync or Async vector environment (``mode``)."""
    kwargs: dict[str, Any] = {"normalized_actions": True}
    if max_iterations is not None:
        kwargs["max_iterations"] = max_iterations
    vector_kwargs = {"context": context} if mode == "async" else {}
    return gymnasium.make_vec(env_id, num_envs=num_envs, vectorization_mode=mode, vector_kwargs=vector_kwargs, **kwargs)


def measure(env_id: str, *, num_envs: int, steps: int, mode: str, seed: int, context: str = "spawn") -> dict[str, Any]:
    """Build, reset and step the vector environment; the seconds of each and the steps per second of stepping."""
    t0 = time.perf_counter()
    envs = make_vector(env_id, num_envs, mode, context, None)
    t1 = time.perf_counter()
    try:
        envs.action_space.seed(seed)
        obs, _ = envs.reset(seed=seed)
        t2 = time.perf_counter()
        episodes = 0
        rewards = np.zeros(num_envs)
        for _ in range(steps):
            obs, reward, terminated, truncated, _ = envs.step(envs.action_space.sample())
            rewards += reward
            episodes += int(np.sum(terminated | truncated))
        t3 = time.perf_counter()
    finally:
        envs.close()
    return {
        "env": env_id,
        "mode": mode,
        "num_envs": num_envs,
        "steps": steps,
        "make_s": round(t1 - t0, 2),
        "reset_s": round(t2 - t1, 2),
        "step_s": round(t3 - t2, 2),
        "env_steps_per_s": round(num_envs * steps / (t3 - t2), 1),
        "episodes_ended": episodes,
        "mean_return": round(float(rewards.mean()), 2),
        "obs_rope_shape": list(obs["rope"].shape),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="ropeplan/Pulling-v0")
    parser.add_argument("--num-envs", type=int, default=8)
    parser.add_argument("--steps", type=int, default=100, help="vector steps (each steps every environment once)")
    parser.add_argument("--mode", choices=("sync", "async", "both"), default="both")
    parser.add_argument("--context", default="spawn", help="multiprocessing start method of async (default spawn)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for mode in ("sync", "async") if args.mode == "both" else (args.mode,):
        result = measure(
            args.env, num_envs=args.num_envs, steps=args.steps, mode=mode, seed=args.seed, context=args.context
        )
        print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
