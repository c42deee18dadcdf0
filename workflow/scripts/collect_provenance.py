"""Adapter: rule collect_provenance -> flynn.provenance.build_manifest."""

from pathlib import Path

from flynn.io import write_json
from flynn.jobrun.rulekit import run_rule
from flynn.provenance import build_manifest
from flynn.provenance.crate import CRATE_NAME


def body(job):
    output = Path(job.output[0])
    results = output.parents[1]
    # The crate is made from this manifest, so an earlier run's crate is no part of it: a rerun
    # replaces that crate (and its sidecar) after this job. The manifest holds this DAG's files
    # (its targets and what they were made from), not whatever else lies in the folder.
    manifest = build_manifest(
        results,
        exclude=[output, results / CRATE_NAME],
        roots=list(job.input),
        preset=job.config["preset"],
    )
    write_json(output, manifest)
    job.logger.info("manifest of %d files: %s", len(manifest["files"]), manifest["files_per_rule"])
    for entry in manifest["made_from_inputs_changed_since_sidecar"]:
        job.logger.warning(
            "%s was made from %s, whose bytes are not those its sidecar recorded",
            entry["file"],
            ", ".join(entry["inputs"]),
        )
    tracked = manifest["tracking"]
    job.logger.info(
        "MLflow: %d jobs tracked, %d recorded, %d failures, %d runs of killed jobs closed; "
        "experiment(s) %s",
        tracked["jobs"],
        tracked["recorded"],
        tracked["failures"],
        tracked["stale_closed"],
        ", ".join(tracked["experiments"]) or "-",
    )


run_rule(snakemake, body)
