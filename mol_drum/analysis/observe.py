"""A run seen on a measured record's lattice: the camera's observation maps.

The model's phi (cell centres of the solve's grid; diagram rows at the solve's times, or a
snapshot phi(r, x)) becomes what a camera of the data's lattice would see in two linear steps:

1. linear interpolation to the data's pixel centres (constant beyond the outer cell centres)
   and, for a diagram, to its row times;
2. a Gaussian blur of standard deviation ``blur_mm`` (the optics and the depth of the layer the
   camera looks through; along x for a diagram, along x and r for a cross-section), mirrored
   at the walls and normalised so that a uniform record stays uniform.

:class:`Camera` (a diagram) and :class:`SectionCamera` (a cross-section) are the matrices, built
once per model grid; :func:`seen` applies them to a run for one measured record. The fit
(:mod:`mol_drum.inverse`, which adds the photometric map ``I = offset(x) + gain(x) phi_seen``
of :class:`mol_drum.inverse.photometry.Photometry`) and :func:`mol_drum.analysis.compare.compare`
use these same maps.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from .._checks import require_number
from ..run.result import Result
from .cross_section import CrossSection
from .diagram import Diagram

__all__ = ["Camera", "SectionCamera", "seen", "interp_matrix", "blur_matrix"]


def seen(result: Result, like, *, blur_mm: float = 0.0):
    """phi of ``result`` as a camera sees it on the lattice of the measured record ``like``.

    Parameters
    ----------
    result : Result
        A run: with a diagram whose rows span ``like``'s times (a Diagram), or with a snapshot
        at ``like.t_h`` (a CrossSection).
    like : Diagram or CrossSection
        The measured record whose lattice (x, t or r, mask, sigma) the view takes.
    blur_mm : float
        Standard deviation of the Gaussian blur (mm), >= 0 (module docstring).

    Returns
    -------
    Diagram or CrossSection
        ``like.with_values(phi_seen, kind="phi" or "model")``.

    Raises
    ------
    ValueError
        ``like`` is neither; the run kept no diagram, or its rows do not span ``like``'s
        times; or no snapshot at ``like.t_h``.
    """
    blur_mm = require_number("blur_mm", blur_mm, 0.0, unit="mm")
    if not isinstance(result, Result):
        raise ValueError(f"result must be a Result, got {type(result).__name__}")
    if isinstance(like, Diagram):
        if not result.diagram.size:
            raise ValueError("result kept no diagram (Observe(diagram_every=None))")
        cam = Camera(result.x, result.diagram_times, like.x, like.t,
                     (float(like.x_edges[0]), float(like.x_edges[-1])), blur_mm)
        return like.with_values(cam.seen(result.diagram), kind="phi")
    if isinstance(like, CrossSection):
        snap = CrossSection.from_result(result, t=like.t_h)
        walls = (float(result.x_faces[0]), float(result.x_faces[-1]))
        cam = SectionCamera(result.r, result.x, like.r, like.x, walls, blur_mm)
        return like.with_values(cam.seen(snap.values), kind="model")
    raise ValueError(f"like must be a Diagram or a CrossSection, got {type(like).__name__}")


class Camera:
    """The linear map from a solve's diagram (model rows x cells) to phi at the data's pixels.

    Parameters
    ----------
    model_x : ndarray (n_c,)
        Cell centres of the solve (mm).
    model_t : ndarray (n_m,)
        Its diagram times (h).
    data_x, data_t : ndarray
        The data's pixel centres (mm) and row times (h), inside the model's span in time.
    walls : (float, float)
        The end walls (mm), where the blur is mirrored.
    blur_mm : float
    """

    def __init__(self, model_x, model_t, data_x, data_t, walls, blur_mm: float):
        model_x, data_x = np.asarray(model_x, float), np.asarray(data_x, float)
        space = blur_matrix(data_x, walls, blur_mm) @ interp_matrix(model_x, data_x)
        # the Gaussian beyond 8 sd is below 1e-14 of a row's sum: keep the band only
        space[space < 1e-14 * space.max(axis=1, keepdims=True)] = 0.0
        self.space_t = sparse.csr_matrix(space.T)
        self.space = space
        model_t, data_t = np.asarray(model_t, float), np.asarray(data_t, float)
        if data_t[0] < model_t[0] - 1e-9 or data_t[-1] > model_t[-1] + 1e-9:
            raise ValueError(f"data times {data_t[0]:g}..{data_t[-1]:g} h are outside the "
                             f"model's {model_t[0]:g}..{model_t[-1]:g} h")
        k = np.clip(np.searchsorted(model_t, data_t, side="right") - 1, 0, model_t.size - 2) \
            if model_t.size > 1 else np.zeros(data_t.size, int)
        if model_t.size > 1:
            w = (data_t - model_t[k]) / (model_t[k + 1] - model_t[k])
            w[np.abs(w) < 1e-9] = 0.0
            w[np.abs(w - 1) < 1e-9] = 1.0
        else:
            w = np.zeros(data_t.size)
        self._k, self._w = k, w
        self._exact = bool(np.all(w == 0.0))

    def seen(self, model_rows: np.ndarray) -> np.ndarray:
        """phi at the data's pixels and rows, shape (n_t, n_x)."""
        rows = np.asarray(model_rows, float)
        if self._exact:
            at_t = rows[self._k]
        else:
            k1 = np.minimum(self._k + 1, rows.shape[0] - 1)
            at_t = (1 - self._w)[:, None] * rows[self._k] + self._w[:, None] * rows[k1]
        return np.asarray((self.space_t.T @ at_t.T).T)


class SectionCamera:
    """The linear map from a snapshot phi(r, x) of a solve to a cross-section's pixels:
    linear interpolation in r and x, then the Gaussian blur in both directions.

    Parameters
    ----------
    model_r, model_x : ndarray
        Cell centres of the solve (mm).
    data_r, data_x : ndarray
        The section's pixel centres (mm), r ascending.
    walls : (float, float)
        The end walls (mm), where the blur along x is mirrored.
    blur_mm : float
    """

    def __init__(self, model_r, model_x, data_r, data_x, walls, blur_mm: float):
        data_r = np.asarray(data_r, float)
        self.space_x = (blur_matrix(np.asarray(data_x, float), walls, blur_mm)
                        @ interp_matrix(np.asarray(model_x, float), np.asarray(data_x, float)))
        self.space_r = (blur_matrix(data_r, (data_r[0], data_r[-1]), blur_mm)
                        @ interp_matrix(np.asarray(model_r, float), data_r))

    def seen(self, snapshot: np.ndarray) -> np.ndarray:
        """phi at the section's pixels, shape (n_r, n_x)."""
        return self.space_r @ np.asarray(snapshot, float) @ self.space_x.T


def interp_matrix(src, dst):
    """Dense (dst.size, src.size) linear interpolation, constant beyond the ends."""
    W = np.zeros((dst.size, src.size))
    if src.size == 1:
        W[:, 0] = 1.0
        return W
    k = np.clip(np.searchsorted(src, dst, side="right") - 1, 0, src.size - 2)
    w = np.clip((dst - src[k]) / (src[k + 1] - src[k]), 0.0, 1.0)
    rows = np.arange(dst.size)
    W[rows, k] = 1 - w
    W[rows, k + 1] += w
    return W


def blur_matrix(x, walls, sigma):
    """Dense Gaussian blur on the positions x (mm), mirrored at the walls, rows sum to 1."""
    if sigma == 0:
        return np.eye(x.size)
    lo, hi = walls
    d = x[:, None] - x[None, :]
    K = np.exp(-0.5 * (d / sigma) ** 2)
    for image in (2 * lo - x, 2 * hi - x):
        K += np.exp(-0.5 * ((x[:, None] - image[None, :]) / sigma) ** 2)
    width = np.gradient(x) if x.size > 1 else np.ones(1)
    K *= width[None, :]
    return K / K.sum(axis=1, keepdims=True)
