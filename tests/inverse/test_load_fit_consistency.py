"""load_fit checks that a fit folder's files agree (reliability-3 R3-11): fit.json against
scene_fitted.toml, durations, the section's time and radii, counts >= 0, and names the file
on every error, deep JSON included."""

import json
import shutil
from dataclasses import replace

import numpy as np
import pytest

from mol_drum import CrossSection, Scene
from mol_drum.analysis import Diagram
from mol_drum.inverse import FitResult, load_fit
from mol_drum.model import paths

NAMES = ("diffusion.surface_axial", "flow.A[0]")


@pytest.fixture(scope="module")
def joint(tmp_path_factory):
    x, t = np.linspace(0.5, 344.5, 12), np.linspace(0.0, 1.5, 7)
    rng = np.random.default_rng(3)
    model = Diagram(x, t, rng.uniform(0, 1, (7, 12)))
    residuals = Diagram(x, t, rng.normal(0, 0.01, (7, 12)))
    values = {NAMES[0]: 31.3, NAMES[1]: 20.5}
    cov = {a: {b: (1e-2 if a == b else 1e-3) for b in NAMES} for a in NAMES}
    xs, r = np.linspace(10.0, 335.0, 8), np.linspace(21.0, 39.0, 6)
    sm, sr = rng.uniform(0, 1, (6, 8)), rng.normal(0, 0.02, (6, 8))
    res = FitResult(scene=paths.replace(Scene.paper(), values).replace(duration=1.5),
                    values=values, stderr={n: 0.1 for n in NAMES}, covariance=cov,
                    correlation=cov, chi2_dof=1.02, noise_sigma=0.01,
                    data=Diagram(x, t, model.values + residuals.values), model=model,
                    residuals=residuals, n_solves=12, wall_s=3.5, timings={"residual_s": 1.0},
                    settings={"grid": {"nx": 40, "n_inner": 3, "n_surface": 2},
                              "scheme": "kappa", "cross_section_t_h": 1.5},
                    chi2_dof_records={"photometry": 1.0, "cross_section": 1.0},
                    section_data=CrossSection(xs, r, sm + sr, t_h=1.5, sigma=0.02),
                    section_model=CrossSection(xs, r, sm, t_h=1.5, kind="model"),
                    section_residuals=CrossSection(xs, r, sr, t_h=1.5, kind="model"))
    folder = tmp_path_factory.mktemp("fits") / "joint"
    res.save(folder)
    return folder


def _json(change):
    def edit(folder):
        info = json.loads((folder / "fit.json").read_text())
        change(info)
        (folder / "fit.json").write_text(json.dumps(info))
    return edit


def _text(name, old, new):
    def edit(folder):
        text = (folder / name).read_text()
        assert old in text
        (folder / name).write_text(text.replace(old, new, 1))
    return edit


def _section_csv(name, change):
    def edit(folder):
        cs = CrossSection.from_csv(folder / name)
        change_to = change(cs)
        (folder / name).unlink()
        change_to.to_csv(folder / name)
    return edit


DAMAGES = {
    "a value not the scene's": (_json(lambda i: i["values"].update({NAMES[0]: 99.0})),
                                "values.diffusion.surface_axial = 99.0, but "
                                "scene_fitted.toml holds 31.3"),
    "a scene shorter than the data": (_text("scene_fitted.toml", "duration = 1.5",
                                            "duration = 0.1"), "scene_fitted.toml: duration"),
    "section radii outside the drum": (lambda f: [_section_csv(n, lambda cs: replace(
        cs, r=cs.r + 30.0, x_faces=None, r_faces=None))(f) for n in ("section_model.csv",
                                                                    "section_residuals.csv")],
                                       "section_model.csv: r: the section spans r = 49.2..70.8"),
    "section time after the record": (_section_csv("section_model.csv", lambda cs: replace(
        cs, t_h=99.0)), "section_residuals.csv: t_h = 1.5 h, but section_model.csv"),
    "both section times 99": (lambda f: [_section_csv(n, lambda cs: replace(cs, t_h=99.0))(f)
                                         for n in ("section_model.csv",
                                                   "section_residuals.csv")],
                              "section_model.csv: t_h = 99 h, but fit.json settings"),
    "n_solves negative": (_json(lambda i: i.update(n_solves=-7)), "fit.json: n_solves"),
    "wall_s negative": (_json(lambda i: i.update(wall_s=-1)), "fit.json: wall_s"),
    "stderr negative": (_json(lambda i: i["stderr"].update({NAMES[0]: -0.1})),
                        "fit.json: stderr.diffusion.surface_axial"),
    "sigma a list of words": (_json(lambda i: i["data"].update(sigma=["a"])),
                              "fit.json: data.sigma"),
    "sigma ragged": (_json(lambda i: i["data"].update(sigma=[[1, [2]]])),
                     "fit.json: data.sigma"),
    "kind bogus": (_json(lambda i: i["data"].update(kind="bogus")), "fit.json: data.kind"),
    "fit.json nested 100000 deep": (lambda f: (f / "fit.json").write_text(
        "[" * 100_000 + "]" * 100_000), "fit.json is nested too deeply"),
}


def test_the_consistent_folder_reads_back(joint):
    back = load_fit(joint)
    assert back.values[NAMES[0]] == 31.3 and back.section_model.t_h == 1.5


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_an_inconsistent_fit_folder_is_refused_naming_the_file(joint, tmp_path, damage):
    folder = tmp_path / "joint"
    shutil.copytree(joint, folder)
    edit, words = DAMAGES[damage]
    edit(folder)
    with pytest.raises(ValueError, match=str(folder)) as info:
        load_fit(folder)
    assert words in str(info.value)
