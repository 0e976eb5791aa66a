"""A cross-section of the drum at one time: phi(r, x) as photographed or modelled."""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass

import numpy as np

__all__ = ["CrossSection"]


@dataclass(frozen=True)
class CrossSection:
    """phi(r, x) at time ``t_h`` (h).

    Attributes
    ----------
    x : ndarray (n_x,)
        Cell centres along the axis (mm).
    r : ndarray (n_r,)
        Radial centres (mm), ascending.
    values : ndarray (n_r, n_x)
        Tracer fraction 0..1.
    t_h : float
        Time of the section (h).
    kind : {"photo", "model"}
    sigma : float or None
        Noise sd of the values.
    mask : bool ndarray (n_r, n_x) or None
        True = valid pixel (None: all valid).
    """

    x: np.ndarray
    r: np.ndarray
    values: np.ndarray
    _: KW_ONLY
    t_h: float
    kind: str = "photo"
    sigma: float | None = None
    mask: np.ndarray | None = None
