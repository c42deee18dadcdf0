"""Adapter: rule film_examples -> flynn.evaluate.replay.drive_and_film and
flynn.analysis.film.write_examples."""

from pathlib import Path

from flynn.analysis.film import example_seeds, pose_deviation, write_examples
from flynn.evaluate.replay import EpisodePlan, drive_and_film
from flynn.evaluate.settings import shard_settings
from flynn.io import read_parquet
from flynn.jobrun.rulekit import run_rule
from flynn.models.checkpoint import policy_for_iteration


def body(job):
    model, condition = job.wildcards["model"], job.wildcards["condition"]
    training_seed = int(job.config["training_seed"])
    settings = shard_settings(job.config, condition, job.params.state_stride)
    chosen = example_seeds(read_parquet(job.input.episodes, "table of episodes (parquet)"))
    seeds = [seed for seed in chosen.values() if seed is not None]
    policy = policy_for_iteration(
        model, job.config, job.input.checkpoint, job.input.wiring, job.input.weights
    )
    plan = EpisodePlan(
        model,
        training_seed,
        int(job.params.iteration),
        condition,
        seeds[0],
        tuple(seeds),
        Path(job.input.checkpoint),
        tuple(Path(path) for path in job.input.wiring),
        job.config,
        settings,
        tuple(Path(path) for path in job.input.weights),
    )
    # The chosen episodes alone, not their whole shard: a replay in a smaller batch agrees
    # with the record to the last bits of arithmetic, not bit for bit (flynn episode --model
    # replays the shard and is exact); the log says how far each one is.
    films = drive_and_film(policy, plan, seeds, seeds, job.logger.info, blind_twin=False)
    record = read_parquet(job.input.trajectories, "table of steps (parquet)")
    deviations = {}
    for film in films:
        own = record[record["seed"] == film.plan.seed].reset_index(drop=True)
        deviations[str(film.plan.seed)] = pose_deviation(film, own)
        deviation = deviations[str(film.plan.seed)]
        job.logger.info(
            "episode %d: %s in %d steps (the evaluation: %s, %d steps), largest distance from "
            "the evaluation's path %s",
            film.plan.seed,
            "success" if film.success else "failure",
            len(film.commands),
            "success" if film.plan.seed == chosen["success_seed"] else "failure",
            len(own),
            "(lengths differ)" if deviation is None else f"{deviation:.2e} m",
        )
    frames = write_examples(films, job.output[0])
    job.logger.info("wrote %s: %d frames", job.output[0], frames)
    return {**chosen, "max_pose_deviation_m": deviations}


run_rule(snakemake, body)
