"""
Fitting a measured diagram
==========================

A camera records the surface of the drum as a spatio-temporal diagram: grey levels on
pixels, blurred, with an unknown offset and gain and some noise. :func:`mol_drum.inverse.fit`
finds the model's parameters from it. Here the "measurement" is synthetic, a run of a known
scene seen by a camera of 1 mm pixels, 1.5 mm blur and 5 % noise
(:func:`mol_drum.inverse.camera_diagram`), solved on another grid with another scheme than
the fit's so that the fit cannot reuse the truth's discretisation. A real photograph comes in
through ``Diagram.from_image`` (docs/inverse.md).
"""

from mol_drum import Grid, Scene, solve
from mol_drum.inverse import Photometry, Polish, camera_diagram, fit

truth = Scene.paper().replace(**{"diffusion.surface_axial": 36.0,
                                 "diffusion.surface_radial": 36.0,
                                 "flow.A": (21.0, 5.5, 3.3, 1.2),
                                 "geometry.surface_thickness": 3.9})
data = camera_diagram(solve(truth, Grid(240, 8, 6), scheme="vanleer"), blur_mm=1.5, every=4)
print(data)

# %%
# Fit D, the four sine coefficients of the surface velocity (Eq. 3) and the layer thickness,
# with the camera's offset and gain, starting from the paper-style estimates of the diagram
# itself. The polish re-checks the optimum on a finer grid.
res = fit(data, Scene.paper(),
          free=("diffusion.surface_axial", "flow.A", "geometry.surface_thickness"),
          photometry=Photometry(blur_mm=1.5), polish=Polish(Grid(240, 8, 6)))
print(res.summary())

# %%
# Data, model and residual side by side. The fitted scene runs like any other:
# ``solve(res.scene)``.
fig = res.figure()
