"""What each systematics variant changes: the builders shared by a fit's
(:mod:`.systematics`) and a study's (:mod:`.study_systematics`) refits.

Each builder takes the fitted model's piece (a record's Photometry, the Polish, the scene, the
diagram) and returns it changed as one variant asks, or a str saying why the variant does not
apply (the refit is then skipped with that note). The table of variants and what each tests
is :data:`mol_drum.inverse.systematics.VARIANTS`.
"""

from __future__ import annotations

import dataclasses

from ..analysis.diagram import Diagram
from ..numerics.grid import Grid
from .settings import Polish

__all__ = ["CAMERA", "FINER", "HALVES", "INNER_TIE", "camera_variant", "finer_polish",
           "inner_diffusion_scene", "half_diagram"]

#: One step finer: every cell count of the polish grid times this.
FINER = 1.5
#: The two subset variants: each half of the diagram (by x) alone.
HALVES = ("left-half", "right-half")
#: The variants that change a record's camera model (:func:`camera_variant`).
CAMERA = ("exposure", "blur-", "blur+", "illumination")
#: The inner layer's diffusion freed as one value (:func:`inner_diffusion_scene`).
INNER_TIE = {"diffusion.inner_radial": "diffusion.inner_axial"}


def camera_variant(name, ph, free, values, stderr, blur="photometry.blur_mm"):
    """The Photometry ``ph`` of a record under the camera variant ``name`` (one of
    :data:`CAMERA`), with its fitted ``values`` and ``stderr`` (the blur's under the name
    ``blur``); or why it does not apply (a str)."""
    if name == "exposure":
        if ph.affine != "fit":
            return "the row exposure needs affine='fit'"
        return dataclasses.replace(ph, exposure="uniform" if ph.exposure == "row" else "row")
    if name in ("blur-", "blur+"):
        if blur not in free:
            return "the blur is not fitted"
        b = values[blur] + (stderr[blur] if name == "blur+" else -stderr[blur])
        return dataclasses.replace(ph, blur_mm=max(b, 0.0))
    return dataclasses.replace(
        ph, illumination="uniform" if ph.illumination != "uniform" else "linear")


def finer_polish(p):
    """The Polish one step finer (x :data:`FINER` cells), or why not (a str)."""
    if p is None:
        return "the fit was not polished"
    g = p.grid
    return Polish(Grid(*(int(round(FINER * n)) for n in (g.nx, g.n_inner, g.n_surface))),
                  p.solver, p.steps)


def inner_diffusion_scene(scene, values):
    """``scene`` with D_x^i = D_r^i = 0.01 of the fitted D_x^s: the start of a free inner
    diffusion (the inner layer's is 0 in the paper's model)."""
    d = values.get("diffusion.surface_axial", scene.diffusion.surface_axial)
    return scene.replace(**{"diffusion.inner_axial": 0.01 * d,
                            "diffusion.inner_radial": 0.01 * d})


def half_diagram(d, name):
    """The diagram ``d`` with only its left or right half (by x) valid."""
    mid = 0.5 * (d.x_edges[0] + d.x_edges[-1])
    keep = d.x < mid if name == "left-half" else d.x >= mid
    return Diagram(d.x, d.t, d.values, kind=d.kind, sigma=d.sigma,
                   valid=d.valid & keep[None, :], inverted=d.inverted)
