"""What ``analyse`` will hold in memory, estimated before any frame or pixel is read.

:func:`estimate_analysis` takes the counts the command line and the files' headers give up
front (the number of frames and the first frame's size, an image's size, a CSV's rows and
columns, the band, the crop and ``--rebin``) and returns a
:class:`~mol_drum.run.budget.MemoryEstimate`, checked by
:func:`~mol_drum.run.budget.check_memory` as ``run``, ``sweep``, ``fit``, ``plot`` and
``movie`` check theirs. Its parts:

* reading: one decoded frame (or the whole image) and its float copies, and the kept rows;
* ``--rebin``: the dense overlap matrices of :meth:`Diagram.rebin
  <mol_drum.analysis.diagram.Diagram.rebin>` and its products;
* the analysis and its figures, per value of the diagram analysed (tracks, the inner
  layer's smoothed curvature, the diagram figure's pcolormesh quads).

The figures per value and per pixel were fitted to the peak RSS (``ru_maxrss``) of whole
``analyse`` commands in a child process (prints and writes
validation/memory_analyse_peak.csv)::

    python validation/memory_analyse_peak.py

Grey diagram images of 601 x 690, 1500 x 2000 and 3000 x 3000 pixels peaked at 207.0, 540.5
and 1144.1 MiB (105 bytes a value from 3 to 9 million values), the 3000 x 3000 image with
``--rebin 600,690`` at 399.2 MiB (441.5 MiB in RGB), 300 frames of 80 x 690 pixels at 179.3
MiB; the estimate over the peak was 1.16, 1.14, 1.25, 1.32 (1.19), 1.17 (load 10-12 on the
shared 2-core machine). Like the run's estimate it is a guard against the absurd (a
10^8 x 10^8 ``--rebin``, a 50 Mpx image: about 7 GiB), not a prediction to the megabyte.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from ..run.budget import MemoryEstimate
from .frame_files import VIDEO_SUFFIXES, frame_paths
from .images import image_size

__all__ = ["estimate_analysis", "source_size", "SourceSize", "BYTES_PER_VALUE",
           "BYTES_PER_PIXEL"]

#: The analysis and its report per value of the diagram analysed: the diagram's copies, the
#: tracks, the inner layer's curvature and the figures' pcolormesh quads. Measured 105 bytes
#: a value between 3 and 9 million values (module docstring); 144 keeps the interpreter's
#: share of small analyses covered.
BYTES_PER_VALUE = 144
#: A decoded pixel while an image is read (its raw bytes, the float copies of the channel,
#: the inversion): between 22 and 40 bytes a pixel satisfy both the grey and the RGB
#: 9-megapixel measurements (module docstring).
BYTES_PER_PIXEL = 32


def estimate_analysis(rows: int, cols: int, *, read_pixels: int = 0, kept: int = 0,
                      rebin: tuple[int, int] | None = None, source: str = "INPUT"
                      ) -> MemoryEstimate:
    """Estimate the memory of ``analyse`` from counts only.

    Parameters
    ----------
    rows, cols : int
        The diagram as read (frames x band columns, an image's or crop's pixels, a CSV's
        rows and columns).
    read_pixels : int
        Pixels decoded at once while reading (one frame, or the whole image).
    kept : int
        Values held while reading (the rows of the frames kept so far, then their array).
    rebin : (int, int), optional
        ``--rebin NT,NX``: the diagram analysed is NT x NX.
    source : str
        What sets ``rows`` and ``cols``, for the messages (the options, the file).

    Returns
    -------
    MemoryEstimate
        ``solver`` the larger of the reading and the rebinning (one after the other, both
        freed before the analysis), ``records`` the diagram read (and rebinned), ``output``
        the analysis and its figures.
    """
    reading = {"reading": (BYTES_PER_PIXEL * read_pixels + 16 * kept,
                           f"{source} ({read_pixels:,} pixels decoded at once)")}
    records = {"diagram read": (8 * rows * cols, f"{source} ({rows:,} x {cols:,} values)")}
    n_t, n_x = rows, cols
    if rebin is not None:
        n_t, n_x = rebin
        what = f"--rebin {n_t},{n_x} (from {rows:,} x {cols:,} values)"
        # Diagram.rebin, after the reading's arrays are freed: Wt (NT x rows) and Wx (NX x
        # cols) with two temporaries each, Wt @ v and Wt @ ok (NT x cols), then num, den,
        # out and empty (NT x NX)
        rebinning = (24 * (n_t * rows + n_x * cols) + 16 * n_t * cols + 32 * n_t * n_x, what)
        if rebinning[0] > reading["reading"][0]:
            reading = {"--rebin": rebinning}
        records["diagram rebinned"] = (8 * n_t * n_x, what)
    analysed = f"{n_t:,} x {n_x:,} values" + ("" if rebin is None else " (--rebin NT,NX)")
    output = {"analysis and figures": (BYTES_PER_VALUE * n_t * n_x,
                                       f"the analysis of {analysed}, set by "
                                       + (f"--rebin {n_t},{n_x}" if rebin else source))}
    return MemoryEstimate(reading, records, output)


class SourceSize(NamedTuple):
    """What a source gives, from its headers: ``rows`` x ``cols`` values (0 x 0 when
    unknown up front: a video), ``pixels`` decoded at once, and what sets them."""

    rows: int
    cols: int
    pixels: int
    source: str


def source_size(kind, path, shown, *, cols=None, rows=None, crop=None) -> SourceSize:
    """The size of ``analyse``'s INPUT without decoding it.

    Parameters
    ----------
    kind : {"csv", "frames", "image", "figure"}
    path : Path
        The CSV, the frames' folder, pattern or video, the image.
    shown : str
        INPUT as the user wrote it.
    cols, rows : (int, int), optional
        Frames: the band's columns and rows.
    crop : (int, int, int, int), optional
        Image or figure: the pixels kept.

    Returns
    -------
    SourceSize
    """
    if kind == "csv":
        n_rows, n_cols = _csv_size(path)
        return SourceSize(n_rows, n_cols, 0, f"INPUT {shown}")
    if kind == "frames":
        if Path(path).suffix.lower() in VIDEO_SUFFIXES:
            return SourceSize(0, 0, 0, f"INPUT {shown}")      # known once it is opened
        paths = frame_paths(str(path))
        h, w = _first_readable(paths)
        return SourceSize(len(paths), cols[1] - cols[0], h * w,
                          f"{len(paths):,} frames of INPUT {shown} and --cols "
                          f"{cols[0]},{cols[1]}")
    h, w = image_size(path)
    n_rows, n_cols = (h, w) if crop is None else (crop[1] - crop[0], crop[3] - crop[2])
    return SourceSize(max(n_rows, 1), max(n_cols, 1), h * w,
                      f"INPUT {shown} ({w} x {h} pixels" + ("" if crop is None else
                                                           ", --crop") + ")")


def _first_readable(paths) -> tuple[int, int]:
    """(h, w) of the first frame whose header reads ((0, 0) when none does: each frame is
    then named when it is read)."""
    for p in paths:
        try:
            return image_size(p)
        except ValueError:
            continue
    return 0, 0


def _csv_size(path) -> tuple[int, int]:
    """(data lines, columns - 1) of a diagram CSV, counted without parsing it."""
    lines, header = 0, None
    with open(path, "rb") as f:
        for line in f:
            if line.startswith(b"#") or not line.strip():
                continue
            if header is None:
                header = line
            else:
                lines += 1
    return lines, max((header or b"").count(b","), 1)
