"""Adapter: rule plot_aggregate -> flynn.analysis.results.build_aggregate."""

from flynn.analysis.results import build_aggregate
from flynn.evaluate.settings import evaluation_settings
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import run_stamp


def body(job):
    settings = evaluation_settings(job.config)
    metrics = build_aggregate(
        list(job.input),
        settings,
        run_stamp(job.config),
        job.output.pdf,
        job.output.png,
        job.output.csv,
    )
    for row in metrics.itertuples():
        job.logger.info(
            "%s: %d run(s), IQM success %.3f [%.3f, %.3f], P(> FLYNN) %.3f",
            row.model,
            row.runs,
            row.iqm,
            row.iqm_low,
            row.iqm_high,
            row.p_improvement,
        )
    return {"seed": settings.seed, "stream": "aggregate_iqm, aggregate_improvement"}


run_rule(snakemake, body)
