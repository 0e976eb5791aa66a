"""Records that must fit together: a cross-section against the drum and the diagram.

One check, :func:`check_section`, called by :func:`mol_drum.inverse.fitting.fit`, by ``analyse``
(:mod:`mol_drum.analysis.cli`) and by :func:`mol_drum.analysis.layers.inner_pulses`. A section
photo is calibrated by hand (``x_mm``, ``r_mm``, ``t_h``), so a typo puts it outside the drum
or after the record; fitted or analysed as it is, it gives a converged fit or pulse positions
outside the drum, without a word. Refused (``ValueError`` naming the option):

* x outside [0, L] (L the drum's length, or the diagram's right edge when no geometry is
  given), by more than half a column of the section; below 0 even with neither (the drum's
  axis starts at x = 0);
* r outside [r_inner, r_outer] (when a geometry is given), by more than half a row;
* a time later than the diagram's last row (by more than half its median row interval), or
  than ``duration_h``.

Warned: a section whose x range differs from the diagram's by more than a column of either
(a photo of part of the drum, or a calibration that does not match the frames'), once per
section and diagram (``analyse`` checks with its option names, then ``paper_estimates``
again).
"""

from __future__ import annotations

import warnings
import weakref

import numpy as np

__all__ = ["check_section"]

#: id(section) -> weak references to the diagrams its x range was warned against (a warning
#: once per pair; the entry goes with the section).
_WARNED: dict = {}


def check_section(section, *, diagram=None, geometry=None, duration_h=None,
                  names=None) -> None:
    """Refuse a cross-section that lies outside the drum or after the record.

    Parameters
    ----------
    section : CrossSection or None
        Nothing is checked when None.
    diagram : Diagram, optional
        The record the section goes with: its x range (warned when it differs) and its last
        time (h).
    geometry : Geometry, optional
        The drum: length L (mm), r_inner and r_outer (mm).
    duration_h : float, optional
        The scene's duration (h); the section must not be later.
    names : dict, optional
        What to call ``"x"``, ``"r"`` and ``"t"`` in the messages (the command line's
        ``--section-x-mm``, ...); default ``cross_section.x_mm``, ``.r_mm``, ``.t_h``.

    Raises
    ------
    ValueError
        Naming the option and the range it must lie in.

    Warns
    -----
    UserWarning
        When the section's x range differs from the diagram's.
    """
    if section is None:
        return
    names = {"x": "cross_section.x_mm", "r": "cross_section.r_mm", "t": "cross_section.t_h",
             **(names or {})}
    xe, re_ = np.asarray(section.x_edges, float), np.asarray(section.r_edges, float)
    dx, dr = 0.5 * np.abs(np.diff(xe)).max(), 0.5 * np.abs(np.diff(re_)).max()
    if geometry is not None:
        length = float(geometry.length)
    elif diagram is not None:
        length = float(diagram.x_edges[-1])
    else:
        length = None
    if length is not None and (xe.min() < -dx or xe.max() > length + dx):
        raise ValueError(f"{names['x']}: the section spans x = {xe.min():g}..{xe.max():g} mm, "
                         f"outside the drum's [0, {length:g}] mm")
    if xe.min() < -dx:
        raise ValueError(f"{names['x']}: the section spans x = {xe.min():g}..{xe.max():g} mm, "
                         "below 0: the drum's axis starts at x = 0")
    if geometry is not None:
        ri, ro = float(geometry.r_inner), float(geometry.r_outer)
        if re_.min() < ri - dr or re_.max() > ro + dr:
            raise ValueError(f"{names['r']}: the section spans r = {re_.min():g}.."
                             f"{re_.max():g} mm, outside the drum's [r_inner, r_outer] = "
                             f"[{ri:g}, {ro:g}] mm")
    t = float(section.t_h)
    if diagram is not None:
        times = np.asarray(diagram.t, float)
        slack = 0.5 * float(np.median(np.diff(times))) if times.size > 1 else 0.0
        if t > times[-1] + slack + 1e-12:
            raise ValueError(f"{names['t']} = {t:g} h is after the diagram's last row "
                             f"({times[-1]:g} h): the section must be cut within the record")
    if duration_h is not None and t > float(duration_h) * (1 + 1e-9):
        raise ValueError(f"{names['t']} = {t:g} h is after the scene's duration "
                         f"({float(duration_h):g} h)")
    if diagram is not None:
        de = np.asarray(diagram.x_edges, float)
        tol = max(2 * dx, float(np.abs(np.diff(de)).max()))
        if (abs(xe.min() - de[0]) > tol or abs(xe.max() - de[-1]) > tol) \
                and _first_time(section, diagram):
            warnings.warn(f"{names['x']}: the section spans x = {xe.min():g}..{xe.max():g} "
                          f"mm, the diagram {de[0]:g}..{de[-1]:g} mm: check both "
                          "calibrations", stacklevel=3)


def _first_time(section, diagram) -> bool:
    """True the first time ``section`` is warned about against ``diagram``."""
    try:
        refs = _WARNED.get(id(section))
        if refs is None:
            refs = _WARNED[id(section)] = []
            weakref.finalize(section, _WARNED.pop, id(section), None)
        if any(ref() is diagram for ref in refs):
            return False
        refs.append(weakref.ref(diagram))
    except TypeError:                           # not weakly referable: warn every time
        return True
    return True
