# Shared by the rule files (validated config, wildcard constraints, path helpers).
import os
import re
from pathlib import Path

import flynn.config
from flynn.connectome.flywire import required_files

# Fails before any job runs, with one line naming the bad key.
try:
    _resolved = flynn.config.resolve(
        config,
        flynn.config.load_schema(
            Path(workflow.main_snakefile).parent / flynn.config.SCHEMA_RELATIVE_PATH
        ),
    )
except flynn.config.ConfigError as error:
    raise WorkflowError(f"invalid configuration: {error}") from None
config.clear()
config.update(_resolved)

RESULTS = "results"
CONNECTOME = config["connectome"]
ENV = "../envs/flynn.yaml"
FLYWIRE_FILES = required_files(CONNECTOME["flywire"]["connections_file"])


wildcard_constraints:
    wiring="fly|smallworld",
    fafb_file="|".join(re.escape(name) for name in FLYWIRE_FILES),


def raw_fafb(name):
    """Path of one FAFB-format input file for the configured connectome source."""
    return f"{RESULTS}/raw/{CONNECTOME['source']}/{name}"


def log_path(rule_name, *parts):
    """results/logs/<rule>/<parts>.log"""
    return os.path.join(RESULTS, "logs", rule_name, *parts) + ".log"


def benchmark_path(rule_name, *parts):
    """results/benchmarks/<rule>/<parts>.tsv"""
    return os.path.join(RESULTS, "benchmarks", rule_name, *parts) + ".tsv"
