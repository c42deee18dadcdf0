# Default run: offline laptop preset on the synthetic FAFB-format connectome (4,000 neurons).
# This file holds only what differs from the schema, workflow/schemas/config.schema.yaml, where
# every key has its type, default and description (docs/configuration.md lists them).
dagger:
  # Laptop budget (the paper: 500 episodes, 300 steps x 128 chunks per iteration, see
  # config/paper.yaml).
  episodes_per_iteration: 24
  # One budget for every model, as in the paper: 640 chunks per iteration (40 x 16 for the
  # wired models, 80 x 8 for the CNNs). The learning curves' rule picks it: the most models
  # within 15 points of the best on the checkerboard among the budgets whose default DAG is
  # estimated within 45 minutes on two cores (docs/training.md, the measured table).
  wired:
    train_steps: 40
    # In the arena with ghost obstacles 120 steps at lr 1e-3 took FLYNN (4,000 neurons) from
    # 0/8 to 7/8 held-out successes; 40 steps at the authors' 3e-4 (the paper states no rate)
    # stayed at 0-1/8.
    learning_rate: 0.001
  vision:
    train_steps: 80
    batch_chunks: 8
    # At the authors' 1e-4 such short training learns little.
    learning_rate: 0.001
evaluation:
  # The paper evaluates 300 episodes per condition (config/paper.yaml); 30 keep the default
  # DAG's evaluations to about a quarter of its job-seconds (docs/performance.md).
  # Intervals in table1.csv show what 30 buys.
  episodes: 30
