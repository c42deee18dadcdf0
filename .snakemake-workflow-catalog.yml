# What the Snakemake workflow catalog shows as this workflow's usage.
usage:
  mandatory-flags:
    desc: >-
      Run from a clone of this repository after `bash scripts/bootstrap.sh install`, which
      creates `.venv` with the pinned environment (environment.lock) and installs the
      `flynn` package the rules import. The only flag needed is the number of cores; the
      default run is offline (a synthetic connectome in FlyWire's formats). Presets are
      overlays on config.yaml, passed with --configfile (config/README.md); the paper's
      FlyWire data are downloaded, checksum-verified, with config/paper.yaml.
    flags: --cores 2
  software-stack-deployment:
    conda: true
    apptainer: false
    apptainer+conda: false
  report: true
