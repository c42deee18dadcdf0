"""Adapter: rule analyse_pca -> flynn.analysis.results.build_pca."""

from flynn.analysis.results import build_pca
from flynn.jobrun.rulekit import run_rule
from flynn.seeding import training_purpose


def body(job):
    model, training_seed = job.wildcards["model"], int(job.wildcards["training_seed"])
    seed = int(job.config["seed"])
    build_pca(
        model,
        list(job.input.states),
        list(job.input.trajectories),
        job.config["analysis"],
        seed,
        job.output.summary,
        job.output.arrays,
        job.logger.info,
        training_seed,
    )
    return {"seed": seed, "stream": training_purpose(f"pca_bootstrap/{model}", training_seed)}


run_rule(snakemake, body)
