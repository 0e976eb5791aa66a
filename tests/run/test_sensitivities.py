"""Forward sensitivities (solve(..., sensitivities=...)) against central differences of
tight solves, one test per parameter family, each shown to fail when dF/dp is perturbed."""

import dataclasses

import numpy as np
import pytest

from mol_drum import Grid, Scene, solve
from mol_drum.model import paths
from mol_drum.run import blocks

GRID = Grid(60, 4, 3)
TOL = 2e-3          # the target, relative L2 over the diagram


def _scene(**changes):
    base = Scene.paper()
    centres = tuple(float(c) for c in base.initial.centres_mm(base.geometry.length))
    return base.replace(**{"duration": 1.0, "initial.centres": centres, **changes})


def _step(path, value):
    """Central-difference step of the reference: 1e-3 relative (1e-3 mm for the pulses,
    whose edge is 0.5 mm; 0.02 mm/h for a B_k at 0)."""
    if path.startswith("initial."):
        return 1e-3
    return 1e-3 * abs(value) if value else 0.02


def _reference(scene, path, scheme):
    v = float(paths.get(scene, path))
    h = _step(path, v)
    tight = dict(scheme=scheme, rtol=1e-9, atol=1e-12)
    hi = solve(scene.replace(**{path: v + h}), GRID, **tight)
    lo = solve(scene.replace(**{path: v - h}), GRID, **tight)
    return (hi.diagram - lo.diagram) / (2 * h)


def _errors(scene, names, scheme):
    r = solve(scene, GRID, scheme=scheme, rtol=1e-6, atol=1e-9, sensitivities=names)
    out = {}
    for n in names:
        ref = _reference(scene, n, scheme)
        out[n] = np.linalg.norm(r.sensitivities[n] - ref) / np.linalg.norm(ref)
    return out


@pytest.fixture
def perturbed(monkeypatch):
    """dF/dp and dphi0/dp scaled by 1.01: the comparison must then fail."""
    real = blocks.derivative

    def scaled(*args, **kwargs):
        d = real(*args, **kwargs)
        dc, df = d.dcorrection, d.dflux
        return dataclasses.replace(d, dA=d.dA * 1.01, ds0=d.ds0 * 1.01,
                                   dcorrection=None if dc is None else lambda y: 1.01 * dc(y),
                                   dflux=None if df is None else 1.01 * df)
    monkeypatch.setattr(blocks, "derivative", scaled)


FAMILIES = {
    "diffusion": ["diffusion.surface_axial", "diffusion.surface_radial"],
    "flow A": ["flow.A[0]", "flow.A[2]"],
    "flow B": ["flow.B[1]"],
    "thickness": ["geometry.surface_thickness"],
    "initial": ["initial.centres[2]", "initial.width"],
}


@pytest.mark.parametrize("family", list(FAMILIES))
def test_sensitivities_match_central_differences(family):
    errors = _errors(_scene(), FAMILIES[family], "kappa")
    assert max(errors.values()) <= TOL, errors


@pytest.mark.parametrize("family", list(FAMILIES))
def test_a_perturbed_derivative_is_caught(family, perturbed):
    errors = _errors(_scene(), FAMILIES[family], "kappa")
    assert min(errors.values()) > TOL, errors


@pytest.mark.parametrize("scheme", ["upwind", "central"])
def test_other_linear_schemes(scheme):
    names = ["diffusion.surface_axial", "flow.B[1]", "geometry.surface_thickness"]
    errors = _errors(_scene(), names, scheme)
    assert max(errors.values()) <= TOL, errors


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["rational3", "vanleer"])
def test_limited_scheme(scheme):
    """rational3 (the default) and vanleer: the limiter is differentiated along s (its
    exact slope), not frozen."""
    names = ["diffusion.surface_axial", "flow.A[0]", "flow.B[1]",
             "geometry.surface_thickness", "initial.width"]
    errors = _errors(_scene(duration=0.5), names, scheme)
    assert max(errors.values()) <= TOL, errors


def test_limited_scheme_perturbed_is_caught(perturbed):
    errors = _errors(_scene(duration=0.25), ["flow.A[0]"], "rational3")
    assert min(errors.values()) > TOL, errors


def test_state_and_layout_as_a_plain_solve():
    scene = _scene()
    r = solve(scene, GRID, scheme="kappa", sensitivities="flow.A")
    plain = solve(scene, GRID, scheme="kappa")
    assert sorted(r.sensitivities) == [f"flow.A[{k}]" for k in range(4)]
    for k in range(4):
        assert r.sensitivities[f"flow.A[{k}]"].shape == plain.diagram.shape
        assert r.sensitivity_snapshots[f"flow.A[{k}]"].keys() == plain.snapshots.keys()
    assert r.stats["blocks"] == 5
    assert np.abs(r.diagram - plain.diagram).max() < 1e-3
    assert plain.sensitivities == {}


def test_half_drum_for_symmetric_parameters():
    scene = _scene()
    assert scene.is_mirror_symmetric
    names = ["diffusion.surface_axial", "initial.width"]
    r = solve(scene, GRID, scheme="kappa", rtol=1e-6, atol=1e-9, sensitivities=names)
    assert r.stats["domain"].startswith("half")
    whole = solve(scene, GRID, scheme="kappa", rtol=1e-6, atol=1e-9, symmetry=False,
                  sensitivities=names)
    for n in names:
        assert np.linalg.norm(r.sensitivities[n] - whole.sensitivities[n]) \
            <= 1e-3 * np.linalg.norm(whole.sensitivities[n])
    assert solve(scene, GRID, scheme="kappa", sensitivities="flow.B[0]").stats[
        "domain"] == "whole"


def test_bad_requests():
    scene = _scene()
    with pytest.raises(ValueError, match="unknown parameter path"):
        solve(scene, GRID, sensitivities="flow.C")
    with pytest.raises(ValueError, match="sensitivity parameter part"):
        solve(scene, GRID, sensitivities="duration")
    with pytest.raises(ValueError, match="cvode-band"):
        solve(scene, GRID, integrator="cvode-band", sensitivities="flow.A[0]")
    with pytest.raises(ValueError, match="symmetry=True"):
        solve(scene, GRID, symmetry=True, sensitivities="flow.B[0]")


@pytest.mark.parametrize("integrator", ["cvode-gmres", "cvode-sparse", "scipy-bdf", "expm"])
def test_every_integrator_but_the_band_one(integrator):
    from mol_drum.numerics.integrators import superlu_available

    if integrator == "cvode-sparse" and not superlu_available():
        pytest.skip("this scikit-sundae has no SuperLU_MT")
    scene, grid = _scene(duration=0.5), Grid(40, 3, 2)
    names = ["flow.A[0]", "diffusion.surface_axial"]
    tight = dict(scheme="kappa", rtol=1e-6, atol=1e-9, sensitivities=names)
    ref = solve(scene, grid, **tight)
    r = solve(scene, grid, integrator=integrator, **tight)
    for n in names:
        assert np.linalg.norm(r.sensitivities[n] - ref.sensitivities[n]) \
            <= 1e-4 * np.linalg.norm(ref.sensitivities[n])


@pytest.mark.parametrize("family", ["diffusion", "flow B", "thickness"])
def test_out_of_the_error_test_linear_scheme(family):
    """sensitivity_error_control=False: with a linear scheme the sensitivities are smooth
    and stay within the target of central differences (2.3e-7 - 1.5e-5 at rtol 1e-6)."""
    scene = _scene()
    r = solve(scene, GRID, scheme="kappa", rtol=1e-6, atol=1e-9,
              sensitivities=FAMILIES[family], sensitivity_error_control=False)
    assert r.stats["sensitivity_error_control"] is False
    for n in FAMILIES[family]:
        ref = _reference(scene, n, "kappa")
        assert np.linalg.norm(r.sensitivities[n] - ref) <= TOL * np.linalg.norm(ref), n


def test_out_of_the_error_test_the_state_chooses_the_steps():
    """With vanleer the sensitivities in the error test take several times the plain
    solve's steps (the switches of the limiter), out of it about the plain solve's
    (at rtol 1e-4: 47, 175 and 42 steps)."""
    scene = _scene(duration=0.5)
    names = ["flow.A[0]", "flow.B[1]", "geometry.surface_thickness"]
    tight = dict(scheme="vanleer", rtol=1e-4, atol=1e-7)
    plain = solve(scene, GRID, symmetry=False, **tight).stats["steps"]
    kept = solve(scene, GRID, sensitivities=names, **tight).stats["steps"]
    out = solve(scene, GRID, sensitivities=names, sensitivity_error_control=False,
                **tight).stats["steps"]
    assert kept > 2 * plain and out <= 1.2 * plain, (plain, kept, out)


def test_error_control_is_a_flag():
    with pytest.raises(ValueError, match="sensitivity_error_control must be True or False"):
        solve(_scene(duration=0.1), GRID, sensitivities="flow.A[0]",
              sensitivity_error_control="no")
