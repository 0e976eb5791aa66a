"""The steady two-layer convection field, Eqs. (3), (5), (6) of the paper (mm, h).

Surface axial velocity (Eq. 3), a Fourier series in x~ = x/L - 1/2:

.. math:: v_x^s(x) = \\sum_k A_k \\sin(2k\\pi\\tilde x) + B_k \\cos((2k-1)\\pi\\tilde x)

Inner axial velocity from zero net flux through every cross-section (Eq. 5):

.. math:: v_x^i(x) = -\\frac{r_s^2 - r_b^2}{r_b^2 - r_i^2} v_x^s(x)

Radial velocity from continuity with v_r = 0 on the wall bounding each layer (Eq. 6):

.. math:: v_r^\\alpha(x, r) = \\frac{r_\\alpha^2 - r^2}{2r} \\frac{d v_x^\\alpha}{dx},
          \\quad r_\\alpha = r_i \\text{ (inner)},\\ r_s \\text{ (surface)}

All of it derives from the Stokes stream function (r v_x = dpsi/dr, r v_r = -dpsi/dx)

.. math:: \\psi = \\tfrac12 (r^2 - r_\\alpha^2)\\, v_x^\\alpha(x)

which is continuous at r_b and zero on every wall (MODEL.md, Velocity field).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .params import Geometry, SurfaceFlow

if TYPE_CHECKING:
    from .scene import Scene

__all__ = ["VelocityField", "surface_velocity", "surface_velocity_slope", "velocity_profiles"]


@dataclass(frozen=True)
class VelocityField:
    """The flow of one scene, evaluated on arrays (broadcasting r against x).

    Parameters
    ----------
    geometry : Geometry
    flow : SurfaceFlow
    """

    geometry: Geometry
    flow: SurfaceFlow

    @property
    def inner_ratio(self) -> float:
        """v_x^i / v_x^s = -(r_s^2 - r_b^2)/(r_b^2 - r_i^2), Eq. (5) (dimensionless)."""
        g = self.geometry
        rb = g.r_boundary
        return -(g.r_outer**2 - rb**2) / (rb**2 - g.r_inner**2)

    def vx_surface(self, x):
        """v_x^s(x) (mm/h), Eq. (3)."""
        return surface_velocity(x, self.flow, self.geometry.length)

    def vx_inner(self, x):
        """v_x^i(x) (mm/h), Eq. (5)."""
        return self.inner_ratio * self.vx_surface(x)

    def vx(self, r, x):
        """Axial velocity v_x(r, x) (mm/h): v_x^s where r > r_b, v_x^i where r <= r_b."""
        r, x = np.broadcast_arrays(np.asarray(r, float), np.asarray(x, float))
        vs = self.vx_surface(x)
        return np.where(r > self.geometry.r_boundary, vs, self.inner_ratio * vs)

    def vr(self, r, x):
        """Radial velocity v_r(r, x) (mm/h), Eq. (6); continuous at r_b."""
        g = self.geometry
        r, x = np.broadcast_arrays(np.asarray(r, float), np.asarray(x, float))
        slope = surface_velocity_slope(x, self.flow, g.length)
        surface = r > g.r_boundary
        r_alpha = np.where(surface, g.r_outer, g.r_inner)
        factor = np.where(surface, 1.0, self.inner_ratio)
        return (r_alpha**2 - r**2) / (2.0 * r) * factor * slope

    def psi(self, r, x):
        """Stokes stream function psi(r, x) (mm^3/h), zero on every wall.

        r v_x = dpsi/dr and r v_r = -dpsi/dx; the volume flux through a face is 2 pi times
        the difference of psi at its ends.
        """
        g = self.geometry
        r, x = np.broadcast_arrays(np.asarray(r, float), np.asarray(x, float))
        vs = self.vx_surface(x)
        surface = r > g.r_boundary
        inner = 0.5 * (r**2 - g.r_inner**2) * self.inner_ratio * vs
        outer = 0.5 * (r**2 - g.r_outer**2) * vs
        return np.where(surface, outer, inner)


def surface_velocity(x, flow: SurfaceFlow, length: float):
    """v_x^s(x) (mm/h) of Eq. (3) at axial positions ``x`` (mm)."""
    xt = np.asarray(x, dtype=float) / length - 0.5
    v = np.zeros_like(xt)
    for k, a in enumerate(flow.A, start=1):
        v += a * np.sin(2 * k * np.pi * xt)
    for k, b in enumerate(flow.B, start=1):
        v += b * np.cos((2 * k - 1) * np.pi * xt)
    return v


def surface_velocity_slope(x, flow: SurfaceFlow, length: float):
    """dv_x^s/dx (1/h), the derivative of Eq. (3)."""
    xt = np.asarray(x, dtype=float) / length - 0.5
    dv = np.zeros_like(xt)
    for k, a in enumerate(flow.A, start=1):
        dv += a * (2 * k * np.pi / length) * np.cos(2 * k * np.pi * xt)
    for k, b in enumerate(flow.B, start=1):
        dv -= b * ((2 * k - 1) * np.pi / length) * np.sin((2 * k - 1) * np.pi * xt)
    return dv


def velocity_profiles(scene: Scene, x: np.ndarray) -> dict:
    """Fig. 2c and 3a: v_x^s, v_x^i (mm/h) and v_r^i at r = r_b (mm/h) against x (mm)."""
    v = scene.velocity
    x = np.asarray(x, float)
    rb = scene.geometry.r_boundary
    return {"x": x, "vx_surface": v.vx_surface(x), "vx_inner": v.vx_inner(x),
            "vr_inner_at_rb": v.vr(np.full_like(x, rb * (1 - 1e-12)), x)}
