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
