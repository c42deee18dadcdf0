from flynn import cli


def test_models_summary_prints_every_model(wirings, capsys):
    assert cli.main(["models", "summary", "--connectome", str(wirings)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:5] == ["model", "parameters", "neurons", "edges", "input"]
    names = [line.split()[0] for line in lines[1:]]
    assert names == ["flynn", "smallworld", "efficientnet", "mobilenet", "rewired"]
    assert "5,224,382" in lines[3] and "1,200" in lines[1]


def test_models_summary_without_wirings_is_a_one_line_error(tmp_path, capsys):
    assert cli.main(["models", "summary", "--connectome", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "neurons.parquet: file not found" in err
