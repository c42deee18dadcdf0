"""Adapter: rule make_synthetic -> flynn.connectome.synthetic.generate."""

from pathlib import Path

from flynn.config import synthetic_config
from flynn.connectome import synthetic
from flynn.jobrun.rulekit import run_rule


def body(job):
    cfg = synthetic_config(job.config)
    synthetic.generate(cfg, Path(job.output.metadata).parent, log=job.logger.info)
    return {"seed": cfg.seed, "stream": "synthetic_connectome"}


run_rule(snakemake, body)
