"""``python -m mol_drum analyse``: the paper's whole analysis of an experiment, one command.

  python -m mol_drum analyse INPUT --x-mm LEFT,RIGHT [source options] [--section PHOTO|CSV
                             --section-x-mm A,B --section-r-mm TOP,BOTTOM --section-t-h T]
                             --out DIR

INPUT is a folder of camera frames, a glob pattern (quote it), a video, a diagram image
(``--figure`` for a published figure with axes), a ``diagram.csv`` or a run folder. Frames
need ``--cols C0,C1 --rows R0,R1 --every-h H``; an image or a figure ``--t-h TOP,BOTTOM``.
The report folder holds the diagram as built (diagram.csv, diagram.png), the tracks
(tracks.csv, inner_tracks.csv), the estimates (estimates.json, summary.txt) and the paper's
analysis figures (fig2a.png, fig2b.png, fig2c.png, cross_section.png) and provenance.json;
it is written through :class:`mol_drum.io.runfolder.OutputFolder`: the destination checked
before any work, all or nothing, a finished report rescued when it cannot be written, and
``--force`` replacing only a report mol_drum wrote.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

from .._checks import require_number
from ..io.options import parse_numbers
from ..io.provenance import Provenance, jsonable, write_json
from ..io.runfolder import OutputFolder
from ..run.budget import MemoryEstimate, check_memory
from ..run.progress import TextProgress
from .consistency import check_section
from .cross_section import CrossSection
from .diagram import Diagram
from .diffusivity import paper_estimates
from .frames import EXPOSURES, IMAGE_SUFFIXES, VIDEO_SUFFIXES
from .images import CHANNELS
from .memory import estimate_analysis, source_size

__all__ = ["register", "add_options", "input_options", "section_options", "main", "analyse",
           "read_input", "input_source", "check_reading", "read_section", "write_report",
           "estimates_dict"]


def register(subparsers) -> None:
    """Add ``analyse`` to ``subparsers``; its handler returns an exit status."""
    add_options(subparsers.add_parser("analyse", help="the paper's analysis of frames, a "
                                      "diagram image or figure, and a cross-section photo"))


def input_options(p) -> None:
    """The options of INPUT (what :func:`read_input` reads) on the parser ``p``: ``analyse``
    and ``fit`` take the same."""
    p.add_argument("input", metavar="INPUT", help="frames folder, glob, video, image, "
                   "figure, diagram.csv or run folder")
    p.add_argument("--figure", action="store_true", help="INPUT is a published figure: "
                   "find its axes frame")
    p.add_argument("--image", action="store_true", help="INPUT is an image, whatever its "
                   "suffix")
    p.add_argument("--kind", choices=("phi", "intensity"), default=None,
                   help="what a CSV's values are (default phi)")
    p.add_argument("--x-mm", metavar="LEFT,RIGHT", help="x of the outer pixel edges (frames, "
                   "image) or the axis limits (figure), mm")
    p.add_argument("--t-h", metavar="TOP,BOTTOM", help="image/figure: times of the top and "
                   "bottom edges (h)")
    p.add_argument("--cols", metavar="C0,C1", help="frames: pixel columns spanning the drum")
    p.add_argument("--rows", metavar="R0,R1", help="frames: the band of rows averaged")
    p.add_argument("--every-h", type=float, help="frames: time between frames (h)")
    p.add_argument("--t0-h", type=float, default=0.0, help="frames: time of the first (h)")
    p.add_argument("--exposure", metavar="median|bright|R0,R1,C0,C1",
                   help="frames: per-frame exposure normalisation")
    p.add_argument("--flat", metavar="IMAGE", help="frames: a flat-field frame (a white "
                   "target over the drum, same lamp)")
    p.add_argument("--skip-bad", action="store_true", help="frames: skip unreadable frames")
    p.add_argument("--times", metavar="exif|CSV", help="frames: the camera's clock (EXIF "
                   "DateTimeOriginal) or a CSV of file,t_h (or t_s), instead of --every-h")
    p.add_argument("--dark", metavar="IMAGE|LEVEL", help="frames: the black level (a "
                   "lens-cap frame, or a level in [0, 1) of full scale), subtracted first")
    p.add_argument("--channel", default="luma", choices=CHANNELS)
    p.add_argument("--invert", action="store_true", help="the tracer is dark on light")
    p.add_argument("--crop", metavar="R0,R1,C0,C1", help="image: keep these pixels; figure: "
                   "search the axes here")
    p.add_argument("--rebin", metavar="NT,NX", help="average the diagram onto NT x NX cells "
                   "(a figure's native lattice)")


def add_options(p) -> None:
    """The options and handler of ``analyse`` on the parser ``p`` (the deprecated ``track``
    has the same)."""
    input_options(p)
    p.add_argument("--out", required=True, metavar="DIR", help="new report folder")
    section_options(p)
    p.add_argument("--model", metavar="RUN", help="a run folder whose cross-section at the "
                   "section's time is drawn beside the measured one")
    p.add_argument("--force", action="store_true",
                   help="replace a report mol_drum wrote in DIR (only its own files)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(handler=analyse)


def section_options(p) -> None:
    """The options of the cross-section (what :func:`read_section` reads) on the parser
    ``p``: ``analyse`` and ``fit`` take the same."""
    p.add_argument("--section", metavar="PHOTO|CSV", help="the cut cross-section")
    p.add_argument("--section-x-mm", metavar="LEFT,RIGHT", help="photo: x of the outer edges")
    p.add_argument("--section-r-mm", metavar="TOP,BOTTOM", default="40,20",
                   help="photo: radii of the top and bottom edges (default 40,20)")
    p.add_argument("--section-t-h", type=float, help="time of the section (h; default the "
                   "diagram's last)")
    p.add_argument("--section-crop", metavar="R0,R1,C0,C1")
    p.add_argument("--section-channel", default="luma", choices=CHANNELS)
    p.add_argument("--section-invert", action="store_true", help="photo: tracer dark")


def main(argv=None) -> int:
    """``python -m mol_drum.analysis.cli INPUT ... --out DIR``: ``analyse`` as a program of
    its own, with the error handling of every command (:func:`mol_drum.io.cli.main`)."""
    from ..io.cli import main as cli_main

    argv = sys.argv[1:] if argv is None else list(argv)
    return cli_main(["analyse", *argv], extra=(register,))


def analyse(args, then=None) -> int:
    """The ``analyse`` command on parsed ``args``: read, analyse, write the report folder;
    returns the exit status. ``then(diagram, section)``, where given, runs after the report
    is written on what was read (the ``--fit`` of a higher layer) and gives the status."""
    command = getattr(args, "command", "analyse")
    inputs = [q for q in (args.input, args.section, args.flat, getattr(args, "dark", None),
                          getattr(args, "times", None)) if q and Path(q).is_file()]
    out = OutputFolder(args.out, force=args.force, what="analysis", rescue=True,
                       label="--out folder", provenance=Provenance(
                           command, ["python", "-m", "mol_drum", *getattr(args, "argv", [])],
                           inputs=inputs))          # checked before any frame is read
    estimate = check_reading(args)                  # before any frame is read
    for note in out.notes:
        print(f"mol_drum: {note}", file=sys.stderr)
    progress = None if args.quiet else TextProgress(every_s=5.0, unit="frames")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            diagram = read_input(args, progress)
            section = read_section(args, diagram)
            model = _read_model(args, section)
            est = paper_estimates(diagram, section,
                                  background=diagram.kind == "intensity")
    finally:
        if progress is not None:
            progress.close()
    notes = [str(w.message) for w in caught]
    files = write_report(out, diagram, est, notes=notes, model=model)
    print(est.summary())
    for n in notes:
        print(f"  warning: {n}")
    print(f"  memory    estimated {estimate} before reading")
    print(f"  output    {', '.join(f.name for f in files)} in {out.shown}")
    if command == "track":          # after the work: a refusal stays one line
        print("mol_drum: warning: track is deprecated: it is now analyse (the same options, "
              "the whole report)", file=sys.stderr)
    return 0 if then is None else then(diagram, section)


def read_input(args, progress=None) -> Diagram:
    """The Diagram named by the command line's INPUT and options (:func:`input_options`;
    ``args.sigma``, where given, is the noise level of a CSV or an image); ValueError naming
    the bad option, every option checked before anything is read (:func:`input_source`)."""
    kind, table = input_source(args)
    n = _numbers(args)
    src, sigma = args.input, getattr(args, "sigma", None)
    if kind == "csv":
        return Diagram.from_csv(table, kind=args.kind or "phi", sigma=sigma)
    if kind == "frames":
        d = Diagram.from_frames(src, x_mm=n["x_mm"], cols=n["cols"], rows=n["rows"],
                                every_h=args.every_h, t0_h=args.t0_h, channel=args.channel,
                                invert=args.invert, exposure=n["exposure"], flat=args.flat,
                                skip_bad=args.skip_bad, progress=progress,
                                **_clock_and_dark(args))
    else:
        common = dict(x_mm=n["x_mm"], t_h=n["t_h"], channel=args.channel, invert=args.invert,
                      crop=n["crop"])
        d = Diagram.from_figure(src, **common) if args.figure else Diagram.from_image(
            src, **common, sigma=sigma)
    if n["rebin"] is not None:
        nt, nx = n["rebin"]
        if args.figure:          # onto the axis limits: the kept pixels stop short of them
            (t0, t1), (x0, x1) = n["t_h"], n["x_mm"]
            d = d.rebin(np.linspace(t0, t1, nt + 1), np.linspace(x0, x1, nx + 1))
            # rows the spines hid entirely are left out; masked columns stay, so that the
            # diagram keeps the drum's length for Eq. (3)
            rows = np.flatnonzero(d.valid.any(axis=1))
            d = d.window(t=(d.t[rows[0]], d.t[rows[-1]]))
        else:
            d = d.rebin(nt, nx)
    return d


def input_source(args) -> tuple[str, Path]:
    """(``"csv"``, ``"frames"``, ``"image"`` or ``"figure"``, the file or folder) of INPUT,
    without reading it; ValueError naming an option that is missing or malformed."""
    src = args.input
    p = Path(src)
    image = getattr(args, "image", False)
    table = p / "diagram.csv" if p.is_dir() and (p / "diagram.csv").is_file() else p
    if table.suffix.lower() == ".csv" and not image:
        if not table.is_file():
            raise ValueError(f"INPUT {src} does not exist")
        return "csv", table
    if args.x_mm is None:
        raise ValueError("--x-mm LEFT,RIGHT is needed: the axial positions (mm) of the outer "
                         "pixel edges (frames, image) or the x axis limits (figure)")
    _numbers(args)
    if not image and (p.is_dir() or any(ch in src for ch in "*?[")
                      or p.suffix.lower() in VIDEO_SUFFIXES):
        if args.cols is None or args.rows is None or (args.every_h is None) == (
                getattr(args, "times", None) is None):
            raise ValueError("frames need --cols C0,C1 (the drum's pixel columns), --rows R0,R1"
                             " (the band averaged) and one of --every-h H (time between "
                             "frames) and --times exif|CSV")
        return "frames", p
    if p.suffix.lower() not in IMAGE_SUFFIXES and not p.is_file():
        raise ValueError(f"INPUT {src} does not exist")
    if args.t_h is None:
        raise ValueError("an image or figure needs --t-h TOP,BOTTOM (h)")
    return ("figure" if args.figure else "image"), p


def _numbers(args) -> dict:
    """The numbers of the INPUT options, parsed and checked (None where not given)."""
    def pair(option, text, kind=float):
        return None if text is None else parse_numbers(option, text, 2, kind)

    exposure = args.exposure
    if exposure is not None and exposure not in EXPOSURES:
        exposure = parse_numbers("--exposure", exposure, 4, int)
    rebin = pair("--rebin", args.rebin, int) if args.rebin else None
    if rebin is not None:
        rebin = (require_number("--rebin NT", rebin[0], 1, integer=True),
                 require_number("--rebin NX", rebin[1], 1, integer=True))
    return {"x_mm": pair("--x-mm", args.x_mm), "t_h": pair("--t-h", args.t_h),
            "cols": pair("--cols", args.cols, int), "rows": pair("--rows", args.rows, int),
            "exposure": exposure, "rebin": rebin,
            "crop": parse_numbers("--crop", args.crop, 4, int) if args.crop else None}


def check_reading(args, memory_limit=None, what: str = "this analysis") -> MemoryEstimate:
    """Check every reading option of ``args`` (INPUT's, ``--rebin``, the section's,
    ``--model``) and the memory of the whole command before anything is read: the estimate
    (:func:`mol_drum.analysis.memory.estimate_analysis`) from the frame count and the first
    frame's header (or the image's, the CSV's rows and columns), after the band, the crop and
    ``--rebin``. ``--rebin`` may not ask for more rows or columns than are read (it averages
    onto coarser cells), except from a published figure (it resamples onto the axis
    limits). ValueError naming the option (or the part of the memory and what sets it,
    with ``what`` the command's words: ``fit`` checks its reading with it too)."""
    kind, path = input_source(args)
    n = _numbers(args)
    for option, given in (("--section", args.section), ("--flat", args.flat)):
        if given and not Path(given).is_file():
            raise ValueError(f"{option} {given}: no such file")
    if args.section and Path(args.section).suffix.lower() != ".csv":
        _section_numbers(args)
    if args.model and not args.section:
        raise ValueError("--model needs --section: it is drawn beside the measured section")
    if args.model and not Path(args.model).is_dir():
        raise ValueError(f"--model {args.model}: not a run folder")
    size = source_size(kind, path, args.input, cols=n["cols"], rows=n["rows"], crop=n["crop"])
    if n["rebin"] is not None and size.rows and kind != "figure":
        nt, nx = n["rebin"]     # a figure's --rebin is onto its axis limits, any cells
        require_number("--rebin NT", nt, 1, size.rows, integer=True)
        require_number("--rebin NX", nx, 1, size.cols, integer=True)
    estimate = estimate_analysis(size.rows, size.cols, read_pixels=size.pixels,
                                 kept=size.rows * size.cols if kind == "frames" else 0,
                                 rebin=n["rebin"], source=size.source)
    check_memory(estimate, memory_limit, what=what)
    return estimate


def _clock_and_dark(args) -> dict:
    """``times=`` and ``dark=`` of ``from_frames`` from ``--times`` and ``--dark``."""
    dark = getattr(args, "dark", None)
    if dark is not None and not Path(dark).is_file():
        try:
            dark = float(dark)
        except ValueError:
            raise ValueError(f"--dark {dark}: not an image file or a level in [0, 1) of full "
                             "scale") from None
    return {"times": getattr(args, "times", None), "dark": dark}


def read_section(args, diagram):
    """The CrossSection named by ``--section`` and its options (:func:`section_options`), or
    None; refused when it does not fit the diagram (ValueError naming the option)."""
    section = _section_file(args, diagram)
    check_section(section, diagram=diagram, names={"x": "--section-x-mm", "r": "--section-r-mm",
                                                   "t": "--section-t-h"})
    return section


def _section_file(args, diagram):
    if not args.section:
        return None
    p = Path(args.section)
    if p.suffix.lower() == ".csv":
        return CrossSection.from_csv(p)
    t = args.section_t_h if args.section_t_h is not None else float(diagram.t[-1])
    x_mm, r_mm, crop = _section_numbers(args)
    return CrossSection.from_image(p, x_mm=x_mm, r_mm=r_mm, t_h=t, crop=crop,
                                   channel=args.section_channel, invert=args.section_invert)


def _section_numbers(args) -> tuple:
    """(x_mm, r_mm, crop) of a section photo from its options; ValueError naming one."""
    if args.section_x_mm is None:
        raise ValueError("--section needs --section-x-mm LEFT,RIGHT (mm of the photo's outer "
                         "edges)")
    crop = parse_numbers("--section-crop", args.section_crop, 4, int) if args.section_crop else None
    return (parse_numbers("--section-x-mm", args.section_x_mm, 2),
            parse_numbers("--section-r-mm", args.section_r_mm, 2), crop)


def _read_model(args, section):
    if not args.model:
        return None
    if section is None:
        raise ValueError("--model needs --section: it is drawn beside the measured section")
    from ..io.reading import load

    return CrossSection.from_result(load(args.model), t=section.t_h)


def write_report(folder, diagram, est, *, notes=(), model=None, force=False) -> list[Path]:
    """Write the report folder through the one output routine (all or nothing); ``folder``
    is an :class:`~mol_drum.io.runfolder.OutputFolder` or a path; ``model`` (a CrossSection)
    is drawn beside the measured section.

    Returns the files written, under the user's folder.
    """
    from . import figures

    out = folder if isinstance(folder, OutputFolder) else OutputFolder(
        folder, force=force, what="analysis", rescue=True, provenance=Provenance("analyse"))
    thick = est.thickness_section or est.thickness_velocity
    figs = {"diagram.png": figures.diagram_tracks(diagram, est.tracks, est.inner)[0],
            "fig2a.png": figures.pulse_profiles(diagram, est.tracks,
                                                min(1, est.tracks.n_pulses - 1)),
            "fig2b.png": figures.variances(est.tracks, est.diffusivity),
            "fig2c.png": figures.velocities(est.velocity, est.inner, thick)}
    if est.cross_section is not None:
        figs["cross_section.png"] = figures.sections(est.cross_section, model,
                                                     r_b=est.thickness_section)[0]
    info = {**estimates_dict(est), "notes": list(notes)}

    def write(partial: Path) -> None:
        diagram.to_csv(partial / "diagram.csv")
        est.tracks.to_csv(partial / "tracks.csv")
        if est.inner is not None and est.inner.tracks is not None:
            est.inner.tracks.to_csv(partial / "inner_tracks.csv")
        write_json(partial / "estimates.json", info)
        (partial / "summary.txt").write_text(
            est.summary() + "".join(f"\n  warning: {n}" for n in notes) + "\n",
            encoding="utf-8")
        if est.cross_section is not None:
            est.cross_section.to_csv(partial / "cross_section.csv")
        for name, fig in figs.items():
            fig.savefig(partial / name, dpi=120)

    return out.write(write)


def estimates_dict(est) -> dict:
    """The estimates as plain JSON values (NaN as null)."""
    v, d = est.velocity, est.diffusivity
    out = {"surface_flow": {"A": v.A, "B": v.B, "stderr_A": v.stderr_A, "stderr_B": v.stderr_B,
                            "n_samples": int(v.v.size), "residual_rms_mm_per_h": v.residual_rms,
                            "length_mm": v.length,
                            "extrapolated_mm": [{"x_mm": [a, b], "free": list(free)}
                                                for a, b, free in v.gaps]},
           "diffusivity_mm2_per_h": {"naive": d.naive, "naive_stderr": d.naive_stderr,
                                     "corrected": d.corrected,
                                     "corrected_stderr": d.corrected_stderr,
                                     "naive_per_pulse": d.naive_per_pulse,
                                     "window_h": list(d.window_h)},
           "tracks": {"start_mm": est.tracks.centre[0], "lost_at_h": est.tracks.lost_at,
                      "lost_reason": list(est.tracks.reason)},
           "thickness_mm": {}}
    if est.inner is not None:
        out["inner"] = {"x_mm": est.inner.x, "v_mm_per_h": est.inner.v,
                        "end_positions_mm": est.inner.end_positions,
                        "reason": est.inner.reason}
    if est.thickness_section is not None:
        t = est.thickness_section
        out["thickness_mm"]["cross_section"] = {
            "value": t.thickness, "stderr": t.stderr, "r_b": t.r_b, "level": t.level,
            "window_mm": list(t.window_mm), "stripes_x_mm": t.stripes_x,
            "warnings": t.warnings}
    if est.thickness_velocity is not None:
        t = est.thickness_velocity
        out["thickness_mm"]["velocity_ratio"] = {"value": t.thickness, "stderr": t.stderr,
                                                 "rho": t.rho, "rho_stderr": t.rho_stderr,
                                                 "n_samples": t.n_samples,
                                                 "reliable": t.reliable,
                                                 "n_trajectories": t.n_traces,
                                                 "n_real_trajectories": t.n_real,
                                                 "warnings": t.warnings}
    if est.inner_pulses is not None:
        out["inner_pulses_mm"] = est.inner_pulses.x
    out["route_notes"] = list(est.notes)
    return jsonable(out)
