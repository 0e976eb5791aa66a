"""Cell edges from cell centres: the one helper every layer uses (figures, analysis, fits).

Lengths in mm, times in h: the function does not care which.
"""

from __future__ import annotations

import numpy as np

from .._checks import require_choice

__all__ = ["edges_from_centres", "ENDS"]

#: What the outer edges are: the given walls, the outer centres themselves, or half a
#: spacing beyond them.
ENDS = ("walls", "centres", "half")


def edges_from_centres(centres, lo: float | None = None, hi: float | None = None, *,
                       ends: str | None = None) -> np.ndarray:
    """Cell edges of the cells (or dual cells of nodes) at ``centres``.

    Interior edges are the midpoints between neighbouring centres. The outer edges depend
    on ``ends``:

    - ``"walls"`` (the default when ``lo`` and ``hi`` are given): the walls ``lo`` and
      ``hi``. For uniform finite-volume cells this returns their faces exactly; for nodes
      the dual cells (half cells at nodes on a wall).
    - ``"centres"``: the outer centres themselves (rows of a diagram drawn from its first
      to its last sample time).
    - ``"half"``: half a spacing beyond the outer centres (pixel columns of an image).

    A single centre c has the edges (lo, hi) with walls, else c -/+ 0.5.

    Parameters
    ----------
    centres : array_like, shape (n,)
        Increasing, n >= 1; with walls, inside [lo, hi].
    lo, hi : float, optional
        The walls, for ``ends="walls"``.
    ends : {"walls", "centres", "half"}, optional
        Default "walls" when ``lo``/``hi`` are given, else "half".

    Returns
    -------
    ndarray, shape (n + 1,)

    Raises
    ------
    ValueError
        Centres not a non-empty increasing 1-d array, outside the walls, walls missing, or
        an unknown ``ends``.
    """
    if ends is None:
        ends = "walls" if lo is not None or hi is not None else "half"
    require_choice("ends", ends, ENDS)
    c = np.asarray(centres, dtype=float)
    if c.ndim != 1 or c.size < 1 or np.any(np.diff(c) <= 0):
        raise ValueError("centres must be a non-empty increasing 1-d array")
    mid = 0.5 * (c[1:] + c[:-1])
    if ends == "walls":
        if lo is None or hi is None:
            raise ValueError("ends='walls' needs both walls lo and hi")
        if c[0] < lo - 1e-9 * abs(hi - lo) or c[-1] > hi + 1e-9 * abs(hi - lo):
            raise ValueError(f"centres must lie inside [{lo}, {hi}]")
        return np.concatenate([[lo], mid, [hi]])
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    if ends == "centres":
        return np.concatenate([[c[0]], mid, [c[-1]]])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])
