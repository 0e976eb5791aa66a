"""Diffusion: the layer lookup and the interface rule, each in one place."""

import numpy as np
import pytest

from mol_drum import Diffusion, Grid, Scene, assemble
from mol_drum.model.params import Diffusion as DiffusionClass
from mol_drum.verification import baseline


def test_per_row_gives_each_row_its_layer():
    d = Diffusion(surface_axial=1.0, surface_radial=2.0, inner_axial=3.0, inner_radial=4.0)
    Dx, Dr = d.per_row([False, False, True])
    np.testing.assert_array_equal(Dx, [3.0, 3.0, 1.0])
    np.testing.assert_array_equal(Dr, [4.0, 4.0, 2.0])
    assert Dx.dtype == float


def test_operator_and_baseline_read_the_layers_through_per_row(monkeypatch):
    calls = []
    original = DiffusionClass.per_row

    def spy(self, is_surface):
        calls.append(np.asarray(is_surface).tolist())
        return original(self, is_surface)

    monkeypatch.setattr(DiffusionClass, "per_row", spy)
    scene = Scene.paper()
    mesh = Grid(9, 2, 3).build(scene.geometry)
    assemble(mesh, scene)
    baseline.stencil(mesh, scene)
    expected = [False, False, True, True, True]
    assert calls == [expected, expected]


@pytest.mark.parametrize("rule, expected", [
    ("arithmetic", (1 * 2.0 + 3 * 10.0) / 4),      # 8: the mean of D along the segment
    ("harmonic", 4 / (1 / 2.0 + 3 / 10.0)),         # 5: resistances 1/2 and 3/10 in series
])
def test_interface_rules_are_distance_weighted(rule, expected):
    d = Diffusion(interface=rule)
    assert d.face_diffusivity(2.0, 10.0, 1.0, 3.0) == pytest.approx(expected, rel=1e-15)
    # swapping the sides swaps the weights
    assert d.face_diffusivity(10.0, 2.0, 3.0, 1.0) == pytest.approx(expected, rel=1e-15)


def test_interface_rules_with_equal_distances_and_equal_sides():
    rng = np.random.default_rng(3)
    D_m, D_p, h_m, h_p = rng.uniform(0.1, 50, (4, 100))
    ari = Diffusion(interface="arithmetic")
    har = Diffusion(interface="harmonic")
    np.testing.assert_allclose(ari.face_diffusivity(D_m, D_p, h_m, h_m), 0.5 * (D_m + D_p),
                               rtol=1e-14)
    np.testing.assert_allclose(har.face_diffusivity(D_m, D_p, h_m, h_m),
                               2 * D_m * D_p / (D_m + D_p), rtol=1e-14)
    for rule in (ari, har):
        np.testing.assert_allclose(rule.face_diffusivity(D_m, D_m, h_m, h_p), D_m, rtol=1e-14)
    a, h = ari.face_diffusivity(D_m, D_p, h_m, h_p), har.face_diffusivity(D_m, D_p, h_m, h_p)
    assert np.all(h <= a * (1 + 1e-14))                          # weighted HM <= AM
    assert np.all((np.minimum(D_m, D_p) * (1 - 1e-14) <= h)
                  & (a <= np.maximum(D_m, D_p) * (1 + 1e-14)))
    assert har.face_diffusivity(0.0, 30.0, 1.0, 1.0) == 0.0
    assert ari.face_diffusivity(0.0, 30.0, 1.0, 3.0) == pytest.approx(22.5)


def test_central_interpolates_linearly_across_the_unequal_cells_at_rb():
    from mol_drum import SCHEMES
    g = Scene.paper().geometry
    mesh = Grid(3, 28, 21).build(g)
    w = SCHEMES["central"].weights(np.ones((mesh.n_r - 1, 1)), mesh.r_faces, mesh.n_inner - 1)
    dr_i, dr_s = np.diff(mesh.r_faces)[[0, -1]]
    f = mesh.n_inner - 1                          # the interior face on r_b
    assert w[1][f, 0] == pytest.approx(dr_i / (dr_i + dr_s), rel=1e-12)
    assert w[0][f, 0] == pytest.approx(dr_s / (dr_i + dr_s), rel=1e-12)
    assert w[1][f - 1, 0] == pytest.approx(0.5) and w[1][f + 1, 0] == pytest.approx(0.5)
