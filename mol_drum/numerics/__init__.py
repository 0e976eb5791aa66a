"""How a scene is discretised and stepped: mesh, advection schemes, operator, integrators.

Layer 2 of the pipeline (model -> **numerics** -> run -> io -> analysis -> batch -> inverse
-> verification): it may import ``model`` and ``_checks`` only. Nothing here knows about
files, figures or many runs.

Main names:

.. autosummary::
   :nosignatures:

   ~mol_drum.numerics.grid.Grid
   ~mol_drum.numerics.grid.Mesh
   ~mol_drum.numerics.grid.DEFAULT_GRID
   ~mol_drum.numerics.method.Solver
   ~mol_drum.numerics.schemes.SCHEMES
   ~mol_drum.numerics.schemes.DEFAULT_SCHEME
   ~mol_drum.numerics.schemes.AdvectionScheme
   ~mol_drum.numerics.operator.assemble
   ~mol_drum.numerics.operator.Operator
   ~mol_drum.numerics.integrators.INTEGRATORS
   ~mol_drum.numerics.integrators.get_integrator
   ~mol_drum.numerics.integrators.base.Integrator
   ~mol_drum.numerics.integrators.IntegrationError
   ~mol_drum.numerics.initial.initial_field
   ~mol_drum.numerics.edges.edges_from_centres

:class:`Solver` (scheme, integrator, rtol, atol, options) is the one value of "how to
solve"; the grid (:class:`Grid`, cell counts) is the other half of a run's numerics.
Geometry lives in the mesh's face areas and volumes; face fluxes come from the stream
function, so the operator is divergence-free by construction.

How to extend:

- **An advection scheme**: one ``AdvectionScheme(...)`` entry in ``schemes.SCHEMES``
  fulfilling that class's contract (weights, optional limiter, declared ``order``,
  ``bounded``, ``reach``). Tests and the validation suite iterate ``SCHEMES``: nothing
  else to register.
- **An integrator**: a subclass of ``integrators.base.Integrator`` (``_start``,
  ``_advance``, ``_stats``; the sampling loop is the base class's) in its own module, and
  one ``IntegratorSpec(cls, options)`` entry in ``integrators.INTEGRATORS``.
"""

from .._lazy import lazy_exports

_EXPORTS = {
    "Grid": ".grid", "Mesh": ".grid", "DEFAULT_GRID": ".grid", "Solver": ".method",
    "SCHEMES": ".schemes", "DEFAULT_SCHEME": ".schemes", "AdvectionScheme": ".schemes",
    "get_scheme": ".schemes", "assemble": ".operator", "Operator": ".operator",
    "INTEGRATORS": ".integrators", "IntegratorSpec": ".integrators",
    "DEFAULT_INTEGRATOR": ".integrators", "DEFAULT_RTOL": ".integrators",
    "DEFAULT_ATOL": ".integrators", "get_integrator": ".integrators",
    "integrator_spec": ".integrators", "Integrator": ".integrators",
    "IntegrationError": ".integrators", "initial_field": ".initial",
    "edges_from_centres": ".edges",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
