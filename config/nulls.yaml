# Null wirings: the default run plus five draws of each null family, each draw trained and
# evaluated exactly as FLYNN (docs/nulls.md). Table 1 is the default's; results/nulls.csv,
# results/nulls.tex and results/figures/nulls.pdf set FLYNN against each family's draws.
#   snakemake --cores 2 --configfile config/nulls.yaml
# Adding a draw (draws: 6) builds, trains and evaluates only the new draw, then the comparison.
preset: nulls
connectome:
  nulls:
    - family: rewired
      draws: 5
      seed: 0
    - family: weight_shuffle
      draws: 5
      seed: 0
    - family: smallworld
      draws: 5
      seed: 0
