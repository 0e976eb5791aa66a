"""mol_drum: granular convection in a highly filled rotating drum, by the method of lines.

The model of Yoneta, Ebata & Inagaki (tracer advection-diffusion in a steady two-layer
convection field; units mm and h) discretised by conservative finite volumes and integrated
by SUNDIALS CVODE.

>>> from mol_drum import Scene, Grid, solve
>>> result = solve(Scene.paper(), Grid(nx=69, n_inner=4, n_surface=3))
>>> result.diagram.shape
(601, 69)
"""

import importlib

__version__ = "0.1.0"

#: Public name -> the module that defines it. Imported on first use (PEP 562), so that
#: ``import mol_drum`` is instant and ``python -m mol_drum`` can turn a Ctrl-C during the
#: heavy imports (scipy, scikit-sundae) into a one-line message (see ``__main__``).
_EXPORTS = {
    "Scene": ".model.scene", "Geometry": ".model.params", "SurfaceFlow": ".model.params",
    "Diffusion": ".model.params", "Pulses": ".model.params", "Observe": ".model.params",
    "Grid": ".numerics.grid", "Mesh": ".numerics.grid", "VelocityField": ".model.velocity",
    "solve": ".run.solve", "Result": ".run.result", "assemble": ".numerics.operator",
    "SCHEMES": ".numerics.schemes", "INTEGRATORS": ".numerics.integrators",
    "get_integrator": ".numerics.integrators", "IntegrationError": ".numerics.integrators",
    "load": ".io.export", "plot": ".io.plot", "NoProgress": ".run.progress",
    "TextProgress": ".run.progress",
}

__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'mol_drum' has no attribute {name!r}")
    module = importlib.import_module(_EXPORTS[name], __name__)
    value = module if name == "plot" else getattr(module, name)    # plot is a module
    globals()[name] = value
    return value


def __dir__():
    return sorted([*globals(), *_EXPORTS])
