"""A study folder written and read back
(:meth:`~mol_drum.inverse.study_result.StudyResult.save`, :func:`load_study`): the files of
:mod:`.study_result`'s table, each record's fit folder, and ``systematics.csv`` when the
study's systematics were saved with it."""

from __future__ import annotations

import csv
import json
import warnings
from pathlib import Path

from ..io.provenance import write_json
from .fit_folder import load_fit
from .result import write_fit_files
from .study_map import restore_laws
from .systematics import FILE as SYSTEMATICS_FILE

__all__ = ["write_study_files", "load_study", "STUDY_FILES"]

STUDY_FILES = ("study.json", "summary.csv", "study.png")


def write_study_files(res, folder: Path, systematics=None) -> None:
    """study.json, summary.csv, study.png and records/NAME/ into ``folder`` (and
    systematics.csv: ``systematics``, a :class:`~mol_drum.inverse.systematics.Systematics`
    of the study)."""
    folder = Path(folder)
    write_json(folder / "study.json", res.to_json())
    with open(folder / "summary.csv", "w", newline="", encoding="utf-8") as fh:
        out = csv.writer(fh)
        out.writerow(["parameter", "kind"] + [c for r in res.records
                                               for c in (r, f"{r}_stderr")])
        for path, cells in res.table().items():
            kind = res.kinds.get(path, "record")
            out.writerow([path, kind] + [f"{x:.10g}" for v, s in cells for x in (v, s)])
    res.figure().savefig(folder / "study.png", dpi=110)
    for name in res.records:
        sub = folder / "records" / name
        sub.mkdir(parents=True)
        write_fit_files(res.per_record[name], sub)
    if systematics is not None:
        systematics.write_csv(folder / SYSTEMATICS_FILE)


def load_study(folder, laws=None):
    """The StudyResult saved in ``folder`` (each record's FitResult by
    :func:`~mol_drum.inverse.load_fit`).

    A callable law (:class:`~mol_drum.inverse.study_map.Law`) is found again by its
    qualified name when it is importable at module level, or taken from ``laws``, and is
    kept only if it gives the saved values; otherwise the result's ``warnings`` (and a
    ``UserWarning``) say that it is not restored: its values and error bars are the saved
    ones, its curve is not drawn and
    :meth:`~mol_drum.inverse.study_result.StudyResult.systematics` refuses.

    Parameters
    ----------
    folder : path
    laws : dict path -> callable, optional
        The callable laws' functions (scalar paths, as
        :attr:`~mol_drum.inverse.study_result.StudyResult.laws`).

    Raises
    ------
    ValueError
        One message naming the folder: a missing or unreadable file; or a function of
        ``laws`` that does not give the saved values.
    """
    folder = Path(folder)
    for f in STUDY_FILES:
        if not (folder / f).is_file():
            raise ValueError(f"{folder} does not hold a mol_drum study: {f} is missing")
    try:
        info = json.loads((folder / "study.json").read_text(encoding="utf-8"))
        keys = ("records", "factors", "values", "stderr", "covariance", "correlation",
                "kinds", "laws", "chi2_dof")
        missing = [k for k in keys if k not in info]
        if not isinstance(info, dict) or missing:
            raise ValueError(f"study.json lacks {', '.join(missing)}")
        per = {r: load_fit(folder / "records" / r) for r in info["records"]}
    except (OSError, ValueError, TypeError, KeyError) as exc:
        raise ValueError(f"{folder} is not a readable mol_drum study: {exc}") from None
    functions, notes = restore_laws(info["laws"], info["values"],
                                    {r: f.values for r, f in per.items()}, info["factors"],
                                    laws)
    for note in notes:
        warnings.warn(f"{folder}: {note}", UserWarning, stacklevel=2)
    # study_result imports this module: StudyResult only once both are loaded
    from .study_result import StudyResult

    return StudyResult(
        records=tuple(info["records"]), factors=info["factors"], values=info["values"],
        stderr=info["stderr"], covariance=info["covariance"],
        correlation=info["correlation"], kinds=info["kinds"], laws=info["laws"],
        per_record=per, chi2_dof=float(info["chi2_dof"]),
        n_solves=int(info.get("n_solves", 0)), wall_s=float(info.get("wall_s", 0.0)),
        converged=bool(info.get("converged", True)), message=str(info.get("message", "")),
        warnings=tuple(info.get("warnings", ())) + tuple(notes),
        diagnostics=info.get("diagnostics", {}), law_functions=functions)
