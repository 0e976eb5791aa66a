"""Coverage with camera realism: replicate records as camera frames, judged by total_stderr.

Each replicate is the recovery scene (:data:`~mol_drum.verification.inverse_recovery.TRUTH`,
5 h, a frame every 30 s) photographed by code of its own (no use of the fit's camera of
:mod:`mol_drum.inverse.photometry` nor of :class:`mol_drum.analysis.observe.Camera`) and read
back the way a user reads camera frames, by
:meth:`Diagram.from_frames <mol_drum.analysis.diagram.Diagram.from_frames>`:

1. the truth is solved with the package defaults (600 x (28 + 21), rational3);
2. the wall phi is sampled at 8 points per pixel (``numpy.interp``), blurred by the lens
   (``scipy.ndimage.gaussian_filter1d``, sd :attr:`Rig.blur_mm`, reflected at the walls) and
   averaged over each pixel's area; the drum spans :data:`DRUM_COLS`, 450 pixels of
   0.767 mm, so pixel columns align neither with 1 mm nor with the model's cells;
3. the colour: blue beads on cream (the usability trial's record), reflectance
   phi * bead + (1 - phi) * cream per channel;
4. the light: the camera's exposure (:attr:`Rig.exposure`, set so that no pixel reaches
   full scale), a lamp brighter on one side (gain 1 + slope * xi across the frame), scaled
   per frame by a drift and a flicker (:func:`mol_drum.inverse.synthetic.lamp_factors`'s
   form, drawn here) -- the flicker multiplies the *raw* light -- on a black level
   :attr:`Rig.black` under the image, with grain noise per pixel and channel;
5. 8-bit JPEG at 4:2:0 chroma subsampling, each frame with its EXIF clock, one frame
   dropped (:attr:`Rig.drop`: its file is missing, the clock shows the gap);
6. a flat field (a white sheet under the same lamp: one noisy frame, its grain fixed into
   every row of the diagram) and a lens-cap dark frame (the black level plus grain), both
   JPEG.

The reader takes the frames with ``times="exif"``, the default channel (luma: JPEG keeps it
at full resolution), ``invert``, the flat, and the dark frame or not (``dark=False``: the
black level stays under the image, the case a dark frame exists to remove). The fit is the
package's default with :meth:`Photometry.camera() <mol_drum.inverse.photometry.Photometry.camera>`
and the blur free; :meth:`FitResult.systematics` gives ``total_stderr``. The shares within 2
total sd and D's mean z are the coverage (docs/inverse.md, "Coverage with camera realism").
"""

from __future__ import annotations

import tempfile
import time
import warnings
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np

from ..analysis.diagram import Diagram
from ..analysis.frame_files import DATETIME_ORIGINAL, EXIF_IFD
from ..model import paths
from .inverse_recovery import TRUTH

__all__ = ["Rig", "write_frames", "read_frames", "camera_replicate", "camera_coverage_study",
           "summarise_total", "camera_coverage_check", "passed", "PHOTOMETRIES", "DRUM_COLS",
           "BAND", "FRAME_SHAPE", "BEAD", "CREAM", "D_NAME", "H_NAME", "ACCEPT"]

FRAME_SHAPE = (40, 470)         # rows, columns
DRUM_COLS = (10, 460)           # 450 pixels on 345 mm: 0.7667 mm a pixel
DRUM_ROWS = (6, 34)             # the drum's surface in the picture
BAND = (10, 30)                 # the rows the reader averages
BEAD = np.array([0.15, 0.25, 0.70])
CREAM = np.array([0.90, 0.85, 0.70])
STAND = np.array([0.35, 0.33, 0.30])
SHEET = 0.90                    # reflectance of the flat field's white sheet
D_NAME, H_NAME = "diffusion.surface_axial", "geometry.surface_thickness"
START = datetime(2026, 12, 24, 9, 30, 0)
#: Acceptance: share within 2 total sd, |mean z of D|, |D error| (%), |thickness error| (mm).
ACCEPT = {"within2_total": 0.90, "D_mean_z": 0.5, "D_error_percent": 1.0,
          "thickness_error_mm": 0.05}


@dataclass(frozen=True)
class Rig:
    """The camera and the lamp of the replicates (module docstring).

    Parameters
    ----------
    blur_mm : float
        The lens's Gaussian blur (mm, sd).
    black : float
        Black level under the image (full scale).
    lamp_slope : float
        The lamp's light across the frame: 1 + lamp_slope * xi, xi in [-1, 1].
    drift, flicker : float
        The lamp's fall over the record, and the sd of its factor from frame to frame.
    grain, flat_grain, dark_grain : float
        Noise sd per pixel and channel of the frames, the flat field and the dark frame.
    quality : int
        JPEG quality (4:2:0 subsampling).
    exposure : float
        The camera's exposure: the light of a white target at the lamp's mean. At 0.85 the
        brightest band pixel (cream on the lamp's bright side at the record's start, the
        mean flicker, plus 4 grain sd) is 0.04 + 0.85 * 0.90 * 1.06 * 1.015 + 0.12 = 0.98
        of full scale. At 1.0, 1 % of the band's red values (7 % in the brightest tenth of
        the columns) and 1.6 % of the flat's were clipped at 255, and the flow harmonics
        came out 2-7 sd off with alternating signs in k (a bias near the bright end wall).
    drop : int or None
        The frame left out (its file missing).
    every_s : float
        Time between frames (s).
    """

    blur_mm: float = 1.2
    black: float = 0.04
    lamp_slope: float = 0.06
    drift: float = 0.03
    flicker: float = 0.015
    grain: float = 0.03
    flat_grain: float = 0.02
    dark_grain: float = 0.004
    quality: int = 90
    drop: int | None = 300
    exposure: float = 0.85
    every_s: float = 30.0


def _wall(result, n_px, length, blur_mm):
    """The wall phi through the lens and averaged over each of ``n_px`` pixels."""
    from scipy.ndimage import gaussian_filter1d

    sub = 8
    fine = (np.arange(sub * n_px) + 0.5) * (length / (sub * n_px))
    phi = np.stack([np.interp(fine, result.x, row) for row in result.diagram])
    phi = gaussian_filter1d(phi, blur_mm / (length / (sub * n_px)), axis=1, mode="reflect")
    return phi.reshape(phi.shape[0], n_px, sub).mean(axis=2)


def _save(path, light, quality, when=None):
    from PIL import Image

    img = Image.fromarray(np.round(255 * np.clip(light, 0, 1)).astype(np.uint8))
    kw = {"quality": quality, "subsampling": "4:2:0"}
    if when is not None:
        exif = Image.Exif()
        exif.get_ifd(EXIF_IFD)[DATETIME_ORIGINAL] = when.strftime("%Y:%m:%d %H:%M:%S")
        kw["exif"] = exif.tobytes()
    img.save(path, **kw)


def write_frames(result, folder, seed: int, rig: Rig = Rig()) -> dict:
    """Write ``frames/`` (JPEG with EXIF clock, one dropped), ``flat.jpg`` and ``dark.jpg``
    of ``result``'s diagram into ``folder``; returns the frames' times (h) and lamp
    factors."""
    folder = Path(folder)
    (folder / "frames").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng([seed, 29])
    L = result.scene.geometry.length
    n_px = DRUM_COLS[1] - DRUM_COLS[0]
    wall = _wall(result, n_px, L, rig.blur_mm)
    t = result.diagram_times
    xi = (2 * np.arange(FRAME_SHAPE[1]) + 1 - FRAME_SHAPE[1]) / FRAME_SHAPE[1]
    lamp = (1 + rig.lamp_slope * xi)[None, :, None]
    e = 1 - rig.drift * (t / t[-1] - 0.5) + rig.flicker * rng.standard_normal(t.size)
    r0, r1 = DRUM_ROWS
    c0, c1 = DRUM_COLS
    for i in range(t.size):
        refl = np.tile(STAND, (*FRAME_SHAPE, 1))
        refl[r0:r1, c0:c1] = (wall[i][:, None] * BEAD + (1 - wall[i][:, None]) * CREAM)[None]
        light = (rig.black + rig.exposure * e[i] * lamp * refl
                 + rig.grain * rng.standard_normal(refl.shape))
        if i != rig.drop:
            _save(folder / "frames" / f"frame_{i:04d}.jpg", light, rig.quality,
                  START + timedelta(seconds=rig.every_s * i))
    refl = np.tile(STAND, (*FRAME_SHAPE, 1))
    refl[r0:r1, c0:c1] = SHEET
    _save(folder / "flat.jpg", rig.black + rig.exposure * lamp * refl
          + rig.flat_grain * rng.standard_normal(refl.shape), 95)
    _save(folder / "dark.jpg", rig.black + rig.dark_grain * rng.standard_normal(refl.shape), 95)
    kept = np.array([i != rig.drop for i in range(t.size)])
    return {"t_h": t[kept], "lamp": e[kept]}


def read_frames(folder, *, dark: bool = True) -> Diagram:
    """The diagram of ``folder``'s frames as a user reads them: the camera's clock, luma,
    ``invert``, the flat field and (``dark``) the lens-cap frame."""
    folder = Path(folder)
    return Diagram.from_frames(folder / "frames", x_mm=(0.0, TRUTH.geometry.length),
                               cols=DRUM_COLS, rows=BAND, times="exif", invert=True,
                               flat=folder / "flat.jpg",
                               dark=folder / "dark.jpg" if dark else None)


#: The camera models a replicate can be fitted with: the preset, and Photometry() with only
#: the blur freed (one exposure, uniform flat field).
PHOTOMETRIES = ("camera", "plain")


def camera_replicate(truth_run, seed: int, *, dark: bool = True, rig: Rig = Rig(),
                     executor=None, folder=None, photometry: str = "camera",
                     systematics: bool = True) -> dict:
    """One replicate: per free physical parameter (true, fitted, sd, total sd, the variant
    of the largest shift and each variant's shift, ``"shift:NAME"``), and the fit's
    chi^2/dof, solves and wall time (fit and systematics). ``photometry``: one of
    :data:`PHOTOMETRIES`; ``systematics`` False: the fit alone (total sd nan)."""
    from .._checks import require_choice
    from ..inverse import Photometry, fit
    from ..inverse.settings import DEFAULT_FREE
    from ..model.scene import Scene

    with tempfile.TemporaryDirectory() as tmp:
        where = Path(folder or tmp) / f"seed{seed}"
        write_frames(truth_run, where, seed, rig)
        with warnings.catch_warnings():     # the dropped frame's interval: expected here
            warnings.filterwarnings("ignore", "the camera's clock")
            data = read_frames(where, dark=dark)
    start = time.perf_counter()
    model = {"camera": Photometry.camera(), "plain": Photometry(blur_mm=1.0)}[
        require_choice("photometry", photometry, PHOTOMETRIES)]
    res = fit(data, Scene.paper(), free=tuple(DEFAULT_FREE) + ("photometry.blur_mm",),
              photometry=model, executor=executor)
    fit_s = time.perf_counter() - start
    spread = res.systematics(executor=executor) if systematics else None
    rows = {}
    for n in res.settings.free:
        if n.startswith("photometry."):
            continue
        rows[n] = {"true": float(paths.get(TRUTH, n)), "fitted": res.values[n],
                   "stderr": res.stderr[n], "total_stderr": float("nan"), "largest": ""}
        if spread is not None:
            rows[n].update(total_stderr=spread.total_stderr[n],
                           largest=spread.largest.get(n, ("", float("nan")))[0],
                           **{f"shift:{k}": v.get(n, float("nan"))
                              for k, v in spread.shifts.items()})
    return {"rows": rows, "chi2_dof": res.chi2_dof, "n_solves": res.n_solves,
            "fit_s": fit_s, "wall_s": time.perf_counter() - start,
            "blur_mm": res.values["photometry.blur_mm"],
            "notes": () if spread is None else spread.notes}


def camera_coverage_study(seeds, *, dark: bool = True, rig: Rig = Rig(), executor=None,
                          log=print, truth_run=None, photometry: str = "camera",
                          systematics: bool = True):
    """The replicates of ``seeds`` (options of :func:`camera_replicate`); returns
    (per-replicate rows, :func:`summarise_total`)."""
    from ..run.solve import solve

    if truth_run is None:
        begin = time.perf_counter()
        truth_run = solve(TRUTH)
        log(f"truth solved with the defaults in {time.perf_counter() - begin:.1f} s")
    table = []
    for seed in seeds:
        rep = camera_replicate(truth_run, seed, dark=dark, rig=rig, executor=executor,
                               photometry=photometry, systematics=systematics)
        for name, row in rep["rows"].items():
            table.append(dict(row, seed=seed, dark=dark, parameter=name, photometry=photometry,
                              z=(row["fitted"] - row["true"]) / row["stderr"],
                              z_total=(row["fitted"] - row["true"]) / row["total_stderr"]))
        d = rep["rows"][D_NAME]
        log(f"replicate {seed} ({photometry}, dark frame {'given' if dark else 'not given'}): "
            f"chi2/dof "
            f"{rep['chi2_dof']:.3f}, blur {rep['blur_mm']:.3f} mm, D {d['fitted']:.3f} +- "
            f"{d['stderr']:.3f} (total {d['total_stderr']:.3f}), {rep['n_solves']} solves, "
            f"fit {rep['fit_s']:.0f} s, with systematics {rep['wall_s']:.0f} s")
    return table, summarise_total(table)


def summarise_total(table) -> dict:
    """Shares within 1 and 2 sd (the fit's and the total), per parameter and over all, D's
    mean z (total) and error (%), and the thickness's mean error (mm); nan where the total
    sd was not computed (fits without systematics)."""
    out = {}
    for name in list(dict.fromkeys(r["parameter"] for r in table)) + ["all"]:
        sel = [r for r in table if name in ("all", r["parameter"])]
        z = np.array([r["z"] for r in sel])
        zt = np.array([r["z_total"] for r in sel])
        share = (lambda a, k: float(np.mean(np.abs(a) <= k))  # noqa: E731
                 if np.all(np.isfinite(a)) else np.nan)
        out[name] = {"n": int(z.size), "within1": share(z, 1), "within2": share(z, 2),
                     "within1_total": share(zt, 1), "within2_total": share(zt, 2),
                     "mean_z": float(np.mean(z)), "mean_z_total": float(np.mean(zt))}
    d = [r for r in table if r["parameter"] == D_NAME]
    h = [r for r in table if r["parameter"] == H_NAME]
    out["all"]["D_mean_z"] = float(np.mean([r["z_total"] for r in d])) if d else np.nan
    out["all"]["D_mean_z_statistical"] = float(np.mean([r["z"] for r in d])) if d else np.nan
    out["all"]["D_error_percent"] = (float(np.mean([100 * (r["fitted"] / r["true"] - 1)
                                                    for r in d])) if d else np.nan)
    out["all"]["D_max_error_percent"] = (float(np.max([abs(100 * (r["fitted"] / r["true"] - 1))
                                                       for r in d])) if d else np.nan)
    out["all"]["thickness_error_mm"] = (float(np.mean([r["fitted"] - r["true"] for r in h]))
                                        if h else np.nan)
    return out


def passed(summary) -> bool:
    """The summary against :data:`ACCEPT`."""
    a = summary["all"]
    return (a["within2_total"] >= ACCEPT["within2_total"]
            and abs(a["D_mean_z"]) <= ACCEPT["D_mean_z"]
            and a["D_max_error_percent"] <= ACCEPT["D_error_percent"]
            and abs(a["thickness_error_mm"]) <= ACCEPT["thickness_error_mm"])


def camera_coverage_check(n: int, log=None) -> tuple[float, str, bool, str]:
    """``n`` camera-realism replicates (dark frame given) against :data:`ACCEPT`: (share
    within 2 total sd, threshold text, passed, detail) for the validation table."""
    _, summary = camera_coverage_study(range(1, n + 1), log=log or (lambda _m: None))
    a = summary["all"]
    detail = (f"{n} camera-frame replicates (flicker, black level + dark frame, lamp, noisy "
              f"flat, 4:2:0 JPEG, a dropped frame), {a['n']} values: {a['within2_total']:.0%} "
              f"within 2 total sd, D mean z {a['D_mean_z']:+.2f}, D error "
              f"{a['D_error_percent']:+.2f} % (max {a['D_max_error_percent']:.2f} %), "
              f"thickness {a['thickness_error_mm']:+.3f} mm")
    threshold = (f">= {ACCEPT['within2_total']:.0%} within 2 total sd, |D mean z| <= "
                 f"{ACCEPT['D_mean_z']}, |D error| <= {ACCEPT['D_error_percent']} %, "
                 f"|h error| <= {ACCEPT['thickness_error_mm']} mm")
    return a["within2_total"], threshold, passed(summary), detail
