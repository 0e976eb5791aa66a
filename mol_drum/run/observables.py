"""What a run shows, as pure functions of the state (MODEL.md, "The run and what it shows")."""

from __future__ import annotations

import numpy as np

from ..numerics.grid import Mesh
from ..model.scene import Scene

__all__ = ["surface_row", "cross_section", "total_tracer", "velocity_profiles"]


def surface_row(mesh: Mesh, y: np.ndarray) -> np.ndarray:
    """phi in the outermost cell row against x, shape (n_x,): what the camera sees."""
    return np.asarray(y)[mesh.n_r - 1::mesh.n_r]


def cross_section(mesh: Mesh, y: np.ndarray) -> np.ndarray:
    """The whole field phi(r, x), shape (n_r, n_x) (a copy)."""
    return mesh.unflatten(y).copy()


def total_tracer(volumes: np.ndarray, y: np.ndarray) -> float:
    """Total tracer int phi 2 pi r dr dx = sum V_c phi_c (mm^3).

    ``np.dot``, not ``@``: numpy's 1-d matmul went through a threaded BLAS path that cost
    8 ms per call on this loaded 2-core machine, against 0.007 ms for ``np.dot`` (38,640
    values), i.e. seconds over the 601 samples of a run.
    """
    return float(np.dot(volumes, y))


def velocity_profiles(scene: Scene, x: np.ndarray) -> dict:
    """Fig. 2c and 3a: v_x^s, v_x^i (mm/h) and v_r^i at r = r_b (mm/h) against x (mm)."""
    v = scene.velocity
    x = np.asarray(x, float)
    rb = scene.geometry.r_boundary
    return {"x": x, "vx_surface": v.vx_surface(x), "vx_inner": v.vx_inner(x),
            "vr_inner_at_rb": v.vr(np.full_like(x, rb * (1 - 1e-12)), x)}
