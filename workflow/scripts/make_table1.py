"""Adapter: rule make_table1 -> flynn.analysis.results.build_table1."""

from flynn.analysis.results import build_table1
from flynn.config import FAMILIES, training_budget
from flynn.evaluate.settings import evaluation_settings
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import run_stamp


def body(job):
    settings = evaluation_settings(job.config)
    stamp = {
        **run_stamp(job.config),
        "protocol_deviations": job.params.protocol_deviations,
        "cnn_init": job.config["models"]["vision"]["pretrained"],
        "budgets": {f: training_budget(job.config["dagger"], f) for f in FAMILIES},
    }
    summary = build_table1(
        list(job.input), settings, stamp, job.output.tex, job.output.csv, job.output.seeds_csv
    )
    runs = int(summary["runs"].max()) if "runs" in summary else 1
    for row in summary.to_dict("records"):
        job.logger.info(
            "%s / %s: success %.1f %% (%d/%d over %d training run(s)), SPL %.2f",
            row["condition"],
            row["model"],
            100 * row["success_rate"],
            row["successes"],
            row.get("episodes_total", row["episodes"]),
            runs,
            row["spl_mean"],
        )
    streams = ["table1_bootstrap"] + (["table1_run_bootstrap"] if runs > 1 else [])
    return {"seed": settings.seed, "stream": ", ".join(streams)}


run_rule(snakemake, body)
