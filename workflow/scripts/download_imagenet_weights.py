"""Adapter: rule download_imagenet_weights -> flynn.models.imagenet.fetch."""

from flynn.jobrun.rulekit import run_rule
from flynn.models import imagenet


def body(job):
    stem = job.wildcards["backbone"]
    backbone = next(b for b, name in imagenet.FILES.items() if name == f"{stem}.pth")
    result = imagenet.fetch(
        backbone,
        job.output[0],
        job.config["models"]["vision"]["imagenet_base_url"],
        log=job.logger.info,
    )
    job.logger.info("download result: %s", result)
    return {}


run_rule(snakemake, body)
