"""The outcome of a study (:func:`mol_drum.inverse.fit_study`): values and error bars of
the study's parameters, a FitResult per record, the summary table, the law figure, files.

A study folder (:meth:`StudyResult.save`, :func:`load_study`):

=========================  ============================================================
``study.json``             the study's values, standard errors, covariance, correlation,
                           kinds (shared, base, exponent, record), laws, factors,
                           chi^2/dof, solves, wall time, warnings
``summary.csv``            one row per parameter, one column per record: its value there
                           and its standard error (propagated through the laws)
``study.png``              each scaled parameter against its factor, with the law
``systematics.csv``        with ``save(systematics=)``: the refits' spread
                           (:meth:`StudyResult.systematics`, ``read_systematics``)
``records/NAME/``          each record's fit folder (:meth:`FitResult.save`'s files:
                           fit.json, scene_fitted.toml, model_diagram.csv, residuals.csv,
                           fit.png), its error bars the study's
=========================  ============================================================
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.runfolder import OutputFolder
from .assemble import bound_flags, build_result, grid_term
from .result import FitResult
from .study_folder import STUDY_FILES, load_study, write_study_files
from .study_map import Law, law_entry, parse_law
from .uncertainty import correlated_covariance

__all__ = ["StudyResult", "load_study", "assemble_study", "write_study_files", "STUDY_FILES"]


@dataclass(frozen=True)
class StudyResult:
    """A finished study, built once and frozen.

    Attributes
    ----------
    records : tuple of str
        The records' names, in order.
    factors : dict
        Record name -> its factors.
    values, stderr : dict of str -> float
        Of the study's parameters: shared paths, bases of scaled paths (the value at
        factor 1), exponents (``"path^factor"``), per-record ``"name:path"`` (the linear
        photometric coefficients too). stderr is sqrt(diag(covariance)).
    covariance, correlation : dict of str -> dict of str -> float
        The correlated-pixel covariance of all records together (:mod:`.uncertainty`),
        with the polish grid's |shift| / 3.
    kinds : dict
        Study name -> ``"shared"``, ``"base"``, ``"exponent"`` or ``"record"``.
    laws : dict
        Scaled scalar path -> {"factor", "law" ("linear", "power" or "callable"),
        "exponent"}; a callable law also "callable" (its ``"module:qualname"``),
        "formula" (the declared text or None) and "importable"
        (:class:`~mol_drum.inverse.study_map.Law`).
    per_record : dict of str -> FitResult
        Each record's fit at the study's optimum: its scene, values, model, residuals and
        figure; its stderr and covariance are the study's, propagated through the laws
        (its ``diagnostics["error_model"]`` is the record's alone).
    chi2_dof : float
        sum(r^2) / (N - p) over all records.
    n_solves, wall_s, converged, message, warnings, diagnostics
        As :class:`FitResult` (diagnostics: the finer-grid ``check``, ``coarse`` values,
        ``at_bound``).
    law_functions : dict
        Scaled scalar path -> its callable :class:`~mol_drum.inverse.study_map.Law`, where
        it can be evaluated (after :func:`load_study`: only the laws it restored).
    """

    records: tuple
    factors: dict
    values: dict
    stderr: dict
    covariance: dict
    correlation: dict
    kinds: dict
    laws: dict
    per_record: dict
    chi2_dof: float
    n_solves: int = 0
    wall_s: float = 0.0
    converged: bool = True
    message: str = ""
    warnings: tuple = ()
    diagnostics: dict = field(default_factory=dict)
    law_functions: dict = field(default_factory=dict, repr=False, compare=False)

    def summary(self, systematics=None) -> str:
        """The study's parameters, then one column per record: value +- sd of every free
        path there (``=`` shared, ``~`` scaled); with ``systematics`` (from
        :meth:`systematics`) its table after them."""
        lines = [f"study of {len(self.records)} records: chi2/dof {self.chi2_dof:.3f}"
                 f"{'' if self.converged else ' (NOT converged)'}, {self.n_solves} solves, "
                 f"{self.wall_s:.1f} s"]
        for n, v in self.values.items():
            if self.kinds.get(n) != "record":
                law = self.laws.get(n, {})
                how = f", law {law['callable']}" + (f" = {law['formula']}" if law.get(
                    "formula") else "") if law.get("law") == "callable" else ""
                lines.append(f"  {n:34s} {v:12.5g} +- {self.stderr[n]:.3g}  "
                             f"({self.kinds[n]}{how})")
        rows = self.table()
        width = max(16, *(len(r) + 2 for r in self.records))
        lines.append(f"  {'parameter':34s}" + "".join(f"{r:>{2 * width}s}"
                                                      for r in self.records))
        for path, cells in rows.items():
            tag = "=" if path in self.values and self.kinds.get(path) == "shared" else \
                "~" if path in self.laws else " "
            lines.append(f"{tag} {path:34s}" + "".join(
                f"{f'{v:.5g} +- {s:.2g}':>{2 * width}s}" for v, s in cells))
        lines += [f"  warning: {w}" for w in self.warnings]
        if systematics is not None:
            lines.append(systematics.summary())
        return "\n".join(lines)

    def systematics(self, variants=None, executor=None, progress=None):
        """The study refitted under the usual alternatives, from its fitted values (each
        record's camera model, blur -/+ sd, illumination, the polish grid one step finer,
        D_i free, the pulse width free, each half, each record left out), over
        ``executor``: the statistical sd beside the systematic spread
        (:func:`mol_drum.inverse.study_systematics.study_systematics`).

        Parameters
        ----------
        variants : sequence of str, optional
            Names of :data:`~mol_drum.inverse.systematics.VARIANTS` or
            ``"without:NAME"`` (default all).
        executor : concurrent.futures.Executor, optional
            Runs the refits in parallel (a callable law must then be picklable).
        progress : Progress, optional
            Updated as the refits finish.

        Returns
        -------
        Systematics
            Its ``summary()`` is :meth:`summary`'s ``systematics=`` table; ``save(folder)``
            writes ``systematics.csv`` into this study's folder (its manifest lists it).
        """
        from .study_systematics import study_systematics

        return study_systematics(self, variants, executor, progress)

    def table(self) -> dict:
        """path -> [(value, sd) per record] of every physical free path."""
        first = self.per_record[self.records[0]]
        paths = [p for p in first.settings.free]
        return {p: [(self.per_record[r].values[p], self.per_record[r].stderr[p])
                    for r in self.records] for p in paths}

    def figure(self):
        """Each scaled path's value per record (+- sd) against its factor, the law drawn
        (a callable law at the records' factors only, and only in the session that fitted
        it)."""
        from matplotlib.figure import Figure

        paths = list(self.laws)
        fig = Figure(figsize=(4.0 * max(len(paths), 1), 3.4), layout="constrained")
        axes = np.atleast_1d(fig.subplots(1, max(len(paths), 1)))
        for ax, path in zip(axes, paths):
            _law_panel(ax, self, path)
        if not paths:
            axes[0].text(0.5, 0.5, "no scaled parameter", ha="center", va="center")
            axes[0].set_axis_off()
        return fig

    def to_json(self) -> dict:
        return {"records": list(self.records), "factors": self.factors,
                "values": self.values, "stderr": self.stderr, "covariance": self.covariance,
                "correlation": self.correlation, "kinds": self.kinds, "laws": self.laws,
                "chi2_dof": self.chi2_dof, "n_solves": self.n_solves, "wall_s": self.wall_s,
                "converged": self.converged, "message": self.message,
                "warnings": list(self.warnings), "diagnostics": self.diagnostics}

    def save(self, folder, *, overwrite: bool = False, provenance=None,
             systematics=None) -> list[Path]:
        """Write the study folder (module docstring; with ``systematics``, from
        :meth:`systematics`, its ``systematics.csv`` too), all or nothing
        (:class:`mol_drum.io.runfolder.OutputFolder`: new, empty, or with ``overwrite`` a
        folder mol_drum wrote)."""
        return OutputFolder(folder, force=overwrite, what="study", provenance=provenance
                            ).write(functools.partial(write_study_files, self,
                                                      systematics=systematics))


def _law_panel(ax, res, path):
    law = res.laws[path]
    fname = law["factor"] or (next(iter(res.factors[res.records[0]]), None))
    f = np.array([res.factors[r].get(fname, np.nan) if fname else i
                  for i, r in enumerate(res.records)], float)
    v = [res.per_record[r].values[path] for r in res.records]
    s = [res.per_record[r].stderr[path] for r in res.records]
    ax.errorbar(f, v, yerr=s, fmt="o", capsize=3, label="per record")
    for x, y, r in zip(f, v, res.records):
        ax.annotate(r, (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
    base = res.values[path]
    grid = np.linspace(0, np.nanmax(f) * 1.15, 100) if law["law"] == "linear" else \
        np.linspace(np.nanmin(f) * 0.85, np.nanmax(f) * 1.15, 100)
    if law["law"] == "linear":
        ax.plot(grid, base * grid, "-", label=f"{base:.4g} x {fname}")
    elif law["law"] == "power":
        e = res.values[law["exponent"]]
        ax.plot(grid, base * grid ** e, "-", label=f"{base:.4g} x {fname}^{e:.3g}")
    elif path in res.law_functions:
        fn = res.law_functions[path]
        ax.plot(f, [fn(base, res.factors[r]) for r in res.records], "-",
                label=f"law {law['callable']}")
    else:                               # a loaded study whose law was not found again
        ax.set_title(f"law {law.get('callable', 'callable')} not restored: not drawn",
                     fontsize=7)
    ax.set_xlabel(fname or "record")
    ax.set_ylabel(path)
    ax.legend(fontsize=7)


def assemble_study(study, found, decl, clock) -> StudyResult:
    """The StudyResult of a finished :class:`~mol_drum.inverse.study.StudyForward`
    optimisation ``found`` (its dict)."""
    m, fwds = study.smap, study.fwds
    z_c, z_f = np.asarray(found["z"], float), np.asarray(found["z_final"], float)
    full = list(m.names)
    for rec, fwd in zip(study.records, fwds):
        full += [f"{rec.name}:{n}" for n in fwd.full_names()[fwd.n_phys:]
                 if f"{rec.name}:{n}" not in full]
    kinds = {**m.kinds, **{n: "record" for n in full if n not in m.kinds}}
    parts = [_record_part(study, k, z_c, z_f, found, full) for k in range(len(fwds))]
    J = np.vstack([p["J"] for p in parts])
    blocks, row = [], 0
    for p in parts:
        for sl, *rest in p["blocks"]:
            blocks.append((slice(sl.start + row, sl.stop + row), *rest))
        row += p["J"].shape[0]
    cov, _ = correlated_covariance(J, blocks)
    se_stat = np.sqrt(np.clip(np.diag(cov), 0, None))
    check, warnings = found["check"], _study_warnings(found)
    if check:                   # the fit's grid term, the untaken step when unconverged
        linear = {f"{rec.name}:{n}" for rec, fwd in zip(study.records, fwds)
                  for n in fwd.full_names()[fwd.n_phys:]}
        cov = cov + np.diag(grid_term(full, m.names, [n not in linear for n in full],
                                      se_stat, check, warnings) ** 2)
    at_bound = bound_flags(m.names, z_f, m.lower, m.upper, _z_steps(study, z_f),
                           se_stat[:len(m.names)], warnings)
    values = dict(zip(m.names, map(float, z_f)))
    for p in parts:
        values.update({n: v for n, v in p["values"].items() if n not in values})
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    table = lambda M: {a: {b: float(M[i, j]) for j, b in enumerate(full)}  # noqa: E731
                       for i, a in enumerate(full)}
    r = np.concatenate([e[0] for e in found["evals"]])
    wall = time.perf_counter() - clock[0]
    per_record = {}
    for rec, p in zip(study.records, parts):
        C = p["G"] @ cov @ p["G"].T
        sd = np.sqrt(np.clip(np.diag(C), 0, None))
        with np.errstate(invalid="ignore", divide="ignore"):
            cr = C / np.outer(sd, sd)
        nm = p["names"]
        per_record[rec.name] = dataclasses.replace(
            p["result"], stderr=dict(zip(nm, map(float, sd))),
            covariance={a: {b: float(C[i, j]) for j, b in enumerate(nm)}
                        for i, a in enumerate(nm)},
            correlation={a: {b: float(cr[i, j]) for j, b in enumerate(nm)}
                         for i, a in enumerate(nm)}, wall_s=wall)
    laws = {p: {"factor": f, "law": k if isinstance(k, str) else "callable", "exponent": e,
                **({} if isinstance(k, str) else law_entry(k))}
            for p, (f, k, e) in m.laws.items()}
    n_flicker = sum(rec.shape[0] - 1 for fwd in fwds for rec in fwd.records if rec.flicker)
    return StudyResult(
        records=tuple(r.name for r in study.records),
        factors={r.name: dict(r.factors) for r in study.records}, values=values,
        stderr=dict(zip(full, map(float, se))), covariance=table(cov),
        correlation=table(corr), kinds=kinds, laws=laws, per_record=per_record,
        chi2_dof=float(r @ r) / max(r.size - len(full) - n_flicker, 1),
        n_solves=study.n_solves + sum(f.n_solves for f in fwds), wall_s=wall,
        converged=found["status"] > 0, message=found["message"], warnings=tuple(warnings),
        diagnostics={"check": check, "coarse": dict(zip(m.names, map(float, z_c))),
                     "at_bound": at_bound,
                     "declared": {"shared": list(decl["shared"]),
                                  "scale": {k: law_entry(parse_law(k, v)[1]) if
                                            parse_law(k, v)[0] is None else law_entry(v)
                                            for k, v in decl["scale"].items()}}},
        law_functions={p: k for p, (f, k, e) in m.laws.items() if isinstance(k, Law)})


def _record_part(study, k, z_c, z_f, found, full) -> dict:
    """Record k's FitResult at the optimum, its rows of the study's full Jacobian, its
    correlation blocks and its map G (record's full names <- study's full names)."""
    m, fwd, job, rec = study.smap, study.fwds[k], study.jobs[k], study.records[k]
    names = fwd.full_names()
    lin = names[fwd.n_phys:]

    def G_at(z):
        G = np.zeros((len(names), len(full)))
        G[:fwd.n_phys, :len(m.names)] = m.derivative(k, z)[:fwd.n_phys]
        for j, n in enumerate(lin):
            G[fwd.n_phys + j, full.index(f"{rec.name}:{n}")] = 1.0
        return G

    J_full = fwd.full_jacobian(m.theta(k, z_c)) if found.get("J_full") is None else \
        found["J_full"][k]                # the polish grid's, as a fit's error bars
    r_k, _, _, coefs = found["evals"][k]
    diagnostics, warnings = {}, list(job.warnings)
    blocks = []
    fields = build_result(fwd, m.theta(k, z_f), r_k, coefs, J_full, None, diagnostics,
                          warnings, blocks_out=blocks)
    result = FitResult(**fields, n_solves=fwd.n_solves, wall_s=0.0, settings=job.settings,
                       converged=found["status"] > 0, message=found["message"],
                       warnings=tuple(warnings), diagnostics=diagnostics)
    return dict(J=J_full @ G_at(z_c), G=G_at(z_f), names=names, blocks=blocks, result=result,
                values={f"{rec.name}:{n}": fields["values"][n] for n in lin})


def _study_warnings(found) -> list[str]:
    out = []
    if found["ran_out"]:
        out.append(found["message"])
    elif found["status"] == 0:
        out.append("the optimiser stopped after max_nfev evaluations without converging")
    return out


def _z_steps(study, z) -> np.ndarray:
    """Each study parameter's finite-difference step: the smallest of the records' steps
    of the paths it sets, through the map (for
    :func:`~mol_drum.inverse.assemble.bound_flags`)."""
    m = study.smap
    steps = np.full(len(m.names), np.inf)
    for k, fwd in enumerate(study.fwds):
        theta = m.theta(k, z)
        h = fwd.fd_steps(theta[:fwd.n_phys])
        G = m.derivative(k, z)[:fwd.n_phys]
        for j, i in zip(*np.nonzero(G)):
            steps[i] = min(steps[i], abs(h[j] / G[j, i]))
    return np.where(np.isfinite(steps), steps, 0.0)
