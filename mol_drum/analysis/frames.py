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

import glob
import re
import warnings
from pathlib import Path

import numpy as np

from .._checks import require_flag, require_number
from ..run.progress import as_progress
from .diagram import Diagram, _calibration
from .images import channel_of, load_pixels

__all__ = ["diagram_from_frames", "frame_paths", "natural_key", "EXPOSURES",
           "IMAGE_SUFFIXES", "VIDEO_SUFFIXES"]

#: Named exposure normalisations (a pixel box is the fourth choice).
EXPOSURES = ("median", "bright")

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp")
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".gif")   # .gif: an animation


def natural_key(path) -> list:
    """Sort key putting frame_2 before frame_10 (digit runs compared as numbers)."""
    parts = re.split(r"(\d+)", str(path))
    return [int(p) if p.isdigit() else p for p in parts]


def frame_paths(frames) -> list[Path]:
    """The frame files of ``frames`` (a folder, a glob pattern or a sequence), in natural
    order. A folder gives its image files (:data:`IMAGE_SUFFIXES`)."""
    if isinstance(frames, (str, Path)):
        p = Path(frames)
        if p.is_dir():
            paths = [q for q in p.iterdir() if q.suffix.lower() in IMAGE_SUFFIXES]
            where = f"folder {p}"
        elif any(ch in str(frames) for ch in "*?["):
            paths = [Path(q) for q in glob.glob(str(frames))]
            where = f"pattern {frames!r}"
        else:
            raise ValueError(f"frames = {str(frames)!r}: not a folder, a glob pattern or a "
                             "video file")
        if not paths:
            raise ValueError(f"frames: the {where} holds no image frames "
                             f"({', '.join(IMAGE_SUFFIXES)})")
        return sorted(paths, key=natural_key)
    try:
        paths = [Path(q) for q in frames]
    except TypeError:
        raise ValueError("frames must be a folder, a glob pattern, a video or a sequence of "
                         f"paths, got {type(frames).__name__}") from None
    if not paths:
        raise ValueError("frames is an empty sequence: give at least one frame")
    return paths


def diagram_from_frames(frames, *, x_mm, cols, rows, every_h=None, times_h=None,
                        t0_h: float = 0.0, channel="luma", invert: bool = False,
                        exposure=None, flat=None, skip_bad: bool = False,
                        progress=None) -> Diagram:
    """Stack a band of pixel rows of each frame into a spatio-temporal diagram.

    Parameters
    ----------
    frames : str, path-like or sequence
        A folder of frames, a glob pattern (``"run/frame_*.jpg"``), a sequence of files
        (taken in the given order), or a video file (:data:`VIDEO_SUFFIXES`, needs imageio).
        Folders and patterns are sorted naturally (frame_2 before frame_10).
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
        exposure box by the flat's box.
    skip_bad : bool
        Skip an unreadable, missing or differently sized frame (its row is left out, the
        other rows keep their times) and report the skipped frames in one warning; default
        False: such a frame is a ValueError naming the file.
    progress : object with ``update(done, total, **info)``, optional
        Called after each frame (``unit="frames"``, ``skipped=``).

    Returns
    -------
    Diagram
        ``kind="intensity"``; columns whose band pixels are all transparent are masked.

    Raises
    ------
    ValueError
        Bad options (named), a bad frame (named) unless ``skip_bad``, or no frame left.
    """
    c0, c1 = _pair("cols", cols)
    r0, r1 = _pair("rows", rows)
    x0, x1 = _calibration("x_mm", x_mm)
    t0_h = require_number("t0_h", t0_h, 0.0, unit="h")
    skip_bad, invert = require_flag("skip_bad", skip_bad), require_flag("invert", invert)
    box = _exposure(exposure)
    flat_px = None if flat is None else load_pixels(flat)
    report = None if progress is None else as_progress(progress)
    video = isinstance(frames, (str, Path)) and Path(frames).suffix.lower() in VIDEO_SUFFIXES
    source = _video_frames(Path(frames)) if video else _file_frames(frame_paths(frames))
    n_total = source.send(None)
    times = _times(every_h, times_h, t0_h, n_total)
    out_rows, kept, skipped, shape = [], [], [], None
    for i, item in enumerate(source):
        name, pixels = item
        try:
            if isinstance(pixels, Exception):
                raise pixels
            data, alpha, scale = pixels
            if shape is None:               # the options must fit: never skipped
                _inside(name, data.shape[:2], rows=(r0, r1), cols=(c0, c1),
                        exposure=box if box is not None and not isinstance(box, str) else None)
                shape = data.shape[:2]
                if flat_px is not None:
                    if flat_px[0].shape[:2] != shape:
                        raise _OptionError(f"flat: {Path(flat).name} is "
                                           f"{flat_px[0].shape[1]} x {flat_px[0].shape[0]} "
                                           f"pixels, the frames {shape[1]} x {shape[0]}")
                    flat_ref = _flat(flat_px, (r0, r1, c0, c1), channel, box, Path(flat).name)
            elif data.shape[:2] != shape:
                raise ValueError(f"{name}: frame of {data.shape[1]} x {data.shape[0]} pixels, "
                                 f"the first was {shape[1]} x {shape[0]}")
            out_rows.append(_row(data, alpha, scale, (r0, r1, c0, c1), channel, invert, box,
                                 name, None if flat_px is None else flat_ref))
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
    if times is None:
        times = _times(every_h, times_h, t0_h, len(out_rows) + len(skipped))
    elif len(kept) + len(skipped) != times.size:
        raise ValueError(f"times_h has {times.size} times for {len(kept) + len(skipped)} "
                         "frames")
    if skipped:
        warnings.warn(f"skipped {len(skipped)} bad frame(s): " + "; ".join(skipped[:10])
                      + (" ..." if len(skipped) > 10 else ""), stacklevel=3)
    if not out_rows:
        raise ValueError("frames: no frame could be read")
    values = np.array(out_rows)
    nan = np.isnan(values)
    n_x = c1 - c0
    x = x0 + (np.arange(n_x) + 0.5) * (x1 - x0) / n_x
    return Diagram(x, times[kept], values, kind="intensity", mask=nan if nan.any() else None)


def _flat(pixels, crop, channel, box, name):
    """(band profile per column, box mean or None) of the flat-field frame."""
    data, _, scale = pixels
    r0, r1, c0, c1 = crop
    profile = channel_of(data[r0:r1, c0:c1], scale, channel, name).mean(axis=0)
    if not np.all(profile > 0):
        raise _OptionError(f"flat: {name} is black in some columns of the band: not a "
                           "flat-field frame")
    card = None
    if box is not None and not isinstance(box, str):
        b0, b1, b2, b3 = box
        card = float(channel_of(data[b0:b1, b2:b3], scale, channel, name).mean())
    return profile, card


def _row(data, alpha, scale, crop, channel, invert, box, name, flat=None):
    r0, r1, c0, c1 = crop
    band = channel_of(data[r0:r1, c0:c1], scale, channel, name)
    if flat is not None:
        band = band / flat[0][None, :]
    if alpha is not None:
        band = np.where(alpha[r0:r1, c0:c1] == 255, band, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)          # all-NaN columns: masked
        row = np.nanmean(band, axis=0)
        if box is not None:
            if isinstance(box, str):
                ref = np.nanmedian(band) if box == "median" else np.nanpercentile(band, 90)
            else:
                b0, b1, b2, b3 = box
                ref = np.nanmean(channel_of(data[b0:b1, b2:b3], scale, channel, name))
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
            yield p.name, load_pixels(p)
        except ValueError as exc:
            yield p.name, exc


def _video_frames(path):
    try:
        import imageio.v3 as iio
    except ImportError:
        raise ValueError(f"{path}: reading a video needs imageio: pip install "
                         "'mol_drum[video]'") from None
    if not path.is_file():
        raise ValueError(f"{path}: no such video file")
    try:
        n = int(iio.improps(path).shape[0])
    except Exception:  # noqa: BLE001 - plugins differ in what they know up front
        n = None
    yield n
    try:
        for k, frame in enumerate(iio.imiter(path)):
            a = np.asarray(frame)
            yield f"{path.name} frame {k}", (a[..., :3] if a.ndim == 3 else a, None, 255.0)
    except (OSError, RuntimeError, ValueError) as exc:
        raise ValueError(f"{path}: the video cannot be read ({exc})") from None


def _times(every_h, times_h, t0_h, n):
    if (every_h is None) == (times_h is None):
        raise ValueError("give exactly one of every_h (time between frames, h) and times_h "
                         "(one time per frame, h)")
    if times_h is not None:
        if isinstance(times_h, (str, bytes)) or not hasattr(times_h, "__len__"):
            raise ValueError(f"times_h must be a sequence of times (h), got {times_h!r:.60}")
        t = np.array([require_number(f"times_h[{i}]", v, 0.0, unit="h")
                      for i, v in enumerate(times_h)], dtype=float)
        if t.ndim != 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0) \
                or (t.size and t[0] < 0):
            raise ValueError("times_h must be increasing finite times >= 0 h, one per frame")
        if n is not None and t.size != n:
            raise ValueError(f"times_h has {t.size} times for {n} frames")
        return t
    # a frame every 3.6 us to one every 1e6 h (the longest scene): beyond, a typo
    every_h = require_number("every_h", every_h, 1e-9, 1e6, unit="h")
    return None if n is None else t0_h + every_h * np.arange(n)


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
