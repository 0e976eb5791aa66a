"""Figures of ``python -m mol_drum.validate --out DIR``, drawn from the cases' figure data.

Each function takes the :class:`~mol_drum.verification.validate.cases.context.FigureData`
the checks filled in and returns a :class:`matplotlib.figure.Figure` built without pyplot
(no backend is switched, no global state touched), or None when the checks it draws were
not run. :func:`write_figures` saves them as PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...io.plot import R_STRETCH
from .cases.context import FigureData

__all__ = ["write_figures", "convergence", "agreement_diagram", "agreement_section",
           "tracer_drift", "paper_checks", "diffusion_readback"]


def write_figures(ctx, out) -> list:
    """Write every figure whose data is present to ``out``; return the paths written."""
    out = Path(out)
    written = []
    for name, draw in FIGURES.items():
        fig = draw(ctx.figures)
        if fig is not None:
            path = out / f"{name}.png"
            fig.savefig(path, dpi=110, bbox_inches="tight")
            written.append(path)
    return written


def _figure(figsize, rows=1, cols=1, **subplots):
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    return fig, fig.subplots(rows, cols, squeeze=False, **subplots)


def _label(ax, xlabel, ylabel, title, legend=7, grid="both"):
    """Axis labels, title, a legend of font size ``legend`` (None: none) and a light grid
    (``grid``: which ticks, None: none)."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if legend is not None:
        ax.legend(fontsize=legend)
    if grid is not None:
        ax.grid(True, which=grid, alpha=0.3)


def convergence(data: FigureData):
    """Errors of the analytic and manufactured cases against h, and MOL - baseline per scheme."""
    conv, agree = data.convergence, data.agreement
    if not conv and not agree:
        return None
    fig, axes = _figure((13, 5), 1, 2, gridspec_kw={"wspace": 0.3})
    ax = axes[0, 0]
    for label, curve in conv.items():
        h, err = np.asarray(curve.h), np.asarray(curve.errors)
        rel_h = h / h[0]
        line, = ax.loglog(rel_h, err, "o-", label=f"{label} (expected {curve.order})")
        ax.loglog(rel_h, err[0] * rel_h ** curve.order, ":", color=line.get_color(), lw=1)
    ax.set_xticks([1 / 8, 1 / 4, 1 / 2, 1], ["1/8", "1/4", "1/2", "1"])
    ax.minorticks_off()
    _label(ax, "grid spacing h / h_coarsest", "error (max abs, or rel. L2 for MMS)",
           "Analytic and manufactured solutions\n(dotted: slope of the expected order)")
    ax = axes[0, 1]
    for scheme, c in agree.items():
        line, = ax.loglog(c.dx, c.diagram, "o-", label=f"{scheme}: surface diagram")
        ax.loglog(c.dx, c.section, "s--", color=line.get_color(), label=f"{scheme}: 5 h section")
    if agree:
        first = next(iter(agree.values()))
        dx = np.asarray(first.dx)
        ax.loglog(dx, first.diagram[0] * (dx / dx[0]), "k:", lw=1, label="order 1")
    _label(ax, "axial cell size dx (mm), Grid(69m, 9m, 2m)",
           "rel. L2 difference MOL - baseline", "Baseline agreement on the paper scene")
    return fig


def _difference(pair, field):
    """baseline - MOL of ``field`` ("diagram" or "final") and a symmetric colour limit."""
    diff = getattr(pair.baseline, field) - getattr(pair.mol, field)
    return diff, float(np.max(np.abs(diff))) or 1.0


def agreement_diagram(data: FigureData):
    """The surface diagrams of MOL upwind and the baseline on the finest agreement grid."""
    pair = data.finest_upwind
    if pair is None:
        return None
    mol, fd = pair.mol, pair.baseline
    fig, axes = _figure((14, 5), 1, 3, sharey=True)
    axes = axes[0]
    ext = (0, mol.scene.geometry.length, mol.diagram_times[-1], 0)
    diff, lim = _difference(pair, "diagram")
    panels = ((mol.diagram, "method of lines (upwind FV, CVODE)", "viridis", 0, 1),
              (fd.diagram, "baseline (explicit FD, forward Euler)", "viridis", 0, 1),
              (diff, "baseline - MOL", "RdBu_r", -lim, lim))
    images = []
    for ax, (values, title, cmap, lo, hi) in zip(axes, panels):
        images.append(ax.imshow(values, aspect="auto", extent=ext, cmap=cmap, vmin=lo, vmax=hi))
        ax.set_title(title)
        ax.set_xlabel("x (mm)")
    fig.colorbar(images[0], ax=axes[:2], label="phi at the outer wall")
    fig.colorbar(images[2], ax=axes[2], label="difference in phi")
    axes[0].set_ylabel("t (h)")
    fig.suptitle(f"Surface spatio-temporal diagram, paper scene, {mol.grid}")
    return fig


def agreement_section(data: FigureData):
    """The 5 h cross-sections of MOL upwind and the baseline, and their difference."""
    pair = data.finest_upwind
    if pair is None:
        return None
    mol, fd = pair.mol, pair.baseline
    g = mol.scene.geometry
    ext = (0, g.length, g.r_inner, g.r_outer)
    fig, axes = _figure((12, 8.5), 3, 1, sharex=True)
    axes = axes[:, 0]
    diff, lim = _difference(pair, "final")
    panels = ((mol.final, "method of lines (upwind FV)", "viridis", 0, 1),
              (fd.final, "baseline (explicit FD)", "viridis", 0, 1),
              (diff, "baseline - MOL", "RdBu_r", -lim, lim))
    for ax, (values, title, cmap, lo, hi) in zip(axes, panels):
        im = ax.imshow(values, origin="lower", extent=ext, cmap=cmap, vmin=lo, vmax=hi,
                       aspect=R_STRETCH, interpolation="nearest")
        ax.axhline(g.r_boundary, color="w" if cmap == "viridis" else "k", lw=0.6, ls="--")
        ax.set_title(title)
        ax.set_ylabel("r (mm)")
        fig.colorbar(im, ax=ax, label="phi" if cmap == "viridis" else "difference")
    axes[-1].set_xlabel("x (mm)")
    fig.suptitle(f"Cross-section phi(r, x) at {mol.scene.duration:g} h (r stretched "
                 f"{R_STRETCH}x; dashed: r_b), {mol.grid}")
    return fig


def tracer_drift(data: FigureData):
    """Relative drift of the total tracer against t: MOL (round-off) and the baseline."""
    if not data.drift:
        return None
    fig, axes = _figure((8, 4.8))
    ax = axes[0, 0]
    for label, curve in data.drift.items():
        style = "-" if label.startswith("MOL") else "--"
        ax.semilogy(curve.times[1:], np.maximum(np.abs(curve.drift[1:]), 1e-17), style,
                    label=label)
    ax.axhline(1e-10, color="k", lw=0.8, ls=":", label="MOL bound 1e-10")
    _label(ax, "t (h)", "|M(t) - M(0)| / M(0)",
           "Total tracer drift, paper scene (MOL: round-off; baseline: advective form)")
    return fig


def paper_checks(data: FigureData):
    """psi (Fig. 3b), the inner-layer pulses at 5 h (Fig. 1c), tracer that starts below."""
    if data.psi is None:
        return None
    fig, axes = _figure((11, 10), 3, 1)
    axes = axes[:, 0]
    s = data.psi
    lim = float(np.max(np.abs(s.psi)))
    levels = np.linspace(-lim, lim, 21)
    ax = axes[0]
    im = ax.contourf(s.x, s.r, s.psi, levels=levels, cmap="RdBu_r")
    ax.contour(s.x, s.r, s.psi, levels=levels[1:-1], colors="k", linewidths=0.4)
    ax.set_aspect(R_STRETCH)
    fig.colorbar(im, ax=ax, label="psi (mm^3/h)")
    _label(ax, "x (mm)", "r (mm)", "Stream function (Fig. 3b): psi > 0 counter-clockwise "
           "(left), psi < 0 clockwise (right)", legend=None, grid=None)
    if data.inner_pulses is not None:
        p = data.inner_pulses
        ax = axes[1]
        ax.plot(p.x, p.depth_average, label="inner-layer depth average at 5 h")
        for k, c in enumerate(p.initial_centres):
            ax.axvline(c, color="0.6", ls=":", lw=1, label="initial centres" if k == 0 else None)
        ax.plot(p.peaks, np.interp(p.peaks, p.x, p.depth_average), "rv", label="pulses found")
        _label(ax, "x (mm)", "phi", "Inner-layer pulses at 5 h are narrower-spaced than "
               "initially", legend=8, grid=None)
    if data.from_below is not None:
        d = data.from_below
        ax = axes[2]
        im = ax.imshow(d.phi, aspect="auto", extent=(0, d.length, d.times[-1], 0),
                       cmap="magma")
        fig.colorbar(im, ax=ax, label="phi at the outer wall")
        _label(ax, "x (mm)", "t (h)", "Surface diagram of tracer that starts in the inner "
               "layer (off-centre pulses): blurred trajectories towards the centre",
               legend=None, grid=None)
    fig.tight_layout()
    return fig


def diffusion_readback(data: FigureData):
    """Variance of the Gaussian fits against time and the fitted line (as Fig. 2b)."""
    rb = data.readback
    if rb is None:
        return None
    fig, axes = _figure((7, 4.5))
    ax = axes[0, 0]
    minutes = rb.times * 60
    ax.plot(minutes, rb.variances, color="0.7", lw=0.8)
    ax.plot(minutes, rb.variances.mean(axis=1), "b-", lw=2,
            label=f"mean of {rb.variances.shape[1]} pulses")
    ax.plot(minutes, rb.intercept + rb.slope * rb.times, "r--",
            label=f"fit: D = slope/2 = {rb.slope / 2:.2f} mm^2/h (true {rb.true_D:g})")
    _label(ax, "t (min)", "variance of the Gaussian fit (mm^2)",
           "Diffusion read back from the surface diagram, no flow (as Fig. 2b)", legend=10,
           grid="major")
    return fig


#: file name (without .png) -> figure function, in the order they are written.
FIGURES = {"convergence": convergence, "baseline_vs_mol_diagram": agreement_diagram,
           "baseline_vs_mol_section": agreement_section, "tracer_drift": tracer_drift,
           "paper_checks": paper_checks, "diffusion_readback": diffusion_readback}
