"""Predictions with a fit's uncertainty (issue 27 item 3): FitResult.predict and
sweep(around=).

The analytic case reads the parameters back from the run's scene, so the expected sd is
g^T C g by hand (not by the code under test); the synthetic fit is a 1 h record on a
40 x (3 + 2) grid (about 1 s), whose prediction runs 70 h."""

import dataclasses
import types
import warnings

import numpy as np
import pytest

from mol_drum import Grid, Scene, solve
from mol_drum.batch import sweep
from mol_drum.batch.around import draw, scene_parameters, vary_around
from mol_drum.inverse import Photometry, camera_diagram, fit
from mol_drum.inverse.predict import Prediction, predict
from mol_drum.model.params import Observe

GRID = Grid(40, 3, 2)
TIE = {"diffusion.surface_radial": "diffusion.surface_axial"}
LONG = Observe(diagram_every=0.1, snapshots=())


def linear_measure(result):
    """2 D_r^s - 3 A_1 + 7: D_r^s follows D by the tie, so this is 2 D - 3 A_1 + 7."""
    s = result.scene
    return 2.0 * s.diffusion.surface_radial - 3.0 * s.flow.A[0] + 7.0


@pytest.fixture(scope="module")
def synthetic_fit():
    truth = Scene(duration=1.0)
    data = camera_diagram(solve(truth, GRID), pixel_mm=4.0, blur_mm=0.0, noise=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fit(data, truth, free=("diffusion.surface_axial", "flow.A[0]"), grid=GRID,
                   polish=None, photometry=Photometry(blur_mm=0.0))


def _with_covariance(res, sd_d, sd_a, rho):
    """``res`` with a chosen covariance of D and A_1 (camera entries kept)."""
    cov = {a: dict(row) for a, row in res.covariance.items()}
    d, a = "diffusion.surface_axial", "flow.A[0]"
    cov[d][d], cov[a][a] = sd_d ** 2, sd_a ** 2
    cov[d][a] = cov[a][d] = rho * sd_d * sd_a
    return dataclasses.replace(res, covariance=cov)


def test_linear_stderr_is_the_analytic_propagation(synthetic_fit):
    res = _with_covariance(synthetic_fit, 1.5, 0.2, 0.6)
    p = res.predict(linear_measure, 0.5)
    g = np.array([2.0, -3.0])
    c = np.array([[1.5 ** 2, 0.6 * 1.5 * 0.2], [0.6 * 1.5 * 0.2, 0.2 ** 2]])
    assert isinstance(p, Prediction) and p.samples is None
    assert p.parameters == ("diffusion.surface_axial", "flow.A[0]")   # no camera parameter
    assert p.gradient["diffusion.surface_axial"] == pytest.approx(2.0, rel=1e-9)
    assert p.gradient["flow.A[0]"] == pytest.approx(-3.0, rel=1e-9)
    assert p.stderr == pytest.approx(np.sqrt(g @ c @ g), rel=1e-9)
    d, a = res.values["diffusion.surface_axial"], res.values["flow.A[0]"]
    assert p.value == pytest.approx(2 * d - 3 * a + 7, rel=1e-12)
    assert p.n_solves == 5 and p.duration == 0.5


def test_sample_from_given_samples_is_their_spread(synthetic_fit):
    rng = np.random.default_rng(3)
    rows = rng.normal([30.0, 20.0], [1.0, 0.1], size=(12, 2))
    p = synthetic_fit.predict(linear_measure, 0.5, method="sample", samples=rows)
    expect = 2 * rows[:, 0] - 3 * rows[:, 1] + 7
    np.testing.assert_allclose(p.samples, expect, rtol=1e-12)
    assert p.stderr == pytest.approx(expect.std(ddof=1), rel=1e-12)
    # columns of every fitted value: the camera's are dropped; n takes the first rows
    full = np.column_stack([rows, np.ones((12, 2))])
    q = synthetic_fit.predict(linear_measure, 0.5, method="sample", samples=full, n=5)
    np.testing.assert_allclose(q.samples, expect[:5], rtol=1e-12)
    # a posterior object: its columns found by name, in any order
    posterior = types.SimpleNamespace(samples=rows[:, ::-1],
                                      names=("flow.A[0]", "diffusion.surface_axial"))
    r = synthetic_fit.predict(linear_measure, 0.5, method="sample", samples=posterior)
    np.testing.assert_allclose(r.samples, expect, rtol=1e-12)


def test_an_executor_gives_the_serial_numbers(synthetic_fit):
    from concurrent.futures import ProcessPoolExecutor

    serial = synthetic_fit.predict("uniform_time", 70.0, observe=LONG, batch=2)
    with ProcessPoolExecutor(2) as pool:
        pooled = synthetic_fit.predict("uniform_time", 70.0, observe=LONG, batch=2,
                                       executor=pool)
    assert pooled.value == serial.value and pooled.stderr == serial.stderr


def test_linear_and_sample_agree_on_a_near_linear_observable(synthetic_fit):
    lin = synthetic_fit.predict("uniform_time", 70.0, observe=LONG)
    smp = synthetic_fit.predict("uniform_time", 70.0, method="sample", n=400, seed=1,
                                observe=LONG)
    assert 40 < lin.value < 70 and lin.unit == "h"
    assert smp.value == lin.value and smp.failed == 0 and smp.samples.shape == (400,)
    # the sd of 400 draws has a relative sampling error of 1/sqrt(800) = 3.5 %: 4 of them
    assert smp.stderr == pytest.approx(lin.stderr, rel=0.15)
    assert abs(smp.mean - lin.value) < 4 * lin.stderr / np.sqrt(400)
    # the tolerance is passed on: a looser one is reached earlier
    assert synthetic_fit.predict("uniform_time", 70.0, observe=LONG, tol=0.2).value < lin.value


def test_sweep_around_a_fit_draws_the_scene_parameters_with_the_ties(synthetic_fit):
    s = sweep(None, grid=GRID, around=synthetic_fit, n=6, seed=4, measure=_read_scene)
    names, theta = draw(synthetic_fit, 6, 4)
    assert names == ["diffusion.surface_axial", "flow.A[0]"]
    assert s.vary == tuple(names) and s.zipped and not s.errors
    for k, value in enumerate(s.values):
        np.testing.assert_allclose(value[:2], theta[k], rtol=1e-12)
        assert value[2] == value[0]                       # D_r^s = D by the fit's tie
    assert vary_around(synthetic_fit, 6, 4)["flow.A[0]"] == theta[:, 1].tolist()


def test_sweep_around_takes_any_fit_like_object_and_a_longer_base_scene():
    scene = Scene(duration=1.0)
    fake = types.SimpleNamespace(
        scene=scene, values={"diffusion.surface_axial": 30.0, "photometry.gain": 0.7},
        covariance={"diffusion.surface_axial": {"diffusion.surface_axial": 4.0,
                                                "photometry.gain": 0.0},
                    "photometry.gain": {"diffusion.surface_axial": 0.0,
                                        "photometry.gain": 1e-4}})
    assert scene_parameters(fake) == ["diffusion.surface_axial"]
    s = sweep(scene.replace(duration=0.2), grid=GRID, around=fake, n=3, seed=0,
              measure=_read_scene)
    assert s.vary == ("diffusion.surface_axial",) and len(s.values) == 3
    assert all(v[2] != v[0] for v in s.values)            # no tie given: D_r^s stays
    assert all(v[3] == 0.2 for v in s.values)


def _read_scene(result):
    s = result.scene
    return np.array([s.diffusion.surface_axial, s.flow.A[0], s.diffusion.surface_radial,
                     s.duration])


@pytest.mark.parametrize("kw, word", [
    ({"measure": "no_such"}, "is not an observable"),
    ({"measure": "uniform_time", "tolerance": 0.1}, "do not fit uniform_time"),
    ({"measure": "uniform_time", "method": "mc"}, "method"),
    ({"measure": "uniform_time", "duration": -1.0}, "duration"),
    ({"measure": "uniform_time", "method": "sample", "samples": np.ones((4, 3))}, "samples"),
    ({"measure": "uniform_time", "method": "sample", "n": 0}, "n ="),
    ({"measure": "uniform_time", "batch": 0}, "batch"),
])
def test_bad_inputs_name_the_parameter(synthetic_fit, kw, word):
    kw = {"duration": 0.5, **kw}
    with pytest.raises(ValueError, match=word):
        predict(synthetic_fit, **kw)


def test_a_prediction_not_within_the_run_says_so(synthetic_fit):
    with pytest.raises(ValueError, match="raise duration"):
        synthetic_fit.predict("uniform_time", 1.0)


def test_bad_sweep_around_arguments(synthetic_fit):
    with pytest.raises(ValueError, match="go together"):
        sweep(None, grid=GRID, around=synthetic_fit)
    with pytest.raises(ValueError, match="not both"):
        sweep(None, {"diffusion.surface_axial": [1.0]}, GRID, around=synthetic_fit, n=2)
    with pytest.raises(ValueError, match="around must be a fit"):
        sweep(None, grid=GRID, around=object(), n=2)


def test_summary_names_the_method_and_the_gradient(synthetic_fit):
    p = synthetic_fit.predict(linear_measure, 0.5)
    text = p.summary()
    assert "linear" in text and "d/d diffusion.surface_axial: +2" in text


def _hand_prediction(method="linear", gradient=None):
    return Prediction("uniform_time", "h", 50.0, 0.8, None, method, ("a", "b"),
                      {"a": 2.0, "b": -1.0} if gradient is None else gradient, 70.0, 5, 0.1)


def test_with_systematics_is_the_gradient_times_each_variants_shift():
    from mol_drum.inverse.systematics import collect

    shifts = {"v1": {"a": 0.1, "b": 0.3, "camera": 5.0},      # 2(0.1) - 0.3 = -0.1
              "v2": {"a": 0.2, "b": 0.1, "camera": 0.0},      # 0.4 - 0.1 = +0.3
              "v3": {"a": float("nan"), "b": 0.1}}            # a not refitted: left out
    sys_ = collect({"a": 1.0, "b": 2.0, "camera": 0.5}, {"a": 0.1, "b": 0.1, "camera": 1.0},
                   shifts)
    pred = _hand_prediction()
    assert np.isnan(pred.systematic) and np.isnan(pred.total_stderr)
    out = pred.with_systematics(sys_)
    assert out.systematic_shifts == pytest.approx({"v1": -0.1, "v2": 0.3})
    spread = np.sqrt((0.1 ** 2 + 0.3 ** 2) / 2)
    assert out.systematic == pytest.approx(spread)
    assert out.total_stderr == pytest.approx(np.sqrt(0.8 ** 2 + spread ** 2))
    assert out.value == pred.value and out.stderr == pred.stderr
    assert "systematic ± 0.22 h from 2 variant(s) (largest +0.3, v2)" in out.summary()


def test_with_systematics_needs_the_linear_gradient_and_a_variant():
    from mol_drum.inverse.systematics import collect

    sys_ = collect({"a": 1.0}, {"a": 0.1}, {"v": {"a": 0.1}})
    with pytest.raises(ValueError, match="method='linear'"):
        Prediction("m", "", 1.0, 0.1, np.ones(3), "sample", ("a",), None, 1.0, 4,
                   0.1).with_systematics(sys_)
    with pytest.raises(ValueError, match="no variant that shifts every propagated"):
        _hand_prediction().with_systematics(sys_)          # b is in no variant
