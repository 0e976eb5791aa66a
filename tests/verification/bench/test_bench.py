"""The work-precision machinery: candidates, Pareto fronts, interpolation, one tiny run."""

import math

import numpy as np
import pytest

from mol_drum import Grid, Observe, Scene
from mol_drum.verification import bench
from mol_drum.verification.bench.candidates import candidates


def test_ladder_grid_scales_every_count():
    assert bench.ladder_grid(0) == Grid(345, 16, 12)
    assert bench.ladder_grid(1) == Grid(690, 32, 24)
    assert bench.ladder_grid(-2) == Grid(86, 4, 3)
    assert bench.ladder_grid(3).n == 618_240


def test_candidates_cover_schemes_integrators_and_tolerances():
    c = candidates([-2, -1], [1e-3, 1e-4], integrators=["cvode", "scipy-bdf"],
                   schemes=["upwind"], include_baseline=False, extra_rtols=[1e-6])
    assert len(c) == 2 * (2 + 3)          # scipy-bdf: 2 tolerances, cvode: 3
    assert {x.curve for x in c} == {"upwind / cvode", "upwind / scipy-bdf"}
    assert all(x.atol == pytest.approx(1e-3 * x.rtol) for x in c)


def test_pareto_front_and_time_at_error():
    wall = np.array([1.0, 2.0, 3.0, 4.0, 8.0])
    err = np.array([0.1, 0.2, 0.01, 0.001, 0.0005])
    f = bench.pareto_front(wall, err)
    assert list(f) == [0, 2, 3, 4]       # run 1 is slower and worse than run 0
    t, how = bench.time_at_error(wall, err, math.sqrt(0.1 * 0.01))
    assert how == "interpolated" and t == pytest.approx(math.sqrt(1.0 * 3.0))
    assert bench.time_at_error(wall, err, 0.5) == (1.0, "upper bound")
    assert bench.time_at_error(wall, err, 1e-5) == (8.0, "not reached")
    assert bench.time_at_error([], [], 0.1)[1] == "no data"


def test_ratios_of_a_synthetic_table():
    d = {"scheme": "upwind", "integrator": "cvode", "rtol": 1e-4, "atol": 1e-7}

    def row(family, integ, wall, de, fe, rtol=1e-4):
        return {"status": "ok", "family": family, "scheme": "upwind", "integrator": integ,
                "rtol": rtol, "wall_s": wall, "diagram_error": de, "field_error": fe,
                "nx": 1, "n_inner": 1, "n_surface": 1}
    rows = [row("mol", "cvode", 1.0, 0.04, 0.4), row("mol", "cvode", 2.0, 0.01, 0.1),
            row("baseline", "baseline", 10.0, 0.04, 0.4, None),
            row("baseline", "baseline", 40.0, 0.01, 0.3, None),
            row("mol", "scipy-bdf", 3.0, 0.04, 0.4), row("mol", "scipy-bdf", 6.0, 0.01, 0.1)]
    out = {(r["metric"], r["versus"][:8], r["candidate"][:7]): r for r in bench.ratios(rows, d)}
    r = out[("diagram_error", "baseline", "default")]
    assert r["ratio"] == pytest.approx(20.0 / math.sqrt(2.0)) and r["met"]   # 20 s / 1.41 s
    assert out[("diagram_error", "upwind /", "default")]["ratio"] == pytest.approx(3.0)
    lb = out[("field_error", "baseline", "default")]
    assert lb["t_versus_how"] == "not reached" and "lower bound" in lb["note"]


def test_one_tiny_candidate_end_to_end(tmp_path):
    scene = Scene.paper().replace(duration=0.1, observe=Observe(diagram_every=0.05))
    cand = bench.Candidate("mol", "upwind", "cvode", Grid(23, 4, 2), 1e-4, 1e-7)
    ref = bench.make_reference(scene, level=-2, scheme="upwind", verify=False)
    assert set(ref) >= {"diagram", "field_obs", "meta"}
    row = bench.measure_isolated(cand, scene, tmp_path, timeout_s=60)
    assert row["status"] == "ok", row
    assert row["wall_s"] > 0 and row["N"] == 138 and row["steps"] > 0
    bench.score_rows([row], tmp_path, ref)
    assert 0 < row["diagram_error"] < 1 and 0 < row["field_error"] < 1
    path = tmp_path / "ref.npz"
    bench.save_reference(ref, path)
    back = bench.load_reference(path)
    assert back["meta"]["scheme"] == "upwind"
    np.testing.assert_allclose(back["field_obs"], ref["field_obs"])
