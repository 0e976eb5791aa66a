"""
From camera frames to a prediction with error bars
==================================================

The whole route of a real record, end to end: a folder of JPEG frames with the camera's clock
in their EXIF data (and one dropped shot), a flat-field frame, a lens-cap frame, a grey card in
view and a photo of the cut cross-section become the paper's estimates, a joint fit of the
model to both records with its error bars, a figure of data against model and a prediction
(when is the wall uniform to 10 %?) with its standard error.

The record is made here, so that the answer is known: a small run of a drum like the one of
the usability trial (D = 51.3 mm²/h, A_1 = 24 mm/h, a 3.9 mm layer, five pulses) stands in for
the experiment. To run in seconds everything is small: 1 h of frames (the trial had 4 h),
1 mm pixels, coarse grids for the fit and its polish. What a real record would change is said
where it matters.
"""

import shutil
import tempfile
import warnings
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
from PIL import Image
from scipy.ndimage import gaussian_filter1d

from mol_drum import Grid, Scene, solve
from mol_drum.analysis import CrossSection, Diagram, paper_estimates
from mol_drum.analysis.cli import write_report
from mol_drum.analysis.observables import uniform_time
from mol_drum.inverse import Photometry, Polish, fit
from mol_drum.model.params import Observe, Pulses

truth = Scene(duration=1.0, observe=Observe(diagram_every=1 / 120, snapshots=(1.0,)),
              initial=Pulses(count=5, width=6.0)).replace(**{
    "diffusion.surface_axial": 51.3, "diffusion.surface_radial": 51.3,
    "flow.A": (24.0, 4.0, 3.0, 1.5), "geometry.surface_thickness": 3.9})
experiment = solve(truth, Grid(345, 16, 12), scheme="vanleer")   # not the fit's grid or scheme
print(experiment)

# %%
# The camera's record
# -------------------
# A frame every 30 s, 48 × 400 pixels: the drum's surface on columns 20–364 (1 mm each), a
# grey card at rows 10–37, columns 372–391, black around. Blue beads on cream, under a lamp
# 12 % brighter on the left, an exposure that flickers by 2 % from frame to frame, a black
# level of 5 DN, a 1 mm blur and grain. Each JPEG carries its ``DateTimeOriginal``; the shot
# at 30 min was dropped, and the camera's file numbers carry on, as the trial's did.
H, W, C0, C1 = 48, 400, 20, 365
CARD = (10, 38, 372, 392)
cream, blue = np.array([0.94, 0.90, 0.78]), np.array([0.20, 0.30, 0.70])
lamp = 1.12 - 0.12 * np.arange(W) / W                   # across the view
rng = np.random.default_rng(4)


def render(phi_cols, exposure):
    """Linear light (0..1 of full scale) of one frame: phi on the drum's columns."""
    refl = np.full((H, W, 3), 0.02)                     # the black surround
    refl[8:41, C0:C1] = cream * (1 - phi_cols[:, None]) + blue * phi_cols[:, None]
    refl[CARD[0]:CARD[1], CARD[2]:CARD[3]] = 0.5        # the grey card
    return 0.85 * exposure * lamp[None, :, None] * refl


def save_jpeg(path, light, when=None):
    dn = np.clip(np.round(5 + 250 * light + 2.5 * rng.standard_normal(light.shape)), 0, 255)
    exif = Image.Exif()
    if when is not None:
        exif.get_ifd(0x8769)[0x9003] = when.strftime("%Y:%m:%d %H:%M:%S")
    Image.fromarray(dn.astype(np.uint8)).save(path, quality=92, exif=exif.tobytes())


folder = Path(tempfile.mkdtemp(prefix="drum_B_"))
(folder / "frames").mkdir()
x_pix = np.arange(C1 - C0) + 0.5                        # mm, the pixel centres
start = datetime(2026, 11, 3, 9, 0, 0)
number = 400
for i, (t, wall) in enumerate(zip(experiment.diagram_times.tolist(), experiment.diagram)):
    if i == 60:
        continue                                        # the dropped shot
    phi = gaussian_filter1d(np.interp(x_pix, experiment.x, wall), 1.0)
    light = render(phi, exposure=1 + 0.02 * rng.standard_normal())
    save_jpeg(folder / "frames" / f"IMG_{number:04d}.JPG", light, start + timedelta(hours=t))
    number += 1
save_jpeg(folder / "flat.jpg", 0.85 * lamp[None, :, None] * np.full((H, W, 3), 0.9))
save_jpeg(folder / "lens_cap.jpg", np.zeros((H, W, 3)))

# The cut section after the hour: 80 rows from r = 40 mm (top) to 20 mm, φ looked up in the
# run's cell under each pixel, the same beads under an even light.
cut = CrossSection.from_result(experiment, t=1.0)
r_pix = 40 - (np.arange(80) + 0.5) * 20 / 80
ir = np.searchsorted(cut.r_edges, r_pix) - 1
ix = np.searchsorted(cut.x_edges, x_pix) - 1
phi_rx = np.clip(cut.values[np.ix_(ir, ix)], 0, 1)
photo = 0.8 * (cream * (1 - phi_rx[..., None]) + blue * phi_rx[..., None])
save_jpeg(folder / "section.jpg", photo)
frames = sorted((folder / "frames").iterdir())
print(f"{len(frames)} frames {frames[0].name} .. {frames[-1].name}, and",
      ", ".join(p.name for p in sorted(folder.glob("*.jpg"))))

# %%
# Reading the frames as a user would
# ----------------------------------
# ``times="exif"`` takes each frame's time from the camera's clock, in hours since the first
# frame, and warns about an interval off the median, naming the files on each side: here the
# dropped shot. (With ``every_h=1/120`` instead, every frame after it would be 30 s early and
# the record would end at 59.5 min, without a word.) ``dark`` is subtracted first, then each
# frame is divided by its grey card (the flicker) and each column by the flat field (the
# lamp). JPEG frames are read in ``luma`` (a colour channel of 4:2:0 JPEG is blurred by the
# chroma subsampling); the beads are dark, hence ``invert``.
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    diagram = Diagram.from_frames(folder / "frames", x_mm=(0, 345), cols=(C0, C1),
                                  rows=(14, 35), times="exif", dark=folder / "lens_cap.jpg",
                                  exposure=CARD, flat=folder / "flat.jpg", invert=True)
for w in caught:
    print("warning:", w.message)
print(diagram)
print(f"rows at {diagram.t[59] * 60:.1f} and {diagram.t[60] * 60:.1f} min; the last at "
      f"{diagram.t[-1] * 60:.1f} min")

# %%
# The section photo: the outer wall along the top edge (r = 40 mm), the inner one along the
# bottom (20 mm), cut after 1 h.
cross_section = CrossSection.from_image(folder / "section.jpg", x_mm=(0, 345), r_mm=(40, 20),
                                        t_h=1.0, invert=True)
print(cross_section)

# %%
# The paper's analysis
# --------------------
# Tracks, Eq. (3), D from the variance growth and the thickness from the section's boundary,
# no model: the start values of the fit, and a check on it.
est = paper_estimates(diagram, cross_section)
print(est.summary())

# %%
# The joint fit
# -------------
# The model fitted to the diagram and the section at once: D (with D_r^s tied to it), the
# four A_k of Eq. (3), the layer thickness and the lens blur, and each camera's offset and
# gain. (The B_k stay at the scene's 0, which is the truth here; ``"flow.B"`` in ``free``
# fits them too, as the trial did, at about twice the cost of the fit and of the prediction
# below.) The fit starts from its own paper-style estimates of the diagram (``start="paper"``,
# the default: Eq. (3) and D as above, checked against the tracks' speeds) and the scene's
# thickness, 3.6 mm.
#
# The grids are small so that the page builds in seconds: the fit's 115 × (6+4) cells and
# its polish on 230 × (10+8), instead of the defaults 172 × (6+4) and 600 × (28+21), which
# take a minute or two on such a record. The experiment was solved on 345 × (16+12) cells
# with another scheme, so no grid of the fit is the truth's.
scene = Scene(initial=Pulses(count=5, width=6.0))       # what the experimenter laid out
free = ("diffusion.surface_axial", "flow.A", "geometry.surface_thickness",
        "photometry.blur_mm")
res = fit(diagram, scene, free=free, photometry=Photometry(blur_mm=1.0),
          cross_section=cross_section, grid=Grid(115, 6, 4),
          polish=Polish(Grid(230, 10, 8)))
print(res.summary())

# %%
# The measured records through the inverse of the fitted cameras (in φ), the model as the
# cameras see it and the residual, on shared colour scales: the diagram (the paper's Fig. 1b
# against 4a) and the section (1c against 4b) with the fitted boundary r_b marked.
fig = res.figure()

# %%
# What the ± leaves out
# ---------------------
# The error bars above are statistical (with the pixels' correlation) plus the polish grid's
# term. ``res.systematics()`` refits under the choices a referee could have made instead
# (the camera's flicker model, the blur, the flat field, the inner diffusion, the pulse
# width, each half of the drum alone, a finer polish) and adds their spread in quadrature.
# All nine refits (``res.systematics()``) take about a minute here; the page runs three of
# them: the blur fixed one sd below and one above its fitted value (the blur trades against
# D, which is read from the pulses' widths), and the polish grid one step finer (the polish
# grid's own bias).
sys_ = res.systematics(variants=("blur-", "blur+", "finer-polish"))
print(sys_.summary())

# %%
# A prediction with its error bar
# -------------------------------
# When is the outer wall uniform to 10 % (``uniform_time``: ``max |φ − mean| ≤ 0.1 · mean``
# for the rest of the run)? The fitted scene is run for 70 h, a row every 0.05 h, on the grid the
# fitted values hold for (the polish's), and the fit's covariance of its scene parameters is
# propagated into the answer: central differences of the observable with a step of one sd
# per parameter, 13 runs.
rows = Observe(diagram_every=0.05, snapshots=())
prediction = res.predict("uniform_time", 70.0, observe=rows, tol=0.1)
print(prediction.summary())

# %%
# That ± is the parameters' statistical and grid error only. The systematic variants above
# move the prediction too: to first order by the gradient times each variant's shift of the
# scene parameters, their root mean square as for a parameter (``with_systematics``).
prediction = prediction.with_systematics(sys_)
print(f"T = {prediction.value:.2f} ± {prediction.stderr:.2f} (statistical) "
      f"± {prediction.systematic:.2f} (systematic) h, total ± {prediction.total_stderr:.2f} h")

# %%
# The experiment's own truth, run the same way (which a real record does not have):
grid, solver = res.settings.fitted_method()
truth_run = solve(truth.replace(duration=70.0, observe=rows), grid, solver=solver)
print(f"truth: uniform to 10 % after {uniform_time(truth_run, tol=0.1):.2f} h")

# %%
# Saving
# ------
# The fit folder (``fit.json``, ``scene_fitted.toml``, the model and residual CSVs,
# ``fit.png``; ``load_fit`` reads it back) with ``systematics.csv`` in it, and the paper's
# analysis as the ``analyse`` command writes it (``write_report``: ``summary.txt``,
# ``estimates.json``, the tracks and the Fig. 2 panels).
fit_files = res.save(folder / "fit") + sys_.save(folder / "fit")
report = write_report(folder / "report", diagram, est)
print("fit/:", ", ".join(sorted(p.name for p in fit_files)))
print("report/:", ", ".join(sorted(p.name for p in report)))
shutil.rmtree(folder)                                   # the example's own temporary record
