# The paper preset's requests on a SLURM cluster, on top of profiles/slurm (which holds the
# executor settings and requests sized for the default preset):
#   .venv/bin/snakemake --profile profiles/slurm --workflow-profile profiles/slurm-paper \
#       --configfile config/paper.yaml
# A workflow profile's set-resources replaces the global profile's as a whole, so every rule
# is listed here. Sizes are estimates from the cost model (benchmarks/cost_model.py, full-size
# connectome, the paper's counts), not measurements of a paper-preset run; set the GPU
# partition of your cluster below (or with --set-resources on the command line).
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
  # Measured at full size (benchmarks/rewired.py): 272 s, 0.95 GB peak for the build itself.
  make_rewired:
    mem_mb: 4000
  # 10 episodes of up to 600 steps with the student in the loop; rendering is on the CPU (EGL
  # on GPU nodes works too).
  collect_dagger:
    runtime: 120
    mem_mb: 8000
  # 300 steps x 128 chunks per iteration on one GPU; the CNNs' paper micro-batch peaks at
  # 19.2 GB on the CPU (README, "Speed and memory, measured").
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
