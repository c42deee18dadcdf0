"""Cost model of the paper preset, from per-step costs measured here.

Measures, in this process (torch on --threads threads, full-size synthetic connectome):
physics per control step, both eyes rendered, the VFH* expert, each policy's ``act`` per
episode-step at the evaluation batch, and one training chunk (forward + backward) per model.
Then multiplies by the counts of the paper preset, resolved as Snakemake resolves it
(config.yaml, then config/paper.yaml; per model after the per-family sections): episodes,
iterations, training steps x chunks, evaluation episodes x conditions, to CPU-hours.
GPU-hours are not estimated: they need a measurement on a GPU.

    python benchmarks/cost_model.py [--neurons 139255] [--threads 2] [--json OUT]
    python benchmarks/cost_model.py --from-run paper_scale.json   # a paper-size run's costs
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from _measure import full_size_fly

from flynn import roster

# Mean episode length assumed for the counts (steps): the expert needs ~295 on average, a
# failing student runs to 600; the default run's collection and evaluation logs give the
# measured means for a given training state.
MEAN_STEPS = 450


def _per_step(function, steps: int) -> float:
    function()  # warm-up
    started = time.perf_counter()
    for _ in range(steps):
        function()
    return (time.perf_counter() - started) / steps


def measure(neurons: int, threads: int, batch: int) -> dict:
    import numpy as np
    import torch

    from flynn.config import model_family
    from flynn.dagger.settings import dagger_settings
    from flynn.env.robot_env import NavigationEnv
    from flynn.expert.policy import ExpertPolicy
    from flynn.jobrun.allocator import keep_freed_memory
    from flynn.models.policy import observation_batch
    from flynn.models.registry import build_policy

    torch.set_num_threads(threads)
    keep_freed_memory()  # as every job does (flynn.jobrun.rulekit)
    costs: dict[str, float] = {}
    command = np.array([0.3, 0.35])
    for name, render in (("physics_s", False), ("physics_and_eyes_s", True)):
        env = NavigationEnv("checker", "full", render_eyes=render, max_steps=10**9)
        env.reset(seed=1)
        costs[name] = _per_step(lambda env=env: env.step(command), 300)
        env.close()
    env = NavigationEnv("checker", "full", render_eyes=False, max_steps=10**9)
    observation, info = env.reset(seed=1)
    expert = ExpertPolicy()
    costs["expert_s"] = _per_step(lambda: expert.act(info, observation["collision"]), 200)
    env.close()
    costs["eyes_s"] = costs["physics_and_eyes_s"] - costs["physics_s"]

    resolved = paper_config()
    # Costs do not depend on the weights' values; the ImageNet files need not be present.
    models = resolved["models"]
    with_random_weights = {
        **resolved,
        "models": {**models, "vision": {**models["vision"], "pretrained": "random"}},
    }
    env = NavigationEnv("checker", "full")
    frame, _ = env.reset(seed=1)
    env.close()
    observations = observation_batch([frame] * batch)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        full_size_fly(root, neurons, 38.4 if neurons > 50_000 else 24.0)
        # FLYNN stands for the wired family (its models have FLYNN's size and sparsity).
        for model in ("flynn", *roster.vision_models()):
            policy = build_policy(model, with_random_weights, connectome_root=root)
            policy.reset(batch)
            act = _per_step(lambda policy=policy: policy.act(observations), 20)
            costs[f"{model}_act_per_episode_step_s"] = act / batch
            family = model_family(model)
            section = resolved["dagger"][family]
            chunk = section["burn_in"] + section["unroll"]
            policy.train()
            # The paper preset's own micro-batch (batch_chunks / accumulation): the cost per
            # chunk falls with the micro-batch (benchmarks/policies.py).
            settings = dagger_settings(resolved, model)
            micro = settings.batch_chunks // settings.accumulation
            costs[f"{model}_train_micro_batch"] = micro
            compact = torch.rand(micro, chunk, policy.encoded_size)

            def train_batch(policy=policy, compact=compact):
                policy.zero_grad(set_to_none=True)
                policy.forward_sequence(compact).pow(2).mean().backward()

            costs[f"{model}_train_chunk_s"] = _per_step(train_batch, 1) / micro
    return costs


def paper_config() -> dict:
    """The paper preset resolved as Snakemake resolves it: config.yaml, then the overlay."""
    from flynn import config

    root = config.find_repo_root()
    return config.load(root / "config.yaml", root / "config/paper.yaml")


def paper_hours(costs: dict) -> dict:
    """Hours per model (collection, training, evaluation) of the paper preset's models."""
    from flynn.config import model_family
    from flynn.dagger.settings import dagger_settings

    paper = paper_config()
    dagger, evaluation = paper["dagger"], paper["evaluation"]
    iterations = dagger["iterations"]
    env_step = costs["physics_and_eyes_s"]
    hours = {}
    for model in dagger["models"]:
        # SmallWorldNet and the rewired wiring have FLYNN's size and sparsity: FLYNN's costs.
        # A CNN's variant (no dropout) has its base model's costs.
        measured = "flynn" if model_family(model) == "wired" else roster.base_name(model)
        act_key = f"{measured}_act_per_episode_step_s"
        train_key = f"{measured}_train_chunk_s"
        steps = iterations * dagger["episodes_per_iteration"] * MEAN_STEPS
        collect = steps * (env_step + costs["expert_s"] + costs[act_key])
        # Per model, after the per-family sections: what the train jobs would run.
        settings = dagger_settings(paper, model)
        chunks = iterations * settings.train_steps * settings.batch_chunks
        train = chunks * costs[train_key]
        episodes = evaluation["episodes"] * len(evaluation["conditions"])
        evaluate = episodes * MEAN_STEPS * (env_step + costs[act_key])
        hours[model] = {
            "collection_h": collect / 3600,
            "training_h": train / 3600,
            "evaluation_h": evaluate / 3600,
        }
    hours["total_h"] = sum(sum(v.values()) for v in hours.values() if isinstance(v, dict))
    return hours


def paper_hours_from_run(run: dict) -> dict:
    """Hours per model of the paper preset from a paper-size run's per-unit costs
    (benchmarks/paper_scale.py --json): seconds per collected and per evaluated episode-step
    (each job's whole time, startup included, over its steps) and per training step (the
    training log's), one thread each, times the paper's counts; episodes as long as the
    run's mean."""
    from flynn.dagger.settings import dagger_settings

    paper = paper_config()
    dagger, evaluation = paper["dagger"], paper["evaluation"]
    per_rule = run["per_rule"]
    hours = {}
    for model in dagger["models"]:
        # A variant the run did not train costs what its base model did.
        measured = model if model in run["pool"] else roster.base_name(model)
        mean_steps = run["pool"][measured]["steps_per_episode"]
        settings = dagger_settings(paper, model)
        collect = per_rule["collect_dagger"]["per_model"][measured]["seconds_per_unit"]
        train = per_rule["train_dagger"]["per_model"][measured]["seconds_per_unit"]
        evaluate = per_rule["evaluate_policy"]["per_model"][measured]["seconds_per_unit"]
        iterations = dagger["iterations"]
        collected = iterations * dagger["episodes_per_iteration"] * mean_steps
        validated = iterations * dagger["validation_episodes"] * mean_steps
        evaluated = evaluation["episodes"] * len(evaluation["conditions"]) * mean_steps
        hours[model] = {
            "collection_h": collected * collect / 3600,
            "training_h": (iterations * settings.train_steps * train + validated * collect) / 3600,
            "evaluation_h": evaluated * evaluate / 3600,
        }
    hours["total_h"] = sum(sum(v.values()) for v in hours.values() if isinstance(v, dict))
    return hours


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--from-run",
        type=Path,
        help="price the paper preset from a paper-size run (benchmarks/paper_scale.py --json)",
    )
    parser.add_argument("--neurons", type=int, default=139_255)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--batch", type=int, default=30, help="episodes per act call")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    if args.from_run:
        run = json.loads(args.from_run.read_text())
        result = {"from_run": str(args.from_run), "paper_preset_hours": paper_hours_from_run(run)}
        print(json.dumps(result, indent=2))
        if args.json:
            args.json.write_text(json.dumps(result, indent=2) + "\n")
        return
    costs = measure(args.neurons, args.threads, args.batch)
    result = {
        "neurons": args.neurons,
        "torch_threads": args.threads,
        "act_batch": args.batch,
        "mean_steps_assumed": MEAN_STEPS,
        "per_step_s": costs,
        "paper_preset_hours_on_this_machine": paper_hours(costs),
    }
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
