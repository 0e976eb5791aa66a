"""
A parameter study
=================

How do the inner-layer pulse spacing and the wash-out of the surface contrast depend on the
surface diffusivity D and the surface-layer thickness? :func:`mol_drum.sweep` solves every
point of the outer product and returns the paper's observables per point. Here a 3 × 3
study of the 5 h paper scene on a coarse grid given by cell sizes (mm), so that a thicker
layer keeps its radial resolution.
"""

from mol_drum import Scene, sweep

study = sweep(Scene.paper(), {"diffusion.surface_axial": [10.0, 30.0, 90.0],
                              "geometry.surface_thickness": [2.0, 3.6, 6.0]},
              grid=(2.0, 2.0, 0.6))
print(study)

# %%
# One value per point and observable (``study.to_csv("study.csv")`` writes the whole
# table). The inner spacing ratio (Fig. 1c: below 1, the inner pulses drew together) is set
# by the thickness, hardly by D; the surface wash-out half-time by D.
points, observed = study.points, study.observed
for i in range(len(study)):
    print(f"D = {points['diffusion.surface_axial'][i]:4.0f} mm²/h, "
          f"thickness {points['geometry.surface_thickness'][i]:3.1f} mm: "
          f"inner spacing ratio {observed['inner_spacing_ratio'][i]:.3f}, "
          f"wash-out half-time {observed['washout_half_time_h'][i] * 60:3.0f} min")

# %%
# One heat map per observable against the two varied parameters.
fig = study.plot(["inner_spacing_ratio", "washout_half_time_h"])
