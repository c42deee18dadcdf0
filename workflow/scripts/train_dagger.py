"""Adapter: rule train_dagger -> flynn.dagger.train.train_iteration."""

import pandas as pd

from flynn.dagger.settings import dagger_settings
from flynn.dagger.train import train_iteration
from flynn.io import write_json
from flynn.jobrun.rulekit import run_rule
from flynn.jobs import plain
from flynn.models.checkpoint import policy_for_iteration
from flynn.tracking import log_training


def body(job):
    model, iteration = job.wildcards["model"], int(job.wildcards["iteration"])
    settings = dagger_settings(job.config, model)
    policy = policy_for_iteration(
        model, job.config, job.input.checkpoint, job.input.wiring, job.input.weights
    )
    summary = train_iteration(
        policy,
        settings,
        iteration,
        list(job.input.shards),
        job.output.checkpoint,
        job.output.train_log,
        plain(job.config["models"]),  # recorded in the checkpoint as it is
        job.logger.info,
    )
    write_json(job.output.validation, summary)
    job.track(lambda run: log_training(run, pd.read_parquet(job.output.train_log), summary))
    return {"seed": settings.seed, "validation_seeds": summary["validation_seeds"]}


run_rule(snakemake, body)
