"""Benchmark: what the obstacles' friction and the wheels' actuation change in the arena's physics.

Variants, each measured the same way in one run:

* ``friction 1, velocity``: MuJoCo's default obstacle friction, velocity-servo wheels (before);
* ``friction 8, velocity``: the authors' obstacle friction (arena.OBSTACLE_FRICTION);
* ``friction 8, torque``: the same with the authors' torque motors (arena.WHEEL_ACTUATION).

Per variant: the free run (speed after 1 s at command 1.0 and 0.5, steps to 90 % of it, yaw
rate of a (-0.5, 0.5) turn, the largest tilt), a head-on drive into an obstacle (how deep the
disc sinks, speed at the end), glancing drives (the obstacle's centre 0.2 to 0.55 m off the
robot's line: contact steps, whether it slides past, the largest tilt) and the expert's
collision recovery after a head-on contact (distance backed, yaw turned, steps in contact).
With ``--expert-seeds N``: the expert's episodes on N layouts under friction 1 and 8 (velocity
wheels), how many are the same step for step and how many touched an obstacle.

    python benchmarks/arena_physics.py [--expert-seeds 10] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from flynn.env import arena
from flynn.env.robot_env import NavigationEnv
from flynn.expert.policy import ExpertPolicy
from flynn.expert.recovery import CollisionRecovery

OUT_OF_THE_WAY = 50.0 + 2.0 * np.arange(40, dtype=float).reshape(20, 2)
VARIANTS = {
    "friction 1, velocity": (1.0, "velocity"),
    "friction 8, velocity": (arena.OBSTACLE_FRICTION, "velocity"),
    "friction 8, torque": (arena.OBSTACLE_FRICTION, "torque"),
}


def make_env(friction: float, actuation: str) -> NavigationEnv:
    env = NavigationEnv(render_eyes=False, max_steps=10**6, wheel_actuation=actuation)
    env.model.geom_friction[env._obstacle_geoms, 0] = friction
    env.reset(seed=1)
    return env


def tilt_degrees(env: NavigationEnv) -> float:
    _, x, y, _ = env.data.xquat[env._robot_body]
    return math.degrees(math.acos(min(1.0, 1.0 - 2.0 * (x * x + y * y))))


def speed(env: NavigationEnv) -> float:
    return float(np.hypot(*env.data.qvel[:2]))


def free_run(env: NavigationEnv) -> dict:
    out = {}
    for command in (1.0, 0.5):
        env.place_obstacles(OUT_OF_THE_WAY)
        env.place_robot(np.array([-5.0, 0.0, 0.0]))
        speeds, tilt = [], 0.0
        for _ in range(50):
            env.step(np.array([command, command]))
            speeds.append(speed(env))
            tilt = max(tilt, tilt_degrees(env))
        final = speeds[-1]
        out[f"speed_at_{command}"] = round(final, 3)
        out[f"steps_to_90pc_at_{command}"] = int(np.argmax(np.array(speeds) >= 0.9 * final)) + 1
        out[f"max_tilt_deg_at_{command}"] = round(tilt, 2)
    env.place_robot(np.array([0.0, 0.0, 0.0]))
    for _ in range(50):
        env.step(np.array([-0.5, 0.5]))
    out["yaw_rate_turn_0.5"] = round(float(env.data.qvel[5]), 3)
    return out


def head_on(env: NavigationEnv) -> dict:
    env.place_obstacles(np.vstack([[0.0, 0.0], OUT_OF_THE_WAY[1:]]))
    env.place_robot(np.array([-1.0, 0.0, 0.0]))
    tilt = 0.0
    for _ in range(60):
        env.step(np.array([1.0, 1.0]))
        tilt = max(tilt, tilt_degrees(env))
    return {
        "head_on_min_clearance_mm": round(1e3 * min(env.trajectory.clearances), 2),
        "head_on_final_speed": round(speed(env), 4),
        "head_on_max_tilt_deg": round(tilt, 2),
    }


def glancing(env: NavigationEnv, offset: float) -> dict:
    env.place_obstacles(np.vstack([[0.0, offset], OUT_OF_THE_WAY[1:]]))
    env.place_robot(np.array([-1.0, 0.0, 0.0]))
    start = len(env.trajectory.collisions)
    tilt = 0.0
    for _ in range(120):
        env.step(np.array([1.0, 1.0]))
        tilt = max(tilt, tilt_degrees(env))
    touched = np.asarray(env.trajectory.collisions[start:]).any(axis=1)
    x, _, yaw = env.pose()
    return {
        f"glance_{offset}_contact_steps": int(touched.sum()),
        f"glance_{offset}_passed": bool(x > 0.6),
        f"glance_{offset}_final_x": round(float(x), 3),
        f"glance_{offset}_yaw_deg": round(math.degrees(yaw), 1),
        f"glance_{offset}_max_tilt_deg": round(tilt, 2),
    }


def recovery(env: NavigationEnv) -> dict:
    """Head-on contact (slightly to the left of the nose), then the expert's recovery."""
    env.place_obstacles(np.vstack([[0.0, 0.1], OUT_OF_THE_WAY[1:]]))
    env.place_robot(np.array([-1.0, 0.0, 0.0]))
    obs = None
    for _ in range(60):
        obs, *_ = env.step(np.array([1.0, 1.0]))
        if obs["collision"].any():
            break
    before = env.pose()
    rec = CollisionRecovery()
    command = rec.update(obs["collision"], 0.0)
    contact_steps, yaws = 0, [before[2]]
    while command is not None:
        obs, *_ = env.step(command)
        contact_steps += int(obs["collision"].any())
        yaws.append(env.pose()[2])
        command = rec.update(obs["collision"], 0.0)
    after = env.pose()
    return {
        "recovery_backed_m": round(float(np.hypot(*(after[:2] - before[:2]))), 3),
        "recovery_yaw_deg": round(math.degrees(np.unwrap(yaws)[-1] - yaws[0]), 1),
        "recovery_contact_steps": contact_steps,
        "recovery_final_clearance_m": round(env.clearance()[0], 3),
    }


def measure(friction: float, actuation: str) -> dict:
    env = make_env(friction, actuation)
    out = {**free_run(env), **head_on(env)}
    for offset in (0.2, 0.4, 0.5, 0.55):
        out.update(glancing(env, offset))
    out.update(recovery(env))
    env.close()
    return out


def expert_episode(seed: int, friction: float) -> tuple[np.ndarray, int]:
    """(poses of the expert's episode, steps in contact) with the obstacles' friction set."""
    env = make_env(friction, "velocity")
    expert = ExpertPolicy()
    obs, info = env.reset(seed=seed)
    done = cut = False
    while not (done or cut):
        obs, _, done, cut, info = env.step(expert.act(info, obs["collision"]))
    poses = np.asarray(env.trajectory.poses)
    touched = int(np.asarray(env.trajectory.collisions).any(axis=1).sum())
    env.close()
    return poses, touched


def expert_friction_check(seeds: list[int]) -> dict:
    same = touched = 0
    for seed in seeds:
        low, low_touch = expert_episode(seed, 1.0)
        high, high_touch = expert_episode(seed, arena.OBSTACLE_FRICTION)
        same += int(low.shape == high.shape and np.array_equal(low, high))
        touched += int(low_touch > 0 or high_touch > 0)
    return {"expert_episodes": len(seeds), "identical": same, "with_contact": touched}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--expert-seeds", type=int, default=0)
    parser.add_argument("--first-seed", type=int, default=10_000_000)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    results = {name: measure(*variant) for name, variant in VARIANTS.items()}
    keys = list(next(iter(results.values())))
    print(f"{'measure':34s}" + "".join(f"{name:>24s}" for name in results))
    for key in keys:
        print(f"{key:34s}" + "".join(f"{r[key]!s:>24s}" for r in results.values()))
    if args.expert_seeds:
        seeds = list(range(args.first_seed, args.first_seed + args.expert_seeds))
        check = expert_friction_check(seeds)
        print(
            f"expert, friction 1 vs {arena.OBSTACLE_FRICTION}: {check['identical']} of "
            f"{check['expert_episodes']} episodes identical step for step, "
            f"{check['with_contact']} touched an obstacle or wall"
        )
        results["expert_friction_check"] = check
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(results, handle, indent=2)
    return results


if __name__ == "__main__":
    main()
