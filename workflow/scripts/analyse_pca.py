"""Adapter: rule analyse_pca -> flynn.analysis.results.build_pca."""

from flynn.analysis.results import build_pca
from flynn.rulekit import run_rule


def body(job):
    model = job.wildcards["model"]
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
    )
    return {"seed": seed, "stream": f"pca_bootstrap/{model}"}


run_rule(snakemake, body)
