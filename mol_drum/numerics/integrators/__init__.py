"""Time integrators by name.

``INTEGRATORS`` maps a name to a factory taking keyword options; the contract a backend
fulfils is the docstring of :class:`~mol_drum.integrators.base.Integrator`.
"""

from __future__ import annotations

import inspect
from functools import partial

from .base import IntegrationError, Integrator
from .cvode import CVODEIntegrator, superlu_available
from .expm import ExpmIntegrator
from .scipy_bdf import ScipyBDFIntegrator

__all__ = ["INTEGRATORS", "DEFAULT_INTEGRATOR", "DEFAULT_RTOL", "DEFAULT_ATOL", "get_integrator", "Integrator",
           "IntegrationError", "CVODEIntegrator", "ScipyBDFIntegrator", "ExpmIntegrator",
           "superlu_available"]

#: name -> factory(**options) -> Integrator
INTEGRATORS = {
    "cvode": CVODEIntegrator,
    "cvode-gmres-radial": partial(CVODEIntegrator, linsolver="gmres", preconditioner="radial"),
    "cvode-gmres": partial(CVODEIntegrator, linsolver="gmres", preconditioner=None),
    "cvode-band": partial(CVODEIntegrator, linsolver="band"),
    "cvode-sparse": partial(CVODEIntegrator, linsolver="sparse"),
    "scipy-bdf": ScipyBDFIntegrator,
    "expm": ExpmIntegrator,
}

#: The defaults of :func:`mol_drum.solve`, chosen by the work-precision benchmark
#: (validation/benchmark/README.md): on the paper scene the errors are set by the grid, not
#: the tolerance (vanleer on 345 x (16 + 12): 0.62 % diagram / 32.5 % field at rtol 1e-3
#: and at 1e-4 alike), and rtol 1e-3 is 1.3-1.5x faster than 1e-4.
DEFAULT_INTEGRATOR = "cvode"
DEFAULT_RTOL = 1e-3
DEFAULT_ATOL = 1e-6


def get_integrator(name: str | Integrator = DEFAULT_INTEGRATOR, **options) -> Integrator:
    """An integrator instance: a registered name (with options) or an Integrator as is."""
    if isinstance(name, Integrator):
        if options:
            raise ValueError("options cannot be given with an Integrator instance")
        return name
    try:
        factory = INTEGRATORS[name]
    except (KeyError, TypeError):
        raise ValueError(f"integrator must be one of {sorted(INTEGRATORS)}, "
                         f"got {name!r}") from None
    allowed = [p for p, spec in inspect.signature(factory).parameters.items()
               if spec.kind is spec.KEYWORD_ONLY or spec.kind is spec.POSITIONAL_OR_KEYWORD]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} of integrator {name!r}; "
                         f"allowed: {allowed or 'none'}")
    return factory(**options)
