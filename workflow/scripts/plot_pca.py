"""Adapter: rule plot_pca -> flynn.analysis.results.build_pca_figure."""

from flynn.analysis.results import build_pca_figure
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import run_stamp


def body(job):
    pdf, png = job.output
    build_pca_figure(list(job.input), list(job.params.models), run_stamp(job.config), pdf, png)


run_rule(snakemake, body)
