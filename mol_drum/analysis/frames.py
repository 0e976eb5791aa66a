"""A spatio-temporal diagram stacked from camera frames (the paper's Fig. 1b), one row a frame.

The paper photographed the drum every 30 s for 5 h (601 frames) and stacked one pixel row of
each into the diagram. :func:`diagram_from_frames` does the same for a folder of frames, a glob
pattern, a list of files or a video (through imageio, the ``[video]`` extra), one frame in
memory at a time: each frame is read by :func:`mol_drum.analysis.images.load_pixels` (the one
image reader: size checked before decoding, alpha as mask), a band of pixel rows is averaged
(a band lowers the noise of one row by sqrt(band height)), and the frame's exposure is
normalised.

Exposure normalisation (``exposure=``), applied to the channel value before ``invert``:

``None``
    Nothing: the camera's exposure and the lamp are steady.
``(row0, row1, col0, col1)``
    Divide each frame by the mean of this pixel box: a white card or the drum's frame, of
    constant reflectance, lit like the drum. Assumes the box sees no tracer and the same light
    as the band (a lamp that flickers, an automatic exposure). 1 is then the card's level.
``"median"``
    Divide each frame's band by its median: assumes most of the band is background (true while
    the pulses cover less than half the drum; false once the tracer has spread over the
    surface, late in a run with high D).
``"bright"``
    Divide by the 90th percentile of the band (the brightest tenth is background when the
    tracer is dark, covering up to 90 % of the drum); for a bright tracer (``redness``) it is
    the tracer's level, so use a box.
"""

from __future__ import annotations

import warnings
from collections import Counter
from pathlib import Path

import numpy as np

from .._checks import require_flag, require_number
from ..run.progress import as_progress
from .diagram import Diagram
from .frame_files import (  # noqa: F401
    IMAGE_SUFFIXES,
    VIDEO_SUFFIXES,
    _times,
    _video_frames,
    camera_times,
    frame_paths,
)
from .images import (
    channel_of,
    dark_pixels,
    float_range_note,
    image_size,
    load_pixels,
    sharp_channel_note,
)
from .lattice import calibration
from .saturation import Saturation

__all__ = ["diagram_from_frames", "EXPOSURES"]

#: Named exposure normalisations (a pixel box is the fourth choice).
EXPOSURES = ("median", "bright")
#: Channels that read 0 on white (no colour): no flat-field frame can be read in them.
ZERO_ON_WHITE = ("redness", "saturation")


def diagram_from_frames(frames, *, x_mm, cols, rows, every_h=None, times_h=None, times=None,
                        t0=None, t0_h: float = 0.0, channel="luma", invert: bool = False,
                        exposure=None, flat=None, dark=None, skip_bad: bool = False,
                        progress=None) -> Diagram:
    """Stack a band of pixel rows of each frame into a spatio-temporal diagram.

    Parameters
    ----------
    frames : str, path-like or sequence
        A folder of frames, a glob pattern (``"run/frame_*.jpg"``), a sequence of files
        (taken in the given order), or a video file (:data:`VIDEO_SUFFIXES`, needs imageio).
        Folders and patterns are sorted naturally
        (:func:`mol_drum.analysis.frame_files.frame_paths`).
    x_mm : (float, float)
        Axial positions (mm) of the left edge of column c0 and the right edge of column c1 - 1.
    cols : (int, int)
        Pixel columns c0..c1-1 spanning the drum.
    rows : (int, int)
        The band of pixel rows r0..r1-1 averaged in each frame (the paper: one row).
    every_h : float, optional
        Time between frames (h): row i is at ``t0_h + i * every_h`` (an instant, not a bin).
    times_h : sequence of float, optional
        Instead of ``every_h``: the time (h) of each frame, one per frame, increasing.
    times : "exif" or str or path-like, optional
        Instead of ``every_h``: the camera's clock (each frame's EXIF ``DateTimeOriginal``,
        ``t0_h`` + hours since ``t0`` or the first frame) or a CSV of file names and times
        (:func:`mol_drum.analysis.frame_files.camera_times`).
    t0 : datetime or str, optional
        With ``times="exif"``: the clock time of t = ``t0_h`` (default the first frame's).
    t0_h : float
        Time of the first frame (h), >= 0.
    channel, invert
        As for :func:`mol_drum.analysis.images.read_image`.
    exposure : None, "median", "bright" or (row0, row1, col0, col1)
        Per-frame exposure normalisation (see the module docstring).
    flat : str or path-like, optional
        A flat-field frame: the same view with a uniform white target over the drum, the same
        lamp and camera settings. Each frame's band is divided by the flat's band column by
        column (a lamp brighter in the middle than at the ends then reads flat), and an
        exposure box by the flat's box. Not with ``redness`` or ``saturation``
        (:data:`ZERO_ON_WHITE`): a white target reads 0 in them.
    dark : str, path-like or float, optional
        The camera's black level (a lens-cap frame of the frames' size, or a level in [0, 1)
        of full scale), subtracted from every frame and the flat before the exposure and
        flat-field divisions (:func:`mol_drum.analysis.images.dark_pixels`).
    skip_bad : bool
        Skip an unreadable, missing or differently sized frame (its row is left out, the
        other rows keep their times) and report the skipped frames in one warning; default
        False: such a frame is a ValueError naming the file. The frames' size is the one most
        of them have (read from the headers first), not the first frame's.
    progress : object with ``update(done, total, **info)``, optional
        Called after each frame (``unit="frames"``, ``skipped=``).

    Returns
    -------
    Diagram
        ``kind="intensity"``; columns whose band pixels are all transparent are masked;
        ``inverted=1.0`` with ``invert`` (1 - the light, full scale or the card's level 1).

    Raises
    ------
    ValueError
        Bad options (named), a bad frame (named) unless ``skip_bad``, or no frame left.

    Warns
    -----
    UserWarning
        Skipped frames; a grey frame among colour frames; float frames outside 0..1; a colour
        channel of chroma-subsampled JPEG frames; camera-clock intervals off the median; the
        band's or the flat's pixels at full scale (:mod:`~mol_drum.analysis.saturation`).
    """
    c0, c1 = _pair("cols", cols)
    r0, r1 = _pair("rows", rows)
    x0, x1 = calibration("x_mm", x_mm)
    t0_h = require_number("t0_h", t0_h, 0.0, unit="h")
    skip_bad, invert = require_flag("skip_bad", skip_bad), require_flag("invert", invert)
    if flat is not None and isinstance(channel, str) and channel in ZERO_ON_WHITE:
        raise ValueError(f"flat = {str(flat)!r}: channel={channel!r} is zero on a white target "
                         "(it has no colour), so a flat-field frame reads 0 in it and cannot "
                         "divide the band; leave flat out, or use it with channel='luma', "
                         "'red', 'green' or 'blue' (invert=True for a dark tracer)")
    opts = _Reading((r0, r1, c0, c1), channel, invert, _exposure(exposure), flat, dark)
    report = None if progress is None else as_progress(progress)
    video = isinstance(frames, (str, Path)) and Path(frames).suffix.lower() in VIDEO_SUFFIXES
    paths = None if video else frame_paths(frames)
    if times is not None:
        if every_h is not None or times_h is not None or video:
            raise ValueError("times= (the camera's clock or a CSV) replaces every_h and "
                             "times_h, and needs image files, not a video")
        times_h = camera_times(paths, times, t0=t0, t0_h=t0_h)
    if video:
        source, opts.shape = _video_frames(Path(frames)), None
    else:
        source, opts.shape = _file_frames(paths), _majority(paths)
    n_total = source.send(None)
    t = _times(every_h, times_h, t0_h, n_total)
    out_rows, kept, skipped = [], [], []
    for i, (name, pixels) in enumerate(source):
        try:
            if isinstance(pixels, Exception):
                raise pixels
            out_rows.append(opts.row(name, pixels))
            kept.append(i)
        except ValueError as exc:
            if not skip_bad or isinstance(exc, _OptionError):
                raise
            skipped.append(str(exc))
        if report is not None:
            report.update(i + 1, max(n_total or 0, i + 1), unit="frames", stage="frames",
                          skipped=len(skipped))
    if report is not None:
        report.close()
    n = len(kept) + len(skipped)
    t = _times(every_h, times_h, t0_h, n) if t is None else t
    if t.size != n:
        raise ValueError(f"times_h has {t.size} times for {n} frames")
    opts.warn(skipped)
    if not out_rows:
        raise ValueError("frames: no frame could be read")
    values = np.array(out_rows)
    nan = np.isnan(values)
    x = x0 + (np.arange(c1 - c0) + 0.5) * (x1 - x0) / (c1 - c0)
    return Diagram(x, t[kept], values, kind="intensity", mask=nan if nan.any() else None,
                   inverted=1.0 if invert else None)


def _majority(paths):
    """(h, w) most of the readable frames have (from their headers), None if none reads."""
    sizes = Counter()
    for p in paths:
        try:
            sizes[image_size(p)] += 1
        except ValueError:
            pass                                  # reported when the frame itself is read
    return sizes.most_common(1)[0][0] if sizes else None


class _Reading:
    """The options of one stack of frames, and what its frames showed (for the warnings)."""

    def __init__(self, crop, channel, invert, box, flat, dark):
        self.crop, self.channel, self.invert, self.box = crop, channel, invert, box
        self.flat, self.dark = flat, dark
        self.shape, self.black, self.flat_ref, self.ready = None, 0.0, None, False
        self.kinds: dict = {}                     # ndim -> names of frames
        self.floats, self.subsampled = [], []
        self.clipped, self.flat_note = Saturation(crop, channel), None
        self.box_clipped = (Saturation(box, channel)
                            if box is not None and not isinstance(box, str) else None)

    def prepare(self, name, data):
        """Check the options against the frames' size and read the dark and flat frames."""
        shape = self.shape or data.shape[:2]
        self.shape = shape
        box = self.box if self.box is not None and not isinstance(self.box, str) else None
        _inside(name, shape, rows=self.crop[:2], cols=self.crop[2:], exposure=box)
        try:
            self.black = dark_pixels(self.dark, shape)
        except ValueError as exc:
            raise _OptionError(str(exc)) from None
        if self.flat is not None:
            try:
                flat_px = load_pixels(self.flat)
            except ValueError as exc:
                raise _OptionError(f"flat: {exc}") from None
            if flat_px[0].shape[:2] != tuple(shape):
                raise _OptionError(f"flat: {Path(self.flat).name} is "
                                   f"{flat_px[0].shape[1]} x {flat_px[0].shape[0]} pixels, "
                                   f"the frames {shape[1]} x {shape[0]}")
            self.flat_ref = _flat(flat_px, self.crop, self.channel, self.box,
                                  Path(self.flat).name, self.black)
            self.flat_note = Saturation(self.crop, self.channel).add(*flat_px).note(
                f"flat: {Path(self.flat).name}", self.invert, flat=True)
        self.ready = True

    def row(self, name, pixels):
        """The diagram row of one frame (ValueError naming it when it does not fit)."""
        data, alpha, scale = pixels[:3]
        if not self.ready:
            self.prepare(name, data)
        if data.shape[:2] != tuple(self.shape):
            raise ValueError(f"{name}: frame of {data.shape[1]} x {data.shape[0]} pixels, "
                             f"most frames are {self.shape[1]} x {self.shape[0]}")
        self.kinds.setdefault(data.ndim, []).append(name)
        if scale == 1.0 and float_range_note(data, name):
            self.floats.append(name)
        if len(pixels) > 3 and pixels[3]:
            self.subsampled.append(pixels[3])
        out = _row(data, alpha, scale, self.crop, self.channel, self.invert, self.box, name,
                   self.flat_ref, self.black)
        self.clipped.add(data, alpha, scale)              # a frame skipped is not counted
        if self.box_clipped is not None:
            self.box_clipped.add(data, alpha, scale)
        return out

    def warn(self, skipped):
        """One warning per kind of problem the frames showed."""
        notes = []
        if skipped:
            notes.append(f"skipped {len(skipped)} bad frame(s): " + "; ".join(skipped[:10])
                         + (" ..." if len(skipped) > 10 else ""))
        grey = self.kinds.get(2, [])
        if grey and self.kinds.get(3):
            notes.append(f"{len(grey)} grey frame(s) among {len(self.kinds[3])} colour frames, "
                         f"read as their grey level whatever the channel: {_names(grey)}")
        if self.floats:
            notes.append(f"{len(self.floats)} float frame(s) hold values outside 0..1 (read "
                         f"as is; scale them to 0..1 first): {_names(self.floats)}")
        note = self.subsampled and sharp_channel_note(
            self.channel, self.subsampled[0], f"{len(self.subsampled)} frame(s)")
        box = self.box_clipped and self.box_clipped.note(
            f"exposure box {tuple(self.box)}", self.invert, box=True, region="box")
        notes += [n for n in (note, self.clipped.note("frames", self.invert), self.flat_note,
                              box) if n]
        for n in notes:
            warnings.warn(n, stacklevel=4)


def _names(names):
    return ", ".join(names[:5]) + (" ..." if len(names) > 5 else "")


def _flat(pixels, crop, channel, box, name, black=0.0):
    """(band profile per column, box mean or None) of the flat-field frame, its transparent
    pixels left out and its black level subtracted."""
    data, alpha, scale = pixels
    r0, r1, c0, c1 = crop
    band = _opaque(channel_of(data[r0:r1, c0:c1], scale, channel, name,
                              dark=_part(black, crop)), alpha, crop)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)          # all-NaN columns: refused
        profile = np.nanmean(band, axis=0)
    if not np.all(profile > 0):
        raise _OptionError(f"flat: {name} is black, transparent or zero in channel="
                           f"{channel!r} in some columns of the band: not a flat-field frame")
    card = None
    if box is not None and not isinstance(box, str):
        card = _box_mean(data, alpha, scale, channel, box, f"flat: {name}", black)
    return profile, card


def _part(black, crop):
    r0, r1, c0, c1 = crop
    return black if np.ndim(black) == 0 else black[r0:r1, c0:c1]


def _opaque(values, alpha, crop):
    """``values`` with NaN where the pixels of ``crop`` are not fully opaque."""
    if alpha is None:
        return values
    r0, r1, c0, c1 = crop
    return np.where(alpha[r0:r1, c0:c1] == 255, values, np.nan)


def _box_mean(data, alpha, scale, channel, box, name, black=0.0):
    """Mean channel value of the opaque pixels of an exposure box (ValueError if none)."""
    b0, b1, b2, b3 = box
    vals = _opaque(channel_of(data[b0:b1, b2:b3], scale, channel, name,
                              dark=_part(black, box)), alpha, box)
    if not np.isfinite(vals).any():
        raise ValueError(f"{name}: the exposure box {tuple(box)!r} has no opaque pixel "
                         "(alpha is the mask, never data)")
    return float(np.nanmean(vals))


def _row(data, alpha, scale, crop, channel, invert, box, name, flat=None, black=0.0):
    r0, r1, c0, c1 = crop
    band = channel_of(data[r0:r1, c0:c1], scale, channel, name, dark=_part(black, crop))
    if flat is not None:
        band = band / flat[0][None, :]
    band = _opaque(band, alpha, crop)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)          # all-NaN columns: masked
        row = np.nanmean(band, axis=0)
        if box is not None:
            if isinstance(box, str):
                ref = np.nanmedian(band) if box == "median" else np.nanpercentile(band, 90)
            else:
                ref = _box_mean(data, alpha, scale, channel, box, name, black)
                if flat is not None and flat[1]:
                    ref = ref / flat[1]
            if not (np.isfinite(ref) and ref > 0):
                raise ValueError(f"{name}: the exposure reference ({box!r}) is {ref:g}: it "
                                 "must be a lit, non-black region")
            row = row / ref
    return 1.0 - row if invert else row


class _OptionError(ValueError):
    """An option that does not fit the frames (never skipped by ``skip_bad``)."""


def _inside(name, shape, **boxes):
    """ValueError unless each box (rows, cols or an exposure box) lies inside the frame."""
    for key, box in boxes.items():
        if box is None:
            continue
        lim = {"rows": (shape[0],), "cols": (shape[1],), "exposure": shape}[key]
        ends = (box[1],) if key != "exposure" else (box[1], box[3])
        if any(e > m for e, m in zip(ends, lim)):
            raise _OptionError(f"{key} = {tuple(box)!r} lies outside the frames of {shape[1]} x "
                             f"{shape[0]} pixels (the first, {name})")


def _file_frames(paths):
    yield len(paths)
    for p in paths:
        try:
            info: dict = {}
            pixels = load_pixels(p, info=info)
            yield p.name, (*pixels, info.get("subsampling"))
        except ValueError as exc:
            yield p.name, exc


def _pair(name, pair):
    try:
        a, b = pair
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be two pixel indices (first, last + 1), got "
                         f"{pair!r}") from None
    a = require_number(f"{name}[0]", a, 0, integer=True)
    b = require_number(f"{name}[1]", b, a + 1, integer=True)
    return a, b


def _exposure(exposure):
    if exposure is None or (isinstance(exposure, str) and exposure in EXPOSURES):
        return exposure
    if isinstance(exposure, str):
        raise ValueError(f"exposure must be None, one of {EXPOSURES} or a pixel box "
                         f"(row0, row1, col0, col1), got {exposure!r}")
    try:
        values = tuple(exposure)
    except TypeError:
        values = ()
    if len(values) != 4:
        raise ValueError(f"exposure = {exposure!r} must be a pixel box (row0, row1, col0, "
                         "col1) with row0 < row1 and col0 < col1")
    box = tuple(require_number(f"exposure[{k}]", v, 0, integer=True)
                for k, v in enumerate(values))
    if not (box[0] < box[1] and box[2] < box[3]):
        raise ValueError(f"exposure = {exposure!r} must be a pixel box (row0, row1, col0, "
                         "col1) with row0 < row1 and col0 < col1")
    return box
