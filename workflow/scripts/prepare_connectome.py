"""Adapter: rule prepare_connectome -> flynn.connectome.prepare.run."""

from pathlib import Path

from flynn.config import prepare_config
from flynn.connectome import prepare
from flynn.jobrun.rulekit import run_rule


def body(job):
    paths = prepare.FafbPaths(
        connections=Path(job.input.connections),
        classification=Path(job.input.classification),
        cell_types=Path(job.input.cell_types),
        column_assignment=Path(job.input.column_assignment),
    )
    stats = prepare.run(
        paths, Path(job.output.stats).parent, prepare_config(job.config), job.logger.info
    )
    job.logger.info("%d neurons, %d connections", stats["neurons"], stats["connections"])
    return {}


run_rule(snakemake, body)
