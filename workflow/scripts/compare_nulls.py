"""Adapter: rule compare_nulls -> flynn.analysis.nulls.build."""

from flynn.analysis import nulls
from flynn.evaluate.settings import evaluation_settings
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import run_stamp


def body(job):
    settings = evaluation_settings(job.config)
    table = nulls.build(
        list(job.input),
        job.config["connectome"]["nulls"],
        settings,
        run_stamp(job.config),
        job.output.csv,
        job.output.tex,
        job.output.pdf,
        job.output.png,
    )
    for row in table.itertuples():
        job.logger.info(
            "%s, %s: FLYNN %.3f, %d draws %.3f (%.3f-%.3f), rank %d, p episodes %.4f "
            "(Holm %.4f), p draws %.3f, P(FLYNN > draw) %.3f",
            row.family,
            row.condition,
            row.flynn_success,
            row.draws,
            row.null_mean,
            row.null_min,
            row.null_max,
            row.rank,
            row.p_episodes,
            row.p_episodes_holm,
            row.p_draws,
            row.p_improvement,
        )
    return {"seed": settings.seed, "stream": "nulls"}


run_rule(snakemake, body)
