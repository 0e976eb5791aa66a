import argparse
import json

import numpy as np
import pytest

from mol_drum import Grid, Observe, Scene, solve
from mol_drum.analysis.compare import compare, compare_figures, main, register
from mol_drum.analysis.metrics import relative_l2
from mol_drum.io.export import save

OBSERVE = Observe(diagram_every=0.05, snapshots=(0.25, 0.5))


@pytest.fixture(scope="module")
def runs(grid_s):
    """0.5 h on 40 x (3 + 2) cells: D = 30, D = 82, and D = 30 on a finer grid."""
    base = Scene(duration=0.5, observe=OBSERVE)
    d82 = base.replace(**{"diffusion.surface_axial": 82.0})
    return (solve(base, grid_s), solve(d82, grid_s),
            solve(base, Grid(60, 4, 3)))


def test_a_run_compared_with_itself_is_zero(runs):
    a, _, _ = runs
    c = compare(a, a)
    assert c.diagram_l2 == 0.0 and c.section_l2 == 0.0
    assert c.differences == {} and c.section_time == 0.5 and c.times.size == 11
    assert "nothing" in c.summary()


def test_two_different_runs_differ_and_name_the_parameter(runs):
    a, b, _ = runs
    c = compare(a, b, names=("D30", "D82"))
    assert c.differences == {"diffusion.surface_axial": (30.0, 82.0)}
    # same grid: the common grid is the runs' own, so the numbers are the plain rel. L2
    dx = np.diff(a.grid.build(a.scene.geometry).x_faces)
    assert c.diagram_l2 == pytest.approx(relative_l2(a.diagram, b.diagram, dx[None, :]),
                                         rel=1e-12)
    assert c.diagram_l2 > 0.01 and c.section_l2 > 0
    assert "diffusion.surface_axial: 30 -> 82" in c.summary()
    assert c.drift == (a.mass_drift, b.mass_drift)
    assert set(compare_figures(c)) == {"compare_diagram.png", "compare_cross_section.png"}


def test_different_grids_are_averaged_conservatively_onto_the_coarser(runs):
    a, _, fine = runs
    c = compare(fine, a)
    assert c.x_edges.size - 1 == 40 and c.r_edges.size - 1 == 5
    assert {"grid.nx", "grid.n_inner", "grid.n_surface"} <= set(c.differences)
    # conservative: each averaged section keeps its run's total tracer
    vol = np.pi * np.diff(c.r_edges ** 2)[:, None] * np.diff(c.x_edges)[None, :]
    mesh = fine.grid.build(fine.scene.geometry)
    own = np.pi * np.diff(mesh.r_faces ** 2)[:, None] * np.diff(mesh.x_faces)[None, :]
    assert np.sum(vol * c.sections[0]) == pytest.approx(np.sum(own * fine.final), rel=1e-12)
    assert 0 < c.diagram_l2 < 0.5


def test_runs_of_different_drums_or_no_common_rows(runs, grid_s):
    a, _, _ = runs
    longer = solve(Scene(duration=0.5, observe=OBSERVE).replace(**{"geometry.length": 400.0}),
                   grid_s)
    with pytest.raises(ValueError, match="geometry.length"):
        compare(a, longer)
    other = solve(Scene(duration=0.5, observe=Observe(diagram_every=0.07, snapshots=(0.3,))),
                  grid_s)
    c = compare(a, other)
    assert np.isnan(c.section_l2) and c.section_time is None
    assert c.times.size == 2            # t = 0 and the end
    assert "observe.diagram_every" in c.differences


@pytest.mark.slow
def test_command_line(runs, tmp_path, capsys):
    a, b, _ = runs
    save(a, tmp_path / "d30")
    save(b, tmp_path / "d82")
    assert main([str(tmp_path / "d30"), str(tmp_path / "d82"), "--out",
                 str(tmp_path / "cmp"), "--dpi", "40"]) == 0
    out = capsys.readouterr().out
    assert "diffusion.surface_axial: 30 -> 82" in out and "d30" in out
    numbers = json.loads((tmp_path / "cmp" / "comparison.json").read_text())
    assert numbers["differences"] == {"diffusion.surface_axial": [30.0, 82.0]}
    assert numbers["diagram_rel_l2"] > 0.01
    assert (tmp_path / "cmp" / "compare_diagram.png").stat().st_size > 0
    assert main([str(tmp_path / "d30"), str(tmp_path / "nothing")]) == 2
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["compare", str(tmp_path / "d30"), str(tmp_path / "d30")])
    assert args.handler(args) == 0
    assert "rel. L2 ||A - B|| / ||B|| = 0 " in capsys.readouterr().out
