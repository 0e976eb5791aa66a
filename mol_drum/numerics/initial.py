"""Initial tracer fields on a mesh: cell averages of the pulses, or a user function."""

from __future__ import annotations

import warnings

import numpy as np

from ..model.params import Pulses
from .grid import Mesh

__all__ = ["initial_field", "pulses", "from_function"]


def initial_field(mesh: Mesh, initial, length: float) -> np.ndarray:
    """phi_0 as a flat state vector (cell order of ``mesh``) for a Pulses or a callable."""
    if isinstance(initial, Pulses):
        return mesh.flatten(pulses(mesh, initial, length))
    return mesh.flatten(from_function(mesh, initial))


def pulses(mesh: Mesh, p: Pulses, length: float) -> np.ndarray:
    """Exact cell averages of the pulse profile, shape (n_r, n_x), in [0, 1].

    Each pulse is averaged analytically over every cell (log cosh antiderivative of the
    tanh edges, or the overlap length for top-hats), so the initial total tracer is exact
    for any grid; overlapping pulses are clipped to 1 afterwards. An edge below 1e-9 of the
    smallest cell is a top-hat to that accuracy and is averaged as one (the tanh form would
    overflow to inf - inf for edges below about 1e-306 mm).
    """
    xf = mesh.x_faces
    dx = np.diff(xf)
    total = np.zeros(mesh.n_x)
    half = 0.5 * p.width
    centres = p.centres_mm(length)
    # pulses in blocks of (pulses x faces) arrays of at most 2^18 values (a few MiB
    # of temporaries, inside the memory estimate's base): millions of pulses take seconds
    step = max(1, 2**18 // xf.size)
    for start in range(0, centres.size, step):
        c = centres[start:start + step, None]
        a, b = c - half, c + half
        if p.edge < 1e-9 * dx.min():
            overlap = np.clip(np.minimum(xf[1:], b) - np.maximum(xf[:-1], a), 0.0, None)
            total += (overlap / dx).sum(axis=0)
        else:
            d = p.edge
            anti = 0.5 * d * (_logcosh((xf - a) / d) - _logcosh((xf - b) / d))
            total += (np.diff(anti, axis=1) / dx).sum(axis=0)
    if not np.all(np.isfinite(total)):
        raise ValueError(f"initial pulses (width = {p.width!r} mm, edge = {p.edge!r} mm) give "
                         "a non-finite field on this grid")
    row = np.clip(total, 0.0, 1.0)
    return np.broadcast_to(row, (mesh.n_r, mesh.n_x)).copy()


def from_function(mesh: Mesh, phi0) -> np.ndarray:
    """phi0(r, x) evaluated at the cell centres, shape (n_r, n_x); checked for shape/finiteness."""
    r = mesh.r_centres[:, None]
    x = mesh.x_centres[None, :]
    try:
        values = np.asarray(phi0(r, x))
        if np.iscomplexobj(values):
            raise ValueError(f"phi must be real, got {values.dtype} values")
        values = values.astype(float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"initial phi0(r, x) could not be evaluated on the cell centres: "
                         f"{exc}") from exc
    if values.ndim == 0:
        values = np.full((mesh.n_r, mesh.n_x), float(values))
    try:
        values = np.broadcast_to(values, (mesh.n_r, mesh.n_x)).copy()
    except ValueError:
        raise ValueError(f"initial phi0(r, x) must return shape (n_r, n_x) = "
                         f"({mesh.n_r}, {mesh.n_x}) or broadcast to it, "
                         f"got {values.shape}") from None
    if not np.all(np.isfinite(values)):
        raise ValueError("initial phi0(r, x) returned non-finite values")
    lo, hi = float(values.min()), float(values.max())
    if lo < 0.0 or hi > 1.0:
        warnings.warn(f"initial phi0(r, x) takes values in [{lo:.4g}, {hi:.4g}], outside "
                      "[0, 1]: allowed (Eq. 1 is linear, phi scales) but unusual for a "
                      "concentration", stacklevel=4)
    return values


def _logcosh(z):
    return np.logaddexp(z, -z) - np.log(2.0)
