"""Benchmark: the per-episode layout change, mocap bodies (flynn) vs rebuilding the model.

The obstacles must be solid wherever a layout puts them. Two ways, measured in the same run:

* mocap (flynn): obstacles and goal marker are mocap bodies compiled once; a reset writes
  ``data.mocap_pos`` and the obstacle colours;
* rebuild: the MJCF is compiled per episode with the obstacles in place (static bodies), with
  a new ``MjData`` and a new renderer (GL context and texture upload) for the new model.

Reported per strategy: the layout change (reset, plus the first pair of eye images), and the
control-step rate (10 physics steps and both eyes, the same loop) that follows.

    python benchmarks/layout_change.py [--episodes 20] [--steps 200] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from flynn.env import arena, sensors
from flynn.env.render import MultiCameraRenderer
from flynn.env.robot_env import NavigationEnv


def mocap_strategy(seeds: list[int], steps: int) -> tuple[float, float]:
    """(ms per layout change incl. the first eye pair, control steps/s with both eyes)."""
    env = NavigationEnv(max_steps=10**6)
    env.reset(seed=seeds[0])
    started = time.perf_counter()
    for seed in seeds:
        env.reset(seed=seed)  # renders the first observation
    change_ms = (time.perf_counter() - started) / len(seeds) * 1e3
    rate = steps_per_second(env.model, env.data, env._renderer, env._eyes, steps)
    env.close()
    return change_ms, rate


def steps_per_second(
    model, data, renderer: MultiCameraRenderer, eyes: list[int], steps: int
) -> float:
    """Control steps (10 physics steps and both eyes) per second, the same loop for both."""
    import mujoco

    data.ctrl[:] = arena.command_to_ctrl(np.array([0.3, 0.35]))
    started = time.perf_counter()
    for _ in range(steps):
        for _ in range(arena.FRAME_SKIP):
            mujoco.mj_step(model, data)
        sensors.to_gray(np.stack(renderer.render(data, eyes)))
    return steps / (time.perf_counter() - started)


def baked_mjcf(layout: arena.Layout) -> str:
    """The arena's MJCF with this layout's obstacles and goal compiled in place."""
    xml = arena.build_mjcf("checker")
    for i, (x, y) in enumerate(layout.obstacles):
        xml = xml.replace(
            f'<body name="obstacle{i}" mocap="true" pos="0 0 {arena.OBSTACLE_HALF_HEIGHT}">',
            f'<body name="obstacle{i}" pos="{x} {y} {arena.OBSTACLE_HALF_HEIGHT}">',
        )
    gx, gy = layout.goal
    return xml.replace(
        f'<body name="goal" mocap="true" pos="0 0 {arena.GOAL_SPHERE_RADIUS}">',
        f'<body name="goal" pos="{gx} {gy} {arena.GOAL_SPHERE_RADIUS}">',
    )


def rebuild_strategy(seeds: list[int], steps: int) -> tuple[float, float]:
    """The same two numbers for a model compiled per episode."""
    import mujoco  # after flynn.env, which chooses the headless GL backend

    def build(seed: int):
        layout = arena.sample_layout(seed)
        model = mujoco.MjModel.from_xml_string(baked_mjcf(layout))
        model.geom_rgba[
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"obstacle{i}") for i in range(20)],
            :3,
        ] = layout.colours
        data = mujoco.MjData(model)
        x, y, yaw = layout.start
        data.qpos[:7] = [x, y, arena.BASE_HEIGHT + 0.002, np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
        mujoco.mj_forward(model, data)
        renderer = MultiCameraRenderer(model, arena.IMAGE_SIZE)
        eyes = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, n)
            for n in ("eye_left", "eye_right")
        ]
        sensors.to_gray(np.stack(renderer.render(data, eyes)))
        return model, data, renderer, eyes

    build(seeds[0])[2].close()
    started = time.perf_counter()
    for seed in seeds:
        model, data, renderer, eyes = build(seed)
        renderer.close()
    change_ms = (time.perf_counter() - started) / len(seeds) * 1e3
    model, data, renderer, eyes = build(seeds[0])
    rate = steps_per_second(model, data, renderer, eyes, steps)
    renderer.close()
    return change_ms, rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--json", type=argparse.FileType("w"))
    args = parser.parse_args()
    seeds = list(range(1, args.episodes + 1))
    mocap_ms, mocap_rate = mocap_strategy(seeds, args.steps)
    rebuild_ms, rebuild_rate = rebuild_strategy(seeds, args.steps)
    print(
        f"layout change (reset + first eye pair): mocap {mocap_ms:.2f} ms, rebuild "
        f"{rebuild_ms:.1f} ms: mocap {rebuild_ms / mocap_ms:.0f}x cheaper"
    )
    print(
        f"control steps/s (physics + both eyes): mocap {mocap_rate:.0f}, rebuild (static "
        f"obstacles) {rebuild_rate:.0f}: ratio {mocap_rate / rebuild_rate:.2f}"
    )
    if args.json:
        result = {
            "episodes": args.episodes,
            "steps": args.steps,
            "mocap": {"layout_change_ms": mocap_ms, "steps_per_s": mocap_rate},
            "rebuild": {"layout_change_ms": rebuild_ms, "steps_per_s": rebuild_rate},
        }
        json.dump(result, args.json, indent=2)


if __name__ == "__main__":
    main()
