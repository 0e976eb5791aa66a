"""The systematic part of a study's error bars: the study refitted under the alternatives a
careful researcher would try (:meth:`mol_drum.inverse.study_result.StudyResult.systematics`),
as :mod:`.systematics` does for one fit and through its
:func:`~mol_drum.inverse.systematics.refit_variants`.

Each variant changes one modelling choice of every record at once and refits the study from
its fitted values (each record's fitted scene, the shared values, bases and exponents as the
start): the camera model of each record (row exposure on or off, the blur fixed at its
fitted value minus and plus its sd, uniform or linear illumination), the polish grid one
step finer, the inner layer's diffusion free and the pulse width free (per record), each
half of every record's diagram (by x), and each record left out (``"without:NAME"``) where
the others still determine the shared parameters, bases and exponents (two records at
least; a power law's exponent needs two distinct factors among those left). A half or a
record left out refits part of the data: its own noise is removed from its shifts in
quadrature, as for a fit's halves. Per shared, base and exponent parameter (and each
record's own physical parameters, not its linear photometric coefficients) the result
holds the study's sd, the spread, the largest shift and its variant, and
``total_stderr``.
"""

from __future__ import annotations

import dataclasses

from .._checks import require_choice
from .systematics import (
    VARIANTS,
    Systematics,
    refit_variants,
    refit_with,
    requests_of,
    scene_bounds,
)
from .variants import (
    CAMERA,
    HALVES,
    INNER_TIE,
    camera_variant,
    finer_polish,
    half_diagram,
    inner_diffusion_scene,
)

__all__ = ["study_variants", "study_variant_requests", "study_systematics",
           "study_refit_task", "WITHOUT"]

#: The prefix of a leave-one-out variant: ``"without:NAME"``.
WITHOUT = "without:"


def study_variants(study) -> dict:
    """name -> what it tests, for ``study``: :data:`~mol_drum.inverse.systematics.VARIANTS` and one
    ``"without:NAME"`` per record."""
    return {**VARIANTS, **{f"{WITHOUT}{r}": f"the study without record {r!r}"
                           for r in study.records}}


def _declared_scale(study) -> dict:
    """The study's ``scale=`` again: the declared factor laws, each callable law by its
    scalar path and function (ValueError when a loaded study could not restore it)."""
    declared = study.diagnostics.get("declared", {}).get("scale", {})
    scale = {p: tuple(v) if isinstance(v, list) else v for p, v in declared.items()
             if not isinstance(v, dict) and v != "callable"}
    for path, law in study.laws.items():
        if law.get("law") != "callable":
            continue
        if path not in study.law_functions:
            raise ValueError(f"the law of {path} ({law.get('callable', 'callable')}) cannot "
                             "be evaluated again, so the study cannot be refitted: "
                             "load_study(folder, laws={path: function}) restores it")
        scale[path] = study.law_functions[path]
    return scale


def _base(study) -> dict:
    """The keywords of :func:`~mol_drum.inverse.fit_study` that repeat ``study`` from its
    fitted values."""
    from .study import Record

    first = study.per_record[study.records[0]].settings
    records = []
    for name in study.records:
        res = study.per_record[name]
        ph = res.settings.photometry
        if "photometry.blur_mm" in res.values:
            ph = dataclasses.replace(ph, blur_mm=res.values["photometry.blur_mm"])
        section = None
        if res.section_data is not None:
            cs = res.settings.section_photometry
            if "cross_section.blur_mm" in res.values:
                cs = dataclasses.replace(cs, blur_mm=res.values["cross_section.blur_mm"])
            section = (res.section_data, cs)
        records.append(Record(res.data, res.scene, section, name=name,
                              factors=dict(study.factors[name]), photometry=ph))
    declared = study.diagnostics.get("declared", {})
    return dict(records=records, free=tuple(first.free), tie=dict(first.tie),
                bounds=scene_bounds(first), shared=tuple(declared.get("shared", ())),
                scale=_declared_scale(study), grid=first.grid, solver=first.solver,
                polish=first.polish, limits=dataclasses.replace(first.limits, basins=False),
                start={n: v for n, v in study.values.items()
                       if study.kinds.get(n) in ("shared", "base", "exponent")})


def study_variant_requests(study, variants=None) -> tuple[dict, list[str]]:
    """({variant: fit_study keywords}, notes of the variants that do not apply)."""
    allowed = study_variants(study)
    names = list(allowed) if variants is None else [require_choice("variants", v, allowed)
                                                   for v in variants]
    base = _base(study)
    return requests_of(names, lambda name: _variant(
        study, name, {**base, "records": list(base["records"])}))


def _variant(study, name, kw):
    """The fit_study keywords of one variant, or why it does not apply (a str)."""
    free, recs = tuple(kw["free"]), kw["records"]
    if name in CAMERA:
        phs = [camera_variant(name, r.photometry, free, study.per_record[r.name].values,
                              study.per_record[r.name].stderr) for r in recs]
        if all(isinstance(p, str) for p in phs):
            return phs[0]
        kw["records"] = [r if isinstance(p, str) else dataclasses.replace(r, photometry=p)
                         for r, p in zip(recs, phs)]
        if name in ("blur-", "blur+"):
            kw["free"] = tuple(n for n in free if n != "photometry.blur_mm")
    elif name == "finer-polish":
        kw["polish"] = finer_polish(kw["polish"])
        if isinstance(kw["polish"], str):
            return "the study was not polished"
    elif name == "inner-diffusion":
        if "diffusion.inner_axial" in free:
            return "diffusion.inner_axial is already free"
        kw["records"] = [dataclasses.replace(r, scene=inner_diffusion_scene(
            r.scene, study.per_record[r.name].values)) for r in recs]
        kw["free"] = free + ("diffusion.inner_axial",)
        kw["tie"] = {**kw["tie"], **INNER_TIE}
    elif name == "pulse-width":
        if "initial.width" in free:
            return "initial.width is already free"
        kw["free"] = free + ("initial.width",)
    elif name in HALVES:
        kw["records"] = [dataclasses.replace(r, diagram=half_diagram(r.diagram, name))
                         for r in recs]
    else:
        left = [r for r in recs if r.name != name[len(WITHOUT):]]
        why = _unidentifiable(study, left)
        if why:
            return why
        kw["records"] = left
    kept = set(kw["free"])              # a declaration of a path the variant fixes goes

    def free(n):
        n = n.split("^")[0]
        return n in kept or any(p.startswith(n + "[") for p in kept)

    kw["start"] = {n: v for n, v in kw["start"].items() if free(n)}
    kw["shared"] = tuple(n for n in kw["shared"] if free(n))
    kw["scale"] = {n: v for n, v in kw["scale"].items() if free(n)}
    return kw


def _unidentifiable(study, left) -> str | None:
    """Why the records ``left`` do not determine the study's shared parameters, bases
    and exponents (None: they do)."""
    if not left:
        return "a study of one record has no record to leave out"
    for path, law in study.laws.items():
        if law.get("law") == "power":
            f = {study.factors[r.name].get(law["factor"]) for r in left}
            if len(f) < 2:
                return (f"the exponent {law['exponent']} needs two distinct values of "
                        f"{law['factor']!r} among the records left")
    return None


def study_refit_task(kw):
    """One refit of a study (module level, so an executor can pickle it; a callable law
    must then be picklable too): ``fit_study(**kw)`` -> (values, stderr, converged, polish
    converged)."""
    from .study import fit_study

    return refit_with(fit_study, "records", kw)


def study_systematics(study, variants=None, executor=None, progress=None) -> Systematics:
    """Refit ``study`` under each variant (default all of :func:`study_variants`) over
    ``executor`` (None: serially) and collect the spread (module docstring).

    Raises
    ------
    ValueError
        A variant name not in :func:`study_variants`, or a callable law that a loaded
        study could not restore.
    """
    requests, notes = study_variant_requests(study, variants)
    subsets = HALVES + tuple(n for n in requests if n.startswith(WITHOUT))
    physical = set(study.per_record[study.records[0]].settings.free)
    names = [n for n, k in study.kinds.items() if k != "record" or
             n.partition(":")[2] in physical]   # not the linear photometric coefficients
    return refit_variants({n: study.values[n] for n in names},
                          {n: study.stderr[n] for n in names}, requests, notes,
                          study_refit_task, executor, progress, subsets=subsets)
