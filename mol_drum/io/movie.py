"""An animation of a run: the surface diagram filling in over time above the cross-section.

``python -m mol_drum movie DIR [--out FILE]`` (or ``python -m mol_drum.io.movie DIR``) writes
DIR/movie.gif from a saved run (never over a file mol_drum did not write:
:func:`mol_drum.io.runfolder.add_files`); :func:`write_movie` does the same from Python. Only
what the run kept is shown (no re-solve): one frame per kept diagram row (thinned to at most
``max_frames``), the diagram drawn down to the frame's time, and below it the latest kept
cross-section at or before that time. Keep more snapshots to animate the cross-section,
e.g. ``Observe(snapshots=tuple(np.arange(1, 21) * 0.25))``.

GIF through Pillow (installed with matplotlib); MP4 when the path ends in ``.mp4`` and
``ffmpeg`` is on PATH. Figures are drawn on matplotlib's Agg canvas, without pyplot.
"""

from __future__ import annotations

import functools
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .._checks import require_number
from ..run.budget import MemoryEstimate, check_memory
from ..run.result import Result
from .figures import (
    WIDTH_IN,
    boundary_line,
    scene_label,
    set_stretch,
    set_title,
    time_edges,
    tracer_norm,
)

__all__ = ["write_movie", "frame_times", "estimate_movie", "register", "main"]


def frame_times(result: Result, max_frames: int = 150) -> np.ndarray:
    """The times (h) of the frames of ``result``: the kept diagram rows (the snapshot times
    for a run without a diagram), thinned evenly to at most ``max_frames``, first and last
    always included."""
    require_number("max_frames", max_frames, 1, integer=True)
    times = result.diagram_times if result.diagram.size else \
        np.array(sorted(result.snapshots), dtype=float)
    if times.size == 0:
        raise ValueError("this run kept neither a diagram nor a snapshot: nothing to animate")
    if times.size <= max_frames:
        return times
    return times[np.unique(np.round(np.linspace(0, times.size - 1, max_frames)).astype(int))]


def write_movie(result: Result, path, *, fps: float = 10.0, max_frames: int = 150,
                dpi: int = 80, cmap: str = "gray_r", norm=None, name: str | None = None
                ) -> Path:
    """Write the animation of ``result`` to ``path`` (``.gif``, or ``.mp4`` with ffmpeg).

    Parameters
    ----------
    result : Result
    path : str or path-like
        ``*.gif`` (Pillow) or ``*.mp4`` (needs ``ffmpeg`` on PATH).
    fps : float
        Frames per second (> 0).
    max_frames : int
        At most this many frames (:func:`frame_times`).
    dpi : int
        Pixels per inch of the 7-inch-wide frames.
    cmap, norm
        Colour map and norm of both panels (default grey, power norm γ = 0.5 as in
        :func:`mol_drum.io.plot.diagram`).
    name : str, optional
        Scene name for the title.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"movie file must end in .gif or .mp4, got {path.name!r}")
    fps = require_number("fps", fps, 0, lo_open=True)
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise ValueError("an .mp4 movie needs ffmpeg on PATH; write a .gif instead")
    dpi = require_number("dpi", dpi, 10, 1200, integer=True)
    times = frame_times(result, max_frames)
    check_memory(estimate_movie(result, times.size, dpi, gif=suffix == ".gif"),
                 what="this movie")
    frames = _frames(result, times, dpi, cmap, norm, name)
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        _write_gif(frames, path, fps)
    else:
        _write_mp4(frames, path, fps)
    return path


def estimate_movie(result: Result, n_frames: int, dpi: int, *, gif: bool = True
                   ) -> MemoryEstimate:
    """What :func:`write_movie` holds at once: every frame of a GIF (RGB, 3 bytes a pixel,
    its palette copy, 1 more, and Pillow's working copies while it writes: 5 bytes a pixel
    in all, measured as 4.7 from the peak RSS of 150 and 300 frames at 80 dpi), two frames
    of an MP4, which streams them, the two renders kept per snapshot, and the diagram's
    colours (4 bytes a value). Measured (peak RSS of a process writing the GIF): estimate /
    peak 1.03-1.08 for 150 and 300 frames at 80 dpi and 100 frames at 150 dpi."""
    has_diagram = bool(result.diagram.size)
    pixels = round(WIDTH_IN * dpi) * round((6.0 if has_diagram else 3.0) * dpi)
    renders = (2 if has_diagram else 1) * (len(result.snapshots) + 1)
    held = n_frames if gif else 2
    output = {"movie frames": ((5 if gif else 3) * pixels * held,
                               f"{held:,} frames of {pixels:,} pixels (--max-frames, and "
                               "dpi)"),
              "snapshot renders": (3 * pixels * renders,
                                   f"{renders} renders (observe.snapshots, and dpi)"),
              "diagram colours": (4 * result.diagram.size,
                                  f"the diagram's {result.diagram.size:,} values")}
    return MemoryEstimate(output=output)


def _frames(result, times, dpi, cmap, norm, name):
    """Yield one RGB array per frame time.

    The figure is drawn twice per kept snapshot (diagram full and empty); each frame is then
    composed from those two pixel buffers, the diagram's rows up to time t from the full one,
    with a red line at t, so a frame costs no matplotlib drawing.
    """
    c = _figure(result, dpi, cmap, norm, name)
    snap_times = np.array(sorted(result.snapshots), dtype=float)
    states = {}                 # latest snapshot shown -> (render with, without diagram)

    def render(shown):
        if shown not in states:
            c.section.set_data(result.x, result.r, c.blank if shown is None else
                               c.cmap(c.norm(result.snapshots[shown]), bytes=True))
            c.label.set_text("cross-section at " + (f"t = {shown:g} h" if shown is not None
                                                    else "–: no snapshot kept yet"))
            pair = []
            for full in ((True, False) if c.has_diagram else (True,)):
                if c.has_diagram:
                    c.diag.set_data(result.x, c.t_all, c.colours if full else
                                    np.broadcast_to(c.empty, c.colours.shape))
                c.fig.canvas.draw()
                c.fig.set_layout_engine("none")       # keep the first layout for all frames
                pair.append(np.asarray(c.fig.canvas.buffer_rgba())[..., :3].copy())
            states[shown] = pair
        return states[shown]

    for t in times:
        kept = snap_times[snap_times <= t + 1e-12]
        pair = render(kept[-1] if kept.size else None)
        yield _compose(pair, t, c) if c.has_diagram else pair[0]


def _figure(result, dpi, cmap, norm, name) -> SimpleNamespace:
    """The movie's figure (the diagram over the cross-section, or the section alone) and
    the handles :func:`_frames` redraws: ``fig``, ``ax`` (the diagram's axes), ``diag``,
    ``section``, ``label``, the diagram's ``colours``, ``t_all`` and time ``edges``."""
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.figure import Figure
    from matplotlib.image import NonUniformImage

    scene = result.scene
    g = scene.geometry
    c = SimpleNamespace(norm=tracer_norm(norm), has_diagram=bool(result.diagram.size),
                        cmap=colormaps[cmap] if isinstance(cmap, str) else cmap)
    norm, cmap = c.norm, c.cmap
    c.fig = fig = Figure(figsize=(WIDTH_IN, 6.0 if c.has_diagram else 3.0), dpi=dpi,
                         layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1, height_ratios=(2.4, 1)) if c.has_diagram else [fig.add_subplot()]
    xc = result.x
    if c.has_diagram:
        c.ax = ax = axes[0]
        c.t_all = result.diagram_times
        c.edges = edges = time_edges(c.t_all)
        c.colours = cmap(norm(result.diagram), bytes=True)
        c.empty = np.array(cmap(norm(0.0), bytes=True), dtype=np.uint8)
        c.diag = NonUniformImage(ax, interpolation="nearest",
                                 extent=(0.0, g.length, edges[-1], edges[0]))
        c.diag.set_data(xc, c.t_all, c.colours)
        ax.add_image(c.diag)
        ax.set_xlim(0.0, g.length)
        ax.set_ylim(edges[-1], edges[0])
        ax.set_ylabel(r"time $t$ (h)")
        ax.set_xlabel(r"axial position $x$ (mm)")
        fig.colorbar(ScalarMappable(norm, cmap), ax=ax, label=r"$\phi$ at the outer wall",
                     pad=0.01)
    sec_ax = axes[-1]
    c.section = NonUniformImage(sec_ax, interpolation="nearest",
                                extent=(0.0, g.length, g.r_inner, g.r_outer))
    c.blank = np.broadcast_to(np.array(cmap(norm(0.0), bytes=True), dtype=np.uint8),
                              (result.r.size, result.x.size, 4))
    c.section.set_data(xc, result.r, c.blank)
    sec_ax.add_image(c.section)
    boundary_line(sec_ax, g.r_boundary)
    set_stretch(sec_ax, g)
    sec_ax.set_aspect("auto")
    fig.colorbar(ScalarMappable(norm, cmap), ax=sec_ax, label=r"$\phi$", pad=0.01)
    c.label = sec_ax.set_title("", fontsize=9, loc="left")
    set_title(fig, sec_ax, True, None, f"mol_drum · {scene_label(scene, name)}")
    return c


def _compose(pair, t, c):
    """The frame at time ``t`` from the two renders of its snapshot (full, empty diagram)."""
    # the two renders differ only inside the diagram's axes: the rows down to the one of
    # time t (time runs downward) come from the full render, the rest from the empty one
    frame = pair[1].copy()
    height = frame.shape[0]
    box = c.ax.get_window_extent()
    top = int(round(height - box.y1))
    below = c.edges[np.searchsorted(c.t_all, t - 1e-12) + 1]     # lower edge of row t
    row = int(round(height - c.ax.transData.transform((0.0, below))[1]))
    row = min(max(row, top), int(round(height - box.y0)))
    frame[top:row] = pair[0][top:row]
    x0, x1 = int(round(box.x0)), int(round(box.x1))
    frame[max(row - 1, top):row + 1, x0:x1] = (214, 39, 40)      # C3: the time t
    return frame


def _write_gif(frames, path, fps):
    from PIL import Image

    frames = list(frames)
    palette = Image.fromarray(frames[-1]).quantize(colors=255,
                                                   method=Image.Quantize.MEDIANCUT)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE)
              for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:],
                   duration=max(int(round(1000 / fps)), 10), loop=0, disposal=1)


def _write_mp4(frames, path, fps):
    frames = iter(frames)
    first = next(frames)
    h, w = first.shape[:2]
    cmd = ["ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-vf",
           "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p", "-vcodec", "libx264",
           str(path)]
    with subprocess.Popen(cmd, stdin=subprocess.PIPE) as proc:
        proc.stdin.write(first.tobytes())
        for f in frames:
            proc.stdin.write(f.tobytes())
        proc.stdin.close()
        if proc.wait() != 0:
            raise OSError(f"ffmpeg failed (exit {proc.returncode}) writing {path}")


# ---------------------------------------------------------------------------- command line

def register(subparsers):
    """Add ``movie DIR [--out FILE] [--fps F] [--max-frames N]`` to an argparse subparsers
    object; the parsed arguments carry ``handler`` (call ``args.handler(args)``)."""
    p = subparsers.add_parser("movie", help="animate a saved run (GIF; MP4 with ffmpeg)",
                              description=__doc__.split("\n\n")[0])
    _arguments(p)
    p.set_defaults(handler=handle)
    return p


def handle(args, argv=None) -> int:
    """Run the ``movie`` command for parsed ``args``; returns the exit status."""
    from .provenance import Provenance, clean_text
    from .reading import load
    from .runfolder import add_files
    from .scenefile import read_scene_file

    folder = Path(args.folder)
    result = load(folder)
    name = read_scene_file(folder / "scene.toml").name
    out = Path(args.out) if args.out else folder / "movie.gif"
    add_files(out.parent, {out.name: functools.partial(
        write_movie, result, fps=args.fps, max_frames=args.max_frames, name=name)},
        provenance=Provenance("movie", ["python", "-m", "mol_drum",
                                        *getattr(args, "argv", [])]))
    print(f"mol_drum: wrote {clean_text(str(out.resolve()))} "
          f"({len(frame_times(result, args.max_frames))} frames)", file=sys.stderr)
    return 0


def main(argv=None) -> int:
    """``python -m mol_drum.io.movie DIR [--out FILE]``; returns the exit status."""
    from .cli import main as cli_main

    argv = sys.argv[1:] if argv is None else list(argv)
    return cli_main(["movie", *argv], extra=(register,))


def _arguments(p):
    p.add_argument("folder", metavar="DIR", help="a run folder written by `run`")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="movie file, .gif or .mp4 (default DIR/movie.gif)")
    p.add_argument("--fps", type=float, default=10.0, help="frames per second (default 10)")
    p.add_argument("--max-frames", type=int, default=150, metavar="N",
                   help="at most N frames (default 150)")


if __name__ == "__main__":
    sys.exit(main())
