"""
The paper scene
===============

Seven coloured pulses in the drum of Yoneta, Ebata & Inagaki, 5 h of convection and surface
diffusion (D = 30 mm²/h) on the default grid of 600 × (28 + 21) cells: the spatio-temporal
diagram of the outer wall (the paper's Figs. 1b and 4a) and the cross-section φ(r, x) at the
end (Figs. 1c and 4b). ``python -m mol_drum run`` computes the same and writes it to a folder.
"""

from mol_drum import Scene, plot, solve

scene = Scene.paper()
result = solve(scene)
print(result)

# %%
# The surface diagram: x across, time downward, dark where the tracer is. The surface
# pulses move outwards while the inner pulses, carried back along the bulk, well up near
# the centre and blur into the trajectories that run towards it.
fig = plot.diagram(result)

# %%
# The cross-section at 5 h, r stretched 2.8 times: the thin surface layer r_b < r < r_s
# is on top; the inner-layer pulses have drawn together (the paper's Fig. 1c).
fig = plot.cross_section(result)

# %%
# The total tracer is conserved to round-off (relative drift over the run):
print(f"tracer drift {result.mass_drift:.1e}, {result.stats['steps']} steps, "
      f"{result.stats['wall_s']:.1f} s")
