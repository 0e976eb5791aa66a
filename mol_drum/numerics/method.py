"""How to solve a scene: the scheme, the integrator and its tolerances, as one value.

:class:`Solver` is what ``solve(solver=)``, ``sweep(solver=)``, ``fit(solver=)``, the
``[solver]`` table of a scene file and ``Result.solver`` hold.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..model.meta import ParameterError, Range, param, validate
from ..model.params import DictRoundTrip as _DictRoundTrip
from .integrators import (
    DEFAULT_ATOL,
    DEFAULT_INTEGRATOR,
    DEFAULT_RTOL,
    INTEGRATORS,
    Integrator,
    get_integrator,
    integrator_spec,
)
from .schemes import DEFAULT_SCHEME, SCHEMES

__all__ = ["Solver"]


@dataclass(frozen=True)
class Solver(_DictRoundTrip):
    """How to solve a scene: the ``[solver]`` table of a scene file.

    Parameters
    ----------
    scheme : str
        Advection scheme, one of :data:`mol_drum.numerics.schemes.SCHEMES` (default "rational3").
    integrator : str or Integrator
        Time integrator, one of :data:`mol_drum.numerics.integrators.INTEGRATORS` (default
        "cvode"), or an :class:`~mol_drum.numerics.integrators.Integrator` instance (a
        configuration beyond the registered names; a scene file cannot hold it).
    rtol, atol : float
        Integrator tolerances, 0 < tol < 1 (defaults 1e-3 and 1e-6; phi is dimensionless).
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

    def __post_init__(self):
        if isinstance(self.integrator, Integrator):
            validate(self, names=("scheme", "rtol", "atol"))
        else:
            validate(self)
        if self.integrator_name == "expm" and not SCHEMES[self.scheme].is_linear:
            linear = sorted(k for k, v in SCHEMES.items() if v.is_linear)
            raise ParameterError(f"integrator 'expm' (exp(A t) phi_0) needs a linear scheme, "
                                 f"one of {linear}; got scheme {self.scheme!r}", "integrator")

    @property
    def integrator_name(self) -> str:
        """The registry name of :attr:`integrator` ("" for an unregistered instance)."""
        if isinstance(self.integrator, Integrator):
            spec = integrator_spec(self.integrator)
            return spec[0] if spec else ""
        return self.integrator

    def build_integrator(self, **options) -> Integrator:
        """The integrator instance (``options`` go to its factory; none with an instance)."""
        return get_integrator(self.integrator, **options)

    def recorded(self, integrator: Integrator) -> "Solver":
        """This Solver as a run records it, having used ``integrator``: by its registry
        name when that rebuilds it (an alias becomes its canonical name), else the
        instance itself."""
        spec = integrator_spec(integrator)
        if spec is not None and not spec[1]:
            return replace(self, integrator=spec[0])
        return replace(self, integrator=integrator)

    def repeatable(self, name: str | None = None) -> "Solver":
        """This Solver with an integrator a scene file can hold: a registry name.

        Parameters
        ----------
        name : str, optional
            A registry name to write instead (e.g. the alias the user typed); it must have
            the same configuration as :attr:`integrator`.

        Raises
        ------
        ValueError
            The integrator is not registered, needs options besides its name, or is not
            the one ``name`` builds: a saved scene.toml would rerun another method.
        """
        spec = integrator_spec(get_integrator(self.integrator))
        if spec is None:
            raise ValueError(f"the integrator of this run, {self.integrator!r}, is not one "
                             "of mol_drum.INTEGRATORS, so a saved scene.toml could not "
                             "repeat it; refusing to save")
        if spec[1]:
            raise ValueError(f"the integrator of this run is {spec[0]!r} with options "
                             f"{spec[1]}, which the [solver] table of scene.toml cannot hold "
                             "(it names the integrator only), so a rerun would use another "
                             "method; refusing to save (solve with a registered integrator "
                             "without options to save the run)")
        if name is None or name == spec[0]:
            return replace(self, integrator=spec[0])
        if integrator_spec(get_integrator(name)) != spec:
            raise ValueError(f"integrator {name!r} is not the integrator of this run, "
                             f"{spec[0]!r} ({self.integrator!r}); refusing to save it")
        return replace(self, integrator=name)
