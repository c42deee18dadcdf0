"""Adapter: rule download_flywire -> flynn.connectome.flywire.fetch_codex_file."""

from flynn.config import flywire_config
from flynn.connectome import flywire
from flynn.jobrun.rulekit import run_rule


def body(job):
    cfg = flywire_config(job.config)
    result = flywire.fetch_codex_file(
        job.wildcards["fafb_file"],
        job.output[0],
        base_url=cfg.base_url,
        sha256_overrides=cfg.sha256,
        retries=cfg.retries,
        timeout_s=cfg.timeout_s,
        log=job.logger.info,
    )
    job.logger.info("download result: %s", result)
    return {}


run_rule(snakemake, body)
