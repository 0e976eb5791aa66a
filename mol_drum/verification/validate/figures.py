"""Figures of ``python -m mol_drum.validate --out DIR`` (matplotlib, Agg, imported here only).

Every function takes the data a check left in ``ctx.figures`` and writes one PNG; missing
data (a check not run) means no figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["write_figures"]

STRETCH = 2.8   # the paper's vertical stretch of cross-sections


def write_figures(ctx, out) -> list:
    """Write every figure whose data is present; return the paths written."""
    import matplotlib
    matplotlib.use("Agg")
    out = Path(out)
    written = []
    for fn in (_convergence, _agreement_diagram, _agreement_section, _drift, _paper,
               _readback):
        path = fn(ctx.figures, out)
        if path is not None:
            written.append(path)
    return written


def _save(fig, path):
    fig.savefig(path, dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path


def _convergence(fig_data, out):
    import matplotlib.pyplot as plt
    conv, agree = fig_data.get("convergence", {}), fig_data.get("agreement", {})
    if not conv and not agree:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(13, 5), gridspec_kw={"wspace": 0.3})
    ax = axes[0]
    for label, (h, err, order) in conv.items():
        h, err = np.asarray(h), np.asarray(err)
        rel_h = h / h[0]
        line, = ax.loglog(rel_h, err, "o-", label=f"{label} (expected {order})")
        ax.loglog(rel_h, err[0] * rel_h ** order, ":", color=line.get_color(), lw=1)
    ticks = [1 / 8, 1 / 4, 1 / 2, 1]
    ax.set_xticks(ticks, ["1/8", "1/4", "1/2", "1"])
    ax.minorticks_off()
    ax.set_xlabel("grid spacing h / h_coarsest")
    ax.set_ylabel("error (max abs, or rel. L2 for MMS)")
    ax.set_title("Analytic and manufactured solutions\n(dotted: slope of the expected order)")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    ax = axes[1]
    for scheme, (h, diag, xsec) in agree.items():
        line, = ax.loglog(h, diag, "o-", label=f"{scheme}: surface diagram")
        ax.loglog(h, xsec, "s--", color=line.get_color(), label=f"{scheme}: 5 h section")
    if agree:
        h = np.asarray(next(iter(agree.values()))[0])
        d0 = next(iter(agree.values()))[1][0]
        ax.loglog(h, d0 * (h / h[0]), "k:", lw=1, label="order 1")
    ax.set_xlabel("axial cell size dx (mm), Grid(69m, 9m, 2m)")
    ax.set_ylabel("rel. L2 difference MOL - baseline")
    ax.set_title("Baseline agreement on the paper scene")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    return _save(fig, out / "convergence.png")


def _agreement_diagram(fig_data, out):
    import matplotlib.pyplot as plt
    if "agreement_runs" not in fig_data:
        return None
    mol, fd = fig_data["agreement_runs"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 5), sharey=True)
    ext = (0, mol.scene.geometry.length, mol.diagram_times[-1], 0)
    for ax, data, title in ((axes[0], mol.diagram, "method of lines (upwind FV, CVODE)"),
                            (axes[1], fd.diagram, "baseline (explicit FD, forward Euler)")):
        im = ax.imshow(data, aspect="auto", extent=ext, cmap="viridis", vmin=0, vmax=1)
        ax.set_title(title)
        ax.set_xlabel("x (mm)")
    fig.colorbar(im, ax=axes[:2], label="phi at the outer wall")
    diff = fd.diagram - mol.diagram
    lim = float(np.max(np.abs(diff))) or 1.0
    im = axes[2].imshow(diff, aspect="auto", extent=ext, cmap="RdBu_r", vmin=-lim, vmax=lim)
    axes[2].set_title("baseline - MOL")
    axes[2].set_xlabel("x (mm)")
    fig.colorbar(im, ax=axes[2], label="difference in phi")
    axes[0].set_ylabel("t (h)")
    fig.suptitle(f"Surface spatio-temporal diagram, paper scene, {mol.grid}")
    return _save(fig, out / "baseline_vs_mol_diagram.png")


def _agreement_section(fig_data, out):
    import matplotlib.pyplot as plt
    if "agreement_runs" not in fig_data:
        return None
    mol, fd = fig_data["agreement_runs"]
    g = mol.scene.geometry
    ext = (0, g.length, g.r_inner, g.r_outer)
    fig, axes = plt.subplots(3, 1, figsize=(12, 8.5), sharex=True)
    diff = fd.final - mol.final
    lim = float(np.max(np.abs(diff))) or 1.0
    panels = ((mol.final, "method of lines (upwind FV)", "viridis", 0, 1),
              (fd.final, "baseline (explicit FD)", "viridis", 0, 1),
              (diff, "baseline - MOL", "RdBu_r", -lim, lim))
    for ax, (data, title, cmap, lo, hi) in zip(axes, panels):
        im = ax.imshow(data, origin="lower", extent=ext, cmap=cmap, vmin=lo, vmax=hi,
                       aspect=STRETCH, interpolation="nearest")
        ax.axhline(g.r_boundary, color="w" if cmap == "viridis" else "k", lw=0.6, ls="--")
        ax.set_title(title)
        ax.set_ylabel("r (mm)")
        fig.colorbar(im, ax=ax, label="phi" if cmap == "viridis" else "difference")
    axes[-1].set_xlabel("x (mm)")
    fig.suptitle(f"Cross-section phi(r, x) at {mol.scene.duration:g} h (r stretched "
                 f"{STRETCH}x; dashed: r_b), {mol.grid}")
    return _save(fig, out / "baseline_vs_mol_section.png")


def _drift(fig_data, out):
    import matplotlib.pyplot as plt
    drift = fig_data.get("drift", {})
    if not drift:
        return None
    fig, ax = plt.subplots(figsize=(8, 4.8))
    for label, (t, d) in drift.items():
        style = "-" if label.startswith("MOL") else "--"
        ax.semilogy(t[1:], np.maximum(np.abs(d[1:]), 1e-17), style, label=label)
    ax.axhline(1e-10, color="k", lw=0.8, ls=":", label="MOL bound 1e-10")
    ax.set_xlabel("t (h)")
    ax.set_ylabel("|M(t) - M(0)| / M(0)")
    ax.set_title("Total tracer drift, paper scene (MOL: round-off; baseline: advective form)")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    return _save(fig, out / "tracer_drift.png")


def _paper(fig_data, out):
    import matplotlib.pyplot as plt
    if "psi" not in fig_data:
        return None
    fig, axes = plt.subplots(3, 1, figsize=(11, 10))
    x, r, psi = fig_data["psi"]
    ax = axes[0]
    lim = float(np.max(np.abs(psi)))
    im = ax.contourf(x, r, psi, levels=np.linspace(-lim, lim, 21), cmap="RdBu_r")
    ax.contour(x, r, psi, levels=np.linspace(-lim, lim, 21)[1:-1], colors="k",
               linewidths=0.4)
    ax.set_aspect(STRETCH)
    fig.colorbar(im, ax=ax, label="psi (mm^3/h)")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("r (mm)")
    ax.set_title("Stream function (Fig. 3b): psi > 0 counter-clockwise (left), "
                 "psi < 0 clockwise (right)")
    if "inner_peaks" in fig_data:
        xc, row, peaks = fig_data["inner_peaks"]
        ax = axes[1]
        ax.plot(xc, row, label="inner-layer depth average at 5 h")
        L = x[-1]
        for k, c in enumerate(L * np.arange(1, 8) / 8):
            ax.axvline(c, color="0.6", ls=":", lw=1, label="initial centres" if k == 0 else None)
        ax.plot(peaks, np.interp(peaks, xc, row), "rv", label="pulses found")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("phi")
        ax.set_title("Inner-layer pulses at 5 h are narrower-spaced than initially")
        ax.legend(fontsize=8)
    if "from_below" in fig_data:
        xb, tb, D = fig_data["from_below"]
        ax = axes[2]
        im = ax.imshow(D, aspect="auto", extent=(0, xb[-1] + xb[0], tb[-1], 0), cmap="magma")
        fig.colorbar(im, ax=ax, label="phi at the outer wall")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("t (h)")
        ax.set_title("Surface diagram of tracer that starts in the inner layer (off-centre "
                     "pulses): blurred trajectories towards the centre")
    fig.tight_layout()
    return _save(fig, out / "paper_checks.png")


def _readback(fig_data, out):
    import matplotlib.pyplot as plt
    if "readback" not in fig_data:
        return None
    t, var, slope, icpt, D = fig_data["readback"]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(t * 60, var, color="0.7", lw=0.8)
    ax.plot(t * 60, var.mean(axis=1), "b-", lw=2, label="mean of 7 pulses")
    ax.plot(t * 60, icpt + slope * t, "r--",
            label=f"fit: D = slope/2 = {slope / 2:.2f} mm^2/h (true {D:g})")
    ax.set_xlabel("t (min)")
    ax.set_ylabel("variance of the Gaussian fit (mm^2)")
    ax.set_title("Diffusion read back from the surface diagram, no flow (as Fig. 2b)")
    ax.legend()
    ax.grid(True, alpha=0.3)
    return _save(fig, out / "diffusion_readback.png")
