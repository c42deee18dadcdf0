# The default run with three independent training runs of every model (each its own DAgger
# layouts, noise, sampling and initial weights; all evaluated on the same episodes). Table 1
# then gives the mean over the runs with two-level bootstrap intervals, every run's rows are in
# results/table1_seeds.csv, and results/figures/aggregate.pdf compares the models over runs.
# Costs three times the default run's training and evaluation (about 2.5 h on two cores). A
# named run: it writes under results/runs/seeds/ and reads the default run's files where they
# are exactly its own (run 0's, after a default run):
#   snakemake --cores 2 --configfile config/seeds.yaml
preset: seeds
run: seeds
dagger:
  training_seeds: [0, 1, 2]
