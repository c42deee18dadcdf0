# The software every rule runs with. The Quickstart runs rules in .venv (same pins); with
# `snakemake --sdm conda` Snakemake builds this environment from the same lock file instead.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../../environment.lock
      - -e ../..
