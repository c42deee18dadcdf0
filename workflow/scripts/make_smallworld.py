"""Adapter: rule make_smallworld -> flynn.connectome.smallworld.build."""

from pathlib import Path

from flynn.config import smallworld_config
from flynn.connectome import smallworld
from flynn.connectome.wiring import write_prepared
from flynn.io import read_connectome
from flynn.jobrun.rulekit import run_rule


def body(job):
    cfg = smallworld_config(job.config)
    fly = read_connectome(Path(job.input.fly[0]).parent)
    wiring = smallworld.build(fly, cfg, log=job.logger.info)
    write_prepared(wiring, Path(job.output.stats).parent, cfg.spectral_radius)
    return {"seed": cfg.seed, "stream": "smallworld"}


run_rule(snakemake, body)
