from mol_drum.__main__ import main


def test_run_prints_summary(capsys):
    assert main(["run", "--grid", "23,3,2", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "115 unknowns" in out and "drift" in out


def test_bad_grid_exits_nonzero(capsys):
    assert main(["run", "--grid", "0,3,2", "--quiet"]) != 0
    assert "nx" in capsys.readouterr().err
