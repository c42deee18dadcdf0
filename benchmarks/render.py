"""Benchmark: rendering both 128 x 128 eyes, flynn's renderer vs a plain mujoco.Renderer loop.

Both replay the same robot states (an expert episode) in the same process:

* baseline: the arena at MuJoCo's default visual quality, one ``mujoco.Renderer`` per eye
  size, ``update_scene`` + ``render`` per camera (the usual loop);
* flynn: ``MultiCameraRenderer`` on the arena with trimmed tessellation and no MSAA, one scene
  update per step, both eyes in one framebuffer read.

Both include the grayscale conversion. Targets: >= 150 camera pairs/s and >= 1.5x baseline.

    python benchmarks/render.py [--steps 400] [--texture checker] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from flynn.env import arena, sensors
from flynn.env.render import MultiCameraRenderer
from flynn.env.robot_env import NavigationEnv
from flynn.expert.policy import ExpertPolicy

TARGET_PAIRS_PER_SECOND = 150.0
TARGET_SPEEDUP = 1.5


def expert_states(steps: int, seed: int) -> list[np.ndarray]:
    """qpos of the robot along expert episodes (new episode when one ends)."""
    env = NavigationEnv(render_eyes=False)
    expert = ExpertPolicy()
    states = []
    obs, info = env.reset(seed=seed)
    while len(states) < steps:
        obs, _, done, cut, info = env.step(expert.act(info, obs["collision"]))
        states.append(env.data.qpos.copy())
        if done or cut:
            seed += 1
            obs, info = env.reset(seed=seed)
            expert.reset()
    return states


def replay(texture: str, fast: bool, states: list[np.ndarray], seed: int) -> float:
    """Camera pairs per second rendering ``states``."""
    import mujoco  # after flynn.env, which chooses the headless GL backend

    env = NavigationEnv(texture, render_eyes=False, fast_render=fast)
    env.reset(seed=seed)
    model, data = env.model, env.data
    eyes = [
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, n) for n in ("eye_left", "eye_right")
    ]
    if fast:
        renderer = MultiCameraRenderer(model, arena.IMAGE_SIZE)

        def render_pair() -> None:
            sensors.to_gray(np.stack(renderer.render(data, eyes)))
    else:
        renderer = mujoco.Renderer(model, arena.IMAGE_SIZE, arena.IMAGE_SIZE)

        def render_pair() -> None:
            for camera in eyes:
                renderer.update_scene(data, camera=camera)
                sensors.to_gray(renderer.render())

    for qpos in states[:10]:  # warm-up: shader compilation, texture upload
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        render_pair()
    started = time.perf_counter()
    for qpos in states:
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        render_pair()
    seconds = time.perf_counter() - started
    renderer.close()
    return len(states) / seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--texture", action="append", choices=["checker", "realistic"])
    parser.add_argument("--json", type=argparse.FileType("w"))
    args = parser.parse_args()
    states = expert_states(args.steps, args.seed)
    results = {}
    for texture in args.texture or ["checker", "realistic"]:
        baseline = replay(texture, False, states, args.seed)
        ours = replay(texture, True, states, args.seed)
        results[texture] = {
            "baseline_pairs_per_s": baseline,
            "flynn_pairs_per_s": ours,
            "speedup": ours / baseline,
            "meets_targets": ours >= TARGET_PAIRS_PER_SECOND and ours / baseline >= TARGET_SPEEDUP,
        }
        print(
            f"{texture:>10}: baseline {baseline:7.1f} pairs/s, flynn {ours:7.1f} pairs/s, "
            f"{ours / baseline:.2f}x ({'met' if results[texture]['meets_targets'] else 'NOT met'}; "
            f"targets >= {TARGET_PAIRS_PER_SECOND:.0f} pairs/s, >= {TARGET_SPEEDUP}x)"
        )
    if args.json:
        json.dump({"steps": args.steps, "results": results}, args.json, indent=2)


if __name__ == "__main__":
    main()
