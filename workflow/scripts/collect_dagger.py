"""Adapter: rule collect_dagger -> flynn.dagger.collect.collect_shard."""

from flynn.dagger.collect import collect_shard
from flynn.dagger.settings import dagger_settings
from flynn.dagger.train import load_checkpoint
from flynn.models.registry import build_policy
from flynn.rulekit import run_rule


def body(job):
    model, iteration = job.wildcards["model"], int(job.wildcards["iteration"])
    settings = dagger_settings(job.config, model)
    policy = build_policy(model, job.config)
    if job.input.checkpoint:
        load_checkpoint(policy, job.input.checkpoint)
    summary = collect_shard(
        settings, iteration, int(job.wildcards["shard"]), policy, job.output[0], job.logger.info
    )
    return {"seed": settings.seed, "episode_seeds": summary["seeds"]}


run_rule(snakemake, body)
