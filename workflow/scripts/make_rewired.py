"""Adapter: rule make_rewired -> flynn.connectome.rewired.build."""

from pathlib import Path

from flynn.config import rewired_config
from flynn.connectome import rewired
from flynn.connectome.wiring import write_prepared
from flynn.io import read_connectome
from flynn.jobrun.rulekit import run_rule


def body(job):
    cfg = rewired_config(job.config)
    fly = read_connectome(Path(job.input.fly[0]).parent)
    wiring = rewired.build(fly, cfg, log=job.logger.info)
    write_prepared(wiring, Path(job.output.stats).parent, cfg.spectral_radius)
    return {"seed": cfg.seed, "stream": "rewired"}


run_rule(snakemake, body)
