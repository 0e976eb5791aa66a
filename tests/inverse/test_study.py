"""The study fit (mol_drum.inverse.fit_study): two synthetic records at two rotation rates.

The truth is solved on the fit's own grid and scheme (86 x (4 + 3), kappa, tight rtol): these
tests check the study's statistics (the map, the chain rule, the joint covariance) with the
camera noise as the only error; the fit grid's own bias is the single fit's tests' business
(tests/inverse/test_fit.py). Records of 1.5 h at 2 mm pixels, every second row: about 0.1 mm
on the thickness from the faster record alone, 0.24 mm from the slower one.
"""

import numpy as np
import pytest

from mol_drum import Grid, solve
from mol_drum.inverse import FitLimits, Photometry, Record, camera_diagram, fit, fit_study
from mol_drum.inverse.study import StudyForward  # noqa: F401  (importable for the docs)
from mol_drum.inverse.study_map import StudyMap, build_map  # noqa: F401
from mol_drum.inverse.study_result import load_study
from mol_drum.verification.inverse_recovery import TRUTH

FREE = ("diffusion.surface_axial", "flow.A[0]", "geometry.surface_thickness")
GRID = Grid(86, 4, 3)
OMEGAS = (1.0, 1.6)
H = "geometry.surface_thickness"
A0 = "flow.A[0]"
D = "diffusion.surface_axial"


def truth_at(omega):
    return TRUTH.replace(**{"flow.A": tuple(a * omega for a in TRUTH.flow.A),
                            "duration": 1.5})


def make_record(omega, seed):
    truth = truth_at(omega)
    run = solve(truth, GRID, scheme="kappa", rtol=1e-5)
    data = camera_diagram(run, seed=seed, pixel_mm=2.0, blur_mm=1.5, every=2)
    start = truth.replace(**{A0: truth.flow.A[0] * 1.1, H: 3.5, D: 30.0})
    return Record(data, start, name=f"w{omega:g}", factors={"omega": omega},
                  photometry=Photometry(blur_mm=1.5))


@pytest.fixture(scope="module")
def records():
    return [make_record(w, seed) for w, seed in zip(OMEGAS, (1, 2))]


@pytest.fixture(scope="module")
def study(records):
    return fit_study(records, free=FREE, shared=(H,), scale={A0: "omega"}, grid=GRID,
                     polish=None)


@pytest.fixture(scope="module")
def singles(records):
    return [fit(r.diagram, r.scene, free=FREE, start="scene", photometry=r.photometry,
                grid=GRID, polish=None, limits=FitLimits(basins=False, broyden=False))
            for r in records]


def test_study_recovers_the_base_values_within_their_error_bars(study):
    assert study.converged
    assert study.kinds[H] == "shared" and study.kinds[A0] == "base"
    assert abs(study.values[H] - TRUTH.geometry.surface_thickness) < 3 * study.stderr[H]
    assert abs(study.values[A0] - TRUTH.flow.A[0]) < 3 * study.stderr[A0]
    for w in OMEGAS:
        name = f"w{w:g}:{D}"
        assert study.kinds[name] == "record"
        assert abs(study.values[name] - TRUTH.diffusion.surface_axial) < 3 * study.stderr[name]
        # each record's view: its flow.A[0] is base x omega, the thickness the shared one
        view = study.per_record[f"w{w:g}"]
        assert view.values[A0] == pytest.approx(study.values[A0] * w, rel=1e-12)
        assert view.values[H] == study.values[H]
        assert view.stderr[A0] == pytest.approx(study.stderr[A0] * w, rel=1e-6)
    assert abs(study.chi2_dof - 1) < 0.1
    lines = study.summary().splitlines()
    header = next(ln for ln in lines if ln.strip().startswith("parameter"))
    assert header.split()[1:] == ["w1", "w1.6"]
    row = next(ln for ln in lines if ln.startswith(f"~ {A0}"))
    assert f"{study.values[A0] * 1.6:.5g}" in row       # the second column: base x 1.6
    assert any(ln.startswith(f"= {H}") for ln in lines)


def test_the_thickness_is_pinned_better_than_by_either_record(study, singles):
    alone = np.array([s.stderr[H] for s in singles])
    assert study.stderr[H] < 0.95 * alone.min()
    # two independent records: about the inverse-variance combination of the two alone
    assert study.stderr[H] == pytest.approx(1 / np.sqrt(np.sum(alone ** -2.0)), rel=0.2)


def test_per_record_fits_without_a_law_agree_with_single_fits(records, singles):
    free_all = fit_study(records, free=FREE, grid=GRID, polish=None)
    assert all(k == "record" for k in free_all.kinds.values())
    for rec, one in zip(records, singles):
        view = free_all.per_record[rec.name]
        for p in FREE:
            assert abs(view.values[p] - one.values[p]) < 0.05 * one.stderr[p], (rec.name, p)
            assert free_all.values[f"{rec.name}:{p}"] == view.values[p]
            assert view.stderr[p] == pytest.approx(one.stderr[p], rel=0.05), (rec.name, p)
        assert free_all.values[f"{rec.name}:photometry.gain"] == pytest.approx(
            one.values["photometry.gain"], rel=1e-3)


def test_a_power_law_fits_its_exponent(records, study):
    res = fit_study(records, free=FREE, shared=(H,), scale={A0: ("omega", "power")},
                    grid=GRID, polish=None)
    e = res.values["flow.A[0]^omega"]
    assert res.kinds["flow.A[0]^omega"] == "exponent"
    assert abs(e - 1.0) < 3 * res.stderr["flow.A[0]^omega"] < 0.1
    # a free exponent costs the base precision
    assert res.stderr[A0] > study.stderr[A0]


def test_a_callable_law_is_the_linear_law_when_it_is_linear(records, study):
    res = fit_study(records, free=FREE, shared=(H,),
                    scale={A0: lambda base, f: base * f["omega"]}, grid=GRID, polish=None)
    assert res.laws[A0]["law"] == "callable"
    for name in study.values:
        assert res.values[name] == pytest.approx(study.values[name], abs=0.05 *
                                                 study.stderr[name]), name
        assert res.stderr[name] == pytest.approx(study.stderr[name], rel=0.02), name


def test_the_map_derivative_is_the_map_s_own_difference():
    m = StudyMap(rules=[[("z", 0), ("linear", 1, 1.6), ("power", 1, 2, 1.6),
                         ("law", 0, lambda b, f: b ** 2 * f["w"], {"w": 3.0}, 1e-6)]])
    for name in ("s", "b", "e"):
        m.add(name, 1.0, -10, 10, "shared")
    z = np.array([1.3, 2.1, 0.7])
    G = m.derivative(0, z)
    h = 1e-6
    num = np.column_stack([(m.theta(0, z + h * e) - m.theta(0, z - h * e)) / (2 * h)
                           for e in np.eye(3)])
    np.testing.assert_allclose(G, num, rtol=1e-6, atol=1e-8)


def test_the_study_folder_reads_back(tmp_path, study):
    out = tmp_path / "study"
    files = study.save(out)
    assert {"study.json", "summary.csv", "study.png"} <= {p.name for p in files}
    back = load_study(out)
    assert back.values == study.values and back.stderr == study.stderr
    assert back.records == study.records and back.laws == study.laws
    for name in study.records:
        assert back.per_record[name].values == pytest.approx(study.per_record[name].values)
        assert back.per_record[name].stderr == pytest.approx(study.per_record[name].stderr)
    header = (out / "summary.csv").read_text().splitlines()[0].split(",")
    assert header == ["parameter", "kind", "w1", "w1_stderr", "w1.6", "w1.6_stderr"]
    with pytest.raises(ValueError, match="already holds a mol_drum study"):
        study.save(out)
    (out / "mine.txt").write_text("the user's")
    with pytest.raises(ValueError, match="did not write"):
        study.save(out, overwrite=True)
    assert (out / "mine.txt").read_text() == "the user's"
    with pytest.raises(ValueError, match="does not hold a mol_drum study"):
        load_study(tmp_path)


def test_the_law_figure_draws_base_times_factor(study):
    fig = study.figure()
    ax = fig.axes[0]
    assert ax.get_xlabel() == "omega" and ax.get_ylabel() == A0
    x, y = ax.lines[-1].get_data()
    np.testing.assert_allclose(y, study.values[A0] * x)


def test_an_executor_gives_the_serial_study(records, study):
    """The records' solves batched over an executor (and the Jacobians from threads) are
    the serial ones: the same values to the bit."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as pool:
        res = fit_study(records, free=FREE, shared=(H,), scale={A0: "omega"}, grid=GRID,
                        polish=None, executor=pool)
    assert res.values == study.values
    assert res.stderr == study.stderr
    # no solve twice: each record reused the batch's solve (a missed cache adds solves)
    assert res.n_solves == study.n_solves


@pytest.mark.slow
def test_a_process_pool_gives_the_serial_study(records, study):
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2) as pool:
        res = fit_study(records, free=FREE, shared=(H,), scale={A0: "omega"}, grid=GRID,
                        polish=None, executor=pool)
    assert res.values == study.values


@pytest.mark.parametrize("kw, word", [
    (dict(shared=("flow.B[0]",)), "shared names 'flow.B\\[0\\]', which is not free"),
    (dict(scale={A0: "rate"}), "factor 'rate', which record 'w1' does not give"),
    (dict(shared=(A0,), scale={A0: "omega"}), "both shared and scaled"),
    (dict(scale={A0: ("omega", "cubic")}), "is not a law"),
    (dict(start={"nonsense": 1.0}), "not a parameter of the study"),
])
def test_bad_declarations(records, kw, word):
    with pytest.raises(ValueError, match=word):
        fit_study(records, free=FREE, grid=GRID, polish=None, **kw)


def test_bad_records(records):
    r = records[0]
    with pytest.raises(ValueError, match="record names repeat"):
        fit_study([r, r], free=FREE, grid=GRID, polish=None)
    with pytest.raises(ValueError, match="is not a name"):
        Record(r.diagram, r.scene, name="a/b")
    with pytest.raises(ValueError, match="factors\\['omega'\\]"):
        Record(r.diagram, r.scene, name="x", factors={"omega": float("nan")})
    with pytest.raises(ValueError, match="at least one Record"):
        fit_study([], free=FREE)


def test_a_cross_section_in_one_record_pins_the_shared_thickness(records, study):
    from scipy.interpolate import RegularGridInterpolator

    from mol_drum import Observe
    from mol_drum.analysis.cross_section import CrossSection

    truth = truth_at(OMEGAS[0]).replace(observe=Observe(snapshots=(1.5,)))
    run = solve(truth, GRID, scheme="kappa", rtol=1e-5)
    x, r = np.arange(172) * 2.0 + 1.0, 20 + (np.arange(20) + 0.5) * 1.0
    R, X = np.meshgrid(r, x, indexing="ij")
    phi = RegularGridInterpolator((run.r, run.x), run.snapshots[1.5], bounds_error=False,
                                  fill_value=None)(np.c_[R.ravel(), X.ravel()])
    noise = 0.05 * np.random.default_rng(1).standard_normal(R.shape)
    cs = CrossSection(x, r, phi.reshape(R.shape) + noise, t_h=1.5, sigma=0.05)
    first = records[0]
    with_cs = Record(first.diagram, first.scene, cs, name=first.name, factors=first.factors,
                     photometry=first.photometry)
    res = fit_study([with_cs, records[1]], free=FREE, shared=(H,), scale={A0: "omega"},
                    grid=GRID, polish=None)
    view = res.per_record["w1"]
    assert set(view.chi2_dof_records) == {"photometry", "cross_section"}
    assert view.section_model.values.shape == cs.values.shape
    assert res.per_record["w1.6"].section_model is None
    assert res.stderr[H] < 0.5 * study.stderr[H]
    assert abs(res.values[H] - TRUTH.geometry.surface_thickness) < 3 * res.stderr[H]


def test_the_polish_checks_the_study_on_a_finer_grid(records, study):
    from mol_drum.inverse import Polish

    res = fit_study(records, free=FREE, shared=(H,), scale={A0: "omega"}, grid=GRID,
                    polish=Polish(Grid(120, 5, 4), steps=1))
    check = res.diagnostics["check"]
    assert check["cost_final"] <= check["cost_at_fit"]
    assert check["grid"] == "120x(5+4)"
    assert len(check["shift"]) == len(study.values)     # affine "fit": all of z
    # the polish grid's own term |shift| / 3 widens the error bars
    assert all(res.stderr[n] >= 0.999 * study.stderr[n] for n in ("geometry.surface_thickness",
                                                                  A0))


def test_a_spent_time_budget_returns_the_best_point_reached(records):
    res = fit_study(records, free=FREE, shared=(H,), scale={A0: "omega"}, grid=GRID,
                    polish=None, limits=FitLimits(time_budget_s=1e-3))
    assert not res.converged
    assert any("time budget" in w for w in res.warnings)
    assert np.isfinite(res.values[H]) and res.stderr[H] > 0
