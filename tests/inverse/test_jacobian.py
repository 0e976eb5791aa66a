"""The fit's Jacobian from forward sensitivities (inverse/jacobian.py) against central
differences of the fit's own residual, and fit(..., jacobian="fd") as the reference path."""

import dataclasses

import numpy as np
import pytest

from mol_drum import Grid, Scene, solve
from mol_drum.inverse import Photometry, camera_diagram
from mol_drum.inverse.forward import Forward, Record
from mol_drum.inverse.parameters import ParameterSpec
from mol_drum.numerics.method import Solver
from mol_drum.run import blocks
from mol_drum.run.progress import as_progress

GRID = Grid(60, 4, 3)
FREE = ("diffusion.surface_axial", "flow.A[0]", "flow.B[1]", "geometry.surface_thickness")
TIE = {"diffusion.surface_radial": "diffusion.surface_axial"}
TIGHT = Solver(scheme="kappa", rtol=1e-8, atol=1e-11)


@pytest.fixture(scope="module")
def setup():
    truth = Scene.paper().replace(duration=1.0, **{"flow.B[1]": 0.3})
    data = camera_diagram(solve(truth, GRID, scheme="kappa"), blur_mm=1.5, noise=0.03,
                          offset=0.1, gain=0.8, seed=3)
    spec = ParameterSpec.build(truth, FREE, TIE)
    theta = np.r_[spec.values(truth), 0.1, 0.8]
    return truth, data, spec, theta


def _forward(setup, jacobian):
    truth, data, spec, _ = setup
    rec = Record("diagram", data, 0.03, Photometry(blur_mm=1.5), (0.0, 345.0))
    return Forward([rec], truth, spec, (), GRID, TIGHT, None, as_progress(None),
                   jacobian=jacobian)


def _central(fwd, theta, j):
    h = 1e-3 * abs(theta[j]) if theta[j] else 0.02
    up, down = theta.copy(), theta.copy()
    up[j] += h
    down[j] -= h
    return (fwd.residual(up) - fwd.residual(down)) / (2 * h)


def _errors(setup):
    theta = setup[3]
    J = _forward(setup, "sensitivities").jacobian(theta)
    ref = _forward(setup, "fd")
    return {name: np.linalg.norm(J[:, j] - _central(ref, theta, j)) /
            np.linalg.norm(_central(ref, theta, j)) for j, name in enumerate(FREE)}


def test_sensitivity_jacobian_matches_central_differences(setup):
    errors = _errors(setup)
    assert max(errors.values()) <= 2e-3, errors


def test_a_perturbed_derivative_is_caught(setup, monkeypatch):
    real = blocks.derivative
    monkeypatch.setattr(blocks, "derivative", lambda *a, **k: dataclasses.replace(
        real(*a, **k), dA=real(*a, **k).dA * 1.01))
    errors = _errors(setup)
    assert min(errors.values()) > 2e-3, errors


def test_fd_is_the_reference_path_and_band_falls_back(setup):
    fwd = _forward(setup, "fd")
    assert fwd.jacobian_method == "fd"
    band = Forward([fwd.records[0]], setup[0], setup[2], (), GRID,
                   Solver(scheme="kappa", integrator="cvode-band"), None, as_progress(None))
    assert band.jacobian_method == "fd"
    with pytest.raises(ValueError, match="jacobian"):
        _forward(setup, "exact")
    J_fd = fwd.jacobian(setup[3])
    J_s = _forward(setup, "sensitivities").jacobian(setup[3])
    assert J_fd.shape == J_s.shape
    fwd_s = _forward(setup, "sensitivities")
    fwd_s.jacobian(setup[3])
    assert fwd_s.n_solves == 2 and fwd.n_solves == 1 + len(FREE)
