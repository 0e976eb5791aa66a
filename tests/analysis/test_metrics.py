"""The benchmark's error measures: conservative, and exact for piecewise-constant fields."""

import numpy as np
import pytest

from mol_drum.analysis import metrics
from mol_drum.numerics.edges import edges_from_centres


def _random_edges(rng, lo, hi, n):
    inner = np.sort(rng.uniform(lo, hi, n - 1))
    return np.concatenate([[lo], inner, [hi]])


def test_edges_from_centres_recovers_uniform_faces():
    faces = np.linspace(0.0, 345.0, 70)
    centres = 0.5 * (faces[1:] + faces[:-1])
    np.testing.assert_allclose(edges_from_centres(centres, 0.0, 345.0), faces,
                               atol=1e-12)


def test_edges_from_centres_gives_dual_cells_of_nodes():
    nodes = np.linspace(0.0, 10.0, 6)
    e = edges_from_centres(nodes, 0.0, 10.0)
    np.testing.assert_allclose(e, [0, 1, 3, 5, 7, 9, 10])


def test_edges_from_centres_rejects_unsorted():
    with pytest.raises(ValueError):
        edges_from_centres([1.0, 0.5], 0.0, 2.0)


def test_average_1d_conserves_and_is_exact_on_unions():
    rng = np.random.default_rng(0)
    src = np.linspace(0.0, 345.0, 1381)
    v = rng.uniform(size=(5, 1380))
    dst = _random_edges(rng, 0.0, 345.0, 37)
    out = metrics.average_1d(v, src, dst)
    np.testing.assert_allclose(out @ np.diff(dst), v @ np.diff(src), rtol=1e-12)
    # A field constant on the coarse cells is returned unchanged from any finer mesh.
    coarse = np.linspace(0.0, 345.0, 70)
    c = rng.uniform(size=69)
    fine = np.linspace(0.0, 345.0, 69 * 4 + 1)
    np.testing.assert_allclose(metrics.average_1d(np.repeat(c, 4), fine, coarse), c,
                               rtol=1e-12)


def test_average_2d_conserves_volume_weighted_total():
    rng = np.random.default_rng(1)
    r_src = _random_edges(rng, 20.0, 40.0, 13)
    x_src = _random_edges(rng, 0.0, 345.0, 50)
    r_dst, x_dst = metrics.observation_edges(20.0, 36.4, 40.0, 345.0)
    f = rng.uniform(size=(13, 50))
    out = metrics.average_2d(f, r_src, x_src, r_dst, x_dst)
    vol_src = np.pi * np.diff(r_src**2)[:, None] * np.diff(x_src)[None, :]
    vol_dst = np.pi * np.diff(r_dst**2)[:, None] * np.diff(x_dst)[None, :]
    assert np.sum(out * vol_dst) == pytest.approx(np.sum(f * vol_src), rel=1e-12)
    assert out.min() >= f.min() - 1e-12 and out.max() <= f.max() + 1e-12


def test_average_2d_exact_for_piecewise_constant_on_observation_bins():
    rng = np.random.default_rng(2)
    r_obs, x_obs = metrics.observation_edges(20.0, 36.4, 40.0, 345.0)
    c = rng.uniform(size=(r_obs.size - 1, x_obs.size - 1))
    # Refine every bin 3 x 2 (r x x) and copy the bin value into its sub-cells.
    r_f = np.concatenate([np.linspace(a, b, 4)[:-1] for a, b in zip(r_obs[:-1], r_obs[1:])]
                         + [[r_obs[-1]]])
    x_f = np.concatenate([np.linspace(a, b, 3)[:-1] for a, b in zip(x_obs[:-1], x_obs[1:])]
                         + [[x_obs[-1]]])
    fine = np.repeat(np.repeat(c, 3, axis=0), 2, axis=1)
    np.testing.assert_allclose(metrics.average_2d(fine, r_f, x_f, r_obs, x_obs), c, rtol=1e-12)


def test_observation_edges_have_r_b_and_about_1_mm():
    r, x = metrics.observation_edges(20.0, 36.4, 40.0, 345.0)
    assert 36.4 in r
    assert np.all(np.diff(r) > 0.8) and np.all(np.diff(r) < 1.2)
    assert x.size - 1 == 345


def test_errors_zero_for_identical_and_scale_correctly():
    rng = np.random.default_rng(3)
    x_ref = np.linspace(0.0, 345.0, 691)
    ref = rng.uniform(size=(7, 690))
    # Candidate on cells twice as coarse, holding the exact averages: zero error.
    x_c = x_ref[::2]
    cand = 0.5 * (ref[:, ::2] + ref[:, 1::2])
    assert metrics.diagram_error(cand, x_c, ref, x_ref) == pytest.approx(0.0, abs=1e-14)
    assert metrics.diagram_error(1.1 * cand, x_c, ref, x_ref) > 0
    # A uniform 10 % scaling of the reference gives a relative error of exactly 0.1.
    r_obs, x_obs = metrics.observation_edges(20.0, 36.4, 40.0, 345.0)
    f_obs = rng.uniform(size=(r_obs.size - 1, x_obs.size - 1))
    assert metrics.field_error(1.1 * f_obs, r_obs, x_obs, f_obs, r_obs, x_obs) == \
        pytest.approx(0.1, rel=1e-12)


def test_diagram_error_rejects_row_mismatch():
    with pytest.raises(ValueError):
        metrics.diagram_error(np.ones((3, 4)), np.linspace(0, 1, 5), np.ones((4, 4)),
                              np.linspace(0, 1, 5))


def test_edges_from_centres_ends():
    t = np.array([0.0, 1.0, 3.0])
    np.testing.assert_array_equal(edges_from_centres(t, ends="centres"), [0.0, 0.5, 2.0, 3.0])
    np.testing.assert_array_equal(edges_from_centres(t, ends="half"), [-0.5, 0.5, 2.0, 4.0])
    np.testing.assert_array_equal(edges_from_centres([2.0]), [1.5, 2.5])
    with pytest.raises(ValueError, match="ends"):
        edges_from_centres(t, ends="wall")
    with pytest.raises(ValueError, match="walls"):
        edges_from_centres(t, 0.0, ends="walls")
