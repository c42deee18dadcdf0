"""Adapter: rule merge_evaluation -> one episodes and one trajectories file per condition."""

from flynn.evaluate.frames import read_frames
from flynn.io import write_parquet
from flynn.jobrun.rulekit import run_rule


def body(job):
    episodes = read_frames(list(job.input.episodes)).sort_values("seed")
    write_parquet(job.output.trajectories, read_frames(list(job.input.trajectories)))
    write_parquet(job.output.episodes, episodes)
    job.logger.info("merged %d episodes from %d shards", len(episodes), len(job.input.episodes))


run_rule(snakemake, body)
