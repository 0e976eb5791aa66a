"""The default polish against the truth (issue 29 item 3): the recovery scene of
mol_drum.verification.inverse_recovery solved on 1035 x (48 + 36) rational3 (finer than
any polish grid), through its camera (noise NOISE, default 0.035), fitted with the defaults.

    python validation/polish_default.py LABEL [NOISE]

Prints the summary, solves, wall time and the errors of D, the thickness and A_1 against
the truth in sd. Run it with main's and with this branch's mol_drum to compare polishes.
"""
import sys

from mol_drum.inverse import Photometry, camera_diagram, fit
from mol_drum.model import paths
from mol_drum.model.scene import Scene
from mol_drum.numerics.grid import Grid
from mol_drum.run.solve import solve
from mol_drum.verification.inverse_recovery import CAMERA, TRUTH

label = sys.argv[1]
noise = float(sys.argv[2]) if len(sys.argv) > 2 else CAMERA["noise"]
truth = solve(TRUTH, Grid(1035, 48, 36))
data = camera_diagram(truth, **dict(CAMERA, noise=noise))
res = fit(data, Scene.paper(), photometry=Photometry(blur_mm=CAMERA["blur_mm"]))
print(res.summary())
print(f"{label}: {res.n_solves} solves, {res.wall_s:.1f} s wall", res.timings)
stat = res.diagnostics["error_model"]["stderr_statistical"]
for n in ("diffusion.surface_axial", "geometry.surface_thickness", "flow.A[0]"):
    e = res.values[n] - paths.get(TRUTH, n)
    print(f"{label} {n:28s} true {paths.get(TRUTH, n):8.4f} fit {res.values[n]:.4f} "
          f"err {e:+.4f} ({e / res.stderr[n]:+.2f} sd, sd {res.stderr[n]:.4f}, "
          f"stat {stat[n]:.4f})")
