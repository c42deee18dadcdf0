"""Adapter: rule track_evaluations -> every evaluation job's metrics in one table, and each
evaluation job's MLflow run (flynn.tracking.log_finished_jobs: the evaluations' one writer)."""

import pandas as pd

from flynn import tracking
from flynn.io import atomic_path, read_parquet
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import read_sidecar

# evaluate_policy's wildcards, in its rule's order.
WILDCARDS = ("model", "training_seed", "condition", "shard")


def body(job):
    finished, rows = [], []
    for path in job.input_paths:
        record = read_sidecar(path)
        metrics = tracking.evaluation_metrics(read_parquet(path, "evaluation episodes"))
        finished.append(tracking.FinishedJob(str(path), record, metrics, WILDCARDS))
        wildcards = record["wildcards"]
        rows.append(
            {
                **{key: wildcards[key] for key in WILDCARDS},
                **metrics,
                "episodes_sha256": record["output_sha256"],
            }
        )
    with atomic_path(job.output[0]) as temp:
        pd.DataFrame(rows).to_csv(temp, index=False, float_format="%.6g")
    job.extra["tracked_jobs"] = entries = tracking.log_finished_jobs(
        job.tracking_target, finished, job.logger
    )
    recorded = sum(1 for entry in entries if entry["run_id"])
    job.logger.info(
        "%d evaluation jobs; MLflow: %s",
        len(rows),
        f"{recorded} runs in {job.tracking_target.uri}" if entries else "tracking off",
    )


run_rule(snakemake, body, own_run=False)
