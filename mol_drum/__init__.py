"""mol_drum: granular convection in a highly filled rotating drum, by the method of lines.

The model of Yoneta, Ebata & Inagaki (tracer advection-diffusion in a steady two-layer
convection field; units mm and h) discretised by conservative finite volumes and integrated
by SUNDIALS CVODE.

>>> from mol_drum import Scene, Grid, solve
>>> result = solve(Scene.paper(), Grid(nx=69, n_inner=4, n_surface=3))
>>> result.diagram.shape
(601, 69)

Everything a user needs is one import away: the scene (:class:`Scene` and its parts), how
to discretise and solve it (:class:`Grid`, :class:`Solver`, :func:`solve`), the run
(:class:`Result`, :func:`load`, :func:`read_scene`, :mod:`mol_drum.io.plot`), data and
analysis (:class:`Diagram`, :class:`CrossSection`, :func:`compare`), studies
(:func:`sweep`, :func:`fit`) and progress reporters (:class:`Progress`,
:class:`TextProgress`). The layers behind them introduce themselves: ``help(mol_drum.model)``,
``mol_drum.numerics``, ``.run``, ``.io``, ``.analysis``, ``.batch``, ``.inverse``,
``.verification`` (docs/architecture.md).
"""

from ._lazy import lazy_exports

__version__ = "0.1.0"

#: Public name -> the module that defines it. Imported on first use (PEP 562), so that
#: ``import mol_drum`` is instant and ``python -m mol_drum`` can turn a Ctrl-C during the
#: heavy imports (scipy, scikit-sundae) into a one-line message (see ``__main__``).
_EXPORTS = {
    "Scene": ".model.scene", "Geometry": ".model.params", "SurfaceFlow": ".model.params",
    "Diffusion": ".model.params", "Pulses": ".model.params", "Observe": ".model.params",
    "VelocityField": ".model.velocity",
    "Grid": ".numerics.grid", "Mesh": ".numerics.grid", "DEFAULT_GRID": ".numerics.grid",
    "Solver": ".numerics.method", "assemble": ".numerics.operator",
    "SCHEMES": ".numerics.schemes", "INTEGRATORS": ".numerics.integrators",
    "get_integrator": ".numerics.integrators", "IntegrationError": ".numerics.integrators",
    "solve": ".run.solve", "solve_many": ".run.blocks", "Result": ".run.result",
    "Progress": ".run.progress", "NoProgress": ".run.progress", "TextProgress": ".run.progress",
    "load": ".io.reading", "read_scene": ".io.scenefile", "plot": (".plot", None),
    "Diagram": ".analysis.diagram", "CrossSection": ".analysis.cross_section",
    "compare": ".analysis.compare",
    "sweep": ".batch.sweeping", "Sweep": ".batch.table",
    "fit": ".inverse.fitting",
}

__all__ = [*_EXPORTS, "__version__"]

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
