# The paper's no-dropout control as a run of its own: EfficientNet and MobileNet trained exactly
# as in the default run but without camera dropout, beside the dropout CNNs and FLYNN on the
# same episodes (results/runs/controls/controls.csv and .tex; docs/evaluation.md).
#   snakemake --cores 2 --configfile config/controls.yaml
# A named run: it writes under results/runs/controls/ only, and reads the default run's wiring,
# training and evaluations of FLYNN and the two CNNs where the default run has made them with
# this run's job configuration (flynn.variants; the run's first lines say what it reads). So
# after the default run it trains and evaluates the two no-dropout CNNs alone (17 min 51 s on
# two cores at commit 1c0a9ad, docs/reference/runs/default-and-controls-1c0a9ad); from nothing
# it trains all five.
preset: controls
run: controls
dagger:
  models: [flynn, efficientnet, mobilenet, efficientnet-nodrop, mobilenet-nodrop]
evaluation:
  # Films of the no-dropout CNNs in the conditions the claim is about; the default run films
  # the others.
  film_conditions:
    flynn: []
    efficientnet: []
    mobilenet: []
    efficientnet-nodrop: [left_eye, blind]
    mobilenet-nodrop: [left_eye, blind]
