# flynn: the FLYNN paper as one Snakemake DAG. This file is the table of contents only.
import os

from snakemake.utils import min_version

min_version("9.0")


# Beside this file, not in the working directory: `snakemake -s .../Snakefile -d elsewhere`
# starts from the same defaults as a run in the checkout.
configfile: os.path.join(workflow.basedir, "config.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/connectome.smk"
include: "workflow/rules/dagger.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/provenance.smk"


# On a cluster these run on the submitting node: each reads a few small files (a SLURM job's
# own Snakemake start costs more than the work), and the downloads need the internet, which
# compute nodes often lack. Rollouts, training and PCA are cluster jobs.
localrules:
    all,
    download_flywire,
    download_imagenet_weights,
    merge_evaluation,
    make_table1,
    plot_performance,
    plot_aggregate,
    plot_training,
    plot_pca,
    summarise_pca,
    collect_provenance,


rule all:
    default_target: True
    input:
        expand(
            f"{RESULTS}/connectome/{{wiring}}/stats.json",
            wiring=flynn.roster.wirings(),
        ),
        expand(
            f"{RESULTS}/models/{RUN}/iter{FINAL_ITERATION}/checkpoint.pt",
            model=DAGGER["models"],
            training_seed=TRAINING_SEEDS,
        ),
        f"{RESULTS}/table1.tex",
        EVALUATION_FIGURES,
        PCA_TARGETS,
        f"{RESULTS}/provenance/manifest.json",
