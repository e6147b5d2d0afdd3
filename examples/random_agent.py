"""A random agent in one of ropeplan's Gymnasium environments (``pip install ".[gym]"``).

    python examples/random_agent.py --env ropeplan/Untangle-v0 --seed 7 --steps 100 [--video random.mp4]

It resets to the trial of ``ropeplan run untangle --seed 7``, sends uniformly random joint velocities (one control
step of 0.2 s each), and prints the return, how the episode ended and the G_L-signature it ended in. With
``--video`` it records a picture per step (offscreen rendering, EGL by default).
"""

from __future__ import annotations

import argparse

import gymnasium
import numpy as np

import ropeplan.envs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="ropeplan/Untangle-v0", choices=sorted(ropeplan.envs.ENV_IDS))
    parser.add_argument("--seed", type=int, default=0, help="the trial's seed, as `ropeplan run --seed` (default 0)")
    parser.add_argument("--steps", type=int, default=100, help="at most this many steps (default 100)")
    parser.add_argument("--video", default=None, help="write an MP4 of the episode here")
    args = parser.parse_args(argv)

    env = gymnasium.make(args.env, render_mode="rgb_array" if args.video else None)
    obs, info = env.reset(options={"trial": args.seed})
    env.action_space.seed(args.seed)
    print(f"{args.env} trial {info['trial_seed']}: start signature {info['signature']}, goal {obs['goal'].round(3)}")
    video = None
    if args.video:
        from ropeplan.sim.render import VideoRecorder

        video = VideoRecorder(args.video, fps=env.metadata["render_fps"])
        video.add(env.render())
    total, steps, info = 0.0, 0, {}
    try:
        for _ in range(args.steps):
            steps += 1
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            total += float(reward)
            if video is not None:
                video.add(env.render())
            if terminated or truncated:
                break
    finally:
        if video is not None:
            video.close()
        env.close()
    ended = info.get("reason") or "not ended"
    loops = obs["signature"][: obs["signature_loops"]]
    print(f"{steps} steps, return {total:.2f}, {ended}; keypoint {info.get('distance', np.nan):.3f} m from its target")
    print(f"grasps {info.get('grasps')}, signature {loops.tolist()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
