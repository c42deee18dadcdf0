# Default run: offline laptop preset on the synthetic FAFB-format connectome.
# Every key is described (type, default) in workflow/schemas/config.schema.yaml.
preset: default
seed: 0
connectome:
  source: synthetic
  min_synapses: 5
  spectral_radius: 0.9
  synthetic:
    n_neurons: 4000
    mean_out_degree: 24.0
