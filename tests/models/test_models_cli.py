from flynn import cli, roster


def test_models_summary_prints_every_model(wirings, capsys):
    assert cli.main(["models", "summary", "--connectome", str(wirings)]) == 0
    lines = capsys.readouterr().out.splitlines()
    # Which models and their sizes are registry.summary's (tests/models/test_vision_gru.py);
    # here: one row each under a header, counts with thousands separators.
    assert lines[0].split()[:5] == ["model", "parameters", "neurons", "edges", "input"]
    rows = {line.split()[0]: line for line in lines[1:]}
    assert len(rows) == len(lines) - 1 == len(roster.ROSTER)
    assert "5,224,382" in rows["efficientnet"] and "1,200" in rows["flynn"]


def test_models_summary_without_wirings_is_a_one_line_error(tmp_path, capsys):
    assert cli.main(["models", "summary", "--connectome", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "neurons.parquet: file not found" in err
