"""The benchmark's reference solution and the errors of a run against it.

Errors (:mod:`mol_drum.analysis.metrics`, both relative and dimensionless):

- diagram error: relative L2 over all rows of the surface diagram, the reference averaged by
  overlap length onto the run's x-cells;
- field error: relative volume-weighted L2 of the final cross-section, both averaged
  conservatively onto a common observation grid of :data:`OBSERVATION_BIN_MM` bins whose
  r-edges include r_b.
"""

from __future__ import annotations

import datetime
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ...analysis import metrics
from ...model.scene import Scene
from ...numerics.schemes import SCHEMES
from .candidates import Candidate, ladder_grid
from .measure import machine_info, peak_rss_mb, run_candidate

__all__ = ["make_reference", "project_reference", "reference_change", "save_reference",
           "load_reference", "errors", "score", "score_rows", "reference_scheme",
           "short_meta", "REFERENCE_DIAGRAM_CELL_MM", "OBSERVATION_BIN_MM"]

#: Reference diagrams are stored averaged onto cells of this width (mm); 0.25 mm cells hold
#: every ladder grid up to nx = 1380 as unions.
REFERENCE_DIAGRAM_CELL_MM = 0.25
#: Observation bins of the cross-section error (mm).
OBSERVATION_BIN_MM = 1.0
#: Preferred reference schemes, most accurate first.
REFERENCE_SCHEMES = ("vanleer", "kappa", "upwind")


def reference_scheme(requested: str | None = None) -> str:
    """``requested``, or the first of :data:`REFERENCE_SCHEMES` that mol_drum has."""
    return requested or next(s for s in REFERENCE_SCHEMES if s in SCHEMES)


def project_reference(result, r_edges, x_edges, scene: Scene,
                      cell_mm: float = REFERENCE_DIAGRAM_CELL_MM) -> dict:
    """What the reference file keeps of a fine run: the diagram averaged onto ``cell_mm``
    cells (float32) and the final field averaged onto the observation grid."""
    g = scene.geometry
    n_cells = max(1, int(round(g.length / cell_mm)))
    dx_edges = np.linspace(0.0, g.length, n_cells + 1)
    if n_cells >= x_edges.size - 1:          # the run is no finer than the storage cells
        dx_edges = np.asarray(x_edges, float)
    diagram = metrics.average_1d(result.diagram, x_edges, dx_edges)
    obs_r, obs_x = metrics.observation_edges(g.r_inner, g.r_boundary, g.r_outer, g.length,
                                             OBSERVATION_BIN_MM)
    field_obs = metrics.average_2d(result.final, r_edges, x_edges, obs_r, obs_x)
    return {"diagram": diagram.astype(np.float32), "diagram_x_edges": dx_edges,
            "diagram_times": np.asarray(result.diagram_times, float),
            "field_obs": field_obs, "obs_r_edges": obs_r, "obs_x_edges": obs_x}


def make_reference(scene: Scene, level: int, scheme: str, integrator: str = "cvode",
                   rtol: float = 1e-6, atol: float = 1e-9, verify: bool = True) -> dict:
    """Solve the reference on ladder ``level`` and, with ``verify``, on ``level - 1``.

    Returns the reference arrays (see :func:`project_reference`) and ``meta``, a dict of how
    it was made, with ``change_diagram`` and ``change_field``: the errors of the one-level
    coarser run against it (its change under one refinement).
    """
    def one(lv):
        cand = Candidate("mol", scheme, integrator, ladder_grid(lv), rtol, atol)
        return (cand, *run_candidate(cand, scene))

    coarse = one(level - 1) if verify else None
    cand, res, wall, r_e, x_e = one(level)
    ref = project_reference(res, r_e, x_e, scene)
    from ... import __version__
    phi_min, phi_max = res.phi_range
    meta = {"grid": asdict(cand.grid), "n": cand.grid.n, "level": level, "scheme": scheme,
            "integrator": integrator, "method": repr(res.solver), "rtol": rtol, "atol": atol,
            "wall_s": wall, "steps": res.stats.get("steps"), "nfev": res.stats.get("nfev"),
            "peak_rss_mb": peak_rss_mb(), "phi_min": phi_min, "phi_max": phi_max,
            "mass_drift": float(res.mass_drift),
            "date": datetime.datetime.now().isoformat(timespec="seconds"),
            "mol_drum_version": __version__, "machine": machine_info(),
            "scene": "Scene.paper()", "duration_h": scene.duration,
            "diagram_cell_mm": float(np.diff(ref["diagram_x_edges"]).max()),
            "observation_bin_mm": OBSERVATION_BIN_MM}
    if coarse is not None:
        c_cand, c_res, c_wall, c_r, c_x = coarse
        s = score(c_res, c_r, c_x, ref)
        meta.update(verify_grid=asdict(c_cand.grid), verify_n=c_cand.grid.n,
                    verify_wall_s=c_wall, change_diagram=s["diagram_error"],
                    change_field=s["field_error"])
    ref["meta"] = meta
    return ref


def reference_change(coarse: dict, fine: dict) -> dict:
    """The change of a reference under one refinement, from two stored references.

    The coarse run's stored diagram must sit on its own cells (it does when the run is no
    finer than the storage cells) and both fields on the same observation grid.
    """
    e = errors(coarse["diagram"], coarse["field_obs"], coarse["obs_r_edges"],
               coarse["diagram_x_edges"], fine, field_x_edges=coarse["obs_x_edges"])
    cm = coarse["meta"]
    return {"verify_grid": cm["grid"], "verify_n": cm["n"], "verify_wall_s": cm["wall_s"],
            "verify_scheme": cm["scheme"], "verify_rtol": cm["rtol"],
            "change_diagram": e["diagram_error"], "change_field": e["field_error"]}


def save_reference(ref: dict, path: Path) -> None:
    """Write the reference as a compressed npz (metadata as a JSON string)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k: v for k, v in ref.items() if k != "meta"}
    np.savez_compressed(path, meta=json.dumps(ref["meta"]), **arrays)


def load_reference(path) -> dict:
    """Read a reference written by :func:`save_reference`."""
    with np.load(path) as f:
        ref = {k: f[k] for k in f.files if k != "meta"}
        ref["meta"] = json.loads(str(f["meta"]))
    ref["diagram"] = ref["diagram"].astype(float)
    return ref


def errors(diagram, final, r_edges, x_edges, ref: dict, field_x_edges=None) -> dict:
    """``diagram_error`` and ``field_error`` of a run's diagram and final field against
    ``ref``; the cells of the run are given by its edges (mm; ``field_x_edges`` when the
    field sits on other x-cells than the diagram)."""
    fx = x_edges if field_x_edges is None else field_x_edges
    return {"diagram_error": metrics.diagram_error(diagram, x_edges, ref["diagram"],
                                                   ref["diagram_x_edges"]),
            "field_error": metrics.field_error(final, r_edges, fx, ref["field_obs"],
                                               ref["obs_r_edges"], ref["obs_x_edges"])}


def score(result, r_edges, x_edges, ref: dict) -> dict:
    """Errors of a result against the reference, and its range of phi.

    Returns
    -------
    dict
        ``diagram_error``, ``field_error`` (relative, dimensionless), ``phi_min``, ``phi_max``
        (:attr:`mol_drum.Result.phi_range`), ``mass_drift``.
    """
    phi_min, phi_max = result.phi_range
    return {**errors(result.diagram, result.final, r_edges, x_edges, ref),
            "phi_min": phi_min, "phi_max": phi_max, "mass_drift": float(result.mass_drift)}


def score_rows(rows, raw_dir: Path, ref: dict) -> None:
    """Fill ``diagram_error`` and ``field_error`` of every run with raw outputs (in place)."""
    for r in rows:
        if r.get("status") != "ok" or not r.get("raw"):
            continue
        with np.load(Path(raw_dir) / r["raw"]) as f:
            r.update(errors(f["diagram"], f["final"], f["r_edges"], f["x_edges"], ref))


def short_meta(meta: dict) -> dict:
    """The few entries of a reference's ``meta`` worth a log line."""
    g = meta.get("grid", {})
    out = {"grid": f"{g.get('nx')}x({g.get('n_inner')}+{g.get('n_surface')})",
           "scheme": meta.get("scheme"), "integrator": meta.get("integrator"),
           "rtol": meta.get("rtol"), "wall_s": round(meta.get("wall_s", float("nan")), 1)}
    for k in ("change_diagram", "change_field"):
        if k in meta:
            out[k] = round(meta[k], 5)
    return out
