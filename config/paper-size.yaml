# The paper preset at its own size, with only its counts cut, so that the whole DAG runs on a
# 2-core, 24 GB machine in about an hour and every job's memory, time and disk is measured at
# the size a cluster run meets:
#   .venv/bin/snakemake --cores 2 --configfile config/paper.yaml config/paper-size.yaml
# Kept from config/paper.yaml: every size and shape (139,255 neurons, chunks of 50 + 80 and
# 32 + 40 steps, 64 chunks x accumulation 2 per training step, hidden states every 10 steps,
# 10 PCA components, the learning rates). `flynn protocol --configfile config/paper.yaml
# config/paper-size.yaml` lists what differs: the counts below, the connectome source and the
# CNNs' initialisation.
preset: paper-size
connectome:
  # FlyWire cannot be downloaded here: the synthetic FAFB-format brain at FlyWire's size and
  # density (139,255 neurons, ~5.3 M pairs) with the authors' port populations (L neurons
  # 3 x 736 left / 3 x 770 right, JO 222, anterior head bristles 37 / 40; descending 1,303 is
  # v783's count already).
  source: synthetic
  synthetic:
    n_neurons: 139255
    mean_out_degree: 38.4
    eye_columns: [736, 770]
    jo_neurons: 222
    anterior_bristles: [37, 40]
models:
  vision:
    # torchvision's ImageNet files cannot be downloaded here; where they can (or lie in
    # results/raw/imagenet), delete this line to start the CNNs from them as the paper does.
    pretrained: random
dagger:
  # Two of the paper's four DAgger iterations: the expert's (beta 1) and the first with the
  # student in the loop (beta 0.5). One FLYNN training step of 128 chunks takes ~7 minutes on
  # one core here and the CNNs' paper micro-batch (~22 GB) trains alone on 24 GB: the whole DAG
  # took 48 minutes with two; four would take about 75 (extrapolated), too close to 90.
  iterations: 2
  episodes_per_iteration: 4
  shards: 2
  # One step of 128 chunks per iteration and model: the step's memory and time are the paper's.
  train_steps: 1
  validation_episodes: 2
evaluation:
  episodes: 2
  shards: 1
