"""A saved run names the integrator that made it with its options (the whole Solver), so
that its scene.toml repeats it; what no Solver can name is refused before it runs."""

import numpy as np
import pytest

from mol_drum import INTEGRATORS, Scene, Solver, get_integrator, load, solve
from mol_drum.io.scenefile import read_scene_file
from mol_drum.numerics.integrators import (
    CVODEIntegrator,
    ExpmIntegrator,
    Integrator,
    ScipyBDFIntegrator,
    integrator_spec,
    superlu_available,
)

SCENE = Scene(duration=0.1)


@pytest.mark.parametrize("instance, solver", [
    (CVODEIntegrator(linsolver="band"), Solver(integrator="cvode",
                                               options={"linsolver": "band"})),
    (CVODEIntegrator(linsolver="gmres", preconditioner=None),
     Solver(integrator="cvode", options={"preconditioner": None})),
    (CVODEIntegrator(), Solver()),
    (ScipyBDFIntegrator(), Solver(integrator="scipy-bdf")),
])
def test_hand_built_instance_is_deprecated_and_stored_as_its_name_and_options(
        instance, solver, tiny_grid):
    with pytest.warns(DeprecationWarning, match="Integrator instance"):
        res = solve(SCENE, tiny_grid, scheme="upwind", integrator=instance)
    assert res.solver == solver.replace(scheme="upwind")
    assert get_integrator(res.integrator, **res.integrator_options).config() \
        == instance.config()


def test_every_registered_name_is_stamped_with_itself_no_search():
    names = [n for n in INTEGRATORS if n != "cvode-sparse" or superlu_available()]
    assert get_integrator("cvode-gmres-radial").config() == get_integrator("cvode").config()
    for n in names:
        expected = "cvode" if n == "cvode-gmres-radial" else n
        assert get_integrator(n).spec == integrator_spec(get_integrator(n)) == (expected, {})
    assert get_integrator("cvode-band", max_step=0.5).spec == ("cvode-band",
                                                               {"max_step": 0.5})


def test_alias_is_recorded_by_its_canonical_name(tiny_grid):
    res = solve(SCENE, tiny_grid, integrator="cvode-gmres-radial")
    assert res.integrator == "cvode" and res.solver == Solver()


def test_options_are_saved_and_the_saved_scene_repeats_the_run(tiny_grid, tmp_path):
    res = solve(SCENE, tiny_grid, integrator="cvode-band", max_step=0.01)
    assert res.solver == Solver(integrator="cvode-band", options={"max_step": 0.01})
    assert res.integrator == "cvode-band" and res.integrator_options == {"max_step": 0.01}
    res.save(tmp_path / "run")
    text = (tmp_path / "run" / "scene.toml").read_text()
    assert "options = {max_step = 0.01}" in text
    assert load(tmp_path / "run").solver == res.solver
    spec = read_scene_file(tmp_path / "run" / "scene.toml")
    again = solve(spec.scene, spec.grid, solver=spec.solver)
    np.testing.assert_array_equal(again.diagram, res.diagram)


def test_an_option_toml_cannot_hold_refuses_to_save(tiny_grid, tmp_path):
    res = solve(SCENE, tiny_grid, integrator="cvode", preconditioner=None)
    with pytest.raises(ValueError, match="None"):
        res.save(tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_unregistered_integrator_is_refused_before_it_runs(tiny_grid):
    class Mine(ExpmIntegrator):
        name = "mine"

    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match="INTEGRATORS"):
        solve(SCENE, tiny_grid, scheme="upwind", integrator=Mine())


def test_config_reads_every_option():
    c = CVODEIntegrator(linsolver="band", krylov_dim=7, max_steps=10, max_step=0.5)
    assert c.config() == {"linsolver": "band", "preconditioner": None, "krylov_dim": 7,
                          "max_steps": 10, "max_step": 0.5, "jtimes": "operator"}
    assert isinstance(c, Integrator)


def test_a_name_given_to_save_is_deprecated_and_must_name_the_run_s(tiny_grid, tmp_path):
    res = solve(SCENE, tiny_grid, integrator="cvode")
    with pytest.warns(DeprecationWarning, match="integrator"):
        res.save(tmp_path / "alias", integrator="cvode-gmres-radial")   # same configuration
    assert read_scene_file(tmp_path / "alias" / "scene.toml").solver == Solver()
    with pytest.warns(DeprecationWarning), \
            pytest.raises(ValueError, match="not the integrator of this run"):
        res.save(tmp_path / "other", integrator="cvode-band")
    assert not (tmp_path / "other").exists()


def test_backend_that_hides_its_options_is_refused(tiny_grid):
    class Hidden(ScipyBDFIntegrator):
        def __init__(self, budget=1000):
            super().__init__(max_steps=budget)          # no attribute "budget"

    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match="INTEGRATORS"):
        solve(SCENE, tiny_grid, integrator=Hidden())
