"""Named runs (flynn.variants): the results folder a run name gives, and when a named run may
read a default run's file as its own, on planted sidecars."""

import json
import subprocess
from pathlib import Path

import pytest

from flynn import config as config_module
from flynn import variants
from flynn.errors import FlynnError

from . import rule_params
from .conftest import REPO

CODE = {"src_flynn_sha256": "a" * 64, "environment_lock_sha256": "b" * 64}


def test_a_run_name_is_a_folder_of_its_own():
    assert variants.results_folder("") == "results"
    assert variants.results_folder("nodrop") == "results/runs/nodrop"
    with pytest.raises(ValueError, match=r"config key 'run': '\.\./x' is not a run name"):
        variants.results_folder("../x")


def _adapters_repo(folder: Path) -> tuple[Path, str]:
    """A git checkout with one rule adapter committed: (its folder, the commit)."""
    (folder / "workflow/scripts").mkdir(parents=True)
    (folder / "workflow/scripts/adapter.py").write_text("x = 1\n")

    def git(*args):
        return subprocess.run(
            ["git", "-C", str(folder), *args], capture_output=True, text=True, check=True
        ).stdout.strip()

    git("init", "-q")
    git("add", "-A")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "adapters")
    return folder, git("rev-parse", "HEAD")


def _made(path: Path, rule, config, wildcards, inputs, commit, **record):
    """``path`` with the sidecar of a job of ``rule`` under ``config``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"{rule} output\n")
    sidecar = {
        "rule": rule,
        "wildcards": wildcards,
        "params": _params_of(config)(rule, wildcards),
        "inputs": {str(p): "0" * 64 for p in inputs},
        "output_size": path.stat().st_size,
        "git": {"commit": commit, "dirty": False},
        **CODE,
        **record,
    }
    Path(f"{path}.prov.json").write_text(json.dumps(sidecar))


@pytest.fixture
def default_run(tmp_path, monkeypatch):
    """A default run's synthetic connection list and a merged evaluation made from it."""
    repo, commit = _adapters_repo(tmp_path / "checkout")
    monkeypatch.chdir(tmp_path)
    config = config_module.load(REPO / "config.yaml")
    raw = Path("results/raw/synthetic/connections.csv.gz")
    merged = Path("results/eval/flynn/seed0/checker.parquet")
    _made(raw, "make_synthetic", config, {}, [], commit)
    wildcards = {"model": "flynn", "training_seed": "0", "condition": "checker"}
    _made(merged, "merge_evaluation", config, wildcards, [raw], commit)
    return config, repo, raw, merged


def _params_of(config, **other_params):
    """What the rules give a job under ``config``, as the workflow's rule params would, with
    ``other_params`` besides the configuration."""

    def params_of(rule, wildcards):
        return {"config": rule_params.job_config(config, rule, wildcards), **other_params}

    return params_of


def _reuse(config, repo, **overrides):
    named = config_module.merge(config, {"run": "nodrop", **overrides})
    return variants.Reuse(params_of=_params_of(named), code=CODE, repo=repo)


def test_a_file_whose_whole_lineage_is_this_runs_jobs_is_reused(default_run):
    config, repo, raw, merged = default_run
    # The preset and the run's name are labels: they change no job's numbers.
    assert _reuse(config, repo, preset="controls").why_not(merged) is None
    assert _reuse(config, repo).all_reusable([merged, raw])


def test_a_changed_upstream_job_stops_the_reuse_of_what_was_made_from_it(default_run):
    config, repo, raw, merged = default_run
    # merge_evaluation reads no seed, but the connection list it comes from does.
    reason = _reuse(config, repo, seed=1).why_not(merged)
    assert reason == f"{raw}: this run configures rule make_synthetic otherwise"


def test_another_params_entry_or_a_rule_this_run_lacks_stops_the_reuse(default_run):
    config, repo, _, merged = default_run
    named = config_module.merge(config, {"run": "x"})
    strided = variants.Reuse(params_of=_params_of(named, state_stride=5), code=CODE, repo=repo)
    assert strided.why_not(merged) == (
        f"{merged}: this run gives rule merge_evaluation another state_stride"
    )

    def no_rules(rule, wildcards):
        raise AttributeError(rule)

    lacking = variants.Reuse(params_of=no_rules, code=CODE, repo=repo)
    assert lacking.why_not(merged) == f"{merged}: this run has no such job (merge_evaluation)"


def test_other_code_a_changed_file_or_a_missing_one_are_not_reused(default_run):
    config, repo, raw, merged = default_run
    other = variants.Reuse(
        params_of=_params_of(config_module.merge(config, {"run": "x"})),
        code={**CODE, "src_flynn_sha256": "c" * 64},
        repo=repo,
    )
    assert other.why_not(merged) == f"{merged}: made by other code (src_flynn_sha256)"
    raw.write_text("tampered, and longer than before\n")
    assert _reuse(config, repo).why_not(merged) == f"{raw}: changed since its job wrote it"
    assert _reuse(config, repo).why_not("results/eval/none.parquet") == (
        "results/eval/none.parquet: not built by the default run"
    )


def test_a_rule_adapter_changed_since_the_files_commit_stops_the_reuse(default_run):
    config, repo, _, merged = default_run
    (repo / "workflow/scripts/adapter.py").write_text("x = 2\n")
    reason = _reuse(config, repo).why_not(merged)
    assert reason.endswith("the rule adapters changed since the commit that made it")


def test_a_named_runs_jobs_carry_its_name_and_the_default_runs_none():
    config = config_module.load(REPO / "config.yaml")
    assert "run" not in rule_params.job_config(config, "make_table1")
    named = config_module.merge(config, {"run": "nodrop"})
    for rule, wildcards in (
        ("make_table1", {}),
        ("train_dagger", {"model": "flynn", "training_seed": 0}),
        ("evaluate_policy", {"model": "mobilenet", "training_seed": 1}),
    ):
        own = rule_params.job_config(named, rule, wildcards)
        assert own["run"] == "nodrop", rule
        assert variants.without_labels(own) == variants.without_labels(
            rule_params.job_config(config, rule, wildcards)
        )


def test_a_folder_holds_one_presets_files_and_a_run_of_another_is_refused(tmp_path):
    results = tmp_path / "results"
    tiny, spread = str(REPO / "config/tiny.yaml"), str(REPO / "config/spread.yaml")
    variants.check_folder(results, {"preset": "spread"}, [spread])  # no stamp yet: any preset
    variants.stamp_folder(results, {"preset": "tiny", "run": ""}, [tiny])
    variants.check_folder(results, {"preset": "tiny"}, [tiny])
    # An overlay that names no preset (a user's changed keys) is the same preset.
    keys = tmp_path / "mine.yaml"
    keys.write_text("seed: 3\n")
    variants.check_folder(results, {"preset": "tiny"}, [tiny, str(keys)])
    with pytest.raises(FlynnError) as refused:
        variants.check_folder(results, {"preset": "spread"}, [spread])
    text = str(refused.value)
    assert text.startswith(
        f"{results}: holds the files of preset tiny ({tiny}; "
        f"{results / 'provenance/run.json'}), not of this run's preset spread: give "
        "this run a folder of its own (--config run=NAME writes under results/runs/NAME"
    )
    assert "\n" not in text
    # The tiny preset's spread and the default's spread are two configurations too.
    variants.stamp_folder(results, {"preset": "spread", "run": "spread"}, [tiny, spread])
    with pytest.raises(FlynnError, match="preset tiny \\+ spread"):
        variants.check_folder(results, {"preset": "spread"}, [spread])
    assert json.loads(variants.folder_stamp(results).read_text())["configfiles"] == [tiny, spread]


def test_the_rebuild_hint_carries_the_runs_own_configfile_options(tmp_path):
    from flynn import io

    results = tmp_path / "results"
    checkpoint = results / "models/flynn/seed0/iter2/checkpoint.pt"
    checkpoint.parent.mkdir(parents=True)
    checkpoint.write_bytes(b"half")
    (results / "models/flynn/seed0/iter2/checkpoint.pt.prov.json").write_text(
        '{"rule": "train_dagger"}'
    )
    variants.stamp_folder(
        results, {"preset": "tiny", "run": "mine"}, ["config/tiny.yaml", "/home/me/more.yaml"]
    )
    assert io.rebuild_hint(checkpoint) == (
        f"rule train_dagger made it; rebuild it with: snakemake --cores 2 --force {checkpoint} "
        "--configfile config/tiny.yaml /home/me/more.yaml --config run=mine"
    )
    variants.stamp_folder(results, {"preset": "default"}, [])
    assert io.rebuild_hint(checkpoint).endswith(f"--force {checkpoint}")
