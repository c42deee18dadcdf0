# One workstation with one GPU: every job runs locally; the gpu resource keeps at most one
# GPU job (training or a connectome-model evaluation) on the card at a time while CPU jobs
# (collection shards, CNN evaluations) fill the cores.
#   .venv/bin/snakemake --profile profiles/workstation --configfile config/paper.yaml
cores: all
resources:
  gpu: 1
keep-going: false
rerun-incomplete: true
printshellcmds: true
set-threads:
  train_dagger: 8
  # one thread in the rules, so that they never wait for two free cores on a laptop
  prepare_connectome: 4
  make_smallworld: 4
set-resources:
  train_dagger:
    gpu: 1
