"""Time integrators by name.

``INTEGRATORS`` maps a name to an :class:`IntegratorSpec`, a class and the options that
configure it; the contract a backend fulfils is the docstring of
:class:`~mol_drum.numerics.integrators.base.Integrator`. An integrator's identity is its
*spec* (:func:`integrator_spec`): the registry name and the options beyond that name's
configuration, what a saved run must record to be repeated. :func:`get_integrator` stamps it
on the instance it builds (``instance.spec``), so a solve never searches for it.

To add a backend: a module beside ``cvode.py`` with an ``Integrator`` subclass, and one entry
here, ``"name": IntegratorSpec(MyIntegrator, {...options...})``.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field

from .base import IntegrationError, Integrator
from .cvode import CVODEIntegrator, superlu_available
from .expm import ExpmIntegrator
from .scipy_bdf import ScipyBDFIntegrator

__all__ = ["INTEGRATORS", "IntegratorSpec", "DEFAULT_INTEGRATOR", "DEFAULT_RTOL",
           "DEFAULT_ATOL", "get_integrator", "integrator_spec", "Integrator",
           "IntegrationError", "CVODEIntegrator", "ScipyBDFIntegrator", "ExpmIntegrator",
           "superlu_available"]


@dataclass(frozen=True)
class IntegratorSpec:
    """A registered configuration: ``cls(**options)``; ``alias_of`` names the canonical
    entry of the same configuration (a saved run records that name)."""

    cls: type
    options: dict = field(default_factory=dict)
    alias_of: str | None = None

    def __call__(self, **options) -> Integrator:
        return self.cls(**{**self.options, **options})


#: name -> :class:`IntegratorSpec`. "cvode-gmres-radial" is another name for the
#: configuration of "cvode"; both work, and a run made with it records "cvode".
INTEGRATORS = {
    "cvode": IntegratorSpec(CVODEIntegrator),
    "cvode-gmres-radial": IntegratorSpec(CVODEIntegrator, alias_of="cvode"),
    "cvode-gmres": IntegratorSpec(CVODEIntegrator, {"linsolver": "gmres",
                                                    "preconditioner": None}),
    "cvode-band": IntegratorSpec(CVODEIntegrator, {"linsolver": "band"}),
    "cvode-sparse": IntegratorSpec(CVODEIntegrator, {"linsolver": "sparse"}),
    "scipy-bdf": IntegratorSpec(ScipyBDFIntegrator),
    "expm": IntegratorSpec(ExpmIntegrator),
}

#: The defaults of :func:`mol_drum.solve`, chosen by the work-precision benchmark
#: (validation/benchmark/README.md): on the paper scene the errors are set by the grid, not
#: the tolerance, so rtol 1e-3 is as accurate as 1e-4 and faster.
DEFAULT_INTEGRATOR = "cvode"
DEFAULT_RTOL = 1e-3
DEFAULT_ATOL = 1e-6

_CONFIGS: dict = {}         # name -> config of INTEGRATORS[name]() (None: cannot be built)


def _config_of(name: str) -> dict | None:
    """The configuration a registered name builds, computed once per process."""
    if name not in _CONFIGS:
        try:
            _CONFIGS[name] = INTEGRATORS[name]().config()
        except ValueError:              # e.g. cvode-sparse without SuperLU_MT
            _CONFIGS[name] = None
    return _CONFIGS[name]


def get_integrator(name: str | Integrator = DEFAULT_INTEGRATOR, **options) -> Integrator:
    """An integrator instance: a registered name (with options) or an Integrator as is.

    A built instance carries its :func:`integrator_spec` as ``instance.spec``.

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
        spec = INTEGRATORS[name]
    except (KeyError, TypeError):
        raise ValueError(f"integrator must be one of {sorted(INTEGRATORS)}, "
                         f"got {name!r}") from None
    allowed = [p for p, s in inspect.signature(spec.cls).parameters.items()
               if s.kind is s.KEYWORD_ONLY or s.kind is s.POSITIONAL_OR_KEYWORD]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} of integrator {name!r}; "
                         f"allowed: {allowed or 'none'}")
    instance = spec(**options)
    instance.spec = _search(instance)
    return instance


def integrator_spec(integrator: Integrator) -> tuple[str, dict] | None:
    """The registry name and options that rebuild ``integrator``'s configuration, or None.

    The stamp of :func:`get_integrator` when there is one; otherwise the configuration
    (:meth:`Integrator.config`) is matched against the registered names of the same class:
    the one needing the fewest options wins, the first registered on a tie, aliases never.
    So an instance built by hand, ``CVODEIntegrator(linsolver="band")``, is
    ``("cvode-band", {})``. None when no registered name builds the class (a backend that
    is not in :data:`INTEGRATORS`) or the instance does not keep its options as attributes.
    """
    spec = getattr(integrator, "spec", None)
    if spec is not None:
        return spec
    return _search(integrator)


def _search(integrator: Integrator) -> tuple[str, dict] | None:
    try:
        config = integrator.config()
    except AttributeError:
        return None
    best = None
    for name, spec in INTEGRATORS.items():
        if spec.alias_of is not None or spec.cls is not type(integrator):
            continue
        base = _config_of(name)
        if base is None:
            continue
        options = {k: v for k, v in config.items() if base.get(k) != v}
        if best is None or len(options) < len(best[1]):
            best = (name, options)
    return best
