"""The radial-line preconditioner block, built by the integrator side from the radial faces."""

import numpy as np
import pytest

from mol_drum import SCHEMES, Diffusion, Grid, Scene, assemble
from mol_drum.numerics.integrators.preconditioners import radial_matrix, worth_preconditioning

GRID = Grid(15, 3, 3)


def _op(scheme, scene=None):
    scene = scene or Scene.paper()
    return assemble(GRID.build(scene.geometry), scene, scheme)


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_preconditioner_block_is_tridiagonal_and_conservative(scheme):
    op = _op(scheme)
    R = radial_matrix(op).tocoo()
    assert np.max(np.abs(R.row - R.col)) <= 1
    assert np.all((R.row // 6) == (R.col // 6))          # no coupling between radial lines
    assert np.max(np.abs(op.volumes @ R)) < 1e-12 * abs(R).max() * op.volumes.max()


@pytest.mark.parametrize("scheme", ["upwind", "central", "vanleer"])
def test_two_point_schemes_precondition_with_the_radial_part_of_A(scheme):
    """Radial neighbours are at +-1 in the r-fastest order, axial ones at +-n_r: the
    off-diagonals +-1 of A are its radial couplings, and with conservation they fix R."""
    op = _op(scheme)
    R = radial_matrix(op)
    for k in (-1, 1):
        np.testing.assert_array_equal(R.diagonal(k), op.A.diagonal(k))
    assert np.any(R.diagonal(1))


def test_kappa_preconditions_with_upwind_advection():
    np.testing.assert_array_equal(radial_matrix(_op("kappa")).toarray(),
                                  radial_matrix(_op("upwind")).toarray())
    assert not np.array_equal(_op("kappa").A.diagonal(1), _op("upwind").A.diagonal(1))


def test_preconditioning_needs_radial_diffusion():
    assert worth_preconditioning(_op("upwind"))
    assert not worth_preconditioning(_op("upwind", Scene(diffusion=Diffusion(30, 0, 30, 0))))
