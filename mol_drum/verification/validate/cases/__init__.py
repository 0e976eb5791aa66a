"""The cases of ``python -m mol_drum.validate``, one module per family.

=================  ==========================================================================
module             cases
=================  ==========================================================================
context            Row, Settings (QUICK, FULL), Context (memo of runs, operator hook), the
                   typed figure data, observed orders
conservation       tracer conservation of every scheme; the baseline's drift order
agreement          method of lines against the independent baseline, paper scene
analytic           the axial cosine and radial Bessel modes (also used by the unit tests)
manufactured       the manufactured solution through the full operator
symmetry           mirror symmetry and boundedness
paper              the paper's observations (vortices, inner spacing, outward surface flow,
                   upwelling, blurred trajectories)
readback           D read back from the surface diagram by Gaussian fits
recovery           the inverse fit recovers the parameters of a synthetic camera diagram;
                   its error bars cover the truth over replicate camera files
stress             the stability stress cases
=================  ==========================================================================

Every case is ``case(ctx, ...) -> Row``; the registry, the table and the command line are in
:mod:`mol_drum.verification.validate`, the figures in its ``figures`` module.
"""

from .agreement import agreement
from .analytic import analytic_axial, analytic_radial
from .conservation import baseline_drift_order, baseline_drift_stall, conservation
from .context import FULL, QUICK, Context, FigureData, Row, Settings, observed_orders
from .manufactured import manufactured
from .paper import (
                    paper_blurred,
                    paper_inner_spacing,
                    paper_surface_outward,
                    paper_upwelling,
                    paper_vortices,
)
from .readback import diffusion_readback
from .recovery import fit_coverage, inverse_recovery
from .stress import STRESS_NAMES, stress
from .symmetry import boundedness, symmetry

__all__ = ["Row", "Settings", "Context", "FigureData", "QUICK", "FULL", "observed_orders",
           "conservation", "baseline_drift_order", "baseline_drift_stall", "agreement",
           "analytic_axial", "analytic_radial", "manufactured", "symmetry", "boundedness",
           "paper_vortices", "paper_inner_spacing", "paper_surface_outward",
           "paper_upwelling", "paper_blurred", "diffusion_readback", "stress",
           "STRESS_NAMES", "inverse_recovery", "fit_coverage"]
