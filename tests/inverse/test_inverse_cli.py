"""python -m mol_drum track|fit through mol_drum.inverse.cli.main (the lead wires them);
track is the deprecated name of analyse (F5 of the fourth architecture review: one reader,
one JSON layout, one figure)."""

import json

import numpy as np
import pytest

from mol_drum import Grid, Observe, Scene, solve
from mol_drum.inverse.cli import main


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    scene = Scene(duration=1.0, observe=Observe(diagram_every=1 / 120))
    solve(scene, Grid(172, 6, 4), scheme="kappa").to_csv(folder)
    return folder


@pytest.mark.slow
def test_track_writes_its_files(tmp_path, run_folder, capsys):
    out = tmp_path / "track"
    assert main(["track", str(run_folder), "--out", str(out)]) == 0    # a note, after the work
    names = {p.name for p in out.iterdir()}
    assert {"estimates.json", "tracks.csv", "diagram.png", "fig2b.png"} <= names
    est = json.loads((out / "estimates.json").read_text())
    assert est["surface_flow"]["A"][0] == pytest.approx(20, rel=0.05)
    assert json.loads((out / "provenance.json").read_text())["command"] == "track"
    captured = capsys.readouterr()
    assert "D naive" in captured.out and "track is deprecated" in captured.err


def test_existing_folder_is_refused_and_left_alone(tmp_path, run_folder, capsys):
    out = tmp_path / "busy"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["track", str(run_folder), "--out", str(out)]) == 2
    assert "holds no mol_drum output" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.slow
def test_fit_with_workers(tmp_path, run_folder, capsys):
    out = tmp_path / "fit"
    argv = ["fit", str(run_folder / "diagram.csv"), "--free", "D", "--sigma", "0.01",
            "--grid", "172,6,4", "--polish", "none", "--max-nfev", "4", "--workers", "2",
            "--affine", "fixed", "--out", str(out)]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "solves" in captured.err
    info = json.loads((out / "fit.json").read_text())
    # the data are this very model (kappa, 172 cells), so D comes back to the solver's noise
    assert info["values"]["diffusion.surface_axial"] == pytest.approx(30, abs=0.05)
    assert (out / "scene_fitted.toml").is_file() and (out / "fit.png").is_file()


def test_fit_polish_steps_and_a_fit_that_did_not_converge_exits_1(tmp_path, run_folder,
                                                                 capsys):
    out = tmp_path / "fit"
    argv = ["fit", str(run_folder / "diagram.csv"), "--free", "D", "--sigma", "0.01",
            "--grid", "172,6,4", "--polish", "120,4,3", "--polish-steps", "0",
            "--max-nfev", "1", "--affine", "fixed", "--out", str(out)]
    assert main(argv) == 1
    assert "did not converge" in capsys.readouterr().err
    info = json.loads((out / "fit.json").read_text())
    assert info["settings"]["polish_steps"] == 0 and not info["converged"]
    assert info["diagnostics"]["check"]["steps_accepted"] == 0


@pytest.mark.parametrize("extra, word", [
    (["--image"], "--x-mm"),
    (["--free", "diffusion.bogus"], "unknown parameter path"),
    (["--grid", "1,2"], "--grid"),
    (["--tie", "D"], "--tie"),
    (["--workers", "0"], "--workers"),
])
def test_bad_options_exit_2(tmp_path, run_folder, capsys, extra, word):
    argv = ["fit", str(run_folder / "diagram.csv"), "--out", str(tmp_path / "o"),
            "--sigma", "0.01", *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("mol_drum: error:") and word in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_track_an_image(tmp_path, run_folder):
    """A dark-on-light 8-bit PNG of the run's diagram, calibrated by its outer pixel edges."""
    from PIL import Image

    from mol_drum.analysis.diagram import Diagram

    d = Diagram.from_csv(run_folder / "diagram.csv")
    img = np.round((1 - 0.8 * d.values) * 255).astype(np.uint8)      # tracer dark
    Image.fromarray(img).save(tmp_path / "st.png")
    dt = d.t[1] - d.t[0]
    out = tmp_path / "t"
    argv = ["track", str(tmp_path / "st.png"), "--x-mm", "0,345",
            f"--t-h={float(-dt / 2)!r},{float(d.t[-1] + dt / 2)!r}", "--invert",
            "--out", str(out)]
    assert main(argv) == 0
    est = json.loads((out / "estimates.json").read_text())
    assert est["surface_flow"]["A"][0] == pytest.approx(20, rel=0.05)


@pytest.mark.parametrize("command", ["track", "fit"])
@pytest.mark.parametrize("signal_, code, word", [("SIGTERM", 143, "terminated"),
                                                 ("SIGINT", 130, "interrupted")])
def test_a_signal_is_reported_as_for_run(tmp_path, run_folder, monkeypatch, capsys, command,
                                         signal_, code, word):
    """N11: SIGTERM during track or fit was reported as "interrupted", exit 130."""
    from mol_drum.io.cli import Terminated

    def interrupted(*args, **kwargs):
        raise Terminated() if signal_ == "SIGTERM" else KeyboardInterrupt()

    monkeypatch.setattr("mol_drum.analysis.cli.paper_estimates", interrupted)
    monkeypatch.setattr("mol_drum.inverse.cli.fit", interrupted)
    assert main([command, str(run_folder), "--out", str(tmp_path / "o")]) == code
    assert capsys.readouterr().err == f"mol_drum: {word}; nothing written\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_read_diagram_is_analyses_reader_now(run_folder):
    """F5: inverse.cli had a reader of its own; the name stays for a release, deprecated."""
    import argparse

    from mol_drum.analysis.diagram import Diagram
    from mol_drum.inverse.cli import read_diagram

    args = argparse.Namespace(diagram=str(run_folder), image=False, kind=None, sigma=0.02)
    with pytest.warns(DeprecationWarning, match="read_input"):
        d = read_diagram(args)
    expected = Diagram.from_csv(run_folder / "diagram.csv")
    np.testing.assert_array_equal(d.values, expected.values)
    assert d.sigma == 0.02


@pytest.mark.slow
def test_fit_systematics_writes_its_table(tmp_path, run_folder, capsys):
    out = tmp_path / "fit"
    argv = ["fit", str(run_folder / "diagram.csv"), "--free", "D", "--sigma", "0.01",
            "--grid", "86,3,2", "--polish", "none", "--systematics",
            "--out", str(out), "--quiet"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "systematics:" in text and "finer-polish skipped: the fit was not polished" in text
    from mol_drum.inverse.systematics import read_systematics

    table = read_systematics(out / "systematics.csv")
    assert set(table.shifts) == {"exposure", "illumination", "inner-diffusion", "pulse-width",
                                 "left-half", "right-half"}
    assert table.values["diffusion.surface_axial"] == pytest.approx(
        json.loads((out / "fit.json").read_text())["values"]["diffusion.surface_axial"])
    manifest = json.loads((out / "provenance.json").read_text())
    assert "systematics.csv" in manifest["outputs"]
