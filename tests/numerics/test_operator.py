"""Structural identities of the finite-volume operator, to round-off (STYLE.md example 7)."""

import numpy as np
import pytest

from mol_drum import Diffusion, Grid, Scene, SurfaceFlow, assemble
from mol_drum.numerics.integrators.preconditioners import radial_matrix, worth_preconditioning
from mol_drum.numerics.operator import face_fluxes

RNG = np.random.default_rng(7)


def random_scene(rng):
    return Scene(flow=SurfaceFlow(A=rng.normal(0, 10, 4), B=rng.normal(0, 5, 4)),
                 diffusion=Diffusion(*rng.uniform(0, 50, 4),
                                     interface=rng.choice(["harmonic", "arithmetic"])))


@pytest.mark.parametrize("scheme", ["upwind", "central"])
@pytest.mark.parametrize("seed", range(3))
def test_constant_is_steady_and_tracer_conserved(scheme, seed):
    rng = np.random.default_rng(seed)
    scene = random_scene(rng)
    grid = Grid(int(rng.integers(5, 40)), int(rng.integers(1, 6)), int(rng.integers(1, 6)))
    op = assemble(grid.build(scene.geometry), scene, scheme)
    scale = abs(op.A).max()
    assert np.max(np.abs(op.A @ np.ones(op.n))) < 1e-12 * scale
    col = op.volumes @ op.A
    assert np.max(np.abs(col)) < 1e-12 * scale * op.volumes.max()


def test_face_fluxes_divergence_free_per_cell():
    scene = random_scene(RNG)
    m = Grid(31, 4, 3).build(scene.geometry)
    Qx, Qr = face_fluxes(m, scene)
    # Pad with the zero wall fluxes and take out-minus-in per cell.
    Qx = np.pad(Qx, ((0, 0), (1, 1)))
    Qr = np.pad(Qr, ((1, 1), (0, 0)))
    div = np.diff(Qx, axis=1) + np.diff(Qr, axis=0)
    assert np.max(np.abs(div)) < 1e-12 * np.max(np.abs(Qx))


def test_int32_indices_for_superlu():
    scene = Scene.paper()
    op = assemble(Grid(9, 2, 2).build(scene.geometry), scene)
    assert op.A.indices.dtype == np.int32 and op.A.indptr.dtype == np.int32


def test_zero_terms_are_not_assembled():
    scene = Scene(flow=SurfaceFlow(A=(0,), B=(0,)), diffusion=Diffusion(30, 0, 0, 0))
    grid = Grid(9, 2, 2)
    op = assemble(grid.build(scene.geometry), scene)
    # only axial diffusion in the two surface rows: 2 rows x (3 nx - 2) entries
    assert op.A.nnz == 2 * (3 * 9 - 2)
    assert radial_matrix(op).nnz == 0 and not worth_preconditioning(op)


def test_harmonic_interface_blocks_diffusion_when_inner_is_zero():
    """No flow: with D_inner = 0 the harmonic rule lets nothing cross r_b, arithmetic does."""
    flow = SurfaceFlow(A=(0,), B=(0,))
    m = Grid(5, 2, 2).build(Scene().geometry)
    for rule, crosses in (("harmonic", False), ("arithmetic", True)):
        scene = Scene(flow=flow, diffusion=Diffusion(30, 30, 0, 0, interface=rule))
        op = assemble(m, scene)
        j_in, j_out = 1, 2   # the cells on either side of r_b
        coupling = op.A[m.index(j_in, 2), m.index(j_out, 2)]
        assert (coupling != 0) == crosses


def test_pure_radial_diffusion_conductance_is_d_area_over_dr():
    flow = SurfaceFlow(A=(0,), B=(0,))
    scene = Scene(flow=flow, diffusion=Diffusion(0, 7.0, 0, 7.0))
    m = Grid(3, 2, 2).build(scene.geometry)
    op = assemble(m, scene)
    j = 2   # between surface cells 2 and 3
    expected = 7.0 * m.area_r[j + 1, 0] / (m.r_centres[j + 1] - m.r_centres[j]) / m.volumes[j, 0]
    assert op.A[m.index(j, 0), m.index(j + 1, 0)] == pytest.approx(expected, rel=1e-14)
