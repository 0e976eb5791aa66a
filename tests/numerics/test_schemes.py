"""Each advection scheme: declared orders measured, conservation, boundedness reported."""

import numpy as np
import pytest

from mol_drum import SCHEMES, Grid, Pulses, Scene, SurfaceFlow, assemble, solve
from mol_drum.numerics.integrators import DEFAULT_ATOL, superlu_available
from mol_drum.numerics.schemes import limited_increment


def _line(n, jump):
    """n cells on [0, 1], then (a jump in cell size like r_b) n cells 4x finer on [1, 1.25]."""
    if not jump:
        return np.linspace(0, 1.25, 2 * n + 1)
    return np.concatenate([np.linspace(0, 1, n + 1), np.linspace(1, 1.25, n + 1)[1:]])


def _face_errors(scheme, n, sign, jump):
    f = _line(n, jump)
    # a smooth profile, monotone on the line (limiters clip extrema to first order)
    F = lambda x: -np.cos(x) + np.exp(x)                      # noqa: E731 (antiderivative)
    exact_face = lambda x: np.sin(x) + np.exp(x)              # noqa: E731
    avg = np.diff(F(f)) / np.diff(f)
    inner = f[1:-1]
    Q = np.full((inner.size, 1), float(sign))
    s = SCHEMES[scheme]
    if s.is_linear:
        w = s.weights(Q, f, None)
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
    """Face values from exact cell averages on a uniform line."""
    errs = np.array([_face_errors(scheme, n, sign, False) for n in (16, 32, 64, 128)])
    rates = np.log2(errs[:-1] / errs[1:])
    expected = SCHEMES[scheme].reconstruction_order
    assert rates[-1] > expected - 0.2, rates


LIMITED = sorted(n for n, s in SCHEMES.items() if not s.is_linear)


@pytest.mark.parametrize("scheme", ["upwind", "central"] + LIMITED)
@pytest.mark.parametrize("sign", [1, -1])
def test_two_point_and_limited_reconstruction_keep_order_across_a_size_jump(scheme, sign):
    """The schemes that use the cells across r_b are spacing-aware there: second order at
    least (a limiter's third-order branch, Koren's kappa = 1/3, is exact only on uniform
    lines)."""
    errs = np.array([_face_errors(scheme, n, sign, True) for n in (16, 32, 64, 128)])
    rates = np.log2(errs[:-1] / errs[1:])
    assert rates[-1] > min(SCHEMES[scheme].reconstruction_order, 2) - 0.2, rates


def test_kappa_is_upwind_on_the_faces_around_the_interface():
    Q = np.linspace(-1, 1, 9)[:, None]
    w = SCHEMES["kappa"].weights(Q, np.linspace(0, 10, 11), 4)
    for f in (3, 4, 5):
        assert w[-1][f, 0] == 0 and w[2][f, 0] == 0
        assert w[0][f, 0] == max(Q[f, 0], 0) and w[1][f, 0] == min(Q[f, 0], 0)
    assert w[-1][7, 0] == pytest.approx(-Q[7, 0] / 6)


def test_kappa_weights_on_a_uniform_line():
    w = SCHEMES["kappa"].weights(np.ones((3, 1)), np.linspace(0, 4, 5), None)
    np.testing.assert_allclose([w[-1][1, 0], w[0][1, 0], w[1][1, 0]], [-1 / 6, 5 / 6, 1 / 3])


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
    """Bounded schemes stay in [0, 1] for top-hats up to the integrator's absolute error
    (atol: the undershoot of mc and koren, ~1e-8 at atol 1e-6, falls with atol, 3e-11 at
    1e-10); the others' excursion is far larger."""
    res = solve(Scene(initial=Pulses(edge=0.0)), Grid(69, 6, 4), scheme=scheme)
    lo, hi = res.phi_range
    s = SCHEMES[scheme]
    if s.bounded:
        assert lo >= -DEFAULT_ATOL and hi <= 1 + DEFAULT_ATOL, (lo, hi)
    elif s.is_linear and s.order > 1:
        # Godunov: a linear scheme above first order cannot be monotone. (A nonlinear
        # unbounded one, weno3, need not overshoot here: the next test shows it is not LED.)
        assert lo < -100 * DEFAULT_ATOL or hi > 1 + 100 * DEFAULT_ATOL, \
            "an unbounded linear scheme that never overshoots: check the test"


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_bounded_schemes_diminish_local_extrema(scheme):
    """The semi-discrete property itself, without a time integrator: at a cell whose value
    is a minimum (maximum) of its face neighbours, dphi/dt >= 0 (<= 0), for any field."""
    rng = np.random.default_rng(sum(map(ord, scheme)))
    scene = Scene(flow=SurfaceFlow(A=rng.normal(0, 15, 4), B=rng.normal(0, 5, 4)))
    op = assemble(Grid(30, 5, 4).build(scene.geometry), scene, scheme)
    nr, nx = op.mesh.n_r, op.mesh.n_x
    worst = 0.0
    for _ in range(20):
        y = rng.random(op.n) ** 3                      # many small values: sharp extrema
        dy = np.empty(op.n)
        op.rhs(y, dy)
        f = y.reshape(nx, nr)
        pad_hi = np.pad(f, 1, mode="constant", constant_values=np.inf)
        pad_lo = np.pad(f, 1, mode="constant", constant_values=-np.inf)
        nb = lambda p: np.stack([p[:-2, 1:-1], p[2:, 1:-1], p[1:-1, :-2], p[1:-1, 2:]])  # noqa: E731
        is_min = (f <= nb(pad_hi).min(axis=0)).ravel()
        is_max = (f >= nb(pad_lo).max(axis=0)).ravel()
        scale = np.abs(dy).max()
        worst = min(worst, dy[is_min].min(initial=0) / scale, -dy[is_max].max(initial=0) / scale)
    if SCHEMES[scheme].bounded:
        assert worst >= -1e-12, worst
    else:
        assert worst < -1e-8, "an unbounded scheme that keeps every extremum: check the test"


@pytest.mark.parametrize("scheme", LIMITED)
def test_limiter_is_finite_for_vanishing_jumps(scheme):
    """Jumps of 1e-300 (difference-quotient perturbations) used to overflow the ratio."""
    with np.errstate(all="raise"):
        inc = limited_increment(np.array([0.0, 1.0, 0.5]), np.array([1e-300, 1.0, 0.5]),
                                np.array([2e-300, 1.0 + 1e-310, 0.5]), SCHEMES[scheme].limiter)
    assert np.all(np.isfinite(inc)) and np.all(inc == 0)
