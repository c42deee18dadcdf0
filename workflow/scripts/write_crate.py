"""Adapter: rule write_crate -> flynn.provenance.crate.write_crate."""

from pathlib import Path

from flynn.jobrun.rulekit import run_rule
from flynn.provenance.crate import write_crate


def body(job):
    output = Path(job.output[0])
    write_crate(output.parent, output)
    job.logger.info("RO-Crate of %s: %d bytes", output.parent, output.stat().st_size)


run_rule(snakemake, body)
