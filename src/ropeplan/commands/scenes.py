"""``ropeplan show`` (a trial's start state, drawn) and ``ropeplan skeleton`` (obstacle loops computed from the
scene's geometry, checked against its own)."""

from __future__ import annotations

import argparse
import json
import sys

from ropeplan.commands.common import CommandError, check_file, trial_or_exit


def show(args: argparse.Namespace) -> int:
    from ropeplan.tasks.registry import robot_model

    try:
        robot = robot_model(args.robot)
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None
    check_file(args.out, "--out")
    trial = trial_or_exit(args.scene, args.seed, robot, args.scene_setting, args.scene_file)
    from ropeplan.sim.render import RenderingUnavailable, WorldRenderer, save_png

    world = trial.world
    print(f"{trial.scene.name} trial, seed {trial.seed} ({trial.attempts} attempt(s))")
    print(f"  signature: {trial.signature}  ({trial.signature.describe()})")
    grasps = {g: loc for g, loc in world.grasp_locs().items() if loc is not None}
    print(
        f"  grasps: {grasps or 'none'}; keypoint {world.keypoint().round(3).tolist()}, "
        f"goal {[round(float(x), 3) for x in trial.scene.goal_point]} r = {trial.scene.goal_radius} m"
    )
    try:
        with WorldRenderer(world, width=args.width, height=args.height) as renderer:
            image = renderer.render()
    except RenderingUnavailable as exc:
        raise CommandError(1, str(exc)) from exc
    save_png(image, args.out)
    print(f"  wrote {args.out}")
    return 0


def skeleton(args: argparse.Namespace) -> int:
    trial = trial_or_exit(args.scene, args.seed, None, args.scene_setting, args.scene_file)
    from ropeplan.sim.obstacle_loops import ObstacleLoopConfig, world_skeleton

    try:
        config = ObstacleLoopConfig(gap=args.gap, meshes=args.meshes, mesh_pitch=args.mesh_pitch)
    except ValueError as exc:
        raise CommandError(2, f"--{str(exc).split(':')[0].replace('_', '-')}: {exc}") from None
    try:
        computed = world_skeleton(trial.world, config)
    except ValueError as exc:  # a grid too fine for a solid mesh
        raise CommandError(2, f"--mesh-pitch: {exc}" if str(exc).startswith("pitch:") else str(exc)) from None
    check = None
    if args.check:
        from ropeplan.planning import seed_ompl
        from ropeplan.planning.skeleton_check import check_skeleton

        seed_ompl(args.seed)
        check = check_skeleton(trial.world, computed.skeleton, seed=args.seed, per_strategy=args.candidates)
    if args.json:
        out = {"scene": trial.scene.name, "seed": trial.seed, **computed.to_dict()}
        out["scene_skeleton"] = list(trial.world.skeleton)
        if check is not None:
            out["check"] = {
                "agree": check.agree,
                "states": check.states,
                "classes_scene": check.classes_scene,
                "classes_computed": check.classes_other,
                "reason": check.reason,
                "seconds": round(check.seconds, 1),
            }
        print(json.dumps(out, indent=2))
    else:
        print(
            f"{trial.scene.name} trial, seed {trial.seed}: {len(computed.loops)} obstacle loop(s) computed from "
            f"{len(computed.geoms)} obstacle geoms ({len(computed.contacts)} touching pairs); the scene's skeleton "
            f"has {len(trial.world.skeleton)}: {list(trial.world.skeleton)}"
        )
        for loop in computed.loops:
            print(f"  {loop.name}: {len(loop.points)} points, {loop.length:.3f} m, through {', '.join(loop.geoms)}")
            for point in loop.points:
                print(f"    [{point[0]:+.4f}, {point[1]:+.4f}, {point[2]:+.4f}]")
        for skipped in computed.skipped:
            print(f"  skipped {skipped}")
    if check is None:
        return 0
    verdict = "same classes" if check.agree else "different classes"
    print(
        f"check: {verdict} as the scene's skeleton: {check.reason} ({check.classes_scene} classes under the scene's, "
        f"{check.classes_other} under the computed; {check.seconds:.0f} s)",
        file=sys.stderr if args.json else sys.stdout,
    )
    return 0 if check.agree else 1


__all__ = ["show", "skeleton"]
