"""Benchmark: the default DAG's hot paths, each before and after its latest cut, in one run.

Every measurement runs in a fresh process in the job's numerical environment (portable mode
unless ``--native``; one torch thread, freed memory kept, as a job has them), at the default
preset's sizes:

1. **CNN training step** (EfficientNet-B0 and MobileNetV3 + GRU; 8 chunks x 72 frames of
   30 x 60, forward + backward + Adam): the stock depthwise backward and deterministic mode's
   NaN fill of new tensors against the per-tap weight gradient (``flynn.models.depthwise``)
   without the fill; the loss and the largest relative difference of any weight gradient
   after one step.
2. **FLYNN-family training step** (16 chunks x 130 steps on the 4,000-neuron synthetic fly),
   with and without the NaN fill (the same bits).
3. **The expert's planning**: the plans of ``--expert-episodes`` expert episodes, replanned by
   the per-sector VFH* (``benchmarks/_baselines.py``) and by today's bit-mask VFH*; the plans
   must be equal.
4. **An episode-step of collection** (a 12-episode shard at iteration 1: the expert labels and
   drives, FLYNN encodes) and **of evaluation** (12 episodes, checkerboard, the blind twin on;
   FLYNN and EfficientNet), split into physics (``mj_step`` and the contact check), rendering
   (scene, draw calls and the luma), read-back (the pixels' read, which waits for the
   rasteriser), the expert, the policy (encoding, acting, the blind twin) and the rest.
   Before: the per-sector planner, ``mjr_readPixels``' RGB read and the luma as one float32
   product of the reordered RGB views, llvmpipe's thread pool, a blind twin that runs the
   CNN on every black frame and the NaN fill of new tensors; after: today's code.

5. With ``--run DIR`` (a finished run's folder, the one holding ``results/``): the job-seconds
   of each rule family, and of each model within the model rules, from the run's Snakemake
   benchmark files, to weigh the ratios above by what they cost in that run.

    python benchmarks/hot_paths.py [--repeats 3] [--expert-episodes 10] [--run DIR] [--json OUT]

The ratios are before / after within this run; the seconds are this machine's and move with
whatever else runs (the CPU, the numerical mode and the load are printed with them).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from _measure import full_size_fly, in_fresh_process

HERE = Path(__file__).resolve().parent
CNN_CHUNKS, CNN_STEPS = 8, 72
FLYNN_CHUNKS, FLYNN_STEPS = 16, 130
ROLLOUT_EPISODES, ROLLOUT_STEPS = 12, 300
PARTS = ("physics", "render", "read_back", "expert", "policy")


def _job_environment(native: bool, thread_pool: bool = False) -> dict[str, str]:
    """This process's environment with a job's numerics applied (portable pins unless native);
    ``thread_pool`` leaves llvmpipe its pool of rasteriser threads (the earlier setting)."""
    from flynn import numerics

    environ = dict(os.environ)
    environ.setdefault("MUJOCO_GL", "egl")
    numerics.apply("native" if native else "portable", environ)
    if thread_pool:
        environ.pop("LP_NUM_THREADS", None)
    return environ


def _prepare_child() -> None:
    """What a job does before it computes: freed memory kept, one torch and BLAS thread,
    deterministic algorithms without the NaN fill of new tensors. (Not
    ``numerics.prepare_job``, which would refuse the earlier llvmpipe setting of the "before"
    rollouts.) A "before" child turns the fill back on (:func:`_fill_new_tensors`)."""
    import threadpoolctl
    import torch

    from flynn import numerics
    from flynn.jobrun.allocator import keep_freed_memory

    keep_freed_memory()
    torch.set_num_threads(1)
    threadpoolctl.threadpool_limits(limits=1)
    numerics.deterministic_algorithms(torch, warn_only=False, fill_uninitialized_memory=False)


def _fill_new_tensors() -> None:
    """The earlier setting: deterministic mode's NaN fill of every new tensor."""
    import torch

    torch._C._set_deterministic_fill_uninitialized_memory(True)


# -- children ------------------------------------------------------------------------------------
def _child_cnn(backbone: str, path: str, repeats: int, gradients: str) -> dict:
    import torch
    from torch import nn

    from flynn.models.depthwise import TapDepthwiseConv2d
    from flynn.models.vision_gru import VisionGRU

    torch.manual_seed(0)
    policy = VisionGRU(backbone).train()
    if path == "stock":
        _fill_new_tensors()
        for layer in policy.features.modules():
            if isinstance(layer, TapDepthwiseConv2d):
                layer.__class__ = nn.Conv2d
    generator = torch.Generator().manual_seed(1)
    compact = torch.randint(
        0, 256, (CNN_CHUNKS, CNN_STEPS, policy.encoded_size), generator=generator
    )
    compact = compact.float()
    compact[..., -4:] = torch.rand(CNN_CHUNKS, CNN_STEPS, 4, generator=generator)
    target = torch.rand(CNN_CHUNKS, CNN_STEPS, 2, generator=generator) * 2 - 1
    optimizer = torch.optim.Adam(policy.parameters(), 1e-3)

    def step() -> float:
        optimizer.zero_grad(set_to_none=True)
        loss = (policy.forward_sequence(compact) - target).pow(2).mean()
        loss.backward()
        return float(loss.detach())

    loss = step()
    torch.save({n: p.grad for n, p in policy.named_parameters()}, gradients)
    optimizer.step()
    seconds = []
    for _ in range(repeats):
        started = time.perf_counter()
        step()
        optimizer.step()
        seconds.append(time.perf_counter() - started)
    return {"seconds": statistics.median(seconds), "all": seconds, "loss": loss}


def _child_flynn(wiring: str, repeats: int, variant: str) -> dict:
    import torch

    if variant == "before":
        _fill_new_tensors()

    from flynn import config
    from flynn.models.registry import build_policy

    resolved = config.resolve({}, config.load_schema())
    policy = build_policy("flynn", resolved, wiring).train()
    generator = torch.Generator().manual_seed(1)
    compact = torch.rand(FLYNN_CHUNKS, FLYNN_STEPS, policy.encoded_size, generator=generator)
    target = torch.rand(FLYNN_CHUNKS, FLYNN_STEPS, 2, generator=generator) * 2 - 1
    optimizer = torch.optim.Adam(policy.parameters(), 1e-3)
    seconds = []
    for index in range(repeats + 1):
        started = time.perf_counter()
        optimizer.zero_grad(set_to_none=True)
        (policy.forward_sequence(compact) - target).pow(2).mean().backward()
        optimizer.step()
        if index:  # the first step warms the allocator up
            seconds.append(time.perf_counter() - started)
    return {"seconds": statistics.median(seconds), "all": seconds}


def _child_expert(episodes: int, repeats: int) -> dict:
    sys.path.insert(0, str(HERE))
    from _baselines import PerSectorVFHStar

    from flynn.env.robot_env import NavigationEnv
    from flynn.expert.policy import ExpertPolicy
    from flynn.expert.vfh_star import VFHStar

    env, plans = NavigationEnv(render_eyes=False), []
    for seed in range(episodes):
        expert = ExpertPolicy()
        obs, info = env.reset(seed=seed)
        done = cut = False
        while not (done or cut):
            plans.append((info["pose"], info["goal"], info["obstacles"], expert.last_heading))
            obs, _, done, cut, info = env.step(expert.act(info, obs["collision"]))
    planners = {"before": PerSectorVFHStar(), "after": VFHStar()}
    best, headings = {}, {}
    for _ in range(repeats):
        for name, planner in planners.items():
            started = time.process_time()
            headings[name] = [planner.plan(*arguments) for arguments in plans]
            seconds = time.process_time() - started
            best[name] = min(best.get(name, seconds), seconds)
    return {
        "plans": len(plans),
        "before_ms_per_plan": 1e3 * best["before"] / len(plans),
        "after_ms_per_plan": 1e3 * best["after"] / len(plans),
        "equal_plans": headings["before"] == headings["after"],
    }


def _instrument(timers: dict[str, float], variant: str, policy) -> None:
    """Wrap the functions of each part with a timer; ``variant`` "before" also swaps in the
    earlier implementations."""
    import mujoco

    from flynn.env import render, robot_env
    from flynn.expert import policy as expert_module
    from flynn.models.policy import Policy

    def timed(owner, name: str, part: str, replacement=None) -> None:
        original = replacement or getattr(owner, name)

        def wrapper(*args, **kwargs):
            started = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                timers[part] += time.perf_counter() - started

        setattr(owner, name, wrapper)

    if variant == "before":
        _fill_new_tensors()
        sys.path.insert(0, str(HERE))
        import numpy as np
        from _baselines import PerSectorVFHStar, luma_by_product

        expert_module.VFHStar = PerSectorVFHStar

        def rgb_read(self, width: int, height: int):
            pixels = np.empty((height, width, 3), dtype=np.uint8)
            mujoco.mjr_readPixels(pixels, None, mujoco.MjrRect(0, 0, width, height), self._context)
            return pixels

        def gray_of_rgb_views(self, data, cameras):
            return luma_by_product(np.stack(self.render(data, cameras)))

        timed(render.MultiCameraRenderer, "_read", "read_back", rgb_read)
        timed(render.MultiCameraRenderer, "render_gray", "render", gray_of_rgb_views)
        type(policy).act_blind_twin = Policy.act_blind_twin
    else:
        timed(render.MultiCameraRenderer, "_read_bgra", "read_back")
        timed(render.MultiCameraRenderer, "render_gray", "render")
    timed(mujoco, "mj_step", "physics")
    timed(robot_env.NavigationEnv, "_contacts", "physics")
    timed(expert_module.ExpertPolicy, "act", "expert")
    for name in ("encode", "act_encoded", "act_blind_twin", "blank_eyes"):
        timed(type(policy), name, "policy")


def _child_rollout(kind: str, model: str, variant: str, wiring: str) -> dict:
    import numpy as np

    from flynn import config
    from flynn.models.registry import build_policy

    resolved = config.resolve({}, config.load_schema())
    policy = build_policy(model, resolved, wiring)
    timers = dict.fromkeys(PARTS, 0.0)
    _instrument(timers, variant, policy)
    from flynn.env.robot_env import NavigationEnv
    from flynn.expert.policy import ExpertPolicy
    from flynn.lockstep import run_lockstep, run_policy_alone

    seeds = list(range(2000, 2000 + ROLLOUT_EPISODES))
    started = time.perf_counter()
    if kind == "collect":
        envs = [NavigationEnv("checker", "full", max_steps=ROLLOUT_STEPS) for _ in seeds]
        experts = [ExpertPolicy() for _ in seeds]

        def choose(batch):
            return np.stack(
                [
                    experts[index].act(batch.infos[row], batch.observations[row]["collision"])
                    for row, index in enumerate(batch.episodes)
                ]
            )

        run_lockstep(policy, envs, seeds, choose)
    else:
        envs = run_policy_alone(
            policy, seeds, texture="checker", vision="full", max_steps=ROLLOUT_STEPS,
            blind_twin=True,
        ).envs  # fmt: skip
    total = time.perf_counter() - started
    steps = sum(env.steps for env in envs)
    # The renderer's total holds its read-back: the draw part is the difference.
    timers["render"] -= timers["read_back"]
    parts = {part: 1e3 * seconds / steps for part, seconds in timers.items()}
    parts["rest"] = 1e3 * total / steps - sum(parts.values())
    return {"episode_steps": steps, "ms_per_step": 1e3 * total / steps, "parts_ms": parts}


CHILDREN = {
    "cnn": _child_cnn,
    "flynn": _child_flynn,
    "expert": _child_expert,
    "rollout": _child_rollout,
}


# -- the parent --------------------------------------------------------------------------------
def _max_relative_gradient_difference(a_path: str, b_path: str) -> float:
    import torch

    a = torch.load(a_path, weights_only=True)
    b = torch.load(b_path, weights_only=True)
    return max(float((a[n] - b[n]).abs().max() / b[n].abs().max().clamp_min(1e-30)) for n in a)


def run_job_seconds(run: Path) -> dict[str, dict[str, float]]:
    """{rule: {model or "all": job-seconds}} from ``run``'s benchmark files
    (``results/benchmarks/<rule>.tsv`` or ``<rule>/<model>/...tsv``)."""
    totals: dict[str, dict[str, float]] = {}
    root = run / "results/benchmarks"
    for path in sorted(root.rglob("*.tsv")):
        parts = path.relative_to(root).with_suffix("").parts
        rule, owner = parts[0], parts[1] if len(parts) > 2 else "all"
        with path.open(encoding="utf-8") as handle:
            seconds = sum(float(row["s"]) for row in csv.DictReader(handle, delimiter="\t"))
        per_rule = totals.setdefault(rule, {})
        per_rule[owner] = per_rule.get(owner, 0.0) + seconds
    return totals


def _run(name: str, *args, environ: dict[str, str]) -> dict:
    return in_fresh_process(__file__, name, json.dumps(args), env=environ)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("rest", nargs="*", help=argparse.SUPPRESS)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--expert-episodes", type=int, default=10)
    parser.add_argument("--native", action="store_true", help="native kernels (default portable)")
    parser.add_argument("--run", type=Path, help="a finished run's folder: its job-seconds")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    if args.child:
        _prepare_child()
        name, arguments = args.rest[0], json.loads(args.rest[1])
        print(json.dumps(CHILDREN[name](*arguments)))
        return
    from flynn import numerics

    environ = _job_environment(args.native)
    result: dict = {
        "cpu": numerics.cpu_info()["model"],
        "mode": "native" if args.native else "portable",
        "load_average_before": os.getloadavg(),
    }
    print(f"CPU {result['cpu']}, {result['mode']} mode, one torch thread")
    if args.run:
        seconds = run_job_seconds(args.run)
        result["run_job_seconds"] = seconds
        total = sum(sum(owners.values()) for owners in seconds.values())
        print(f"{args.run}: {total:,.0f} job-seconds")
        for rule, owners in sorted(seconds.items(), key=lambda item: -sum(item[1].values())):
            split = ", ".join(f"{owner} {value:,.0f}" for owner, value in sorted(owners.items()))
            print(f"    {rule:<22} {sum(owners.values()):8,.0f} s  ({split})")
    with tempfile.TemporaryDirectory() as folder:
        for backbone in ("efficientnet", "mobilenet"):
            runs = {}
            for path in ("stock", "taps"):
                gradients = str(Path(folder) / f"{backbone}-{path}.pt")
                runs[path] = _run("cnn", backbone, path, args.repeats, gradients, environ=environ)
                runs[path]["gradients"] = gradients
            difference = _max_relative_gradient_difference(
                runs["taps"]["gradients"], runs["stock"]["gradients"]
            )
            entry = {
                "stock_s": runs["stock"]["seconds"],
                "taps_s": runs["taps"]["seconds"],
                "ratio": runs["stock"]["seconds"] / runs["taps"]["seconds"],
                "loss_stock": runs["stock"]["loss"],
                "loss_taps": runs["taps"]["loss"],
                "max_relative_gradient_difference": difference,
            }
            result[f"cnn_step_{backbone}"] = entry
            print(
                f"{backbone} training step: stock {entry['stock_s']:.2f} s, per-tap "
                f"{entry['taps_s']:.2f} s: {entry['ratio']:.2f}x; loss {entry['loss_taps']:.6f} "
                f"vs {entry['loss_stock']:.6f}, gradients within {difference:.1e} relative"
            )
        from flynn import config

        synthetic = config.resolve({}, config.load_schema())["connectome"]["synthetic"]
        wiring_root = Path(folder) / "connectome"
        full_size_fly(wiring_root, synthetic["n_neurons"], synthetic["mean_out_degree"])
        wiring = str(wiring_root)
        flynn = {
            variant: _run("flynn", wiring, args.repeats, variant, environ=environ)["seconds"]
            for variant in ("before", "after")
        }
        flynn["ratio"] = flynn["before"] / flynn["after"]
        result["flynn_step_s"] = flynn
        print(
            f"FLYNN training step ({FLYNN_CHUNKS} x {FLYNN_STEPS}): {flynn['before']:.2f} -> "
            f"{flynn['after']:.2f} s: {flynn['ratio']:.2f}x"
        )
        expert = _run("expert", args.expert_episodes, args.repeats, environ=environ)
        expert["ratio"] = expert["before_ms_per_plan"] / expert["after_ms_per_plan"]
        result["expert"] = expert
        print(
            f"expert planning over {expert['plans']} plans: {expert['before_ms_per_plan']:.3f} -> "
            f"{expert['after_ms_per_plan']:.3f} ms a plan: {expert['ratio']:.1f}x; plans equal: "
            f"{expert['equal_plans']}"
        )
        before_environ = _job_environment(args.native, thread_pool=True)
        for kind, model in (
            ("collect", "flynn"),
            ("evaluate", "flynn"),
            ("evaluate", "efficientnet"),
        ):
            before = _run("rollout", kind, model, "before", wiring, environ=before_environ)
            after = _run("rollout", kind, model, "after", wiring, environ=environ)
            ratio = before["ms_per_step"] / after["ms_per_step"]
            result[f"{kind}_{model}"] = {"before": before, "after": after, "ratio": ratio}
            print(
                f"{kind} episode-step, {model}: {before['ms_per_step']:.2f} -> "
                f"{after['ms_per_step']:.2f} ms: {ratio:.2f}x"
            )
            for part in (*PARTS, "rest"):
                b, a = before["parts_ms"][part], after["parts_ms"][part]
                print(
                    f"    {part:<10} {b:6.2f} -> {a:6.2f} ms"
                    + (f"  {b / a:.2f}x" if a > 0.005 else "")
                )
    result["load_average_after"] = os.getloadavg()
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
