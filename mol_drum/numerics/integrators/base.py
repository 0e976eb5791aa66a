"""The contract every time integrator fulfils."""

from __future__ import annotations

import abc
import functools
import inspect
from typing import Callable, final

import numpy as np

__all__ = ["Integrator", "IntegrationError", "sample"]


class IntegrationError(RuntimeError):
    """The integrator failed before the end of the run.

    Attributes
    ----------
    t_reached : float
        Last time (h) the solution was reached.
    """

    def __init__(self, message: str, t_reached: float):
        super().__init__(f"{message} (integration stopped at t = {t_reached:.6g} h)")
        self.t_reached = t_reached


class Integrator(abc.ABC):
    """Advance dphi/dt = f(phi) from sample time to sample time.

    :meth:`integrate` is the sampling contract, written once (:func:`sample`): the state is
    handed to ``record`` at every sample time exactly once, checked finite first, and
    ``progress.update`` follows each sample. A backend only steps. To add one: subclass, set
    ``name`` (the family, used in messages), take options as keyword arguments of
    ``__init__`` (validated there, ValueError naming the option) and keep each as the
    attribute of the same name (:meth:`config` reads them back, so that a saved run can say
    how to rebuild the integrator), register a factory in
    :data:`mol_drum.numerics.integrators.INTEGRATORS`, and implement

    - ``_start(op, times, y0, rtol, atol) -> state``: set up a run from ``y0`` at
      ``times[0]`` (h; ``times`` are the sample times, ``times[-1]`` the end of the run);
      ``op`` is an :class:`~mol_drum.numerics.operator.Operator`: use ``op.rhs(y, out)`` for
      the right-hand side and ``op.A`` (constant sparse Jacobian, int32 indices),
      ``op.lband``/``op.uband`` or the radial face data (``op.Qr``, ``op.Gr``, see
      :mod:`.preconditioners`) as the method needs them; ``state`` is the backend's own;
    - ``_advance(state, t) -> y``: the solution at the next sample time ``t`` (h,
      increasing); ``y`` may be overwritten by the next call; raise
      :class:`IntegrationError` with the method's message and the time reached on failure
      (never return a partial run);
    - ``_stats(state) -> dict``: the work counters ``{"steps", "nfev", "njev", ...}`` (ints;
      add what else the method has, e.g. ``"nli"`` linear iterations, ``"npsolve"``);
    - ``memory_bytes(n, bandwidth) -> dict``: the memory of the method's own linear algebra
      beyond the per-unknown work that :mod:`mol_drum.run.budget` counts for every backend
      (state, operator, a few BDF vectors); the default charges a band direct solver, the
      most a typical implicit method needs.
    """

    name: str = ""

    def config(self) -> dict:
        """Every option of ``__init__`` with its value: what makes two instances the same."""
        return {k: getattr(self, k) for k in _options_of(type(self))}

    @final
    def integrate(self, op, y0: np.ndarray, times: np.ndarray, record: Callable,
                  progress, rtol: float, atol: float) -> dict:
        """Integrate from ``times[0]`` (where the state is ``y0``) through every sample time.

        Parameters
        ----------
        op : Operator
        y0 : ndarray, shape (n,)
        times : ndarray
            Sample times (h), increasing; ``times[0]`` is the initial time.
        record : callable
            ``record(t, y)``, called once at every entry of ``times`` (the observers decide
            what is kept; ``y`` may change after it returns). If it has an attribute
            ``block``, a backend that returns all samples at once (:meth:`_advance_all`)
            hands them over as ``record.block(times[1:], ys)`` after ``record(times[0], y0)``.
        progress : object with ``update(t, t_end)``
        rtol, atol : float
            (``atol`` may also be one value per unknown: a sensitivity run out of the
            error test, :func:`mol_drum.run.blocks.solve_sensitivities`)

        Returns
        -------
        dict
            The work counters of :meth:`_stats`.
        """
        y0 = np.asarray(y0, dtype=float)
        state = self._start(op, times, y0, rtol, atol)
        block = self._advance_all(state, times, y0)
        if block is None:
            sample(times, y0, lambda t: self._advance(state, t), record, progress, self.name)
        else:
            sample_block(times, y0, block, record, progress, self.name)
        return self._stats(state)

    @abc.abstractmethod
    def _start(self, op, times: np.ndarray, y0: np.ndarray, rtol: float, atol: float):
        """Set up a run; see the class docstring."""

    @abc.abstractmethod
    def _advance(self, state, t: float) -> np.ndarray:
        """The solution at the next sample time ``t`` (h)."""

    def _advance_all(self, state, times: np.ndarray, y0: np.ndarray) -> np.ndarray | None:
        """The solution at every sample time at once, shape (len(times), n), or None.

        Optional: a backend that can run the whole sampling loop in compiled code (one call
        instead of one per sample) returns the block, whose row 0 is ``y0``; the samples are
        then recorded from it in order, as :meth:`_advance` would have handed them over.
        The default, None, means sample by sample.
        """
        return None

    @abc.abstractmethod
    def _stats(self, state) -> dict:
        """The work counters of the run."""

    def memory_bytes(self, n: int, bandwidth: int) -> dict:
        """Bytes of this method's own linear algebra for ``n`` unknowns, by part.

        Parameters
        ----------
        n : int
            Unknowns of the run.
        bandwidth : int
            Half bandwidth of the Jacobian (cells of one radial line, ``grid.n_r``).

        Returns
        -------
        dict
            ``{part: (bytes, what sets it)}``; :func:`mol_drum.run.budget.estimate_memory`
            adds them to its estimate. This default: a band LU of ``2 bandwidth + 1``
            diagonals and its factor (a backend that needs less says so by overriding).
        """
        return {"band Jacobian": (2 * 8 * (3 * bandwidth + 1) * n,
                                  f"integrator {self.name or type(self).__name__} (a band "
                                  f"solver assumed: bandwidth {bandwidth} over {n:,} unknowns)")}

    def min_steps(self, speed: float, duration: float, dx: float) -> float:
        """A lower bound of the internal steps of a run whose fastest axial speed is
        ``speed`` (mm/h) for ``duration`` (h) on cells ``dx`` (mm) long; 0 when the method
        knows none. :func:`mol_drum.run.budget.check_steps` refuses a run whose bound
        exceeds the method's ``max_steps``."""
        return 0.0

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r})"


@functools.cache
def _options_of(cls) -> tuple[str, ...]:
    """The keyword options of ``cls.__init__`` (read once per class: every solve asks)."""
    params = inspect.signature(cls.__init__).parameters
    return tuple(k for k, p in params.items()
                 if k != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))


def sample(times, y0, advance: Callable, record: Callable, progress, label: str) -> None:
    """The sampling loop: record ``y0`` at ``times[0]``, then, for each later sample time
    ``t``, ``y = advance(t)``, check it is finite, ``record(t, y)``, ``progress.update``.

    Shared by :meth:`Integrator.integrate` and the explicit baseline
    (:mod:`mol_drum.verification.baseline`).

    Raises
    ------
    IntegrationError
        ``advance`` returned a non-finite value (``label`` names the method).
    """
    t_end = float(times[-1])
    t0 = float(times[0])
    record(t0, y0)
    progress.update(t0, t_end)
    for t in np.asarray(times, dtype=float)[1:].tolist():
        y = advance(t)
        if not np.isfinite(y).all():
            raise IntegrationError(f"{label} returned non-finite values", t)
        record(t, y)
        progress.update(t, t_end)


def sample_block(times, y0, ys: np.ndarray, record: Callable, progress, label: str) -> None:
    """:func:`sample` for a backend that returned every sample at once: ``ys`` (len(times),
    n), row 0 the initial state. The rows are checked finite first, then recorded in order
    (by ``record.block`` where the recorder has it) and reported to ``progress``.

    Raises
    ------
    IntegrationError
        A row is not finite (at the first such sample time).
    """
    times = np.asarray(times, dtype=float)
    finite = np.isfinite(ys[1:]).all(axis=1)
    if not finite.all():
        raise IntegrationError(f"{label} returned non-finite values",
                               float(times[1:][~finite][0]))
    t_end = float(times[-1])
    record(float(times[0]), y0)
    block = getattr(record, "block", None)
    if block is not None:
        block(times[1:], ys[1:])
    else:
        for t, y in zip(times[1:].tolist(), ys[1:]):
            record(t, y)
    for t in times.tolist():
        progress.update(t, t_end)
