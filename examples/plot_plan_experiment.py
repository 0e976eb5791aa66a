"""
Planning an experiment
======================

How long must the drum run, and how often must the camera take a frame, to measure the
layer thickness to 0.02 mm? :func:`mol_drum.inverse.plan` answers before the experiment:
it predicts the error bars a fit would report from the Fisher information of the planned
record (one solve with forward sensitivities, seen through the fit's camera), with the
camera's offset and gain as nuisance parameters (docs/planning.md). A coarse grid keeps
this example quick; the default is the fit's own grid.
"""

from mol_drum import Grid, Scene, solve
from mol_drum.inverse import FitLimits, Photometry, camera_diagram, fit, plan

grid = Grid(86, 4, 3)
free = ("diffusion.surface_axial", "flow.A[0]", "geometry.surface_thickness")
camera = dict(noise=0.035, gain=0.70, blur_mm=1.5, pixel_mm=2.0)
scene = Scene.paper().replace(duration=3.0, **{"observe.diagram_every": 1 / 60})
p = plan(scene, free=free, every_h=1 / 60, grid=grid, **camera)
print(p.summary())

# %%
# Alternatives, each planned over a range of durations (one solve each: the shorter
# records are partial sums of the rows of the longest): a frame every 2 min instead of
# every minute, five wider pulses instead of seven, and a cut cross-section at the end.
curves = p.compare({"this plan": {},
                    "a frame every 2 min": {"every_h": 1 / 30},
                    "5 pulses of 10 mm": {"initial.count": 5, "initial.width": 10.0},
                    "section at the end": {"cross_section_at": "end"}},
                   durations=[1.0, 1.5, 2.0, 3.0, 4.0, 5.0])
print(curves.summary())
for k, label in enumerate(curves.labels):
    hours = curves.required("geometry.surface_thickness", 0.02, k)
    print(f"{label:22s} thickness to 0.02 mm after "
          f"{'more than 5' if hours is None else f'{hours:.2f}'} h")
fig = curves.figure(target={"geometry.surface_thickness": 0.02})

# %%
# Does the fit report what was planned? A synthetic record of the planned experiment
# (white noise; the truth on the same grid, as only the error bars are compared here)
# and its fit:
data = camera_diagram(solve(scene, grid, scheme="kappa", rtol=1e-3), offset=0.15, seed=3,
                      **camera)
res = fit(data, scene, free=free, start="scene", grid=grid, polish=None,
          limits=FitLimits(basins=False), photometry=Photometry(blur_mm=1.5))
for name in free:
    print(f"{name:28s} planned sd {p.stderr[name]:.3g}   fitted sd {res.stderr[name]:.3g}")
