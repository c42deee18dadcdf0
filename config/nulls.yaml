# Null wirings: the default run plus five draws of each null family, each draw trained and
# evaluated exactly as FLYNN (docs/nulls.md). A named run: nulls.csv, nulls.tex and
# figures/nulls.pdf under results/runs/nulls/ set FLYNN against each family's draws, and after a
# default run its wiring, training and evaluations are read from there (flynn.variants).
#   snakemake --cores 2 --configfile config/nulls.yaml
# Adding a draw (draws: 6) builds, trains and evaluates only the new draw, then the comparison.
preset: nulls
run: nulls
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
