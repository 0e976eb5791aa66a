"""Predictions with a fit's uncertainty: an observable of the fitted scene, with its sd.

:func:`predict` (``FitResult.predict``) runs an observable of the registry
(:data:`mol_drum.analysis.observables.OBSERVABLES`, e.g. ``"uniform_time"``) on the fitted
scene -- its physical parameters; the camera's offset, gain and blur do not enter a run --
for ``duration`` hours, and propagates the covariance of the fitted scene parameters:

* ``method="linear"``: var = g^T C g, C the fit's covariance of the free scene parameters and
  g the observable's gradient by central differences, g_k = (O(theta + s_k e_k) -
  O(theta - s_k e_k)) / (2 s_k), with the step s_k the parameter's own sd. A step of one sd
  makes g the secant over the range the uncertainty spans: exact for an observable linear
  *or quadratic* in the parameters, and robust against what a tiny step would amplify (the
  solver's tolerance, the kinks of a max over x and of a threshold crossing interpolated
  between diagram rows, as in ``uniform_time``). 1 + 2p solves for p parameters.
* ``method="sample"``: the observable on ``n`` parameter vectors drawn from N(theta, C)
  (:func:`mol_drum.batch.around.draw`), or on rows of a posterior's ``samples``; the sd is
  the samples' standard deviation, and the samples are returned. 1 + n solves.

Forward sensitivities (``solve(..., sensitivities=)``) give d diagram / d p in one solve, but
not d O / d p: an observable is a function of the whole Result, not of the diagram alone
(``upwelling_share`` reads the scene's velocity field, ``inner_spacing_ratio`` its initial
pulses), and for the threshold and max of ``uniform_time`` the first-order change of the
diagram is the derivative at one point of a piecewise interpolant. The central differences
are exact for every observable of the registry, and they are cheap: every run shares the
grid and the duration, so they go through :func:`~mol_drum.run.blocks.solve_many` in batches of
``batch`` scenes (``validation/benchmark/predict.py`` measures the gain against one solve
each).
"""

from __future__ import annotations

import dataclasses
import inspect
import time
from dataclasses import dataclass

import numpy as np

from .._checks import require_choice, require_number
from ..analysis.observables import OBSERVABLES
from ..batch.around import draw, fit_ties, scene_covariance, scene_parameters
from ..batch.executor import map_values
from ..model import paths
from ..model.params import Observe
from ..numerics.integrators import IntegrationError
from ..run.blocks import solve_many

__all__ = ["Prediction", "predict", "METHODS"]

#: The ways :func:`predict` propagates the fit's covariance.
METHODS = ("linear", "sample")


@dataclass(frozen=True)
class Prediction:
    """An observable of a fitted scene with the sd propagated from the fit.

    Attributes
    ----------
    measure : str
        The observable's name in the registry (or the callable's name).
    unit : str
    value : float
        The observable of the fitted scene itself, solved on its own (as
        ``solve(scene, grid, solver=...)`` would).
    stderr : float
        Its sd from the fit's covariance of the scene parameters (parameter uncertainty
        only: not the grid's bias, nor a wrong model).
    samples : ndarray or None
        ``method="sample"``: the observable of every draw (nan where it is nan, e.g. not
        within the run, or where the draw's run failed); None for ``"linear"``.
    method : str
    parameters : tuple of str
        The scene parameters propagated.
    gradient : dict or None
        ``"linear"``: d value / d parameter (unit per parameter unit).
    duration : float
        Of the runs (h).
    n_solves : int
    wall_s : float
    failed : int
        Draws whose run failed or whose observable is nan (``"sample"``), left out of the sd.
    systematic : float
        The modelling choices' share (:meth:`with_systematics`; nan until then).
    systematic_shifts : dict or None
        Variant -> the value's first-order shift under that variant's refit.
    """

    measure: str
    unit: str
    value: float
    stderr: float
    samples: np.ndarray | None
    method: str
    parameters: tuple
    gradient: dict | None
    duration: float
    n_solves: int
    wall_s: float
    failed: int = 0
    systematic: float = float("nan")
    systematic_shifts: dict | None = None

    @property
    def total_stderr(self) -> float:
        """sqrt(stderr^2 + systematic^2) (nan before :meth:`with_systematics`)."""
        return float(np.hypot(self.stderr, self.systematic))

    def with_systematics(self, systematics) -> "Prediction":
        """This prediction with the systematic variants' share of it, to first order.

        Each variant of a fit's :meth:`~mol_drum.inverse.result.FitResult.systematics` shifts
        the fitted scene parameters by delta_v; the value shifts by g . delta_v (g the
        ``"linear"`` gradient), and ``systematic`` is the root mean square over the variants,
        as :class:`~mol_drum.inverse.systematics.Systematics` takes it for a parameter (a
        variant whose shift of a propagated parameter is nan is left out).

        Parameters
        ----------
        systematics : Systematics
            Of the fit this prediction was made from (its ``shifts``).

        Returns
        -------
        Prediction
            With ``systematic``, ``systematic_shifts`` and so ``total_stderr`` set.

        Raises
        ------
        ValueError
            No gradient (``method="sample"``: predict with ``"linear"``), or no variant
            with a shift of every propagated parameter.
        """
        if self.gradient is None:
            raise ValueError("with_systematics needs the gradient of method='linear', not "
                             f"method={self.method!r}")
        shifts = {}
        for variant, delta in getattr(systematics, "shifts", {}).items():
            dv = sum(g * delta.get(n, np.nan) for n, g in self.gradient.items())
            if np.isfinite(dv):
                shifts[variant] = float(dv)
        if not shifts:
            raise ValueError("systematics holds no variant that shifts every propagated "
                             f"parameter ({', '.join(self.gradient)})")
        spread = float(np.sqrt(np.mean(np.square(list(shifts.values())))))
        return dataclasses.replace(self, systematic=spread, systematic_shifts=shifts)

    @property
    def mean(self) -> float:
        """The samples' mean (``"sample"``; nan for ``"linear"``): against ``value`` it shows
        the observable's curvature over the uncertainty."""
        if self.samples is None:
            return float("nan")
        finite = self.samples[np.isfinite(self.samples)]
        return float(finite.mean()) if finite.size else float("nan")

    def summary(self) -> str:
        """One line of value ± sd with how it was made, and the gradient or the samples."""
        unit = f" {self.unit}" if self.unit else ""
        lines = [f"{self.measure} after {self.duration:g} h: {self.value:.4g} ± "
                 f"{self.stderr:.2g}{unit} ({self.method}, from the fit's covariance of "
                 f"{len(self.parameters)} scene parameter(s); {self.n_solves} solves, "
                 f"{self.wall_s:.1f} s)"]
        if self.gradient is not None:
            lines += [f"  d/d {n}: {g:+.4g}" for n, g in self.gradient.items()]
        if self.samples is not None:
            lines.append(f"  {self.samples.size} draws: mean {self.mean:.4g}, "
                         f"{self.failed} failed or nan (left out)")
        if self.systematic_shifts:
            top = max(self.systematic_shifts, key=lambda k: abs(self.systematic_shifts[k]))
            lines.append(f"  systematic ± {self.systematic:.2g}{unit} from "
                         f"{len(self.systematic_shifts)} variant(s) (largest "
                         f"{self.systematic_shifts[top]:+.2g}, {top}): total ± "
                         f"{self.total_stderr:.2g}{unit}")
        return "\n".join(lines)


def predict(fit_result, measure, duration: float | None = None, n: int | None = None,
            method: str = "linear", seed=None, executor=None, *, samples=None, grid=None,
            solver=None, observe: Observe | None = None, batch: int = 16,
            **measure_options) -> Prediction:
    """The observable ``measure`` of the fitted scene after ``duration`` h, with its sd.

    Parameters
    ----------
    fit_result : FitResult
        Or any object with ``scene``, ``values``, ``covariance`` (and ``settings``).
    measure : str or callable
        A name of :data:`~mol_drum.analysis.observables.OBSERVABLES` (e.g.
        ``"uniform_time"``), or a picklable ``Result -> float``.
    duration : float, optional
        Of the runs (h), > 0; default the fitted scene's.
    n : int, optional
        ``"sample"``: the number of draws (default 64, or every row of ``samples``).
    method : {"linear", "sample"}
        How the covariance is propagated (see the module's docstring).
    seed : int, optional
        Of the draws.
    executor : concurrent.futures.Executor, optional
        Runs the batches (serial when None).
    samples : array_like or posterior, optional
        ``"sample"`` from a posterior instead of the Gaussian: shape (m, p) with one column
        per scene parameter (:func:`~mol_drum.batch.around.scene_parameters` order), or
        (m, len(values)) with one per fitted value (the camera's columns are dropped); or an
        object with ``samples`` (m, k) and ``names`` (its k columns). The first ``n`` rows
        are used.
    grid, solver : optional
        Of the runs; default those the fitted values hold for (the polish's, else the
        fit's: ``settings.fitted_method()``).
    observe : Observe, optional
        What the runs keep; default the fitted scene's (the data's row interval).
    batch : int
        Scenes per :func:`~mol_drum.run.blocks.solve_many` run (default 16; 1: one solve each).
    **measure_options
        Passed to the observable (``tol=0.05`` for ``uniform_time``).

    Returns
    -------
    Prediction

    Raises
    ------
    ValueError
        An unknown observable or option, a bad ``method``, ``duration``, ``n`` or
        ``samples``, or a fitted scene whose run fails.
    """
    start = time.perf_counter()
    method = require_choice("method", method, METHODS)
    fn, name, unit = _measure(measure, measure_options)
    base = _base_scene(fit_result, duration, observe)
    names = scene_parameters(fit_result)
    cov = scene_covariance(fit_result, names)
    theta0 = np.array([float(fit_result.values[k]) for k in names])
    run = _Runner(fn, measure_options, *_method_of(fit_result, grid, solver),
                  fit_ties(fit_result), names, require_number("batch", batch, 1, integer=True))
    if method == "linear":
        value, stderr, gradient, n_solves = _linear(run, base, theta0, cov, executor)
        sampled, failed = None, 0
    else:
        thetas = _draws(fit_result, names, n, seed, samples)
        out = run(base, np.vstack([theta0, thetas]), executor)
        value, sampled = out[0], out[1:]
        finite = sampled[np.isfinite(sampled)]
        failed = int(sampled.size - finite.size)
        stderr = float(finite.std(ddof=1)) if finite.size > 1 else float("nan")
        gradient, n_solves = None, 1 + len(thetas)
    if not np.isfinite(value):
        raise ValueError(f"{name} of the fitted scene is nan after {base.duration:g} h (not "
                         "within the run?): raise duration")
    return Prediction(name, unit, float(value), float(stderr), sampled, method, tuple(names),
                      gradient, float(base.duration), n_solves, time.perf_counter() - start,
                      failed)


def _measure(measure, options: dict):
    """(fn, name, unit) of ``measure``; the options checked against fn's signature."""
    if isinstance(measure, str):
        if measure not in OBSERVABLES:
            raise ValueError(f"measure = {measure!r} is not an observable; have "
                             f"{[k for k, o in OBSERVABLES.items() if not o.cost]}")
        obs = OBSERVABLES[measure]
        fn, name, unit = obs.fn, measure, obs.unit
    elif callable(measure):
        fn, name, unit = measure, getattr(measure, "__name__", type(measure).__name__), ""
    else:
        raise ValueError(f"measure must be a name of OBSERVABLES or a callable Result -> "
                         f"float, got {measure!r}")
    try:
        inspect.signature(fn).bind(None, **options)
    except TypeError as exc:
        raise ValueError(f"options {sorted(options)} do not fit {name}: {exc}") from None
    except ValueError:
        pass                                       # no signature to check (a builtin)
    return fn, name, unit


def _base_scene(fit_result, duration, observe):
    """The fitted scene run for ``duration`` h, keeping ``observe``."""
    scene = fit_result.scene
    if duration is not None:
        scene = scene.replace(duration=require_number("duration", duration, 0.0,
                                                      lo_open=True, unit="h"))
    if observe is not None:
        if not isinstance(observe, Observe):
            raise ValueError(f"observe must be an Observe, got {type(observe).__name__}")
        scene = scene.replace(observe=observe)
    return scene


def _method_of(fit_result, grid, solver):
    """(grid, solver) of the runs: given, else those the fitted values hold for."""
    settings = getattr(fit_result, "settings", None)
    g, s = settings.fitted_method() if settings is not None else (None, None)
    return (g if grid is None else grid), (s if solver is None else solver)


def _linear(run, base, theta0, cov, executor):
    """(value, sd, gradient, solves) by central differences with steps of one sd."""
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    moved = [k for k in range(sd.size) if sd[k] > 0]
    thetas = [theta0]
    for k in moved:
        for sign in (1.0, -1.0):
            thetas.append(theta0 + sign * sd[k] * np.eye(sd.size)[k])
    out = run(base, np.array(thetas), executor)
    g = np.zeros(sd.size)
    for j, k in enumerate(moved):
        plus, minus = out[1 + 2 * j], out[2 + 2 * j]
        if np.isfinite(plus) and np.isfinite(minus):
            g[k] = (plus - minus) / (2 * sd[k])
        elif np.isfinite(plus) or np.isfinite(minus):    # one side invalid: one-sided
            g[k] = (plus - out[0]) / sd[k] if np.isfinite(plus) else (out[0] - minus) / sd[k]
        else:
            g[k] = np.nan
    stderr = float(np.sqrt(max(g @ cov @ g, 0.0))) if np.all(np.isfinite(g)) else float("nan")
    return out[0], stderr, {run.names[k]: float(g[k]) for k in range(sd.size)}, len(thetas)


def _draws(fit_result, names, n, seed, samples) -> np.ndarray:
    """The parameter vectors of ``"sample"``: Gaussian draws, or rows of ``samples``."""
    if samples is None:
        return draw(fit_result, 64 if n is None else n, seed, names)[1]
    every = list(fit_result.values)
    if hasattr(samples, "samples"):              # a posterior: its draws and their names
        every = list(getattr(samples, "names", every))
        samples = samples.samples
    s = np.asarray(samples, dtype=float)
    missing = [k for k in names if k not in every]
    if missing:
        raise ValueError(f"samples has no column for {missing}")
    if s.ndim == 2 and s.shape[1] == len(every):
        s = s[:, [every.index(k) for k in names]]
    if s.ndim != 2 or s.shape[1] != len(names) or s.shape[0] < 2:
        raise ValueError(f"samples must be an array of at least 2 rows and {len(names)} "
                         f"columns ({', '.join(names)}) or {len(every)} (every fitted value), "
                         f"got shape {s.shape}")
    if n is not None:
        s = s[: require_number("n", n, 2, integer=True)]
    return s


class _Runner:
    """The observable at many parameter vectors, in batches of solve_many (picklable)."""

    def __init__(self, fn, options, grid, solver, tie, names, batch):
        self.fn, self.options, self.grid, self.solver = fn, options, grid, solver
        self.tie, self.names, self.batch = tie, list(names), batch

    def scene(self, base, theta):
        return paths.apply_ties(base.replace(**dict(zip(self.names, map(float, theta)))),
                                self.tie)

    def __call__(self, base, thetas, executor) -> np.ndarray:
        """The observable at every row of ``thetas``: nan where the scene is invalid or its
        run fails (the fitted scene's own failure is raised)."""
        scenes = []
        for k, theta in enumerate(thetas):
            try:
                scenes.append(self.scene(base, theta))
            except ValueError:
                if k == 0:
                    raise
                scenes.append(None)
        # the fitted scene on its own: a batch shares its step sizes, which moves an
        # observable at the solver's tolerance (0.03 h of uniform_time at rtol 1e-3)
        rest = [s for s in scenes[1:] if s is not None]
        chunks = [scenes[:1]] + [rest[i:i + self.batch] for i in range(0, len(rest),
                                                                        self.batch)]
        values = iter([v for chunk in map_values(self.measure_chunk, chunks, executor)
                       for v in chunk])
        return np.array([np.nan if s is None else next(values) for s in scenes])

    def measure_chunk(self, scenes) -> list:
        """The observable of each scene: one solve_many, else one solve each."""
        try:
            results = solve_many(scenes, self.grid, solver=self.solver)
        except (IntegrationError, ValueError):       # one bad block: each on its own
            results = []
            for s in scenes:
                try:
                    results.append(solve_many([s], self.grid, solver=self.solver)[0])
                except (IntegrationError, ValueError):
                    results.append(None)
        return [float("nan") if r is None else float(self.fn(r, **self.options))
                for r in results]
