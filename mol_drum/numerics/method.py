"""How to solve a scene: the scheme, the integrator with its options and its tolerances, as
one value.

:class:`Solver` is what ``solve(solver=)``, ``sweep(solver=)``, ``fit(solver=)``, the
``[solver]`` table of a scene file and ``Result.solver`` hold. It is the whole method: a
registry name and the options of its factory (scipy's ``solve_ivp(method=, **options)``,
kept as a value), so that a saved run reruns from it and nothing searches the registry.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from ..model.meta import ParameterError, Range, Table, param, validate
from ..model.params import DictRoundTrip
from .integrators import (
    DEFAULT_ATOL,
    DEFAULT_INTEGRATOR,
    DEFAULT_RTOL,
    INTEGRATORS,
    Integrator,
    canonical_name,
    get_integrator,
    integrator_spec,
)
from .schemes import DEFAULT_SCHEME, SCHEMES

__all__ = ["Solver"]


@dataclass(frozen=True)
class Solver(DictRoundTrip):
    """How to solve a scene: the ``[solver]`` table of a scene file.

    Parameters
    ----------
    scheme : str
        Advection scheme, one of :data:`mol_drum.numerics.schemes.SCHEMES` (default "rational3").
    integrator : str
        Time integrator, one of :data:`mol_drum.numerics.integrators.INTEGRATORS` (default
        "cvode"); an alias is stored as its canonical name ("cvode-gmres-radial" is
        "cvode"). An :class:`~mol_drum.numerics.integrators.Integrator` instance is
        deprecated: it is stored as the name and options it was built from, and refused
        when no registered name builds it.
    rtol, atol : float
        Integrator tolerances, 0 < tol < 1 (defaults 1e-3 and 1e-6; phi is dimensionless).
    options : mapping, optional
        Keyword options of the integrator's factory (``{"krylov_dim": 10}``), checked by
        building the integrator; held as a read-only, hashable
        :class:`~mol_drum.model.meta.Table`. A scene file writes them as
        ``options = {krylov_dim = 10}`` (or a ``[solver.options]`` table).
    """

    scheme: str = param(DEFAULT_SCHEME, kind="str", unit="", label="scheme",
                        choices=SCHEMES, meaning="advection scheme")
    integrator: str = param(DEFAULT_INTEGRATOR, kind="str", unit="", label="integrator",
                            choices=INTEGRATORS, meaning="time integrator",
                            constraint="\"expm\" needs a linear scheme")
    rtol: float = param(DEFAULT_RTOL, kind="float", unit="", label="rtol",
                        bounds=Range(0, 1, lo_open=True, hi_open=True),
                        meaning="relative tolerance of the integrator")
    atol: float = param(DEFAULT_ATOL, kind="float", unit="", label="atol",
                        bounds=Range(0, 1, lo_open=True, hi_open=True),
                        meaning="absolute tolerance of the integrator; phi is dimensionless")
    options: Table = param(Table(), kind="table", unit="", label="options",
                           meaning="options of the integrator's factory, e.g. "
                                   "{krylov_dim = 10}",
                           constraint="keywords the integrator takes")

    def __post_init__(self):
        if isinstance(self.integrator, Integrator):
            self._from_instance()
        validate(self)
        object.__setattr__(self, "integrator", canonical_name(self.integrator))
        if self.options:
            try:
                get_integrator(self.integrator, **self.options)
            except ValueError as exc:
                raise ParameterError(f"options of integrator {self.integrator!r}: {exc}",
                                     "options") from None
        if self.integrator == "expm" and not SCHEMES[self.scheme].is_linear:
            linear = sorted(k for k, v in SCHEMES.items() if v.is_linear)
            raise ParameterError(f"integrator 'expm' (exp(A t) phi_0) needs a linear scheme, "
                                 f"one of {linear}; got scheme {self.scheme!r}", "integrator")

    def _from_instance(self):
        """The deprecated ``integrator=<Integrator instance>``: its name and options."""
        warnings.warn("Solver(integrator=<Integrator instance>) is deprecated: give the "
                      "registry name and its options, Solver(integrator=name, options={...})",
                      DeprecationWarning, stacklevel=4)
        spec = integrator_spec(self.integrator)
        if spec is None:
            raise ParameterError(f"the integrator {self.integrator!r} is not built by any "
                                 "entry of mol_drum.INTEGRATORS, so a Solver cannot name it "
                                 "(a saved run could not be repeated); register its class "
                                 "in mol_drum.numerics.integrators.INTEGRATORS", "integrator")
        if self.options:
            raise ParameterError("options cannot be given with an Integrator instance",
                                 "options")
        object.__setattr__(self, "integrator", spec[0])
        object.__setattr__(self, "options", spec[1])

    @property
    def integrator_name(self) -> str:
        """The registry name of :attr:`integrator` (the same value; kept for old code)."""
        return self.integrator

    def build_integrator(self, **options) -> Integrator:
        """The integrator instance, ``INTEGRATORS[integrator](**self.options)``.

        ``options`` (deprecated: put them in :attr:`options`) are added to those.
        """
        if options:
            warnings.warn("Solver.build_integrator(**options) is deprecated: use "
                          "Solver(options=...)", DeprecationWarning, stacklevel=2)
        return get_integrator(self.integrator, **{**self.options, **options})

    def to_dict(self) -> dict:
        """The fields as plain values (``options`` as a dict), for JSON and scene files."""
        out = super().to_dict()
        out["options"] = dict(self.options)
        return out
