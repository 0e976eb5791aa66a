"""How to solve a scene: the scheme, the integrator and its tolerances, as one value."""

from __future__ import annotations

from dataclasses import dataclass

from .._checks import require_number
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

    scheme: str = DEFAULT_SCHEME
    integrator: str = DEFAULT_INTEGRATOR
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL

    def __post_init__(self):
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {sorted(SCHEMES)}, got {self.scheme!r}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {sorted(INTEGRATORS)}, "
                             f"got {self.integrator!r}")
        if self.integrator == "expm" and not SCHEMES[self.scheme].is_linear:
            linear = sorted(k for k, v in SCHEMES.items() if v.is_linear)
            raise ValueError(f"integrator 'expm' (exp(A t) phi_0) needs a linear scheme, one "
                             f"of {linear}; got scheme {self.scheme!r}")
        for name in ("rtol", "atol"):
            object.__setattr__(self, name, require_number(name, getattr(self, name), 0, 1,
                                                          lo_open=True, hi_open=True))
