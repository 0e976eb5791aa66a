"""The manufactured solution through the full operator (advection + diffusion, both layers).

phi_m = 1/2 + A a(t) g(r) c(x) with a source that makes it exact; the error of the cell
averages against the scheme's declared order.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate

from ....model.params import Diffusion, SurfaceFlow
from ....model.scene import Scene
from ....numerics.grid import Grid
from ....numerics.schemes import SCHEMES
from .context import Context, ConvergenceCurve, Row, order_row

__all__ = ["manufactured", "mms_scene", "mms_shape", "mms_cell_averages"]

MMS_AMPLITUDE = 0.25
MMS_PERIOD_H = 1.0
MMS_DURATION_H = 1.0


def mms_scene() -> Scene:
    """The flow, diffusion (both layers, harmonic rule) of the manufactured solution."""
    return Scene(flow=SurfaceFlow(A=(20.0, 6.0, 3.0, 1.5), B=(4.0, 1.0)),
                 diffusion=Diffusion(30.0, 30.0, 5.0, 5.0), duration=MMS_DURATION_H)


def mms_shape(r, x, geometry):
    """g(r) c(x) and its derivatives for phi_m = 1/2 + a(t) A g(r) c(x).

    g = cos(pi s_i) in the inner layer and -cos(pi s_s) in the surface layer (s the
    position across the layer): continuous, with g' = 0 at r_i, r_b and r_s, so the
    diffusive flux vanishes on the walls and is continuous (zero) across r_b.
    c = cos(pi x/L) + cos(2 pi x/L)/2, c' = 0 at both end walls.
    """
    ri, rb, rs, L = geometry.r_inner, geometry.r_boundary, geometry.r_outer, geometry.length
    surface = r > rb
    H = np.where(surface, rs - rb, rb - ri)
    s = np.where(surface, (r - rb), (r - ri)) / H
    sign = np.where(surface, -1.0, 1.0)
    k = np.pi / H
    g = sign * np.cos(np.pi * s)
    g1 = -sign * k * np.sin(np.pi * s)
    g2 = -sign * k * k * np.cos(np.pi * s)
    q = np.pi / L
    c = np.cos(q * x) + 0.5 * np.cos(2 * q * x)
    c1 = -q * np.sin(q * x) - q * np.sin(2 * q * x)
    c2 = -q * q * np.cos(q * x) - 2 * q * q * np.cos(2 * q * x)
    return g, g1, g2, c, c1, c2


def mms_cell_averages(mesh, scene, nq: int = 4):
    """Cell averages (r-weighted Gauss-Legendre, nq^2 points) of F1 = g c and
    F2 = v . grad(g c) - div(D grad(g c)) (1/h), shapes (n_r, n_x).

    With phi_m = 1/2 + A a(t) F1, the source of Eq. (1) is S = A (a' F1 + a F2); the
    finite-volume equation of the cell averages is then dphi/dt = rhs(phi) + cell average of S.
    """
    z, w = np.polynomial.legendre.leggauss(nq)
    rf, xf = mesh.r_faces, mesh.x_faces
    rq = 0.5 * (rf[:-1, None] + rf[1:, None]) + 0.5 * np.diff(rf)[:, None] * z[None, :]
    xq = 0.5 * (xf[:-1, None] + xf[1:, None]) + 0.5 * np.diff(xf)[:, None] * z[None, :]
    wr = (w[None, :] * rq)                        # r dr weights (up to a constant per cell)
    R = rq[:, :, None, None]
    X = xq[None, None, :, :]
    g, g1, g2, c, c1, c2 = mms_shape(R, X, scene.geometry)
    v = scene.velocity
    d = scene.diffusion
    Dx, Dr = d.per_row(R > scene.geometry.r_boundary)
    vx, vr = v.vx(R, X), v.vr(R, X)
    F1 = g * c
    F2 = vx * g * c1 + vr * g1 * c - Dx * g * c2 - Dr * (g2 + g1 / R) * c
    W = wr[:, :, None, None] * np.broadcast_to(w, (mesh.n_x, nq))[None, None, :, :]

    def average(F):
        F = np.broadcast_to(F, W.shape)
        return np.sum(W * F, axis=(1, 3)) / np.sum(W, axis=(1, 3))

    return average(F1), average(F2)


def _mms_error(ctx, scene, grid, scheme):
    mesh = grid.build(scene.geometry)
    op = ctx.assemble(mesh, scene, scheme)
    F1, F2 = (mesh.flatten(f) for f in mms_cell_averages(mesh, scene))
    om = 2 * np.pi / MMS_PERIOD_H

    def a(t):
        return 1.0 + 0.5 * np.sin(om * t)

    def da(t):
        return 0.5 * om * np.cos(om * t)

    out = np.empty(mesh.n)

    def fun(t, y):
        op.rhs(y, out)
        return out + MMS_AMPLITUDE * (da(t) * F1 + a(t) * F2)

    y0 = 0.5 + MMS_AMPLITUDE * a(0.0) * F1
    T = MMS_DURATION_H
    sol = integrate.solve_ivp(fun, (0.0, T), y0, method="BDF", jac=op.A, rtol=1e-9,
                              atol=1e-12, t_eval=[T])
    if not sol.success:
        raise RuntimeError(f"MMS integration failed: {sol.message}")
    exact = 0.5 + MMS_AMPLITUDE * a(T) * F1
    vol = op.volumes
    return float(np.sqrt(np.sum(vol * (sol.y[:, -1] - exact) ** 2)
                         / np.sum(vol * (exact - 0.5) ** 2)))


def manufactured(ctx: Context, scheme: str) -> Row:
    """Manufactured phi_m through the full operator (advection + diffusion, both layers):
    observed order against the scheme's declared ``order``."""
    scene = mms_scene()
    levels = ctx.settings.mms_levels
    errors = [_mms_error(ctx, scene, Grid(12 * m, 4 * m, 2 * m), scheme) for m in levels]
    order = SCHEMES[scheme].order
    ctx.figures.convergence[f"MMS, {scheme}"] = ConvergenceCurve(
        tuple(scene.geometry.length / (12 * m) for m in levels), tuple(errors), order)
    return order_row(f"mms[{scheme}]", errors, order, 0.2,
                     f"rel. L2 error at {MMS_DURATION_H:g} h, Grid(12m, 4m, 2m), m={list(levels)}:")
