"""solve_many: scenes sharing a grid in one block-diagonal run, each as its own solve."""

import numpy as np
import pytest

import mol_drum
from mol_drum import Grid, Scene, solve, solve_many

GRID = Grid(60, 4, 3)


def _scenes():
    base = Scene.paper().replace(duration=1.0)
    return [base,
            base.replace(**{"diffusion.surface_axial": 60.0, "flow.A[0]": 25.0}),
            base.replace(**{"geometry.surface_thickness": 3.0}),
            base.replace(**{"flow.B[1]": 2.0})]


@pytest.mark.parametrize("scheme", ["kappa", "rational3"])
def test_each_diagram_as_its_own_solve(scheme):
    scenes = _scenes()
    many = solve_many(scenes, GRID, scheme=scheme)
    assert len(many) == len(scenes)
    for scene, r in zip(scenes, many):
        own = solve(scene, GRID, scheme=scheme)
        assert r.scene == scene
        assert r.diagram.shape == own.diagram.shape
        assert np.abs(r.diagram - own.diagram).max() <= 1e-3
        assert r.stats["blocks"] == len(scenes)
        assert r.mass_drift < 1e-9


def test_a_batch_of_symmetric_scenes_uses_the_half_drum():
    base = Scene.paper().replace(duration=0.5)
    many = solve_many([base, base.replace(**{"diffusion.surface_axial": 50.0})], GRID)
    assert all(r.stats["domain"].startswith("half") for r in many)
    assert np.abs(many[1].diagram - solve(many[1].scene, GRID).diagram).max() <= 1e-3


def test_exported_and_refusals():
    assert mol_drum.solve_many is solve_many and mol_drum.run.solve_many is solve_many
    base = Scene.paper().replace(duration=0.5)
    with pytest.raises(ValueError, match="at least one"):
        solve_many([], GRID)
    with pytest.raises(ValueError, match="same duration"):
        solve_many([base, base.replace(duration=0.25)], GRID)
    with pytest.raises(ValueError, match="cvode-band"):
        solve_many([base], GRID, integrator="cvode-band")
