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
  # A second torch thread speeds a training step up only 1.25x (FLYNN, 4,000 neurons) to 1.6x
  # (EfficientNet): two models training side by side on one thread each finish sooner.
  train_threads: 1
  connectome:
    # 120 steps at lr 1e-3 took FLYNN (4,000 neurons) from 0/8 to 7/8 held-out successes by
    # iteration 3; 40 steps at the authors' 3e-4 (the paper states no rate) stayed at 0-1/8.
    train_steps: 120
    learning_rate: 0.001
  vision:
    # 40 steps at lr 1e-3 took MobileNet from 0/8 to 5/8 held-out successes in iteration 1
    # (7/8 by iteration 3); at the authors' 1e-4 such short training learns little.
    train_steps: 40
    batch_chunks: 8
    learning_rate: 0.001
evaluation:
  # The paper evaluates 300 episodes per condition (config/paper.yaml); 30 keep the whole
  # default DAG within the hour on two cores. Intervals in table1.csv show what 30 buys.
  episodes: 30
