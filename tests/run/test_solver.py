"""Solver is the one value of "how to solve": solve, Result, save/load, sweep, companion."""

import numpy as np
import pytest

from mol_drum import Scene, Solver, load, solve, sweep
from mol_drum.numerics import integrators as integ
from mol_drum.numerics.integrators import CVODEIntegrator, get_integrator, integrator_spec

SCENE = Scene(duration=0.2)


def test_solver_equals_the_keywords_bitwise(tiny_grid):
    by_value = solve(SCENE, tiny_grid, solver=Solver(scheme="kappa", rtol=1e-4,
                                                     integrator="cvode-band"))
    by_keywords = solve(SCENE, tiny_grid, scheme="kappa", rtol=1e-4, integrator="cvode-band")
    np.testing.assert_array_equal(by_value.diagram, by_keywords.diagram)
    np.testing.assert_array_equal(by_value.mass, by_keywords.mass)
    assert by_value.solver == by_keywords.solver == Solver(scheme="kappa", rtol=1e-4,
                                                           integrator="cvode-band")


def test_keywords_override_the_solver_and_result_reads_it(tiny_grid):
    res = solve(SCENE, tiny_grid, solver=Solver(scheme="kappa", atol=1e-7), scheme="upwind")
    assert res.solver == Solver(scheme="upwind", atol=1e-7)
    assert (res.scheme, res.integrator, res.rtol, res.atol) == ("upwind", "cvode", 1e-3, 1e-7)
    assert solve(SCENE, tiny_grid).solver == Solver()


def test_bad_solver_is_refused_naming_it(tiny_grid):
    with pytest.raises(ValueError, match="solver must be a mol_drum.Solver"):
        solve(SCENE, tiny_grid, solver={"scheme": "kappa"})
    with pytest.raises(ValueError, match="rtol"):
        solve(SCENE, tiny_grid, solver=Solver(), rtol=2.0)


def test_saved_run_round_trips_its_solver(tiny_grid, tmp_path):
    res = solve(SCENE, tiny_grid, solver=Solver(scheme="vanleer", rtol=1e-4))
    res.save(tmp_path / "run")
    assert load(tmp_path / "run").solver == res.solver


def test_integrator_options_are_kept_in_the_solver(tiny_grid):
    res = solve(SCENE, tiny_grid, integrator="cvode-band", max_step=0.01)
    assert res.solver == Solver(integrator="cvode-band", options={"max_step": 0.01})
    assert (res.integrator, res.integrator_options) == ("cvode-band", {"max_step": 0.01})
    by_value = solve(SCENE, tiny_grid, solver=res.solver)
    np.testing.assert_array_equal(by_value.diagram, res.diagram)


def test_solver_options_are_checked_against_the_factory_and_frozen():
    with pytest.raises(ValueError, match="krylov"):
        Solver(options={"krylov": 3})
    with pytest.raises(ValueError, match="krylov_dim"):
        Solver(options={"krylov_dim": 0})
    with pytest.raises(ValueError, match="options"):
        Solver(options=[("krylov_dim", 3)])
    s = Solver(options={"krylov_dim": 10, "max_step": 0.5})
    assert hash(s) == hash(Solver(options={"max_step": 0.5, "krylov_dim": 10}))
    assert Solver.from_dict(s.to_dict()) == s and s.to_dict()["options"] == s.options
    with pytest.raises(TypeError):
        s.options["krylov_dim"] = 3


def test_result_method_success_message_are_deprecated(tiny_grid):
    res = solve(SCENE, tiny_grid)
    for name, value in (("success", True), ("message", "completed")):
        with pytest.warns(DeprecationWarning, match=name):
            assert getattr(res, name) == value
    with pytest.warns(DeprecationWarning, match="method"):
        assert "cvode" in res.method


def test_get_integrator_stamps_its_spec_and_solve_builds_one_integrator(tiny_grid,
                                                                        monkeypatch):
    made = get_integrator("cvode-gmres-radial")
    assert made.spec == ("cvode", {}) and integrator_spec(made) == ("cvode", {})
    solve(SCENE, tiny_grid)                     # the registry's configurations are cached
    built = []
    original = CVODEIntegrator.__init__

    def counting(self, *args, **kwargs):
        built.append(kwargs)
        original(self, *args, **kwargs)

    monkeypatch.setattr(CVODEIntegrator, "__init__", counting)
    solve(SCENE, tiny_grid, integrator="cvode-band")
    assert len(built) == 1, built               # not one per registered factory
    assert integ.INTEGRATORS["cvode-band"].options == {"linsolver": "band"}


def test_sweep_takes_the_solver(tiny_grid):
    vary = {"diffusion.surface_axial": [20.0, 30.0]}
    a = sweep(SCENE, vary, tiny_grid, solver=Solver(scheme="kappa"), measure="result")
    b = sweep(SCENE, vary, tiny_grid, scheme="kappa", measure="result")
    for ra, rb in zip(a.results, b.results):
        assert ra.solver == rb.solver == Solver(scheme="kappa")
        np.testing.assert_array_equal(ra.diagram, rb.diagram)
    c = sweep(SCENE, vary, tiny_grid, scheme="kappa", krylov_dim=7, measure="result")
    assert c.results[0].solver == Solver(scheme="kappa", options={"krylov_dim": 7})


def test_store_key_holds_the_integrator_options():
    from mol_drum.batch.store import point_key
    from mol_drum.numerics.grid import Grid

    def key(**options):
        return point_key(SCENE, Grid(20, 3, 2), options, len)

    assert key() == key(solver=Solver()) == key(integrator="cvode-gmres-radial")
    assert key(krylov_dim=7) == key(solver=Solver(options={"krylov_dim": 7})) != key()
    with pytest.raises(ValueError, match="krylov"):
        key(krylov=7)


def test_companion_run_keeps_the_solver(tiny_grid):
    from mol_drum.run.companion import solve_from_below

    res = solve(Scene(duration=0.1), tiny_grid, solver=Solver(scheme="kappa", rtol=1e-4))
    assert solve_from_below(res).solver == res.solver
