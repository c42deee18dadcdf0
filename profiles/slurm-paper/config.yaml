# The paper preset's requests on a SLURM cluster, on top of profiles/slurm (which holds the
# executor settings and requests sized for the default preset):
#   .venv/bin/snakemake --profile profiles/slurm --workflow-profile profiles/slurm-paper \
#       --configfile config/paper.yaml
# A workflow profile's set-resources replaces the global profile's as a whole, so every rule
# is listed here. Sized from the paper-size run (config/paper-size.yaml: every job at the
# paper's sizes, 139,255 neurons and the paper's batch shapes, its counts cut), its peaks and
# per-unit costs projected to the paper's counts by benchmarks/paper_scale.py
# (docs/reference/paper-size-run.json); benchmarks/slurm_requests.py checks them against that
# projection (tests/test_slurm_requests.py). Set the GPU partition of your cluster below (or
# with --set-resources on the command line).
set-threads:
  # The jobs kept at most one core busy in the measured run (one thread); two leave room.
  train_dagger: 2
  make_smallworld: 2
  prepare_connectome: 2
set-resources:
  download_flywire:
    runtime: 120
  # Peak 1.0 GB on the full-size synthetic edge list (7.1 M rows; the authors' file has 5.3 M).
  prepare_connectome:
    mem_mb: 3000
  # Peak 3.4 GB (Louvain on 139,255 neurons and the Watts-Strogatz build), 2.5 min.
  make_smallworld:
    mem_mb: 6000
  # Peak 1.0 GB, 5.3 min (53 M proposed swaps).
  make_rewired:
    mem_mb: 3000
  # A null draw is its family's single control built again (rewired, smallworld) or one
  # permutation of the counts (weight_shuffle): the larger of the two controls' requests.
  make_null_wiring:
    mem_mb: 6000
  # 10 episodes of up to 600 steps with the student in the loop; the largest shard of the run
  # peaked at 1.5 GB; rendering is on the CPU (EGL on GPU nodes works too).
  collect_dagger:
    mem_mb: 4000
  # One GPU for 300 steps x 128 chunks per iteration. The host-memory peak is the CPU run's
  # (21.6 GB for EfficientNet at the paper's micro-batch, where the activations live on the
  # host) plus the pool at 4 x 500 episodes; the runtime is the CPU projection at one thread
  # (FLYNN's ~7 min per step x 300), an upper bound no GPU has measured yet: lower it after a
  # first GPU iteration (benchmarks/gpu_check.py gives the per-chunk time).
  train_dagger:
    gpu: 1
    slurm_partition: gpu
    runtime: 2900
    mem_mb: 64000
    cpus_per_task: 2
  # Connectome-model evaluations ask for a GPU (evaluation.connectome_gpus); the CNNs' run on
  # CPUs. A shard keeps 30 episodes' hidden states (~12 MB each for a connectome model).
  evaluate_policy:
    mem_mb: 4000
  # Two episodes of one evaluation driven again on the CPU and filmed; not yet measured at the
  # paper's size: the evaluation's memory request, and the default runtime.
  film_examples:
    mem_mb: 4000
  # IncrementalPCA streamed from the memory-mapped states; the peak grows with the rows read
  # (2.4 GB at 1,000 rows per condition, 5.5 GB at 4,000; 18.5 GB at the paper's ~16,600).
  analyse_pca:
    runtime: 240
    mem_mb: 24000
