"""load_fit trusts nothing (reliability-2 N10): every damage of a fit folder is one
ValueError naming the folder and the file, never a traceback or a silent load."""

import json
import shutil

import numpy as np
import pytest

from mol_drum import Scene
from mol_drum.analysis import Diagram
from mol_drum.inverse import FitResult, load_fit
from mol_drum.model import paths

NAMES = ("diffusion.surface_axial", "flow.A[0]")


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    x, t = np.linspace(0.5, 344.5, 12), np.linspace(0.0, 1.0, 5)
    rng = np.random.default_rng(3)
    model = Diagram(x, t, rng.uniform(0, 1, (5, 12)))
    residuals = Diagram(x, t, rng.normal(0, 0.01, (5, 12)))
    data = Diagram(x, t, model.values + residuals.values)
    cov = {a: {b: (1e-2 if a == b else 1e-3) for b in NAMES} for a in NAMES}
    with pytest.warns(DeprecationWarning, match="settings=dict"):      # the former dict
        res = _result(data, model, residuals, cov)
    folder = tmp_path_factory.mktemp("fits") / "fit"
    res.save(folder)
    return folder, res


def _result(data, model, residuals, cov):
    values = {NAMES[0]: 31.0, NAMES[1]: 20.5}
    return FitResult(scene=paths.replace(Scene.paper(), values), values=values,
                    stderr={NAMES[0]: 0.1, NAMES[1]: 0.1}, covariance=cov, correlation=cov,
                    chi2_dof=1.02, noise_sigma=0.01, data=data, model=model,
                    residuals=residuals, n_solves=12, wall_s=3.5,
                    timings={"residual_s": 1.0}, converged=True, message="ok",
                    warnings=["a note"],
                    settings={"grid": {"nx": 40, "n_inner": 3, "n_surface": 2},
                              "scheme": "kappa"})


def test_a_saved_fit_reads_back(saved):
    folder, res = saved
    back = load_fit(folder)
    assert back.values == res.values and back.chi2_dof == res.chi2_dof
    assert back.model == res.model and back.warnings == res.warnings


def _edit_json(change):
    def edit(folder):
        info = json.loads((folder / "fit.json").read_text())
        change(info)
        (folder / "fit.json").write_text(json.dumps(info))
    return edit


def _write(name, text):
    def edit(folder):
        (folder / name).write_text(text, encoding="utf-8")
    return edit


def _drop_row(folder):
    lines = (folder / "residuals.csv").read_text().splitlines()
    (folder / "residuals.csv").write_text("\n".join(lines[:-1]) + "\n")


def _shift_x(folder):
    lines = (folder / "residuals.csv").read_text().splitlines()
    head = lines[0].split(",")
    head[1:] = [repr(float(v) + 1.0) for v in head[1:]]
    (folder / "residuals.csv").write_text("\n".join([",".join(head), *lines[1:]]) + "\n")


DAMAGES = {
    "fit.json a list": (_write("fit.json", "[]"), "fit.json"),
    "fit.json truncated": (_write("fit.json", '{"values": {"a": 1'), "fit.json does not parse"),
    "fit.json not utf-8": (lambda f: (f / "fit.json").write_bytes(b'{"values": "\xff"}'),
                           "fit.json is not UTF-8"),
    "no data": (_edit_json(lambda i: i.pop("data")), "data is missing"),
    "no values": (_edit_json(lambda i: i.pop("values")), "values is missing"),
    "chi2_dof a word": (_edit_json(lambda i: i.update(chi2_dof="abc")), "chi2_dof"),
    "a value a word": (_edit_json(lambda i: i["values"].update({NAMES[0]: "31"})),
                       "values.diffusion.surface_axial"),
    "a value a bool": (_edit_json(lambda i: i["values"].update({NAMES[0]: True})),
                       "values.diffusion.surface_axial"),
    "stderr of other names": (_edit_json(lambda i: i.update(stderr={"x": 1.0})), "stderr"),
    "covariance a list": (_edit_json(lambda i: i.update(covariance=[1])), "covariance"),
    "n_solves a float": (_edit_json(lambda i: i.update(n_solves=2.5)), "n_solves"),
    "converged a word": (_edit_json(lambda i: i.update(converged="yes")), "converged"),
    "warnings not strings": (_edit_json(lambda i: i.update(warnings=[1])), "warnings"),
    "sigma a word": (_edit_json(lambda i: i["data"].update(sigma="x")), "sigma"),
    "kind unknown": (_edit_json(lambda i: i["data"].update(kind="bogus")), "kind"),
    "residuals one row short": (_drop_row, "residuals.csv"),
    "residuals on another x": (_shift_x, "residuals.csv"),
    "model not a table": (_write("model_diagram.csv", "hello\n"), "model_diagram.csv"),
    "model header only": (_write("model_diagram.csv", "time_h,1.0,2.0\n"),
                          "model_diagram.csv"),
    "scene damaged": (_write("scene_fitted.toml", "duration = 'x'\n"), "scene_fitted.toml"),
    "a file missing": (lambda f: (f / "residuals.csv").unlink(), "residuals.csv is missing"),
}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_damaged_fit_folder_is_one_value_error_naming_the_file(saved, tmp_path, damage):
    folder = tmp_path / "fit"
    shutil.copytree(saved[0], folder)
    edit, words = DAMAGES[damage]
    edit(folder)
    with pytest.raises(ValueError, match=str(folder)) as info:
        load_fit(folder)
    assert words in str(info.value)


@pytest.fixture(scope="module")
def saved_joint(saved, tmp_path_factory):
    """A joint fit's folder: the diagram's files and the cross-section's, with a mask."""
    from dataclasses import replace

    from mol_drum import CrossSection

    _, res = saved
    x, r = np.linspace(1.0, 344.0, 8), np.linspace(21.5, 38.5, 6)        # inside the drum
    rng = np.random.default_rng(5)
    mask = np.ones((6, 8), bool)
    mask[0, :2] = False
    model = rng.uniform(0, 1, (6, 8))
    resid = rng.normal(0, 0.02, (6, 8))
    model[~mask], resid[~mask] = np.nan, np.nan
    data = CrossSection(x, r, np.where(mask, model + resid, np.nan), t_h=1.0, sigma=0.02,
                        valid=mask)
    joint = replace(res, chi2_dof_records={"photometry": 1.01, "cross_section": 0.97},
                    section_data=data,
                    section_model=CrossSection(x, r, model, t_h=1.0, kind="model", valid=mask),
                    section_residuals=CrossSection(x, r, resid, t_h=1.0, kind="model",
                                                   valid=mask))
    folder = tmp_path_factory.mktemp("fits") / "joint"
    joint.save(folder)
    return folder, joint


def test_a_joint_fit_reads_back_with_its_cross_section(saved_joint):
    folder, res = saved_joint
    back = load_fit(folder)
    assert back.chi2_dof_records == res.chi2_dof_records
    assert back.section_model == res.section_model
    assert back.section_residuals == res.section_residuals
    np.testing.assert_array_equal(back.section_data.valid, res.section_data.valid)
    np.testing.assert_allclose(back.section_data.values[res.section_data.valid],
                               res.section_data.values[res.section_data.valid], rtol=1e-12)
    assert (back.section_data.kind, back.section_data.sigma) == ("photo", 0.02)
    assert "cross-section" in back.summary()


def test_a_diagram_only_fit_has_no_section_files(saved):
    folder, _ = saved
    assert not any((folder / n).exists() for n in ("section_model.csv",
                                                   "section_residuals.csv"))
    assert load_fit(folder).section_model is None


def _shift_r(folder):
    lines = (folder / "section_residuals.csv").read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if not line.startswith(("#", "r_mm")))
    cells = lines[i].split(",")
    cells[0] = repr(float(cells[0]) - 0.25)
    lines[i] = ",".join(cells)
    (folder / "section_residuals.csv").write_text("\n".join(lines) + "\n")


JOINT_DAMAGES = {
    "section model missing": (lambda f: (f / "section_model.csv").unlink(),
                              "section_model.csv is missing"),
    "section residuals not a table": (_write("section_residuals.csv", "hello\n"),
                                      "section_residuals.csv"),
    "section residuals on another r": (_shift_r, "section_residuals.csv"),
    "section sigma a word": (_edit_json(lambda i: i["section"].update(sigma="x")), "section"),
    "section not an object": (_edit_json(lambda i: i.update(section=[])), "section"),
    "records a word": (_edit_json(lambda i: i.update(chi2_dof_records="x")),
                       "chi2_dof_records"),
}


@pytest.mark.parametrize("damage", sorted(JOINT_DAMAGES))
def test_damaged_joint_fit_folder_is_one_value_error_naming_the_file(saved_joint, tmp_path,
                                                                    damage):
    folder = tmp_path / "joint"
    shutil.copytree(saved_joint[0], folder)
    edit, words = JOINT_DAMAGES[damage]
    edit(folder)
    with pytest.raises(ValueError, match=str(folder)) as info:
        load_fit(folder)
    assert words in str(info.value)


def test_settings_round_trip_typed_and_a_result_is_frozen(saved):
    import dataclasses

    from mol_drum import Grid, Solver
    from mol_drum.inverse.settings import FitSettings

    folder, res = saved
    back = load_fit(folder)
    assert isinstance(back.settings, FitSettings) and back.settings == res.settings
    assert back.settings.grid == Grid(40, 3, 2) and back.settings.solver == Solver("kappa")
    with pytest.raises(dataclasses.FrozenInstanceError):
        back.wall_s = 1.0
    assert dataclasses.replace(back, wall_s=1.0).wall_s == 1.0


def test_a_fit_folder_of_before_with_the_settings_dict_loads(saved, tmp_path):
    from mol_drum import Solver

    folder = tmp_path / "old"
    shutil.copytree(saved[0], folder)
    info = json.loads((folder / "fit.json").read_text())
    info["settings"] = {"free": list(NAMES), "grid": {"nx": 40, "n_inner": 3, "n_surface": 2},
                        "scheme": "upwind", "rtol": 1e-4, "photometry": {"blur_mm": 1.5},
                        "polish": {"nx": 80, "n_inner": 4, "n_surface": 3},
                        "polish_scheme": "vanleer", "polish_steps": 1,
                        "check": {"steps_accepted": 1}, "nfev": 7}
    del info["diagnostics"]
    (folder / "fit.json").write_text(json.dumps(info))
    back = load_fit(folder)
    assert back.settings.free == NAMES and back.settings.photometry.blur_mm == 1.5
    assert back.settings.polish.solver == Solver(scheme="vanleer", rtol=1e-4)
    assert back.settings.polish.steps == 1
    assert back.diagnostics == {"check": {"steps_accepted": 1}, "nfev": 7}
    with pytest.warns(DeprecationWarning, match="FitSettings"):
        assert back.settings["free"] == list(NAMES)


def test_the_former_home_of_load_fit_still_gives_it_with_a_warning():
    import mol_drum.inverse.result as result
    from mol_drum.inverse.fit_folder import load_fit as home

    with pytest.warns(DeprecationWarning, match="mol_drum.inverse.load_fit"):
        assert result.load_fit is home
    with pytest.raises(AttributeError):
        result.no_such_name  # noqa: B018
