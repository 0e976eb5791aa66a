"""Time integrators by name.

``INTEGRATORS`` maps a name to a factory taking keyword options; the contract a backend
fulfils is the docstring of :class:`~mol_drum.integrators.base.Integrator`. An integrator's
identity is its *spec* (:func:`integrator_spec`): the registry name and the options that
rebuild its configuration, what a saved run must record to be repeated.
"""

from __future__ import annotations

import inspect
from functools import partial

from .base import IntegrationError, Integrator
from .cvode import CVODEIntegrator, superlu_available
from .expm import ExpmIntegrator
from .scipy_bdf import ScipyBDFIntegrator

__all__ = ["INTEGRATORS", "DEFAULT_INTEGRATOR", "DEFAULT_RTOL", "DEFAULT_ATOL", "get_integrator",
           "integrator_spec", "Integrator", "IntegrationError", "CVODEIntegrator", "ScipyBDFIntegrator", "ExpmIntegrator",
           "superlu_available"]

#: name -> factory(**options) -> Integrator. "cvode-gmres-radial" is another name for the
#: configuration of "cvode"; both work, and :func:`integrator_spec` calls it "cvode".
INTEGRATORS = {
    "cvode": CVODEIntegrator,
    "cvode-gmres-radial": CVODEIntegrator,
    "cvode-gmres": partial(CVODEIntegrator, linsolver="gmres", preconditioner=None),
    "cvode-band": partial(CVODEIntegrator, linsolver="band"),
    "cvode-sparse": partial(CVODEIntegrator, linsolver="sparse"),
    "scipy-bdf": ScipyBDFIntegrator,
    "expm": ExpmIntegrator,
}

#: The defaults of :func:`mol_drum.solve`, chosen by the work-precision benchmark
#: (validation/benchmark/README.md): on the paper scene the errors are set by the grid, not
#: the tolerance, so rtol 1e-3 is as accurate as 1e-4 and faster.
DEFAULT_INTEGRATOR = "cvode"
DEFAULT_RTOL = 1e-3
DEFAULT_ATOL = 1e-6


def get_integrator(name: str | Integrator = DEFAULT_INTEGRATOR, **options) -> Integrator:
    """An integrator instance: a registered name (with options) or an Integrator as is.

    Raises
    ------
    ValueError
        Unknown name, a bad option, or options given with an instance.
    """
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


def integrator_spec(integrator: Integrator) -> tuple[str, dict] | None:
    """The registry name and options that rebuild ``integrator``'s configuration, or None.

    The configuration is :meth:`Integrator.config`. Among the registered factories of the
    same class, the one needing the fewest options wins, the first registered on a tie: so
    an instance built by hand, ``CVODEIntegrator(linsolver="band")``, is
    ``("cvode-band", {})``, and ``get_integrator("cvode-gmres-radial")`` is
    ``("cvode", {})``. None when no registered factory builds the class (a backend that is
    not in :data:`INTEGRATORS`) or the instance does not keep its options as attributes.
    """
    try:
        config = integrator.config()
    except AttributeError:
        return None
    best = None
    for name, factory in INTEGRATORS.items():
        try:
            base = factory()
        except ValueError:              # e.g. cvode-sparse without SuperLU_MT
            continue
        if type(base) is not type(integrator):
            continue
        options = {k: v for k, v in config.items() if base.config().get(k) != v}
        if factory(**options).config() != config:
            continue
        if best is None or len(options) < len(best[1]):
            best = (name, options)
    return best
