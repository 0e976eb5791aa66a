"""Saturated (clipped) pixels: the image's full scale reached in the pixels a reader averages.

A pixel at full scale (255 in an 8-bit image, 65535 in a 16-bit one) holds whatever light
reached it above that level. Clipping cuts the bright tail of the camera's noise, so clipped
pixels read too dark, and in a biased way: the band's mean is low exactly where the scene is
brightest (too bright with ``invert``), so a fit of the record is biased near those columns
(near one end wall when the lamp is brighter there). A clipped flat-field frame reads too
dark in its clipped columns and divides every row of the diagram by it.

:class:`Saturation` counts them over a band of frames, column by column, on the raw pixels
(before any dark subtraction, flat division or channel arithmetic), and :meth:`Saturation.note`
is the warning :meth:`Diagram.from_frames <mol_drum.analysis.diagram.Diagram.from_frames>`
and :meth:`CrossSection.from_image
<mol_drum.analysis.cross_section.CrossSection.from_image>` give when more than
:data:`SATURATED_SHARE` of the values are clipped.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Saturation", "clipped", "SATURATED_SHARE", "HELD_SHARE"]

#: Share of a band's values at full scale above which the readers warn. A noisy image lit
#: 4 sd of its noise under full scale clips 3e-5 of its values (the normal tail beyond 4 sd),
#: and so does one stuck pixel in a band of 50 x 690 pixels; 1e-4 (the tail beyond 3.7 sd)
#: is clipping by the exposure, large enough to bias the columns that hold it.
SATURATED_SHARE = 1e-4

#: The warning names the narrowest run of columns holding at least this share of the clipped
#: values (where the bias sits).
HELD_SHARE = 0.8

#: A float pixel counts as clipped within this of 1.0 (float32 rounding); above, it is an
#: image outside 0..1 (:func:`mol_drum.analysis.images.float_range_note`).
FLOAT_SLACK = 1e-6

_ONE = {"red": 0, "green": 1, "blue": 2, "r": 0, "g": 1, "b": 2}


def clipped(data, scale, channel) -> np.ndarray:
    """Boolean (h, w): the raw pixels ``data`` (h, w) or (h, w, 3) at full scale ``scale``.

    Full scale is the loader's (:func:`mol_drum.analysis.images.load_pixels`): 255 for 8-bit
    pixels, 65535 for 16-bit, and 1.0 for a float image (which holds intensities in [0, 1]),
    whose values in [1, 1 + 1e-6] count: a value above that is not clipped but a float image
    outside 0..1, which the readers report in a warning of its own. A colour pixel counts when
    the channel's raw value is at full scale: that channel only for ``red``, ``green`` and
    ``blue``; any of R, G, B for ``luma`` (it mixes all three), the derived channels and a
    callable. A grey pixel counts by its grey level, whatever the channel.
    """
    if data.ndim == 3:
        k = _ONE.get(channel) if isinstance(channel, str) else None
        if k is not None:
            return clipped(data[..., k], scale, channel)
        hit = clipped(data[..., 0], scale, channel)      # 10x faster than .any(axis=-1)
        for k in (1, 2):
            hit |= clipped(data[..., k], scale, channel)
        return hit
    if data.dtype.kind in "ui":
        return data >= np.asarray(scale).astype(data.dtype)
    return (data >= scale) & (data <= scale + FLOAT_SLACK)


class Saturation:
    """The clipped values of the band ``crop`` = (row0, row1, col0, col1) of a stack of
    images read in ``channel``, counted per column (:func:`clipped`), transparent pixels left
    out. Cost: one comparison per band value already in memory."""

    def __init__(self, crop, channel):
        self.crop, self.channel = tuple(crop), channel
        self.columns = np.zeros(crop[3] - crop[2], dtype=np.int64)
        self.values = self.images = self.hit = 0
        self.scale = 255.0

    def add(self, data, alpha, scale) -> "Saturation":
        """Count the band of one image (raw pixels, alpha or None, full scale)."""
        r0, r1, c0, c1 = self.crop
        hit = clipped(data[r0:r1, c0:c1], scale, self.channel)
        if alpha is not None:
            opaque = alpha[r0:r1, c0:c1] == 255
            hit &= opaque
            self.values += int(opaque.sum())
        else:
            self.values += hit.size
        per_column = hit.sum(axis=0)
        self.columns += per_column
        self.images += 1
        self.hit += bool(per_column.any())
        self.scale = scale
        return self

    @property
    def share(self) -> float:
        """Share of the band's counted values at full scale (0 when none was counted)."""
        return float(self.columns.sum()) / self.values if self.values else 0.0

    def window(self) -> tuple[int, int, float]:
        """(first, last, share): the narrowest run of pixel columns first..last (the image's
        columns, both included) holding at least :data:`HELD_SHARE` of the clipped values,
        and the share it holds (the leftmost such run)."""
        cum = np.concatenate(([0], np.cumsum(self.columns)))
        ends = np.searchsorted(cum, cum[:-1] + HELD_SHARE * cum[-1], side="left")
        width = np.where(ends < cum.size, ends - np.arange(self.columns.size), cum.size)
        i = int(np.argmin(width))
        j = int(ends[i])
        return self.crop[2] + i, self.crop[2] + j - 1, float(cum[j] - cum[i]) / cum[-1]

    def note(self, what, invert=False, *, flat=False, box=False,
             region="band") -> str | None:
        """The warning when more than :data:`SATURATED_SHARE` of the values are clipped, or
        None. ``what`` names the images (``"frames"``, ``"flat: flat.jpg"``); ``flat``: the
        image is a flat field, which divides every row of the diagram; ``box``: the pixels are
        an exposure box, which divides its frame; ``region`` names the pixels counted
        (``"band"``, ``"crop"``, ``"box"``)."""
        if self.share <= SATURATED_SHARE:
            return None
        first, last, held = self.window()
        top = f"{self.scale:g}" if self.scale != 1.0 else "1.0, a float image's"
        r0, r1, c0, c1 = self.crop
        where = (f"{self.hit} of {self.images} frames have some" if self.images > 1 else "")
        text = (f"{what}: {100 * self.share:.3g} % of the {region}'s values (rows {r0}-{r1 - 1}, "
                f"columns {c0}-{c1 - 1}) are at full scale ({top}), clipped; "
                f"{where}{'; ' if where else ''}columns {first}-{last} hold "
                f"{100 * held:.0f} % of them. ")
        dark, bright = (("too bright (invert=True)", "too dark (invert=True)") if invert
                        else ("too dark", "too bright"))
        if box:
            text += ("A clipped exposure reference reads too dark, and each frame is divided "
                     f"by it: the frames with some read {bright} by a factor that is not the "
                     "light's. Use a grey card, not a white one, or lower the exposure until "
                     "no pixel of the box reaches full scale.")
        elif flat:
            text += (f"A clipped flat field reads too dark there and divides every row of the "
                     f"diagram: those columns read {bright} in every frame and bias the fit "
                     "near them. Lower the exposure or the light (the frames' and the flat's "
                     "alike) until no pixel of the flat's band reaches full scale.")
        else:
            text += (f"Clipped pixels read {dark} and bias the fit near those columns: lower "
                     f"the exposure or the light until no pixel of the {region} reaches full "
                     "scale.")
        return text
