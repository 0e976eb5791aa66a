"""Degenerate layers are refused or warned about up front, naming surface_thickness and the
velocity of Eq. (5) (D6); the initial field is checked (D8, D9)."""

import time
import warnings

import numpy as np
import pytest

from mol_drum import Geometry, Grid, IntegrationError, Observe, Pulses, Scene, solve
from mol_drum.io.cli import main
from mol_drum.numerics.initial import pulses

QUICK = dict(duration=0.2, observe=Observe(diagram_every=0.05))


@pytest.mark.parametrize("thickness, words", [
    (20 - 1e-12, ["surface_thickness", "Eq. (5)", "mm/h"]),
    (1e-9, ["surface_thickness", "stiffest layer"]),
])
def test_a_layer_that_cannot_be_run_is_refused_at_once(thickness, words):
    start = time.perf_counter()
    with pytest.raises(ValueError) as info:
        solve(Scene(geometry=Geometry(surface_thickness=thickness), **QUICK), Grid(60, 4, 3))
    assert time.perf_counter() - start < 2.0
    assert all(w in str(info.value) for w in words), info.value


def test_a_slow_layer_is_warned_about_and_a_failure_names_it(grid_xs):
    scene = Scene(geometry=Geometry(surface_thickness=19.999), **QUICK)
    with pytest.warns(UserWarning, match=r"surface_thickness = 19.999 .* 3e\+04 times"):
        with pytest.raises(IntegrationError, match="likely cause: surface_thickness"):
            solve(scene, grid_xs, max_steps=3)


def test_ordinary_layers_give_no_warning(grid_xs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = solve(Scene(**QUICK), grid_xs)
    assert [str(w.message) for w in caught] == [] and res.mass_drift <= 1e-10


def test_cli_prints_the_layer_warning_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text("duration = 0.05\n[geometry]\nsurface_thickness = 0.001\n"
                                     "[observe]\ndiagram_every = 0.05\n")
    assert main(["run", "s.toml", "--grid", "11,2,1", "--quiet", "--no-figures"]) == 0
    err = capsys.readouterr().err
    assert "mol_drum: warning: surface_thickness = 0.001 mm" in err and "UserWarning" not in err


@pytest.mark.parametrize("edge", [1e-310, 1e-300, 5e-324])
def test_a_subnormal_edge_is_a_top_hat(edge):
    mesh = Grid(60, 4, 3).build(Geometry())
    tiny = pulses(mesh, Pulses(edge=edge), 345.0)
    np.testing.assert_array_equal(tiny, pulses(mesh, Pulses(edge=0.0), 345.0))
    result = solve(Scene(initial=Pulses(edge=edge), **QUICK), Grid(60, 4, 3))
    assert np.isfinite(result.diagram).all() and result.mass_drift < 1e-10


def test_initial_values_outside_0_1_warn_and_complex_values_are_refused(grid_xs):
    with pytest.warns(UserWarning, match=r"\[-1, -1\], outside \[0, 1\]"):
        solve(Scene(initial=lambda r, x: -1.0 + 0 * x, **QUICK), grid_xs)
    with pytest.raises(ValueError, match="real"):
        solve(Scene(initial=lambda r, x: (1 + 1j) * (x > 100), **QUICK), grid_xs)
