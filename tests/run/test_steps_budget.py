"""A flow too fast for the integrator's step budget is refused before anything is built
(reliability-2 N16: flow.A[0] = 1e8 mm/h ground 70 s through max_steps first), and the
bound behind the refusal is a lower bound of the steps a run really takes."""

import time

import numpy as np
import pytest

from mol_drum import Grid, Scene, solve
from mol_drum.io.cli import main
from mol_drum.numerics.integrators import get_integrator
from mol_drum.run.budget import check_steps

GRID = Grid(40, 3, 2)


@pytest.mark.parametrize("a", [1e7, 1e8])
def test_a_flow_too_fast_for_the_krylov_path_is_refused_at_once(a):
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"flow\.A/flow\.B .* max_steps = 200000; use "
                                         r"integrator='cvode-band'"):
        solve(Scene.paper().replace(**{"flow.A[0]": a}), GRID)
    assert time.perf_counter() - t0 < 2.0


def test_the_band_path_is_not_refused_and_finishes():
    res = solve(Scene.paper().replace(**{"flow.A[0]": 1e8}), GRID, integrator="cvode-band")
    assert res.stats["steps"] < 5000


def test_paper_speeds_and_a_fast_but_possible_flow_pass():
    cvode = get_integrator("cvode")
    check_steps(Scene.paper(), Grid(600, 28, 21), cvode)
    check_steps(Scene.paper().replace(**{"flow.A[0]": 1e6}), GRID, cvode)


def test_a_large_krylov_space_is_not_bounded():
    """krylov_dim=50 spans the axial coupling (446 steps at 1e5 mm/h against 7,803 with the
    default 5): no bound is claimed, so the run is not refused."""
    fast = Scene.paper().replace(**{"flow.A[0]": 1e7})
    check_steps(fast, GRID, get_integrator("cvode", krylov_dim=50))
    with pytest.raises(ValueError, match="krylov_dim=50"):
        check_steps(fast, GRID, get_integrator("cvode"))


@pytest.mark.parametrize("scheme", ["upwind", "kappa"])
def test_the_bound_is_below_the_steps_taken(scheme):
    """min_steps is what the refusal trusts: a run must take at least that many."""
    scene = Scene.paper().replace(**{"flow.A[0]": 2e4, "duration": 1.0})
    res = solve(scene, GRID, scheme=scheme)
    x = np.linspace(0, scene.geometry.length, 2049)
    from mol_drum.model.velocity import surface_velocity
    speed = np.abs(surface_velocity(x, scene.flow, scene.geometry.length)).max()
    bound = get_integrator("cvode").min_steps(speed, 1.0, scene.geometry.length / GRID.nx)
    assert bound > 50 and res.stats["steps"] >= bound


def test_cli_refuses_in_one_line(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    assert main(["scene", str(scene)]) == 0
    text = scene.read_text().replace("A = [", "A = [1e8, ", 1)
    scene.write_text(text)
    capsys.readouterr()
    code = main(["run", str(scene), "--grid", "40,3,2", "--no-figures",
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "flow.A/flow.B" in err[0]
    assert not (tmp_path / "out").exists()


def test_a_flow_the_fewest_measured_steps_cannot_finish_is_refused():
    """0.05 steps a crossing let this run (3.5e6 crossings: 1.7e5 < 200,000 steps); the
    fewest measured, 0.069, need 2.4e5."""
    with pytest.raises(ValueError, match="max_steps = 200000"):
        check_steps(Scene(duration=0.3).replace(**{"flow.A[0]": 1e8}), GRID,
                    get_integrator("cvode"))


def test_a_flow_too_fast_for_the_measured_rates_is_warned_and_names_the_speed(monkeypatch):
    """flow.A[0] = 1e8 over 0.2 h (2.3e6 crossings) took 0.13 steps a crossing and ran out
    after 73 s, advising tolerances; now it is warned about up front, and the failure names
    the flow speed."""
    from mol_drum.numerics.integrators import IntegrationError
    scene = Scene(duration=0.2).replace(**{"flow.A[0]": 1e8})
    (note,) = check_steps(scene, GRID, get_integrator("cvode"))
    assert "1e+08 mm/h" in note and "likely run out" in note and "cvode-band" in note
    cls = type(get_integrator("cvode"))

    def out_of_steps(self, *args, **kwargs):
        raise IntegrationError("CVODE used its whole budget of max_steps = 200000 steps", 0.1)

    monkeypatch.setattr(cls, "integrate", out_of_steps)
    with pytest.warns(UserWarning, match="likely run out"), \
            pytest.raises(IntegrationError, match=r"likely cause: flow\.A/flow\.B .*1e\+08"):
        solve(scene, GRID)
    assert check_steps(Scene(duration=0.2), GRID, get_integrator("cvode")) == []
