"""How well the default Krylov path keeps a uniform field and mirror symmetry (README,
Guarantees). Uniform phi0 = 0.5 must stay 0.5 (v is divergence-free, Eq. 1); a symmetric
scene solved on the whole drum must be mirror-symmetric. Both hold only to the integrator
tolerance on the default path (GMRES), to round-off with a direct solver.

Usage: python validation/krylov_invariants.py   (prints, writes krylov_invariants.csv)
"""

import csv
from pathlib import Path

import numpy as np

import mol_drum as m

SCENES = {
    "paper": m.Scene(duration=1.0),
    "fast": m.Scene(duration=1.0, flow=m.SurfaceFlow(A=(60.0, -20.0, 10.0))),
    "wide-D": m.Scene(duration=1.0, diffusion=m.Diffusion(100.0, 5.0, 1.0, 1.0)),
}
GRID = m.Grid(60, 6, 4)


def departures(scene, integrator):
    uniform = m.solve(scene.replace(initial=lambda r, x: 0.5 + 0 * x), GRID,
                      integrator=integrator)
    whole = m.solve(scene, GRID, integrator=integrator, symmetry=False)
    field = whole.final
    return (float(np.max(np.abs(uniform.final - 0.5))),
            float(np.max(np.abs(field - field[:, ::-1]))))


def main():
    rows = []
    for name, scene in SCENES.items():
        for integrator in ("cvode", "cvode-sparse"):
            u, s = departures(scene, integrator)
            rows.append({"scene": name, "integrator": integrator, "uniform_departure": u,
                         "mirror_asymmetry": s})
            print(f"{name:8} {integrator:13} uniform {u:.2e}  mirror {s:.2e}")
    with open(Path(__file__).with_name("krylov_invariants.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]))
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
