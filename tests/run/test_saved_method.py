"""A saved run names the integrator that made it, or refuses to be saved."""

import pytest

from mol_drum import INTEGRATORS, Scene, get_integrator, solve
from mol_drum.io.scenefile import read_scene_file
from mol_drum.numerics.integrators import (
    CVODEIntegrator,
    ExpmIntegrator,
    Integrator,
    ScipyBDFIntegrator,
    superlu_available,
)

SCENE = Scene(duration=0.1)


@pytest.mark.parametrize("instance, name", [
    (CVODEIntegrator(linsolver="band"), "cvode-band"),
    (CVODEIntegrator(linsolver="gmres", preconditioner=None), "cvode-gmres"),
    (CVODEIntegrator(), "cvode"),
    (ScipyBDFIntegrator(), "scipy-bdf"),
])
def test_hand_built_instance_is_saved_under_its_registry_name(instance, name, tiny_grid,
                                                              tmp_path):
    res = solve(SCENE, tiny_grid, scheme="upwind", integrator=instance)
    assert res.integrator == name and res.integrator_options == {}
    res.save(tmp_path)
    assert read_scene_file(tmp_path / "scene.toml").solver.integrator == name


def test_every_registered_configuration_has_one_identity():
    names = [n for n in INTEGRATORS if n != "cvode-sparse" or superlu_available()]
    specs = {n: get_integrator(n).config() for n in names}
    assert specs["cvode-gmres-radial"] == specs["cvode"]
    from mol_drum.numerics.integrators import integrator_spec
    for n in names:
        expected = "cvode" if n == "cvode-gmres-radial" else n
        assert integrator_spec(get_integrator(n)) == (expected, {})


def test_alias_is_recorded_by_its_canonical_name(tiny_grid):
    res = solve(SCENE, tiny_grid, integrator="cvode-gmres-radial")
    assert res.integrator == "cvode"


def test_options_the_scene_file_cannot_hold_refuse_to_save(tiny_grid, tmp_path):
    res = solve(SCENE, tiny_grid, integrator="cvode-band", max_step=0.01)
    assert res.integrator == "cvode-band" and res.integrator_options == {"max_step": 0.01}
    with pytest.raises(ValueError, match="max_step"):
        res.save(tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_unregistered_integrator_refuses_to_save(tiny_grid, tmp_path):
    class Mine(ExpmIntegrator):
        name = "mine"

    res = solve(SCENE, tiny_grid, scheme="upwind", integrator=Mine())
    assert res.integrator == ""
    with pytest.raises(ValueError, match="not one of mol_drum.INTEGRATORS"):
        res.save(tmp_path / "run")


def test_config_reads_every_option():
    c = CVODEIntegrator(linsolver="band", krylov_dim=7, max_steps=10, max_step=0.5)
    assert c.config() == {"linsolver": "band", "preconditioner": None, "krylov_dim": 7,
                          "max_steps": 10, "max_step": 0.5, "jtimes": "operator"}
    assert isinstance(c, Integrator)


def test_a_name_given_to_save_must_build_the_same_integrator(tiny_grid, tmp_path):
    res = solve(SCENE, tiny_grid, integrator="cvode")
    res.save(tmp_path / "alias", integrator="cvode-gmres-radial")      # same configuration
    assert read_scene_file(tmp_path / "alias" / "scene.toml").solver.integrator \
        == "cvode-gmres-radial"
    with pytest.raises(ValueError, match="not the integrator of this run"):
        res.save(tmp_path / "other", integrator="cvode-band")
    assert not (tmp_path / "other").exists()


def test_backend_that_hides_its_options_runs_and_refuses_to_save(tiny_grid, tmp_path):
    class Hidden(ScipyBDFIntegrator):
        def __init__(self, budget=1000):
            super().__init__(max_steps=budget)          # no attribute "budget"

    res = solve(SCENE, tiny_grid, integrator=Hidden())
    assert res.integrator == "" and res.mass.size
    with pytest.raises(ValueError, match="not one of"):
        res.save(tmp_path / "run")
