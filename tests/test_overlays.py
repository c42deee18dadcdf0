"""The overlays of a Snakemake command line, checked before Snakemake reads them."""

from __future__ import annotations

import pytest

from flynn import overlays

from .conftest import REPO


def test_the_overlays_are_found_however_the_option_is_spelled():
    argv = ["-n", "--configfile", "a.yaml", "b.yaml", "--cores", "2", "--configfile=c.yaml", "t"]
    assert overlays.overlay_paths(argv) == ["a.yaml", "b.yaml", "c.yaml"]
    assert overlays.overlay_paths(["results/table1.tex", "--cores", "2"]) == []


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (None, "missing.yaml: file not found"),
        (
            b"seed: 1\n# caf\xe9\n",
            "bad.yaml: line 2 is not UTF-8 (byte 0xe9); save the file as UTF-8",
        ),
        (b"seed: [1\n", "bad.yaml: line 2 not valid YAML"),
        (b"seed: minus one\n", "config key 'seed': expected integer"),
    ],
)
def test_a_bad_overlay_is_one_line_and_exit_2(tmp_path, capsys, content, expected):
    path = tmp_path / ("missing.yaml" if content is None else "bad.yaml")
    if content is not None:
        path.write_bytes(content)
    assert overlays.main(["--cores", "2", "--configfile", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flynn: error: ") and expected in err
    assert err.count("\n") == 1


def test_good_overlays_pass_in_silence(capsys):
    given = [str(REPO / "config/tiny.yaml"), str(REPO / "config/spread.yaml")]
    assert overlays.main(["--configfile", *given]) == 0
    assert capsys.readouterr() == ("", "")
