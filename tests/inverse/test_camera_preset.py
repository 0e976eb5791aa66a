"""Photometry.camera(), the documented camera preset, and ``fit --photometry camera``
reaching the fit (issue 27 item 2, issue 29's done-when)."""

import pytest

from mol_drum import Grid, Observe, Scene, solve
from mol_drum.inverse import Photometry
from mol_drum.inverse.cli import main


def test_the_preset_is_the_raw_row_exposure_with_a_linear_flat_field():
    p = Photometry.camera()
    assert (p.affine, p.illumination, p.exposure, p.flicker) == ("fit", "linear", "row", "raw")
    assert p.blur_mm == 1.0 and Photometry.camera(blur_mm=0.4).blur_mm == 0.4
    assert Photometry.camera() != Photometry()
    with pytest.raises(ValueError, match="blur_mm"):
        Photometry.camera(blur_mm=-1.0)


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    scene = Scene(duration=0.2, observe=Observe(diagram_every=1 / 60))
    solve(scene, Grid(60, 4, 3), scheme="kappa").to_csv(folder)
    return folder


class _Stop(Exception):
    pass


@pytest.fixture
def seen(monkeypatch):
    """The keywords fit() was called with (the call then stops the command)."""
    got = {}

    def fake_fit(diagram, scene=None, **kw):
        got.update(kw)
        raise KeyboardInterrupt()

    monkeypatch.setattr("mol_drum.inverse.cli.fit", fake_fit)
    return got


@pytest.mark.parametrize("extra, photometry, blur_free", [
    ([], Photometry(), False),
    (["--photometry", "camera"], Photometry.camera(), True),
    (["--photometry", "camera", "--blur-mm", "1.5"], Photometry.camera(blur_mm=1.5), False),
    (["--photometry", "camera", "--illumination", "quadratic"],
     Photometry(blur_mm=1.0, illumination="quadratic", exposure="row"), True),
    (["--exposure", "row", "--blur-mm", "0.5"], Photometry(blur_mm=0.5, exposure="row"), False),
])
def test_the_cli_option_reaches_the_fit(tmp_path, run_folder, seen, extra, photometry,
                                        blur_free):
    code = main(["fit", str(run_folder / "diagram.csv"), "--out", str(tmp_path / "o"),
                 "--quiet", *extra])
    assert code == 130                      # the fake fit's interruption, after the call
    assert seen["photometry"] == photometry
    assert ("photometry.blur_mm" in seen["free"].paths) is blur_free


def test_a_bad_preset_is_refused(tmp_path, run_folder, capsys):
    with pytest.raises(SystemExit) as stop:             # argparse's choices
        main(["fit", str(run_folder / "diagram.csv"), "--out", str(tmp_path / "o"),
              "--photometry", "phone"])
    assert stop.value.code == 2 and "--photometry" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_the_preset_with_a_projected_affine_is_a_one_line_error(tmp_path, run_folder, capsys):
    code = main(["fit", str(run_folder / "diagram.csv"), "--out", str(tmp_path / "o"),
                 "--photometry", "camera", "--affine", "varpro"])
    err = capsys.readouterr().err
    assert code == 2 and "exposure='row' needs affine='fit'" in err and err.count("\n") == 1
