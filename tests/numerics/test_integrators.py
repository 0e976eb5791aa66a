"""Every registered integrator against the exact exponential of the linear system."""

import warnings

import numpy as np
import pytest

from mol_drum import INTEGRATORS, Grid, IntegrationError, Observe, Scene, assemble, solve
from mol_drum.numerics.integrators import band, get_integrator, superlu_available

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


def test_band_conserves_to_round_off(reference):
    """The exact band Jacobian A keeps the tracer like the GMRES path does."""
    scene, grid, _ = reference
    band = solve(scene, grid, integrator="cvode-band", rtol=1e-6, atol=1e-9)
    exact = solve(scene, grid, integrator="cvode", rtol=1e-6, atol=1e-9)
    assert band.stats["band_jacobian"] == "exact"
    assert exact.mass_drift < 1e-12
    assert band.mass_drift < 1e-12


@pytest.mark.slow
def test_band_conserves_at_the_defaults():
    """The client's banded path, default scene, grid, scheme and tolerances (the difference-
    quotient Jacobian leaked 1.3e-4 here), without making the N x N array resident."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = solve(integrator="cvode-band")
    assert res.stats["band_jacobian"] == "exact"
    assert res.mass_drift <= 1e-10
    n = res.stats["n"]
    assert res.stats["band_resident_growth_MiB"] < 0.05 * n * n * 8 / 2**20


def test_band_falls_back_with_the_measured_drift(reference, monkeypatch):
    monkeypatch.setattr(band, "PROBE_FREE_BYTES", 0)
    monkeypatch.setattr(band, "dense_refusal", lambda nbytes: "a refusal for the test")
    scene, grid, _ = reference
    with pytest.warns(UserWarning, match="a refusal for the test") as info:
        res = solve(scene, grid, scheme="vanleer", integrator="cvode-band")
    assert res.stats["band_jacobian"] == "difference quotient"
    assert f"drift {res.mass_drift:.2e}" in str(info[0].message)
    assert res.mass_drift > 1e-12          # the reason the exact Jacobian is used


def _operator(nx, ni, ns):
    scene = Scene.paper()
    return assemble(Grid(nx, ni, ns).build(scene.geometry), scene, "vanleer")


def test_band_probe_refuses_an_array_that_becomes_resident(monkeypatch):
    """An allocation that is not lazy (here: the whole array written) is measured."""
    monkeypatch.setattr(band, "PROBE_FREE_BYTES", 0)
    monkeypatch.setattr(band.BandJacobian, "_write", lambda self, JJ: JJ.fill(0.0))
    op = _operator(400, 6, 4)                              # N = 4000, 122 MiB
    jac = band.BandJacobian(op, {})
    assert not jac.exact and "resident" in jac.reason


def test_band_probe_accepts_the_lazy_band():
    jac = band.BandJacobian(_operator(400, 6, 4), {})
    assert jac.exact, jac.reason


def test_dense_refusal_reads_the_limits(monkeypatch):
    import resource
    assert band.dense_refusal(2**20) is None
    monkeypatch.setattr(band, "_overcommit_policy", lambda: 0)
    monkeypatch.setattr(band, "_meminfo", lambda: {"MemTotal": 2**30, "SwapTotal": 0})
    assert "RAM + swap" in band.dense_refusal(2**31)
    monkeypatch.setattr(band, "_overcommit_policy", lambda: 2)
    monkeypatch.setattr(band, "_meminfo", lambda: {"CommitLimit": 2**30, "Committed_AS": 0})
    assert "strict overcommit" in band.dense_refusal(2**31)
    monkeypatch.setattr(resource, "getrlimit", lambda which: (2**30, 2**30))
    assert "address-space limit" in band.dense_refusal(2**31)


def test_get_integrator_rejects_options_with_instance():
    inst = get_integrator("cvode")
    assert get_integrator(inst) is inst
    with pytest.raises(ValueError, match="options"):
        get_integrator(inst, krylov_dim=3)
