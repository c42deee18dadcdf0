"""Adapter: rule summarise_pca -> flynn.analysis.results.build_pca_summary."""

from flynn.analysis.results import build_pca_summary
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import run_stamp


def body(job):
    build_pca_summary(list(job.input), run_stamp(job.config), job.output[0])


run_rule(snakemake, body)
