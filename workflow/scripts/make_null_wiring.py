"""Adapter: rule make_null_wiring -> flynn.connectome.nulls.build."""

from pathlib import Path

from flynn.connectome import nulls
from flynn.connectome.wiring import write_prepared
from flynn.io import read_connectome
from flynn.jobrun.rulekit import run_rule


def body(job):
    draw = nulls.null_draw_of(job.config)
    fly = read_connectome(Path(job.input.fly[0]).parent)
    wiring = nulls.build(fly, draw, job.config, log=job.logger.info)
    target = job.config["connectome"]["spectral_radius"]
    write_prepared(wiring, Path(job.output.stats).parent, target)
    return {"seed": draw.graph_seed(), "stream": f"null_wiring/{draw.family}/{draw.draw}"}


run_rule(snakemake, body)
