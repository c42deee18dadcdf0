"""Benchmark: what ``reproducibility: portable`` costs per rule family, against ``native``.

Portable mode pins every library's CPU kernels to x86-64-v3 (torch, oneDNN and OpenBLAS at
AVX2, MKL's vendor-neutral path, NumPy's baseline, llvmpipe at SSE4.1) and computes on one
torch thread with deterministic algorithms (flynn.numerics). Those variables are read when a
library loads, so every measurement is one fresh process, started with the environment
Snakemake gives a one-thread job of that mode: this environment without any pinned variable
(native) or with the pins (portable), OMP/MKL/OPENBLAS_NUM_THREADS=1, MUJOCO_GL=egl. The child
imports, calls ``numerics.prepare_job(mode, 1)`` as every rule does, and times only the work
of one family at the default preset's sizes (config.yaml: 4,000-neuron synthetic connectome,
mean out-degree 24):

* connectome: make_synthetic + prepare_connectome (synthetic.generate, prepare.run) and the
  smallworld wiring (smallworld.build),
* train_connectome: DAgger training steps of FLYNN (dagger.wired's chunk and
  batch_chunks, fused Adam with the slow-parameter group, gradient clipping),
* train_vision: DAgger training steps of EfficientNet-B0 + GRU (random weights, channels_last,
  dagger.vision's chunk and batch_chunks, camera dropout),
* rollout: lockstep evaluation episodes of an untrained FLYNN with rendering and physics in the
  loop (evaluate_policy; after a short untimed warm-up, as benchmarks/evaluate.py),
* pca: analyse_pca (IncrementalPCA, KDE peaks, bootstrap) on synthetic float16 hidden states.

Rounds interleave the modes (native, portable, native, portable, ...) so that both see the same
machine load; each family reports the median seconds per mode and the ratio portable / native.

    python benchmarks/numerics.py [--repeats 3] [--families connectome train_connectome
        train_vision rollout pca] [--json OUT]
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _measure import full_size_fly, in_fresh_process

REPO = Path(__file__).resolve().parents[1]
MODES = ("native", "portable")
FAMILIES = ("connectome", "train_connectome", "train_vision", "rollout", "pca")
# Work per family, sized to take roughly 5-30 s natively on a two-core laptop. One pass of
# the connectome rules takes ~3 s at 4,000 neurons: three passes, each into its own folder.
CONNECTOME_PASSES = 3
TRAIN_CONNECTOME_STEPS = 16  # ~0.6 s each
TRAIN_VISION_STEPS = 2  # ~7 s each
ROLLOUT_EPISODES, ROLLOUT_STEPS = 12, 150
# The default preset keeps up to 30 episodes x 120 states per vision condition; 1,000 rows
# each (4,000 in all) fit one IncrementalPCA batch at 4,000 units, whose SVD (~13 s) is most
# of the fit's cost. The preset's 200 bootstrap samples (mean shift in a 10-D KDE each) cost
# linearly in the samples, so 80 give the same ratio sooner.
PCA_ROWS, PCA_PER_EPISODE, PCA_BOOTSTRAP = 1000, 45, 80
PCA_CONDITIONS = ("checker", "left_eye", "right_eye", "blind")


def _config() -> dict[str, Any]:
    """The default preset (config.yaml) with the schema's defaults filled in."""
    import yaml

    from flynn import config

    with open(REPO / "config.yaml", encoding="utf-8") as stream:
        return config.resolve(yaml.safe_load(stream), config.load_schema())


def _pinned_names() -> set[str]:
    """Every variable portable mode sets on this machine."""
    from flynn import numerics

    return set(numerics.apply("portable", {}))


def child_environment(mode: str) -> dict[str, str]:
    """The environment Snakemake gives a one-thread job in ``mode``."""
    from flynn import numerics

    # Without any pinned variable first: a pin left in this shell would make native portable.
    environment = {k: v for k, v in os.environ.items() if k not in _pinned_names()}
    numerics.apply(mode, environment)
    # Snakemake sets the thread variables to the rule's threads in both modes.
    environment.update(MUJOCO_GL="egl", **dict.fromkeys(numerics.THREAD_VARIABLES, "1"))
    return environment


# -- the work of each family, run in the child ---------------------------------------------------
def _connectome(resolved: dict[str, Any], out: Path) -> dict[str, Any]:
    from flynn import config
    from flynn.connectome import prepare, smallworld, synthetic
    from flynn.connectome.wiring import write_prepared
    from flynn.io import read_connectome

    stages: dict[str, float] = dict.fromkeys(
        ("make_synthetic", "prepare_connectome", "smallworld"), 0.0
    )
    clock = time.perf_counter()

    def stage(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        stages[name] += now - clock
        clock = now

    for index in range(CONNECTOME_PASSES):
        folder = out / f"pass{index}"
        synthetic.generate(config.synthetic_config(resolved), folder / "raw", log=lambda _: None)
        stage("make_synthetic")
        prepare.run(
            prepare.FafbPaths.in_folder(folder / "raw"),
            folder / "fly",
            config.prepare_config(resolved),
            log=lambda _: None,
        )
        stage("prepare_connectome")
        cfg = config.smallworld_config(resolved)
        wiring = smallworld.build(read_connectome(folder / "fly"), cfg, log=lambda _: None)
        write_prepared(wiring, folder / "smallworld", cfg.spectral_radius)
        stage("smallworld")
    return {"seconds": sum(stages.values()), "passes": CONNECTOME_PASSES, "stages": stages}


def _train(resolved: dict[str, Any], work: Path, model: str, steps: int) -> dict[str, Any]:
    """``steps`` optimiser steps as flynn.dagger.train takes them, on fixed random chunks (the
    pool's sampling and Parquet reads are not what portable mode changes)."""
    import numpy as np
    import torch

    from flynn.dagger.settings import dagger_settings
    from flynn.dagger.train import SLOW_PARAMETERS, apply_camera_dropout, dropout_masks
    from flynn.models.registry import build_policy

    settings = dagger_settings(resolved, model)
    train = settings.train
    policy = build_policy(model, resolved, connectome_root=work).train()
    micro = max(1, settings.batch_chunks // settings.accumulation)
    generator = torch.Generator().manual_seed(1)
    compact = torch.rand(micro, train.chunk, policy.encoded_size, generator=generator)
    if model == "flynn":
        compact[..., -2:] = 0.0  # no touch, as in most of a real chunk
    else:
        compact *= 255.0  # image bytes
    teacher = torch.rand(micro, train.chunk, 2, generator=generator) * 2 - 1
    rng = np.random.default_rng(1)
    named = list(policy.named_parameters())
    slow = [p for n, p in named if n.startswith(SLOW_PARAMETERS)]
    groups = [{"params": [p for n, p in named if not n.startswith(SLOW_PARAMETERS)]}]
    if slow:
        groups.append({"params": slow, "lr": 0.1 * train.learning_rate})
    optimizer = torch.optim.Adam(groups, lr=train.learning_rate, fused=True)
    side = getattr(policy.cfg, "image_side", 0)
    # EfficientNet's dropout and stochastic depth draw from torch's global generator: seeded
    # (as train_iteration seeds it), both modes drop the same units and do the same work.
    torch.manual_seed(1)
    losses = []
    started = time.perf_counter()
    for _ in range(steps):
        optimizer.zero_grad(set_to_none=True)
        for _ in range(settings.accumulation):
            inputs = compact
            if any(train.camera_dropout):
                masks = dropout_masks(rng, micro, train.camera_dropout)
                inputs = apply_camera_dropout(compact, masks, side)
            predicted = policy.forward_sequence(inputs)
            loss = (predicted[:, train.burn_in :] - teacher[:, train.burn_in :]).pow(2).mean()
            (loss / settings.accumulation).backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), train.grad_clip)
        optimizer.step()
        losses.append(float(loss.detach()))
    seconds = time.perf_counter() - started
    return {
        "seconds": seconds,
        "steps": steps,
        "chunks": settings.batch_chunks,
        "chunk_steps": train.chunk,
        "losses": losses,
    }


def _rollout(resolved: dict[str, Any], work: Path) -> dict[str, Any]:
    from flynn.lockstep import run_policy_alone
    from flynn.models.registry import build_policy

    policy = build_policy("flynn", resolved, connectome_root=work)
    arena = {"texture": "checker", "vision": "full"}
    # Untimed warm-up (the first GL context, llvmpipe's shader compilation), timed apart.
    started = time.perf_counter()
    run_policy_alone(policy, [1], max_steps=5, **arena)
    warm_up = time.perf_counter() - started
    seeds = list(range(1, ROLLOUT_EPISODES + 1))
    started = time.perf_counter()
    envs = run_policy_alone(policy, seeds, max_steps=ROLLOUT_STEPS, **arena).envs
    seconds = time.perf_counter() - started
    from flynn.env import render

    return {
        "seconds": seconds,
        "warm_up_seconds": warm_up,
        "env_steps": sum(env.steps for env in envs),
        "gl": dict(render.GL_STRINGS),
    }


def _pca(resolved: dict[str, Any], work: Path, out: Path) -> dict[str, Any]:
    from flynn.analysis.results import build_pca

    folder = work / "pca"
    started = time.perf_counter()
    summary = build_pca(
        "flynn",
        [folder / f"{c}.states.npy" for c in PCA_CONDITIONS],
        [folder / f"{c}.trajectories.parquet" for c in PCA_CONDITIONS],
        {**resolved["analysis"], "bootstrap_samples": PCA_BOOTSTRAP},
        int(resolved["seed"]),
        out / "pca.json",
        out / "pca.npz",
        log=lambda _: None,
    )
    return {
        "seconds": time.perf_counter() - started,
        "bootstrap_samples": PCA_BOOTSTRAP,
        "explained_variance_total": summary["pca"]["explained_variance_total"],
    }


# What each family's rule loads before its job starts.
FAMILY_MODULES = {
    "connectome": (
        "flynn.connectome.prepare",
        "flynn.connectome.smallworld",
        "flynn.connectome.synthetic",
    ),
    "train_connectome": ("torch", "flynn.models.registry", "flynn.dagger.train"),
    "train_vision": ("torch", "flynn.models.registry", "flynn.dagger.train"),
    "rollout": ("torch", "mujoco", "flynn.models.registry", "flynn.lockstep"),
    "pca": ("flynn.analysis.results",),
}


def _import_family(family: str) -> None:
    """Load the family's modules (the imports are not timed, and prepare_job must find torch
    loaded to set it up)."""
    for name in ("numpy", "pandas", *FAMILY_MODULES[family]):
        importlib.import_module(name)


def child(family: str, mode: str, work: Path, out: Path) -> None:
    """One measurement in this fresh process; prints its JSON line last."""
    started = time.perf_counter()
    _import_family(family)
    from flynn import numerics
    from flynn.jobrun import allocator

    imports = time.perf_counter() - started
    # As flynn.jobrun.rulekit.run_rule sets up every job, in its order.
    allocator.keep_freed_memory()
    decided = numerics.prepare_job(mode, 1)
    resolved = _config()
    if family == "connectome":
        result = _connectome(resolved, out)
    elif family == "train_connectome":
        result = _train(resolved, work, "flynn", TRAIN_CONNECTOME_STEPS)
    elif family == "train_vision":
        result = _train(resolved, work, "efficientnet", TRAIN_VISION_STEPS)
    elif family == "rollout":
        result = _rollout(resolved, work)
    else:
        result = _pca(resolved, work, out)
    torch = sys.modules.get("torch")
    if torch is not None:  # what the job really ran with
        decided.update(
            torch_capability=torch.backends.cpu.get_cpu_capability(),
            torch_threads=torch.get_num_threads(),
            deterministic=torch.are_deterministic_algorithms_enabled(),
        )
    print(json.dumps({"family": family, "import_seconds": imports, **decided, **result}))


# -- the parent ----------------------------------------------------------------------------------
def _pca_states(folder: Path, units: int) -> None:
    """PCA_ROWS synthetic float16 states per vision condition, as benchmarks/pca.py writes."""
    import numpy as np
    import pandas as pd

    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    centre = rng.normal(0, 0.3, units).astype(np.float32)
    for condition in PCA_CONDITIONS:
        shift = rng.normal(0, 0.3, units).astype(np.float32)
        noise = rng.normal(0, 0.5, (PCA_ROWS, units)).astype(np.float32)
        np.save(folder / f"{condition}.states.npy", np.tanh(centre + shift + noise).astype("f2"))
        rows = np.arange(PCA_ROWS)
        pd.DataFrame(
            {
                "condition": condition,
                "seed": 1 + rows // PCA_PER_EPISODE,
                "step": (rows % PCA_PER_EPISODE) * 10,
                "state_row": rows,
            }
        ).to_parquet(folder / f"{condition}.trajectories.parquet")


def _inputs(families: list[str], work: Path) -> None:
    """The fly wiring (results/connectome/fly) and the PCA states the families read."""
    synthetic = _config()["connectome"]["synthetic"]
    if {"train_connectome", "rollout"} & set(families):
        full_size_fly(work, synthetic["n_neurons"], synthetic["mean_out_degree"])
    if "pca" in families:
        _pca_states(work / "pca", synthetic["n_neurons"])


def _measure(family: str, mode: str, work: Path) -> dict[str, Any]:
    out = Path(tempfile.mkdtemp(prefix=f"{family}-{mode}-", dir=work))
    args = ("--family", family, "--mode", mode, "--work", str(work), "--out", str(out))
    try:
        return in_fresh_process(__file__, *args, env=child_environment(mode))
    except subprocess.CalledProcessError as error:
        sys.stderr.write(error.stderr[-4000:])
        raise
    finally:
        shutil.rmtree(out, ignore_errors=True)  # each run writes its outputs afresh


def _summary(records: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    medians = {mode: statistics.median(r["seconds"] for r in records[mode]) for mode in MODES}
    return {
        "native_seconds": medians["native"],
        "portable_seconds": medians["portable"],
        "ratio": medians["portable"] / medians["native"],
        "runs": records,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="rounds of native + portable")
    parser.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES))
    parser.add_argument("--json", type=Path)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--family", choices=FAMILIES, help=argparse.SUPPRESS)
    parser.add_argument("--mode", choices=MODES, help=argparse.SUPPRESS)
    parser.add_argument("--work", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.family, args.mode, args.work, args.out)
        return

    from flynn import numerics

    records: dict[str, dict[str, list[dict[str, Any]]]] = {
        f: {m: [] for m in MODES} for f in args.families
    }
    with tempfile.TemporaryDirectory(prefix="flynn-bench-") as scratch:
        work = Path(scratch)
        _inputs(args.families, work)
        for round_ in range(args.repeats):
            for family in args.families:
                for mode in MODES:
                    record = _measure(family, mode, work)
                    records[family][mode].append(record)
                    print(
                        f"  round {round_ + 1} {family:<17} {mode:<9} {record['seconds']:7.2f} s",
                        flush=True,
                    )
    families = {f: _summary(r) for f, r in records.items()}
    print(f"{'family':<18}{'native s':>10}{'portable s':>12}{'portable/native':>17}")
    for family, entry in families.items():
        print(
            f"{family:<18}{entry['native_seconds']:>10.2f}{entry['portable_seconds']:>12.2f}"
            f"{entry['ratio']:>16.2f}x"
        )
    if args.json:
        result = {
            "repeats": args.repeats,
            "cpu": numerics.cpu_info(),
            "python": platform.python_version(),
            "pins": numerics.apply("portable", {}),
            "families": families,
        }
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
