"""One polish routine for a fit and a study (inverse/polish.py::polish_steps): a study of
one record, no law, is that record's fit, polish included: the same polish grid Jacobian,
the same steps, status and untaken step, the same error bars.

The truth is solved on 120 x (3 + 2) vanleer and fitted on 86 x (3 + 2): the fit grid's
bias moves D by several sd, which the polish on the truth's grid takes back.
"""

import pytest

from mol_drum import Grid, solve
from mol_drum.inverse import Photometry, Record, camera_diagram, fit, fit_study
from mol_drum.inverse.settings import FitLimits, Polish
from mol_drum.numerics.method import Solver
from mol_drum.verification.inverse_recovery import TRUTH

D, A0 = "diffusion.surface_axial", "flow.A[0]"
GRID, FINE, SOLVER = Grid(86, 3, 2), Grid(120, 4, 3), Solver(scheme="vanleer")
START = TRUTH.replace(**{D: 31.0, "diffusion.surface_radial": 31.0, A0: 20.5})
LIMITS = FitLimits(basins=False, broyden=False)
PHOTOMETRY = Photometry(blur_mm=1.5)


@pytest.fixture(scope="module")
def data():
    run = solve(TRUTH.replace(duration=0.35), FINE, solver=SOLVER)
    return camera_diagram(run, noise=0.004, blur_mm=1.5, offset=0.15, gain=0.7, seed=3)


def _fit(data, grid=GRID, polish=None):
    return fit(data, START, free=(D, A0), start="scene", grid=grid, solver=SOLVER,
               photometry=PHOTOMETRY, polish=polish, limits=LIMITS)


@pytest.fixture(scope="module")
def pair(data):
    polish = Polish(FINE, SOLVER, steps=2)
    one = _fit(data, polish=polish)
    study = fit_study([Record(data, START, photometry=PHOTOMETRY, name="r")], free=(D, A0),
                      grid=GRID, solver=SOLVER, polish=polish, limits=LIMITS)
    return one, study


def test_a_one_record_study_polishes_as_its_fit(pair):
    one, study = pair
    c1, cs = one.diagnostics["check"], study.diagnostics["check"]
    assert cs["status"] == c1["status"] and cs["steps_accepted"] == c1["steps_accepted"]
    assert cs["jacobian"] == c1["jacobian"] == "fd"         # the polish grid's own
    assert cs["shift"] == pytest.approx(c1["shift"], rel=1e-6, abs=1e-12)
    assert cs["remaining"] == pytest.approx(c1["remaining"], rel=1e-6, abs=1e-12)
    assert cs["converged"] == c1["converged"]
    for p in (D, A0):
        assert study.values[f"r:{p}"] == pytest.approx(one.values[p], rel=1e-9)
        # the error bars from the polish grid's Jacobian, with the same grid term
        assert study.stderr[f"r:{p}"] == pytest.approx(one.stderr[p], rel=1e-6)
    assert study.diagnostics["at_bound"] == one.diagnostics["at_bound"] == {}


@pytest.mark.slow
def test_the_study_s_polish_moves_to_the_fine_grid_optimum(data, pair):
    one, study = pair
    ref = _fit(data, grid=FINE)
    coarse = study.diagnostics["coarse"][f"r:{D}"]
    far = abs(coarse - ref.values[D])
    assert far > 3 * ref.stderr[D]                          # the fit grid's bias
    assert abs(study.values[f"r:{D}"] - ref.values[D]) < 0.1 * far


def test_a_budget_spent_in_the_polish_returns_the_coarse_optimum(data, monkeypatch):
    from mol_drum.inverse import study as study_module
    from mol_drum.inverse.forward import BudgetExceeded

    def spent(*args, **kwargs):
        raise BudgetExceeded("the time budget ran out")

    monkeypatch.setattr(study_module, "polish_steps", spent)
    res = fit_study([Record(data, START, photometry=PHOTOMETRY, name="r")], free=(D, A0),
                    grid=GRID, solver=SOLVER, polish=Polish(FINE, SOLVER, steps=1),
                    limits=LIMITS)
    assert not res.converged and res.diagnostics["check"] is None
    assert any("time budget exhausted in the polish" in w for w in res.warnings)
    assert res.values[f"r:{D}"] == res.diagnostics["coarse"][f"r:{D}"]
    assert res.stderr[f"r:{D}"] > 0
