"""mol_drum: granular convection in a highly filled rotating drum, by the method of lines.

The model of Yoneta, Ebata & Inagaki (tracer advection-diffusion in a steady two-layer
convection field; units mm and h) discretised by conservative finite volumes and integrated
by SUNDIALS CVODE.

>>> from mol_drum import Scene, Grid, solve
>>> result = solve(Scene.paper(), Grid(nx=69, n_inner=4, n_surface=3))
>>> result.diagram.shape
(601, 69)
"""

from .io import plot
from .io.export import load
from .model.params import Diffusion, Geometry, Observe, Pulses, SurfaceFlow
from .model.scene import Scene
from .model.velocity import VelocityField
from .numerics.grid import Grid, Mesh
from .numerics.integrators import INTEGRATORS, IntegrationError, get_integrator
from .numerics.operator import assemble
from .numerics.schemes import SCHEMES
from .run.progress import NoProgress, TextProgress
from .run.result import Result
from .run.solve import solve

__version__ = "0.1.0"

__all__ = ["Scene", "Geometry", "SurfaceFlow", "Diffusion", "Pulses", "Observe", "Grid",
           "Mesh", "VelocityField", "solve", "Result", "assemble", "SCHEMES", "INTEGRATORS",
           "get_integrator", "IntegrationError", "load", "plot", "NoProgress", "TextProgress",
           "__version__"]
