"""What the camera does to the model's surface phi: sampling, blur and an affine intensity map.

The model's surface phi (cell centres of the solve's grid, rows at the solve's diagram times)
becomes the diagram a camera would record in three linear steps:

1. linear interpolation to the data's pixel centres (constant beyond the outer cell centres)
   and to its row times;
2. a Gaussian blur along x of standard deviation ``blur_mm`` (the optics and the depth of the
   layer the camera looks through), mirrored at the end walls and normalised so that a
   uniform diagram stays uniform;
3. I = offset + gain * phi_seen.

Offset and gain are never silently fixed (the feasibility study measured a D-gain
correlation of 0.73): ``affine="fit"`` makes them two more least-squares parameters (with
analytic Jacobian columns), ``"varpro"`` eliminates them in closed form at every evaluation
(variable projection), and ``"fixed"`` uses the given values, for data already calibrated to
phi.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from .._checks import require_choice

__all__ = ["Photometry", "Camera", "AFFINE_MODES"]

#: How offset and gain are determined.
AFFINE_MODES = ("fit", "varpro", "fixed")


@dataclass(frozen=True)
class Photometry:
    """The camera model of a fit.

    Parameters
    ----------
    blur_mm : float
        Standard deviation of the Gaussian blur along x (mm), >= 0 (0: none).
    affine : {"fit", "varpro", "fixed"}
        How offset and gain are found (module docstring).
    offset, gain : float
        Start values ("fit"), or the values used ("fixed"); ignored by "varpro".
    """

    blur_mm: float = 0.0
    affine: str = "fit"
    offset: float = 0.0
    gain: float = 1.0

    def __post_init__(self):
        for name in ("blur_mm", "offset", "gain"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                    or not np.isfinite(v):
                raise ValueError(f"{name} must be a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.blur_mm < 0:
            raise ValueError(f"blur_mm = {self.blur_mm!r} is out of range: need >= 0 mm")
        require_choice("affine", self.affine, AFFINE_MODES)
        if self.gain == 0:
            raise ValueError("gain must be non-zero")

    def to_dict(self) -> dict:
        return {"blur_mm": self.blur_mm, "affine": self.affine, "offset": self.offset,
                "gain": self.gain}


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
        space = _blur_matrix(data_x, walls, blur_mm) @ _interp_matrix(model_x, data_x)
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


def _interp_matrix(src, dst):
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


def _blur_matrix(x, walls, sigma):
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
