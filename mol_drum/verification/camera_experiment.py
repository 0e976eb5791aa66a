"""A test experiment for the camera side: frames, a cut cross-section photo and a journal figure.

The truth is a scene that is not the paper default (thickness 3.2 mm, A = (21, 5.5, 3.3, 1.2)
mm/h, D = 30 mm^2/h), solved on a fine grid (460 x (20 + 16) cells) with ``vanleer``, not the
default scheme. It is then photographed by code that shares nothing with the reading side:

* **frames** (one every 30 s): RGB pictures of red beads on white, 720 x 100 pixels, the drum
  on columns 15..705 (0.5 mm a pixel) and rows 20..80; the wall concentration is interpolated
  linearly onto the pixel columns (:class:`mol_drum.analysis.observe.Camera` without blur:
  the forward map, which the reading side never uses), mixed as colour, lit by a lamp that
  is 6 % dimmer at the ends and flickers +-8 % from frame to frame, with grain noise (sd 0.03
  per pixel and channel), a Gaussian blur of 1.2 pixels and JPEG (quality 85); a white card of
  reflectance 0.95 sits at rows 84..96, columns 2..12; a flat-field frame (a white sheet
  over the drum under the same lamp) is ``flat.jpg``;
* **the cross-section photo** at the end: phi(r, x) looked up cell by cell at the pixel
  centres, 690 x 112 pixels (0.5 mm along x, 20 mm of depth stretched 2.8x), outer wall at the
  top, the same colours, grain noise 0.03, JPEG 90;
* **a journal figure**: the wall concentration drawn by matplotlib (``gray_r``, axes, ticks,
  labels, colour bar), 3.4 x 3 in at 200 dpi, JPEG 90.

The inner pulses' true positions come from integrating dx/dt = v_x^i(x) (Eqs. 3, 5, written
out here) from the initial centres with RK4: the inner layer has no diffusion, so its
stripes move as material lines.

``python -m mol_drum.verification.camera_experiment OUTDIR [--hours 5]`` writes the
experiment, runs ``python -m mol_drum analyse`` on the frames, the photo and the figure, and
prints the recovery table (docs/camera.md).
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from ..analysis.observe import Camera

__all__ = ["truth_scene", "solve_truth", "write_experiment", "recovery", "main",
           "FRAME_COLS", "FRAME_ROWS", "CARD", "PIXEL_MM"]

PIXEL_MM = 0.5
FRAME_SHAPE = (100, 720)
FRAME_COLS = (15, 705)          # the drum, 690 pixels = 345 mm
FRAME_ROWS = (20, 80)           # the drum's surface in the picture
BAND = (25, 75)                 # the rows the analysis averages
CARD = (84, 96, 2, 12)          # the white card
RED = np.array([0.72, 0.14, 0.13])
WHITE = np.array([0.93, 0.92, 0.89])
THICKNESS = 3.2
A_TRUE = (21.0, 5.5, 3.3, 1.2)


def truth_scene(duration: float = 5.0):
    """The scene of the experiment (not the paper default), snapshots at 1.5 h and the end."""
    from ..model.params import SurfaceFlow
    from ..model.scene import Scene

    s = Scene.paper()
    return dataclasses.replace(
        s, geometry=dataclasses.replace(s.geometry, surface_thickness=THICKNESS),
        flow=SurfaceFlow(A=A_TRUE, B=(0.0,)), duration=duration,
        observe=dataclasses.replace(s.observe, snapshots=tuple(sorted({1.5, duration}))))


def solve_truth(duration: float = 5.0):
    """The truth: :func:`truth_scene` on 460 x (20 + 16) cells with ``vanleer``."""
    from ..numerics.grid import Grid
    from ..run.solve import solve

    return solve(truth_scene(duration), Grid(460, 20, 16), scheme="vanleer")


def _v_surface(x, length=345.0):
    xt = np.asarray(x) / length - 0.5
    return sum(a * np.sin(2 * (k + 1) * np.pi * xt) for k, a in enumerate(A_TRUE))


def inner_positions(t_h: float, r_i=20.0, r_s=40.0, length=345.0, n_steps=4000):
    """The inner pulses' centres (mm) at ``t_h`` (h): RK4 of dx/dt = v_x^i, Eq. (5)."""
    rb = r_s - THICKNESS
    ratio = -(r_s**2 - rb**2) / (rb**2 - r_i**2)
    x = np.arange(1, 8) * length / 8
    dt = t_h / n_steps

    def f(c):
        return ratio * _v_surface(c, length)
    for _ in range(n_steps):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def _colour(phi):
    return phi[..., None] * RED + (1 - phi[..., None]) * WHITE


def _jpeg(path, rgb, quality):
    from PIL import Image

    Image.fromarray(np.round(255 * np.clip(rgb, 0, 1)).astype(np.uint8)).save(
        path, quality=quality)


def write_experiment(result, folder, hours: float, seed: int = 11) -> dict:
    """Write frames/, section.jpg, figure.jpg and truth.npz for the first ``hours`` of
    ``result`` into ``folder``; returns the truth."""
    from scipy.ndimage import gaussian_filter

    folder = Path(folder)
    (folder / "frames").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    rows = result.diagram_times <= hours + 1e-9
    t = result.diagram_times[rows]
    px = (np.arange(FRAME_COLS[1] - FRAME_COLS[0]) + 0.5) * PIXEL_MM
    walls = (float(result.x_faces[0]), float(result.x_faces[-1]))
    wall = Camera(result.x, result.diagram_times, px, t, walls, 0.0).seen(result.diagram)
    xs = np.arange(FRAME_SHAPE[1])
    lamp = 1 - 0.06 * ((xs - FRAME_SHAPE[1] / 2) / (FRAME_SHAPE[1] / 2)) ** 2
    flicker = 1 + 0.08 * np.sin(np.arange(t.size) * 2.3) * rng.uniform(0.5, 1, t.size)
    for i in range(t.size):
        scene = np.tile(np.array([0.35, 0.33, 0.30]), (*FRAME_SHAPE, 1))      # the stand
        scene[FRAME_ROWS[0]:FRAME_ROWS[1], FRAME_COLS[0]:FRAME_COLS[1]] = _colour(wall[i])[None]
        scene[CARD[0]:CARD[1], CARD[2]:CARD[3]] = 0.95
        img = scene * (lamp[None, :, None] * flicker[i])
        img = img + 0.03 * rng.standard_normal(img.shape)
        img = gaussian_filter(img, (1.2, 1.2, 0))
        _jpeg(folder / "frames" / f"frame_{i}.jpg", img, 85)
    flat = np.tile(np.array([0.35, 0.33, 0.30]), (*FRAME_SHAPE, 1))
    flat[FRAME_ROWS[0]:FRAME_ROWS[1], FRAME_COLS[0]:FRAME_COLS[1]] = 0.9       # white sheet
    flat[CARD[0]:CARD[1], CARD[2]:CARD[3]] = 0.95
    flat = gaussian_filter(flat * lamp[None, :, None] + 0.005 * rng.standard_normal(
        flat.shape), (1.2, 1.2, 0))
    _jpeg(folder / "flat.jpg", flat, 95)
    snap = result.snapshots[min(result.snapshots, key=lambda s: abs(s - hours))]
    n_r = int(round(20.0 * 2.8 / PIXEL_MM))
    r_px = 40.0 - (np.arange(n_r) + 0.5) * 20.0 / n_r                       # top = outer
    ir = np.clip(np.searchsorted(result.r_faces, r_px) - 1, 0, result.r.size - 1)
    ix = np.clip(np.searchsorted(result.x_faces, px) - 1, 0, result.x.size - 1)
    section = _colour(snap[np.ix_(ir, ix)]) + 0.03 * rng.standard_normal((n_r, px.size, 3))
    _jpeg(folder / "section.jpg", section, 90)
    _journal_figure(folder / "figure.jpg", wall, hours)
    truth = {"t_h": t, "x_mm": px, "wall": wall, "hours": hours, "thickness_mm": THICKNESS,
             "A": np.array(A_TRUE), "inner_mm": inner_positions(hours)}
    np.savez(folder / "truth.npz", **truth)
    return truth


def _journal_figure(path, wall, hours):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.4, 3.0), layout="constrained")
    ax = fig.add_subplot()
    m = ax.imshow(wall, cmap="gray_r", vmin=0, vmax=1, aspect="auto",
                  extent=(0, 345, hours, 0), interpolation="nearest")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("t (h)")
    fig.colorbar(m, ax=ax, label=r"$\phi$")
    fig.savefig(path, dpi=200, pil_kwargs={"quality": 90})


def analyse_args(folder, source: str, hours: float, out) -> list:
    """The ``python -m mol_drum analyse`` arguments of the experiment in ``folder``."""
    folder = Path(folder)
    common = ["--section", str(folder / "section.jpg"), "--section-x-mm", "0,345",
              "--section-r-mm", "40,20", "--section-invert", "--section-channel", "green",
              "--out", str(out), "--quiet"]
    if source == "frames":
        return [str(folder / "frames"), "--x-mm", "0,345",
                "--cols", ",".join(map(str, FRAME_COLS)), "--rows", ",".join(map(str, BAND)),
                "--every-h", repr(1 / 120), "--exposure", ",".join(map(str, CARD)),
                "--flat", str(folder / "flat.jpg"),
                "--channel", "green", "--invert", *common]
    n_t = int(round(hours * 120)) + 1
    return [str(folder / "figure.jpg"), "--figure", "--x-mm", "0,345",
            "--t-h", f"0,{hours!r}", "--invert", "--rebin", f"{n_t},{690}", *common]


def recovery(report, truth) -> dict:
    """Recovered against true numbers for one report folder."""
    from ..analysis.diagram import Diagram

    est = json.loads((Path(report) / "estimates.json").read_text(encoding="utf-8"))
    d = Diagram.from_csv(Path(report) / "diagram.csv", kind="intensity")
    ref = Camera(truth["x_mm"], truth["t_h"], d.x, d.t, (0.0, 345.0), 0.0).seen(truth["wall"])
    ok = d.valid
    corr = float(np.corrcoef(d.values[ok], ref[ok])[0, 1])
    inner = np.array(est.get("inner_pulses_mm") or [])
    true_inner = truth["inner_mm"]
    inner_err = (float(np.max([np.min(np.abs(inner - c)) for c in true_inner]))
                 if inner.size else float("nan"))
    sec = est["thickness_mm"].get("cross_section") or {}
    vel = est["thickness_mm"].get("velocity_ratio") or {}
    A = np.array(est["surface_flow"]["A"])
    return {"correlation": corr, "thickness_section": sec.get("value"),
            "thickness_section_stderr": sec.get("stderr"),
            "thickness_velocity": vel.get("value"), "thickness_velocity_stderr":
            vel.get("stderr"), "inner_max_error_mm": inner_err, "n_inner": int(inner.size),
            "A": A.tolist(), "A_rel_error": (A / truth["A"] - 1).tolist(),
            "D_naive": est["diffusivity_mm2_per_h"]["naive"],
            "D_corrected": est["diffusivity_mm2_per_h"]["corrected"]}


def main(argv=None) -> int:
    """Write the experiment into OUTDIR, analyse it, print the recovery (JSON)."""
    import argparse

    from ..analysis.cli import main as cli

    p = argparse.ArgumentParser(prog="python -m mol_drum.verification.camera_experiment")
    p.add_argument("outdir")
    p.add_argument("--hours", type=float, action="append")
    args = p.parse_args(argv)
    hours = args.hours or [5.0, 1.5]
    result = solve_truth(max(hours))
    table = {}
    for h in hours:
        folder = Path(args.outdir) / f"{h:g}h"
        truth = write_experiment(result, folder, h)
        for source in ("frames", "figure"):
            out = folder / f"report_{source}"
            status = cli(analyse_args(folder, source, h, out))
            if status:
                return status
            table[f"{h:g} h {source}"] = recovery(out, truth)
    print(json.dumps(table, indent=2))
    (Path(args.outdir) / "recovery.json").write_text(json.dumps(table, indent=2) + "\n",
                                                     encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
