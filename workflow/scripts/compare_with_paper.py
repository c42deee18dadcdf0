"""Adapter: rule compare_with_paper -> flynn.analysis.paper_comparison."""

import pandas as pd

from flynn.analysis.paper_comparison import claims, compare_cells
from flynn.io import atomic_path, read_json
from flynn.jobrun.rulekit import run_rule


def body(job):
    run = pd.read_csv(job.input.table1)
    cells = compare_cells(job.params.paper, run)
    variants = pd.read_csv(job.input.controls[0]) if job.input.controls else None
    verdicts = claims(run, [read_json(path) for path in job.input.pca], variants)
    with atomic_path(job.output.cells) as temp:
        cells.to_csv(temp, index=False, float_format="%.6g")
    with atomic_path(job.output.claims) as temp:
        verdicts.to_csv(temp, index=False)
    known = cells[cells["inside"] != ""]
    job.logger.info(
        "%d of the paper's %d cells compared; %d inside this run's 95 %% interval",
        len(known),
        len(cells),
        int((known["inside"] == "yes").sum()),
    )
    for row in verdicts.to_dict("records"):
        job.logger.info("claim %s: %s (%s)", row["claim"], row["verdict"], row["detail"])


run_rule(snakemake, body)
