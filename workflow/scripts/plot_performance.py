"""Adapter: rule plot_performance -> flynn.analysis.results.build_performance_figure."""

from flynn.analysis.results import build_performance_figure
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import run_stamp


def body(job):
    pdf, png = job.output
    build_performance_figure(job.input[0], run_stamp(job.config), pdf, png)


run_rule(snakemake, body)
