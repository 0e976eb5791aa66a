"""What the camera does to the model's surface phi: sampling, blur and an affine intensity map.

The model's surface phi (cell centres of the solve's grid, rows at the solve's diagram times)
becomes the diagram a camera would record in three linear steps:

1. linear interpolation to the data's pixel centres and row times, and
2. a Gaussian blur of standard deviation ``blur_mm``: the observation maps
   :class:`~mol_drum.analysis.observe.Camera` and
   :class:`~mol_drum.analysis.observe.SectionCamera` of :mod:`mol_drum.analysis.observe`
   (re-exported here: ``mol_drum.inverse.photometry.Camera`` is the same class), which
   :func:`mol_drum.analysis.compare.compare` uses too;
3. the photometric map, this module's: I = offset(x) + gain(x) * phi_seen, with offset and
   gain constant (``illumination="uniform"``) or polynomials of degree 1 or 2 in
   xi = 2 (x - x_mid) / span across the image (``"linear"``, ``"quadratic"``: a flat field
   along x, the lamp brighter on one side; +-2 % across a diagram read from a figure
   shifted B_2 by 30 sd when not modelled). The coefficients enter linearly.
4. Optionally (``exposure="row"``) a factor e_t per row, mean 1, for a flickering or drifting
   exposure, the factors solved in closed form at every evaluation
   (:meth:`Photometry.row_exposure`). A lamp's or a shutter's flicker scales the light that
   reaches the sensor, before a reader's ``invert``: with ``flicker="raw"`` (the default)
   the factor multiplies the raw light. A record read with ``invert`` holds
   I = c - R (``Diagram.inverted`` = c, 1 for the package's readers), so the camera's raw
   model is R_t = e_t (c - m), m = offset(x) + gain(x) phi_seen, and
   I_t = c - e_t (c - m); for a record as read (``inverted`` None) R = I and
   I_t = e_t m. ``flicker="signal"`` is the model before it, I_t = e_t m whatever the
   record: on an inverted record it turns the raw flicker into a change of the tracer's
   amplitude, which biases D (docs/inverse.md). Either way dI_t/dm = e_t, so the
   Jacobian columns keep their form.

Offset and gain are never silently fixed (the feasibility study measured a D-gain
correlation of 0.73): ``affine="fit"`` makes them two more least-squares parameters (with
analytic Jacobian columns), ``"varpro"`` eliminates them in closed form at every evaluation
(variable projection), and ``"fixed"`` uses the given values, for data already calibrated to
phi.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.cross_section import CrossSection
from ..analysis.observe import Camera, SectionCamera, seen
from ..model.meta import ParameterError, Range, param, validate

__all__ = ["Photometry", "Camera", "SectionCamera", "AFFINE_MODES", "ILLUMINATIONS",
           "EXPOSURES", "FLICKERS", "linear_names", "camera_view"]

#: How offset and gain are determined.
AFFINE_MODES = ("fit", "varpro", "fixed")
#: Flat-field models along x and their polynomial degree.
ILLUMINATIONS = {"uniform": 0, "linear": 1, "quadratic": 2}
#: Exposure models: one for the whole diagram, or a factor per row.
EXPOSURES = ("uniform", "row")
#: Where the row factors act: the raw light (before a reader's invert) or the signal.
FLICKERS = ("raw", "signal")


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
    flicker : {"raw", "signal"}
        Where the row factors multiply (``exposure="row"``): the raw light, c - I for a
        record read with ``invert`` (``Diagram.inverted`` = c), I otherwise; or the signal
        I whatever the record (the model of earlier releases; module docstring).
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
    flicker: str = param("raw", kind="str", unit="", label="flicker", choices=FLICKERS,
                         meaning="where the row factors multiply: the raw light or the signal")

    def __post_init__(self):
        validate(self)
        if self.gain == 0:
            raise ParameterError("gain must be non-zero, got 0.0", "gain")
        if self.exposure == "row" and self.affine != "fit":
            raise ValueError("exposure='row' needs affine='fit' (the row factors are solved "
                             "given the fitted offset and gain)")

    @classmethod
    def camera(cls, blur_mm: float = 1.0) -> "Photometry":
        """The camera model for diagrams read from camera frames (a preset).

        A factor per row in the raw light (``exposure="row"``, ``flicker="raw"``), a linear
        flat field (``illumination="linear"``), offset and gain fitted; free the blur with
        ``free=(..., "photometry.blur_mm")`` (``fit --photometry camera`` does), ``blur_mm``
        is then its start.

        Parameters
        ----------
        blur_mm : float
            The blur (mm, sd): the start value when it is freed, else the value used.

        Returns
        -------
        Photometry

        Notes
        -----
        Chosen by measurement on camera-frame records (docs/inverse.md, "Coverage with
        camera realism"; :mod:`mol_drum.verification.camera_coverage`: 600 JPEG 4:2:0
        frames, a lamp that drifts 3 % and flickers 1.5 % per frame in the raw light,
        brighter by +-6 % at the sides, a black level, a noisy flat field). Fitted alone, with
        the blur free: this preset gives D -0.08 % from the truth on average over seeds 1-8
        (largest 0.55 %, mean z -0.20) and the thickness +0.001 mm (largest 0.023) at
        chi^2/dof 0.22-0.27; ``Photometry()`` (one exposure, uniform flat field) gives D
        +3.7 % (largest 4.5 %, mean z +2.5) and the thickness -0.077 mm at chi^2/dof
        1.24-1.31 on seeds 1-4 (``python validation/camera_coverage.py OUT
        --seeds 1,2,3,4 --no-systematics [--photometry plain]``; the row exposure and the
        linear flat field were switched together, not measured apart). The row factors act
        on the raw light because that is where a lamp's flicker acts (the signal-domain
        factor moved D by +5.7 % on such a record, ``validation/flicker.py``); the blur is
        not known before a fit (fitted 1.18-1.23 mm for a 1.2 mm lens blur on 0.77 mm
        pixels, seeds 1-8).
        """
        return cls(blur_mm=blur_mm, affine="fit", illumination="linear", exposure="row",
                   flicker="raw")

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
                "exposure": self.exposure, "flicker": self.flicker}

    @staticmethod
    def row_exposure(m, d, w, rows, n_rows) -> np.ndarray:
        """Row factors e (mean 1) minimising sum w^2 (e_row m - d)^2 over the pixels (flat
        arrays; ``rows`` the row of each pixel): e = (a - lambda) / b with a, b the rows'
        sums of w^2 m d and w^2 m^2 and lambda the multiplier of mean(e) = 1. The mean is
        over the rows that hold pixels (a masked row's factor is 1 and does not count)."""
        a = np.bincount(rows, (w * w) * m * d, n_rows)
        b = np.bincount(rows, (w * w) * m * m, n_rows)
        seen = b > 0
        if not np.any(seen):
            return np.ones(n_rows)
        lam = (np.mean(a[seen] / b[seen]) - 1) / np.mean(1 / b[seen])
        return np.where(seen, (a - lam) / np.where(seen, b, 1.0), 1.0)

    def flicker_level(self, record) -> float | None:
        """The level c of the raw light c - I in which the row factors multiply, for a
        record (a Diagram): its ``inverted`` with ``flicker="raw"``, else None (the factors
        multiply the values themselves)."""
        if self.flicker == "signal":
            return None
        return getattr(record, "inverted", None)


def linear_names(prefix: str, photometry: Photometry) -> list[str]:
    """Names of a record's linear photometric coefficients: offset, offset_x1, ..., gain,
    gain_x1, ... (``prefix``: "photometry" or "cross_section")."""
    tail = lambda m: "" if m == 0 else f"_x{m}"  # noqa: E731
    return ([f"{prefix}.offset{tail(m)}" for m in range(photometry.degree + 1)]
            + [f"{prefix}.gain{tail(m)}" for m in range(photometry.degree + 1)])


def camera_view(result, like, photometry: Photometry = Photometry()):
    """A run as a camera sees it, on the pixels and rows of the diagram ``like``
    (:func:`mol_drum.analysis.observe.seen`, then offset + gain * phi_seen).

    Parameters
    ----------
    result : Result
        A run with a diagram whose rows span ``like``'s times (``solve(fit.scene)`` does).
    like : Diagram or CrossSection
        The measured record whose lattice (x, t or r, mask, sigma) the view takes.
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
    phi = seen(result, like, blur_mm=photometry.blur_mm).values
    values = photometry.offset + photometry.gain * phi
    identity = photometry.offset == 0 and photometry.gain == 1 and like.kind in ("phi", "model")
    if isinstance(like, CrossSection):
        return like.with_values(values, kind="model" if identity else "photo")
    return like.with_values(values, kind="phi" if identity else "intensity")
