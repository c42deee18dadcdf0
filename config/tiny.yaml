# Smoke/CI preset: the whole DAG in minutes (snakemake --configfile config/tiny.yaml).
preset: tiny
connectome:
  synthetic:
    n_neurons: 1500
    mean_out_degree: 16.0
