"""What the camera does to the model's surface phi: sampling, blur and an affine intensity map.

The model's surface phi (cell centres of the solve's grid, rows at the solve's diagram times)
becomes the diagram a camera would record in three linear steps:

1. linear interpolation to the data's pixel centres (constant beyond the outer cell centres)
   and to its row times;
2. a Gaussian blur along x of standard deviation ``blur_mm`` (the optics and the depth of the
   layer the camera looks through), mirrored at the end walls and normalised so that a
   uniform diagram stays uniform;
3. I = offset(x) + gain(x) * phi_seen, with offset and gain constant (``illumination=
   "uniform"``) or polynomials of degree 1 or 2 in xi = 2 (x - x_mid) / span across the
   image (``"linear"``, ``"quadratic"``: a flat field along x, the lamp brighter on one
   side; the review measured +-2 % across a figure, which shifted B_2 by 30 sd when not
   modelled). The coefficients enter linearly.
4. Optionally (``exposure="row"``) a factor e_t per row, mean 1, for a flickering or drifting
   exposure: I = e_t (offset(x) + gain(x) phi_seen), the factors solved in closed form at
   every evaluation (:meth:`Photometry.row_exposure`).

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

from ..model.meta import ParameterError, Range, param, validate

__all__ = ["Photometry", "Camera", "SectionCamera", "AFFINE_MODES", "ILLUMINATIONS",
           "EXPOSURES", "linear_names", "camera_view"]

#: How offset and gain are determined.
AFFINE_MODES = ("fit", "varpro", "fixed")
#: Flat-field models along x and their polynomial degree.
ILLUMINATIONS = {"uniform": 0, "linear": 1, "quadratic": 2}
#: Exposure models: one for the whole diagram, or a factor per row.
EXPOSURES = ("uniform", "row")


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
    illumination : {"uniform", "linear", "quadratic"}
        Offset and gain constant along x, or polynomials in x of degree 1 or 2 (fitted with
        them; "fixed" keeps the higher terms at 0).
    exposure : {"uniform", "row"}
        One exposure for the whole diagram, or a factor per row (mean 1; needs
        ``affine="fit"``; the diagram only).
    """

    blur_mm: float = param(0.0, kind="float", unit="mm", label="blur",
                           meaning="standard deviation of the camera's Gaussian blur",
                           bounds=Range(0, None), fit_step=(0.0, 0.05), fit_bounds=(0.0, 20.0))
    affine: str = param("fit", kind="str", unit="", label="affine", choices=AFFINE_MODES,
                        meaning="how offset and gain are found")
    offset: float = param(0.0, kind="float", unit="", label="offset",
                          meaning="intensity of phi = 0 (start value, or the value if fixed)")
    gain: float = param(1.0, kind="float", unit="", label="gain", constraint="non-zero",
                        meaning="intensity per unit phi (start value, or the value if fixed)")
    illumination: str = param("uniform", kind="str", unit="", label="illumination",
                              choices=ILLUMINATIONS, meaning="flat field along x")
    exposure: str = param("uniform", kind="str", unit="", label="exposure", choices=EXPOSURES,
                          constraint="\"row\" needs affine \"fit\"",
                          meaning="one exposure, or a factor per row")

    def __post_init__(self):
        validate(self)
        if self.gain == 0:
            raise ParameterError("gain must be non-zero, got 0.0", "gain")
        if self.exposure == "row" and self.affine != "fit":
            raise ValueError("exposure='row' needs affine='fit' (the row factors are solved "
                             "given the fitted offset and gain)")

    @property
    def degree(self) -> int:
        """Polynomial degree of offset(x) and gain(x)."""
        return ILLUMINATIONS[self.illumination]

    def basis(self, x, span) -> np.ndarray:
        """(x.size, degree + 1): xi^m, m = 0..degree, xi = 2 (x - mid) / width of ``span``."""
        lo, hi = span
        xi = (2 * np.asarray(x, float) - (lo + hi)) / (hi - lo)
        return np.column_stack([xi ** m for m in range(self.degree + 1)])

    def start(self) -> np.ndarray:
        """Coefficients (offsets, then gains) of the given offset and gain."""
        z = np.zeros(self.degree)
        return np.r_[self.offset, z, self.gain, z]

    def to_dict(self) -> dict:
        return {"blur_mm": self.blur_mm, "affine": self.affine, "offset": self.offset,
                "gain": self.gain, "illumination": self.illumination,
                "exposure": self.exposure}

    @staticmethod
    def row_exposure(m, d, w, rows, n_rows) -> np.ndarray:
        """Row factors e (mean 1) minimising sum w^2 (e_row m - d)^2 over the pixels (flat
        arrays; ``rows`` the row of each pixel): e = (a - lambda) / b with a, b the rows'
        sums of w^2 m d and w^2 m^2 and lambda the multiplier of mean(e) = 1."""
        a = np.bincount(rows, (w * w) * m * d, n_rows)
        b = np.bincount(rows, (w * w) * m * m, n_rows)
        if not np.any(b > 0):
            return np.ones(n_rows)
        b = np.where(b > 0, b, np.inf)
        lam = (np.mean(a / b) - 1) / np.mean(1 / b)
        return (a - lam) / b


def linear_names(prefix: str, photometry: Photometry) -> list[str]:
    """Names of a record's linear photometric coefficients: offset, offset_x1, ..., gain,
    gain_x1, ... (``prefix``: "photometry" or "cross_section")."""
    tail = lambda m: "" if m == 0 else f"_x{m}"  # noqa: E731
    return ([f"{prefix}.offset{tail(m)}" for m in range(photometry.degree + 1)]
            + [f"{prefix}.gain{tail(m)}" for m in range(photometry.degree + 1)])


def camera_view(result, like, photometry: Photometry = Photometry()):
    """A run as a camera sees it, on the pixels and rows of the diagram ``like``.

    Parameters
    ----------
    result : Result
        A run with a diagram whose rows span ``like``'s times (``solve(fit.scene)`` does).
    like : Diagram
        The measured diagram whose lattice (x, t, mask, sigma) the view takes.
    photometry : Photometry
        Blur, offset and gain (the flat field's higher terms at 0).

    Returns
    -------
    Diagram
        ``kind="intensity"`` (``"phi"`` when offset 0 and gain 1 with ``like`` a phi
        diagram), values offset + gain * phi_seen.
    """
    if not isinstance(photometry, Photometry):
        raise ValueError(f"photometry must be a Photometry, got {type(photometry).__name__}")
    cam = Camera(result.x, result.diagram_times, like.x, like.t,
                 (float(like.x_edges[0]), float(like.x_edges[-1])), photometry.blur_mm)
    values = photometry.offset + photometry.gain * cam.seen(result.diagram)
    identity = photometry.offset == 0 and photometry.gain == 1 and like.kind == "phi"
    return like.with_values(values, kind="phi" if identity else "intensity")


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
        self.space_x = (_blur_matrix(np.asarray(data_x, float), walls, blur_mm)
                        @ _interp_matrix(np.asarray(model_x, float), np.asarray(data_x, float)))
        self.space_r = (_blur_matrix(data_r, (data_r[0], data_r[-1]), blur_mm)
                        @ _interp_matrix(np.asarray(model_r, float), data_r))

    def seen(self, snapshot: np.ndarray) -> np.ndarray:
        """phi at the section's pixels, shape (n_r, n_x)."""
        return self.space_r @ np.asarray(snapshot, float) @ self.space_x.T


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
