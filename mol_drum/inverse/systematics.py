"""The systematic part of a fit's error bars: refits under the alternatives a careful
researcher would try (:meth:`mol_drum.inverse.result.FitResult.systematics`).

Each *variant* changes one modelling choice of the fit and refits from the fitted values
(so each refit is short): the camera model (row exposure on or off, the blur fixed at the
fitted value minus and plus its sd, uniform or linear illumination), the polish grid one
step finer (x 1.5 in every cell count), the inner layer's diffusion free, the pulse width
free, and each half of the diagram (by x) alone. The refits run in parallel over an
executor (:func:`mol_drum.batch.executor.map_ordered`; a failed refit is a note, not an
error). Per parameter the result holds the fit's sd, the systematic spread (the root mean
square of the variants' shifts from the fitted value, and the largest shift, naming its
variant) and ``total_stderr``, both in quadrature.

A half of the record has half the pixels: its shift carries statistical scatter of about
sqrt(sd_half^2 - sd^2) by itself, which is removed in quadrature before the shift enters
the spread (a split-half consistency test measures only what the halves disagree on beyond
their noise).

The variants are not independent draws from a distribution of models: the spread is a
fair scale of how much the fit's modelling choices matter, not a confidence interval
(docs/inverse.md, "Systematics").
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..analysis.diagram import Diagram
from ..batch.executor import map_ordered
from ..io.manifest import add_files
from ..io.tables import read_rows, write_rows
from ..numerics.grid import Grid
from .settings import Free, Polish

__all__ = ["Systematics", "VARIANTS", "variant_requests", "systematics", "read_systematics",
           "FILE", "FINER"]

#: The file :meth:`Systematics.save` writes into a fit folder.
FILE = "systematics.csv"
#: One step finer: every cell count of the polish grid times this.
FINER = 1.5

#: name -> what the variant tests (the order of the table and of the CSV's columns).
VARIANTS = {
    "exposure": "row exposure on/off: the flicker model (one exposure or a factor per row)",
    "blur-": "the blur fixed at the fitted value minus its sd",
    "blur+": "the blur fixed at the fitted value plus its sd",
    "illumination": "the flat field: uniform <-> linear offset and gain along x",
    "finer-polish": f"the polish grid one step finer (x {FINER:g} cells): its own bias",
    "inner-diffusion": "the inner layer's diffusion D_x^i = D_r^i free (not 0)",
    "pulse-width": "the initial pulses' width free",
    "left-half": "the left half of the diagram (by x) alone",
    "right-half": "the right half of the diagram (by x) alone",
}
HALVES = ("left-half", "right-half")


@dataclass(frozen=True)
class Systematics:
    """A fit's statistical and systematic error bars (see the module docstring).

    Attributes
    ----------
    values, stderr : dict name -> float
        The fit's values and its reported sd (statistics with the grid term).
    shifts : dict variant -> dict name -> float
        Each refit's value minus the fit's (nan: the parameter is not in that variant).
    systematic : dict name -> float
        Root mean square of the variants' shifts (halves with their noise removed).
    largest : dict name -> (variant, shift)
    total_stderr : dict name -> float
        sqrt(stderr^2 + systematic^2).
    notes : tuple of str
        Variants skipped (not applicable) or failed, and refits that did not converge.
    """

    values: dict
    stderr: dict
    shifts: dict
    systematic: dict
    largest: dict
    total_stderr: dict
    notes: tuple = field(default_factory=tuple)

    def summary(self) -> str:
        """A table: value, sd, systematic spread, total, and the largest shift."""
        width = max((len(n) for n in self.values), default=10)
        lines = [f"systematics: {len(self.shifts)} variant(s) refitted "
                 f"({', '.join(self.shifts) or 'none'})",
                 f"  {'parameter':<{width}}  {'value':>12}  {'sd':>9}  {'systematic':>10}  "
                 f"{'total':>9}  largest shift"]
        for n, v in self.values.items():
            which, big = self.largest.get(n, ("", math.nan))
            lines.append(f"  {n:<{width}}  {v:12.5g}  {self.stderr[n]:9.3g}  "
                         f"{self.systematic[n]:10.3g}  {self.total_stderr[n]:9.3g}  "
                         + (f"{big:+.3g} ({which})" if which else "-"))
        lines += [f"  note: {m}" for m in self.notes]
        return "\n".join(lines)

    def rows(self) -> list[dict]:
        """One dict per parameter: the CSV's lines."""
        out = []
        for n, v in self.values.items():
            which, big = self.largest.get(n, ("", math.nan))
            row = {"parameter": n, "value": v, "stderr": self.stderr[n],
                   "systematic": self.systematic[n], "total_stderr": self.total_stderr[n],
                   "largest_variant": which or None,
                   "largest_shift": None if not which else big}
            row.update({f"shift:{k}": _cell(s.get(n, math.nan))
                        for k, s in self.shifts.items()})
            out.append(row)
        return out

    def write_csv(self, path) -> Path:
        """Write the table at ``path`` (:meth:`rows`; read back by
        :func:`read_systematics`)."""
        fields = ["parameter", "value", "stderr", "systematic", "total_stderr",
                  "largest_variant", "largest_shift"] + [f"shift:{k}" for k in self.shifts]
        return write_rows(path, self.rows(), fields)

    def save(self, folder) -> list[Path]:
        """Write :data:`FILE` into the fit folder ``folder`` (never over a file mol_drum did
        not write: :func:`mol_drum.io.manifest.add_files`; the folder's manifest then lists
        it)."""
        return add_files(folder, {FILE: self.write_csv})


def _cell(v):
    return None if v is None or not math.isfinite(v) else float(v)


def read_systematics(path) -> Systematics:
    """The :class:`Systematics` of a ``systematics.csv`` (notes are not kept in it)."""
    rows = read_rows(path, text=("parameter", "largest_variant"))
    num = lambda v: math.nan if v is None else float(v)  # noqa: E731
    names = [r["parameter"] for r in rows]
    variants = [k[len("shift:"):] for k in (rows[0] if rows else {}) if k.startswith("shift:")]
    return Systematics(
        values={n: num(r["value"]) for n, r in zip(names, rows)},
        stderr={n: num(r["stderr"]) for n, r in zip(names, rows)},
        shifts={k: {n: num(r[f"shift:{k}"]) for n, r in zip(names, rows)} for k in variants},
        systematic={n: num(r["systematic"]) for n, r in zip(names, rows)},
        largest={n: (r["largest_variant"], num(r["largest_shift"]))
                 for n, r in zip(names, rows) if r["largest_variant"]},
        total_stderr={n: num(r["total_stderr"]) for n, r in zip(names, rows)})


def _base(res) -> dict:
    """The keywords of :func:`~mol_drum.inverse.fitting.fit` that repeat ``res`` from its
    fitted values (no thickness profile: the refit starts in the fit's basin); ``free``,
    ``tie`` and ``bounds`` apart, for the variants to change (:func:`refit_task` makes
    them one :class:`~mol_drum.inverse.settings.Free`)."""
    s = res.settings
    photometry = s.photometry
    if "photometry.blur_mm" in res.values:
        photometry = dataclasses.replace(photometry, blur_mm=res.values["photometry.blur_mm"])
    section = None
    if res.section_data is not None:
        cs_ph = s.section_photometry
        if "cross_section.blur_mm" in res.values:
            cs_ph = dataclasses.replace(cs_ph, blur_mm=res.values["cross_section.blur_mm"])
        section = (res.section_data, cs_ph)
    bounds = {n: tuple(b) for n, b in s.bounds.items() if n in s.free and None not in b
              and not n.startswith(("photometry.", "cross_section."))}
    return dict(diagram=res.data, scene=res.scene, free=tuple(s.free), tie=dict(s.tie),
                bounds=bounds, photometry=photometry, start="scene", grid=s.grid,
                solver=s.solver, polish=s.polish, cross_section=section,
                limits=dataclasses.replace(s.limits, basins=False))


def variant_requests(res, variants=None) -> tuple[dict, list[str]]:
    """({variant: fit keywords}, notes of the variants that do not apply to ``res``)."""
    from .._checks import require_choice

    names = list(VARIANTS) if variants is None else [require_choice("variants", v, VARIANTS)
                                                    for v in variants]
    base, out, notes = _base(res), {}, []
    for name in names:
        kw = _variant(res, name, dict(base))
        if isinstance(kw, str):
            notes.append(f"{name} skipped: {kw}")
        else:
            out[name] = kw
    return out, notes


def _variant(res, name, kw):
    """The fit keywords of one variant, or why it does not apply (a str)."""
    ph, free = kw["photometry"], tuple(kw["free"])
    if name == "exposure":
        if ph.affine != "fit":
            return "the row exposure needs affine='fit'"
        kw["photometry"] = dataclasses.replace(
            ph, exposure="uniform" if ph.exposure == "row" else "row")
    elif name in ("blur-", "blur+"):
        if "photometry.blur_mm" not in free:
            return "the blur is not fitted"
        sd = res.stderr["photometry.blur_mm"]
        b = res.values["photometry.blur_mm"] + (sd if name == "blur+" else -sd)
        kw["photometry"] = dataclasses.replace(ph, blur_mm=max(b, 0.0))
        kw["free"] = tuple(n for n in free if n != "photometry.blur_mm")
    elif name == "illumination":
        kw["photometry"] = dataclasses.replace(
            ph, illumination="uniform" if ph.illumination != "uniform" else "linear")
    elif name == "finer-polish":
        p = kw["polish"]
        if p is None:
            return "the fit was not polished"
        g = p.grid
        kw["polish"] = Polish(Grid(*(int(round(FINER * n)) for n in
                                     (g.nx, g.n_inner, g.n_surface))), p.solver, p.steps)
    elif name == "inner-diffusion":
        if "diffusion.inner_axial" in free:
            return "diffusion.inner_axial is already free"
        d = res.values.get("diffusion.surface_axial", res.scene.diffusion.surface_axial)
        kw["scene"] = res.scene.replace(**{"diffusion.inner_axial": 0.01 * d,
                                           "diffusion.inner_radial": 0.01 * d})
        kw["free"] = free + ("diffusion.inner_axial",)
        kw["tie"] = {**kw["tie"], "diffusion.inner_radial": "diffusion.inner_axial"}
    elif name == "pulse-width":
        if "initial.width" in free:
            return "initial.width is already free"
        kw["free"] = free + ("initial.width",)
    elif name in HALVES:
        d = kw["diagram"]
        mid = 0.5 * (d.x_edges[0] + d.x_edges[-1])
        keep = d.x < mid if name == "left-half" else d.x >= mid
        kw["diagram"] = Diagram(d.x, d.t, d.values, kind=d.kind, sigma=d.sigma,
                                valid=d.valid & keep[None, :], inverted=d.inverted)
    return kw


def refit_task(kw):
    """One refit (module level, so an executor can pickle it): ``fit(**kw)`` ->
    (values, stderr, converged, polish converged)."""
    from .fitting import fit

    kw = dict(kw)
    diagram = kw.pop("diagram")
    kw["free"] = Free(kw.pop("free"), tie=kw.pop("tie"), bounds=kw.pop("bounds"))
    with warnings.catch_warnings():     # a half's masked columns in the residual diagnosis
        warnings.filterwarnings("ignore", "Mean of empty slice", RuntimeWarning)
        res = fit(diagram, **kw)
    check = res.diagnostics.get("check") or {}
    return (dict(res.values), dict(res.stderr), bool(res.converged),
            bool(check.get("converged", True)))


def systematics(res, variants=None, executor=None, progress=None) -> Systematics:
    """Refit ``res`` under each variant (default all of :data:`VARIANTS`) over
    ``executor`` (None: serially) and collect the spread (module docstring).

    Raises
    ------
    ValueError
        A variant name not in :data:`VARIANTS`.
    """
    requests, notes = variant_requests(res, variants)
    outcomes = map_ordered(refit_task, list(requests.values()), executor, progress=progress)
    shifts = {}
    for name, o in zip(requests, outcomes):
        if not o.ok:
            notes.append(f"{name} failed: {o.error}")
            continue
        values, stderr, converged, polished = o.value
        if not (converged and polished):
            notes.append(f"{name}: the refit did not converge"
                         + ("" if polished else " (its polish)"))
        shifts[name] = {}
        for n, v in res.values.items():
            s = values.get(n, math.nan) - v
            if name in HALVES and n in stderr:      # the half's own noise, in quadrature
                noise2 = max(stderr[n] ** 2 - res.stderr[n] ** 2, 0.0)
                s = math.copysign(math.sqrt(max(s * s - noise2, 0.0)), s)
            shifts[name][n] = s
    return collect(res.values, res.stderr, shifts, notes)


def collect(values, stderr, shifts, notes=()) -> Systematics:
    """The :class:`Systematics` of the variants' ``shifts`` around ``values``."""
    systematic, largest, total = {}, {}, {}
    for n in values:
        got = {k: s[n] for k, s in shifts.items() if math.isfinite(s.get(n, math.nan))}
        spread = float(np.sqrt(np.mean(np.square(list(got.values()))))) if got else 0.0
        systematic[n] = spread
        if got:
            k = max(got, key=lambda key: abs(got[key]))
            largest[n] = (k, float(got[k]))
        total[n] = float(math.hypot(stderr[n], spread))
    return Systematics(dict(values), dict(stderr), {k: dict(s) for k, s in shifts.items()},
                       systematic, largest, total, tuple(notes))
