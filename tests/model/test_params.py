"""Every bad parameter raises a ValueError naming the parameter (issue 2, Bad input)."""

import dataclasses
import math

import numpy as np
import pytest

from mol_drum import Diffusion, Geometry, Grid, Observe, Pulses, Scene, SurfaceFlow, solve


@pytest.mark.parametrize("make, name", [
    (lambda: Diffusion(surface_axial=-1), "surface_axial"),
    (lambda: Diffusion(inner_radial=math.inf), "inner_radial"),
    (lambda: Diffusion(surface_radial=math.nan), "surface_radial"),
    (lambda: Diffusion(interface="geometric"), "interface"),
    (lambda: Geometry(surface_thickness=0), "surface_thickness"),
    (lambda: Geometry(surface_thickness=20), "surface_thickness"),
    (lambda: Geometry(surface_thickness=-1), "surface_thickness"),
    (lambda: Geometry(r_inner=40, r_outer=40), "r_outer"),
    (lambda: Geometry(r_inner=50), "r_outer"),
    (lambda: Geometry(length=0), "length"),
    (lambda: SurfaceFlow(A=(1.0, math.nan)), "A"),
    (lambda: SurfaceFlow(B=(math.inf,)), "B"),
    (lambda: Grid(nx=0), "nx"),
    (lambda: Grid(n_inner=0), "n_inner"),
    (lambda: Grid(n_surface=0), "n_surface"),
    (lambda: Grid(nx=2.5), "nx"),
    (lambda: Scene(duration=0), "duration"),
    (lambda: Scene(duration=-1), "duration"),
    (lambda: Scene(duration=math.nan), "duration"),
    (lambda: Scene(observe=Observe(snapshots=(6.0,))), "snapshots"),
    (lambda: Scene(observe=Observe(snapshots=(-0.1,))), "snapshots"),
    (lambda: Scene(duration=0.001), "diagram_every"),
    (lambda: Observe(diagram_every=0), "diagram_every"),
    (lambda: Pulses(width=0), "width"),
    (lambda: Pulses(edge=-0.1), "edge"),
    (lambda: Pulses(count=0), "count"),
    (lambda: Pulses(count=2, centres=(1.0,)), "centres"),
    (lambda: Scene(initial=Pulses(count=1, centres=(400.0,))), "centres"),
    (lambda: Scene(initial=42), "initial"),
])
def test_bad_input_names_the_parameter(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_error_message_gives_the_allowed_range():
    with pytest.raises(ValueError, match=r"0 < surface_thickness < r_outer - r_inner = 20"):
        Geometry(surface_thickness=25)


@pytest.mark.parametrize("phi0, match", [
    (lambda r, x: np.ones((3, 3)), "shape"),
    (lambda r, x: np.full(np.broadcast(r, x).shape, np.nan), "non-finite"),
])
def test_bad_initial_function(phi0, match, tiny_grid):
    with pytest.raises(ValueError, match=match):
        solve(Scene(initial=phi0, duration=0.1), tiny_grid)


@pytest.mark.parametrize("kw, name", [({"rtol": 0}, "rtol"), ({"atol": -1}, "atol"),
                                      ({"scheme": "quick"}, "scheme"),
                                      ({"integrator": "rk4"}, "integrator"),
                                      ({"krylov_dim": 0}, "krylov_dim")])
def test_bad_solver_options(kw, name, tiny_grid):
    with pytest.raises(ValueError, match=name):
        solve(Scene(duration=0.1), tiny_grid, **kw)


def test_r_boundary_is_the_thickness_reading():
    assert Geometry().r_boundary == pytest.approx(36.4)


def test_frozen_and_replace():
    g = Geometry()
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.length = 1.0
    s = dataclasses.replace(Scene.paper(), duration=1.0)
    assert s.duration == 1.0 and s.geometry == g


@pytest.mark.parametrize("obj", [Geometry(), SurfaceFlow(A=(1, 2, 3, 4, 5)), Diffusion(),
                                 Pulses(count=3, centres=(10, 20, 30)), Observe(snapshots=(1,)),
                                 Grid(10, 2, 3)])
def test_dict_round_trip(obj):
    assert type(obj).from_dict(obj.to_dict()) == obj


def test_from_dict_rejects_unknown_keys():
    with pytest.raises(ValueError, match="unknown Geometry key"):
        Geometry.from_dict({"radius": 3})


def test_default_pulses_are_at_k_L_over_8():
    np.testing.assert_allclose(Pulses().centres_mm(345.0), 345.0 * np.arange(1, 8) / 8)


@pytest.mark.parametrize("every, duration", [(0.1, 0.3), (0.1, 0.7), (1 / 120, 5.0),
                                             (0.05, 0.2)])
def test_diagram_times_never_pass_the_end(every, duration):
    times = Observe(diagram_every=every).diagram_times(duration)
    assert times[-1] == duration and times.max() <= duration
    assert np.all(np.diff(times) > 0)
