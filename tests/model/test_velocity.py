"""The flow field of Eqs. (3), (5), (6) and its stream function (MODEL.md)."""

import numpy as np
import pytest

from mol_drum import Geometry, Scene, SurfaceFlow, VelocityField

RNG = np.random.default_rng(2)


def field(A=(20, 6, 3, 1.5), B=(0, 0, 0, 0), thickness=3.6):
    return VelocityField(Geometry(surface_thickness=thickness), SurfaceFlow(A, B))


@pytest.mark.parametrize("B", [(0, 0, 0, 0), (3, -2, 1, 0.5)])
def test_velocity_vanishes_at_end_walls(B):
    v = field(B=B)
    assert np.allclose(v.vx_surface(np.array([0.0, 345.0])), 0, atol=1e-12)


def test_psi_zero_on_every_wall():
    v = field(A=RNG.normal(size=5), B=RNG.normal(size=3))
    g = v.geometry
    x = np.linspace(0, g.length, 50)
    r = np.linspace(g.r_inner, g.r_outer, 50)
    for vals in (v.psi(g.r_inner, x), v.psi(g.r_outer, x), v.psi(r, 0.0), v.psi(r, g.length)):
        assert np.max(np.abs(vals)) < 1e-9


def test_vr_and_psi_continuous_at_rb():
    v = field(A=RNG.normal(size=4), B=RNG.normal(size=4))
    rb = v.geometry.r_boundary
    x = np.linspace(0, 345, 101)
    eps = 1e-9
    np.testing.assert_allclose(v.vr(rb - eps, x), v.vr(rb + eps, x), atol=1e-6)
    np.testing.assert_allclose(v.psi(rb - eps, x), v.psi(rb + eps, x), atol=1e-6)


def test_net_axial_flux_zero_through_every_cross_section():
    """Eq. (5): pi (r_b^2 - r_i^2) v_x^i + pi (r_s^2 - r_b^2) v_x^s = 0."""
    v = field(A=RNG.normal(size=4), B=RNG.normal(size=4))
    g = v.geometry
    x = np.linspace(0, 345, 77)
    rb = g.r_boundary
    flux = np.pi * (rb**2 - g.r_inner**2) * v.vx_inner(x) + \
        np.pi * (g.r_outer**2 - rb**2) * v.vx_surface(x)
    assert np.max(np.abs(flux)) < 1e-9 * np.max(np.abs(v.vx_surface(x))) * g.r_outer**2


def test_stream_function_reproduces_velocities():
    """r v_x = dpsi/dr and r v_r = -dpsi/dx, checked by central differences."""
    v = field(A=RNG.normal(size=4), B=RNG.normal(size=4))
    h = 1e-5
    for r in (25.0, 38.0):
        x = np.linspace(10, 335, 40)
        dpsi_dr = (v.psi(r + h, x) - v.psi(r - h, x)) / (2 * h)
        dpsi_dx = (v.psi(r, x + h) - v.psi(r, x - h)) / (2 * h)
        np.testing.assert_allclose(r * v.vx(r, x), dpsi_dr, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(r * v.vr(r, x), -dpsi_dx, rtol=1e-6, atol=1e-6)


def test_default_flow_centre_to_walls_and_inner_return():
    v = Scene.paper().velocity
    x = np.linspace(0, 345, 3451)
    vs = v.vx_surface(x)
    assert np.all(vs[(x > 5) & (x < 170)] < 0) and np.all(vs[(x > 175) & (x < 340)] > 0)
    assert 20 < vs.max() < 24                      # "peak about 22 mm/h"
    assert v.inner_ratio == pytest.approx(-(1600 - 36.4**2) / (36.4**2 - 400), rel=1e-12)  # ~0.3


def test_two_counter_rotating_vortices():
    """Fig. 3(b): psi > 0 in the left half (counter-clockwise), < 0 in the right half."""
    v = Scene.paper().velocity
    g = v.geometry
    r = np.linspace(g.r_inner + 0.1, g.r_outer - 0.1, 30)[:, None]
    assert np.all(v.psi(r, np.linspace(5, 165, 30)[None, :]) > 0)
    assert np.all(v.psi(r, np.linspace(180, 340, 30)[None, :]) < 0)
