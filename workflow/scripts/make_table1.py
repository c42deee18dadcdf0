"""Adapter: rule make_table1 -> flynn.analysis.results.build_table1."""

from flynn.analysis.results import build_table1
from flynn.evaluate.settings import evaluation_settings
from flynn.provenance import run_stamp
from flynn.rulekit import run_rule


def body(job):
    settings = evaluation_settings(job.config)
    stamp = {**run_stamp(job.config), "protocol_deviations": job.params.protocol_deviations}
    summary = build_table1(
        list(job.input), settings, stamp, job.output.tex, job.output.csv, job.output.seeds_csv
    )
    for row in summary.itertuples():
        job.logger.info(
            "%s / %s: success %.1f %% (%d/%d), SPL %.2f",
            row.condition,
            row.model,
            100 * row.success_rate,
            row.successes,
            row.episodes,
            row.spl_mean,
        )
    return {"seed": settings.seed, "stream": "table1_bootstrap"}


run_rule(snakemake, body)
