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
:mod:`mol_drum.verification.validate`, the figures in its ``figures`` module. A case named
like its module (``agreement``, ``conservation``, ``manufactured``, ``stress``, ``symmetry``)
is not re-exported, so that ``cases.agreement`` is the module: the case is
``cases.agreement.agreement``.
"""

from . import agreement, conservation, manufactured, stress, symmetry
from .analytic import analytic_axial, analytic_radial
from .conservation import baseline_drift_order, baseline_drift_stall
from .context import FULL, QUICK, Context, FigureData, Row, Settings, observed_orders
from .paper import (
                    paper_blurred,
                    paper_inner_spacing,
                    paper_surface_outward,
                    paper_upwelling,
                    paper_vortices,
)
from .readback import diffusion_readback
from .recovery import fit_coverage, inverse_recovery
from .stress import STRESS_NAMES
from .symmetry import boundedness

__all__ = ["Row", "Settings", "Context", "FigureData", "QUICK", "FULL", "observed_orders",
           "baseline_drift_order", "baseline_drift_stall",
           "analytic_axial", "analytic_radial", "boundedness",
           "paper_vortices", "paper_inner_spacing", "paper_surface_outward",
           "paper_upwelling", "paper_blurred", "diffusion_readback",
           "STRESS_NAMES", "inverse_recovery", "fit_coverage",
           # modules, each with the case of its name
           "agreement", "conservation", "manufactured", "stress", "symmetry"]
