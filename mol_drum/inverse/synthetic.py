"""Synthetic camera data for recovery tests and demonstrations: a run seen by a camera.

The run's surface phi is sampled at pixel centres (linear interpolation), blurred, mapped to
intensity and given iid Gaussian noise, as in the feasibility study (345 pixels of 1 mm,
blur 1.5 mm, I = 0.15 + 0.70 phi, noise 0.035 = 5 % of the contrast). The camera is the fit's
own :class:`~mol_drum.analysis.observe.Camera`; the protection against an "inverse crime"
is that the truth is solved on a finer grid with another scheme than the fit's.
"""

from __future__ import annotations

import numpy as np

from ..analysis.diagram import Diagram
from ..analysis.observe import Camera
from ..run.result import Result

__all__ = ["camera_diagram"]


def camera_diagram(result: Result, *, pixel_mm: float = 1.0, blur_mm: float = 1.5,
                   offset: float = 0.15, gain: float = 0.70, noise: float = 0.035,
                   seed: int = 7, every: int = 1) -> Diagram:
    """The diagram a camera of ``pixel_mm`` pixels would record of ``result``.

    Parameters
    ----------
    result : Result
        A run with a diagram.
    pixel_mm, blur_mm : float
        Pixel size and Gaussian blur (mm).
    offset, gain, noise : float
        I = offset + gain * phi + noise * N(0, 1) (``noise`` 0: clean data).
    seed : int
        Of numpy's default generator.
    every : int
        Keep every ``every``-th row.

    Returns
    -------
    Diagram
        ``kind="intensity"`` with ``sigma=noise`` (None for clean data).
    """
    L = result.scene.geometry.length
    n = int(round(L / pixel_mm))
    x = (np.arange(n) + 0.5) * (L / n)
    t = result.diagram_times[::every]
    cam = Camera(result.x, result.diagram_times, x, t, (0.0, L), blur_mm)
    values = offset + gain * cam.seen(result.diagram)
    if noise > 0:
        values = values + noise * np.random.default_rng(seed).standard_normal(values.shape)
    return Diagram(x, t, values, kind="intensity", sigma=noise if noise > 0 else None)
