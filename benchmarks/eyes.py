"""Benchmark: what the eyes cost per episode-step of a 12-episode lockstep, part by part.

Replays the robot states of expert episodes in 12 arenas (one per episode, as a rollout job
holds them) and renders both 128 x 128 eyes of every arena each step, timing:

* **scene**: ``mjv_updateScene`` and ``mjv_updateCamera`` (MuJoCo's CPU side);
* **draw**: ``mjr_render``'s GL calls (llvmpipe records them; the vertex work);
* **raster**: ``glFinish`` after the draws: llvmpipe rasterises and shades the fragments;
* **copy**: ``glReadPixels`` of the finished buffer (BGRA, as the renderer reads);
* **gray**: the luma of the views, as the renderer converts the BGRA bytes.

Three layouts: today's (each arena's two eyes side by side in one framebuffer, one read per
arena); all 24 views of the step in one framebuffer with one read, whose pixels are compared
with today's (the share that differ, the largest difference); and today's with every geom
taken out of the scene before drawing ("empty"): what MuJoCo's renderer costs a view on
llvmpipe before it draws anything (clearing, lights, state), the floor of two rendered eyes.
The job's numerical environment applies (portable unless ``--native``), one process.

    python benchmarks/eyes.py [--steps 200] [--texture checker] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
import time

ARENAS, SIZE = 12, 128


def _states(steps: int, texture: str) -> list[list]:
    """Per arena, ``steps`` robot qpos along expert episodes (seeds 0..ARENAS-1)."""
    from flynn.env.robot_env import NavigationEnv
    from flynn.expert.policy import ExpertPolicy

    arenas = []
    for seed in range(ARENAS):
        env = NavigationEnv(texture, render_eyes=False)
        expert = ExpertPolicy()
        obs, info = env.reset(seed=seed)
        states = []
        while len(states) < steps:
            obs, _, done, cut, info = env.step(expert.act(info, obs["collision"]))
            states.append(env.data.qpos.copy())
            if done or cut:
                break
        while len(states) < steps:  # an episode that ended early holds its last state
            states.append(states[-1])
        arenas.append((env, states))
    return arenas


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--texture", default="checker")
    parser.add_argument("--native", action="store_true")
    parser.add_argument("--json")
    args = parser.parse_args()
    from flynn import numerics

    os.environ.setdefault("MUJOCO_GL", "egl")
    numerics.apply("native" if args.native else "portable", os.environ)
    import mujoco
    import numpy as np
    from OpenGL import GL

    from flynn.env import sensors
    from flynn.jobrun.allocator import keep_freed_memory

    keep_freed_memory()
    arenas = _states(args.steps, args.texture)
    model0 = arenas[0][0].model
    width = SIZE * 2 * ARENAS
    model0.vis.global_.offwidth, model0.vis.global_.offheight = width, SIZE
    gl = mujoco.GLContext(width, SIZE)
    gl.make_current()
    context = mujoco.MjrContext(model0, mujoco.mjtFontScale.mjFONTSCALE_150)
    mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, context)
    scenes = [mujoco.MjvScene(env.model, maxgeom=500) for env, _ in arenas]
    option, perturb = mujoco.MjvOption(), mujoco.MjvPerturb()
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
    parts = dict.fromkeys(("scene", "draw", "raster", "copy", "gray"), 0.0)

    def timed(part: str, started: float) -> float:
        now = time.perf_counter()
        parts[part] += now - started
        return now

    def draw_arena(index: int, slot0: int, empty: bool = False) -> float:
        env = arenas[index][0]
        started = time.perf_counter()
        for eye, camera_id in enumerate(env._eyes):
            camera.fixedcamid = camera_id
            if eye == 0:
                mujoco.mjv_updateScene(
                    env.model, env.data, option, perturb, camera, mujoco.mjtCatBit.mjCAT_ALL,
                    scenes[index],
                )  # fmt: skip
            else:
                mujoco.mjv_updateCamera(env.model, env.data, camera, scenes[index])
            if empty:
                scenes[index].ngeom = 0
            started = timed("scene", started)
            rect = mujoco.MjrRect((slot0 + eye) * SIZE, 0, SIZE, SIZE)
            mujoco.mjr_render(rect, scenes[index], context)
            started = timed("draw", started)
        return started

    def read(views: int, started: float) -> tuple[np.ndarray, float]:
        GL.glFinish()
        started = timed("raster", started)
        bgra = np.empty((SIZE, SIZE * views, 4), dtype=np.uint8)
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, context.offFBO)
        GL.glReadPixels(0, 0, SIZE * views, SIZE, GL.GL_BGRA, GL.GL_UNSIGNED_BYTE, bgra)
        started = timed("copy", started)
        return bgra, started

    def gray(bgra: np.ndarray, started: float) -> tuple[np.ndarray, float]:
        luma = sensors.bgra_to_gray(bgra)[::-1]
        views = np.ascontiguousarray(luma.reshape(SIZE, -1, SIZE).swapaxes(0, 1))
        return views, timed("gray", started)

    result: dict = {"cpu": numerics.cpu_info()["model"], "arenas": ARENAS, "steps": args.steps}
    frames: dict[str, list] = {"per_arena": [], "one_read": []}
    for layout in ("per_arena", "one_read", "empty", "per_arena", "one_read", "empty"):
        parts.update(dict.fromkeys(parts, 0.0))
        began = time.perf_counter()
        for step in range(args.steps):
            for env, states in arenas:
                env.data.qpos[:] = states[step]
                mujoco.mj_kinematics(env.model, env.data)
                mujoco.mj_camlight(env.model, env.data)
            if layout in ("per_arena", "empty"):
                for index in range(ARENAS):
                    started = draw_arena(index, 0, empty=layout == "empty")
                    bgra, started = read(2, started)
                    views, _ = gray(bgra, started)
                    if layout == "per_arena":
                        frames[layout].append(views)
            else:
                started = time.perf_counter()
                for index in range(ARENAS):
                    started = draw_arena(index, 2 * index)
                bgra, started = read(2 * ARENAS, started)
                views, _ = gray(bgra, started)
                frames[layout].extend(np.split(views, ARENAS))
        total = time.perf_counter() - began
        episode_steps = args.steps * ARENAS
        result[layout] = {
            "ms_per_episode_step": 1e3 * total / episode_steps,
            "parts_ms": {part: 1e3 * value / episode_steps for part, value in parts.items()},
        }
    per_arena, one_read = np.stack(frames["per_arena"]), np.stack(frames["one_read"])
    differ = per_arena != one_read
    result["one_read_pixels_differing"] = float(differ.mean())
    result["one_read_largest_difference"] = int(np.abs(per_arena.astype(np.int16) - one_read).max())
    print(f"CPU {result['cpu']}; {ARENAS} arenas x {args.steps} steps, both eyes at {SIZE}")
    for layout in ("per_arena", "one_read", "empty"):
        entry = result[layout]
        split = ", ".join(f"{part} {value:.3f}" for part, value in entry["parts_ms"].items())
        print(f"{layout:<10} {entry['ms_per_episode_step']:.3f} ms an episode-step ({split})")
    print(
        f"one read for the step's 24 views: {100 * result['one_read_pixels_differing']:.3f} % "
        f"of the pixels differ, by up to {result['one_read_largest_difference']}/255"
    )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(result, handle, indent=2)


if __name__ == "__main__":
    main()
