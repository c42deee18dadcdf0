# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm, pinned in
# environment.lock). The paper preset:
#   .venv/bin/snakemake --profile profiles/slurm --configfile config/paper.yaml \
#       --default-resources slurm_account=<account> slurm_partition=<cpu partition>
# Set the GPU partition of your cluster below (or with --set-resources on the command line).
executor: slurm
jobs: 200
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: true
default-resources:
  runtime: 60
  mem_mb: 4000
  cpus_per_task: 1
set-threads:
  train_dagger: 8
  make_smallworld: 4
  prepare_connectome: 4
set-resources:
  download_flywire:
    runtime: 120
  prepare_connectome:
    mem_mb: 16000
  make_smallworld:
    mem_mb: 16000
  # 10 episodes of up to 600 steps with the student in the loop; rendering is on the CPU (EGL
  # on GPU nodes works too).
  collect_dagger:
    runtime: 120
    mem_mb: 8000
  # 300 steps x 128 chunks per iteration on one GPU.
  train_dagger:
    gpu: 1
    slurm_partition: gpu
    runtime: 720
    mem_mb: 64000
    cpus_per_task: 8
  # Connectome-model evaluations ask for a GPU (evaluation.connectome_gpus); the CNNs' run on
  # CPUs. Hidden states at full size: ~20 GB per model on disk, streamed by analyse_pca.
  evaluate_policy:
    runtime: 240
    mem_mb: 16000
  analyse_pca:
    runtime: 240
    mem_mb: 12000
