"""
A study: two records at two rotation rates
==========================================

The layer thickness is the parameter a short record constrains worst. Two experiments at two
rotation rates share it, and their surface velocity scales with the rate:
:func:`mol_drum.inverse.fit_study` fits them together, the thickness once from both records,
the velocity as a base times the rate, D per record (docs/study.md). The "measurements" are
synthetic (:func:`mol_drum.inverse.camera_diagram`), solved on a finer grid with another
scheme than the fit's; the polish checks the optimum on that finer grid.
"""

from mol_drum import Grid, solve
from mol_drum.inverse import Photometry, Polish, Record, camera_diagram, fit, fit_study
from mol_drum.verification.inverse_recovery import TRUTH

h = "geometry.surface_thickness"
free = ("diffusion.surface_axial", "flow.A[0]", h)
records = []
for omega, seed in ((1.0, 1), (1.6, 2)):
    truth = TRUTH.replace(**{"flow.A": tuple(a * omega for a in TRUTH.flow.A),
                             "duration": 1.5})
    data = camera_diagram(solve(truth, Grid(172, 8, 6), scheme="vanleer"), pixel_mm=2.0,
                          every=2, seed=seed)
    start = truth.replace(**{h: 3.5, "flow.A[0]": 20.0 * omega})
    records.append(Record(data, start, name=f"omega{omega:g}", factors={"omega": omega},
                          photometry=Photometry(blur_mm=1.5)))

# %%
# The study: the thickness shared, A_1 = base x omega, D per record; one column per record.
study = fit_study(records, free=free, shared=(h,), scale={"flow.A[0]": "omega"},
                  polish=Polish(Grid(172, 8, 6), steps=1))
print(study.summary())

# %%
# Each record alone pins the thickness less well.
for rec in records:
    alone = fit(rec.diagram, rec.scene, free=free, start="scene", photometry=rec.photometry,
                polish=Polish(Grid(172, 8, 6), steps=1))
    print(f"{rec.name}: h = {alone.values[h]:.3f} +- {alone.stderr[h]:.3f} mm alone; "
          f"study {study.values[h]:.3f} +- {study.stderr[h]:.3f} mm")

# %%
# A_1 of each record against the rate, with the fitted law base x omega.
fig = study.figure()
