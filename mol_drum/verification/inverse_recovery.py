"""Validation row: the fit recovers a known scene from what a camera would have recorded.

The truth is a scene that is not the paper default, solved with ``vanleer`` on 345 x (16 + 12)
cells (quick) or on 460 x (20 + 15) (full: then the fit's polish grid is not the truth's, so
nothing of the truth's discretisation is reused). A camera with 1 mm pixels, 1.5 mm blur,
I = 0.15 + 0.70 phi and 5 % noise (seed 7) records it; :func:`mol_drum.inverse.fit` with its
defaults (paper-style start, 172 x (6 + 4) kappa, polish on 600 x (28 + 21) rational3) fits D,
A_1..4, B_1..4, the layer thickness, offset and gain. The figure is the largest error divided
by its tolerance (D 0.5 mm^2/h, A_k 0.2, B_k 0.1 mm/h, h 0.08 mm: 3-10 noise sds, from the
feasibility study), and chi^2/dof must be within 1 +- 0.05.
"""

from __future__ import annotations

from ..inverse import Free, Photometry, camera_diagram, fit
from ..model import paths
from ..model.scene import Scene
from ..numerics.grid import Grid
from ..run.solve import solve

__all__ = ["recovery_check", "TRUTH", "CAMERA", "TOLERANCES", "tolerance"]

#: The scene the fit must find (not the paper default; B != 0 so the whole drum is solved).
TRUTH = Scene.paper().replace(**{
    "diffusion.surface_axial": 33.0, "diffusion.surface_radial": 33.0,
    "flow.A": (21.0, 5.5, 3.3, 1.2), "flow.B": (0.5, -0.3, 0.2, 0.1),
    "geometry.surface_thickness": 3.9})

#: The camera of the synthetic data (mol_drum.inverse.camera_diagram).
CAMERA = dict(pixel_mm=1.0, blur_mm=1.5, offset=0.15, gain=0.70, noise=0.035, seed=7)

#: Allowed absolute errors per parameter (a tuple field's entries share its tolerance).
TOLERANCES = {"diffusion.surface_axial": 0.5, "flow.A": 0.2, "flow.B": 0.1,
              "geometry.surface_thickness": 0.08}


def tolerance(name: str) -> float:
    """The tolerance of a scalar path (``flow.A[2]`` -> that of ``flow.A``)."""
    return TOLERANCES[name.split("[")[0]]


def recovery_check(quick: bool) -> tuple[float, str, bool, str]:
    """Fit the synthetic camera diagram of :data:`TRUTH` and compare.

    Returns
    -------
    value : float
        max |fitted - true| / tolerance over the physical parameters.
    threshold : str
    passed : bool
        value <= 1, |chi2/dof - 1| <= 0.05 and offset, gain within 2 %.
    detail : str
        Errors, chi^2/dof, solves and wall time.
    """
    grid = Grid(345, 16, 12) if quick else Grid(460, 20, 15)
    data = camera_diagram(solve(TRUTH, grid, scheme="vanleer"), **CAMERA)
    res = fit(data, Scene.paper(), photometry=Photometry(blur_mm=CAMERA["blur_mm"]))
    errors = {n: res.values[n] - paths.get(TRUTH, n) for n in res.settings.free}
    value = max(abs(e) / tolerance(n) for n, e in errors.items())
    photometry_ok = (abs(res.values["photometry.offset"] / CAMERA["offset"] - 1) <= 0.02
                     and abs(res.values["photometry.gain"] / CAMERA["gain"] - 1) <= 0.02)
    passed = bool(value <= 1 and abs(res.chi2_dof - 1) <= 0.05 and photometry_ok)
    short = lambda n: n.split(".")[-1]  # noqa: E731
    detail = (f"truth {grid.nx}x({grid.n_inner}+{grid.n_surface}) vanleer through a camera "
              f"(blur 1.5 mm, affine, 5 % noise); errors " + ", ".join(
                  f"{short(n)} {e:+.3f}" for n, e in errors.items())
              + f"; chi2/dof {res.chi2_dof:.4f}; {res.n_solves} solves, {res.wall_s:.1f} s"
              + (f"; warnings: {'; '.join(res.warnings)}" if res.warnings else ""))
    return float(value), "<= 1 (error / tolerance)", passed, detail


def main(argv=None) -> int:
    """``python -m mol_drum.verification.inverse_recovery OUTDIR [--full]``: the recovery fit
    with its data (camera.csv) and fit folder (OUTDIR/fit: fit.png, fit.json, ...)."""
    import argparse
    import time
    from pathlib import Path

    parser = argparse.ArgumentParser(prog="python -m mol_drum.verification.inverse_recovery")
    parser.add_argument("out", help="new output folder")
    parser.add_argument("--full", action="store_true", help="truth on 460 x (20 + 15)")
    parser.add_argument("--model-error", action="store_true",
                        help="instead: data with inner-layer diffusion 2 mm^2/h, fitted "
                             "without it, then with it free")
    parser.add_argument("--timing", type=int, default=0, metavar="N",
                        help="instead: N fits serial and N with a ProcessPoolExecutor(2), "
                             "alternating; medians printed, timing.csv written")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=False)
    if args.model_error:
        return _model_error(out)
    if args.timing:
        return _timing(out, args.timing)
    grid = Grid(460, 20, 15) if args.full else Grid(345, 16, 12)
    start = time.perf_counter()
    data = camera_diagram(solve(TRUTH, grid, scheme="vanleer"), **CAMERA)
    truth_s = time.perf_counter() - start
    data.to_csv(out / "camera.csv")
    res = fit(data, Scene.paper(), photometry=Photometry(blur_mm=CAMERA["blur_mm"]))
    res.save(out / "fit")
    print(res.summary())
    print(f"truth solve {truth_s:.1f} s; fit {res.n_solves} solves, {res.wall_s:.1f} s wall "
          f"({', '.join(f'{k} {v:.1f} s' for k, v in res.timings.items())})")
    for n in res.settings.free:
        e = res.values[n] - paths.get(TRUTH, n)
        print(f"  {n:28s} true {paths.get(TRUTH, n):8.3f}  error {e:+.4f}  "
              f"({e / res.stderr[n]:+.1f} sd, tolerance {tolerance(n)})")
    return 0


def _timing(out, n) -> int:
    """Wall time and solves of the recovery fit: serial, 1 and 2 worker processes, and a dask
    LocalCluster of 1 and 2 single-threaded workers when dask is installed; the engines
    alternate within each of ``n`` rounds, so the ratios are taken under the same load."""
    import contextlib
    import statistics
    from concurrent.futures import ProcessPoolExecutor

    data = camera_diagram(solve(TRUTH, Grid(345, 16, 12), scheme="vanleer"), **CAMERA)
    photometry = Photometry(blur_mm=CAMERA["blur_mm"])
    rows = []
    with contextlib.ExitStack() as stack:
        engines = {"serial": None}
        for k in (1, 2):
            engines[f"processes{k}"] = stack.enter_context(ProcessPoolExecutor(k))
        try:
            import distributed
        except ImportError:
            distributed = None
        for k in (1, 2) if distributed is not None else ():
            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=k, threads_per_worker=1, processes=True, dashboard_address=None))
            client = stack.enter_context(distributed.Client(cluster))
            engines[f"dask{k}"] = client.get_executor(pure=False)
        for ex in engines.values():                       # start-up is not timed
            if ex is not None:
                list(ex.map(int, range(4)))
        for i in range(n):
            for label, ex in engines.items():
                res = fit(data, Scene.paper(), photometry=photometry, executor=ex)
                rows.append((label, i, res.n_solves, res.wall_s, res.timings["jacobian_s"]))
                print(f"{label:10s} run {i}: {res.n_solves} solves, {res.wall_s:.2f} s wall, "
                      f"Jacobian solves {res.timings['jacobian_s']:.2f} s", flush=True)
    lines = ["executor,run,n_solves,wall_s,jacobian_s"]
    lines += [f"{a},{b},{c},{d!r},{e!r}" for a, b, c, d, e in rows]
    (out / "timing.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    for label in dict.fromkeys(r[0] for r in rows):
        w = [r[3] for r in rows if r[0] == label]
        j = [r[4] for r in rows if r[0] == label]
        print(f"median {label}: {statistics.median(w):.2f} s wall, Jacobian "
              f"{statistics.median(j):.2f} s")
    return 0


def _model_error(out) -> int:
    """The study's model-error case: D_i = 2 in the data, 0 in the model, then freed."""
    truth = Scene.paper().replace(**{"diffusion.inner_axial": 2.0,
                                     "diffusion.inner_radial": 2.0})
    camera = dict(CAMERA, seed=3)
    data = camera_diagram(solve(truth, Grid(345, 16, 12), scheme="vanleer"), **camera)
    free = ("diffusion.surface_axial", "flow.A", "geometry.surface_thickness")
    photometry = Photometry(blur_mm=CAMERA["blur_mm"])
    bad = fit(data, Scene.paper(), free=free, photometry=photometry)
    bad.save(out / "fit_without_inner_diffusion")
    print(bad.summary())
    with_inner = Free(free + ("diffusion.inner_axial",),
                      tie={"diffusion.surface_radial": "diffusion.surface_axial",
                           "diffusion.inner_radial": "diffusion.inner_axial"})
    good = fit(data, Scene.paper(), free=with_inner, photometry=photometry, start=bad.scene)
    good.save(out / "fit_with_inner_diffusion")
    print(good.summary())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
