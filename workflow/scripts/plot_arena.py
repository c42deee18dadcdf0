"""Adapter: rule plot_arena -> flynn.analysis.results.build_arena_figure."""

from flynn.analysis.results import build_arena_figure
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import run_stamp


def body(job):
    pdf, png = job.output
    seed = int(job.params.layout_seed)
    build_arena_figure(seed, run_stamp(job.config), pdf, png)
    return {"layout_seed": seed}


run_rule(snakemake, body)
