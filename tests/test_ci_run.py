"""benchmarks/ci_run.py: a CI log read into a record, and the docs' block made from it."""

from __future__ import annotations

import pytest

from flynn.provenance import published

from .conftest import REPO, load_script

LOG = """
=== environment.lock: exact index pins only (0s)
=== environment (scripts/bootstrap.sh install) (7s)
=== README test command (60s)
========================= slowest 25 durations =========================
401.77s setup    tests/test_cross_cpu.py::test_portable
197.45s call     tests/test_workflow.py::test_named_run
======================= 870 passed in 922.10s (0:15:22) ========================

=== done (986s)
"""


@pytest.fixture(scope="module")
def ci_script():
    return load_script(REPO / "benchmarks/ci_run.py")


def test_a_ci_log_gives_its_steps_tests_and_slowest(ci_script, tmp_path):
    ci = ci_script.parse_log(LOG, tmp_path / "ci.log")
    assert ci["wall_s"] == 986
    assert ci["steps_s"] == {
        "environment.lock: exact index pins only": 7,
        "environment (scripts/bootstrap.sh install)": 53,
        "README test command": 926,
    }
    assert ci["tests_passed"] == 870 and ci["pytest_s"] == 922.1
    assert ci["slowest_tests"][0] == {
        "test": "tests/test_cross_cpu.py::test_portable",
        "phase": "setup",
        "seconds": 401.77,
    }
    header = {"command": "bash .ci/run", "wall_note": "nothing ran beside it"}
    lines = published.RENDERERS["ci-times"]({"reference": header, "ci": ci}, tmp_path, REPO)
    assert lines[0] == (
        "`bash .ci/run` on a fresh clone: 16 min 26 s of wall time (nothing ran beside it); "
        "870 tests passed in 15 min 22 s of pytest's two workers."
    )
    assert "README test command 926 s." in lines[2]


def test_an_unfinished_or_failed_ci_log_is_a_one_line_error(ci_script, tmp_path):
    log = tmp_path / "ci.log"
    with pytest.raises(SystemExit, match=r"ci\.log: no '=== done' line"):
        ci_script.parse_log(LOG.replace("=== done (986s)", ""), log)
    failed = LOG.replace("870 passed in", "869 passed, 1 failed in")
    with pytest.raises(SystemExit, match=r"ci\.log: CI's tests did not all pass"):
        ci_script.parse_log(failed, log)
