"""The model fit: recovery through a camera, basin, image path, model-error honesty,
executors, pickling and bad inputs.

Tolerances are the feasibility study's (studies/inverse-fit.md) with margin: with 5 % noise
on a 5 h, 345-pixel diagram the parameter sds are D 0.13-0.17 mm^2/h, A_k 0.02-0.03 mm/h,
B_k 0.02 mm/h, h 0.015 mm, so D 0.5, A 0.2, B 0.1, h 0.08 are 3-10 sd: they fail on a bias
(a wrong camera model, a missing polish, a wrong Jacobian), not on the noise draw. The
truth is a 345 x (16 + 12) vanleer solve, the fit's grid 172 x (6 + 4) kappa (no inverse
crime there); the default polish runs on 600 x (28 + 21) rational3 (the model-error test's
truth is solved there, as it was on the former polish grid 345 x (16 + 12) vanleer: with the
truth on 345 x (16 + 12) and the polish on 600 x (28 + 21), D came out 30.45 against 30).
"""

import pickle
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from mol_drum import Grid, Scene, solve
from mol_drum.analysis.diagram import Diagram
from mol_drum.inverse import FitResult, Free, Photometry, camera_diagram, fit, load_fit
from mol_drum.inverse.fitting import POLISH_GRID, FitLimits, Polish
from mol_drum.model import paths
from mol_drum.verification.inverse_recovery import CAMERA, TRUTH
from mol_drum.verification.inverse_recovery import tolerance as _tol

CAMERA = {k: v for k, v in CAMERA.items() if k not in ("seed", "pixel_mm")}


@pytest.fixture(scope="module")
def truth_run():
    return solve(TRUTH, Grid(345, 16, 12), scheme="vanleer")


@pytest.fixture(scope="module")
def data(truth_run):
    return camera_diagram(truth_run, seed=7, **CAMERA)


@pytest.fixture(scope="module")
def recovered(data):
    return fit(data, Scene.paper(), photometry=Photometry(blur_mm=1.5))


@pytest.mark.slow
def test_recovery_through_blur_affine_and_noise(recovered):
    res = recovered
    # the one warning: the finer-grid check moved parameters by more than 0.5 sd
    assert res.converged
    assert [w for w in res.warnings if "finer-grid check moved" not in w] == []
    for name, tol in ((n, _tol(n)) for n in res.settings.free):
        assert abs(res.values[name] - paths.get(TRUTH, name)) < tol, name
    assert res.values["photometry.offset"] == pytest.approx(0.15, rel=0.02)
    assert res.values["photometry.gain"] == pytest.approx(0.70, rel=0.02)
    assert abs(res.chi2_dof - 1) < 0.05
    # the fitted scene is the truth's kind of scene, runnable, with the tie applied
    assert res.scene.diffusion.surface_radial == res.scene.diffusion.surface_axial
    assert res.scene.duration == pytest.approx(5.0)
    # uncertainties are the noise-level ones (study: D 0.13, A 0.02, h 0.0135)
    assert 0.05 < res.stderr["diffusion.surface_axial"] < 0.4
    assert 0.005 < res.stderr["geometry.surface_thickness"] < 0.05
    assert res.correlation["diffusion.surface_axial"]["diffusion.surface_axial"] == \
        pytest.approx(1.0)
    # the optimiser's Jacobians after the first are Broyden updates (no solves): at least
    # two Jacobians, each one solve with the 10 scene parameters' sensitivities (10 solves
    # each with jacobian="fd": 40 solves in all), one solve per residual, the thickness
    # profile, the check, the polish grid's Jacobian by differences (10 solves) and the
    # polish steps (23 solves measured)
    assert res.diagnostics["broyden_updates"] >= 1
    assert 2 + res.diagnostics["nfev"] + 10 <= res.n_solves < 30


@pytest.mark.slow
def test_polish_lowers_the_fine_grid_cost(recovered):
    check = recovered.diagnostics["check"]
    assert check["cost_final"] <= check["cost_at_fit"]
    assert check["steps_accepted"] >= 1


@pytest.mark.slow
def test_basin_hard_start_reaches_the_same_optimum(data, recovered):
    hard = {"diffusion.surface_axial": 82.0, "diffusion.surface_radial": 82.0,
            "flow.A": tuple(0.7 * a for a in TRUTH.flow.A), "flow.B": (0.0,) * 4,
            "geometry.surface_thickness": 6.0}
    res = fit(data, Scene.paper(), photometry=Photometry(blur_mm=1.5), start=hard,
              polish=None)
    assert res.settings.start["diffusion.surface_axial"] == 82.0
    assert any("polish=None" in w for w in res.warnings)
    for name, v in recovered.diagnostics["coarse"].items():
        assert res.values[name] == pytest.approx(v, rel=1e-3, abs=2e-3), name


@pytest.mark.slow
def test_image_path_reads_back_and_fits(tmp_path, data):
    from PIL import Image

    lo, hi = data.values.min(), data.values.max()
    q = np.round((data.values - lo) / (hi - lo) * 65535).astype(np.uint16)
    Image.fromarray(q).save(tmp_path / "st.png")
    img = Diagram.from_image(tmp_path / "st.png", x_mm=(0.0, 345.0), t_h=(-1 / 240, 5 + 1 / 240),
                             sigma=0.035 / (hi - lo))
    assert np.allclose(img.x, data.x, rtol=0, atol=1e-9)
    assert np.allclose(img.t, data.t, rtol=0, atol=1e-9)
    assert (np.max(np.abs(img.values * (hi - lo) + lo - data.values))
            <= 0.5 / 65535 * (hi - lo) * 1.0001)
    free = ("diffusion.surface_axial", "flow.A[0]", "geometry.surface_thickness")
    res = fit(img, TRUTH.replace(**{"diffusion.surface_axial": 30.0, "flow.A[0]": 20.0,
                                    "geometry.surface_thickness": 3.6}),
              free=free, start="scene", photometry=Photometry(blur_mm=1.5), polish=None)
    for name in free:
        assert abs(res.values[name] - paths.get(TRUTH, name)) < _tol(name), name
    assert abs(res.chi2_dof - 1) < 0.05


@pytest.fixture(scope="module")
def inner_data():
    truth = Scene.paper().replace(**{"diffusion.inner_axial": 2.0,
                                     "diffusion.inner_radial": 2.0})
    # on the default polish's grid and scheme, as the truth was on the former polish's: the
    # test is about the missing physics, not about a grid bias of the truth itself
    return camera_diagram(solve(truth), seed=3, **CAMERA)


@pytest.mark.slow
def test_model_error_is_flagged_and_freeing_it_recovers_D(inner_data):
    """Inner-layer diffusion 2 mm^2/h in the data, 0 in the model: D comes out ~25 % high
    with a chi2/dof of ~1.04 (13 sd above 1), which only the chi2 warning shows; freeing
    D_i (tied D_r^i = D_x^i) and polishing recovers D within 0.3 (study: +0.01)."""
    free = ("diffusion.surface_axial", "flow.A", "geometry.surface_thickness")
    bad = fit(inner_data, Scene.paper(), free=free, photometry=Photometry(blur_mm=1.5))
    assert bad.chi2_dof > 1.02
    warning = [w for w in bad.warnings if "chi2/dof" in w]
    assert warning and "freeing diffusion.inner" in warning[0]
    assert bad.values["diffusion.surface_axial"] > 33           # the bias the paper met
    good = fit(inner_data, Scene.paper(),
               free=Free(free + ("diffusion.inner_axial",),
                         tie={"diffusion.surface_radial": "diffusion.surface_axial",
                              "diffusion.inner_radial": "diffusion.inner_axial"}),
               photometry=Photometry(blur_mm=1.5), start=bad.scene)
    assert abs(good.values["diffusion.surface_axial"] - 30) < 0.3
    assert abs(good.values["diffusion.inner_axial"] - 2) < 0.3
    assert abs(good.values["flow.A[0]"] - 20) < 0.2
    assert abs(good.chi2_dof - 1) < 0.05 and not any("chi2" in w for w in good.warnings)


def _small_fit(data, executor=None, **kw):
    short = data.window(t=(0, 1.0))
    return fit(short, TRUTH.replace(**{"diffusion.surface_axial": 30.0, "flow.A[0]": 20.0}),
               free=("diffusion.surface_axial", "flow.A[0]"), start="scene",
               photometry=Photometry(blur_mm=1.5), polish=None, executor=executor, **kw)


@pytest.mark.slow
def test_process_pool_is_bitwise_serial(data):
    serial = _small_fit(data)
    with ProcessPoolExecutor(2) as pool:
        parallel = _small_fit(data, executor=pool)
    assert serial.values == parallel.values
    assert serial.stderr == parallel.stderr
    assert np.array_equal(serial.model.values, parallel.model.values)
    assert serial.n_solves == parallel.n_solves


@pytest.mark.slow
def test_pickling_and_saving(tmp_path, data, truth_run):
    res = _small_fit(data)
    for obj in (TRUTH, Grid(172, 6, 4), truth_run, res):
        back = pickle.loads(pickle.dumps(obj))
        assert type(back) is type(obj)
    back = pickle.loads(pickle.dumps(res))
    assert back.values == res.values and back.model == res.model
    res.save(tmp_path / "fit")
    names = sorted(p.name for p in (tmp_path / "fit").iterdir())
    assert names == sorted(["fit.json", "scene_fitted.toml", "residuals.csv",
                            "model_diagram.csv", "fit.png", "provenance.json"])
    loaded = load_fit(tmp_path / "fit")
    assert isinstance(loaded, FitResult)
    assert loaded.values == res.values and loaded.stderr == res.stderr
    assert loaded.model == res.model and loaded.scene == res.scene
    assert np.allclose(loaded.data.values, res.data.values, atol=1e-12)
    with pytest.raises(ValueError, match="already holds a mol_drum fit"):
        res.save(tmp_path / "fit")
    # the fitted scene runs
    assert solve(loaded.scene, Grid(23, 2, 2)).diagram.shape[0] > 1


def test_short_record_warns_for_a_free_thickness(data):
    short = data.window(t=(0, 0.5))
    res = fit(short, TRUTH, free=("geometry.surface_thickness",), start="scene",
              photometry=Photometry(blur_mm=1.5), polish=None, limits=FitLimits(max_nfev=3))
    assert any("short for a free geometry.surface_thickness" in w for w in res.warnings)
    assert res.stderr["geometry.surface_thickness"] > 0.1      # study: 0.56 mm from 30 min


def test_bound_hit_warns(data):
    short = data.window(t=(0, 0.5))
    res = fit(short, TRUTH, free=Free(("diffusion.surface_axial",),
                                      bounds={"diffusion.surface_axial": (20.0, 25.0)}),
              start={"diffusion.surface_axial": 22.0}, polish=None,
              photometry=Photometry(blur_mm=1.5), limits=FitLimits(max_nfev=5))
    assert res.values["diffusion.surface_axial"] == pytest.approx(25.0)
    assert any("diffusion.surface_axial = 25 at its upper bound 25" in w
               for w in res.warnings)
    # flagged in diagnostics and in the summary, its ± one-sided
    assert res.diagnostics["at_bound"] == {"diffusion.surface_axial":
                                           {"side": "upper", "bound": 25.0}}
    line = next(ln for ln in res.summary().splitlines()
                if ln.strip().startswith("diffusion.surface_axial"))
    assert "one-sided: at its upper bound 25, -" in line
    assert "one-sided" not in res.summary().split("photometry.offset")[1].splitlines()[0]


@pytest.mark.parametrize("kw, word", [
    (dict(free=("diffusion.nonsense",)), "unknown parameter path 'diffusion.nonsense'"),
    (dict(free=("diffusion.interface",)), "not numeric"),
    (dict(free=("diffusion.surface_axial",), start={"diffusion.surface_axial": float("nan")}),
     "diffusion.surface_axial"),
    (dict(free=("diffusion.surface_axial",), start={"diffusion.surface_axial": -1.0}),
     "surface_axial"),
    (dict(free=("flow.A",), bounds={"flow.A": (1.0, 0.0)}), "bounds"),
    (dict(free=("diffusion.surface_radial",), tie={"diffusion.surface_radial":
                                                   "diffusion.surface_axial"}),
     "free and tied"),
    (dict(solver="kappa"), "solver"),
    (dict(photometry="blur"), "photometry"),
    (dict(polish=POLISH_GRID.to_dict()), "polish"),
    (dict(limits=(30, 600)), "limits"),
])
def test_bad_inputs(data, kw, word):
    with pytest.raises(ValueError, match=word):
        fit(data.window(t=(0, 0.1)), TRUTH, **_with_free(kw))


def _with_free(kw):
    """``kw`` with its free, tie and bounds as one ``free=Free(...)`` (built here, inside
    the caller's ``pytest.raises``: a bad tie or bound is refused by Free itself)."""
    kw = dict(kw)
    if "free" in kw:
        kw["free"] = Free(kw.pop("free"), **{k: kw.pop(k) for k in ("tie", "bounds", "steps")
                                             if k in kw})
    return kw


@pytest.mark.parametrize("kw, word", [
    (dict(scheme="nope"), "scheme"), (dict(max_nfev=0), "max_nfev"),
    (dict(polish_steps=-1), "polish_steps"), (dict(time_budget_s=0), "time_budget_s"),
    (dict(tie=[("diffusion.surface_radial", "flow.A[0]")]), "tie"),
    (dict(bounds={"flow.A": (1.0, 0.0)}), "bounds"),
    (dict(steps={"flow.A": 0.0}), "steps"),
])
def test_the_former_flat_keywords_warn_and_are_checked(data, kw, word):
    with pytest.warns(DeprecationWarning, match=f"{next(iter(kw))}= -> "), \
            pytest.raises(ValueError, match=word):
        fit(data.window(t=(0, 0.1)), TRUTH, **kw)
    with pytest.raises(TypeError, match="polish_grid"):
        fit(data.window(t=(0, 0.1)), TRUTH, polish_grid=POLISH_GRID)


def test_free_carries_the_parameters_settings_and_resolves_the_default_tie():
    from mol_drum.inverse.settings import DEFAULT_FREE, DEFAULT_TIE, free_of

    assert Free() == Free(DEFAULT_FREE) and Free().tie == DEFAULT_TIE
    assert Free("flow.A").paths == ("flow.A",)
    # D_r^s freed: the default tie D_r^s = D_x^s is dropped; tie={} is none at all
    assert Free(("diffusion.surface_radial", "flow.A")).tie == {}
    assert Free(("flow.A",), tie={}).tie == {}
    got = Free(["flow.A"], bounds={"flow.A": [0, 50]}, steps={"flow.A": 1})
    assert got.bounds == {"flow.A": (0.0, 50.0)} and got.steps == {"flow.A": 1.0}
    # the deprecated flat keywords build the same value; tie=None meant no tie
    assert free_of(("flow.A",), {"bounds": {"flow.A": (0, 50)}, "steps": {"flow.A": 1}}) \
        == Free(("flow.A",), bounds={"flow.A": (0, 50)}, steps={"flow.A": 1})
    assert free_of(("flow.A",), {"tie": None}).tie == {}
    assert free_of(got, {}) is got
    with pytest.raises(ValueError, match="give bounds, tie to free=Free"):
        free_of(got, {"tie": {}, "bounds": {}})


@pytest.mark.parametrize("kw, word", [
    (dict(paths=()), "free must name at least one parameter"),
    (dict(paths=("flow.A", 3)), "free must name"), (dict(paths=5), "free must be"),
    (dict(paths="duration"), "not a physical parameter"),
    (dict(tie=[("a", "b")]), "tie must be a dict"), (dict(tie={"a": 1}), "tie must be"),
    (dict(bounds=(0, 1)), "bounds must be a dict"),
    (dict(bounds={"flow.A": (1.0, 0.0)}), r"bounds\['flow.A'\]"),
    (dict(bounds={"flow.A": "0,1"}), r"bounds\['flow.A'\] must be two numbers"),
    (dict(steps={"flow.A": -1.0}), r"steps\['flow.A'\] = -1.0 is out of range"),
    (dict(steps={"flow.A": "0.1"}), r"steps\['flow.A'\] must be a number"),
])
def test_free_checks_itself(kw, word):
    with pytest.raises(ValueError, match=word):
        Free(**kw)


def test_fit_study_takes_free_and_its_former_flat_keywords_warn():
    """fit_study's tie=, bounds=, steps= are Free's now: warned and checked before any solve;
    a keyword that fit_study never took is a TypeError."""
    from mol_drum.inverse import Record, fit_study

    x, t = np.linspace(0.5, 344.5, 20), np.linspace(0.0, 0.1, 4)
    rec = Record(Diagram(x, t, np.full((4, 20), 0.5), sigma=0.01), TRUTH, name="r")
    with pytest.warns(DeprecationWarning, match="tie= -> free="), \
            pytest.raises(ValueError, match="tie must be a dict"):
        fit_study([rec], tie="D=A")
    with pytest.raises(ValueError, match="give tie to free=Free"), \
            pytest.warns(DeprecationWarning):
        fit_study([rec], free=Free(("flow.A",)), tie={})
    with pytest.raises(TypeError, match="scheme"):
        fit_study([rec], scheme="kappa")
    with pytest.raises(ValueError, match="not a physical parameter"):
        fit_study([rec], free=("observe.diagram_every",))


def test_the_flat_keywords_map_onto_the_component_objects():
    from mol_drum import Solver
    from mol_drum.analysis.cross_section import CrossSection
    from mol_drum.inverse.settings import from_flat_keywords

    section = CrossSection(np.arange(3.0), np.arange(2.0), np.zeros((2, 3)), t_h=1.0)
    camera = Photometry(blur_mm=0.5)
    old = dict(scheme="upwind", rtol=1e-4, polish_scheme="koren", polish_steps=1,
               cross_section_photometry=camera, max_nfev=9, time_budget_s=5.0,
               basins=False, broyden=False)
    with pytest.warns(DeprecationWarning):
        got = from_flat_keywords(old, None, Grid(40, 3, 2), section, None)
    fit_solver = Solver(scheme="upwind", rtol=1e-4)
    assert got == (fit_solver, Polish(Grid(40, 3, 2), fit_solver.replace(scheme="koren"), 1),
                   (section, camera), FitLimits(9, 5.0, basins=False, broyden=False))
    new = from_flat_keywords({}, fit_solver, Polish(Grid(40, 3, 2),
                                                    fit_solver.replace(scheme="koren"), 1),
                             (section, camera), FitLimits(9, 5.0, False, False))
    assert new == got
    assert from_flat_keywords({}, None, Polish(), None, None)[1].solver \
        == Solver(scheme="rational3")           # the fit's Solver, the default scheme


def test_noise_free_data_needs_sigma(truth_run):
    clean = Diagram.from_result(truth_run).window(t=(0, 0.1))
    flat = Diagram(clean.x, clean.t, np.zeros(clean.shape))
    with pytest.raises(ValueError, match="noise level is 0"):
        fit(flat, TRUTH, free=("diffusion.surface_axial",), start="scene")


def test_jacobian_columns(data):
    """FD columns at steps s and s/2 agree (the steps are in the linear range), and the
    analytic offset and gain columns equal finite differences of the residual."""
    from mol_drum.inverse.forward import Forward, Record
    from mol_drum.inverse.parameters import ParameterSpec
    from mol_drum.numerics.method import Solver
    from mol_drum.run.progress import as_progress

    short = data.window(t=(0, 1.0))
    spec = ParameterSpec.build(TRUTH, ("diffusion.surface_axial", "flow.A[0]",
                                       "geometry.surface_thickness"), {})

    def forward(spec):
        rec = Record("diagram", short, 0.035, Photometry(blur_mm=1.5), (0.0, 345.0))
        return Forward([rec], TRUTH, spec, (), Grid(172, 6, 4), Solver(scheme="kappa"),
                       None, as_progress(None))

    fwd = forward(spec)
    theta = np.r_[spec.values(TRUTH), 0.15, 0.70]
    J = fwd.jacobian(theta)
    half = forward(ParameterSpec(spec.names, {}, spec.lower, spec.upper, spec.steps / 2))
    J2 = half.jacobian(theta)
    for j in range(3):
        rel = np.linalg.norm(J[:, j] - J2[:, j]) / np.linalg.norm(J[:, j])
        assert rel < 0.05, spec.names[j]
    r0 = fwd.residual(theta)
    for j, h in ((3, 1e-4), (4, 1e-4)):
        th = theta.copy()
        th[j] += h
        fd = (fwd.residual(th) - r0) / h
        assert np.allclose(fd, J[:, j], rtol=1e-6, atol=1e-6 * np.abs(J[:, j]).max())


@pytest.mark.slow
def test_identifiability_report(recovered):
    """The study: columns scaled to unit norm span 1 -> 0.18, and the weakest direction is
    D against offset and gain (the photometric calibration trades against diffusion)."""
    sv = recovered.diagnostics["singular_values"]
    assert sv[0] == pytest.approx(1.0) and 0.01 < sv[-1] < 0.5
    weak = recovered.diagnostics["weakest_direction"]
    top = sorted(weak, key=lambda n: -abs(weak[n]))[:3]
    assert set(top) >= {"photometry.offset", "photometry.gain"}
    assert "weakest direction" in recovered.summary()


@pytest.mark.slow
def test_free_pulse_centres(data):
    """initial.centres can be freed (the default Pulses spell theirs out): 0.3 mm offsets
    come back to the truth within 0.05 mm from a 30 min record (noise sd ~0.01 mm)."""
    short = data.window(t=(0, 0.5))
    L = TRUTH.geometry.length
    true_c = TRUTH.initial.centres_mm(L)
    res = fit(short, TRUTH, free=("initial.centres",), photometry=Photometry(blur_mm=1.5),
              start={"initial.centres": tuple(true_c + 0.3)}, polish=None)
    got = np.array([res.values[f"initial.centres[{k}]"] for k in range(7)])
    assert np.max(np.abs(got - true_c)) < 0.05
    assert res.scene.initial.centres == pytest.approx(tuple(got))


@pytest.mark.parametrize("kw, word", [
    # a tie that makes the scene invalid is refused before any solve (reliability-2 N14:
    # it was refused at the first trial scene)
    (dict(free=("diffusion.surface_axial",),
          tie={"geometry.surface_thickness": "diffusion.surface_axial"}),
     "with the ties applied, .*surface_thickness"),
    (dict(free=("diffusion.surface_axial",),
          tie={"diffusion.surface_radial": "diffusion.inner_axial",
               "diffusion.inner_axial": "diffusion.surface_radial"}),
     "a target and a source"),
    (dict(free=("diffusion.surface_axial",),
          tie={"diffusion.surface_radial": "diffusion.surface_radial"}), "tied to itself"),
    (dict(free=("flow.A[0]",), tie={"flow.A": "flow.B"}), "free and tied"),
    # bounds outside the physical range (N18: D from -10 was accepted)
    (dict(free=("diffusion.surface_axial",), bounds={"diffusion.surface_axial": (-10, 50)}),
     r"valid range \[0, 1e\+08\] of 'diffusion.surface_axial'"),
    (dict(free=("geometry.surface_thickness",),
          bounds={"geometry.surface_thickness": (0.0, 5.0)}), "valid range"),
])
def test_bad_ties_and_bounds_are_refused_before_any_solve(monkeypatch, kw, word):
    import mol_drum.inverse.fitting as fit_module

    def no_solve(*a, **k):
        raise AssertionError("solved before the inputs were checked")
    monkeypatch.setattr(fit_module, "solve", no_solve, raising=False)
    x, t = np.linspace(0.5, 344.5, 20), np.linspace(0.0, 0.1, 4)
    tiny = Diagram(x, t, np.random.default_rng(0).uniform(0, 1, (4, 20)))
    with pytest.raises(ValueError, match=word):
        fit(tiny, TRUTH, **_with_free(kw))


def test_a_tied_free_source_is_bounded_where_its_target_is_valid():
    """A thickness tied to A_1 (legal, if odd) keeps the free A_1 inside the thickness's
    fit range, so that no trial scene is invalid."""
    from mol_drum.inverse.parameters import ParameterSpec
    from mol_drum.model.meta import param_info

    scene = TRUTH.replace(**{"flow.A[0]": 3.0})
    spec = ParameterSpec.build(scene, ("flow.A[0]",),
                               tie={"geometry.surface_thickness": "flow.A[0]"})
    lo, hi = param_info("geometry.surface_thickness").fit_range(scene)
    assert (spec.lower[0], spec.upper[0]) == (lo, hi)
    assert np.isfinite(hi) and lo > -1e8


def test_scene_fitted_keeps_the_whole_solver_of_the_fit_or_its_polish(tmp_path, data):
    from mol_drum import Solver
    from mol_drum.io.scenefile import read_scene_file

    solver = Solver(scheme="upwind", options={"krylov_dim": 7})
    short = data.window(t=(0, 0.25))
    for polish, expected in ((None, solver),
                             (Polish(Grid(86, 3, 2), steps=0), solver.replace(scheme="rational3"))):
        res = fit(short, TRUTH, free=("diffusion.surface_axial",), start="scene",
                  photometry=Photometry(blur_mm=1.5), polish=polish,
                  limits=FitLimits(max_nfev=2, basins=False), solver=solver)
        res.save(tmp_path / str(polish))
        saved = read_scene_file(tmp_path / str(polish) / "scene_fitted.toml")
        assert saved.solver == expected


def test_photometry_declares_its_parameters_with_meta_param():
    import dataclasses

    from mol_drum.inverse import forward
    from mol_drum.model.meta import infos

    info = {i.name: i for i in infos(Photometry)}
    assert list(info) == [f.name for f in dataclasses.fields(Photometry)]
    assert info["blur_mm"].unit == "mm" and info["affine"].allowed == ("fit", "varpro", "fixed")
    cams = forward.camera_parameters()
    assert set(cams) == {"photometry.blur_mm", "cross_section.blur_mm"}
    assert cams["cross_section.blur_mm"].fit_range(None) == (0.0, 20.0)
    assert cams["photometry.blur_mm"].step(3.0) == 0.05
    with pytest.warns(DeprecationWarning, match="CAMERA_PARAMETERS"):
        assert forward.CAMERA_PARAMETERS["photometry.blur_mm"] == ((0.0, 20.0), 0.05)
    for kw, word in ((dict(blur_mm=-1.0), "blur_mm"), (dict(gain=0.0), "gain"),
                     (dict(exposure="row", affine="varpro"), "exposure"),
                     (dict(illumination="cubic"), "illumination")):
        with pytest.raises(ValueError, match=word):
            Photometry(**kw)


def test_a_fit_that_cannot_fit_in_memory_is_refused_before_any_solve(monkeypatch):
    """The memory of the whole fit (its largest solve, the Jacobian and its copies) is
    checked before the first solve, as every command's is."""
    from mol_drum.analysis.diagram import Diagram

    rows, cols = 1500, 3000
    d = Diagram(np.linspace(0.0575, 344.9425, cols), np.linspace(0.0, 1.0, rows),
                np.zeros((rows, cols), dtype=float), sigma=0.01)

    def no_solve(*args, **kwargs):
        raise AssertionError("a solve was started")

    monkeypatch.setattr("mol_drum.inverse.forward.solve_task", no_solve)
    monkeypatch.setattr("mol_drum.run.budget.available_memory", lambda: 500 * 2**20)
    with pytest.raises(ValueError, match=r"this fit needs .* the largest part is the "
                                         r"Jacobian and its copies"):
        fit(d, Scene.paper().replace(duration=1.0), free=("diffusion.surface_axial",),
            start="scene", polish=None)
