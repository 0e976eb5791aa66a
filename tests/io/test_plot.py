import numpy as np
import pytest
from matplotlib.collections import PolyCollection, QuadMesh
from matplotlib.colors import Normalize, PowerNorm
from matplotlib.figure import Figure

from mol_drum import Grid, Observe, Scene, plot, solve
from mol_drum.numerics.initial import pulses
from mol_drum.run.companion import InnerOnly, from_below_scene, solve_from_below

#: The PNGs of a run folder, in run_figures order.
FIGURES = ["velocity_profiles.png", "radial_velocity.png", "streamlines.png", "diagram.png",
           "cross_section.png", "tracer_drift.png"]
RUN_FIGURES = ["diagram", "cross_section", "tracer_drift"]
FLOW_FIGURES = ["velocity_profiles", "radial_velocity", "streamlines"]


@pytest.fixture(scope="module")
def result(grid_s):
    """0.5 h of the paper scene on 40 x (3 + 2) cells, diagram every 0.05 h, 2 snapshots."""
    scene = Scene(duration=0.5, observe=Observe(diagram_every=0.05, snapshots=(0.25, 0.5)))
    return solve(scene, grid_s)


def _meshes(ax):
    return [c for c in ax.collections if isinstance(c, QuadMesh)]


@pytest.mark.parametrize("function", RUN_FIGURES + FLOW_FIGURES)
def test_draws_into_the_given_axes_and_returns_its_figure(result, function):
    fig = Figure()
    ax, other = fig.subplots(1, 2)
    out = getattr(plot, function)(result, ax=ax)
    assert out is fig
    assert ax.lines or ax.collections
    assert not other.lines and not other.collections
    assert fig._suptitle is None                    # the user's figure: axes title only
    expected = "paper geometry and flow" if function in FLOW_FIGURES else "duration 0.5 h"
    assert expected in ax.get_title()


@pytest.mark.parametrize("function", RUN_FIGURES + FLOW_FIGURES)
def test_title_false_and_custom(result, function):
    fig = Figure()
    ax = fig.add_subplot()
    getattr(plot, function)(result, ax=ax, title=False)
    assert ax.get_title() == ""
    getattr(plot, function)(result, ax=ax, title="(a)")
    assert ax.get_title() == "(a)"
    own = getattr(plot, function)(result, title=False)
    assert own._suptitle is None
    with pytest.raises(ValueError, match="title"):
        getattr(plot, function)(result, title=3)


@pytest.mark.parametrize("function", ["diagram", "cross_section"])
def test_tracer_figures_default_to_a_power_norm_and_honour_norm_and_cmap(result, function):
    draw = getattr(plot, function)
    mesh, = _meshes(draw(result).axes[0])
    assert isinstance(mesh.norm, PowerNorm) and mesh.norm.gamma == plot.DEFAULT_GAMMA
    assert (mesh.norm.vmin, mesh.norm.vmax) == (0.0, 1.0)
    assert mesh.get_cmap().name == "gray_r"
    mine = Normalize(0.0, 0.5)
    mesh, = _meshes(draw(result, norm=mine, cmap="magma").axes[0])
    assert mesh.norm is mine and mesh.get_cmap().name == "magma"
    mesh, = _meshes(draw(result, norm="linear").axes[0])
    assert type(mesh.norm) is Normalize
    with pytest.raises(ValueError, match="norm"):
        draw(result, norm="log-ish")


def test_power_norm_shows_faint_tracer_darker_than_linear():
    faint = np.array([0.04, 0.13])
    assert np.all(plot.tracer_norm()(faint) > 1.9 * plot.tracer_norm("linear")(faint))


def test_streamlines_honour_cmap_and_norm():
    mesh, = _meshes(plot.streamlines(Scene.paper(), cmap="magma",
                                     norm=Normalize(0, 50)).axes[0])
    assert mesh.get_cmap().name == "magma" and mesh.norm.vmax == 50


def test_default_titles_name_the_parameters_that_differ_not_the_solver():
    scene = Scene.paper().replace(**{"diffusion.surface_axial": 82.0,
                                     "diffusion.surface_radial": 82.0,
                                     "geometry.surface_thickness": 5.0})
    title = plot.diagram(solve(scene.replace(duration=0.1), Grid(20, 2, 2)))._suptitle.get_text()
    assert "D = 82 mm²/h" in title and "surface layer 5 mm" in title
    assert "paper" not in title
    title = plot.velocity_profiles(scene)._suptitle.get_text()    # the flow alone
    assert "surface layer 5 mm" in title and "D =" not in title
    res = solve(scene.replace(duration=0.1), Grid(20, 2, 2))
    title = plot.diagram(res, name="mine")._suptitle.get_text()
    assert "mine" in title and "duration 0.1 h" in title
    assert "rtol" not in title and "grid" not in title and "vanleer" not in title


def test_r_b_is_a_black_line_over_a_white_one(result):
    ax = plot.cross_section(result).axes[0]
    rb = result.scene.geometry.r_boundary
    at_rb = [ln for ln in ax.lines if np.allclose(ln.get_ydata(), rb)]
    colours = sorted(ln.get_color() for ln in at_rb)
    assert colours == ["black", "white"]
    white = next(ln for ln in at_rb if ln.get_color() == "white")
    black = next(ln for ln in at_rb if ln.get_color() == "black")
    assert white.get_linewidth() > black.get_linewidth() and black.get_zorder() > \
        white.get_zorder()


def test_vortex_senses_are_labelled_and_follow_the_flow():
    texts = [t.get_text() for t in plot.streamlines(Scene.paper()).axes[0].texts]
    left, right = sorted((t for t in plot.streamlines(Scene.paper()).axes[0].texts
                          if "clockwise" in t.get_text()), key=lambda t: t.get_position()[0])
    assert "counter-clockwise" in left.get_text()       # surface flows to x = 0 on the left
    assert "counter" not in right.get_text()
    assert sum("clockwise" in t for t in texts) == 2
    reversed_flow = Scene.paper().replace(**{"flow.A": (-20.0, -6.0, -3.0, -1.5)})
    left, right = sorted((t for t in plot.streamlines(reversed_flow).axes[0].texts
                          if "clockwise" in t.get_text()), key=lambda t: t.get_position()[0])
    assert "counter" not in left.get_text() and "counter-clockwise" in right.get_text()


def test_upwelling_zone_is_shaded_where_v_r_is_positive():
    from mol_drum.model.velocity import velocity_profiles

    scene = Scene.paper()
    ax = plot.radial_velocity(scene).axes[0]
    shade, = [c for c in ax.collections if isinstance(c, PolyCollection)]
    xs = np.concatenate([p.vertices[:, 0] for p in shade.get_paths()])
    x = np.linspace(0, scene.geometry.length, 3451)
    up = x[velocity_profiles(scene, x)["vr_inner_at_rb"] > 0]
    assert xs.min() == pytest.approx(up.min(), abs=0.6)
    assert xs.max() == pytest.approx(up.max(), abs=0.6)
    assert "upwelling" in shade.get_label()


def test_measured_points_are_overlaid_on_the_velocity_profile():
    x, v = [50.0, 100.0, 250.0], [-12.0, -18.0, 17.0]
    ax = plot.velocity_profiles(Scene.paper(), data=(x, v), data_label="Fig. 2c").axes[0]
    points = [ln for ln in ax.lines if ln.get_label() == "Fig. 2c"]
    assert len(points) == 1
    np.testing.assert_array_equal(points[0].get_xdata(), x)
    np.testing.assert_array_equal(points[0].get_ydata(), v)
    assert points[0].get_linestyle() == "None"
    with pytest.raises(ValueError, match="data"):
        plot.velocity_profiles(Scene.paper(), data=([1.0, 2.0], [1.0]))


def test_cross_sections_draw_every_requested_snapshot(result):
    fig = plot.cross_sections(result)
    panels = [ax for ax in fig.axes if ax.get_title(loc="left")]
    assert [ax.get_title(loc="left") for ax in panels] == ["t = 0.25 h", "t = 0.5 h"]
    for ax, t in zip(panels, (0.25, 0.5)):
        np.testing.assert_array_equal(_meshes(ax)[0].get_array().reshape(
            result.snapshots[t].shape), result.snapshots[t])
    one = plot.cross_sections(result, times=[0.5])
    assert tuple(one.get_size_inches()) == tuple(plot.cross_section(result).get_size_inches())
    with pytest.raises(ValueError, match=r"kept: \[0.25, 0.5\]"):
        plot.cross_sections(result, times=[0.3])


def test_snapshot_figures_one_per_snapshot_named_like_the_csvs(result):
    figs = plot.snapshot_figures(result)
    assert list(figs) == ["cross_section_0.25h.png", "cross_section_0.5h.png"]
    assert all(isinstance(f, Figure) for f in figs.values())
    assert "t = 0.25 h" in figs["cross_section_0.25h.png"]._suptitle.get_text()
    assert list(plot.snapshot_figures(result, times=[0.5])) == ["cross_section_0.5h.png"]


def test_tracer_from_below_starts_only_below_r_b_and_is_drawn_beside_the_diagram(result):
    scene = from_below_scene(result.scene)
    assert isinstance(scene.initial, InnerOnly) and scene.initial.pulses.count == 6
    below = solve_from_below(result)
    g = result.scene.geometry
    mesh = result.grid.build(g)
    phi0 = scene.initial(mesh.r_centres[:, None], mesh.x_centres[None, :])
    full = pulses(mesh, scene.initial.pulses, g.length)        # exact cell averages
    inner = mesh.r_centres < g.r_boundary
    np.testing.assert_array_equal(phi0[inner], full[inner])
    assert np.all(phi0[~inner] == 0)
    dx = g.length / result.grid.nx                              # six 5 mm pulses per row
    np.testing.assert_allclose(phi0[0].sum() * dx, 6 * 5.0, rtol=1e-9)
    assert below.diagram[0].max() == 0.0          # nothing at the surface at t = 0
    fig = plot.diagram_pair(result, below)
    a, b = fig.axes[:2]
    np.testing.assert_array_equal(_meshes(b)[0].get_array().reshape(below.diagram.shape),
                                  below.diagram)
    assert "below" in b.get_title()
    with pytest.warns(DeprecationWarning, match="below="):    # a figure that solves (F14)
        plot.diagram_pair(result)
    with pytest.raises(ValueError, match="Pulses"):
        from_below_scene(scene)


@pytest.mark.slow
def test_run_figures_are_the_export_files_with_every_requested_snapshot(result):
    figs = plot.run_figures(result, name="tiny")
    assert list(figs) == list(FIGURES)
    panels = [ax for ax in figs["cross_section.png"].axes if ax.get_title(loc="left")]
    assert len(panels) == 2
    assert "tiny" in figs["diagram.png"]._suptitle.get_text()
    figs = plot.run_figures(result, times=[0.25], per_snapshot=True)
    assert list(figs) == list(FIGURES) + ["cross_section_0.25h.png"]
    bare = solve(Scene(duration=0.1, observe=Observe(diagram_every=None, snapshots=(),
                                                     mass=False)), Grid(20, 2, 2))
    assert list(plot.run_figures(bare)) == ["velocity_profiles.png", "radial_velocity.png",
                                            "streamlines.png"]
