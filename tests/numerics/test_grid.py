import numpy as np
import pytest
import sksundae

from mol_drum import Geometry, Grid, Scene, assemble


def test_rb_is_a_face_and_layers_uniform():
    g = Geometry()
    m = Grid(10, 5, 3).build(g)
    assert m.r_faces[5] == pytest.approx(g.r_boundary)
    assert np.allclose(np.diff(m.r_faces[:6]), (g.r_boundary - g.r_inner) / 5)
    assert np.allclose(np.diff(m.r_faces[5:]), g.surface_thickness / 3)
    assert m.is_surface.tolist() == [False] * 5 + [True] * 3


def test_volumes_and_face_areas_are_exact():
    g = Geometry()
    m = Grid(17, 3, 4).build(g)
    assert m.volumes.sum() == pytest.approx(g.volume, rel=1e-13)
    assert m.area_r[-1].sum() == pytest.approx(2 * np.pi * g.r_outer * g.length, rel=1e-13)
    assert m.area_x.sum() == pytest.approx(np.pi * (g.r_outer**2 - g.r_inner**2), rel=1e-13)


def test_ordering_is_r_fastest():
    m = Grid(4, 2, 1).build(Geometry())
    f = np.arange(m.n_r * m.n_x).reshape(m.n_r, m.n_x)
    y = m.flatten(f)
    assert y[m.index(2, 1)] == f[2, 1]
    np.testing.assert_array_equal(m.unflatten(y), f)


@pytest.mark.parametrize("scheme", ["upwind", "central"])
def test_bandwidth_is_the_radial_cell_count(scheme):
    grid = Grid(7, 3, 2)
    op = assemble(grid.build(Geometry()), Scene.paper(), scheme)
    assert (op.lband, op.uband) == (grid.n_r, grid.n_r)
    assert sksundae.jacband.bandwidth(op.A.toarray()) == (grid.n_r, grid.n_r)


@pytest.mark.parametrize("scheme, reach", [("upwind", 1), ("central", 1), ("kappa", 2),
                                           ("vanleer", 1)])
def test_stencil_reach_in_4d(scheme, reach):
    """Couplings are to axial or radial neighbours only, within the scheme's reach."""
    grid = Grid(9, 3, 2)
    op = assemble(grid.build(Geometry()), Scene.paper(), scheme)
    S = op.stencil()
    assert S.shape == (9, 5, 9, 5)
    dk = S.coords[2] - S.coords[0]
    dj = S.coords[3] - S.coords[1]
    assert np.all((dk == 0) | (dj == 0))
    assert max(np.abs(dk).max(), np.abs(dj).max()) == reach
    np.testing.assert_array_equal(S.reshape((grid.n, grid.n)).todense(), op.A.toarray())


def test_grid_from_spacing_keeps_the_cell_size_when_the_layer_thickens():
    from mol_drum.numerics.grid import DEFAULT_GRID
    g = Geometry()
    assert Grid.from_spacing(g, *DEFAULT_GRID.spacing(g)) == DEFAULT_GRID
    thick = Geometry(surface_thickness=6.0)
    dr = DEFAULT_GRID.spacing(g)[2]
    grid = Grid.from_spacing(thick, *DEFAULT_GRID.spacing(g))
    assert grid.spacing(thick)[2] <= dr < grid.spacing(thick)[2] * 1.1
    assert grid.n_surface == 35                    # 6 mm / (3.6 mm / 21 cells)
    assert Grid.from_spacing(Geometry(surface_thickness=5.0), 1, 1, 3.6 / 21).n_surface == 30
    with pytest.raises(ValueError, match="dr_surface = 0 is out of range"):
        Grid.from_spacing(g, 1.0, 1.0, 0)
