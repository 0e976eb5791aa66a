"""The outcome of a sweep: its points, what was observed, the errors, a CSV and a figure."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.observables import OBSERVABLES
from ..io.scenefile import KEYS
from ..io.tables import write_rows
from .executor import Failure

__all__ = ["Sweep", "path_label", "observation_label"]


@dataclass
class Sweep:
    """A finished sweep.

    Attributes
    ----------
    vary : tuple of str
        The varied dotted paths, in the order of ``vary``.
    points_list : list of dict
        ``{path: value}`` of every point, in sweep order (the last path fastest).
    values : list
        What ``observe`` returned for each point (None for a failed point).
    errors : dict of int -> Failure
        The failed points: exception type and message.
    results : list of Result or None
        The kept Results (``observe="result"``), None otherwise.
    zipped : bool
        The values were paired (``zip=True``) rather than crossed.
    stats : dict
        ``points``, ``solved`` (this call), ``reused`` (from ``out``), ``failed``,
        ``wall_s``.
    tie : dict
        ``{target: source}`` paths that followed another at every point.
    """

    vary: tuple
    points_list: list
    values: list
    errors: dict
    results: list | None = None
    zipped: bool = False
    stats: dict = field(default_factory=dict)
    tie: dict = field(default_factory=dict)

    def __len__(self):
        return len(self.points_list)

    def __repr__(self):
        return (f"Sweep(vary={list(self.vary)}, points={len(self)}, failed={len(self.errors)}, "
                f"observed={list(self.observed)}, zipped={self.zipped}, "
                f"results={'kept' if self.results is not None else 'not kept'})")

    @property
    def points(self) -> dict:
        """The table of parameter values: ``{path: ndarray}``, one entry per point."""
        return {p: _array([pt[p] for pt in self.points_list]) for p in self.vary}

    @property
    def observed(self) -> dict:
        """Columns of the dict observations, ``{name: ndarray}`` (nan for failed points).

        Scalar entries give float columns; other entries (arrays) object columns. Empty
        when ``observe`` returned arrays: see :attr:`values`.
        """
        names: list[str] = []
        for v in self.values:
            if isinstance(v, dict):
                names += [k for k in v if k not in names]
        return {k: _array([v.get(k, math.nan) if isinstance(v, dict) else math.nan
                           for v in self.values]) for k in names}

    @property
    def ok(self) -> np.ndarray:
        """True for the points that have a value."""
        return np.array([i not in self.errors for i in range(len(self))])

    def table(self) -> tuple[list[str], list[list[Any]]]:
        """(header, rows): ``index``, the varied paths, the scalar observations, ``error``."""
        observed = {k: c for k, c in self.observed.items() if c.dtype != object}
        header = ["index", *self.vary, *observed, "error"]
        rows = []
        for i, point in enumerate(self.points_list):
            error = self.errors.get(i)
            rows.append([i, *(point[p] for p in self.vary),
                         *(c[i].item() for c in observed.values()),
                         "" if error is None else str(error)])
        return header, rows

    def to_csv(self, path) -> Path:
        """Write :meth:`table` as CSV (floats with ``repr``: they re-read exactly)."""
        header, rows = self.table()
        return write_rows(path, [dict(zip(header, row)) for row in rows], header)

    def plot(self, columns=None, name: str | None = None):
        """A matplotlib Figure of scalar observations against the varied parameters.

        One varied parameter, or zipped ones: a line plot per column against the first
        varied path whose values increase or decrease throughout (the others follow it).
        Two, crossed: a heat map per column (first path down, second across). Otherwise
        (three or more crossed): against the point index. Failed points are gaps. Axis
        labels carry units; ticks are rounded to 4 significant digits.

        Parameters
        ----------
        columns : list of str, optional
            Observation names, default every scalar column that is not bookkeeping (the
            observables registered with ``cost=True``: ``wall_s``, ``cpu_s``, ``steps``,
            ``tracer_drift``).
        name : str, optional
            A title.
        """
        from matplotlib.figure import Figure

        observed = {k: c for k, c in self.observed.items() if c.dtype != object}
        if columns is None:
            columns = [k for k in observed if not _is_cost(k)] or list(observed)
        missing = [c for c in columns if c not in observed]
        if missing or not columns:
            raise ValueError(f"columns {missing or columns!r}: no such scalar observation; "
                             f"have {sorted(observed)}")
        n = len(columns)
        ncol = min(n, 3)
        nrow = -(-n // ncol)
        fig = Figure(figsize=(4.2 * ncol, 3.3 * nrow), layout="constrained")
        axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
        for ax in axes[n:]:
            ax.set_visible(False)
        points = self.points
        heat = len(self.vary) == 2 and not self.zipped
        along = self.axis_path()
        for ax, col in zip(axes, columns):
            y = observed[col].astype(float)
            if heat:
                a, b = (points[p] for p in self.vary)
                ua, ub = _unique(a), _unique(b)
                z = y.reshape(len(ua), len(ub))
                im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
                ax.set_xticks(range(len(ub)), [_label(v) for v in ub], fontsize=7)
                ax.set_yticks(range(len(ua)), [_label(v) for v in ua], fontsize=7)
                ax.set_xlabel(path_label(self.vary[1]))
                ax.set_ylabel(path_label(self.vary[0]))
                bar = fig.colorbar(im, ax=ax)
                bar.formatter.set_useOffset(False)
                ax.set_title(observation_label(col), fontsize=9)
                continue
            if along is not None:
                ax.plot(points[along], y, "o-")
                ax.set_xlabel(path_label(along))
            else:
                ax.plot(np.arange(len(y)), y, "o-")
                ax.set_xlabel("point")
            ax.set_ylabel(observation_label(col))
            ax.ticklabel_format(axis="both", useOffset=False, style="plain")
            ax.grid(alpha=0.3)
            if not np.isfinite(y).any():
                ax.text(0.5, 0.5, "no finite value", transform=ax.transAxes, ha="center")
        if name:
            fig.suptitle(name)
        return fig

    def axis_path(self) -> str | None:
        """The varied path a line plot runs along: the only one, or for zipped values the
        first whose numeric values are strictly monotonic; None otherwise."""
        if len(self.vary) != 1 and not self.zipped:
            return None
        points = self.points
        for p in self.vary:
            v = points[p]
            if v.dtype == object:
                continue
            d = np.diff(v)
            if len(self.vary) == 1 or np.all(d > 0) or np.all(d < 0):
                return p
        return None

    def failure(self, i: int) -> Failure | None:
        """The error of point ``i`` (None if it succeeded)."""
        return self.errors.get(i)


def _array(values) -> np.ndarray:
    if all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
           for v in values):
        return np.array(values, dtype=float)
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out


def _unique(a: np.ndarray) -> list:
    seen: list = []
    for v in a.tolist():
        if v not in seen:
            seen.append(v)
    return seen


def _label(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _is_cost(name: str) -> bool:
    o = OBSERVABLES.get(name)
    return o is not None and o.cost


def path_label(path: str) -> str:
    """An axis label for a dotted scene path with its unit: ``geometry.surface_thickness
    (mm)``; indexed entries (``flow.A[1]``) take the unit of their field."""
    info = KEYS.get(path.split("[")[0])
    return f"{path} ({info.pretty_unit})" if info is not None and info.unit else path


def observation_label(name: str) -> str:
    """An axis label for an observation with its unit (from the registry), if any."""
    o = OBSERVABLES.get(name)
    return name + (o.label if o is not None else "")
