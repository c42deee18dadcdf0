# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm, pinned in
# environment.lock), with requests sized for the default preset from what its jobs used
# (Snakemake's benchmarks of a default run; benchmarks/slurm_requests.py checks them, the
# published peaks and ratios are in docs/clusters.md):
#   .venv/bin/snakemake --profile profiles/slurm
# The paper preset adds its own requests (GPUs for training, full-size memory):
#   .venv/bin/snakemake --profile profiles/slurm --workflow-profile profiles/slurm-paper \
#       --configfile config/paper.yaml
# Your account and CPU partition go into default-resources below (slurm_account,
# slurm_partition): --default-resources on the command line replaces this whole list.
executor: slurm
jobs: 200
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: true
default-resources:
  runtime: 30
  mem_mb: 2000
  cpus_per_task: 1
set-resources:
  # Rollouts and PCA peak near 1.3 GB, training (EfficientNet) near 4.2 GB, the longest
  # training job about 4 min on one thread: 35 min stays inside the check's 10x with room for
  # noise (the measured values: docs/clusters.md).
  collect_dagger:
    mem_mb: 3000
  evaluate_policy:
    mem_mb: 3000
  film_examples:
    mem_mb: 3000
  analyse_pca:
    mem_mb: 3000
  train_dagger:
    mem_mb: 8000
    runtime: 35
  # The rules ask for 8 GB for a full-size wiring; the default preset's 4,000 neurons need 0.3.
  prepare_connectome:
    mem_mb: 2000
  make_smallworld:
    mem_mb: 2000
  make_rewired:
    mem_mb: 2000
  make_null_wiring:
    mem_mb: 2000
