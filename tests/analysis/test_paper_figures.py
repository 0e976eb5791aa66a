"""The paper's analysis figures compose into a user's figure (ax=, title=, mappable)."""

import numpy as np

from mol_drum.analysis import figures
from mol_drum.analysis.cross_section import CrossSection
from mol_drum.analysis.diagram import Diagram
from mol_drum.analysis.diffusivity import paper_estimates


def test_figures_draw_into_given_axes_and_expose_the_mappable():
    from matplotlib.figure import Figure

    x = np.arange(345) + 0.5
    t = np.arange(121) / 120
    c0 = np.arange(1, 8) * 345 / 8
    c = c0 + 20 * np.sin(2 * np.pi * (c0 / 345 - 0.5)) * t[:, None]
    v = sum(np.exp(-(x - c[:, k:k + 1]) ** 2 / (2 * (4 + 60 * t[:, None]))) for k in range(7))
    d = Diagram(x, t, v)
    est = paper_estimates(d, inner=False)
    fig = Figure()
    axes = fig.subplots(2, 3).ravel()
    assert figures.pulse_profiles(d, est.tracks, ax=axes[0], title=False) is fig
    assert axes[0].get_title() == "" and len(axes[0].lines) == 8      # 4 times, 4 fits
    figures.variances(est.tracks, est.diffusivity, ax=axes[1], title="(b)")
    assert axes[1].get_title() == "(b)"
    figures.velocities(est.velocity, None, 3.6, ax=axes[2])
    assert any("Eq. (5)" in ln.get_label() for ln in axes[2].lines)
    f, m = figures.diagram_tracks(d, est.tracks, ax=axes[3])
    assert f is fig and m in axes[3].collections
    r = 20 + (np.arange(40) + 0.5) * 0.5
    cs = CrossSection(x, r, np.where(r[:, None] < 36.4, 1.0, 0.2) * np.ones(345), t_h=5.0)
    f, m = figures.sections(cs, cs.with_values(cs.values, kind="model"), 36.4, ax=axes[4:6])
    assert f is fig and m in axes[5].collections
    fig.colorbar(m, ax=list(axes[4:6]))                     # one shared colour bar
