"""Which files are the frames, in which order, and when each was taken (the camera's clock).

:func:`frame_paths` lists a folder or a glob pattern: image files only, hidden files
(``.``-prefixed) never, in natural order (:func:`natural_key`: numbers, also with a decimal
point, compared as numbers; case ignored), and two files with the same place in that order
refused.

A camera writes when it took each frame (EXIF ``DateTimeOriginal``, to the second, and
``SubsecTimeOriginal`` where it records fractions). :func:`camera_times` turns those into
hours since the first frame (or a given ``t0``), for
:meth:`Diagram.from_frames(..., times="exif") <mol_drum.analysis.diagram.Diagram.from_frames>`,
and checks them: a frame without the record is an error naming it, frames whose clock does
not increase in their order are named, and intervals far from the median (a dropped shot: an
interval twice as long; a doubled one: an interval near 0) are reported in one warning naming
the frames, since the diagram would otherwise hide them.

A CSV (``times="frames.csv"``) gives the times instead: a header naming a ``file`` column and
a ``t_h`` (hours) or ``t_s`` (seconds) column, one row per frame file name.

The frames of a video file and the times given as numbers (``every_h`` or ``times_h``) are
read and checked here too, for :func:`~mol_drum.analysis.frames.diagram_from_frames`.
"""

from __future__ import annotations

import csv
import errno
import glob
import os
import re
import warnings
from datetime import datetime
from pathlib import Path

import numpy as np

from .._checks import require_number

__all__ = ["frame_paths", "natural_key", "camera_times", "exif_time", "IMAGE_SUFFIXES",
           "VIDEO_SUFFIXES", "EXIF_IFD", "DATETIME_ORIGINAL", "SUBSEC_ORIGINAL",
           "INTERVAL_TOLERANCE", "not_a_file"]

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp")
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".gif")   # .gif: an animation


def natural_key(path) -> list:
    """Sort key of a frame's name: numbers (with a decimal point, ``t_0.25min``) compared as
    numbers, text case-insensitively, so frame_2 before frame_10, t_0.25 before t_0.5, and
    Frame_1 between frame_0 and frame_2."""
    parts = re.split(r"(\d+(?:\.\d+)?)", Path(path).name.casefold())
    return [float(p) if k % 2 else p for k, p in enumerate(parts)]


def frame_paths(frames) -> list[Path]:
    """The frame files of ``frames`` (a folder, a glob pattern or a sequence), in natural
    order (:func:`natural_key`). A folder gives its image files (:data:`IMAGE_SUFFIXES`);
    hidden files (``.``-prefixed, such as the AppleDouble ``._frame_0.jpg`` a Mac copies
    beside each frame) are never frames. Two files with the same key (``frame_1.jpg`` and
    ``frame_01.jpg``, ``Frame_1.JPG``) are refused: their order would be a guess."""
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
        paths = [q for q in paths if not q.name.startswith(".")]
        if not paths:
            raise ValueError(f"frames: the {where} holds no image frames "
                             f"({', '.join(IMAGE_SUFFIXES)})")
        paths = sorted(paths, key=natural_key)
        for a, b in zip(paths, paths[1:]):
            if natural_key(a) == natural_key(b):
                raise ValueError(f"frames: {a.name} and {b.name} in the {where} have the same "
                                 "place in the order (numbers compared as numbers, case "
                                 "ignored): remove one, or pass the files as a list")
        return paths
    try:
        paths = [Path(q) for q in frames]
    except TypeError:
        raise ValueError("frames must be a folder, a glob pattern, a video or a sequence of "
                         f"paths, got {type(frames).__name__}") from None
    if not paths:
        raise ValueError("frames is an empty sequence: give at least one frame")
    return paths


def not_a_file(path: Path) -> str:
    """Why ``path``, which is not a regular file, cannot be an image (the one image reader's
    message): a folder, a link loop, a dangling link (and its target), something other than
    a file, or nothing."""
    try:
        path.stat()
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "a symbolic link loop (it never reaches a file), not an image file"
        if path.is_symlink():
            return (f"a symbolic link to {os.readlink(path)}, which does not exist: not an "
                    "image file")
        return "no such image file"
    if path.is_dir():
        return "a folder, not an image file"
    return "not a regular file (a pipe, socket or device), not an image file"


#: EXIF tags (Pillow's numbers): the Exif sub-IFD, DateTimeOriginal, SubsecTimeOriginal.
EXIF_IFD, DATETIME_ORIGINAL, SUBSEC_ORIGINAL = 0x8769, 0x9003, 0x9291

#: An interval further than this fraction from the median is reported.
INTERVAL_TOLERANCE = 0.25


def exif_time(path) -> datetime | None:
    """When the camera took the frame at ``path`` (``DateTimeOriginal`` plus
    ``SubsecTimeOriginal``), or None when the file holds no such record."""
    from PIL import Image

    try:
        with Image.open(path) as img:
            sub = img.getexif().get_ifd(EXIF_IFD)
    except (OSError, ValueError, SyntaxError):
        return None
    stamp, frac = sub.get(DATETIME_ORIGINAL), sub.get(SUBSEC_ORIGINAL)
    if not isinstance(stamp, str):
        return None
    try:
        when = datetime.strptime(stamp.strip().rstrip("\x00"), "%Y:%m:%d %H:%M:%S")
    except ValueError:
        return None
    digits = "".join(ch for ch in str(frac or "") if ch.isdigit())
    if digits:
        when = when.replace(microsecond=int(round(float("0." + digits) * 1e6)) % 1_000_000)
    return when


def camera_times(paths, times, *, t0=None, t0_h: float = 0.0) -> np.ndarray:
    """The time (h) of each frame in ``paths``, from the camera's clock or a CSV.

    Parameters
    ----------
    paths : sequence of path-like
        The frames, in their order.
    times : "exif" or str or path-like
        ``"exif"``: each frame's EXIF record; otherwise a CSV file (see the module docstring).
    t0 : datetime or str, optional
        With ``"exif"``: the clock time (ISO 8601 string or datetime) of t = ``t0_h``;
        default the first frame's.
    t0_h : float
        With ``"exif"``: the time (h) given to ``t0``.

    Returns
    -------
    ndarray of float
        One time (h) per frame, increasing.

    Raises
    ------
    ValueError
        Naming the first frame without EXIF time (or missing from the CSV), frames whose
        times do not increase, a bad CSV or ``t0``.

    Warns
    -----
    UserWarning
        Intervals that differ from the median by more than :data:`INTERVAL_TOLERANCE` of it
        (and more than the clock's resolution), naming the frames on each side.
    """
    paths = [Path(p) for p in paths]
    if isinstance(times, str) and times == "exif":
        hours, resolution = _exif_hours(paths, t0, t0_h), 1.0 / 3600
    elif isinstance(times, (str, Path)):
        if t0 is not None:
            raise ValueError("t0 applies to times='exif' only: a CSV gives the times in h")
        hours, resolution = _csv_hours(paths, Path(times)), 0.0
    else:
        raise ValueError(f"times must be 'exif' or the path of a CSV of times, got {times!r}")
    steps = np.diff(hours)
    for k in np.flatnonzero(steps <= 0):
        raise ValueError(f"times: {paths[k + 1].name} is not later than {paths[k].name} "
                         f"({hours[k + 1]:.6g} h after {hours[k]:.6g} h): a doubled shot, or "
                         "frames out of order")
    _warn_intervals(paths, steps, resolution)
    return hours


def _exif_hours(paths, t0, t0_h):
    t0_h = require_number("t0_h", t0_h, 0.0, unit="h")
    stamps = []
    for p in paths:
        if not p.is_file():
            raise ValueError(f"times='exif': {p}: no such frame file")
        when = exif_time(p)
        if when is None:
            raise ValueError(f"times='exif': {p.name} holds no EXIF DateTimeOriginal (the "
                             "camera's clock); give every_h, times_h or a CSV of times")
        stamps.append(when)
    if t0 is None:
        ref = stamps[0]
    else:
        try:
            ref = t0 if isinstance(t0, datetime) else datetime.fromisoformat(str(t0))
        except ValueError:
            raise ValueError(f"t0 must be a datetime or an ISO 8601 time "
                             f"('2026-12-24T09:30:00'), got {t0!r}") from None
        ref = ref.replace(tzinfo=None)
    hours = t0_h + np.array([(s - ref).total_seconds() for s in stamps]) / 3600.0
    if hours[0] < 0:
        raise ValueError(f"t0 = {ref.isoformat()} is after the first frame "
                         f"({paths[0].name}, {stamps[0].isoformat()})")
    return hours


def _csv_hours(paths, table):
    if not table.is_file():
        raise ValueError(f"times: {table} is not 'exif' or a CSV file of times")
    with open(table, newline="", encoding="utf-8-sig") as fh:
        rows = list(csv.reader(fh))
    head = [h.strip().lower() for h in rows[0]] if rows else []
    unit = next((u for u in ("t_h", "t_s") if u in head), None)
    if "file" not in head or unit is None:
        raise ValueError(f"times: {table.name} needs a header with a 'file' column and a "
                         f"'t_h' (hours) or 't_s' (seconds) column, got {head}")
    i, j = head.index("file"), head.index(unit)
    found = {}
    for n, row in enumerate(rows[1:], start=2):
        try:
            found[Path(row[i].strip()).name] = float(row[j])
        except (IndexError, ValueError):
            raise ValueError(f"times: {table.name} line {n}: need a file name and a number, "
                             f"got {row}") from None
    missing = next((p.name for p in paths if p.name not in found), None)
    if missing is not None:
        raise ValueError(f"times: {table.name} has no time for {missing}")
    hours = np.array([found[p.name] for p in paths]) / (3600.0 if unit == "t_s" else 1.0)
    if not np.all(np.isfinite(hours)) or hours.min() < 0:
        raise ValueError(f"times: {table.name} must hold finite times >= 0")
    return hours


def _warn_intervals(paths, steps, resolution):
    if steps.size < 2:
        return
    median = float(np.median(steps))
    off = np.abs(steps - median) > max(INTERVAL_TOLERANCE * median, resolution)
    if not off.any():
        return
    pairs = [f"{paths[k].name} -> {paths[k + 1].name}: {steps[k] * 3600:.4g} s"
             for k in np.flatnonzero(off)]
    warnings.warn(f"the camera's clock: {len(pairs)} interval(s) differ from the median "
                  f"{median * 3600:.4g} s (a dropped or doubled shot?): "
                  + "; ".join(pairs[:10]) + (" ..." if len(pairs) > 10 else ""), stacklevel=5)


def _video_frames(path):
    """The frames of a video file: their count (None where the plugin cannot tell), then
    (label, (pixels, subsampling, full scale)) per frame."""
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
    """The frames' times (h) from ``every_h`` or ``times_h`` (exactly one), checked."""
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
