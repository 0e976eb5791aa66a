"""The contract every time integrator fulfils."""

from __future__ import annotations

import abc
import inspect
from typing import Callable

import numpy as np

__all__ = ["Integrator", "IntegrationError"]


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

    To add a backend: subclass, set ``name`` (the family, used in messages), take options as
    keyword arguments of ``__init__`` (validated there, ValueError naming the option) and
    keep each as the attribute of the same name (:meth:`config` reads them back, so that a
    saved run can say how to rebuild the integrator), register a factory in
    :data:`mol_drum.numerics.integrators.INTEGRATORS`, and implement

    ``integrate(op, y0, times, record, progress, rtol, atol) -> dict``

    - ``op`` is an :class:`~mol_drum.operator.Operator`: use ``op.rhs(y, out)`` for the
      right-hand side and ``op.A`` (constant sparse Jacobian, int32 indices),
      ``op.radial``, ``op.lband``/``op.uband`` as the method needs them;
    - call ``record(t, y)`` once at every entry of ``times`` (h, increasing, times[0] the
      initial time, with ``y0`` there) and keep nothing else: the observers decide what is
      stored; ``y`` may be overwritten after ``record`` returns;
    - call ``progress.update(t, t_end)`` after each sample;
    - raise :class:`IntegrationError` with the method's message and the time reached on
      failure, never return a partial run;
    - return the work counters ``{"steps", "nfev", "njev", ...}`` (ints; add what else the
      method has, e.g. ``"nli"`` linear iterations, ``"npsolve"``).
    """

    name: str = ""

    def config(self) -> dict:
        """Every option of ``__init__`` with its value: what makes two instances the same."""
        params = inspect.signature(type(self).__init__).parameters
        return {k: getattr(self, k) for k, p in params.items()
                if k != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}

    @abc.abstractmethod
    def integrate(self, op, y0: np.ndarray, times: np.ndarray, record: Callable,
                  progress, rtol: float, atol: float) -> dict:
        """Integrate; see the class docstring for the contract."""

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r})"
