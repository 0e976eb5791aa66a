"""The joint fit on the command line: ``fit INPUT --section SECTION`` with the section's
reading options and its camera model, and ``analyse ... --fit DIR`` (frames + section ->
estimates -> fit in one command)."""

import json

import numpy as np
import pytest

from mol_drum import CrossSection, Grid, Observe, Scene, solve
from mol_drum.__main__ import main


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    folder = tmp_path_factory.mktemp("records")
    scene = Scene(duration=1.0, observe=Observe(diagram_every=1 / 120, snapshots=(1.0,)))
    res = solve(scene, Grid(172, 6, 4), scheme="kappa")
    res.to_csv(folder / "run")
    section = CrossSection.from_result(res, t=1.0)
    section.to_csv(folder / "section.csv")
    return folder / "run" / "diagram.csv", folder / "section.csv"


FAST = ["--free", "D", "--sigma", "0.01", "--grid", "172,6,4", "--polish", "none",
        "--max-nfev", "4", "--affine", "fixed"]


def test_fit_takes_a_section_and_its_camera_model(tmp_path, records, capsys):
    diagram, section = records
    out = tmp_path / "fit"
    argv = ["fit", str(diagram), "--section", str(section), "--section-photometry",
            "affine=fixed,blur_mm=0", *FAST, "--out", str(out), "--quiet"]
    assert main(argv) == 0
    info = json.loads((out / "fit.json").read_text())
    assert set(info["chi2_dof_records"]) == {"photometry", "cross_section"}
    assert info["settings"]["cross_section_photometry"]["affine"] == "fixed"
    assert (out / "section_model.csv").is_file()
    assert info["values"]["diffusion.surface_axial"] == pytest.approx(30, abs=0.1)
    provenance = json.loads((out / "provenance.json").read_text())
    assert any(str(p).endswith("section.csv") for p in
               [i if isinstance(i, str) else i.get("path", "") for i in provenance["inputs"]])


@pytest.mark.parametrize("spec, word", [("blur=1", "unknown field"), ("affine", "KEY=VALUE"),
                                        ("affine=sometimes", "affine")])
def test_a_bad_section_photometry_exits_2_before_any_work(tmp_path, records, capsys, spec,
                                                          word):
    diagram, section = records
    out = tmp_path / "fit"
    argv = ["fit", str(diagram), "--section", str(section), "--section-photometry", spec,
            *FAST, "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert word in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_analyse_fit_checks_both_folders_before_any_work(tmp_path, records, capsys):
    diagram, _ = records
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "mine.txt").write_text("keep")
    report = tmp_path / "report"
    assert main(["analyse", str(diagram), "--out", str(report), "--fit", str(busy)]) == 2
    assert "holds no mol_drum output" in capsys.readouterr().err
    assert not report.exists() and [p.name for p in busy.iterdir()] == ["mine.txt"]


@pytest.mark.slow
def test_analyse_then_fit_in_one_command(tmp_path, records, capsys):
    diagram, section = records
    report, fitted = tmp_path / "report", tmp_path / "fit"
    argv = ["analyse", str(diagram), "--section", str(section), "--out", str(report),
            "--fit", str(fitted), "--quiet"]
    assert main(argv) == 0
    assert (report / "estimates.json").is_file()
    info = json.loads((fitted / "fit.json").read_text())
    assert set(info["chi2_dof_records"]) == {"photometry", "cross_section"}
    assert np.isfinite(info["values"]["geometry.surface_thickness"])
    assert json.loads((fitted / "provenance.json").read_text())["command"] == "fit"
