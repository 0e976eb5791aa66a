"""Issue 29 items 3-4: the polish on its own grid's Jacobian (bounded steps, an unconverged
polish in the error bars), parameters at a bound flagged one-sided, and the systematics
(variants, the spread, systematics.csv).

The fits are cheap: 1 h of the recovery truth on 86 x (3 + 2) cells (the truth solved on
the fit's grid, so only the camera's defect biases D), two free scene parameters.
"""

import math

import numpy as np
import pytest

from mol_drum import Grid, solve
from mol_drum.analysis.diagram import Diagram
from mol_drum.inverse import Photometry, camera_diagram, fit
from mol_drum.inverse.assemble import bound_flags
from mol_drum.inverse.polish import bounded_step as _bounded_step
from mol_drum.inverse.settings import FitLimits, Polish
from mol_drum.inverse.systematics import (
    FILE,
    VARIANTS,
    collect,
    read_systematics,
    variant_requests,
)
from mol_drum.numerics.method import Solver
from mol_drum.verification.inverse_recovery import TRUTH

D = "diffusion.surface_axial"
GRID, SOLVER = Grid(86, 3, 2), Solver(scheme="vanleer")
FINE = Grid(120, 4, 3)
START = TRUTH.replace(**{D: 31.0, "diffusion.surface_radial": 31.0, "flow.A[0]": 20.5})


@pytest.fixture(scope="module")
def run_1h():
    return solve(TRUTH.replace(duration=1.0), FINE, solver=SOLVER)


def _lamp(run, slope, noise=0.004, seed=3):
    """The camera record with a gain that rises linearly along x by ``slope`` (relative,
    from the middle to an end): a lamp on one side."""
    clean = camera_diagram(run, noise=0.0, blur_mm=1.5, offset=0.15, gain=0.7)
    phi = (clean.values - 0.15) / 0.7
    xi = 2 * (clean.x - clean.x[0]) / (clean.x[-1] - clean.x[0]) - 1
    v = 0.15 + 0.7 * (1 + slope * xi)[None, :] * phi
    v = v + noise * np.random.default_rng(seed).standard_normal(v.shape)
    return Diagram(clean.x, clean.t, v, kind="intensity", sigma=noise)


def _fit(data, polish=None, **kw):
    kw.setdefault("photometry", Photometry(blur_mm=1.5))
    return fit(data, START, free=kw.pop("free", (D, "flow.A[0]")), start="scene", grid=GRID,
               solver=SOLVER, polish=polish, limits=FitLimits(basins=False), **kw)


# ---------------------------------------------------------------- the polish's step
def test_bounded_step_stays_in_the_box_and_solves_the_others_again():
    J = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    r = np.array([1.0, -2.0, -1.0])          # unconstrained step (-1, 2) from x = (0.5, 0)
    x = np.array([0.5, 0.0])
    delta, gain = _bounded_step(J, r, x, np.array([0.0, 0.0]), np.array([1.0, 1.0]))
    # x0 stops on 0, x1 on 1 (the box), and the predicted gain is the exact one
    assert delta == pytest.approx([-0.5, 1.0])
    after = r + J @ delta
    assert gain == pytest.approx(0.5 * (r @ r - after @ after))
    free, g = _bounded_step(J, r, x, np.full(2, -np.inf), np.full(2, np.inf))
    assert free == pytest.approx([-1.0, 2.0]) and g > gain


def test_an_unconverged_polish_widens_the_error_by_its_next_step(run_1h):
    data = camera_diagram(run_1h, noise=0.004, blur_mm=1.5, offset=0.15, gain=0.7, seed=3)
    res = _fit(data.window(t=(0, 0.5)), polish=Polish(FINE, SOLVER, steps=0))
    check = res.diagnostics["check"]
    assert check["status"] == "steps" and check["converged"] is False
    stat = res.diagnostics["error_model"]["stderr_statistical"][D]
    grid = res.diagnostics["error_model"]["stderr_grid"][D]
    assert abs(check["remaining"][0]) > 0.5 * stat       # it would have moved D
    assert grid == pytest.approx(abs(check["remaining"][0]), rel=1e-9)   # no shift taken
    assert res.stderr[D] == pytest.approx(math.hypot(stat, grid), rel=1e-6)
    text = res.summary()
    assert "NOT converged" in text and "Polish.steps allows more" in text
    assert "raise" not in text
    # the grid shift here is 250 sd (86 -> 120 cells): four steps with the fine grid's own
    # Jacobian converge (measured: 2 steps leave 6 sd, 4 steps 0.1 sd)
    res2 = _fit(data.window(t=(0, 0.5)), polish=Polish(FINE, SOLVER, steps=4))
    assert res2.diagnostics["check"]["status"] == "converged"
    assert not any("did not converge" in w for w in res2.warnings)


# ---------------------------------------------------------------- bounds
def test_bound_flags_name_side_and_bound_and_warn():
    warnings = []
    got = bound_flags(["a", "b", "c"], [0.0, 5.0, 1e-4], [0.0, 0.0, 0.0], [10, 5.0, 20.0],
                      [0.05, 0.1, 0.05], [0.01, 0.2, 1e-9], warnings)
    assert got == {"a": {"side": "lower", "bound": 0.0}, "b": {"side": "upper", "bound": 5.0},
                   "c": {"side": "lower", "bound": 0.0}}     # c: within its step of 0
    assert len(warnings) == 1 and "c = 0.0001 at its lower bound 0" in warnings[0]
    assert bound_flags(["a"], [1.0], [0.0], [10.0], [0.05], [0.2], []) == {}


# ---------------------------------------------------------------- systematics
def test_the_variants_and_their_skips(run_1h):
    res = _fit(camera_diagram(run_1h, noise=0.004, blur_mm=1.5, offset=0.15, gain=0.7)
               .window(t=(0, 0.25)), polish=Polish(FINE, SOLVER, steps=0))
    requests, notes = variant_requests(res)
    # no free blur: both blur variants skipped with a note; the others built
    assert set(requests) == set(VARIANTS) - {"blur-", "blur+"}
    assert notes == ["blur- skipped: the blur is not fitted",
                     "blur+ skipped: the blur is not fitted"]
    assert requests["exposure"]["photometry"].exposure == "row"
    assert requests["illumination"]["photometry"].illumination == "linear"
    assert requests["finer-polish"]["polish"].grid == Grid(180, 6, 4)
    assert "diffusion.inner_axial" in requests["inner-diffusion"]["free"]
    assert requests["inner-diffusion"]["tie"]["diffusion.inner_radial"] == \
        "diffusion.inner_axial"
    assert "initial.width" in requests["pulse-width"]["free"]
    left, right = (requests[k]["diagram"].valid for k in ("left-half", "right-half"))
    assert not (left & right).any() and (left | right).all()
    # every refit starts from the fitted values, without the thickness profile
    assert requests["exposure"]["scene"] is res.scene
    assert requests["exposure"]["limits"].basins is False
    with pytest.raises(ValueError, match="variants"):
        variant_requests(res, ["exposure", "colour"])
    blur = _fit(res.data, free=(D, "photometry.blur_mm"))
    req, notes = variant_requests(blur, ["blur-", "blur+"])
    sd = blur.stderr["photometry.blur_mm"]
    assert req["blur+"]["photometry"].blur_mm == pytest.approx(
        blur.values["photometry.blur_mm"] + sd)
    assert "photometry.blur_mm" not in req["blur-"]["free"] and notes == []


def test_collect_and_the_csv_round_trip(tmp_path, run_1h):
    values, stderr = {"D": 33.0, "h": 3.9}, {"D": 0.1, "h": 0.01}
    shifts = {"exposure": {"D": 0.3, "h": -0.004}, "left-half": {"D": -0.4, "h": math.nan}}
    got = collect(values, stderr, shifts, ["blur- skipped: the blur is not fitted"])
    assert got.systematic["D"] == pytest.approx(math.sqrt((0.09 + 0.16) / 2))
    assert got.systematic["h"] == pytest.approx(0.004)       # the nan is not a shift
    assert got.largest == {"D": ("left-half", -0.4), "h": ("exposure", -0.004)}
    assert got.total_stderr["D"] == pytest.approx(math.hypot(0.1, got.systematic["D"]))
    assert "left-half" in got.summary() and "blur- skipped" in got.summary()
    # into a fit folder, listed in its manifest; read back equal (notes are not in it)
    res = _fit(camera_diagram(run_1h, noise=0.004, blur_mm=1.5, offset=0.15, gain=0.7)
               .window(t=(0, 0.25)))
    res.save(tmp_path / "fit")
    got.save(tmp_path / "fit")
    back = read_systematics(tmp_path / "fit" / FILE)
    for name in ("values", "stderr", "systematic", "total_stderr", "largest"):
        assert getattr(back, name) == getattr(got, name), name
    assert back.shifts["exposure"] == got.shifts["exposure"]
    assert math.isnan(back.shifts["left-half"]["h"]) and back.shifts["left-half"]["D"] == -0.4
    got.save(tmp_path / "fit")          # its own file: replaced
    (tmp_path / "user").mkdir()
    (tmp_path / "user" / FILE).write_text("mine")
    with pytest.raises(ValueError, match="not written by mol_drum"):
        got.save(tmp_path / "user")
    assert (tmp_path / "user" / FILE).read_text() == "mine"


def test_a_drifting_lamp_is_covered_by_the_spread_not_by_the_sd(run_1h):
    """The light falls 3 % over the record (the whole intensity, as a lamp's drift), fitted
    with one exposure: the pulses fade, which reads as diffusion, and D comes out about 14
    statistical sd high (measured +0.62 +- 0.045 mm^2/h). The row-exposure variant finds it
    (its refit: within 0.02 of the truth), and the total covers the error.

    (A gain rising along x, the lamp on one side, fitted with a uniform flat field moves D by
    less than 0.02 at slopes of 2-10 %: D is read from the widths, not the amplitudes.)"""
    clean = camera_diagram(run_1h, noise=0.0, blur_mm=1.5, offset=0.15, gain=0.7)
    drift = 1 - 0.03 * clean.t / clean.t[-1]
    v = drift[:, None] * clean.values
    v = v + 0.004 * np.random.default_rng(3).standard_normal(v.shape)
    data = Diagram(clean.x, clean.t, v, kind="intensity", sigma=0.004)
    res = fit(data, START, free=(D, "flow.A[0]"), start="scene", grid=FINE, solver=SOLVER,
              polish=None, limits=FitLimits(basins=False), photometry=Photometry(blur_mm=1.5))
    err = res.values[D] - TRUTH.diffusion.surface_axial
    sy = res.systematics(variants=["exposure", "left-half", "right-half"])
    assert abs(err) > 5 * res.stderr[D]                   # the sd alone misses it
    assert abs(err) < 2 * sy.total_stderr[D]              # the total covers it
    assert sy.largest[D][0] == "exposure"
    assert abs(err + sy.shifts["exposure"][D]) < 2 * res.stderr[D]   # that refit is right
    assert sy.stderr[D] == res.stderr[D] and sy.values[D] == res.values[D]
    assert "finer-polish" not in sy.shifts
