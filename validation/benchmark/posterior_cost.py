"""The posterior's cost (issue 29 item 5): a log-posterior evaluation solved one by one
against batched (solve_many), in one run, and a chain on the 12-parameter recovery fit,
extrapolated to 4,000 effective draws with its measured autocorrelation time.

Usage: PYTHONPATH=. python validation/benchmark/posterior_cost.py [OUT] [--rounds N]
       [--walkers W] [--steps S] [--workers K]

The fit: the 12-parameter recovery case (:mod:`mol_drum.verification.inverse_recovery`:
D, A_1..4, B_1..4, the thickness, offset and gain; truth on 345 x (16 + 12) vanleer, the
fit with its defaults). The posterior on the fit grade (172 x (6 + 4) kappa).

- ``OUT/posterior_eval.csv``: wall seconds per evaluation of one half-ensemble (W / 2
  walkers drawn from the fit's covariance), solved one by one or batched, serially or over
  a process pool of K workers; medians over the rounds, interleaved, and the ratio to the
  serial one-by-one evaluation.
- ``OUT/posterior_chain.csv``: a chain of W walkers x S steps with the fastest mode: wall
  time, s per evaluation, acceptance, emcee's autocorrelation time (max over parameters),
  and the wall time 4,000 effective draws would take at that tau and cost,
  (4000 tau + burn W) x s per evaluation. A chain shorter than 50 tau estimates tau low
  (the extrapolation is then optimistic); the CSV says how long it was in tau.
- ``OUT/posterior_cost.png``: both; ``OUT/posterior_corner.png``: the chain's corner plot.
"""

import argparse
import csv
import os
import statistics
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from mol_drum import Grid, Scene, solve  # noqa: E402
from mol_drum.inverse import Photometry, camera_diagram, fit  # noqa: E402
from mol_drum.inverse.posterior import _Likelihood  # noqa: E402
from mol_drum.verification.inverse_recovery import CAMERA, TRUTH  # noqa: E402

TARGET_DRAWS = 4000


def recovery_fit():
    data = camera_diagram(solve(TRUTH, Grid(345, 16, 12), scheme="vanleer"), **CAMERA)
    return fit(data, Scene.paper(), photometry=Photometry(blur_mm=CAMERA["blur_mm"]))


def part_eval(res, walkers, rounds, pool, workers):
    """Seconds per evaluation of a half-ensemble in each mode, interleaved round by round."""
    p = _Likelihood(res, "fit", None, True).start(walkers // 2, 1.0,
                                                   np.random.default_rng(0))
    modes = {"one by one, serial": _Likelihood(res, "fit", None, False),
             "batched, serial": _Likelihood(res, "fit", None, True),
             f"one by one, {workers} processes": _Likelihood(res, "fit", pool, False),
             f"batched, {workers} processes": _Likelihood(res, "fit", pool, True)}
    times = {m: [] for m in modes}
    for _ in range(rounds):
        for mode, like in modes.items():
            t0 = time.perf_counter()
            like(p)
            times[mode].append((time.perf_counter() - t0) / len(p))
    base = statistics.median(times["one by one, serial"])
    return [{"mode": m, "walkers_per_call": len(p), "s_per_eval": statistics.median(t),
             "ratio_to_serial_single": base / statistics.median(t), "rounds": rounds}
            for m, t in times.items()]


def part_chain(res, walkers, steps, pool, batch):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        post = res.sample(walkers, steps, executor=pool, seed=1, batch=batch)
    tau = max(post.tau.values())
    per_eval = post.seconds_per_evaluation
    need = (TARGET_DRAWS * tau + post.burn * walkers) * per_eval
    return post, {"walkers": walkers, "steps": steps, "burn": post.burn, "batched": batch,
                  "wall_s": post.wall_s, "s_per_eval": per_eval,
                  "acceptance": post.acceptance, "tau_max": tau,
                  "kept_in_tau": (steps - post.burn) / tau, "n_effective": post.n_effective,
                  "extrapolated_s_for_4000": need, "warnings": len(caught)}


def _write(path, rows):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _figure(out, evals, chain):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.8), layout="constrained")
    a, b = fig.subplots(1, 2)
    a.barh([r["mode"] for r in evals], [1e3 * r["s_per_eval"] for r in evals], color="0.5")
    a.set_xlabel("ms per log-posterior evaluation (median)")
    a.set_title(f"{evals[0]['walkers_per_call']} walkers per call, fit grade", fontsize=9)
    b.bar(["measured chain", f"{TARGET_DRAWS} effective draws\n(extrapolated)", "target"],
          [chain["wall_s"] / 60, chain["extrapolated_s_for_4000"] / 60, 5.0],
          color=["0.5", "C3", "C2"])
    b.set_ylabel("wall time (min)")
    b.set_title(f"tau {chain['tau_max']:.3g} steps, acceptance {chain['acceptance']:.2f}, "
                f"load {os.getloadavg()[0]:.1f}", fontsize=9)
    fig.savefig(out / "posterior_cost.png", dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default=str(HERE / "posterior"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--walkers", type=int, default=48)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"load before: {os.getloadavg()}", flush=True)
    t0 = time.perf_counter()
    res = recovery_fit()
    print(f"recovery fit: {len(res.values)} parameters, {time.perf_counter() - t0:.1f} s",
          flush=True)
    with ProcessPoolExecutor(args.workers) as pool:
        evals = part_eval(res, args.walkers, args.rounds, pool, args.workers)
        _write(out / "posterior_eval.csv", evals)
        for r in evals:
            print(f"{r['mode']:<28} {1e3 * r['s_per_eval']:8.2f} ms/eval  "
                  f"x{r['ratio_to_serial_single']:.2f}", flush=True)
        best = min(evals, key=lambda r: r["s_per_eval"])["mode"]
        post, chain = part_chain(res, args.walkers, args.steps,
                                 pool if "processes" in best else None, best.startswith("b"))
    chain.update(mode=best, load_after=os.getloadavg()[0])
    _write(out / "posterior_chain.csv", [chain])
    print(post.summary())
    print({k: chain[k] for k in ("wall_s", "s_per_eval", "tau_max", "kept_in_tau",
                                 "extrapolated_s_for_4000")})
    _figure(out, evals, chain)
    post.figure().savefig(out / "posterior_corner.png", dpi=80)
    print(f"load after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
