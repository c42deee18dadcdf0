"""flynn rerun: which files of a model's branch it forces, and when it calls the branch done.

The branch comes from the workflow's DAG as ``snakemake --dry-run`` lists it; the tests hand
over listings written in Snakemake's format (and one real dry run, marked slow)."""

import json
import os
import time

import pytest

from flynn import rerun as rerun_module
from flynn.errors import FlynnError
from flynn.rerun import (
    PlannedJob,
    branch_files,
    files_to_force,
    parse_plan,
    plan_command,
    rerun,
    snakemake_command,
    take_training_seed,
)

from .conftest import REPO

BRANCH = [
    "results/models/flynn/seed0/iter1/data/shard0.parquet",
    "results/models/flynn/seed0/iter1/data/shard1.parquet",
    "results/models/flynn/seed0/iter1/checkpoint.pt",
    "results/models/flynn/seed0/iter1/validation.json",
    "results/models/flynn/seed0/iter2/data/shard0.parquet",
    "results/models/flynn/seed0/iter2/checkpoint.pt",
    "results/eval/flynn/seed0/blind/shard0.parquet",
    "results/eval/flynn/seed0/blind/shard0.states.npy",
    "results/eval/flynn/seed0/blind.parquet",
]
WIRING = [f"results/connectome/fly/{name}" for name in ("neurons.parquet", "weights.npz")]


def _job(rule, output, input=(), **wildcards):
    """One planned job as Snakemake's job_info record carries it (print_planned_jobs)."""
    job = {"rule": rule, "input": list(input), "output": list(output), "wildcards": wildcards}
    return json.dumps(job)


def _dry_run(models=("flynn", "mobilenet"), seeds=(0,), iterations=2, shards=2):
    """A dry run's listing of a workflow like ours: the wiring, per model and training run the
    DAgger iterations and one condition's evaluation, Table 1 and the PCA, which reads the
    states but is not part of Table 1."""
    jobs = [_job("prepare_connectome", WIRING)]
    merged = []
    for model in models:
        wiring = WIRING if model == "flynn" else []
        for seed in seeds:
            run = f"{model}/seed{seed}"
            models_dir, eval_dir = f"results/models/{run}", f"results/eval/{run}"
            ids = {"model": model, "training_seed": seed}
            for i in range(1, iterations + 1):
                previous = [f"{models_dir}/iter{i - 1}/checkpoint.pt"] if i > 1 else []
                pool = [
                    f"{models_dir}/iter{k}/data/shard{s}.parquet"
                    for k in range(1, i + 1)
                    for s in range(shards)
                ]
                for s in range(shards):
                    jobs.append(
                        _job(
                            "collect_dagger",
                            [f"{models_dir}/iter{i}/data/shard{s}.parquet"],
                            [*previous, *wiring],
                            **ids,
                            iteration=i,
                            shard=s,
                        )
                    )
                outputs = ("checkpoint.pt", "train_log.parquet", "validation.json")
                jobs.append(
                    _job(
                        "train_dagger",
                        [f"{models_dir}/iter{i}/{name}" for name in outputs],
                        [*pool, *previous, *wiring],
                        **ids,
                        iteration=i,
                    )
                )
            shard = f"{eval_dir}/blind/shard0"
            final = f"{models_dir}/iter{iterations}/checkpoint.pt"
            suffixes = (".parquet", ".trajectories.parquet", ".states.npy")
            jobs.append(
                _job(
                    "evaluate_policy",
                    [shard + suffix for suffix in suffixes],
                    [final, *wiring],
                    **ids,
                    condition="blind",
                    shard=0,
                )
            )
            outputs = [f"{eval_dir}/blind.parquet", f"{eval_dir}/blind.trajectories.parquet"]
            jobs.append(
                _job(
                    "merge_evaluation",
                    outputs,
                    [f"{shard}.parquet", f"{shard}.trajectories.parquet"],
                    **ids,
                    condition="blind",
                )
            )
            merged.append(outputs[0])
            jobs.append(
                _job(
                    "analyse_pca",
                    [f"results/analysis/{run}/pca.json"],
                    [f"{shard}.states.npy"],
                    **ids,
                )
            )
    jobs.append(_job("make_table1", ["results/table1.tex", "results/table1.csv"], merged))
    jobs.append(_job("all", [], ["results/table1.tex"]))
    return "\n".join(jobs) + "\n"


def _make(root, paths, mtime):
    for path in paths:
        file = root / path
        file.parent.mkdir(parents=True, exist_ok=True)
        file.write_text("x")
        os.utime(file, (mtime, mtime))


@pytest.fixture
def dag():
    return parse_plan(_dry_run())


def test_snakemakes_planned_jobs_are_read_from_its_job_records(tmp_path):
    # A real dry run of a two-rule workflow: the jobs come from Snakemake's structured records
    # (rule, wildcards, inputs, outputs), whatever it prints.
    (tmp_path / "Snakefile").write_text(
        'rule all:\n    input: "out/a.txt"\n\n'
        'rule make:\n    input: "in/{name}.raw"\n    output: "out/{name}.txt"\n'
        '    shell: "cp {input} {output}"\n'
    )
    (tmp_path / "in").mkdir()
    (tmp_path / "in/a.raw").write_text("x")
    args = plan_command(["-d", str(tmp_path), "-s", str(tmp_path / "Snakefile"), "-n"])
    make, everything = parse_plan(rerun_module.dry_run(args))
    assert make == PlannedJob("make", {"name": "a"}, ("in/a.raw",), ("out/a.txt",))
    assert everything.rule == "all" and everything.inputs == ("out/a.txt",)
    with pytest.raises(FlynnError, match="line 2 of the planned jobs is not a job"):
        parse_plan('{"rule": "a"}\n[1, 2]\n')


def test_branch_files_come_in_dag_order_without_sidecars_or_other_jobs(tmp_path, dag):
    _make(tmp_path, BRANCH[::-1], 1000.0)
    _make(tmp_path, ["results/models/flynn/seed0/iter1/checkpoint.pt.prov.json"], 1000.0)
    _make(tmp_path, ["results/models/mobilenet/seed0/iter1/checkpoint.pt"], 1000.0)
    # The PCA reads the branch's states but Table 1 is not made from it; the wiring is shared.
    _make(tmp_path, ["results/analysis/flynn/seed0/pca.json", *WIRING], 1000.0)
    order = [f.path for f in branch_files(tmp_path, dag, "flynn")]
    assert sorted(order) == sorted(BRANCH)
    assert order.index(BRANCH[0]) < order.index(BRANCH[2]) < order.index(BRANCH[4])
    assert order.index(BRANCH[5]) < order.index(BRANCH[6]) < order.index(BRANCH[8])
    assert [f.path for f in branch_files(tmp_path, dag, "mobilenet")] == [
        "results/models/mobilenet/seed0/iter1/checkpoint.pt"
    ]


def test_first_call_forces_the_first_collection_shards(tmp_path, dag):
    _make(tmp_path, BRANCH, 1000.0)
    assert files_to_force(tmp_path, dag, "flynn", since=2000.0) == BRANCH[:2]


def test_after_an_interruption_it_forces_where_the_branch_stopped(tmp_path, dag):
    _make(tmp_path, BRANCH, 1000.0)
    _make(tmp_path, BRANCH[:3], 3000.0)  # iteration 1 was remade before the kill
    assert files_to_force(tmp_path, dag, "flynn", since=2000.0) == [BRANCH[3]]  # validation
    _make(tmp_path, BRANCH[:6], 3000.0)  # training finished, evaluation was killed
    assert files_to_force(tmp_path, dag, "flynn", since=2000.0) == BRANCH[6:8]
    _make(tmp_path, BRANCH, 3000.0)
    assert files_to_force(tmp_path, dag, "flynn", since=2000.0) == []


def test_one_training_run_is_a_branch_of_its_own(tmp_path):
    dag = parse_plan(_dry_run(seeds=(0, 1)))
    second = [p.replace("/seed0/", "/seed1/") for p in BRANCH]
    _make(tmp_path, BRANCH + second, 1000.0)
    assert [f.path for f in branch_files(tmp_path, dag, "flynn", 1)] == sorted(
        second, key=[f.path for f in branch_files(tmp_path, dag, "flynn")].index
    )
    # All runs: iteration 1's shards of both runs first; one run: only its own.
    assert files_to_force(tmp_path, dag, "flynn", since=2000.0) == sorted(BRANCH[:2] + second[:2])
    assert files_to_force(tmp_path, dag, "flynn", 2000.0, training_seed=1) == second[:2]
    # Runs interrupted at different stages each go on from their own earliest stale stage.
    _make(tmp_path, BRANCH[:3], 3000.0)
    assert sorted(files_to_force(tmp_path, dag, "flynn", 2000.0)) == sorted(
        [BRANCH[3], *second[:2]]
    )


def test_runs_and_models_outside_the_workflow_are_not_part_of_the_branch(tmp_path, dag):
    (tmp_path / "Snakefile").write_text("")
    second = [p.replace("/seed0/", "/seed1/") for p in BRANCH]
    _make(tmp_path, BRANCH + second, 1000.0)
    # The DAG trains run 0 only: run 1's files (left by a run of another config) are left out.
    assert files_to_force(tmp_path, dag, "flynn", 2000.0) == BRANCH[:2]
    assert rerun_module.model_runs(dag, "flynn") == [0]
    listing = _dry_run()
    with pytest.raises(FlynnError, match=r"--training-seed 1: not a training run .*\[0\]"):
        rerun("flynn", root=tmp_path, run=lambda c: 0, training_seed=1, plan=lambda c: listing)
    with pytest.raises(FlynnError, match=r"no job of rewired \(is it among dagger\.models\?\)"):
        rerun("rewired", root=tmp_path, run=lambda c: 0, plan=lambda c: listing)
    assert not (tmp_path / "results/.rerun").exists()  # refused before it started


def test_the_dry_run_takes_the_users_workflow_and_config_and_fails_in_one_line(tmp_path):
    extra = ["-d", "work", "--configfile", "a.yaml", "b.yaml", "--omit-from", "evaluate_policy"]
    extra += ["-n", "--config", "seed=3", "--cores", "2", "--profile=profiles/slurm", "-R", "x"]
    command = plan_command(extra)
    assert command[:3] == ["--dry-run", "--forceall", "--rerun-incomplete"]
    # What runs may be cut short (--omit-from, targets); the branch is the whole DAG's.
    kept = ["-d", "work", "--configfile", "a.yaml", "b.yaml", "--config", "seed=3"]
    assert command[3:] == [*kept, "--profile=profiles/slurm"]
    (tmp_path / "Snakefile").write_text('rule all:\n    input: "missing.txt"\n')
    with pytest.raises(FlynnError, match=r"snakemake --dry-run exited with 1: .*missing\.txt"):
        rerun_module.dry_run(["-n", "-d", str(tmp_path), "-s", str(tmp_path / "Snakefile")])


def test_the_training_seed_option_is_taken_from_the_snakemake_arguments():
    assert take_training_seed(["--configfile", "c.yaml"]) == (None, ["--configfile", "c.yaml"])
    assert take_training_seed(["-c", "2", "--training-seed", "3", "-n"]) == (3, ["-c", "2", "-n"])
    assert take_training_seed(["--training-seed=2"]) == (2, [])
    with pytest.raises(FlynnError, match="--training-seed: expected a non-negative integer"):
        take_training_seed(["--training-seed", "x"])
    with pytest.raises(FlynnError, match="--training-seed: expected a non-negative integer"):
        take_training_seed(["-n", "--training-seed"])


def test_the_command_builds_the_default_target_with_the_forced_files():
    command = snakemake_command(["a.parquet"], ["--configfile", "config/tiny.yaml"])
    assert command[-2:] == ["--configfile", "config/tiny.yaml"]
    assert not [a for a in command[3:] if a.endswith((".tex", ".pdf"))]  # rule all
    assert command[command.index("--forcerun") + 1] == "a.parquet"
    assert "--rerun-incomplete" in command and command[command.index("--cores") + 1] == "2"
    assert "--cores" not in snakemake_command([], ["-c", "4"])


def test_rerun_keeps_its_marker_until_the_branch_is_done(tmp_path, monkeypatch):
    (tmp_path / "Snakefile").write_text("")
    _make(tmp_path, BRANCH, time.time() - 100)
    calls, plans = [], []

    def plan(command):
        plans.append(command)
        return _dry_run()

    def killed(command):  # snakemake remade iteration 1 and was killed
        calls.append(command)
        _make(tmp_path, BRANCH[:3], time.time() + 1)
        return 137

    extra = ["--configfile", "config/tiny.yaml"]
    assert rerun("flynn", extra, root=tmp_path, run=killed, log=lambda _: None, plan=plan) == 1
    assert plans == [plan_command(extra)]
    assert calls[0][calls[0].index("--forcerun") + 1 :][:2] == BRANCH[:2]
    marker = tmp_path / "results/.rerun/flynn.started"
    assert marker.is_file()

    class Clean:
        ok = True
        order = ("results/table1.tex",)

    monkeypatch.setattr(rerun_module, "audit", lambda *a: Clean())

    def finishes(command):
        calls.append(command)
        _make(tmp_path, BRANCH, time.time() + 2)
        return 0

    assert rerun("flynn", root=tmp_path, run=finishes, log=lambda _: None, plan=plan) == 0
    assert calls[1][calls[1].index("--forcerun") + 1] == BRANCH[3]  # went on, not over
    assert not marker.exists()
    # A rerun of one training run keeps a marker of its own.
    messages = []
    assert (
        rerun("flynn", root=tmp_path, run=killed, log=messages.append, training_seed=0, plan=plan)
        == 1
    )
    assert (tmp_path / "results/.rerun/flynn.seed0.started").is_file()
    assert "flynn --training-seed 0" in messages[-1]


def test_a_held_lock_is_a_one_line_error_naming_unlock(tmp_path):
    (tmp_path / "Snakefile").write_text("")
    (tmp_path / ".snakemake/locks").mkdir(parents=True)
    (tmp_path / ".snakemake/locks/0.input.lock").write_text("")
    with pytest.raises(FlynnError, match="snakemake --unlock"):
        rerun("flynn", root=tmp_path, run=lambda c: 0, plan=lambda c: _dry_run())


def test_the_workflow_folder_comes_from_snakemakes_directory_option(tmp_path):
    with pytest.raises(FlynnError, match="no Snakefile"):
        rerun("flynn", ["-d", str(tmp_path)], run=lambda c: 0, plan=lambda c: _dry_run())
    # The catalog's layout, where Snakemake finds the workflow without -s, is a workflow folder.
    (tmp_path / "workflow").mkdir()
    (tmp_path / "workflow/Snakefile").write_text("")
    (tmp_path / ".snakemake/locks").mkdir(parents=True)
    (tmp_path / ".snakemake/locks/0.input.lock").write_text("")
    with pytest.raises(FlynnError, match="snakemake --unlock"):
        rerun("flynn", ["-d", str(tmp_path)], run=lambda c: 0, plan=lambda c: _dry_run())
    assert rerun_module._option(["--directory=/x", "-s", "S"], ("-d", "--directory")) == "/x"


@pytest.mark.slow
def test_the_branch_of_the_real_workflow(tmp_path):
    """The repository's workflow on the tiny preset, as flynn rerun reads it."""
    extra = ["-s", str(REPO / "workflow/Snakefile"), "-d", str(tmp_path)]
    extra += ["--configfile", str(REPO / "config/tiny.yaml")]
    jobs = parse_plan(rerun_module.dry_run(plan_command(extra)))
    branch = rerun_module.branch_jobs(jobs, "flynn", training_seed=1)
    rules = [jobs[k].rule for k in sorted(branch, key=branch.get)]
    # config/tiny.yaml: 2 iterations of 1 shard, 5 conditions of 1 shard; FLYNN has runs 0 and 1,
    # the other models run 0 alone.
    assert (
        rules
        == ["collect_dagger", "train_dagger"] * 2
        + ["evaluate_policy"] * 5
        + ["merge_evaluation"] * 5
    )
    assert {jobs[k].wildcards["training_seed"] for k in branch} == {"1"}
    assert rerun_module.model_runs(jobs, "flynn") == [0, 1]
    assert rerun_module.model_runs(jobs, "smallworld") == [0]
    outputs = {path for k in branch for path in jobs[k].outputs}
    assert "results/models/flynn/seed1/iter2/validation.json" in outputs
    assert "results/eval/flynn/seed1/blind/shard0.states.npy" in outputs
    assert not {p for p in outputs if p.startswith(("results/analysis", "results/connectome"))}


def test_a_named_runs_branch_is_what_its_own_table_is_made_from():
    from flynn.rerun import PlannedJob, branch_jobs, run_table

    table = "results/runs/seeds/table1.tex"
    checkpoint = "results/runs/seeds/models/flynn/seed1/iter1/checkpoint.pt"
    jobs = [
        PlannedJob("train_dagger", {"model": "flynn", "training_seed": "1"}, (), (checkpoint,)),
        PlannedJob("make_table1", {}, (checkpoint,), (table, "results/runs/seeds/table1.csv")),
    ]
    assert run_table(jobs) == table
    assert branch_jobs(jobs, "flynn") == {0: 0}
    assert run_table(jobs[:1]) == "results/table1.tex"
