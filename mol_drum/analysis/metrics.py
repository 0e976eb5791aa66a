"""Error measures of the work-precision benchmark: conservative averaging and relative L2 norms.

Every field is read as piecewise constant on its cells (finite volumes) or on the dual cells
of its nodes (the explicit baseline); averaging onto other cells weighs each source cell by its
overlap with the target cell, by length along x and by annular area pi (r_2^2 - r_1^2) along r,
so the total tracer of a field is kept exactly and a field that is already piecewise constant on
the target cells is returned unchanged.

.. math::
    \\bar\\phi_J = \\frac{\\sum_j |I_J \\cap I_j|_w \\, \\phi_j}{|I_J|_w}

with :math:`|\\cdot|_w` the length (x) or the annular area (r).

Pure numpy functions, no I/O. Lengths in mm.
"""

from __future__ import annotations

import numpy as np

__all__ = ["overlap_matrix", "average_1d", "average_2d",
           "observation_edges", "relative_l2", "diagram_error", "field_error"]


def overlap_matrix(src_edges, dst_edges, radial: bool = False) -> np.ndarray:
    """Overlap measures W[J, j] = |dst cell J intersected with src cell j| (dense).

    Parameters
    ----------
    src_edges : array_like, shape (n + 1,)
    dst_edges : array_like, shape (m + 1,)
        Increasing edges (mm) covering the same interval.
    radial : bool
        Measure by annular area pi (r_2^2 - r_1^2) (mm^2) instead of length (mm).

    Returns
    -------
    ndarray, shape (m, n)
    """
    s = np.asarray(src_edges, dtype=float)
    d = np.asarray(dst_edges, dtype=float)
    lo = np.maximum(d[:-1, None], s[None, :-1])
    hi = np.minimum(d[1:, None], s[None, 1:])
    hi = np.maximum(hi, lo)
    if radial:
        return np.pi * (hi**2 - lo**2)
    return hi - lo


def average_1d(values, src_edges, dst_edges, axis: int = -1) -> np.ndarray:
    """Conservative average of piecewise-constant ``values`` onto the cells ``dst_edges``
    along ``axis`` (by length).

    Parameters
    ----------
    values : array_like, (..., n, ...)
        Cell averages on ``src_edges`` along ``axis``.
    src_edges, dst_edges : array_like, shapes (n + 1,), (m + 1,) (mm)

    Returns
    -------
    ndarray, (..., m, ...)
    """
    W = overlap_matrix(src_edges, dst_edges)
    v = np.moveaxis(np.asarray(values, dtype=float), axis, -1)
    out = (v @ W.T) / W.sum(axis=1)
    return np.moveaxis(out, -1, axis)


def average_2d(field, r_edges, x_edges, r_dst, x_dst) -> np.ndarray:
    """Conservative (volume-weighted) average of phi(r, x) onto the cells (r_dst, x_dst).

    Parameters
    ----------
    field : array_like, shape (n_r, n_x)
        Cell averages, dimensionless.
    r_edges, x_edges : array_like, shapes (n_r + 1,), (n_x + 1,)
        Source cell edges (mm).
    r_dst, x_dst : array_like, shapes (m_r + 1,), (m_x + 1,)
        Target cell edges (mm), covering the same annulus.

    Returns
    -------
    ndarray, shape (m_r, m_x)
        The target cell averages; ``sum(volumes * out)`` equals the source total.
    """
    Wr = overlap_matrix(r_edges, r_dst, radial=True)
    Wx = overlap_matrix(x_edges, x_dst)
    vol = Wr.sum(axis=1)[:, None] * Wx.sum(axis=1)[None, :]
    return (Wr @ np.asarray(field, dtype=float) @ Wx.T) / vol


def observation_edges(r_inner: float, r_boundary: float, r_outer: float, length: float,
                      bin_mm: float = 1.0):
    """The common observation grid: bins of about ``bin_mm`` aligned with the layers.

    The inner layer r_i..r_b and the surface layer r_b..r_s are divided separately into
    ``max(1, round(thickness / bin_mm))`` equal bins, so r_b is an edge; x into
    ``round(length / bin_mm)`` equal bins.

    Returns
    -------
    r_edges, x_edges : ndarray
        Edges (mm).
    """
    n_in = max(1, int(round((r_boundary - r_inner) / bin_mm)))
    n_s = max(1, int(round((r_outer - r_boundary) / bin_mm)))
    n_x = max(1, int(round(length / bin_mm)))
    r = np.concatenate([np.linspace(r_inner, r_boundary, n_in + 1),
                        np.linspace(r_boundary, r_outer, n_s + 1)[1:]])
    return r, np.linspace(0.0, length, n_x + 1)


def relative_l2(a, b, weights=None) -> float:
    """Weighted relative L2 distance ||a - b|| / ||b|| (b is the reference).

    Parameters
    ----------
    a, b : array_like, same shape
    weights : array_like, broadcastable, optional
        Cell measures (mm, mm^3); uniform when omitted.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    w = np.ones_like(b) if weights is None else np.broadcast_to(weights, b.shape)
    den = np.sum(w * b**2)
    if den == 0:
        raise ValueError("the reference is zero: relative error undefined")
    return float(np.sqrt(np.sum(w * (a - b) ** 2) / den))


def diagram_error(diagram, x_edges, ref_diagram, ref_x_edges) -> float:
    """Relative L2 error of a surface diagram over all its rows (dimensionless).

    The reference is averaged (by overlap length) onto the candidate's x-cells; the norm
    weighs each cell by its length.

    Parameters
    ----------
    diagram : array_like, shape (n_t, n_x)
        The candidate's diagram.
    x_edges : array_like, shape (n_x + 1,)
        Its cell edges (mm): the faces of a finite-volume mesh, or
        :func:`~mol_drum.numerics.edges.edges_from_centres` of the nodes of a node-based method.
    ref_diagram : array_like, shape (n_t, n_ref)
        The reference diagram at the same times.
    ref_x_edges : array_like, shape (n_ref + 1,)
        The reference's cell edges (mm), covering the same interval.
    """
    diagram = np.asarray(diagram, dtype=float)
    ref_diagram = np.asarray(ref_diagram, dtype=float)
    if diagram.shape[0] != ref_diagram.shape[0]:
        raise ValueError(f"diagram rows differ: {diagram.shape[0]} vs reference "
                         f"{ref_diagram.shape[0]}")
    ref = average_1d(ref_diagram, ref_x_edges, x_edges)
    return relative_l2(diagram, ref, np.diff(x_edges)[None, :])


def field_error(field, r_edges, x_edges, ref_obs, obs_r_edges, obs_x_edges) -> float:
    """Relative volume-weighted L2 error of a cross-section phi(r, x) (dimensionless).

    The candidate is averaged conservatively onto the observation grid, where the reference
    already is (:func:`average_2d`); the norm weighs each bin by its annular volume.

    Parameters
    ----------
    field : array_like, shape (n_r, n_x)
    r_edges, x_edges : array_like, shapes (n_r + 1,), (n_x + 1,)
        The candidate's cell edges (mm) (see :func:`diagram_error`).
    ref_obs : array_like, shape (m_r, m_x)
        The reference averaged onto the observation grid.
    obs_r_edges, obs_x_edges : array_like, shapes (m_r + 1,), (m_x + 1,)
        The observation grid (mm), covering the same annulus.
    """
    obs = average_2d(field, r_edges, x_edges, obs_r_edges, obs_x_edges)
    vol = np.pi * np.diff(np.asarray(obs_r_edges) ** 2)[:, None] * np.diff(obs_x_edges)[None, :]
    return relative_l2(obs, ref_obs, vol)
