# Default run: offline laptop preset on the synthetic FAFB-format connectome (4,000 neurons).
# This file holds only what differs from the schema, workflow/schemas/config.schema.yaml, where
# every key has its type, default and description (docs/configuration.md lists them).
dagger:
  # Laptop budget (the paper: 500 episodes, 300 steps x 128 chunks per iteration, see
  # config/paper.yaml). A CNN chunk costs more on a CPU, so the CNNs take fewer.
  episodes_per_iteration: 24
  # The budgets below differ: FLYNN's family trains on 160 x 16 = 2,560 chunks per iteration,
  # the CNNs on 80 x 8 = 640, a quarter: per chunk an EfficientNet step cost 17x FLYNN's and a
  # MobileNet step 10x in the reference run of a5b9d85 (docs/training.md). The paper trains
  # every model alike; Table 1's caption names each model's budget while they differ.
  unequal_budgets: true
  wired:
    # In the arena with ghost obstacles 120 steps at lr 1e-3 took FLYNN (4,000 neurons) from
    # 0/8 to 7/8 held-out successes; 40 steps at the authors' 3e-4 (the paper states no rate)
    # stayed at 0-1/8. Solid obstacles ask for avoidance and recovery too: 160 steps.
    train_steps: 160
    learning_rate: 0.001
  vision:
    # With solid obstacles 40 steps at lr 1e-3 left the CNNs at 0-2/8 held-out successes
    # (EfficientNet 0, 1, 0; MobileNet 2, 2, 2, 1 after iterations 1-4); 80 steps cost about what
    # 40 did before channels_last. At the authors' 1e-4 such short training learns little.
    train_steps: 80
    batch_chunks: 8
    learning_rate: 0.001
evaluation:
  # The paper evaluates 300 episodes per condition (config/paper.yaml); 30 keep the default
  # DAG's evaluations to about a quarter of its job-seconds (docs/performance.md).
  # Intervals in table1.csv show what 30 buys.
  episodes: 30
