"""Time integrators by name.

``INTEGRATORS`` maps a name to an :class:`IntegratorSpec`, a class and the options that
configure it; the contract a backend fulfils is the docstring of
:class:`~mol_drum.numerics.integrators.base.Integrator`. An integrator's identity is a
registry name and the options given to its factory: exactly what
:class:`~mol_drum.numerics.method.Solver` holds (``integrator``, ``options``) and a saved run
records, so nothing ever searches the registry for a name.

To add a backend: a module beside ``cvode.py`` with an ``Integrator`` subclass, and one entry
here, ``"name": IntegratorSpec(MyIntegrator, {...options...})``.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field

from ..._checks import require_choice
from .base import IntegrationError, Integrator
from .cvode import CVODEIntegrator, superlu_available
from .expm import ExpmIntegrator
from .scipy_bdf import ScipyBDFIntegrator

__all__ = ["INTEGRATORS", "IntegratorSpec", "DEFAULT_INTEGRATOR", "DEFAULT_RTOL",
           "DEFAULT_ATOL", "get_integrator", "canonical_name", "factory_options",
           "integrator_spec", "Integrator", "IntegrationError", "CVODEIntegrator",
           "ScipyBDFIntegrator", "ExpmIntegrator", "superlu_available"]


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

def canonical_name(name: str) -> str:
    """The registry name a run records for ``name``: an alias's canonical entry, else
    ``name`` itself (ValueError for a name that is not registered)."""
    spec = INTEGRATORS.get(name) if isinstance(name, str) else None
    if spec is None:        # not registered: require_choice raises, naming the registry
        require_choice("integrator", name, sorted(INTEGRATORS))
    return spec.alias_of or name


def get_integrator(name: str | Integrator = DEFAULT_INTEGRATOR, **options) -> Integrator:
    """An integrator instance: ``INTEGRATORS[name](**options)``, checked.

    A built instance carries ``instance.spec = (canonical name, options)``: what it was
    built from, which is what a :class:`~mol_drum.numerics.method.Solver` holds. An
    Integrator instance given as ``name`` is returned as is (deprecated: give a name and
    options).

    Raises
    ------
    ValueError
        Unknown name, an unknown or bad option, or options given with an instance.
    """
    if isinstance(name, Integrator):
        if options:
            raise ValueError("options cannot be given with an Integrator instance")
        return name
    canonical = canonical_name(name)
    spec = INTEGRATORS[name]
    allowed = factory_options(name)
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} of integrator {name!r}; "
                         f"allowed: {allowed or 'none'}")
    instance = spec(**options)
    instance.spec = (canonical, dict(options))
    return instance


def factory_options(name: str) -> list[str]:
    """The keyword options the factory of ``INTEGRATORS[name]`` takes."""
    return [p for p, s in inspect.signature(INTEGRATORS[name].cls).parameters.items()
            if s.kind is s.KEYWORD_ONLY or s.kind is s.POSITIONAL_OR_KEYWORD]


def integrator_spec(integrator: Integrator) -> tuple[str, dict] | None:
    """The registry name and options an integrator instance was built from, or None.

    The stamp of :func:`get_integrator`. An instance built by hand has none; it is read as
    the first registered name of its class whose entry sets no options, with the options
    of :meth:`Integrator.config` that differ from the class's defaults
    (``CVODEIntegrator(linsolver="band")`` is ``("cvode", {"linsolver": "band"})``); None
    for a class that is not registered or that does not keep its options as attributes.
    Only the deprecated ``Solver(integrator=<instance>)`` needs this: a Solver holds the
    name and options themselves.
    """
    spec = getattr(integrator, "spec", None)
    if spec is not None:
        return spec
    name = next((n for n, s in INTEGRATORS.items() if s.cls is type(integrator)
                 and not s.options and s.alias_of is None), None)
    try:
        config = integrator.config()
    except AttributeError:
        return None
    if name is None:
        return None
    defaults = {p: s.default for p, s in inspect.signature(type(integrator)).parameters.items()}
    options = {k: v for k, v in config.items() if defaults.get(k) != v}
    for key in list(options):           # drop what the others imply (band: no preconditioner)
        fewer = {k: v for k, v in options.items() if k != key}
        if type(integrator)(**fewer).config() == config:
            options = fewer
    return name, options
