"""Adapter: rule collect_provenance -> flynn.provenance.build_manifest."""

from pathlib import Path

from flynn.io import write_json
from flynn.provenance import build_manifest
from flynn.rulekit import run_rule


def body(job):
    output = Path(job.output[0])
    manifest = build_manifest(output.parents[1], exclude=[output])
    write_json(output, manifest)
    job.logger.info("manifest of %d files: %s", len(manifest["files"]), manifest["files_per_rule"])
    tracked = manifest["tracking"]
    job.logger.info(
        "MLflow: %d jobs tracked, %d recorded, %d failures; experiment(s) %s",
        tracked["jobs"],
        tracked["recorded"],
        tracked["failures"],
        ", ".join(tracked["experiments"]) or "-",
    )


run_rule(snakemake, body)
