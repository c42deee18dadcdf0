"""Published run numbers: reference records, their headers, and the doc blocks made from them."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

from flynn.errors import InputError
from flynn.provenance import published

from .conftest import REPO


def _manifest(**hashes: str) -> dict:
    """A reference manifest: table1.csv <- eval.parquet <- checkpoint.pt, and an unrelated
    film.mp4; ``hashes`` overrides a file's output_sha256 (by stem)."""
    inputs = {"table1.csv": ["eval.parquet"], "eval.parquet": ["checkpoint.pt"]}
    files = {}
    for name in ("table1.csv", "eval.parquet", "checkpoint.pt", "film.mp4"):
        files[name] = {
            "output_sha256": hashes.get(name.split(".")[0], name),
            "inputs": {parent: "x" for parent in inputs.get(name, [])},
        }
    return {"files": files}


def test_the_lineage_digest_follows_table1s_inputs_and_nothing_else():
    digest = published.lineage_digest(_manifest())
    assert published.lineage_digest(_manifest(film="other")) == digest
    assert published.lineage_digest(_manifest(checkpoint="other")) != digest
    with pytest.raises(InputError, match=r"no 'files' entry for table1\.csv"):
        published.lineage_digest({"files": {}})


def _checkout(root: Path, manifest: dict) -> Path:
    """A git checkout holding a tiny reference manifest, committed."""
    (root / "docs/reference").mkdir(parents=True)
    (root / published.TINY_MANIFEST).write_text(json.dumps(manifest))
    for command in (
        ["init", "-q"],
        ["add", "-A"],
        ["-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "reference"],
    ):
        subprocess.run(["git", "-C", str(root), *command], check=True)
    return root


def _record(root: Path, header: dict, **body) -> str:
    source = "docs/reference/benchmarks/tricks.json"
    path = root / source
    path.parent.mkdir(parents=True, exist_ok=True)
    published.write_reference(path, header, body)
    return source


TRICKS = {
    "floor_percent": 2.0,
    "exit_without_teardown": {"seconds_per_job": 0.5, "percent_of_median_job": 1.25},
    "deterministic_switch_without_compiler": {
        "seconds_per_job": 4.0,
        "percent_of_median_job": 4.75,
    },
}


def test_a_block_is_written_from_its_record_and_goes_stale_when_the_record_changes(tmp_path):
    root = _checkout(tmp_path, _manifest())
    header = published.reference_header(root, date_utc="2026-12-24T00:00:00Z")
    assert header["tiny_lineage_sha256"] == published.lineage_digest(_manifest())
    source = _record(root, header, **TRICKS)
    doc = root / "docs/speed.md"
    doc.write_text(
        f"Before.\n<!-- generated: process-tricks {source} -->\nhand-typed\n"
        "<!-- end generated -->\nAfter.\n"
    )
    (block,) = published.blocks(root, [doc])
    assert block.stale
    assert published.rewrite(doc, [block])
    text = doc.read_text()
    assert text.startswith("Before.\n") and text.endswith("<!-- end generated -->\nAfter.\n")
    assert f"commit {header['commit'][:7]}" in text and "hand-typed" not in text
    assert "| 0.50 | 1.2 | removed |" in text and "| 4.00 | 4.8 | kept |" in text
    assert "no longer makes" not in text
    assert not any(b.stale for b in published.blocks(root, [doc]))
    # The measured value changes: the block no longer says what the record does.
    _record(root, header, **{**TRICKS, "floor_percent": 5.0})
    assert published.blocks(root, [doc])[0].stale


def test_a_block_from_a_commit_whose_tiny_run_differs_from_todays_says_so(tmp_path):
    root = _checkout(tmp_path, _manifest())
    header = published.reference_header(root, date_utc="2026-12-24T00:00:00Z")
    (root / published.TINY_MANIFEST).write_text(json.dumps(_manifest(eval="changed")))
    source = _record(root, header, **TRICKS)
    doc = root / "docs/speed.md"
    doc.write_text(f"<!-- generated: process-tricks {source} -->\n<!-- end generated -->\n")
    (block,) = published.blocks(root, [doc])
    assert "Today's code no longer makes that commit's files" in block.expected


def test_a_reference_needs_a_committed_checkout_and_a_whole_header(tmp_path):
    root = _checkout(tmp_path, _manifest())
    (root / "untracked-is-fine.txt").write_text("x")
    published.reference_header(root)
    (root / published.TINY_MANIFEST).write_text("{}")
    with pytest.raises(InputError, match="uncommitted changes"):
        published.reference_header(root)
    # An earlier commit of the checkout is named as such, dirty work tree or not.
    head = subprocess.run(
        ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    assert published.reference_header(root, commit=head[:7])["commit"] == head
    # A tiny run's own digest wins over its commit's reference (remade after that commit).
    own = published.reference_header(root, commit=head, tiny_digest="own")
    assert own["tiny_lineage_sha256"] == "own"
    with pytest.raises(InputError, match="no commit 0000000"):
        published.reference_header(root, commit="0000000")
    broken = root / "broken.json"
    broken.write_text(json.dumps({"reference": {"commit": "abc"}}))
    with pytest.raises(InputError, match=r"broken.json: reference header lacks machine, date_utc"):
        published.read_reference(broken)


def test_a_block_of_an_unknown_kind_is_a_one_line_error(tmp_path):
    root = _checkout(tmp_path, _manifest())
    doc = root / "README.md"
    doc.write_text("<!-- generated: no-such-kind docs/x.json -->\n<!-- end generated -->\n")
    with pytest.raises(
        InputError, match=r"README\.md: generated block of unknown kind 'no-such-kind'"
    ):
        published.blocks(root, [doc])


def test_every_generated_block_of_the_docs_is_current():
    found = published.blocks(REPO, published.documentation_files(REPO))
    assert found, "the docs quote no published run"
    stale = [f"{b.file.relative_to(REPO)}: {b.kind}" for b in found if b.stale]
    assert not stale, f"stale blocks (run `flynn docs`): {stale}"


def test_a_block_of_one_part_of_a_run_record_shows_that_parts_time(tmp_path):
    root = _checkout(tmp_path, _manifest())
    header = published.reference_header(root, date_utc="2026-12-24T00:00:00Z")
    run = {
        "command": "bash scripts/bootstrap.sh pipeline",
        "wall_s": 3725,
        "wall_note": "nothing ran beside it",
        "jobs": 155,
        "job_seconds": 4148,
        "job_seconds_per_rule": {"train_dagger": 1720.9, "make_table1": 3.8},
    }
    source = _record(root, header, default=run, controls={**run, "wall_s": 59})
    doc = root / "docs/run.md"
    doc.write_text(
        f"<!-- generated: run-time {source}#default -->\n<!-- end generated -->\n"
        f"<!-- generated: run-time {source}#controls -->\n<!-- end generated -->\n"
    )
    default, controls = published.blocks(root, [doc])
    assert (
        "`bash scripts/bootstrap.sh pipeline`: 1 h 2 min 5 s of wall time (nothing ran beside "
        "it), 155 jobs, 4,148 job-seconds (train_dagger 1,721; make_table1 4)."
    ) in default.expected
    assert "0 min 59 s of wall time" in controls.expected
    named = {
        **run,
        "named_run": "nulls",
        "default_run_commit": "cceb8de7b4d6",
        "reuse": [
            "run nulls: wiring fly: read from the default run",
            "run nulls: wiring rewired/draw1: made in this run (not built by the default run)",
        ],
    }
    (line,) = published.RENDERERS["run-time"]({"run": named}, tmp_path, REPO)
    assert line.endswith(
        "A named run (nulls): 1 of its 2 parts (a wiring, a training run's models or "
        "evaluations) were read from the default run of commit cceb8de, the rest made in the run."
    )
    doc.write_text(f"<!-- generated: process-tricks {source} -->\n<!-- end generated -->\n")
    with pytest.raises(
        InputError, match=r"run\.md: .*tricks\.json is not a record a process-tricks"
    ):
        published.blocks(root, [doc])
    doc.write_text(f"<!-- generated: run-time {source}#nulls -->\n<!-- end generated -->\n")
    with pytest.raises(InputError, match=r"run\.md: .*tricks\.json has no part 'nulls'"):
        published.blocks(root, [doc])


def test_the_nulls_estimate_is_the_presets_draws_times_flynns_chain():
    run = {
        "wall_s": 1000,
        "job_seconds": 2000,
        "job_seconds_per_model": {
            "collect_dagger": {"flynn": 100.0, "mobilenet": 999.0},
            "train_dagger": {"flynn": 200.0},
            "evaluate_policy": {"flynn": 90.0},
            "merge_evaluation": {"flynn": 10.0},
            "analyse_pca": {"flynn": 500.0},  # the draws get no PCA
        },
    }
    (line,) = published.RENDERERS["nulls-estimate"]({"default": run, "part": "default"}, REPO, REPO)
    # config/nulls.yaml: five draws of each of three families; 15 x 400 job-seconds on the two
    # cores the run kept busy.
    assert "took 400 job-seconds, and the run kept 2.00 cores busy" in line
    assert (
        "The 15 draws of `config/nulls.yaml` then add about 6,000 job-seconds, 50 min 0 s" in line
    )
    assert "(1 h 6 min 40 s for the two together)" in line


# A run's time or cost, as the docs quote one: "5 min 4 s", "1 h 25 min", "602 job-seconds",
# "454 steps/s", "35 min of wall time".
RUN_NUMBER = re.compile(
    r"\b\d+ min \d+ s\b|\b\d+ h \d+ min\b|\b\d[\d,.]* (?:job|CPU)-seconds\b"
    r"|\b\d[\d,.]* steps/s\b|\b\d+ min(?:utes)? of wall time\b"
)
# Files whose measurements predate the reference records and are still to be made from them
# (or to go): every other file quotes a run's time only inside a generated block.
NOT_YET_GENERATED: set[str] = set()


def unrecorded_run_numbers(repo: Path) -> list[str]:
    """Run times and costs quoted outside generated blocks, as 'file: number'."""
    found = []
    for file in published.documentation_files(repo):
        name = file.relative_to(repo).as_posix()
        if name in NOT_YET_GENERATED:
            continue
        outside = published.BLOCK.sub("", file.read_text())
        found += [f"{name}: {match.group(0)}" for match in RUN_NUMBER.finditer(outside)]
    return found


def test_no_run_number_in_the_docs_lacks_a_reference_record(tmp_path):
    assert unrecorded_run_numbers(REPO) == []
    # The check finds one, and leaves the generated blocks alone.
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text(
        "It took 5 min 4 s (602 job-seconds).\n"
        "<!-- generated: run-time x.json -->\n7 min 32 s\n<!-- end generated -->\n"
    )
    assert unrecorded_run_numbers(tmp_path) == [
        "README.md: 5 min 4 s",
        "README.md: 602 job-seconds",
    ]


def _published_beside(tmp_path: Path, name: str, rows: list[dict]) -> Path:
    import csv

    with open(tmp_path / name, "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return tmp_path


def test_the_job_seconds_table_has_a_column_per_model_and_one_row_for_the_rest(tmp_path):
    run = {
        "wall_s": 1000,
        "wall_note": "nothing ran beside it",
        "job_seconds": 1900,
        "job_seconds_per_rule": {"train_dagger": 1500.0, "collect_dagger": 390.0, "x": 10.0},
        "job_seconds_per_model": {
            "train_dagger": {"flynn": 400.0, "efficientnet": 1100.0},
            "collect_dagger": {"flynn": 390.0},
        },
    }
    lines = published.RENDERERS["job-seconds"]({"run": run}, tmp_path, REPO)
    assert lines[0] == "| rule | FLYNN | EfficientNet | all |"
    assert "| train_dagger | 400 | 1,100 | 1,500 |" in lines
    assert "| collect_dagger | 390 | - | 390 |" in lines
    assert "| the rest |  |  | 10 |" in lines
    assert lines[-1] == (
        "1,900 job-seconds in 16 min 40 s of wall time: 1.90 cores kept busy "
        "(nothing ran beside it)."
    )


def test_the_nulls_table_shows_each_familys_row_from_the_published_csv(tmp_path):
    row = {
        "family": "rewired",
        "condition": "checker",
        "draws": 5,
        "flynn_success": 0.5,
        "null_mean": 0.2,
        "null_min": 0.1,
        "null_max": 0.3,
        "difference": 0.3,
        "difference_low": 0.1,
        "difference_high": 0.45,
        "rank": 1,
        "p_draws": 1 / 6,
        "p_episodes_holm": 0.004,
    }
    folder = _published_beside(tmp_path, "nulls.csv", [row])
    lines = published.RENDERERS["nulls-table"]({"files": ["nulls.csv"]}, folder, REPO)
    assert lines[-1] == (
        "| rewired | checker | 50 % | 20 % (10 %-30 %) | +30 [+10, +45] | 1 of 6 | 0.17 | 0.004 |"
    )
    # A record that published no nulls.csv is not one a nulls table is made from.
    with pytest.raises(KeyError):
        published.RENDERERS["nulls-table"]({"files": ["table1.csv"]}, folder, REPO)


def test_the_spread_is_each_cells_mean_lowest_and_highest_run_and_where_models_overlap(
    tmp_path,
):
    def row(condition, model, low, mean, high):
        return {
            "condition": condition,
            "model": model,
            "success_rate": mean,
            "success_run_min": low,
            "success_run_max": high,
        }

    rows = [
        row("checker", "flynn", 0.4, 0.5, 0.6),
        row("checker", "efficientnet", 0.6, 0.7, 0.8),
        row("blind", "flynn", 0.0, 0.05, 0.1),
        row("blind", "efficientnet", 0.2, 0.3, 0.4),
    ]
    folder = _published_beside(tmp_path, "table1.csv", rows)
    record = {"files": ["table1.csv"], "table1_csv": "table1.csv"}
    lines = published.RENDERERS["spread"](record, folder, REPO)
    assert lines == [
        "| success: mean over runs (lowest-highest run) | FLYNN | EfficientNet |",
        "|---|---|---|",
        "| checker | 50 % (40 %-60 %) | 70 % (60 %-80 %) |",
        "| blind | 5 % (0 %-10 %) | 30 % (20 %-40 %) |",
        "",
        "The models' ranges of runs overlap in 1 of 2 conditions (checker): there, one training"
        " run of each could have put either model first; they are apart in blind.",
    ]

    # With the pooled test's columns, the sentence says where the runs together tell the
    # models apart, and which one is ahead; FLYNN's own rows carry no test.
    def with_tests(blind: tuple[str, str, str]) -> list[str]:
        tested = {
            "checker": {"mcnemar_p_holm": "0.3", "differs": "False"},
            "blind": dict(zip(("differs", "only_flynn", "only_model"), blind, strict=True)),
        }
        for entry in rows:
            test = tested[entry["condition"]] if entry["model"] == "efficientnet" else {}
            entry.update(
                mcnemar_p_holm=test.get("mcnemar_p_holm", "0.0123" if test else ""),
                differs=test.get("differs", "False"),
                only_flynn=test.get("only_flynn", "4"),
                only_model=test.get("only_model", "9"),
            )
        _published_beside(tmp_path, "table1.csv", rows)
        return published.RENDERERS["spread"](record, folder, REPO)

    assert with_tests(("True", "1", "12"))[-1].endswith(
        "they are apart in blind. Over all the runs' paired episodes (McNemar's test, episodes"
        " as clusters, Holm's correction over the table), these differ from FLYNN:"
        " EfficientNet in blind (p = 0.0123, EfficientNet ahead); no other difference is"
        " significant."
    )
    assert "(p = 0.0123, FLYNN ahead)" in with_tests(("True", "12", "1"))[-1]
    assert with_tests(("False", "1", "12"))[-1].endswith(
        "no model's success differs significantly from FLYNN's."
    )
    for entry in rows:
        for column in ("mcnemar_p_holm", "differs", "only_flynn", "only_model"):
            del entry[column]
    # One model alone has nothing to overlap with: the table only.
    _published_beside(tmp_path, "table1.csv", rows[:1])
    assert (
        published.RENDERERS["spread"](record, folder, REPO)[-1] == "| checker | 50 % (40 %-60 %) |"
    )
    # A Table 1 of one run per model has no spread to show.
    _published_beside(tmp_path, "table1.csv", [{**rows[0], "success_run_min": ""}])
    with pytest.raises(KeyError, match="success_run_min"):
        published.RENDERERS["spread"](record, folder, REPO)


def test_the_slurm_requests_table_shows_peak_request_and_ratio(tmp_path):
    row = {
        "rule": "train_dagger",
        "jobs": 20,
        "peak_rss_mb": 4476,
        "mem_mb": 8000,
        "memory_ratio": 1.79,
        "longest_s": 234,
        "runtime_min": 35,
        "runtime_ratio": 9.0,
        "cores_busy": 0.93,
        "cpus": 1,
        "problems": [],
    }
    record = {"profile": "profiles/slurm", "requests_commit": "abcdef0123", "rows": [row]}
    lines = published.RENDERERS["slurm-requests"](record, tmp_path, REPO)
    assert lines[0] == "`profiles/slurm` at commit abcdef0: every request within bounds."
    assert (
        lines[-1]
        == "| train_dagger | 20 | 4,476 MB | 8,000 | 1.8x | 234 s | 35 min | 9x | 0.93 | 1 |"
    )
    record["rows"] = [
        {"rule": "plot_arena", "problems": ["measured but not in the dry run's jobs"]}
    ]
    lines = published.RENDERERS["slurm-requests"](record, tmp_path, REPO)
    assert lines[0].endswith(": 1 problems.")
    assert lines[-1].startswith("| plot_arena | measured but not in the dry run's jobs |")


def test_the_paper_size_table_sums_the_light_rules(tmp_path):
    def rule(jobs, longest, total, **extra):
        return {
            "jobs": jobs,
            "peak_rss_mb": 1000.0,
            "longest_s": longest,
            "total_s": total,
            "written_mb": 1.0,
            **extra,
        }

    record = {
        "reference": {"command": "snakemake", "jobs": 31, "wall_s": 600, "wall_note": "quiet"},
        "per_rule": {
            "train_dagger": rule(
                10,
                400.0,
                3000.0,
                unit="training step",
                seconds_per_unit=270.0,
                per_model={"flynn": {"seconds_per_unit": 410.0, "peak_rss_mb": 5400.0}},
            ),
            "collect_dagger": rule(20, 40.0, 460.0, unit="episode-step", seconds_per_unit=0.0208),
            "plot_arena": rule(1, 6.0, 6.0),
        },
    }
    lines = published.RENDERERS["paper-size-rules"](record, tmp_path, REPO)
    assert lines[0] == "`snakemake`: 31 jobs in 10 min 0 s of wall time (quiet)."
    assert (
        "| train_dagger | 10 | 1,000 MB | 400 s | 3,000 s | 270 s / training step | 1.0 MB |"
        in lines
    )
    assert (
        "| collect_dagger | 20 | 1,000 MB | 40 s | 460 s | 20.8 ms / episode-step | 1.0 MB |"
        in lines
    )
    assert "| the 1 light rules (plot_arena) | 1 | 1,000 MB | 6 s | 6 s |  | 1.0 MB |" in lines
    assert lines[-1] == "Training per step and the job's peak: FLYNN 410 s, 5.4 GB."


def test_the_paper_claims_block_gives_each_verdict_and_the_cells_inside(tmp_path):
    claims = [{"claim": "blind", "paper": "FLYNN ahead when blind", "verdict": "cannot tell"}]
    cells = [
        {"measure": "success_pct", "inside": "yes"},
        {"measure": "success_pct", "inside": "no"},
        {"measure": "spl", "inside": "no"},
        {"measure": "spl", "inside": ""},
    ]
    _published_beside(tmp_path, "paper_claims.csv", claims)
    _published_beside(tmp_path, "paper_comparison.csv", cells)
    record = {"files": ["paper_claims.csv", "paper_comparison.csv"]}
    lines = published.RENDERERS["paper-claims"](record, tmp_path, REPO)
    assert "| FLYNN ahead when blind | cannot tell |" in lines
    assert lines[-1] == (
        "The paper's cells inside this run's 95 % interval: success_pct 1 of 2; spl 0 of 1 "
        "(1 with no value here)."
    )
