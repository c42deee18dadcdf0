"""End to end: config errors, FlyWire offline/online, ImageNet weights, and reruns and the
audit on a copy of the session's shared tiny run (tests/conftest.py)."""

import json
import os
import re
import subprocess
import sys

import pandas as pd
import pytest
import yaml
from mlflow.tracking import MlflowClient

from flynn.io import sha256_file
from flynn.provenance.audit import audit, describe_break

from .conftest import REPO, copy_of_tiny_run
from .conftest import tiny_snakemake as snakemake

pytestmark = pytest.mark.slow

# The fly wiring alone: the controls built from it are the shared run's to check.
CONNECTOME_TARGET = "results/connectome/fly/stats.json"


def flynn_rerun(workdir, model, *flags, configs=(), timeout=900):
    """`flynn rerun MODEL` on the tiny preset (plus ``configs``) in ``workdir``."""
    command = [
        sys.executable,
        "-m",
        "flynn.cli",
        "rerun",
        model,
        "-s",
        str(REPO / "workflow" / "Snakefile"),
        "-d",
        str(workdir),
        *flags,
        "--configfile",
        str(REPO / "config/tiny.yaml"),
        *map(str, configs),
    ]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize(
    ("overlay", "message"),
    [
        (
            {"connectome": {"synthetic": {"n_neuron": 900}}},
            "config key 'connectome.synthetic.n_neuron': unknown key",
        ),
        (
            {"dagger": {"models": ["flynn", "flynn", "mobilenet"]}},
            "config key 'dagger.models': \"flynn\" is listed more than once",
        ),
    ],
)
def test_a_bad_config_key_fails_before_any_job(tmp_path, overlay, message):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(overlay))
    done = snakemake(tmp_path, targets=[CONNECTOME_TARGET], configs=[bad])
    assert done.returncode != 0
    assert message in done.stderr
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


def test_the_audit_names_a_tampered_intermediate(tiny_run, tmp_path):
    work = copy_of_tiny_run(tiny_run, tmp_path)
    # The audit walks Table 1 back to the raw connectome files.
    report = audit("results/table1.tex", work)
    assert report.ok, describe_break(report)
    assert "results/raw/synthetic/connections.csv.gz" in report.order
    assert "results/models/mobilenet/seed0/iter1/data/shard0.parquet" in report.order
    manifest = json.loads((work / "results/provenance/manifest.json").read_text())
    assert "results/table1.tex" in manifest["files"]
    assert "results/figures/pca_kde.pdf" in manifest["files"]
    tampered = work / "results/eval/mobilenet/seed0/checker.parquet"
    original = tampered.read_bytes()
    tampered.write_bytes(original + b"tampered")
    report = audit("results/table1.tex", work)
    assert not report.ok
    assert describe_break(report).startswith(
        "results/eval/mobilenet/seed0/checker.parquet: changed"
    )
    tampered.write_bytes(original)
    assert audit("results/table1.tex", work).ok


def test_a_broken_checkpoint_is_one_line_and_the_shard_its_job_lost_is_rebuilt(tiny_run, tmp_path):
    work = copy_of_tiny_run(tiny_run, tmp_path)
    checkpoint = work / "results/models/flynn/seed0/iter2/checkpoint.pt"
    shard = "results/eval/flynn/seed0/checker/shard0.parquet"
    intact, times = checkpoint.read_bytes(), checkpoint.stat()
    checkpoint.write_bytes(intact[: len(intact) // 2])
    # A forced re-evaluation reads the truncated checkpoint: one line, in the log too.
    done = snakemake(work, "--force", targets=[shard])
    assert done.returncode != 0
    start = (
        "flynn error: results/models/flynn/seed0/iter2/checkpoint.pt: not a readable checkpoint "
        "(a torch archive with a state_dict) (RuntimeError: PytorchStreamReader failed reading "
        "zip archive: failed finding central directory"
    )
    # The command as pasted: the run's own --configfile options, from the folder's stamp.
    end = (
        "); rule train_dagger made it; rebuild it with: snakemake --cores 2 --force "
        f"results/models/flynn/seed0/iter2/checkpoint.pt --configfile {REPO / 'config/tiny.yaml'}"
    )
    (line,) = [line for line in done.stderr.splitlines() if line.startswith(start)]
    assert line.endswith(end)
    log = (work / "results/logs/evaluate_policy/flynn/seed0/checker/shard0.log").read_text()
    assert line.removeprefix("flynn error: ") in log
    # Snakemake removed the failed job's outputs, the shard among them. With the checkpoint
    # back as it was, a plain run plans that shard again, and what was made from it.
    assert not (work / shard).exists()
    checkpoint.write_bytes(intact)
    os.utime(checkpoint, ns=(times.st_atime_ns, times.st_mtime_ns))
    plan = snakemake(work, "-n", "--quiet", "rules")
    assert plan.returncode == 0, plan.stderr[-3000:]
    planned = dict(re.findall(r"^(\w+)\s+(\d+)$", plan.stdout + plan.stderr, re.MULTILINE))
    assert planned["evaluate_policy"] == "1" and planned["merge_evaluation"] == "1"
    assert "train_dagger" not in planned and "collect_dagger" not in planned
    done = snakemake(work)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (work / shard).is_file()
    report = audit("results/table1.tex", work)
    assert report.ok, describe_break(report)
    assert shard in report.order


def test_one_training_run_reruns_alone_and_resumes(tiny_run, tmp_path):
    work = copy_of_tiny_run(tiny_run, tmp_path / "work")
    models, evaluation = work / "results/models", work / "results/eval"
    run0, run1 = models / "flynn/seed0", models / "flynn/seed1"
    untouched = {
        "flynn run 0": _hashes(run0),
        "flynn run 0 evaluation": _hashes(evaluation / "flynn/seed0"),
        "mobilenet": _hashes(models / "mobilenet"),
        "mobilenet evaluation": _hashes(evaluation / "mobilenet"),
    }
    iter1 = _hashes(run1 / "iter1")
    # A train job killed mid-way leaves no output (Snakemake removes it): only that job and
    # what follows from it are planned, no collection.
    (run1 / "iter2/checkpoint.pt").unlink()
    plan = snakemake(work, "-n", "--quiet", "rules")
    assert "train_dagger" in plan.stdout and "collect_dagger" not in plan.stdout, plan.stdout
    assert _hashes(run1 / "iter1") == iter1

    # Retraining one run (the README's `flynn rerun flynn --training-seed 1`), stopped before
    # evaluation as a kill there would: not done, and says so.
    table = (work / "results/table1.tex").stat().st_mtime_ns
    blind = evaluation / "flynn/seed1/blind.parquet"
    evaluated = blind.stat().st_mtime_ns
    marker = work / "results/.rerun/flynn.seed1.started"
    stopped = flynn_rerun(work, "flynn", "--training-seed", "1", "--omit-from", "evaluate_policy")
    assert stopped.returncode == 1, stopped.stdout[-3000:] + stopped.stderr[-3000:]
    assert "were not remade" in stopped.stdout and "run flynn rerun flynn" in stopped.stdout
    assert [p.name for p in (work / "results/.rerun").iterdir()] == [marker.name]
    retrained = (run1 / "iter2/checkpoint.pt").stat().st_mtime_ns
    assert (run1 / "iter1/checkpoint.pt").stat().st_mtime_ns > blind.stat().st_mtime_ns
    assert blind.stat().st_mtime_ns == evaluated
    # Run again, it goes on where it stopped: the evaluation, not the training again.
    done = flynn_rerun(work, "flynn", "--training-seed", "1")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "rerun flynn --training-seed 1: branch remade" in done.stdout
    assert "audits clean" in done.stdout and not marker.exists()
    assert (run1 / "iter2/checkpoint.pt").stat().st_mtime_ns == retrained
    assert blind.stat().st_mtime_ns > evaluated
    assert (work / "results/table1.tex").stat().st_mtime_ns > table
    assert {
        "flynn run 0": _hashes(run0),
        "flynn run 0 evaluation": _hashes(evaluation / "flynn/seed0"),
        "mobilenet": _hashes(models / "mobilenet"),
        "mobilenet evaluation": _hashes(evaluation / "mobilenet"),
    } == untouched


def test_tracking_is_no_part_of_a_jobs_configuration(tiny_run, tmp_path):
    work = copy_of_tiny_run(tiny_run, tmp_path / "work")
    client = MlflowClient(tracking_uri=f"sqlite:///{work / 'results/mlflow.db'}")
    (experiment,) = [e for e in client.search_experiments() if e.name.startswith("flynn/tiny/")]
    runs = len(client.search_runs([experiment.experiment_id], max_results=5000))
    # Tracking off: nothing to rerun, and a re-evaluated shard gives the same Table 1 bytes
    # and no MLflow run.
    off = tmp_path / "tracking_off.yaml"
    off.write_text(yaml.safe_dump({"tracking": {"enabled": False}}))
    plan = snakemake(work, "-n", configs=[off])
    assert "Nothing to be done" in plan.stdout + plan.stderr, plan.stdout[-2000:]
    table_bytes = (work / "results/table1.csv").read_bytes()
    shard = "results/eval/flynn/seed0/checker/shard0.parquet"
    again = snakemake(work, "--forcerun", shard, configs=[off])
    assert again.returncode == 0, again.stderr[-3000:]
    assert "evaluate_policy" in again.stdout + again.stderr
    assert (work / "results/table1.csv").read_bytes() == table_bytes
    assert len(client.search_runs([experiment.experiment_id], max_results=5000)) == runs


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


def _planned(plan_output):
    """(rule, model) of every job a dry run plans (model "" for a job without one)."""
    jobs = set()
    for block in ("\n" + plan_output).split("\nrule ")[1:]:
        rule = block.split(":", 1)[0].strip()
        model = re.search(r"wildcards:.*\bmodel=([\w-]+)", block)
        jobs.add((rule, model.group(1) if model else ""))
    return jobs


CHAIN_RULES = {"make_synthetic", "prepare_connectome", "collect_dagger", "train_dagger"}
CHAIN_RULES |= {"evaluate_policy", "merge_evaluation"}


def test_a_named_run_reads_the_default_runs_files_and_changes_none_of_them(tiny_run, tmp_path):
    work = copy_of_tiny_run(tiny_run, tmp_path / "work")
    default = work / "results"
    before = _hashes(default)
    # The same configuration under a name: every wiring, training and evaluation is read
    # from the default run; only the tables, figures and analyses are the run's own.
    same = tmp_path / "same.yaml"
    same.write_text(yaml.safe_dump({"run": "same"}))
    plan = snakemake(work, "-n", configs=[same])
    assert plan.returncode == 0, plan.stderr[-3000:]
    assert "run same: models of flynn/seed1: read from the default run" in plan.stderr
    assert "made in this run" not in plan.stderr
    assert not {rule for rule, _ in _planned(plan.stdout)} & CHAIN_RULES
    made = snakemake(work, targets=["results/runs/same/table1.csv"], configs=[same])
    assert made.returncode == 0, made.stderr[-3000:]
    assert (default / "runs/same/table1.csv").read_bytes() == (default / "table1.csv").read_bytes()
    # A change to the CNNs' training: their chains are the run's own, the rest still read.
    cnn = tmp_path / "cnn.yaml"
    cnn.write_text(yaml.safe_dump({"run": "cnn", "dagger": {"vision": {"learning_rate": 2e-4}}}))
    plan = snakemake(work, "-n", configs=[cnn])
    assert plan.returncode == 0, plan.stderr[-3000:]
    trained = {model for rule, model in _planned(plan.stdout) if rule == "train_dagger"}
    assert trained == {"efficientnet", "mobilenet"}
    assert "run cnn: models of efficientnet/seed0: made in this run (results/models/" in (
        plan.stderr
    )
    # The no-dropout control as a user runs it: the tiny preset plus config/controls.yaml.
    targets = ["results/runs/controls/controls.csv", "results/runs/controls/paper_claims.csv"]
    plan = snakemake(work, "-n", targets=targets, configs=[REPO / "config/controls.yaml"])
    assert plan.returncode == 0, plan.stderr[-3000:]
    trained = {model for rule, model in _planned(plan.stdout) if rule == "train_dagger"}
    assert trained == {"efficientnet-nodrop", "mobilenet-nodrop"}
    controls = snakemake(work, targets=targets, configs=[REPO / "config/controls.yaml"])
    assert controls.returncode == 0, controls.stderr[-3000:]
    table = pd.read_csv(default / "runs/controls/controls.csv", keep_default_na=False)
    variants = table[table["base_model"] != ""]
    assert set(variants["model"]) == {"efficientnet-nodrop", "mobilenet-nodrop"}
    assert set(variants["condition"]) == {"checker", "left_eye", "right_eye", "blind"}
    assert (variants["mcnemar_p"].astype(float) <= 1).all()
    claims = pd.read_csv(default / "runs/controls/paper_claims.csv")
    assert list(claims["claim"]) == ["ood", "one_eye", "blind", "internal_states"]
    assert "no dropout" in claims.set_index("claim").loc["one_eye", "detail"]
    # Nothing of the default run changed, and each run's Table 1 traces back to its raw data,
    # across the two folders for the named one.
    after = {k: v for k, v in _hashes(default).items() if not k.startswith("runs/")}
    assert after == before
    assert audit("results/table1.tex", work).ok
    report = audit("results/runs/controls/controls.tex", work)
    assert report.ok, describe_break(report)
    assert "results/models/efficientnet/seed0/iter1/checkpoint.pt" in report.order
