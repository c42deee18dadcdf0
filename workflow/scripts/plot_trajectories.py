"""Adapter: rule plot_trajectories -> flynn.analysis.results.build_trajectory_figures."""

from flynn.analysis.results import build_trajectory_figures
from flynn.evaluate.settings import evaluation_settings
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import run_stamp


def body(job):
    outputs = {
        name: tuple(getattr(job.output, name)) for name in ("flynn", "realistic", "vision_loss")
    }
    chosen = build_trajectory_figures(
        list(job.input.episodes),
        list(job.input.trajectories),
        evaluation_settings(job.config),
        run_stamp(job.config),
        outputs,
    )
    job.logger.info("layouts drawn: %s", chosen)
    return {"layout_seeds": chosen}


run_rule(snakemake, body)
