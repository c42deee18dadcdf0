"""Adapter: rule collect_dagger -> flynn.dagger.collect.collect_shard."""

from flynn.dagger.collect import collect_shard
from flynn.dagger.settings import dagger_settings
from flynn.jobrun.rulekit import run_rule
from flynn.models.checkpoint import policy_for_iteration


def body(job):
    model, iteration = job.wildcards["model"], int(job.wildcards["iteration"])
    settings = dagger_settings(job.config, model)
    policy = policy_for_iteration(
        model, job.config, job.input.checkpoint, job.input.wiring, job.input.weights
    )
    summary = collect_shard(
        settings, iteration, int(job.wildcards["shard"]), policy, job.output[0], job.logger.info
    )
    return {"seed": settings.seed, "episode_seeds": summary["seeds"]}


run_rule(snakemake, body)
