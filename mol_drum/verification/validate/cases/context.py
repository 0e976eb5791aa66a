"""What the validation cases share: the mode's grids, a memo of runs, typed figure data.

Every case is a function ``case(ctx, ...) -> Row`` of a :class:`Context`. The context
solves each (scene, grid, method) once, whichever case asks first, and collects the data
the figures of ``--out`` are drawn from in :class:`FigureData`, one typed field per figure
panel: a case that writes a field the figures do not know, or a figure that reads one no
case writes, fails with an ``AttributeError`` instead of silently losing a figure.

Norms: :func:`mol_drum.analysis.metrics.relative_l2`, sqrt(sum w (a - b)^2 / sum w b^2),
volume-weighted (w = cell volumes, mm^3) for fields phi(r, x) and uniformly weighted for the
surface diagram (uniform x cells and sample times). Observed orders are log2 of the ratio
of successive errors under halving of every spacing.
"""

from __future__ import annotations

import contextlib
import sys
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ....model.params import SurfaceFlow
from ....model.scene import Scene
from ....numerics import operator
from ....numerics.grid import Grid, Mesh
from ....run.result import Result
from ....run.solve import solve
from ... import baseline
from ... import stress as stress_runs

__all__ = ["Row", "Settings", "Context", "QUICK", "FULL", "FigureData", "observed_orders",
           "NO_FLOW"]

NO_FLOW = SurfaceFlow(A=(0.0,), B=(0.0,))


@dataclass
class Row:
    """One line of the validation table.

    Attributes
    ----------
    name : str
    value : float
        The measured figure.
    threshold : str
        What it is compared with, e.g. "<= 1e-10", or what an informational row reports.
    passed : bool
        The verdict; always True for an informational row.
    detail : str
        The numbers behind the figure (errors per level, units).
    info : bool
        The figure is reported, not judged (its threshold is no pass/fail criterion).
    """

    name: str
    value: float
    threshold: str
    passed: bool
    detail: str = ""
    info: bool = False

    @property
    def result(self) -> str:
        """"PASS", "FAIL" or "INFO" (an informational row, which cannot fail)."""
        if self.info:
            return "INFO"
        return "PASS" if self.passed else "FAIL"


@dataclass(frozen=True)
class Settings:
    """Grids and sizes of one mode of the suite (cell counts; durations in h)."""

    name: str
    conservation_grid: Grid
    random_scenes: int
    agreement_levels: tuple          # refinement factors m of Grid(69 m, 9 m, 2 m)
    stall_levels: tuple              # m of Grid(69 m, 4 m, 3 m): the default grid's 4:3 shape
    axial_levels: tuple              # nx of the axial cosine mode
    radial_levels: tuple             # m of Grid(1, 4 m, 3 m) for the Bessel mode
    mms_levels: tuple                # m of Grid(12 m, 4 m, 2 m)
    symmetry_grid: Grid
    bounded_grid: Grid
    paper_grid: Grid
    readback_grid: Grid

    @property
    def quick(self) -> bool:
        return self.name == "quick"


QUICK = Settings("quick", conservation_grid=Grid(46, 4, 3), random_scenes=2,
                 agreement_levels=(1, 2, 4), stall_levels=(1, 2), axial_levels=(23, 46, 92),
                 radial_levels=(1, 2, 4), mms_levels=(1, 2, 4), symmetry_grid=Grid(46, 4, 3),
                 bounded_grid=Grid(69, 9, 2), paper_grid=Grid(138, 8, 6),
                 readback_grid=Grid(345, 2, 2))

FULL = Settings("full", conservation_grid=Grid(345, 16, 12), random_scenes=6,
                agreement_levels=(1, 2, 4, 8), stall_levels=(1, 2, 4),
                axial_levels=(23, 46, 92, 184), radial_levels=(1, 2, 4, 8),
                mms_levels=(1, 2, 4, 8), symmetry_grid=Grid(138, 8, 6),
                bounded_grid=Grid(276, 36, 8), paper_grid=Grid(345, 16, 12),
                readback_grid=Grid(690, 2, 2))


# ---------------------------------------------------------------------------- figure data

@dataclass(frozen=True)
class ConvergenceCurve:
    """Errors of one refinement study against the grid spacing ``h`` (mm)."""

    h: tuple
    errors: tuple
    order: float                 # the expected order (slope of the guide line)


@dataclass(frozen=True)
class AgreementCurves:
    """Rel. L2 differences MOL - baseline against the axial cell size ``dx`` (mm)."""

    dx: tuple
    diagram: tuple
    section: tuple               # the 5 h cross-section, volume-weighted


@dataclass(frozen=True)
class RunPair:
    """MOL and baseline runs of the same scene on the same grid."""

    mol: Result
    baseline: Result


@dataclass(frozen=True)
class DriftCurve:
    """(M(t) - M(0)) / M(0) of the total tracer against t (h)."""

    times: np.ndarray
    drift: np.ndarray

    @classmethod
    def of(cls, result: Result) -> "DriftCurve":
        return cls(result.mass_times, result.drift_curve)


@dataclass(frozen=True)
class StreamFunction:
    """psi (mm^3/h) on r (mm) x x (mm) points, shape (n_r, n_x)."""

    x: np.ndarray
    r: np.ndarray
    psi: np.ndarray


@dataclass(frozen=True)
class InnerPulses:
    """The inner-layer depth average at the end (Fig. 1c) and the pulses found in it (mm)."""

    x: np.ndarray
    depth_average: np.ndarray
    peaks: np.ndarray
    initial_centres: np.ndarray


@dataclass(frozen=True)
class SurfaceDiagram:
    """phi at the outer wall, shape (n_t, n_x), on cell centres x (mm) and times (h)."""

    x: np.ndarray
    times: np.ndarray
    phi: np.ndarray
    length: float


@dataclass(frozen=True)
class Readback:
    """Variances (mm^2) of the Gaussian fits per sample time (h) and pulse, and the line."""

    times: np.ndarray
    variances: np.ndarray        # (n_t, n_pulses)
    slope: float                 # mm^2/h; D = slope / 2
    intercept: float
    true_D: float                # mm^2/h, the model's D_x^s


@dataclass(slots=True)
class FigureData:
    """What the figures of ``--out`` draw, written by the cases; None / empty: not run.

    Slotted: writing a field that does not exist raises ``AttributeError``.
    """

    convergence: dict = field(default_factory=dict)    # label -> ConvergenceCurve
    agreement: dict = field(default_factory=dict)      # scheme -> AgreementCurves
    finest_upwind: RunPair | None = None               # the finest agreement grid, upwind
    drift: dict = field(default_factory=dict)          # label -> DriftCurve
    psi: StreamFunction | None = None
    inner_pulses: InnerPulses | None = None
    from_below: SurfaceDiagram | None = None
    readback: Readback | None = None


# ---------------------------------------------------------------------------- the context

@dataclass
class Context:
    """What the cases share: the mode's settings, a memo of runs, the figure data.

    Attributes
    ----------
    settings : Settings
    operator_hook : callable, optional
        ``hook(op) -> Operator`` applied to every method-of-lines operator the cases use
        (through :meth:`mol` and :meth:`assemble`): the one place where a test perturbs the
        operator to show that checks fail. The baseline is not affected.
    runs : dict
        The memo of :meth:`mol`, :meth:`fd` and :meth:`stress_run`.
    figures : FigureData
    """

    settings: Settings
    operator_hook: Callable | None = None
    runs: dict = field(default_factory=dict)
    figures: FigureData = field(default_factory=FigureData)

    def mol(self, scene: Scene, grid: Grid, scheme: str = "upwind", **options) -> Result:
        """:func:`mol_drum.solve` of the arguments, computed once."""
        key = ("mol", scene, grid, scheme, tuple(sorted(options.items())))
        if key not in self.runs:
            with _hooked(self.operator_hook):
                self.runs[key] = solve(scene, grid, scheme=scheme, **options)
        return self.runs[key]

    def fd(self, scene: Scene, grid: Grid) -> Result:
        """:func:`mol_drum.verification.baseline.solve` of the arguments, computed once."""
        key = ("fd", scene, grid)
        if key not in self.runs:
            self.runs[key] = baseline.solve(scene, grid)
        return self.runs[key]

    def assemble(self, mesh: Mesh, scene: Scene, scheme: str) -> operator.Operator:
        """The operator of ``scene`` on ``mesh`` (through :attr:`operator_hook` if set)."""
        op = operator.assemble(mesh, scene, scheme)
        return op if self.operator_hook is None else self.operator_hook(op)

    def stress_run(self, case: stress_runs.StressCase, method: str) -> dict:
        """:func:`~mol_drum.verification.stress.run_case` (a scheme) or
        :func:`~mol_drum.verification.stress.run_baseline_case` (``"baseline"``), once."""
        key = ("stress", case, method)
        if key not in self.runs:
            if self.operator_hook is not None:
                raise ValueError("the stress runs do not take an operator_hook")
            self.runs[key] = (stress_runs.run_baseline_case(case) if method == "baseline"
                              else stress_runs.run_case(case, method))
        return self.runs[key]


@contextlib.contextmanager
def _hooked(hook: Callable | None):
    """Within the block, :func:`mol_drum.solve` integrates ``hook(op)`` instead of the
    operator ``op`` it assembled (nothing changes when ``hook`` is None). The Result still
    names the Solver it was asked for: the hook is the checker's perturbation, not a
    method. The cases run one at a time in a process, so a module attribute is enough."""
    if hook is None:
        yield
        return
    solve_module = sys.modules[solve.__module__]      # mol_drum.run.solve
    real = solve_module.assemble
    solve_module.assemble = lambda *args, **kwargs: hook(real(*args, **kwargs))
    try:
        yield
    finally:
        solve_module.assemble = real


# ---------------------------------------------------------------------------- helpers

def observed_orders(errors) -> np.ndarray:
    """log2(e_l / e_{l+1}) for errors at successive halvings of the spacing."""
    e = np.asarray(errors, float)
    return np.log2(e[:-1] / e[1:])


def fmt(values, spec: str = ".3g") -> str:
    """``values`` formatted with ``spec``, comma-separated."""
    return ", ".join(format(float(v), spec) for v in values)


def order_row(name: str, errors, expected: float, tol: float, what: str,
              suffix: str = "") -> Row:
    """A row judging the last observed order of ``errors`` (which must fall at every level)
    against ``expected - tol``."""
    rates = observed_orders(errors)
    value = float(rates[-1])
    passed = bool(np.all(np.diff(errors) < 0) and value >= expected - tol)
    return Row(name, value, f"order >= {expected - tol:g} (expected {expected})", passed,
               f"{what} {fmt(errors)}; orders {fmt(rates, '.2f')}{suffix}")
