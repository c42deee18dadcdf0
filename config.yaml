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
dagger:
  # Laptop budget (the paper: 500 episodes, 300 steps x 128 chunks per iteration, see
  # config/paper.yaml). The CNNs cost ~20x more per chunk on a CPU, so they take fewer.
  iterations: 4
  episodes_per_iteration: 24
  shards: 2
  train_steps: 40
  batch_chunks: 16
  validation_episodes: 8
  connectome:
    # 120 steps at lr 1e-3 took FLYNN (4,000 neurons) from 0/8 to 7/8 held-out successes by
    # iteration 3; 40 steps at the paper's 3e-4 stayed at 0-1/8.
    train_steps: 120
    learning_rate: 0.001
  vision:
    train_steps: 20
    batch_chunks: 8
