"""Synthetic camera data for recovery tests and demonstrations: a run seen by a camera.

The run's surface phi is sampled at pixel centres (linear interpolation), blurred, mapped to
intensity and given iid Gaussian noise, as in the feasibility study (345 pixels of 1 mm,
blur 1.5 mm, I = 0.15 + 0.70 phi, noise 0.035 = 5 % of the contrast). The camera is the fit's
own :class:`~mol_drum.analysis.observe.Camera`; the protection against an "inverse crime"
is that the truth is solved on a finer grid with another scheme than the fit's.

:func:`raw_camera_diagram` builds the record the other way round, as a camera and the
package's readers make it: a dark tracer on a light background reflects
background - (background - tracer) phi_seen of the lamp's light, the lamp's factor per frame
(a drift and a flicker) scales that raw light, the noise is added to it, and the reader's
``invert`` gives 1 - raw (``Diagram.inverted`` = 1). No offset and gain of the fit's map
are used to make it.
"""

from __future__ import annotations

import numpy as np

from ..analysis.diagram import Diagram
from ..analysis.observe import Camera
from ..run.result import Result

__all__ = ["camera_diagram", "raw_camera_diagram", "lamp_factors"]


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


def lamp_factors(t, *, drift: float = 0.03, flicker: float = 0.01, seed: int = 7):
    """The lamp's factor per frame: 1 - drift (t / t_end - 1/2) + flicker N(0, 1).

    Parameters
    ----------
    t : array_like
        Frame times (h).
    drift : float
        The fall of the light from the first frame to the last (a lamp warming, a cloud).
    flicker : float
        Standard deviation of the frame-to-frame flicker (a mains lamp against the shutter).
    seed : int
        Of numpy's default generator (its first draws; the noise of
        :func:`raw_camera_diagram` comes after them).

    Returns
    -------
    ndarray
        One factor per time, about 1.
    """
    t = np.asarray(t, float)
    rng = np.random.default_rng([seed, 1])
    return 1 - drift * (t / t[-1] - 0.5) + flicker * rng.standard_normal(t.size)


def raw_camera_diagram(result: Result, *, pixel_mm: float = 1.0, blur_mm: float = 1.5,
                       background: float = 0.85, tracer: float = 0.15, drift: float = 0.03,
                       flicker: float = 0.01, noise: float = 0.035, seed: int = 7) -> Diagram:
    """The diagram read with ``invert`` from frames of a dark tracer under a flickering lamp.

    Parameters
    ----------
    result : Result
        A run with a diagram.
    pixel_mm, blur_mm : float
        Pixel size and Gaussian blur of the lens (mm).
    background, tracer : float
        Raw light of the background and of the tracer under the mean lamp, in full-scale
        units (the reader's 1).
    drift, flicker : float
        Of the lamp's factor e_t per frame (:func:`lamp_factors`).
    noise : float
        Standard deviation of the sensor noise added to the raw light (0: clean data).
    seed : int
        Of the lamp and the noise.

    Returns
    -------
    Diagram
        ``kind="intensity"``, ``inverted=1.0``, ``sigma=noise`` (None for clean data): values
        1 - [e_t (background - (background - tracer) phi_seen) + noise N(0, 1)].
    """
    L = result.scene.geometry.length
    n = int(round(L / pixel_mm))
    x = (np.arange(n) + 0.5) * (L / n)
    t = result.diagram_times
    cam = Camera(result.x, t, x, t, (0.0, L), blur_mm)
    reflected = background - (background - tracer) * cam.seen(result.diagram)
    e = lamp_factors(t, drift=drift, flicker=flicker, seed=seed)
    raw = e[:, None] * reflected
    if noise > 0:
        raw = raw + noise * np.random.default_rng([seed, 2]).standard_normal(raw.shape)
    return Diagram(x, t, 1.0 - raw, kind="intensity", sigma=noise if noise > 0 else None,
                   inverted=1.0)
