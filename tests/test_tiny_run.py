"""The tiny preset's whole DAG, as CI and a user run it (`snakemake --cores 2 --configfile
config/tiny.yaml`), read without changing it: every output with its provenance, the MLflow
runs, the published reference reproduced, the LaTeX and the report. The run is the session's
shared one (tests/conftest.py); tests that change files work on a copy (test_workflow.py)."""

import json
import os
import re
import shutil
import subprocess
import sys

import pandas as pd
import pytest
import yaml
from mlflow.tracking import MlflowClient

from flynn.io import SIDECAR_SUFFIX, sha256_file
from flynn.provenance import sidecar_path

from .conftest import REPO
from .conftest import tiny_snakemake as snakemake

pytestmark = pytest.mark.slow

FLY = ("neurons.parquet", "weights.npz", "ports.parquet", "stats.json")
SMALLWORLD_TARGET = "results/connectome/smallworld/stats.json"
REWIRED_TARGET = "results/connectome/rewired/stats.json"
# What CI looks for after the run: Table 1 and every figure behind the paper's claims.
PUBLISHED = (
    "results/connectome/fly/stats.json",
    "results/table1.tex",
    "results/table1.csv",
    "results/table1_seeds.csv",
    "results/aggregate.csv",
    "results/figures/aggregate.pdf",
    "results/figures/training.pdf",
    "results/figures/performance.pdf",
    "results/figures/trajectories_vision_loss.png",
    "results/figures/pca_kde.png",
    "results/analysis/pca_summary.tex",
    "results/paper_comparison.csv",
    "results/paper_claims.csv",
)
# The tiny preset: five models, FLYNN trained twice and the others once, two DAgger iterations,
# and two draws of the rewired null family trained as FLYNN's first run.
MODELS, TRAINING_RUNS, ITERATIONS, NULL_DRAWS = 5, 2, 2, 2
SINGLE_RUN_MODELS = {"smallworld", "rewired", "efficientnet", "mobilenet"}


def test_every_published_output_has_its_provenance(tiny_run):
    for name in PUBLISHED:
        path = tiny_run / name
        assert path.stat().st_size > 0, name
        record = json.loads(sidecar_path(path).read_text())
        assert record["output_sha256"] == sha256_file(path), name
        assert record["preset"] == "tiny", name


def test_the_manifest_is_made_from_every_file_of_the_run(tiny_run):
    # Its rule takes each as input, so that a missing one is rebuilt by a plain run.
    results = tiny_run / "results"
    manifest = results / "provenance/manifest.json"
    written = {
        str(sidecar.relative_to(tiny_run))[: -len(".prov.json")]
        for sidecar in results.rglob("*.prov.json")
    }
    inputs = set(json.loads(sidecar_path(manifest).read_text())["inputs"])
    assert written - inputs == {
        "results/provenance/manifest.json",
        "results/ro-crate-metadata.json",
    }
    assert inputs <= written


def test_the_run_reproduces_the_published_reference(tiny_run):
    done = subprocess.run(
        [
            sys.executable, "-m", "flynn.cli", "compare", str(tiny_run / "results"),
            str(REPO / "docs/reference/tiny-manifest.json"), "--lineage", "table1.csv",
        ],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]


def test_table1_and_the_pca_summary_compile(tiny_run):
    if shutil.which("pdflatex") is None:
        if os.environ.get("FLYNN_REQUIRE_TEX"):  # CI installs TeX and sets this
            pytest.fail("FLYNN_REQUIRE_TEX is set but pdflatex is not on PATH")
        pytest.skip("pdflatex is not installed")
    done = subprocess.run(
        ["bash", str(REPO / "scripts/check_latex.sh"), str(tiny_run / "results")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]


def test_the_report_builds_with_clean_captions(tiny_run, tmp_path):
    report = tmp_path / "report.html"
    done = snakemake(tiny_run, "--report", str(report), timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert report.stat().st_size > 0
    # docutils reports caption problems as "(ERROR/3) ..." and still writes the report.
    problems = re.findall(r".*\((?:INFO|WARNING|ERROR|SEVERE)/\d\).*", done.stdout + done.stderr)
    assert problems == []


def test_every_training_and_evaluation_job_is_one_mlflow_run(tiny_run):
    models = tiny_run / "results/models"
    client = MlflowClient(tracking_uri=f"sqlite:///{tiny_run / 'results/mlflow.db'}")
    (experiment,) = [e for e in client.search_experiments() if e.name.startswith("flynn/tiny/")]
    runs = client.search_runs([experiment.experiment_id], max_results=5000)
    trained = len(list(models.glob("*/seed*/iter*/checkpoint.pt")))
    evaluated = len(list((tiny_run / "results/eval").glob("*/seed*/*/shard*.states.npy")))
    assert trained == (TRAINING_RUNS + len(SINGLE_RUN_MODELS) + NULL_DRAWS) * ITERATIONS
    # None lost with two jobs writing to one store at a time.
    assert len(runs) == trained + evaluated
    by_rule = {}
    for run in runs:
        by_rule.setdefault(run.data.tags["flynn.rule"], []).append(run)
    assert len(by_rule["train_dagger"]) == trained
    first = by_rule["train_dagger"][0]
    tags = first.data.tags
    train_log = models / tags["flynn.model"] / f"seed{tags['flynn.training_seed']}"
    steps = pd.read_parquet(train_log / f"iter{tags['flynn.iteration']}/train_log.parquet")
    logged = sorted((m.step, m.value) for m in client.get_metric_history(first.info.run_id, "loss"))
    assert [step for step, _ in logged] == list(steps["step"])
    assert [value for _, value in logged] == pytest.approx(list(steps["loss"]))
    assert tags["flynn.preset"] == "tiny" and "flynn.commit" in tags
    assert {"success_rate", "spl_mean"} <= set(by_rule["evaluate_policy"][0].data.metrics)
    manifest = json.loads((tiny_run / "results/provenance/manifest.json").read_text())
    assert manifest["tracking"] == {
        "jobs": len(runs),
        "recorded": len(runs),
        "failures": 0,
        "stale_closed": 0,
        "experiments": [experiment.name],
    }
    assert all(run.info.status == "FINISHED" for run in runs)


def test_only_training_and_the_tracking_writer_import_mlflow(tiny_run):
    # Each sidecar names the libraries its job's process had loaded when it ended.
    loaded = {}
    for sidecar in (tiny_run / "results").rglob(f"*{SIDECAR_SUFFIX}"):
        record = json.loads(sidecar.read_text())
        loaded.setdefault(record["rule"], set()).update(record["extra"]["libraries_loaded"])
    with_mlflow = {rule for rule, libraries in loaded.items() if "mlflow" in libraries}
    assert with_mlflow == {"train_dagger", "track_evaluations"}
    assert {"torch", "mujoco"} <= loaded["evaluate_policy"]


def test_table1_averages_each_models_own_training_runs(tiny_run):
    per_run = pd.read_csv(tiny_run / "results/table1_seeds.csv")
    assert sorted(per_run["training_seed"].unique()) == list(range(TRAINING_RUNS))
    table = pd.read_csv(tiny_run / "results/table1.csv")
    single = table["model"].isin(SINGLE_RUN_MODELS)
    assert set(table.loc[single, "runs"]) == {1}
    assert set(table.loc[~single, "runs"]) == {TRAINING_RUNS}
    assert len(per_run) == table["runs"].sum() and "mcnemar_p_holm" in table
    # A row of one run has no spread across runs, and the LaTeX shows none.
    assert table.loc[single, "success_std"].isna().all()
    assert table.loc[~single, "success_std"].notna().all()
    latex = (tiny_run / "results/table1.tex").read_text()
    assert "runs per model: FLYNN 2" in " ".join(latex.split())
    for seed in range(TRAINING_RUNS):
        assert (tiny_run / f"results/analysis/flynn/seed{seed}/pca.json").is_file()
    assert not (tiny_run / "results/models/smallworld/seed1").exists()


def test_the_three_wirings_have_provenance_and_rerun_only_what_changed(tiny_run, tmp_path):
    fly = tiny_run / "results/connectome/fly"
    stats = json.loads((fly / "stats.json").read_text())
    assert stats["neurons"] == 1500 and stats["synthetic"] is True
    for name in FLY:
        record = json.loads(sidecar_path(fly / name).read_text())
        assert record["rule"] == "prepare_connectome" and record["preset"] == "tiny"
        assert record["output_sha256"] == sha256_file(fly / name)
        for path, digest in record["inputs"].items():
            assert digest == sha256_file(tiny_run / path)
    raw = json.loads(
        sidecar_path(tiny_run / "results/raw/synthetic/connections.csv.gz").read_text()
    )
    assert raw["rule"] == "make_synthetic" and raw["seeds"]["seed"] == 0
    log = (tiny_run / "results/logs/prepare_connectome.log").read_text()
    assert "pairs with >= 5 synapses" in log and "spectral radius" in log
    assert (tiny_run / "results/benchmarks/prepare_connectome.tsv").is_file()
    rewired = json.loads((tiny_run / REWIRED_TARGET).read_text())
    assert rewired["rewiring"]["in_degree_identical"]
    assert rewired["populations"] == stats["populations"]
    assert json.loads(sidecar_path(tiny_run / REWIRED_TARGET).read_text())["rule"] == (
        "make_rewired"
    )
    log = (tiny_run / "results/logs/make_rewired.log").read_text()
    assert "swaps proposed (100 %)" in log and "ETA" in log
    targets = [SMALLWORLD_TARGET, REWIRED_TARGET]
    again = snakemake(tiny_run, "-n", targets=targets)
    assert again.returncode == 0 and "Nothing to be done" in again.stdout + again.stderr
    # A job's params are its configuration: graph_metrics (read by the three wirings) plans
    # exactly those jobs; an analysis key none.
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
            tiny_run, "--rerun-triggers", "params", "-n", targets=targets, configs=[path]
        )
        assert dry.returncode == 0, dry.stderr[-3000:]
        jobs = set(re.findall(r"^rule (\w+):", dry.stdout + dry.stderr, flags=re.MULTILINE))
        assert jobs == planned, (overlay, jobs)


def test_a_change_in_one_familys_training_plans_only_that_family(tiny_run, tmp_path):
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump({"dagger": {"wired": {"learning_rate": 0.002}}}))
    plan = snakemake(tiny_run, "-n", configs=[changed])
    assert plan.returncode == 0, plan.stderr[-3000:]
    assert "model=flynn" in plan.stdout and "model=rewired" in plan.stdout
    assert "model=mobilenet" not in plan.stdout and "model=efficientnet" not in plan.stdout


# Read for every job by rulekit.run_rule, outside the adapter: the numerics mode it pins and
# the preset its provenance records.
READ_BY_RULEKIT = {"preset", "reproducibility"}
# Passed, and read only in a configuration other than the tiny preset's.
READ_ELSEWHERE = {
    # Which Codex edge list to read; the tiny run prepares the synthetic brain's files.
    "prepare_connectome": {"connectome.flywire.connections_file"},
}
# Rules the tiny run has no job of: it downloads nothing, and trains no variant model (the
# variants' table runs in tests/test_workflow.py, on config/controls.yaml).
NOT_IN_THE_TINY_RUN = {"download_flywire", "download_imagenet_weights", "make_controls"}


def test_every_rule_reads_exactly_the_keys_its_params_pass(tiny_run):
    # Every adapter ran on a RecordingConfig (flynn.jobs): the keys it read are what the rule's
    # params must carry, no fewer (a KeyError) and no more (a rerun for nothing).
    from .rule_params import DECLARATIONS

    passed, read = {}, {}
    for path in (tiny_run / "config-reads").rglob("*.json"):
        record = json.loads(path.read_text())
        passed.setdefault(record["rule"], set()).update(record["passed"])
        read.setdefault(record["rule"], set()).update(record["read"])
    assert set(passed) == set(DECLARATIONS) - NOT_IN_THE_TINY_RUN
    unread = {
        rule: sorted(keys - read[rule] - READ_BY_RULEKIT - READ_ELSEWHERE.get(rule, set()))
        for rule, keys in passed.items()
    }
    assert {rule: keys for rule, keys in unread.items() if keys} == {}
    for rule, keys in READ_ELSEWHERE.items():
        assert keys <= passed[rule] and not keys & read[rule], rule


def test_the_run_is_a_provenance_run_crate_of_every_sidecar(tiny_run, tmp_path):
    from .test_crate import validate

    results = tiny_run / "results"
    crate = json.loads((results / "ro-crate-metadata.json").read_text())
    entities = {entity["@id"]: entity for entity in crate["@graph"]}
    sidecars = [
        path
        for path in results.rglob("*.prov.json")
        if path.name != "ro-crate-metadata.json.prov.json"  # the crate's own
    ]
    assert len(sidecars) > 300
    for sidecar in sidecars:
        record = json.loads(sidecar.read_text())
        name = str(sidecar.relative_to(results))[: -len(".prov.json")]
        assert entities[name]["sha256"] == record["output_sha256"], name
        assert entities[name]["contentSize"] == str(record["output_size"]), name
    jobs = [e for e in entities.values() if e["@type"] == "CreateAction" and e["@id"] != "#run"]
    assert all(job["startTime"] <= job["endTime"] for job in jobs)
    assert {"@id": "table1.tex"} in entities["#run"]["result"]
    report = validate(results, tmp_path)
    assert report["passed"] is True and report["issues"] == [], report["issues"][:3]


def test_flynn_is_set_against_the_null_draws_and_a_new_draw_plans_only_its_own_jobs(
    tiny_run, tmp_path
):
    results = tiny_run / "results"
    table = pd.read_csv(results / "nulls.csv")
    assert list(table["family"].unique()) == ["rewired"] and set(table["draws"]) == {NULL_DRAWS}
    assert len(table) == 5 and set(table["episodes"]) == {2} and set(table["training_runs"]) == {1}
    assert ((table["rank"] >= 1) & (table["rank"] <= NULL_DRAWS + 1)).all()
    assert (table["p_episodes_holm"] >= table["p_episodes"]).all()
    runs = pd.read_csv(results / "table1_seeds.csv")
    flynn_run0 = runs[(runs["model"] == "flynn") & (runs["training_seed"] == 0)]
    by_condition = dict(zip(flynn_run0["condition"], flynn_run0["success_rate"], strict=True))
    for row in table.itertuples():
        assert row.flynn_success == pytest.approx(by_condition[row.condition])
    fly = json.loads((results / "connectome/fly/stats.json").read_text())
    graphs = set()
    for draw in range(1, NULL_DRAWS + 1):
        folder = results / f"connectome/rewired/draw{draw}"
        stats = json.loads((folder / "stats.json").read_text())
        rewiring = stats["rewiring"]
        assert rewiring["in_degree_identical"] and rewiring["out_degree_identical"]
        assert stats["null_draw"]["draw"] == draw and stats["populations"] == fly["populations"]
        graphs.add(sha256_file(folder / "weights.npz"))
        record = json.loads(sidecar_path(folder / "weights.npz").read_text())
        assert record["rule"] == "make_null_wiring"
        model = results / f"models/rewired-draw{draw}"
        assert (model / f"seed0/iter{ITERATIONS}/checkpoint.pt").is_file()
        assert not (model / "seed1").exists()
    assert len(graphs) == NULL_DRAWS
    for name in ("nulls.tex", "figures/nulls.pdf", "figures/nulls.png"):
        assert json.loads(sidecar_path(results / name).read_text())["rule"] == "compare_nulls"
    # A third draw, as a user adds it: only its own jobs and what aggregates the draws.
    overlay = tmp_path / "third.yaml"
    overlay.write_text(
        yaml.safe_dump({"connectome": {"nulls": [{"family": "rewired", "draws": 3, "seed": 0}]}})
    )
    plan = snakemake(tiny_run, "-n", configs=[overlay])
    assert plan.returncode == 0, plan.stderr[-3000:]
    text = plan.stdout + plan.stderr
    jobs = set(re.findall(r"^rule (\w+):", text, flags=re.MULTILINE))
    assert jobs == {
        "make_null_wiring",
        "collect_dagger",
        "train_dagger",
        "evaluate_policy",
        "merge_evaluation",
        "track_evaluations",
        "compare_nulls",
        "collect_provenance",
        "write_crate",
        "all",
    }, jobs
    models = set(re.findall(r"model=([\w-]+)", text))
    assert models == {"rewired-draw3"}
    assert re.findall(r"null_family=(\w+), draw=(\d+)", text) == [("rewired", "3")]


@pytest.mark.parametrize(("model", "condition"), [("flynn", "left_eye"), ("mobilenet", "checker")])
def test_a_filmed_episode_is_the_evaluations_record_step_for_step(
    tiny_run, tmp_path, model, condition
):
    out = tmp_path / "episode.gif"
    done = subprocess.run(
        [
            sys.executable, "-m", "flynn.cli", "episode", "--model", model,
            "--condition", condition, "--eval-episode", "2", "--frame-stride", "25",
            "--results", str(tiny_run / "results"),
            "--configfile", str(REPO / "config/tiny.yaml"), "--out", str(out),
        ],
        capture_output=True, text=True, timeout=600, cwd=REPO,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    record = pd.read_parquet(
        tiny_run / f"results/eval/{model}/seed0/{condition}/shard0.trajectories.parquet"
    )
    poses = len(record[record["seed"] == 2])
    assert f"the trajectory equals the evaluation's record, all {poses} poses" in done.stdout
    from PIL import Image

    with Image.open(out) as gif:
        # Every 25th step and the last (PIL merges no frame here: each shows more of the path).
        assert gif.size == (960, 540) and gif.n_frames == -(-poses // 25) + (poses % 25 != 1)


def test_the_report_films_a_success_and_a_failure_of_every_model_and_condition_asked(tiny_run):
    results = tiny_run / "results"
    films = sorted(results.glob("figures/episodes/*/seed0/*.gif"))
    # evaluation.film_conditions: FLYNN in all five conditions, the others on the checkerboard.
    filmed = {(gif.parts[-3], gif.stem) for gif in films}
    assert {condition for model, condition in filmed if model == "flynn"} == {
        "checker",
        "realistic",
        "left_eye",
        "right_eye",
        "blind",
    }
    assert {pair for pair in filmed if pair[0] != "flynn"} == {
        (model, "checker") for model in SINGLE_RUN_MODELS
    }
    from PIL import Image

    for gif in films:
        model, condition = gif.parts[-3], gif.stem
        record = json.loads(sidecar_path(gif).read_text())
        assert record["rule"] == "film_examples"
        assert f"results/models/{model}/seed0/iter{ITERATIONS}/checkpoint.pt" in record["inputs"]
        episodes = pd.read_parquet(results / f"eval/{model}/seed0/{condition}.parquet")
        solved = episodes.loc[episodes["success"], "seed"]
        failed = episodes.loc[~episodes["success"], "seed"]
        seeds = record["seeds"]
        assert seeds["success_seed"] == (int(solved.min()) if len(solved) else None)
        assert seeds["failure_seed"] == (int(failed.min()) if len(failed) else None)
        # Driven alone, each replay stays within a millimetre of the evaluation's path.
        deviations = seeds["max_pose_deviation_m"]
        chosen = (seeds["success_seed"], seeds["failure_seed"])
        assert set(deviations) == {str(seed) for seed in chosen if seed is not None}
        assert all(value is not None and value < 1e-3 for value in deviations.values()), gif
        with Image.open(gif) as image:
            assert image.size == (480, 270) and image.n_frames > 1
        log = results / f"logs/film_examples/{model}/seed0/{condition}.log"
        assert "largest distance from the evaluation's path" in log.read_text()


def test_the_run_is_set_against_every_cell_and_claim_of_the_paper(tiny_run):
    cells = pd.read_csv(tiny_run / "results/paper_comparison.csv", keep_default_na=False)
    # 5 conditions x 4 models x 6 columns, each with the paper's value as printed.
    assert len(cells) == 120 and cells.groupby(["condition", "model"]).ngroups == 20
    checker = cells.set_index(["condition", "model", "measure"]).loc[
        ("checker", "flynn", "success_pct")
    ]
    assert float(checker["paper"]) == 92.9 and float(checker["paper_rounding"]) == 0.05
    assert set(cells["inside"]) <= {"yes", "no", ""}
    table = pd.read_csv(tiny_run / "results/table1.csv").set_index(["condition", "model"])
    assert float(checker["run"]) == pytest.approx(
        100 * table.loc[("checker", "flynn"), "success_rate"]
    )
    claims = pd.read_csv(tiny_run / "results/paper_claims.csv")
    assert list(claims["claim"]) == ["ood", "one_eye", "blind", "internal_states"]
    # A few episodes per condition resolve next to nothing, and the lines say so.
    assert set(claims["verdict"]) <= {"supports", "contradicts", "cannot tell"}
    assert "cannot be resolved" in claims.set_index("claim").loc["ood", "detail"]
