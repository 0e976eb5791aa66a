"""From a photographed spatio-temporal diagram to the model's parameters.

>>> from mol_drum.inverse import Diagram, fit, paper_estimates   # doctest: +SKIP
>>> d = Diagram.from_image("st.png", x_mm=(0, 345), t_h=(0, 5), invert=True)
>>> res = fit(d, photometry=Photometry(blur_mm=1.5))
>>> print(res.summary()); res.save("fit_out")

The model-free analysis (:func:`track_pulses`, :func:`fit_velocity`,
:func:`estimate_diffusivity`, :func:`paper_estimates`) lives in :mod:`mol_drum.analysis` and is
re-exported here. See docs/inverse.md.
"""

from ..analysis.diagram import Diagram
from ..analysis.diffusivity import (DiffusivityEstimate, PaperEstimates, estimate_diffusivity,
                                    paper_estimates)
from ..analysis.pulses import PulseTracks, track_pulses
from ..analysis.surface_flow import VelocityFit, fit_velocity
from .fit import fit
from .photometry import Photometry, camera_view
from .result import FitResult, load_fit
from .synthetic import camera_diagram

__all__ = ["Diagram", "track_pulses", "PulseTracks", "fit_velocity", "VelocityFit",
           "estimate_diffusivity", "DiffusivityEstimate", "paper_estimates", "PaperEstimates",
           "fit", "FitResult", "load_fit", "Photometry", "camera_diagram", "camera_view"]
