# The paper's protocol: FlyWire FAFB v783, paper counts. Meant for a GPU node or a cluster.
preset: paper
connectome:
  source: flywire
  min_synapses: 5
  spectral_radius: 0.9
  flywire:
    base_url: https://storage.googleapis.com/flywire-data/codex/data/fafb/783/
    # The authors' edge list. Its rows are the paper's count (5,342,445 connections); the pipeline
    # applies the same rule to either Codex file (pairs of >= 5 synapses summed over neuropils)
    # and prepare_connectome stops when the result is more than 1 % from the paper's count.
    connections_file: connections_princeton.csv.gz
models:
  vision:
    pretrained: imagenet  # the authors' torchvision DEFAULT weights (stem re-initialised)
dagger:
  # The paper's four models, the rewired control, and the CNNs trained without camera dropout
  # (the paper's statement that they then fail with one eye or none; results/controls.csv).
  models: [flynn, smallworld, rewired, efficientnet, mobilenet, efficientnet-nodrop, mobilenet-nodrop]
  # The paper trains every model once. Independent training runs (Henderson et al. 2018;
  # Agarwal et al. 2021) put the spread over trainings into Table 1; five are the usual choice,
  # at five times the training and evaluation cost: training_seeds: [0, 1, 2, 3, 4]
  training_seeds: [0]
  iterations: 4
  episodes_per_iteration: 500
  shards: 50
  train_steps: 300
  batch_chunks: 128
  accumulation: 2
  validation_episodes: 50
  # Every model trains on the same 300 x 128 chunks per iteration; a difference is an error.
  unequal_budgets: false
  # config.yaml's per-family laptop values would win over train_steps / batch_chunks above
  # (they are more specific): null hands both back to them, and the learning rates are the
  # authors' (the paper states none). `flynn protocol --configfile config/paper.yaml` checks it.
  wired:
    train_steps: null
    batch_chunks: null
    learning_rate: 0.0003
  vision:
    train_steps: null
    batch_chunks: null
    learning_rate: 0.0001
evaluation:
  episodes: 300
  shards: 10
  connectome_gpus: 1
  state_stride: 10
