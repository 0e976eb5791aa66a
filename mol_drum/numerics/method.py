"""How to solve a scene: the scheme, the integrator and its tolerances, as one value."""

from __future__ import annotations

from dataclasses import dataclass

from ..model.meta import ParameterError, Range, param, validate
from ..model.params import _DictRoundTrip
from .integrators import DEFAULT_ATOL, DEFAULT_INTEGRATOR, DEFAULT_RTOL, INTEGRATORS
from .schemes import DEFAULT_SCHEME, SCHEMES

__all__ = ["Solver"]


@dataclass(frozen=True)
class Solver(_DictRoundTrip):
    """How to solve a scene: the ``[solver]`` table of a scene file.

    Parameters
    ----------
    scheme : str
        Advection scheme, one of :data:`mol_drum.numerics.schemes.SCHEMES` (default "rational3").
    integrator : str
        Time integrator, one of :data:`mol_drum.numerics.integrators.INTEGRATORS` (default "cvode").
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
        validate(self)
        if self.integrator == "expm" and not SCHEMES[self.scheme].is_linear:
            linear = sorted(k for k, v in SCHEMES.items() if v.is_linear)
            raise ParameterError(f"integrator 'expm' (exp(A t) phi_0) needs a linear scheme, "
                                 f"one of {linear}; got scheme {self.scheme!r}", "integrator")
