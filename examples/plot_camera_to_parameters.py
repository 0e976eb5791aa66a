"""
From camera frames to the paper's estimates
===========================================

The whole camera route on a record whose answer is known: a small run stands in for the
experiment, its wall concentration is written out as colour camera frames (red beads on a
white drum), and the frames are read back as an experimenter's would be:
``Diagram.from_frames`` stacks one band of pixel rows per frame into the spatio-temporal
diagram, the run's cross-section stands in for the photo of the cut section, and
``paper_estimates`` runs the paper's analysis on both: the surface pulse tracks, Eq. (3),
D from the variance growth and the surface-layer thickness from the section. ``python -m
mol_drum analyse FRAMES ...`` does the same from the command line (see the camera page).
"""

import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

from mol_drum import Grid, Scene, solve
from mol_drum.analysis import CrossSection, Diagram, figures, paper_estimates

scene = Scene(duration=1.0)                  # 1 h of the paper's drum, D = 30 mm²/h
result = solve(scene, grid=Grid(120, 6, 4))  # a small grid: seconds
print(result)

# %%
# The camera: one frame a minute (every second kept diagram row, 61 frames), each an
# 8-pixel band of 360 columns (three per grid cell) spanning the drum from wall to wall.
# A pixel is red where the tracer is, white where it is not: R = 250 and G = B =
# 250 (1 - φ), so that the ``redness`` channel, R - (G + B)/2, reads 0.98 φ back (to 8
# bits). 250, not 255: a camera's full scale clips, and the reader warns about pixels at it.
phi = np.clip(result.diagram[::2], 0.0, 1.0)
every_h = result.diagram_times[2] - result.diagram_times[0]
H, W = 8, 3 * phi.shape[1]

with tempfile.TemporaryDirectory() as folder:
    for i, row in enumerate(phi):
        frame = np.full((H, W, 3), 250, dtype=np.uint8)
        frame[..., 1] = frame[..., 2] = np.round(250 * (1 - np.repeat(row, 3)))
        Image.fromarray(frame).save(Path(folder) / f"frame_{i}.png")
    diagram = Diagram.from_frames(folder, x_mm=(0, 345), cols=(0, W), rows=(0, H),
                                  every_h=every_h, channel="redness")
print(diagram)

# %%
# The photo of the cut section: here the run's own section at the end (1 h). With a real
# photograph, ``CrossSection.from_image(path, x_mm=..., r_mm=..., t_h=...)``.
section = CrossSection.from_result(result)

# %%
# The paper's analysis of both records, and the run's own parameters for comparison. One
# hour is too short for the inner layer's tracer to well up into the surface diagram, so the
# thickness from the velocity ratio (Eq. 5) is missing, with a note saying why; the section
# gives it instead.
est = paper_estimates(diagram, section)
print(est.summary())
print(f"\nthe run: D = {scene.diffusion.surface_axial:g} mm^2/h, A = {scene.flow.A} mm/h, "
      f"thickness {scene.geometry.surface_thickness:g} mm")

# %%
# The diagram as read from the frames, with the surface tracks drawn over it:
fig, _ = figures.diagram_tracks(diagram, est.tracks)

# %%
# The pulse variances and the line of the naive D (the paper's Fig. 2b):
fig_variances = figures.variances(est.tracks, est.diffusivity)

# %%
# The section with the boundary found in it (r_b = r_s - thickness):
fig_section, _ = figures.sections(section, r_b=est.thickness_section)
