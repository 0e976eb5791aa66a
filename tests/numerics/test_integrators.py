"""Every registered integrator against the exact exponential of the linear system."""

import numpy as np
import pytest

from mol_drum import INTEGRATORS, Grid, IntegrationError, Observe, Scene, solve
from mol_drum.numerics.integrators import get_integrator, superlu_available

NAMES = sorted(n for n in INTEGRATORS if n != "expm"
               and (n != "cvode-sparse" or superlu_available()))


@pytest.fixture(scope="module")
def reference():
    scene = Scene(duration=1.0, observe=Observe(diagram_every=0.25, snapshots=(0.5, 1.0)))
    grid = Grid(23, 4, 3)
    return scene, grid, solve(scene, grid, scheme="upwind", integrator="expm")


@pytest.mark.parametrize("name", NAMES)
def test_matches_exact_solution_within_tolerance(name, reference):
    scene, grid, ref = reference
    rtol, atol = 1e-6, 1e-9
    res = solve(scene, grid, scheme="upwind", integrator=name, rtol=rtol, atol=atol)
    for t in ref.snapshots:
        e = (res.snapshots[t] - ref.snapshots[t]) / (atol + rtol * np.abs(ref.snapshots[t]))
        assert np.sqrt(np.mean(e**2)) < 20, (name, t)
    assert res.stats["steps"] > 0 and res.stats["nfev"] > 0


@pytest.mark.parametrize("name", NAMES)
def test_work_budget(name, reference):
    """A silent fall-back to a dense or per-step Jacobian would show here."""
    scene, grid, _ = reference
    res = solve(scene, grid, integrator=name)        # default scheme (vanleer)
    assert res.stats["steps"] < 2000
    assert res.stats["njev"] <= res.stats["steps"]


def test_steps_are_counted_not_sample_calls(reference):
    """Steps come from one-step calls that advance t; they are fewer than rhs calls."""
    scene, grid, _ = reference
    res = solve(scene, grid, integrator="cvode-band")
    assert 0 < res.stats["steps"] <= res.stats["rhs_calls"]


def test_failure_raises_with_time_reached(tiny_grid):
    with pytest.raises(IntegrationError, match="max_steps") as info:
        solve(Scene(duration=1.0), tiny_grid, max_steps=3)
    assert 0 <= info.value.t_reached < 1.0


def test_band_drift_is_small_but_not_round_off(reference):
    """Documented behaviour: the difference-quotient band Jacobian leaks at the Newton
    tolerance, the exact paths do not."""
    scene, grid, _ = reference
    band = solve(scene, grid, integrator="cvode-band", rtol=1e-6, atol=1e-9)
    exact = solve(scene, grid, integrator="cvode", rtol=1e-6, atol=1e-9)
    assert exact.mass_drift < 1e-12
    assert band.mass_drift < 1e-6


def test_get_integrator_rejects_options_with_instance():
    inst = get_integrator("cvode")
    assert get_integrator(inst) is inst
    with pytest.raises(ValueError, match="options"):
        get_integrator(inst, krylov_dim=3)
