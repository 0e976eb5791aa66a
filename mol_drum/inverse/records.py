"""One measured record of a fit (the diagram, or a cross-section photo): its pixels, noise
weights, camera and linear photometric coefficients (offset(x), gain(x), the row exposures);
a fit's records from its inputs (:func:`fit_records`) and the model rows that a diagram's
times need (:func:`model_times`)."""

from __future__ import annotations

import numpy as np

from ..analysis.observe import Camera, SectionCamera
from .photometry import Photometry, linear_names

__all__ = ["Record", "fit_records", "model_times"]


class Record:
    """One measured record of a fit: the diagram (``kind="diagram"``) or a cross-section.

    Attributes
    ----------
    prefix : str
        "photometry" or "cross_section": the names of its camera parameters.
    valid : bool ndarray (2-D)
        Pixels used, in the record's own layout (t, x) or (r, x).
    d, w : ndarray
        Data and weights 1 / sigma on the valid pixels (flattened).
    basis : ndarray (n_valid, degree + 1)
        Powers of xi at the valid pixels (the flat field).
    """

    def __init__(self, kind, data, sigma, photometry: Photometry, walls):
        self.kind, self.data, self.photometry, self.walls = kind, data, photometry, walls
        self.prefix = "photometry" if kind == "diagram" else "cross_section"
        valid = data.valid          # Diagram and CrossSection: True = used (mask's complement)
        self.valid = valid
        self.shape = valid.shape
        flat = valid.ravel()
        w = 1.0 / np.broadcast_to(np.asarray(sigma, float), valid.shape)
        self.w = w.ravel()[flat]
        self.d = np.asarray(data.values, float).ravel()[flat]
        self.sigma = sigma
        x = np.broadcast_to(np.asarray(data.x, float)[None, :], valid.shape).ravel()[flat]
        self.basis = photometry.basis(x, walls)
        self.flicker = kind == "diagram" and photometry.exposure == "row"
        # c of the raw light c - I the row factors multiply (None: they multiply I)
        self.level = photometry.flicker_level(data) if self.flicker else None
        self.rows = np.nonzero(valid)[0] if kind == "diagram" else None
        self.linear_names = linear_names(self.prefix, photometry)
        self._cameras = {}

    @property
    def n_linear(self) -> int:
        return 2 * self.basis.shape[1]

    def seen(self, solved, blur, model_t) -> np.ndarray:
        """Flat phi_seen on the valid pixels of a ``solve_task`` output."""
        x, rows, r, snap = solved
        # a section's camera maps the mesh's r too, which moves with the layer thickness
        key = (x.tobytes(), blur) if self.kind == "diagram" else \
            (x.tobytes(), r.tobytes(), blur)
        if key not in self._cameras:
            if self.kind == "diagram":
                self._cameras[key] = Camera(x, model_t, self.data.x, self.data.t, self.walls,
                                            blur)
            else:
                self._cameras[key] = SectionCamera(r, x, self.data.r, self.data.x,
                                                   self.walls, blur)
        cam = self._cameras[key]
        img = cam.seen(rows) if self.kind == "diagram" else cam.seen(snap)
        return img.ravel()[self.valid.ravel()]

    def design(self, s) -> np.ndarray:
        """The linear photometric design (n_valid, n_linear): offsets then gains."""
        return np.column_stack([self.basis, self.basis * s[:, None]])

    def solve_linear(self, s) -> np.ndarray:
        """Weighted least-squares coefficients for phi_seen ``s`` (variable projection)."""
        X = self.w[:, None] * self.design(s)
        return np.linalg.lstsq(X, self.w * self.d, rcond=None)[0]

    def coefficients(self, theta_lin, s) -> np.ndarray:
        p = self.photometry
        if p.affine == "fit":
            return np.asarray(theta_lin, float)
        if p.affine == "fixed":
            return p.start()
        return self.solve_linear(s)

    def gain_at_pixels(self, c) -> np.ndarray:
        return self.basis @ c[self.basis.shape[1]:]

    def lit(self, m):
        """(model, data) of the light the row factors multiply: c - m and c - d for a raw
        flicker on an inverted record (c = :attr:`level`), else m and d."""
        if self.level is None:
            return m, self.d
        return self.level - m, self.level - self.d

    def exposure(self, m) -> np.ndarray:
        """Per-pixel exposure factors for the camera model m (ones without flicker): the
        least-squares factors of the light :meth:`lit`, mean 1. dI/dm is this factor in
        both domains (I = e m, or I = c - e (c - m))."""
        if not self.flicker:
            return np.ones_like(m)
        q, target = self.lit(m)
        e = Photometry.row_exposure(q, target, self.w, self.rows, self.shape[0])
        return e[self.rows]

    def intensity(self, s, c) -> np.ndarray:
        m = self.design(s) @ c
        e = self.exposure(m)
        return e * m if self.level is None else self.level - e * (self.level - m)

    def project_rows(self, J, s, c) -> np.ndarray:
        """J with the directions of the row factors (mean fixed) projected out (variable
        projection): J - Pi_U J + y (y^T J) / (y^T y), U the rows' columns u, y = sum
        u_i / b_i, with u = w times the light the factors multiply (:meth:`lit`)."""
        if not self.flicker:
            return J
        m = self.design(s) @ c
        u = self.w * self.lit(m)[0]     # the residual's derivative in e_t (up to sign)
        n = self.shape[0]
        b = np.bincount(self.rows, u * u, n)
        b = np.where(b > 0, b, np.inf)
        out = J.copy()
        for k in range(J.shape[1]):
            coef = np.bincount(self.rows, u * J[:, k], n) / b
            out[:, k] -= u * coef[self.rows]
        y = u / b[self.rows]
        out += np.outer(y, (y @ J) / (y @ y))
        return out


def fit_records(diagram, photometry, section, scene) -> list[Record]:
    """The records of a fit: the diagram's, and the cross-section's of ``section`` =
    (CrossSection, Photometry) or None, each with its noise level (``sigma``, else
    estimated) and the walls (mm) of its x axis.

    Raises
    ------
    ValueError
        Noise-free data without a ``sigma``, or a ``cross_section`` that is not one.
    """
    L = scene.geometry.length
    sigma = diagram.sigma if diagram.sigma is not None else diagram.noise_sigma()
    if not np.all(np.asarray(sigma) > 0):
        raise ValueError("the diagram's noise level is 0 (noise-free data): pass sigma= to "
                         "the Diagram")
    out = [Record("diagram", diagram, sigma, photometry,
                  (float(diagram.x_edges[0]), float(diagram.x_edges[-1])))]
    if section is None:
        return out
    cs, cs_photometry = section
    for attr in ("x", "r", "values", "t_h", "valid", "noise_sigma"):
        if not hasattr(cs, attr):
            raise ValueError(f"cross_section must be a CrossSection (x, r, values, mask, "
                             f"sigma, t_h), got {type(cs).__name__} without {attr!r}")
    s_cs = cs.noise_sigma()
    if not s_cs > 0:
        raise ValueError(f"the cross-section's noise level is {s_cs:g} (0, or too few valid "
                         "neighbouring pixels to estimate it): pass it a sigma")
    out.append(Record("section", cs, s_cs, cs_photometry, (0.0, L)))
    return out


def model_times(t) -> tuple[float, float]:
    """(diagram_every, duration) (h) of a solve whose rows hit the data times ``t``.

    When the rows are uniform with step dt and start on a multiple of dt (mol_drum's own
    diagrams) or of dt/2 (pixel-centre times of an image), the model samples them exactly;
    otherwise it samples every min(diff t) and the camera interpolates linearly in time.
    """
    t = np.asarray(t, float)
    if t.size == 1:
        return (t[0], t[0]) if t[0] > 0 else (1.0 / 120, 1.0 / 120)
    dt = float(np.min(np.diff(t)))
    every = dt
    uniform = np.allclose(np.diff(t), dt, rtol=1e-6, atol=0)
    if uniform:
        for m in (1, 2):
            q = t[0] / (dt / m)
            if abs(q - round(q)) < 1e-6:
                every = dt / m
                break
    if t[-1] / every > 1e6:     # the cause is the data's rows, not a solve option
        raise ValueError(f"the diagram's rows are {'dense' if uniform else 'uneven'}: "
                         f"its smallest row interval, {dt:.3g} h over {t[-1]:.3g} h, needs "
                         f"{t[-1] / every:.3g} model rows (at most 1e6): resample the "
                         "diagram to fewer, evenly spaced rows")
    n = int(np.ceil(t[-1] / every - 1e-6))
    return every, max(n, 1) * every
