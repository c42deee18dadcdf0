# Smoke/CI preset: the whole DAG in minutes (snakemake --configfile config/tiny.yaml).
preset: tiny
connectome:
  synthetic:
    n_neurons: 1500
    mean_out_degree: 16.0
  # Two draws of one null family, so that CI goes through the null comparison
  # (results/nulls.csv, docs/nulls.md), on the first training run only.
  nulls:
    - family: rewired
      draws: 2
      seed: 0
dagger:
  # Two independent training runs of FLYNN, so that CI goes through Table 1's statistics over
  # runs (with rows of one run beside rows of two); a second run of every model would test
  # nothing more.
  training_seeds: [0, 1]
  model_training_seeds:
    smallworld: [0]
    rewired: [0]
    efficientnet: [0]
    mobilenet: [0]
  iterations: 2
  episodes_per_iteration: 2
  # Collection episodes as long as the evaluation's: at the default's 600 steps a collection
  # job's two episodes took 952 steps, most of them past the 150th.
  max_steps: 150
  shards: 1
  train_steps: 3
  batch_chunks: 4
  validation_episodes: 0
  # 3 x 4 chunks per iteration for every model, as in every preset.
  unequal_budgets: false
  # config.yaml sets per-family counts for the laptop budget; keep them tiny here too.
  wired:
    train_steps: 3
  vision:
    train_steps: 3
    batch_chunks: 4
evaluation:
  episodes: 2
  # Films of FLYNN in every condition, of the others in the checkerboard: every film the
  # report can hold, at 9 jobs rather than 25.
  film_conditions:
    smallworld: [checker]
    rewired: [checker]
    efficientnet: [checker]
    mobilenet: [checker]
  max_steps: 150
  bootstrap_samples: 200
analysis:
  bootstrap_samples: 20
