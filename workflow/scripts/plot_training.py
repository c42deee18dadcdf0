"""Adapter: rule plot_training -> flynn.analysis.results.build_training_figure."""

from flynn.analysis.results import build_training_figure
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import run_stamp


def body(job):
    loss, validation = build_training_figure(
        list(job.input.train_logs),
        list(job.input.validations),
        run_stamp(job.config),
        job.output.pdf,
        job.output.png,
    )
    job.logger.info(
        "%d loss steps, %d validation points of %d training runs",
        len(loss),
        len(validation),
        validation.groupby(["model", "training_seed"]).ngroups,
    )


run_rule(snakemake, body)
