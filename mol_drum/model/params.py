"""Model parameters as frozen, validated dataclasses (MODEL.md; lengths in mm, times in h).

Every field is declared with :func:`mol_drum.model.meta.param`, which records its unit,
meaning, label, allowed range, kind, fit step and bounds and CLI alias once; every class
validates in ``__post_init__`` against that range (:func:`~mol_drum.model.meta.validate`)
and raises a ``ValueError`` (:class:`~mol_drum.model.meta.ParameterError`, carrying the
field) naming the field and the allowed range. Variants are made with
:func:`dataclasses.replace`; ``to_dict``/``from_dict`` round-trip every class (unknown keys
raise).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .meta import ParameterError, Range, param, validate

__all__ = ["DictRoundTrip", "Geometry", "SurfaceFlow", "Diffusion", "Pulses", "Observe",
           "INTERFACE_RULES"]

#: Face-diffusivity rules at the layer boundary r_b (see :class:`Diffusion`).
INTERFACE_RULES = ("harmonic", "arithmetic")

#: Largest length (mm), speed coefficient (mm/h) and diffusivity (mm^2/h) accepted: far
#: beyond any drum, they keep every product of the solver finite (1e200 mm overflowed).
MAX_LENGTH_MM = 1e6
MAX_SPEED_MM_PER_H = 1e8
MAX_DIFFUSIVITY = 1e8

#: The camera's frame interval in the paper: one diagram row every 30 s (in h).
CAMERA_INTERVAL_H = 30.0 / 3600.0

# Shared metadata (model/meta.py). A fit's steps (relative, minimum) are those of the
# feasibility study: D 2 % but at least 0.1 mm^2/h, A/B 0.2 mm/h, lengths of the pulses and
# the layer 0.05 mm, anything else 1 % but at least 0.01. Its bounds: D >= 0, flow
# unbounded, other lengths kept off 0.
_LENGTH = Range(0.0, MAX_LENGTH_MM, lo_open=True)
_SPEED = Range(-MAX_SPEED_MM_PER_H, MAX_SPEED_MM_PER_H)
_FIT_OTHER = (0.01, 0.01)
_FIT_LENGTH = {"fit_step": _FIT_OTHER, "fit_bounds": (1e-6, math.inf)}
_FIT_FLOW = {"fit_step": (0.0, 0.2), "fit_bounds": (-math.inf, math.inf)}
_D = {"bounds": Range(0.0, MAX_DIFFUSIVITY), "fit_step": (0.02, 0.1),
      "fit_bounds": (0.0, math.inf)}


class DictRoundTrip:
    """``to_dict``/``from_dict`` for the parameter dataclasses (tuples become lists); the
    base of every parameter group, and of :class:`~mol_drum.numerics.grid.Grid` and
    :class:`~mol_drum.numerics.method.Solver`."""

    def to_dict(self) -> dict[str, Any]:
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]):
        """Build from a dict; unknown keys raise ``ValueError`` listing the allowed ones."""
        if not isinstance(data, dict):
            raise ValueError(f"{cls.__name__} expects a table of keys, got {data!r}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} key(s) {unknown}; "
                             f"allowed: {sorted(names)}")
        return cls(**data)

    def replace(self, **changes):
        """A copy with ``changes`` to its fields, validated like the original."""
        return dataclasses.replace(self, **changes)


#: The former, private name of :class:`DictRoundTrip` (for one release).
_DictRoundTrip = DictRoundTrip


@dataclass(frozen=True)
class Geometry(DictRoundTrip):
    """Coaxial drum; all lengths in mm.

    Parameters
    ----------
    r_inner : float
        Inner cylinder radius r_i (mm), default 20.
    r_outer : float
        Outer (transparent) cylinder radius r_s (mm), default 40.
    length : float
        Drum length L (mm), default 345.
    surface_thickness : float
        Thickness r_s - r_b of the avalanche (surface) layer (mm), default 3.6: the paper's
        "r_b is set at 3.6 mm" read as a thickness (MODEL.md, Geometry). Must lie in
        (0, r_outer - r_inner).
    """

    r_inner: float = param(20.0, kind="float", unit="mm", label="r_i", bounds=_LENGTH,
                           meaning="inner cylinder radius r_i", **_FIT_LENGTH)
    r_outer: float = param(40.0, kind="float", unit="mm", label="r_s", bounds=_LENGTH,
                           meaning="outer (transparent) cylinder radius r_s",
                           constraint="> r_inner", **_FIT_LENGTH)
    length: float = param(345.0, kind="float", unit="mm", label="L", bounds=_LENGTH,
                          meaning="drum length L", **_FIT_LENGTH)
    surface_thickness: float = param(
        3.6, kind="float", unit="mm", label="surface layer", title="surface layer {} mm",
        meaning="surface-layer thickness r_s - r_b", bounds=_LENGTH,
        constraint="< r_outer - r_inner", fit_step=(0.0, 0.05),
        fit_bounds=lambda scene: _fraction_of_gap(scene.geometry), alias="h")

    def __post_init__(self):
        validate(self)
        _require(self.r_outer > self.r_inner, "r_outer", self.r_outer,
                 f"r_outer > r_inner = {self.r_inner} mm")
        gap = self.r_outer - self.r_inner
        _require(0 < self.surface_thickness < gap, "surface_thickness", self.surface_thickness,
                 f"0 < surface_thickness < r_outer - r_inner = {gap} mm")

    @property
    def r_boundary(self) -> float:
        """Layer boundary r_b = r_s - surface_thickness (mm)."""
        return self.r_outer - self.surface_thickness

    @property
    def volume(self) -> float:
        """Annular volume pi (r_s^2 - r_i^2) L (mm^3)."""
        return math.pi * (self.r_outer**2 - self.r_inner**2) * self.length



@dataclass(frozen=True)
class SurfaceFlow(DictRoundTrip):
    """Fourier coefficients of the surface axial velocity, Eq. (3); mm/h.

    .. math:: v_x^s(x) = \\sum_k A_k \\sin(2k\\pi\\tilde x) + B_k \\cos((2k-1)\\pi\\tilde x),
              \\quad \\tilde x = x/L - 1/2

    Any number of harmonics; ``A`` and ``B`` may differ in length (missing terms are zero).
    The defaults A = (20, 6, 3, 1.5), B = (0, 0, 0, 0) are *illustrative* (MODEL.md): the
    paper's fitted values are in its unavailable Supplemental B. Pass your own.
    """

    A: tuple = param((20.0, 6.0, 3.0, 1.5), kind="tuple[float]", unit="mm/h", label="A",
                     meaning="sine coefficients A_k of v_x^s, Eq. (3); defaults are "
                             "illustrative", bounds=_SPEED, **_FIT_FLOW, alias="A")
    B: tuple = param((0.0, 0.0, 0.0, 0.0), kind="tuple[float]", unit="mm/h", label="B",
                     meaning="cosine coefficients B_k of v_x^s, Eq. (3)", bounds=_SPEED,
                     **_FIT_FLOW, alias="B")

    def __post_init__(self):
        validate(self)

    @property
    def is_mirror_symmetric(self) -> bool:
        """True when B = 0: v_x^s is odd about L/2 and the flow mirror-symmetric."""
        return all(b == 0.0 for b in self.B)

    @property
    def is_zero(self) -> bool:
        """True when every coefficient vanishes (no flow)."""
        return all(a == 0.0 for a in self.A) and self.is_mirror_symmetric



@dataclass(frozen=True)
class Diffusion(DictRoundTrip):
    """Diffusivities per layer and direction (mm^2/h) and the rule at the layer boundary.

    Parameters
    ----------
    surface_axial, surface_radial : float
        D_x^s and D_r^s, default 30 (the paper's simulation value).
    inner_axial, inner_radial : float
        D_x^i and D_r^i, default 0 (no diffusion in the bulk).
    interface : {"harmonic", "arithmetic"}
        Face diffusivity on r = r_b (:meth:`face_diffusivity`), both distance-weighted means
        over the segment between the two neighbouring points. ``"harmonic"`` (default): the
        two half-cell resistances in series, zero when either side is zero.
        ``"arithmetic"``: the mean of D along the segment.
    """

    surface_axial: float = param(30.0, kind="float", unit="mm^2/h", label="D_x^s",
                                 meaning="D_x^s, surface layer, axial", **_D, alias="D")
    surface_radial: float = param(30.0, kind="float", unit="mm^2/h", label="D_r^s",
                                  meaning="D_r^s, surface layer, radial", **_D, alias="Dr")
    inner_axial: float = param(0.0, kind="float", unit="mm^2/h", label="D_x^i",
                               meaning="D_x^i, inner layer, axial", **_D, alias="Di")
    inner_radial: float = param(0.0, kind="float", unit="mm^2/h", label="D_r^i",
                                meaning="D_r^i, inner layer, radial", **_D, alias="Dri")
    interface: str = param("harmonic", kind="str", unit="", label="interface",
                           title="interface {}", choices=INTERFACE_RULES,
                           meaning="face diffusivity rule at r_b")

    def __post_init__(self):
        validate(self)

    def face_diffusivity(self, D_m, D_p, h_m, h_p):
        """Diffusivity (mm^2/h) of a face between two points with D_m, D_p at distances h_m,
        h_p (mm) from it, so that the flux density is D_f (phi_p - phi_m) / (h_m + h_p).

        D is D_m over the distance h_m on one side of the face and D_p over h_p on the
        other; both rules are means of it over the segment h_m + h_p:

        .. math::

            D_f^{\\mathrm{harmonic}} = \\frac{h_m + h_p}{h_m / D_m + h_p / D_p}, \\qquad
            D_f^{\\mathrm{arithmetic}} = \\frac{h_m D_m + h_p D_p}{h_m + h_p}.

        The harmonic rule is the two half-resistances in series, zero when either side is
        zero. Both give D where D_m = D_p = D, and (D_m + D_p) / 2 or its harmonic
        counterpart where h_m = h_p. Arrays broadcast.
        """
        D_m, D_p = np.asarray(D_m, float), np.asarray(D_p, float)
        if self.interface == "arithmetic":
            return (h_m * D_m + h_p * D_p) / (h_m + h_p)
        both = (D_m > 0) & (D_p > 0)
        # over: a tiny D (1e-308) makes h/D overflow to inf, and D_f rightly 0.
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            D_f = (h_m + h_p) / (h_m / np.where(both, D_m, 1.0) + h_p / np.where(both, D_p, 1.0))
        return np.where(both, D_f, 0.0)

    def per_row(self, is_surface) -> tuple[np.ndarray, np.ndarray]:
        """(D_x, D_r) in mm^2/h of each radial row of cells or nodes, from its layer.

        Parameters
        ----------
        is_surface : array of bool
            Whether each row lies in the surface layer (r > r_b).

        Returns
        -------
        D_x, D_r : ndarray of float, the shape of ``is_surface``
        """
        is_surface = np.asarray(is_surface, dtype=bool)
        return (np.where(is_surface, self.surface_axial, self.inner_axial),
                np.where(is_surface, self.surface_radial, self.inner_radial))

    @property
    def is_zero(self) -> bool:
        """True when there is no diffusion anywhere."""
        return max(self.surface_axial, self.surface_radial,
                   self.inner_axial, self.inner_radial) == 0.0

    @property
    def max(self) -> float:
        """Largest diffusivity (mm^2/h)."""
        return max(self.surface_axial, self.surface_radial,
                   self.inner_axial, self.inner_radial)



@dataclass(frozen=True)
class Pulses(DictRoundTrip):
    """Coloured pulses spanning the whole depth r_i..r_s (Fig. 1a).

    .. math:: \\phi_0(x) = \\sum_k \\tfrac12\\left[\\tanh\\frac{x-c_k+w/2}{\\delta}
              - \\tanh\\frac{x-c_k-w/2}{\\delta}\\right]

    (clipped to 1 where pulses overlap); ``edge`` = delta = 0 gives sharp top-hats.

    Parameters
    ----------
    count : int
        Number of pulses, default 7.
    centres : tuple of float or None
        Pulse centres (mm). ``None`` (default) spaces ``count`` pulses at k L/(count+1).
    width : float
        Pulse width w (mm), default 5.
    edge : float
        Edge smoothing delta (mm), default 0.5; 0 for top-hats.
    """

    count: int = param(7, kind="int", unit="", label="pulses", title="pulses: {}",
                       meaning="number of coloured pulses", bounds=Range(1),
                       fit_step=_FIT_OTHER)
    centres: tuple | None = param(
        None, kind="optional tuple[float]", unit="mm", label="centres", title="centres {} mm",
        meaning="pulse centres; left out: k L/(count+1)", bounds=Range(-MAX_LENGTH_MM,
                                                                       MAX_LENGTH_MM),
        constraint="one per pulse, 0 <= centre <= geometry.length", fit_step=(0.0, 0.05),
        fit_bounds=lambda scene: (0.0, scene.geometry.length))
    width: float = param(5.0, kind="float", unit="mm", label="pulse width",
                         title="pulse width {} mm", meaning="pulse width w", bounds=_LENGTH,
                         fit_step=(0.0, 0.05), alias="width",
                         fit_bounds=lambda scene: (0.1, scene.geometry.length / 2))
    edge: float = param(0.5, kind="float", unit="mm", label="pulse edge",
                        title="pulse edge {} mm", bounds=Range(0.0, MAX_LENGTH_MM),
                        meaning="edge smoothing delta (0 = sharp top-hats)",
                        fit_step=(0.0, 0.05),
                        fit_bounds=lambda scene: (0.0, scene.geometry.length / 2))

    def __post_init__(self):
        validate(self)
        if self.centres is not None and len(self.centres) != self.count:
            raise ParameterError(f"centres must be {self.count} finite positions (mm) "
                                 f"(one per pulse), got {self.centres!r}", "centres")

    def centres_mm(self, length: float) -> np.ndarray:
        """Pulse centres (mm) in a drum of ``length`` mm."""
        if self.centres is not None:
            return np.asarray(self.centres)
        return length * np.arange(1, self.count + 1) / (self.count + 1)

    def profile(self, x: np.ndarray, length: float) -> np.ndarray:
        """phi_0 at axial positions ``x`` (mm), dimensionless in [0, 1]."""
        x = np.asarray(x, dtype=float)
        phi = np.zeros_like(x)
        half = 0.5 * self.width
        for c in self.centres_mm(length):
            if self.edge == 0.0:
                phi += (np.abs(x - c) < half) + 0.5 * (np.abs(x - c) == half)
            else:
                phi += 0.5 * (np.tanh((x - c + half) / self.edge)
                              - np.tanh((x - c - half) / self.edge))
        return np.minimum(phi, 1.0)

    def is_mirror_symmetric(self, length: float) -> bool:
        """True when the centres are symmetric about L/2 (to 1e-9 mm)."""
        c = np.sort(self.centres_mm(length))
        return bool(np.allclose(c + c[::-1], length, rtol=0, atol=1e-9))



@dataclass(frozen=True)
class Observe(DictRoundTrip):
    """What a run keeps (and computes): nothing else is stored.

    Parameters
    ----------
    diagram_every : float or None
        Interval (h) of the surface spatio-temporal diagram, phi in the outermost cell row;
        default 30 s = 1/120 h, as the camera (601 rows over 5 h). ``None``: no diagram.
    snapshots : tuple of float or None
        Times (h) at which the whole field phi(r, x) is kept. ``None`` (default) means the
        end of the run only; ``()`` keeps none.
    mass : bool
        Record the total tracer int phi 2 pi r dr dx (mm^3) at every diagram time (or at
        the snapshot times and the ends of the run when there is no diagram). Default True.
    """

    diagram_every: float | None = param(
        CAMERA_INTERVAL_H, kind="optional float", unit="h", label="diagram interval",
        meaning="interval of the surface diagram (1/120 h = 30 s, as the camera); "
                "false = no diagram", bounds=Range(0.0, lo_open=True),
        constraint="<= duration", fit_step=_FIT_OTHER)
    snapshots: tuple | None = param(
        None, kind="optional tuple[float]", unit="h", label="snapshots",
        meaning="times of the kept cross-sections phi(r, x); left out: the end of the run, "
                "[] for none", constraint="0 <= time <= duration", fit_step=_FIT_OTHER)
    mass: bool = param(True, kind="bool", unit="", label="mass record",
                       meaning="record the total tracer (mm^3)")

    def __post_init__(self):
        validate(self)

    def diagram_times(self, duration: float) -> np.ndarray:
        """Diagram sample times (h): 0, every, 2 every, ... up to ``duration`` inclusive."""
        if self.diagram_every is None:
            return np.empty(0)
        n = int(np.floor(duration / self.diagram_every * (1 + 1e-12))) + 1
        # 3 * 0.1 is 0.30000000000000004: the last row is at the end, never past it.
        return np.minimum(np.arange(n) * self.diagram_every, duration)

    def snapshot_times(self, duration: float) -> np.ndarray:
        """Snapshot times (h), sorted; the end of the run when ``snapshots`` is None."""
        if self.snapshots is None:
            return np.array([duration])
        return np.unique(np.asarray(self.snapshots, dtype=float))



def _fraction_of_gap(g: Geometry) -> tuple[float, float]:
    gap = g.r_outer - g.r_inner
    return 0.02 * gap, 0.98 * gap


def _require(ok, name, value, allowed):
    if not ok:
        raise ParameterError(f"{name} = {value!r} is out of range: need {allowed}", name)
