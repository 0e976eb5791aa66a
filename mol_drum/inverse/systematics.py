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

A model variant with fewer fitted values than the fit (the row exposure off, a uniform flat
field: :data:`JUDGED`) is the fit's model with some values fixed: the data judge it by
the likelihood ratio, Lambda = (chi^2_variant - chi^2_fit) / T with T = chi^2/dof times the
fit's pixel-correlation factor kappa (the posterior's temperature, :mod:`.posterior`), which
is chi^2 with k degrees of freedom (k the values the variant fixes) where the variant holds.
A variant rejected at p < :data:`REJECT_P` is a model the data rule out, not a plausible
alternative: its shifts are left out of the spread, with a note (on camera frames whose lamp
flickers 1.5 %, the row exposure off moved D by +4.1 %, 9.5 sd, and made D's total sd 3.4x
its statistical one). The blur fixed at -/+ its sd is not judged: it probes the fit's own
uncertainty, not another model, and where a fixed pattern dominates the blur's sd (on those
frames its sd was about 6x its white-noise curvature) the ratio at +-1 sd is about 40 for a
blur that is right. The halves (other data) and the finer polish (another grid, not a nested
model) are not judged either, nor a study's refits (its chi^2 is not kept).

A study (:meth:`mol_drum.inverse.study_result.StudyResult.systematics`,
:mod:`.study_systematics`) is refitted under the same variants through
:func:`refit_variants`, with each record left out in place of (beside) the halves.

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

from ..batch.executor import map_ordered
from ..io.manifest import add_files
from ..io.tables import read_rows, write_rows
from .settings import Free
from .variants import (
    CAMERA,
    FINER,
    HALVES,
    INNER_TIE,
    camera_variant,
    finer_polish,
    half_diagram,
    inner_diffusion_scene,
)

__all__ = ["Systematics", "VARIANTS", "variant_requests", "systematics", "read_systematics",
           "refit_variants", "refit_with", "requests_of", "scene_bounds", "FILE",
           "SUBSET_MAX_WIDENING", "REJECT_P", "JUDGED", "fit_chi2"]

#: The file :meth:`Systematics.save` writes into a fit folder.
FILE = "systematics.csv"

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

#: A subset refit (a half of the record) whose sd of a parameter exceeds this multiple of
#: the fit's does not determine that parameter, and its shift is left out of the spread.
#: Half the pixels widen a determined parameter's sd about 1.4 times (1.1-1.6 measured for
#: D and the thickness on a camera record); the flow harmonics on one half of the drum came
#: out 70-13,000 times wider (A_1 718 +- 177 mm/h for a fitted 21.0 +- 0.02), a shift that made
#: their total sd cover anything (A_1: 228 mm/h).
SUBSET_MAX_WIDENING = 10.0

#: A nested variant whose likelihood ratio has a p-value below this is rejected by the data
#: (module docstring); 1e-3: a right variant is rejected once in 1,000 refits.
REJECT_P = 1e-3
#: The variants the likelihood ratio judges: other models, nested in the fit's.
JUDGED = ("exposure", "illumination")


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
    return dict(diagram=res.data, scene=res.scene, free=tuple(s.free), tie=dict(s.tie),
                bounds=scene_bounds(s), photometry=photometry, start="scene", grid=s.grid,
                solver=s.solver, polish=s.polish, cross_section=section,
                limits=dataclasses.replace(s.limits, basins=False))


def scene_bounds(settings) -> dict:
    """The finite bounds of a fit's free scene parameters (its ``FitSettings``), as
    ``fit(bounds=)`` takes them."""
    return {n: tuple(b) for n, b in settings.bounds.items() if n in settings.free
            and None not in b and not n.startswith(("photometry.", "cross_section."))}


def variant_requests(res, variants=None) -> tuple[dict, list[str]]:
    """({variant: fit keywords}, notes of the variants that do not apply to ``res``)."""
    from .._checks import require_choice

    names = list(VARIANTS) if variants is None else [require_choice("variants", v, VARIANTS)
                                                    for v in variants]
    base = _base(res)
    return requests_of(names, lambda name: _variant(res, name, dict(base)))


def requests_of(names, make) -> tuple[dict, list[str]]:
    """({variant: keywords}, notes) of ``make(name)`` for each of ``names``; a str that
    ``make`` returns says why the variant does not apply (a fit's and a study's variants)."""
    out, notes = {}, []
    for name in names:
        kw = make(name)
        if isinstance(kw, str):
            notes.append(f"{name} skipped: {kw}")
        else:
            out[name] = kw
    return out, notes


def _variant(res, name, kw):
    """The fit keywords of one variant, or why it does not apply (a str)."""
    free = tuple(kw["free"])
    if name in CAMERA:
        ph = camera_variant(name, kw["photometry"], free, res.values, res.stderr)
        if isinstance(ph, str):
            return ph
        kw["photometry"] = ph
        if name in ("blur-", "blur+"):
            kw["free"] = tuple(n for n in free if n != "photometry.blur_mm")
    elif name == "finer-polish":
        kw["polish"] = finer_polish(kw["polish"])
        if isinstance(kw["polish"], str):
            return kw["polish"]
    elif name == "inner-diffusion":
        if "diffusion.inner_axial" in free:
            return "diffusion.inner_axial is already free"
        kw["scene"] = inner_diffusion_scene(res.scene, res.values)
        kw["free"] = free + ("diffusion.inner_axial",)
        kw["tie"] = {**kw["tie"], **INNER_TIE}
    elif name == "pulse-width":
        if "initial.width" in free:
            return "initial.width is already free"
        kw["free"] = free + ("initial.width",)
    elif name in HALVES:
        kw["diagram"] = half_diagram(kw["diagram"], name)
    return kw


def refit_task(kw):
    """One refit (module level, so an executor can pickle it): ``fit(**kw)`` ->
    (values, stderr, converged, polish converged)."""
    from .fitting import fit

    return refit_with(fit, "diagram", kw)


def refit_with(fit_function, first: str, kw):
    """``fit_function(kw[first], **rest)`` with ``free``, ``tie`` and ``bounds`` made one
    :class:`~mol_drum.inverse.settings.Free` -> (values, stderr, converged, polish
    converged): the one body of a fit's and a study's refit task."""
    kw = dict(kw)
    data = kw.pop(first)
    kw["free"] = Free(kw.pop("free"), tie=kw.pop("tie"), bounds=kw.pop("bounds"))
    with warnings.catch_warnings():     # a half's masked columns in the residual diagnosis
        warnings.filterwarnings("ignore", "Mean of empty slice", RuntimeWarning)
        res = fit_function(data, **kw)
    check = res.diagnostics.get("check") or {}
    return (dict(res.values), dict(res.stderr), bool(res.converged),
            bool(check.get("converged", True)), fit_chi2(res))


def fit_chi2(res):
    """(chi^2, fitted values counted by the fit's degrees of freedom, temperature T) of a
    FitResult: T = chi^2/dof times the geometric mean of the variance inflation; None for a
    result without them (a study)."""
    data = getattr(res, "data", None)
    if data is None:                    # a StudyResult
        return None
    section = getattr(res, "section_data", None)
    n = int(data.valid.sum()) + (0 if section is None else int(section.valid.sum()))
    rows = data.values.shape[0] - 1 if res.settings.photometry.exposure == "row" else 0
    p = len(res.values) + rows
    infl = list(((res.diagnostics.get("error_model") or {}).get("variance_inflation")
                 or {}).values()) or [1.0]
    kappa = float(np.exp(np.mean(np.log(np.clip(infl, 1e-12, None)))))
    return res.chi2_dof * max(n - p, 1), p, res.chi2_dof * kappa


def systematics(res, variants=None, executor=None, progress=None) -> Systematics:
    """Refit ``res`` under each variant (default all of :data:`VARIANTS`) over
    ``executor`` (None: serially) and collect the spread (module docstring).

    Raises
    ------
    ValueError
        A variant name not in :data:`VARIANTS`.
    """
    requests, notes = variant_requests(res, variants)
    return refit_variants(res.values, res.stderr, requests, notes, refit_task, executor,
                          progress, subsets=HALVES, base=fit_chi2(res), judged=JUDGED)


def refit_variants(values, stderr, requests, notes, task, executor=None, progress=None,
                   subsets=(), base=None, judged=()) -> Systematics:
    """The :class:`Systematics` of ``task(request)`` (-> values, stderr, converged, polish
    converged, :func:`fit_chi2` or None) for every ``requests`` {variant: request} around
    ``values``, over ``executor``: a fit's refits (:func:`refit_task`) or a study's
    (:func:`mol_drum.inverse.study_systematics.study_systematics`). A variant in
    ``subsets`` refits part of the data: its own noise, sqrt(sd_variant^2 - sd^2), is
    removed from its shifts in quadrature; one in ``judged`` with fewer fitted values than
    ``base`` (the fit's :func:`fit_chi2`) is left out when the data reject it (module
    docstring)."""
    notes = list(notes)
    outcomes = map_ordered(task, list(requests.values()), executor, progress=progress)
    shifts = {}
    for name, o in zip(requests, outcomes):
        if not o.ok:
            notes.append(f"{name} failed: {o.error}")
            continue
        got, errs, converged, polished, stats = o.value
        if not (converged and polished):
            notes.append(f"{name}: the refit did not converge"
                         + ("" if polished else " (its polish)"))
        shifts[name] = {}
        for n, v in values.items():
            s = got.get(n, math.nan) - v
            if name in subsets and n in errs:       # the subset's own noise, in quadrature
                noise2 = max(errs[n] ** 2 - stderr[n] ** 2, 0.0)
                s = math.copysign(math.sqrt(max(s * s - noise2, 0.0)), s)
            shifts[name][n] = s
        if name in subsets:
            _undetermined(name, shifts[name], errs, stderr, notes)
        if name in judged:
            _rejected(name, shifts[name], stats, base, stderr, notes)
    return collect(values, stderr, shifts, notes)


def _rejected(name, shifts, stats, base, stderr, notes):
    """Leave out a nested variant the data reject (likelihood ratio, module docstring): all
    its ``shifts`` become nan, and a note gives the ratio and its largest shift."""
    from scipy.stats import chi2

    if stats is None or base is None:
        return
    k = base[1] - stats[1]
    if k <= 0 or not base[2] > 0:
        return
    ratio = (stats[0] - base[0]) / base[2]
    p = float(chi2.sf(ratio, k))
    if p >= REJECT_P:
        return
    moved = {n: abs(v) / stderr[n] for n, v in shifts.items()
             if math.isfinite(v) and stderr.get(n, 0) > 0}
    worst = max(moved, key=moved.get) if moved else None
    for n in shifts:
        shifts[n] = math.nan
    notes.append(f"{name} is rejected by the data (likelihood ratio {ratio:.4g} for {k} "
                 f"fewer fitted values, p = {p:.2g} < {REJECT_P:g}): left out of the spread"
                 + (f" (it moved {worst} by {moved[worst]:.3g} sd)" if worst else ""))


def _undetermined(name, shifts, errs, stderr, notes):
    """Drop from a subset's ``shifts`` the parameters the subset does not determine: its
    own sd above :data:`SUBSET_MAX_WIDENING` times the fit's, where half the data would
    widen it about 1.4 times (a note names them)."""
    lost = [n for n in shifts if n in errs and stderr.get(n, 0) > 0
            and errs[n] > SUBSET_MAX_WIDENING * stderr[n]]
    for n in lost:
        shifts[n] = math.nan
    if lost:
        worst = max(lost, key=lambda n: errs[n] / stderr[n])
        notes.append(f"{name} does not determine {', '.join(lost)} (its sd of {worst} is "
                     f"{errs[worst] / stderr[worst]:.3g}x the fit's): left out of their spread")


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
