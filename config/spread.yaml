# What one training run hides: FLYNN and EfficientNet, each trained three times (their own
# DAgger layouts, noise, sampling and initial weights), all runs evaluated on the same
# episodes. Table 1's caption then says how far the runs of one model differ, and table1.csv
# gives every cell's lowest and highest run (success_run_min, success_run_max) beside the
# interval of one run. Everything else is the default run's: run 0 trains and drives as the
# default run's FLYNN and EfficientNet do. A named run: it writes under results/runs/spread/
# and, after a default run, reads run 0 from there (flynn.variants):
#   snakemake --cores 2 --configfile config/spread.yaml
preset: spread
run: spread
dagger:
  models: [flynn, efficientnet]
  training_seeds: [0, 1, 2]
