"""Benchmark: what the report's example episodes cost beside the evaluation they film.

For each model, on the default preset's wiring size and settings (config.yaml unless
--configfile), this times in one process, on one torch thread as the rules run:

* the evaluation of one condition's episodes (``evaluate_episodes`` on all
  ``evaluation.episodes`` seeds in lockstep), the baseline;
* rule film_examples' work for the same condition: two episodes driven together and filmed
  (``drive_and_film``), and their GIF (``write_examples``).

Untrained models fail every episode, so every episode runs to ``evaluation.max_steps``: the
most a film can cost. The film's share of the default DAG follows from the ratio and the
evaluation's share of the DAG's job-seconds (``--evaluation-share``, from docs/default-run.md).

    python benchmarks/film_examples.py [--models flynn mobilenet] [--condition checker]
        [--configfile FILE ...] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from _measure import full_size_fly  # noqa: E402

# The default run's evaluation job-seconds over all its job-seconds (2,179 of 10,103 at
# a5b9d85, docs/default-run.md): evaluation 432 + 392 + 303 + 507 + 545.
EVALUATION_SHARE = 2_179 / 10_103


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", nargs="+", default=["flynn", "mobilenet"])
    parser.add_argument("--condition", default="checker")
    parser.add_argument("--configfile", nargs="*", default=[])
    parser.add_argument("--evaluation-share", type=float, default=EVALUATION_SHARE)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)

    import torch

    from flynn import config as flynn_config
    from flynn import jobs, roster
    from flynn.analysis.film import write_examples
    from flynn.evaluate.episodes import evaluate_episodes
    from flynn.evaluate.replay import EpisodePlan, drive_and_film
    from flynn.evaluate.settings import evaluation_settings, shard_settings
    from flynn.io import CONNECTOME_FILES
    from flynn.models.checkpoint import policy_for_iteration

    torch.set_num_threads(1)
    config = flynn_config.load(REPO / "config.yaml", *args.configfile)
    section = config["connectome"]["synthetic"]
    work = Path(tempfile.mkdtemp(prefix="flynn-film-bench-"))
    full_size_fly(work / "connectome", section["n_neurons"], section["mean_out_degree"])
    run_settings = evaluation_settings(config)
    stride = run_settings.state_stride_for(args.condition)
    results = {}
    for model in args.models:
        job_config = jobs.evaluation_job_config(config, model, 0)
        if config["models"]["vision"]["pretrained"] == "imagenet":
            job_config["models"].get("vision", {})["pretrained"] = "none"  # no download here
        settings = shard_settings(job_config, args.condition, stride)
        wiring = roster.by_name(model).wiring
        files = [str(work / "connectome" / wiring / n) for n in CONNECTOME_FILES] if wiring else []
        policy = policy_for_iteration(model, job_config, None, files)
        started = time.perf_counter()
        evaluate_episodes(
            policy, model, args.condition, settings.seeds(), settings, log=lambda _: None
        )
        evaluation_s = time.perf_counter() - started
        plan = EpisodePlan(model, 0, 1, args.condition, 1, (1, 2), Path(), (), job_config, settings)
        started = time.perf_counter()
        films = drive_and_film(policy, plan, [1, 2], [1, 2], blind_twin=False)
        driving_s = time.perf_counter() - started
        started = time.perf_counter()
        frames = write_examples(films, work / f"{model}.gif")
        gif_s = time.perf_counter() - started
        film_s = driving_s + gif_s
        results[model] = {
            "episodes_evaluated": len(settings.seeds()),
            "steps_per_episode": [len(film.commands) for film in films],
            "evaluation_s": round(evaluation_s, 2),
            "film_driving_s": round(driving_s, 2),
            "film_gif_s": round(gif_s, 2),
            "gif_frames": frames,
            "gif_mb": round((work / f"{model}.gif").stat().st_size / 1e6, 2),
            "film_over_evaluation": round(film_s / evaluation_s, 4),
            "dag_share_estimate": round(film_s / evaluation_s * args.evaluation_share, 4),
        }
        print(json.dumps({model: results[model]}), flush=True)
    summary = {"condition": args.condition, "models": results}
    if args.json:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
