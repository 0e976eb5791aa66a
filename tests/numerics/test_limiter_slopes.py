"""The differentiated limited flux of a forward sensitivity: limiter slopes, the increment's
linearisation and the block system's limited part, against central differences."""

import numpy as np
import pytest

from mol_drum import SCHEMES, Grid, Scene, assemble
from mol_drum.numerics.blocks import LimitedSensitivity
from mol_drum.numerics.schemes import limited_increment, limited_linearisation
from mol_drum.numerics.sensitivity import directional_correction

LIMITED = sorted(name for name, s in SCHEMES.items() if not s.is_linear)
#: the limiters' kinks and corners (their slopes jump there)
CORNERS = (0.0, 1 / 3, 0.4, 3.0, 4.0)


def _away_from_corners(r, width=1e-3):
    return np.all(np.abs(r[:, None] - np.array(CORNERS)) > width, axis=1)


@pytest.mark.parametrize("name", LIMITED)
def test_limiter_slope_is_its_derivative(name):
    s = SCHEMES[name]
    r = np.random.default_rng(1).uniform(-3, 8, 4000)
    r = r[_away_from_corners(r)]
    h = 1e-6
    fd = (s.limiter(r + h) - s.limiter(r - h)) / (2 * h)
    assert np.max(np.abs(s.limiter_slope(r) - fd)) < 1e-6
    assert np.max(np.abs(fd)) > 0.3          # not a comparison of zeros


@pytest.mark.parametrize("name", LIMITED)
def test_linearisation_is_the_increments_derivative(name):
    """Random upwind/downwind values on a non-uniform spacing (a/d+ and d+/d- as across r_b),
    kept away from the kinks, along random directions."""
    s = SCHEMES[name]
    rng = np.random.default_rng(2)
    n = 3000
    phi = rng.uniform(0, 1, (3, n))
    dirs = rng.standard_normal((3, n))
    a, g = rng.uniform(0.3, 0.7, n), rng.uniform(0.5, 2.0, n)
    r = g * (phi[1] - phi[0]) / (phi[2] - phi[1])
    keep = _away_from_corners(r, 1e-2) & (np.abs(phi[2] - phi[1]) > 1e-2)
    phi, dirs, a, g = phi[:, keep], dirs[:, keep], a[keep], g[keep]
    inc, k_up, k_down, flat = limited_linearisation(*phi, s.limiter, s.limiter_slope, a, g)
    np.testing.assert_allclose(inc, limited_increment(*phi, s.limiter, a, g), rtol=1e-14,
                               atol=1e-15)
    assert not flat.any()
    mine = k_up * (dirs[1] - dirs[0]) + k_down * (dirs[2] - dirs[1])
    h = 1e-7
    fd = (limited_increment(*(phi + h * dirs), s.limiter, a, g)
          - limited_increment(*(phi - h * dirs), s.limiter, a, g)) / (2 * h)
    assert np.max(np.abs(mine - fd)) < 1e-6 * np.max(np.abs(fd))


def test_flat_and_steep_faces_take_the_mean_of_the_sides():
    """phi_U = phi_UU (ratio 0: van Leer's slope 0 or 2) gives slope 1; phi_D = phi_U
    (ratio -+infinity: psi 0 or 2) gives k_D = a; a flat face is left to the caller."""
    s = SCHEMES["vanleer"]
    phi_uu, phi_u, phi_d = np.array([0.3, 0.2, 0.5]), np.array([0.3, 0.4, 0.5]), \
        np.array([0.7, 0.4, 0.5])
    _, k_up, k_down, flat = limited_linearisation(phi_uu, phi_u, phi_d, s.limiter,
                                                  s.limiter_slope)
    np.testing.assert_allclose(k_up, [0.5, 0.0, 0.0])
    np.testing.assert_allclose(k_down, [0.0, 0.5, 0.0])
    assert flat.tolist() == [False, False, True]


@pytest.mark.parametrize("name", ["vanleer", "rational3", "koren"])
def test_block_limited_part_matches_central_differences(name):
    """LimitedSensitivity's dc/dphi s of three directions at a smooth random state against
    :func:`directional_correction` (central differences of the operator's correction)."""
    scene = Scene.paper().replace(**{"flow.B[0]": 0.5})
    mesh = Grid(40, 4, 3).build(scene.geometry)
    op = assemble(mesh, scene, name)
    rng = np.random.default_rng(3)
    x = np.linspace(0, 6, op.n)
    y = 0.5 + 0.3 * np.sin(x + rng.uniform(0, 0.05, op.n))
    Y = np.vstack([y, rng.standard_normal((3, op.n))])
    out = np.zeros_like(Y)
    LimitedSensitivity(op.correction, SCHEMES[name], [])(Y, out)
    np.testing.assert_allclose(out[0], op.correction(y), rtol=1e-13, atol=1e-12)
    for i in (1, 2, 3):
        ref = directional_correction(op.correction, y, Y[i])
        assert np.max(np.abs(out[i] - ref)) < 1e-5 * np.max(np.abs(ref))


def test_forcing_of_a_limited_scheme_is_its_block_rhs():
    """ParameterDerivative.forcing (dA/dp y + dc/dp) equals what the block system adds to
    the sensitivity's row at s = 0, and asks for the correction when it needs it."""
    from mol_drum.numerics.blocks import sensitivity_system
    from mol_drum.numerics.sensitivity import derivative

    scene = Scene.paper().replace(**{"flow.B[0]": 0.5})
    grid = Grid(40, 4, 3)
    mesh = grid.build(scene.geometry)
    op = assemble(mesh, scene, "vanleer")
    d = derivative(op, scene, "flow.A[0]", lambda g: grid.build(g))
    assert d.dflux is not None
    y = 0.5 + 0.3 * np.sin(np.linspace(0, 6, op.n))
    system = sensitivity_system(op, [d])
    out = np.zeros(system.n)
    system.rhs(np.concatenate([y, np.zeros(op.n)]), out)
    np.testing.assert_allclose(out[op.n:], d.forcing(y, op.correction), rtol=1e-12,
                               atol=1e-12 * np.abs(out[op.n:]).max())
    with pytest.raises(ValueError, match="correction"):
        d.forcing(y)
