"""End to end: the Snakemake DAG on the tiny preset, config errors, FlyWire offline/online."""

import json
import re
import subprocess
import sys

import pandas as pd
import pytest
import yaml
from mlflow.tracking import MlflowClient

from flynn.audit import audit, describe_break
from flynn.io import sha256_file
from flynn.provenance import sidecar_path

from .conftest import REPO

pytestmark = pytest.mark.slow

FLY = ("neurons.parquet", "weights.npz", "ports.parquet", "stats.json")
CONNECTOME_TARGET = "results/connectome/smallworld/stats.json"
REWIRED_TARGET = "results/connectome/rewired/stats.json"


def snakemake(workdir, *flags, targets=(), configs=(), timeout=900):
    """Run the DAG on the tiny preset (plus ``configs``, which win) in ``workdir``.

    Targets come before --configfile: that option takes several values and would swallow them.
    """
    command = [
        sys.executable,
        "-m",
        "snakemake",
        "-s",
        str(REPO / "Snakefile"),
        "-d",
        str(workdir),
        "--cores",
        "2",
        *flags,
        *targets,
        "--configfile",
        str(REPO / "config/tiny.yaml"),
        *map(str, configs),
    ]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


def flynn_rerun(workdir, model, *flags, configs=(), timeout=900):
    """`flynn rerun MODEL` on the tiny preset (plus ``configs``) in ``workdir``."""
    command = [
        sys.executable,
        "-m",
        "flynn.cli",
        "rerun",
        model,
        "-s",
        str(REPO / "Snakefile"),
        "-d",
        str(workdir),
        *flags,
        "--configfile",
        str(REPO / "config/tiny.yaml"),
        *map(str, configs),
    ]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


def test_tiny_dag_builds_the_three_wirings_with_provenance(tmp_path):
    done = snakemake(tmp_path, targets=[CONNECTOME_TARGET, REWIRED_TARGET])
    assert done.returncode == 0, done.stderr[-3000:]
    fly = tmp_path / "results/connectome/fly"
    stats = json.loads((fly / "stats.json").read_text())
    assert stats["neurons"] == 1500 and stats["synthetic"] is True
    for name in FLY:
        record = json.loads(sidecar_path(fly / name).read_text())
        assert record["rule"] == "prepare_connectome" and record["preset"] == "tiny"
        assert record["output_sha256"] == sha256_file(fly / name)
        for path, digest in record["inputs"].items():
            assert digest == sha256_file(tmp_path / path)
    raw = json.loads(
        sidecar_path(tmp_path / "results/raw/synthetic/connections.csv.gz").read_text()
    )
    assert raw["rule"] == "make_synthetic" and raw["seeds"]["seed"] == 0
    log = (tmp_path / "results/logs/prepare_connectome.log").read_text()
    assert "pairs with >= 5 synapses" in log and "spectral radius" in log
    assert (tmp_path / "results/benchmarks/prepare_connectome.tsv").is_file()
    rewired = json.loads((tmp_path / REWIRED_TARGET).read_text())
    assert rewired["rewiring"]["in_degree_identical"]
    assert rewired["populations"] == stats["populations"]
    assert json.loads(sidecar_path(tmp_path / REWIRED_TARGET).read_text())["rule"] == (
        "make_rewired"
    )
    log = (tmp_path / "results/logs/make_rewired.log").read_text()
    assert "swaps proposed (100 %)" in log and "ETA" in log
    again = snakemake(tmp_path, targets=[CONNECTOME_TARGET, REWIRED_TARGET])
    assert again.returncode == 0 and "Nothing to be done" in again.stdout + again.stderr
    # A job's params are its configuration: graph_metrics (read by the three wirings, once
    # missing from prepare_connectome's params) plans exactly those jobs; an analysis key none.
    for overlay, planned in (
        (
            {"connectome": {"graph_metrics": {"path_sources": 7}}},
            {"prepare_connectome", "make_smallworld", "make_rewired"},
        ),
        ({"connectome": {"rewired": {"swaps_per_edge": 2}}}, {"make_rewired"}),
        ({"analysis": {"components": 5}}, set()),
    ):
        path = tmp_path / "overlay.yaml"
        path.write_text(yaml.safe_dump(overlay))
        # --rerun-triggers takes several values: the next option ends them, not the target.
        dry = snakemake(
            tmp_path,
            "--rerun-triggers",
            "params",
            "-n",
            targets=[CONNECTOME_TARGET, REWIRED_TARGET],
            configs=[path],
        )
        assert dry.returncode == 0, dry.stderr[-3000:]
        jobs = set(re.findall(r"^rule (\w+):", dry.stdout + dry.stderr, flags=re.MULTILINE))
        assert jobs == planned, (overlay, jobs)


def test_a_bad_config_key_fails_before_any_job(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"connectome": {"synthetic": {"n_neuron": 900}}}))
    done = snakemake(tmp_path, targets=[CONNECTOME_TARGET], configs=[bad])
    assert done.returncode != 0
    assert "config key 'connectome.synthetic.n_neuron': unknown key" in done.stderr
    assert not (tmp_path / "results").exists()


def test_flywire_offline_fails_at_once_with_a_hint(tmp_path, closed_port_url):
    override = tmp_path / "offline.yaml"
    override.write_text(
        yaml.safe_dump(
            {"connectome": {"source": "flywire", "flywire": {"base_url": closed_port_url}}}
        )
    )
    done = snakemake(tmp_path, targets=[CONNECTOME_TARGET], configs=[override], timeout=120)
    assert done.returncode != 0
    assert "connectome.source: synthetic" in done.stderr
    # Snakemake stops at the first failed download; whichever ran logged the reason.
    logs = [p.read_text() for p in (tmp_path / "results/logs/download_flywire").glob("*.log")]
    assert logs and all(f"cannot reach {closed_port_url}" in log for log in logs)
    assert not list((tmp_path / "results/raw").rglob("*.csv.gz"))


@pytest.mark.parametrize("connections_file", ["connections.csv.gz", "connections_princeton.csv.gz"])
def test_flywire_source_downloads_verifies_and_prepares(tmp_path, http_server, connections_file):
    from flynn.config import SyntheticConfig
    from flynn.connectome import synthetic

    base_url, state = http_server
    served = tmp_path / "served"
    synthetic.generate(SyntheticConfig(1500, 16.0, 5, 3), served, log=lambda _: None)
    # Both Codex edge lists have the same header; serve the same rows under either name.
    files = {
        (connections_file if name == "connections.csv.gz" else name): served / name
        for name in synthetic.FILE_NAMES
    }
    for name, path in files.items():
        state.files[name] = path.read_bytes()
    pins = {name: sha256_file(files[name]) for name in (connections_file, "classification.csv.gz")}
    flywire = {
        "base_url": base_url,
        "sha256": pins,
        "connections_file": connections_file,
        # 1,500 neurons are far from the paper's 5.3 M connections.
        "allow_count_mismatch": True,
    }
    override = tmp_path / "flywire.yaml"
    override.write_text(yaml.safe_dump({"connectome": {"source": "flywire", "flywire": flywire}}))
    work = tmp_path / "work"
    done = snakemake(work, targets=[CONNECTOME_TARGET], configs=[override])
    assert done.returncode == 0, done.stderr[-3000:]
    raw = work / "results/raw/flywire"
    for name, path in files.items():
        assert sha256_file(raw / name) == sha256_file(path)
    # Unpinned files have their first hash recorded; pinned ones do not.
    assert (raw / "column_assignment.csv.gz.sha256").read_text().split()[0] == sha256_file(
        served / "column_assignment.csv.gz"
    )
    assert not (raw / f"{connections_file}.sha256").exists()
    stats = json.loads((work / "results/connectome/fly/stats.json").read_text())
    assert stats["source"] == "flywire" and stats["paper_comparison"]["neurons"]["paper"] == 139255
    # The same rule for either file: pair totals >= 5 synapses over the neuropils.
    assert stats["connections_file"] == connections_file
    assert (
        stats["connections"]
        == json.loads((served / "metadata.json").read_text())["connected_pairs"]
    )
    log = (work / "results/logs/prepare_connectome.log").read_text()
    assert f"vs the paper's 5342445 (difference {stats['connections'] - 5342445:+})" in log


def _hashes(folder):
    return {
        str(p.relative_to(folder)): (sha256_file(p), p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_dagger_branches_resume_and_rerun_alone(tmp_path):
    override = tmp_path / "two.yaml"
    override.write_text(
        yaml.safe_dump({"dagger": {"models": ["flynn", "mobilenet"], "train_steps": 2}})
    )
    done = snakemake(tmp_path, configs=[override])
    assert done.returncode == 0, done.stderr[-3000:]
    models = tmp_path / "results/models"
    for model in ("flynn", "mobilenet"):
        for name in (
            "checkpoint.pt",
            "train_log.parquet",
            "validation.json",
            "data/shard0.parquet",
        ):
            assert (models / model / "seed0/iter2" / name).is_file()
            assert sidecar_path(models / model / "seed0/iter2" / name).is_file()
    mobilenet = _hashes(models / "mobilenet")
    flynn_iter1 = _hashes(models / "flynn/seed0/iter1")
    # The tiny preset trains two independent runs of each model; Table 1 averages them.
    assert (models / "flynn/seed1/iter2/checkpoint.pt").is_file()
    per_run = pd.read_csv(tmp_path / "results/table1_seeds.csv")
    assert sorted(per_run["training_seed"].unique()) == [0, 1]
    table = pd.read_csv(tmp_path / "results/table1.csv")
    assert set(table["runs"]) == {2} and len(per_run) == 2 * len(table)
    assert "mcnemar_p_holm" in table
    assert (tmp_path / "results/analysis/flynn/seed1/pca.json").is_file()

    # MLflow: one run per training and evaluation job, none lost with two jobs at a time.
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'results/mlflow.db'}")
    (experiment,) = [e for e in client.search_experiments() if e.name.startswith("flynn/tiny/")]
    runs = client.search_runs([experiment.experiment_id], max_results=5000)
    trained = len(list(models.glob("*/seed*/iter*/checkpoint.pt")))
    evaluated = len(list((tmp_path / "results/eval").glob("*/seed*/*/shard*.states.npy")))
    assert len(runs) == trained + evaluated
    by_rule = {}
    for run in runs:
        by_rule.setdefault(run.data.tags["flynn.rule"], []).append(run)
    assert len(by_rule["train_dagger"]) == trained and trained == 8
    first = by_rule["train_dagger"][0]
    tags = first.data.tags
    train_log = models / tags["flynn.model"] / f"seed{tags['flynn.training_seed']}"
    steps = pd.read_parquet(train_log / f"iter{tags['flynn.iteration']}/train_log.parquet")
    history = client.get_metric_history(first.info.run_id, "loss")
    logged = sorted((m.step, m.value) for m in history)
    assert [step for step, _ in logged] == list(steps["step"])
    assert [value for _, value in logged] == pytest.approx(list(steps["loss"]))
    assert first.data.tags["flynn.preset"] == "tiny" and "flynn.commit" in first.data.tags
    assert {"success_rate", "spl_mean"} <= set(by_rule["evaluate_policy"][0].data.metrics)
    manifest_tracking = json.loads((tmp_path / "results/provenance/manifest.json").read_text())[
        "tracking"
    ]
    assert manifest_tracking == {
        "jobs": len(runs),
        "recorded": len(runs),
        "failures": 0,
        "experiments": [experiment.name],
    }
    # Tracking off: nothing to rerun, and a re-evaluated shard gives the same Table 1 bytes.
    off = tmp_path / "tracking_off.yaml"
    off.write_text(
        yaml.safe_dump({**yaml.safe_load(override.read_text()), "tracking": {"enabled": False}})
    )
    plan = snakemake(tmp_path, "-n", configs=[off])
    assert "Nothing to be done" in plan.stdout + plan.stderr, plan.stdout[-2000:]
    table_bytes = (tmp_path / "results/table1.csv").read_bytes()
    shard = "results/eval/flynn/seed0/checker/shard0.parquet"
    again = snakemake(tmp_path, "--forcerun", shard, configs=[off])
    assert again.returncode == 0, again.stderr[-3000:]
    assert (tmp_path / "results/table1.csv").read_bytes() == table_bytes
    assert len(client.search_runs([experiment.experiment_id], max_results=5000)) == len(runs)

    # The audit walks Table 1 back to the raw connectome files; a tampered intermediate is
    # named, and restoring it makes the audit pass again.
    report = audit("results/table1.tex", tmp_path)
    assert report.ok, describe_break(report)
    assert "results/raw/synthetic/connections.csv.gz" in report.order
    assert "results/models/mobilenet/seed0/iter1/data/shard0.parquet" in report.order
    manifest = json.loads((tmp_path / "results/provenance/manifest.json").read_text())
    assert "results/table1.tex" in manifest["files"]
    assert "results/figures/pca_kde.pdf" in manifest["files"]
    tampered = tmp_path / "results/eval/mobilenet/seed0/checker.parquet"
    original = tampered.read_bytes()
    tampered.write_bytes(original + b"tampered")
    report = audit("results/table1.tex", tmp_path)
    assert not report.ok
    assert describe_break(report).startswith(
        "results/eval/mobilenet/seed0/checker.parquet: changed"
    )
    tampered.write_bytes(original)
    assert audit("results/table1.tex", tmp_path).ok

    # A train job killed mid-way leaves no output (Snakemake removes it): only that job reruns.
    (models / "flynn/seed0/iter2/checkpoint.pt").unlink()
    plan = snakemake(tmp_path, "-n", "--quiet", "rules", configs=[override])
    assert "train_dagger" in plan.stdout and "collect_dagger" not in plan.stdout, plan.stdout
    assert snakemake(tmp_path, configs=[override]).returncode == 0
    assert _hashes(models / "flynn/seed0/iter1") == flynn_iter1

    # Retraining and re-evaluating FLYNN alone (the README's `flynn rerun`) leaves the other
    # models' training and evaluation files untouched; interrupted, it goes on where it stopped.
    evaluation = tmp_path / "results/eval"
    mobilenet_eval = _hashes(evaluation / "mobilenet")
    table = (tmp_path / "results/table1.tex").stat().st_mtime_ns
    flynn_checkpoint = (models / "flynn/seed0/iter2/checkpoint.pt").stat().st_mtime_ns
    flynn_eval = (evaluation / "flynn/seed0/blind.parquet").stat().st_mtime_ns
    marker = tmp_path / "results/.rerun/flynn.started"
    # Stopped before evaluation (as a kill during evaluation would): not done, says so.
    stopped = flynn_rerun(tmp_path, "flynn", "--omit-from", "evaluate_policy", configs=[override])
    assert stopped.returncode == 1, stopped.stdout[-3000:] + stopped.stderr[-3000:]
    assert "were not remade" in stopped.stdout and "run flynn rerun flynn again" in stopped.stdout
    assert marker.is_file()
    retrained = (models / "flynn/seed0/iter2/checkpoint.pt").stat().st_mtime_ns
    assert retrained > flynn_checkpoint
    assert (evaluation / "flynn/seed0/blind.parquet").stat().st_mtime_ns == flynn_eval
    done = flynn_rerun(tmp_path, "flynn", configs=[override])
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "audits clean" in done.stdout and not marker.exists()
    assert (
        models / "flynn/seed0/iter2/checkpoint.pt"
    ).stat().st_mtime_ns == retrained  # not redone
    assert (evaluation / "flynn/seed0/blind.parquet").stat().st_mtime_ns > flynn_eval
    assert _hashes(models / "mobilenet") == mobilenet
    assert _hashes(evaluation / "mobilenet") == mobilenet_eval
    assert (tmp_path / "results/table1.tex").stat().st_mtime_ns > table

    # One training run alone: `flynn rerun flynn --training-seed 1` leaves run 0 as it was.
    run0 = _hashes(models / "flynn/seed0")
    done = flynn_rerun(tmp_path, "flynn", "--training-seed", "1", configs=[override])
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "rerun flynn --training-seed 1: branch remade" in done.stdout
    assert _hashes(models / "flynn/seed0") == run0

    # A change in the connectome models' training section plans connectome jobs only.
    changed = tmp_path / "changed.yaml"
    changed.write_text(
        yaml.safe_dump(
            {
                "dagger": {
                    "models": ["flynn", "mobilenet"],
                    "train_steps": 2,
                    "connectome": {"learning_rate": 0.001},
                }
            }
        )
    )
    plan = snakemake(tmp_path, "-n", configs=[changed])
    assert "model=flynn" in plan.stdout and "model=mobilenet" not in plan.stdout


def test_imagenet_weights_are_fetched_before_the_cnns_start_and_checked(tmp_path, http_server):
    base, state = http_server
    overlay = tmp_path / "imagenet.yaml"
    overlay.write_text(
        yaml.safe_dump(
            {
                "models": {"vision": {"pretrained": "imagenet", "imagenet_base_url": base}},
                "dagger": {"models": ["flynn", "mobilenet"]},
            }
        )
    )
    plan = snakemake(tmp_path, "-n", "--quiet", "rules", configs=[overlay])
    assert plan.returncode == 0, plan.stderr[-3000:]
    assert "download_imagenet_weights" in plan.stdout
    target = "results/raw/imagenet/mobilenet_v3_large-5c1a4163.pth"
    assert target in snakemake(tmp_path, "-n", configs=[overlay]).stdout
    # The server's file is not torchvision's: the job fails, keeping nothing, recording nothing.
    state.files["mobilenet_v3_large-5c1a4163.pth"] = b"not a state dict"
    done = snakemake(tmp_path, targets=[target], configs=[overlay])
    assert done.returncode != 0, done.stderr[-3000:]
    assert "does not start with 5c1a4163" in done.stderr, done.stderr[-1500:]
    log = tmp_path / "results/logs/download_imagenet_weights/mobilenet_v3_large-5c1a4163.log"
    assert "does not start with 5c1a4163" in log.read_text()
    assert not (tmp_path / target).exists()
    assert not (tmp_path / (target + ".sha256")).exists()
