"""Adapter: rule evaluate_policy -> flynn.evaluate.episodes.evaluate_episodes."""

from flynn.evaluate.episodes import evaluate_episodes
from flynn.evaluate.settings import shard_settings
from flynn.io import write_npy, write_parquet
from flynn.jobrun.rulekit import run_rule
from flynn.models.checkpoint import policy_for_iteration


def body(job):
    model, condition = job.wildcards["model"], job.wildcards["condition"]
    settings = shard_settings(job.config, condition, job.params.state_stride)
    seeds = settings.shard_seeds(int(job.wildcards["shard"]))
    policy = policy_for_iteration(
        model, job.config, job.input.checkpoint, job.input.wiring, job.input.weights
    )
    episodes, trajectories, states = evaluate_episodes(
        policy,
        model,
        condition,
        seeds,
        settings,
        job.logger.info,
        training_seed=int(job.config["training_seed"]),
    )
    write_npy(job.output.states, states)
    write_parquet(job.output.trajectories, trajectories)
    write_parquet(job.output.episodes, episodes)
    return {"episode_seeds": [seeds[0], seeds[-1]]}


run_rule(snakemake, body)
