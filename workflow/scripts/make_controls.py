"""Adapter: rule make_controls -> flynn.analysis.results.build_variants_table."""

from flynn.analysis.results import build_variants_table
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import run_stamp


def body(job):
    evaluation = job.config["evaluation"]
    summary = build_variants_table(
        list(job.input),
        run_stamp(job.config),
        job.output.tex,
        job.output.csv,
        confidence=evaluation["confidence"],
        significance=evaluation["significance"],
    )
    for row in summary.to_dict("records"):
        versus = (
            f"; against {row['base_model']}: McNemar p {row['mcnemar_p']:.3g}"
            if row["base_model"]
            else ""
        )
        job.logger.info(
            "%s / %s: success %d/%d%s",
            row["condition"],
            row["model"],
            row["successes"],
            row["episodes"],
            versus,
        )


run_rule(snakemake, body)
