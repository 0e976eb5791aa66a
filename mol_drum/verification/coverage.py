"""Do the fit's error bars cover the truth? Replicate experiments through a camera file.

Each replicate is the recovery scene (:data:`~mol_drum.verification.inverse_recovery.TRUTH`)
as a camera *file* would hold it, made by a code path of its own (not the fit's camera of
:mod:`mol_drum.inverse.photometry` nor :func:`mol_drum.inverse.camera_diagram`):

1. the truth is solved with the package defaults (600 x (28 + 21), rational3), a grid and
   scheme the fit never uses;
2. the surface phi is sampled at 8 points per mm (``numpy.interp``), blurred with
   ``scipy.ndimage.gaussian_filter1d`` (sd 1.5 mm, reflected at the walls) and picked at
   the 345 pixel centres; I = 0.15 + 0.70 phi;
3. the noise is white on a lattice 1/1.37 as fine in both directions and up-sampled to the
   pixels with Pillow's bicubic resampling (so neighbouring pixels share it, as in a
   resampled figure), scaled to 5 % of the contrast per pixel;
4. the image is written as an 8-bit JPEG (quality 90) by Pillow and read back.

The fit (its defaults, blur known) then reports values and standard errors; the share of
parameters within 1 and 2 sd of the truth is the coverage (68 % and 95 % for a right error
model). The fits' independent-pixel sds (the standard errors before the correlation
correction) are kept too, to show what the correction does.
"""

from __future__ import annotations

import io
import time

import numpy as np

from ..analysis.diagram import Diagram
from ..inverse import Photometry, fit
from ..model import paths
from ..model.scene import Scene
from ..run.solve import solve
from .inverse_recovery import TRUTH

__all__ = ["camera_file_diagram", "replicate", "coverage_study", "coverage_check",
           "summarise", "UPSAMPLE", "NOISE", "ACCEPT_1SD", "ACCEPT_2SD"]

#: Up-sampling factor of the noise lattice to the pixels (both directions).
UPSAMPLE = 1.37
#: Noise sd per pixel (5 % of the 0.70 contrast).
NOISE = 0.035


def camera_file_diagram(result, seed: int, *, blur_mm: float = 1.5, offset: float = 0.15,
                        gain: float = 0.70, noise: float = NOISE, upsample: float = UPSAMPLE,
                        quality: int = 90) -> Diagram:
    """The diagram of ``result`` as a JPEG camera file would hold it (module docstring)."""
    from PIL import Image
    from scipy.ndimage import gaussian_filter1d

    L = result.scene.geometry.length
    n_x, t = int(round(L)), result.diagram_times
    fine = (np.arange(8 * n_x) + 0.5) / 8.0
    phi = np.stack([np.interp(fine, result.x, row) for row in result.diagram])
    phi = gaussian_filter1d(phi, blur_mm * 8.0, axis=1, mode="reflect")
    x = (np.arange(n_x) + 0.5) * (L / n_x)
    clean = offset + gain * phi[:, 3::8][:, :n_x] * 0.5 + gain * phi[:, 4::8][:, :n_x] * 0.5
    rng = np.random.default_rng(seed)
    small = (max(int(round(n_x / upsample)), 2), max(int(round(t.size / upsample)), 2))
    white = rng.standard_normal((small[1], small[0])).astype(np.float32)
    up = np.asarray(Image.fromarray(white, mode="F").resize((n_x, t.size),
                                                            Image.Resampling.BICUBIC))
    up = up / up.std() * noise
    img = np.clip(np.round((clean + up) * 255.0), 0, 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(img, mode="L").save(buf, format="JPEG", quality=quality)
    back = np.asarray(Image.open(io.BytesIO(buf.getvalue())).convert("L"), float) / 255.0
    return Diagram(x, t, back, kind="intensity")


def replicate(truth_run, seed: int, executor=None) -> dict:
    """One replicate: per free parameter (true, fitted, sd, independent-pixel sd)."""
    data = camera_file_diagram(truth_run, seed)
    res = fit(data, Scene.paper(), photometry=Photometry(blur_mm=1.5), executor=executor)
    em = res.diagnostics["error_model"]
    rows = {}
    for n in res.settings.free:
        stat = em["stderr_statistical"][n]
        naive = stat / np.sqrt(max(em["variance_inflation"][n], 1e-300))
        rows[n] = {"true": float(paths.get(TRUTH, n)), "fitted": res.values[n],
                   "stderr": res.stderr[n], "stderr_independent": float(naive)}
    return {"rows": rows, "chi2_dof": res.chi2_dof, "n_solves": res.n_solves,
            "wall_s": res.wall_s, "warnings": res.warnings,
            "rho": em["pixel_correlation"]["photometry"]}


def coverage_study(n: int, executor=None, log=print):
    """``n`` replicates (seeds 1..n); returns (per-replicate rows, coverage per parameter)."""
    start = time.perf_counter()
    truth_run = solve(TRUTH)
    log(f"truth solved with the defaults in {time.perf_counter() - start:.1f} s")
    table = []
    for seed in range(1, n + 1):
        rep = replicate(truth_run, seed, executor)
        for name, row in rep["rows"].items():
            z = (row["fitted"] - row["true"]) / row["stderr"]
            z0 = (row["fitted"] - row["true"]) / row["stderr_independent"]
            table.append(dict(row, seed=seed, parameter=name, z=z, z_independent=z0))
        log(f"replicate {seed}: chi2/dof {rep['chi2_dof']:.3f}, lag-1 rho "
            f"{rep['rho']['rho_first']:.2f} (t) {rep['rho']['rho_second']:.2f} (x), "
            f"{rep['n_solves']} solves, {rep['wall_s']:.1f} s")
    return table, summarise(table)


def summarise(table) -> dict:
    """Coverage at 1 and 2 sd per parameter and over all (with and without the correction)."""
    out = {}
    names = list(dict.fromkeys(r["parameter"] for r in table)) + ["all"]
    for name in names:
        zs = np.array([r["z"] for r in table if name in ("all", r["parameter"])])
        z0 = np.array([r["z_independent"] for r in table if name in ("all", r["parameter"])])
        out[name] = {"n": int(zs.size), "within1": float(np.mean(np.abs(zs) <= 1)),
                     "within2": float(np.mean(np.abs(zs) <= 2)),
                     "within1_independent": float(np.mean(np.abs(z0) <= 1)),
                     "within2_independent": float(np.mean(np.abs(z0) <= 2))}
    return out


#: Acceptance of the coverage: within 1 sd, within 2 sd (shares of parameters).
ACCEPT_1SD, ACCEPT_2SD = (0.60, 0.76), 0.90


def coverage_check(n: int, log=None) -> tuple[float, str, bool, str]:
    """The coverage of ``n`` replicates against :data:`ACCEPT_1SD` and :data:`ACCEPT_2SD`:
    (share within 1 sd, threshold text, passed, detail) for the validation table."""
    _, summary = coverage_study(n, log=log or (lambda _m: None))
    a = summary["all"]
    passed = ACCEPT_1SD[0] <= a["within1"] <= ACCEPT_1SD[1] and a["within2"] >= ACCEPT_2SD
    detail = (f"{n} JPEG camera-file replicates, {a['n']} values: {a['within1']:.0%} within "
              f"1 sd, {a['within2']:.0%} within 2 sd (independent-pixel sds: "
              f"{a['within1_independent']:.0%}, {a['within2_independent']:.0%})")
    threshold = (f"{ACCEPT_1SD[0]:.0%}-{ACCEPT_1SD[1]:.0%} within 1 sd, >= "
                 f"{ACCEPT_2SD:.0%} within 2")
    return a["within1"], threshold, passed, detail
