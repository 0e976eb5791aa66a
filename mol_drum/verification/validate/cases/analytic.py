"""Analytic modes of pure diffusion: the axial cosine and the radial Bessel mode.

The one home of both modes: the validation cases here and the unit tests of the solver and
the baseline (``tests/run/test_solve.py``, ``tests/verification/test_baseline.py``) use
:class:`AxialMode`, :func:`bessel_wavenumber` and :class:`RadialMode`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

from ....model.params import Diffusion, Observe
from ....model.scene import Scene
from ....numerics.grid import Grid
from .context import NO_FLOW, Context, ConvergenceCurve, Row, order_row

__all__ = ["AxialMode", "RadialMode", "bessel_wavenumber", "axial_scene", "radial_scene",
           "analytic_axial", "analytic_radial"]

AXIAL_D = 40.0          # mm^2/h, both layers
AXIAL_T = 5.0           # h
RADIAL_D = 30.0         # mm^2/h, both layers
RADIAL_T = 1.0          # h


@dataclass(frozen=True)
class AxialMode:
    """phi = 1/2 + 1/2 cos(pi x / L) exp(-D (pi/L)^2 t): the first no-flux axial mode of
    pure axial diffusion (D in both layers, mm^2/h; x, L in mm; t in h).

    As an initial condition (``Scene(initial=AxialMode(L))``) it is the value at t = 0.
    """

    L: float

    def exact(self, x, D: float, t: float):
        """The solution at ``x`` (mm) after ``t`` h of diffusion with ``D`` (mm^2/h)."""
        return 0.5 + 0.5 * np.cos(np.pi * x / self.L) * np.exp(-D * (np.pi / self.L) ** 2 * t)

    def __call__(self, r, x):
        return self.exact(x, 0.0, 0.0) + 0.0 * r


def bessel_wavenumber(r_i: float, r_s: float) -> float:
    """Smallest k > 0 (1/mm) with J1(k r_i) Y1(k r_s) = J1(k r_s) Y1(k r_i): the first
    no-flux radial eigenmode of the annulus r_i < r < r_s (mm)."""
    def f(k):
        return special.j1(k * r_i) * special.y1(k * r_s) - special.j1(k * r_s) * special.y1(k * r_i)

    ks = np.linspace(1e-3, 2 * np.pi / (r_s - r_i), 400)
    vals = f(ks)
    i = int(np.argmax(np.sign(vals[:-1]) != np.sign(vals[1:])))
    return float(optimize.brentq(f, ks[i], ks[i + 1], xtol=1e-14))


@dataclass(frozen=True)
class RadialMode:
    """phi = 1/2 + a [J0(k r) Y1(k r_i) - Y0(k r) J1(k r_i)] exp(-D k^2 t), with the amplitude
    a setting 0.4 at the inner wall; k from :func:`bessel_wavenumber` (1/mm), r in mm.

    As an initial condition it is the value at t = 0.
    """

    k: float
    r_i: float

    @classmethod
    def of_annulus(cls, r_i: float, r_s: float) -> "RadialMode":
        return cls(bessel_wavenumber(r_i, r_s), r_i)

    def shape(self, r):
        """The deviation from 1/2 at t = 0."""
        k, ri = self.k, self.r_i
        raw = special.j0(k * r) * special.y1(k * ri) - special.y0(k * r) * special.j1(k * ri)
        at_wall = special.j0(k * ri) * special.y1(k * ri) - special.y0(k * ri) * special.j1(k * ri)
        return 0.4 * raw / abs(at_wall)

    def exact(self, r, D: float, t: float):
        """The solution at ``r`` (mm) after ``t`` h of radial diffusion with ``D`` (mm^2/h)."""
        return 0.5 + self.shape(r) * np.exp(-D * self.k ** 2 * t)

    def __call__(self, r, x):
        return 0.5 + self.shape(r) + 0.0 * x


def axial_scene(D: float = AXIAL_D, t: float = AXIAL_T) -> Scene:
    """No flow, axial diffusion D in both layers, the :class:`AxialMode`, one snapshot at t."""
    L = Scene.paper().geometry.length
    return Scene(flow=NO_FLOW, diffusion=Diffusion(D, 0.0, D, 0.0), initial=AxialMode(L),
                 duration=t, observe=Observe(diagram_every=None, snapshots=(t,)))


def radial_scene(D: float = RADIAL_D, t: float = RADIAL_T) -> Scene:
    """No flow, radial diffusion D in both layers, the :class:`RadialMode`, a snapshot at t."""
    g = Scene.paper().geometry
    return Scene(flow=NO_FLOW, diffusion=Diffusion(0.0, D, 0.0, D),
                 initial=RadialMode.of_annulus(g.r_inner, g.r_outer), duration=t,
                 observe=Observe(diagram_every=None, snapshots=(t,)))


def _solve(ctx: Context, method: str, scene: Scene, grid: Grid):
    return ctx.mol(scene, grid, integrator="expm") if method == "mol" else ctx.fd(scene, grid)


def analytic_axial(ctx: Context, method: str) -> Row:
    """Axial cosine mode under diffusion alone: exp(-D (pi/L)^2 t) decay, second order."""
    scene = axial_scene()
    mode, levels = scene.initial, ctx.settings.axial_levels
    errors = []
    for nx in levels:
        res = _solve(ctx, method, scene, Grid(nx, 1, 1))
        exact = mode.exact(res.x, AXIAL_D, scene.duration)
        errors.append(float(np.max(np.abs(res.final - exact[None, :]))))
    ctx.figures.convergence[f"axial cosine, {method}"] = ConvergenceCurve(
        tuple(mode.L / nx for nx in levels), tuple(errors), 2)
    return order_row(f"analytic-axial[{method}]", errors, 2, 0.15,
                     f"max error at {scene.duration:g} h, nx={list(levels)}:")


def analytic_radial(ctx: Context, method: str) -> Row:
    """First radial Bessel mode of the annulus, no-flux walls, radial diffusion in both layers:
    decays as exp(-D k^2 t); second order across the two layers' different spacings."""
    scene = radial_scene()
    g, mode, levels = scene.geometry, scene.initial, ctx.settings.radial_levels
    errors = []
    for m in levels:
        res = _solve(ctx, method, scene, Grid(1, 4 * m, 3 * m))
        exact = mode.exact(res.r, RADIAL_D, scene.duration)
        errors.append(float(np.max(np.abs(res.final[:, 0] - exact))))
    ctx.figures.convergence[f"radial Bessel, {method}"] = ConvergenceCurve(
        tuple((g.r_boundary - g.r_inner) / (4 * m) for m in levels), tuple(errors), 2)
    return order_row(f"analytic-radial[{method}]", errors, 2, 0.15,
                     f"max error at {scene.duration:g} h, Grid(1, 4m, 3m), m={list(levels)}:",
                     f"; k = {mode.k:.6f} /mm")
