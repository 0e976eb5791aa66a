"""Each advection scheme: declared orders measured, conservation, boundedness reported."""

import numpy as np
import pytest

from mol_drum import SCHEMES, Grid, Pulses, Scene, SurfaceFlow, assemble, solve
from mol_drum.integrators import superlu_available
from mol_drum.operator import limited_increment


def _line(n):
    """A line like r across r_b: n cells on [0, 1], 3n/4... cells 3x finer on [1, 1.25]."""
    return np.concatenate([np.linspace(0, 1, n + 1), np.linspace(1, 1.25, n + 1)[1:]])


def _face_errors(scheme, n, sign):
    f = _line(n)
    # a smooth profile, monotone on the line (limiters clip extrema to first order)
    F = lambda x: -np.cos(x) + np.exp(x)                      # noqa: E731 (antiderivative)
    exact_face = lambda x: np.sin(x) + np.exp(x)              # noqa: E731
    avg = np.diff(F(f)) / np.diff(f)
    inner = f[1:-1]
    Q = np.full((inner.size, 1), float(sign))
    s = SCHEMES[scheme]
    if s.is_linear:
        w = s.weights(Q, f)
        phi_f = np.zeros(inner.size)
        for off, wt in w.items():
            cells = np.clip(np.arange(inner.size) + off, 0, avg.size - 1)
            phi_f += wt[:, 0] * sign * avg[cells]
    else:
        c = 0.5 * (f[1:] + f[:-1])
        pad, cp = np.r_[avg[0], avg, avg[-1]], np.r_[2 * f[0] - c[0], c, 2 * f[-1] - c[-1]]
        k = np.arange(inner.size) + 1                     # minus cell in the padded line
        uu, u, d = (k - 1, k, k + 1) if sign > 0 else (k + 2, k + 1, k)
        phi_f = pad[u] + limited_increment(pad[uu], pad[u], pad[d], s.limiter,
                                           np.abs(inner - cp[u]) / np.abs(cp[d] - cp[u]),
                                           np.abs(cp[d] - cp[u]) / np.abs(cp[u] - cp[uu]))
    # away from the walls (mirror ghosts are first order there)
    keep = slice(3, -3)
    return np.max(np.abs(phi_f - exact_face(inner))[keep])


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
@pytest.mark.parametrize("sign", [1, -1])
def test_reconstruction_order(scheme, sign):
    """Face values from exact cell averages on a line with a 4x jump in cell size."""
    errs = np.array([_face_errors(scheme, n, sign) for n in (16, 32, 64, 128)])
    rates = np.log2(errs[:-1] / errs[1:])
    expected = SCHEMES[scheme].reconstruction_order
    assert rates[-1] > expected - 0.2, rates


def test_kappa_weights_on_a_uniform_line():
    w = SCHEMES["kappa"].weights(np.ones((3, 1)), np.linspace(0, 4, 5))
    np.testing.assert_allclose([w[-1][1, 0], w[0][1, 0], w[1][1, 0]], [-1 / 6, 5 / 6, 1 / 3])


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_preconditioner_block_is_tridiagonal_and_conservative(scheme):
    scene = Scene.paper()
    op = assemble(Grid(15, 3, 3).build(scene.geometry), scene, scheme)
    R = op.radial.tocoo()
    assert np.max(np.abs(R.row - R.col)) <= 1
    assert np.all((R.row // 6) == (R.col // 6))          # no coupling between radial lines
    assert np.max(np.abs(op.volumes @ op.radial)) < 1e-12 * abs(op.radial).max() * op.volumes.max()


INTEGRATORS_EXACT = ["cvode", "cvode-gmres"] + (["cvode-sparse"] if superlu_available() else [])


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
@pytest.mark.parametrize("integrator", INTEGRATORS_EXACT)
def test_every_scheme_conserves_with_every_exact_integrator(scheme, integrator):
    rng = np.random.default_rng(sum(map(ord, scheme + integrator)))
    scene = Scene(flow=SurfaceFlow(A=rng.normal(0, 15, 4), B=rng.normal(0, 5, 4)))
    res = solve(scene, Grid(40, 5, 4), scheme=scheme, integrator=integrator)
    assert res.mass_drift <= 1e-10


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_boundedness_is_reported(scheme):
    """Bounded schemes stay in [0, 1] for top-hats; the others' excursion is measured."""
    res = solve(Scene(initial=Pulses(edge=0.0)), Grid(69, 6, 4), scheme=scheme)
    lo, hi = res.phi_range
    if SCHEMES[scheme].bounded:
        assert lo >= -1e-8 and hi <= 1 + 1e-8, (lo, hi)
    else:
        assert lo < 0 or hi > 1, "an unbounded scheme that never overshoots: check the test"
