"""Fits you can publish: the cross-section in the fit, the camera model, error bars for
correlated pixels, a second thickness basin, the time budget, the diagnostics, the camera
view of a run, and the fit's interfaces (solver=, progress).

The truths are coarse (230 x (8 + 6) vanleer) and the records short where the feature
allows it, so each fit takes seconds; the fits that need the whole 5 h are marked slow.
"""

import numpy as np
import pytest

from mol_drum import Grid, Observe, solve
from mol_drum.analysis.compare import compare
from mol_drum.analysis.cross_section import CrossSection
from mol_drum.inverse import Photometry, camera_diagram, camera_view, fit
from mol_drum.inverse.fitting import FitLimits, Polish
from mol_drum.numerics.method import Solver
from mol_drum.verification.coverage import camera_file_diagram
from mol_drum.verification.inverse_recovery import TRUTH

START = TRUTH.replace(**{"diffusion.surface_axial": 30.0, "diffusion.surface_radial": 30.0,
                         "flow.A[0]": 20.0})
TWO = ("diffusion.surface_axial", "flow.A[0]")


@pytest.fixture(scope="module")
def run_1h():
    return solve(TRUTH.replace(duration=1.0), Grid(230, 8, 6), scheme="vanleer")


def _two(data, **kw):
    kw.setdefault("photometry", Photometry(blur_mm=1.5))
    return fit(data, START, free=kw.pop("free", TWO), start="scene",
               polish=kw.pop("polish", None), **kw)


# ---------------------------------------------------------------- honest error bars
@pytest.fixture(scope="module")
def correlated_fit(run_1h):
    return _two(camera_file_diagram(run_1h, 3))


def test_correlated_pixels_widen_the_error_bars_and_are_named(correlated_fit):
    """A JPEG camera file whose noise was up-sampled (lag-1 correlation ~0.4): the sds are
    widened by the measured correlation, a warning says so, and the chi2 warning blames
    the noise model, not a model parameter."""
    res = correlated_fit
    em = res.diagnostics["error_model"]
    assert em["variance_inflation"]["diffusion.surface_axial"] > 2.0
    assert any("pixels are correlated" in w for w in res.warnings)
    chi2 = [w for w in res.warnings if w.startswith("chi2/dof")]
    assert chi2 and "noise model or the photometry is likely wrong" in chi2[0]
    assert "freeing" not in chi2[0] and "correlated pixels" in chi2[0]


def test_white_noise_error_bars_are_the_least_squares_ones(run_1h):
    res = _two(camera_diagram(run_1h, blur_mm=1.5, noise=0.035, seed=2))
    inflation = res.diagnostics["error_model"]["variance_inflation"]
    assert all(v == pytest.approx(1.0, abs=1e-9) for v in inflation.values())
    assert not any("correlated" in w for w in res.warnings)


def test_a_flat_fields_fixed_pattern_is_measured_and_widens_the_error_bars(run_1h):
    """A factor 1 + eps_x per column on every row (a flat field's grain, sd 2 %): the fit
    measures the pattern's sd from its residuals and the error bars grow with it."""
    clean = camera_diagram(run_1h, blur_mm=1.5, noise=0.035, seed=2)
    eps = 0.02 * np.random.default_rng(4).standard_normal(clean.x.size)
    patterned = clean.with_values(clean.values * (1 + eps[None, :]))
    plain, res = _two(clean), _two(patterned)
    found = res.diagnostics["error_model"]["pixel_correlation"]["photometry"]
    assert found["column_pattern_sd"] == pytest.approx(0.02, rel=0.3)
    assert plain.diagnostics["error_model"]["pixel_correlation"]["photometry"][
        "column_pattern_sd"] == 0.0
    D = "diffusion.surface_axial"
    assert res.stderr[D] > 1.2 * plain.stderr[D]         # 1.38x measured


@pytest.mark.slow
def test_finer_grid_shift_is_reported_in_sd_and_enters_the_error_bars(run_1h):
    res = _two(camera_diagram(run_1h, blur_mm=1.5, noise=0.035, seed=2),
               polish=Polish(Grid(345, 16, 12)))
    check, em = res.diagnostics["check"], res.diagnostics["error_model"]
    D = "diffusion.surface_axial"
    stat, grid = em["stderr_statistical"][D], em["stderr_grid"][D]
    shift = res.values[D] - res.diagnostics["coarse"][D]
    assert check["shift_sd"][D] == pytest.approx(shift / stat, rel=1e-6)
    assert grid == pytest.approx(abs(shift) / 3, rel=1e-6) and grid > 0
    assert res.stderr[D] == pytest.approx(np.hypot(stat, grid), rel=1e-9)
    assert "finer-grid check" in res.summary() and " sd" in res.summary()


# ---------------------------------------------------------------- time budget, start
def test_time_budget_ends_the_fit_with_a_message(run_1h):
    data = camera_diagram(run_1h, blur_mm=1.5, noise=0.035, seed=2)
    res = _two(data, limits=FitLimits(time_budget_s=1e-3))
    assert not res.converged and "time budget" in res.message
    assert any("time budget" in w for w in res.warnings)
    assert np.isfinite(res.values["diffusion.surface_axial"])


# ---------------------------------------------------------------- camera model
@pytest.mark.slow
def test_free_blur_removes_the_bias_of_a_wrong_blur(run_1h):
    """Data blurred by 2.2 mm, fitted with 1.5: D is off by several mm^2/h; with the blur
    free it comes back, and so does the blur."""
    data = camera_diagram(run_1h, blur_mm=2.2, noise=0.035, seed=7)
    wrong = _two(data)
    free = _two(data, free=TWO + ("photometry.blur_mm",))
    D = "diffusion.surface_axial"
    assert abs(wrong.values[D] - 33) > 2.0
    assert abs(free.values[D] - 33) < 1.2
    assert free.values["photometry.blur_mm"] == pytest.approx(2.2, abs=0.15)


@pytest.mark.slow
def test_flat_field_removes_the_bias_of_an_illumination_gradient(run_1h):
    """+-5 % illumination across x: with uniform photometry the B_k move; with
    illumination="linear" they come back, and the gradient is measured."""
    data = camera_diagram(run_1h, blur_mm=1.5, noise=0.035, seed=7)
    xi = (2 * data.x - 345.0) / 345.0
    data = data.with_values(data.values * (1 + 0.05 * xi)[None, :])
    free = ("diffusion.surface_axial", "flow.A", "flow.B")
    errs = []
    for illumination in ("uniform", "linear"):
        res = _two(data, free=free, photometry=Photometry(blur_mm=1.5,
                                                          illumination=illumination))
        errs.append(max(abs(res.values[f"flow.B[{k}]"] - TRUTH.flow.B[k]) for k in range(4)))
    assert errs[0] > 0.1 and errs[1] < 0.05
    assert res.values["photometry.gain_x1"] == pytest.approx(0.05 * 0.70, rel=0.25)


@pytest.mark.slow
def test_row_exposure_removes_the_bias_of_a_drifting_lamp(run_1h):
    """The exposure falls by 6 % over the hour (plus 1 % flicker per row): D comes out
    about 1 mm^2/h high (4 sd); with exposure="row" it is the drift-free fit's."""
    data = camera_diagram(run_1h, blur_mm=1.5, noise=0.035, seed=7)
    rng = np.random.default_rng(3)
    e = 1 - 0.06 * (data.t / data.t[-1] - 0.5) + 0.01 * rng.standard_normal(data.t.size)
    drifting = data.with_values(data.values * e[:, None])
    D = "diffusion.surface_axial"
    clean = _two(data).values[D]
    assert abs(_two(drifting).values[D] - clean) > 0.6
    row = _two(drifting, photometry=Photometry(blur_mm=1.5, exposure="row"))
    assert abs(row.values[D] - clean) < 0.15


# ---------------------------------------------------------------- joint fit
@pytest.mark.slow
def test_cross_section_pins_the_thickness_of_a_short_record():
    truth = TRUTH.replace(duration=1.5, observe=Observe(snapshots=(1.5,)))
    run = solve(truth, Grid(230, 8, 6), scheme="vanleer")
    data = camera_diagram(run, blur_mm=1.5, noise=0.035, seed=7)
    from scipy.interpolate import RegularGridInterpolator

    x, r = np.arange(345) + 0.5, 20 + (np.arange(80) + 0.5) * 0.25
    R, X = np.meshgrid(r, x, indexing="ij")
    phi = RegularGridInterpolator((run.r, run.x), run.snapshots[1.5], bounds_error=False,
                                  fill_value=None)(np.c_[R.ravel(), X.ravel()])
    noise = 0.05 * np.random.default_rng(1).standard_normal(R.shape)
    cs = CrossSection(x, r, phi.reshape(R.shape) + noise, t_h=1.5, sigma=0.05)
    start = START.replace(**{"geometry.surface_thickness": 3.0})
    free = TWO + ("geometry.surface_thickness",)
    h = "geometry.surface_thickness"
    alone = fit(data, start, free=free, start="scene", photometry=Photometry(blur_mm=1.5))
    joint = fit(data, start, free=free, start="scene", photometry=Photometry(blur_mm=1.5),
                cross_section=cs)
    print(f"sd(h): diagram alone {alone.stderr[h]:.4f} mm, with the section "
          f"{joint.stderr[h]:.4f} mm")
    assert alone.stderr[h] > 4 * joint.stderr[h]
    assert abs(joint.values[h] - 3.9) < 0.1
    assert set(joint.chi2_dof_records) == {"photometry", "cross_section"}
    assert joint.section_model.values.shape == cs.values.shape
    assert "cross-section" in joint.summary()
    assert len(joint.figure().axes) >= 6


# ---------------------------------------------------------------- basins
@pytest.mark.slow
def test_second_thickness_basin_is_searched():
    """Grainy data (noise 0.08): from h = 9.1 mm the local fit stays in a wrong basin at
    8.3 mm with chi2/dof 1.006 and no warning; the thickness profile finds the truth."""
    truth = TRUTH.replace(**{"flow.B": (0.0,) * 4, "geometry.surface_thickness": 4.2})
    data = camera_diagram(solve(truth, Grid(230, 8, 6), scheme="vanleer"), blur_mm=1.5,
                          noise=0.08, seed=1)
    free = ("diffusion.surface_axial", "flow.A", "geometry.surface_thickness")
    kw = dict(free=free, start={"geometry.surface_thickness": 9.1}, polish=None,
              photometry=Photometry(blur_mm=1.5))
    h = "geometry.surface_thickness"
    assert fit(data, truth, limits=FitLimits(basins=False), **kw).values[h] > 7
    res = fit(data, truth, **kw)
    assert abs(res.values[h] - 4.2) < 0.15
    assert res.diagnostics["second_basin"]["delta_chi2"] > 100


# ---------------------------------------------------------------- camera view, duration
def test_camera_view_and_compare_with_a_measured_diagram(run_1h):
    data = camera_diagram(run_1h, blur_mm=1.5, noise=0.035, seed=2).window(t=(0, 0.995))
    scene = START.replace(observe=Observe(diagram_every=1 / 60))
    res = fit(data, scene, free=TWO, start="scene", polish=None,
              photometry=Photometry(blur_mm=1.5))
    # the fitted scene's rows (every 1/60 h) reach the data's last row (119/120 h)
    run = solve(res.scene, Grid(172, 6, 4), scheme="kappa")
    assert run.diagram_times[-1] >= data.t[-1]
    # the run through the fit's camera is the fit's model, and res.camera_view uses it
    view = res.camera_view(solve(res.scene.replace(observe=Observe(diagram_every=1 / 120)),
                                 Grid(172, 6, 4), scheme="kappa"))
    assert np.max(np.abs(view.values - res.model.values)) < 2e-3
    direct = camera_view(run_1h, like=data, photometry=Photometry(blur_mm=1.5, offset=0.15,
                                                                  gain=0.70))
    assert np.std(direct.values - data.values) == pytest.approx(0.035, rel=0.05)
    c = compare(run_1h, data, view=lambda r, like: camera_view(
        r, like, photometry=Photometry(blur_mm=1.5, offset=0.15, gain=0.70)))
    assert c.diagram_l2 < 0.2 and c.times.size == data.t.size
    with pytest.raises(ValueError, match="view="):
        compare(run_1h, data)


# ---------------------------------------------------------------- interfaces
class _Recorder:
    def __init__(self):
        self.calls, self.closed = [], 0

    def update(self, done, total, **info):
        self.calls.append((done, total, info))

    def close(self):
        self.closed += 1


def test_progress_protocol_and_solver(run_1h):
    data = camera_diagram(run_1h, blur_mm=1.5, noise=0.035, seed=2).window(t=(0, 0.5))
    rec = _Recorder()
    res = _two(data, solver=Solver(scheme="upwind", rtol=1e-3), progress=rec)
    assert res.settings.solver.to_dict() == Solver(scheme="upwind", rtol=1e-3).to_dict()
    done = [c[0] for c in rec.calls]
    assert done == sorted(done) and done[-1] == res.n_solves
    assert all(t >= d for d, t, _ in rec.calls)
    assert {c[2]["unit"] for c in rec.calls} == {"solves"}
    assert {"start", "residual", "jacobian"} <= {c[2]["stage"] for c in rec.calls}
    assert rec.closed == 1
    one = FitLimits(max_nfev=1)
    assert _two(data, solver=Solver("upwind"), limits=one).settings.solver.scheme == "upwind"
    assert _two(data, limits=one).settings.solver.scheme == "kappa"   # the default
    with pytest.raises(ValueError, match="progress"):
        _two(data, progress=print)
