"""The planner (inverse/planning.py, inverse/plan_result.py): its predicted sd against the error
bars fit() reports on synthetic records of several durations, against the replicate scatter of
fits, against the coverage study's recorded fits, and its algebra (Schur complement, partial
sums over the rows of one solve)."""

import csv
from pathlib import Path

import numpy as np
import pytest

from mol_drum import CrossSection, Grid, Scene, solve
from mol_drum.analysis.observe import SectionCamera
from mol_drum.inverse import FitLimits, Photometry, camera_diagram, fit, plan
from mol_drum.inverse.fitting import DEFAULT_FREE
from mol_drum.inverse.plan_result import PlanComparison, marginal_covariance

GRID = Grid(86, 4, 3)
FREE = ("diffusion.surface_axial", "flow.A[0]", "geometry.surface_thickness")
EVERY = 1 / 60
CAMERA = dict(pixel_mm=2.0, blur_mm=1.5, noise=0.035, gain=0.7)
TRUTH = Scene.paper().replace(**{"flow.A": (21.0, 5.5, 3.3, 1.2),
                                 "geometry.surface_thickness": 3.9,
                                 "diffusion.surface_axial": 33.0,
                                 "diffusion.surface_radial": 33.0})
COVERAGE_CSV = Path(__file__).resolve().parents[2] / "validation" / "coverage.csv"


def _scene(duration, snapshots=None):
    return TRUTH.replace(duration=duration, **{"observe.diagram_every": EVERY,
                                               "observe.snapshots": snapshots})


def _fit(scene, run, seed, free=FREE, **kw):
    data = camera_diagram(run, offset=0.15, seed=seed, **CAMERA)
    return fit(data, scene, free=free, start="scene", grid=GRID, polish=None,
               limits=FitLimits(basins=False), photometry=Photometry(blur_mm=1.5), **kw)


def _plan(scene, free=FREE, **kw):
    return plan(scene, free=free, every_h=EVERY, grid=GRID, **{**CAMERA, **kw})


@pytest.mark.parametrize("duration", [1.0, 2.0, 4.0])
def test_predicted_sd_within_30_percent_of_the_fits(duration):
    # the thickness's sd falls 13x from 1 h to 4 h: a plan that got the duration, the
    # noise units or the nuisance parameters wrong misses by far more than 30 %
    scene = _scene(duration)
    res = _fit(scene, solve(scene, GRID, scheme="kappa", rtol=1e-3), seed=3)
    p = _plan(scene)
    for n in FREE:
        assert p.stderr[n] == pytest.approx(res.stderr[n], rel=0.30), n


def test_the_section_and_a_free_blur_agree_with_the_joint_fit():
    scene = _scene(1.0, snapshots=(1.0,))
    run = solve(scene, GRID, scheme="kappa", rtol=1e-3)
    r, x = 20 + (np.arange(20) + 0.5), np.arange(345) + 0.5
    phi = SectionCamera(run.r, run.x, r, x, (0.0, 345.0), 1.0).seen(run.snapshots[1.0])
    noisy = 0.1 + 0.8 * phi + 0.02 * np.random.default_rng(5).standard_normal(phi.shape)
    cs = CrossSection(x, r, noisy, t_h=1.0, kind="photo", sigma=0.02)
    free = FREE + ("photometry.blur_mm",)
    res = _fit(scene, run, seed=3, free=free, cross_section=(cs, Photometry(blur_mm=1.0)))
    # the section's gain is 0.8, the diagram's 0.7: what counts is noise / gain
    p = _plan(scene, free=free, cross_section_at=1.0, section_noise=0.02 * 0.7 / 0.8,
              section_blur_mm=1.0, section_pixel_mm=1.0)
    alone = _plan(scene, free=free)
    for n in free:
        assert p.stderr[n] == pytest.approx(res.stderr[n], rel=0.30), n
    assert p.stderr["geometry.surface_thickness"] < 0.1 * alone.stderr[
        "geometry.surface_thickness"]
    assert p.pixels == (alone.pixels[0], 20 * 345)


def test_against_the_coverage_studys_fits():
    """validation/coverage.csv holds 8 fits of the coverage study (camera files: bicubic-
    resampled noise and JPEG; their rows record the fits' independent-pixel sds). The
    white-noise plan predicts those; the fits' corrected sds, and the replicates' scatter,
    are wider by the pixels' correlation, which the plan does not model (checked too)."""
    from mol_drum.verification.coverage import NOISE
    from mol_drum.verification.inverse_recovery import TRUTH as COVERAGE_TRUTH

    rows = list(csv.DictReader(COVERAGE_CSV.open()))
    p = plan(COVERAGE_TRUTH, noise=NOISE, gain=0.70, blur_mm=1.5, pixel_mm=1.0)
    for n in p.names:
        mine = [r for r in rows if r["parameter"] == n]
        independent = np.mean([float(r["stderr_independent"]) for r in mine])
        corrected = np.mean([float(r["stderr"]) for r in mine])
        assert p.stderr[n] == pytest.approx(independent, rel=0.30), n
        assert corrected > 1.3 * p.stderr[n], n


def test_vs_duration_is_the_plan_of_each_duration():
    # one solve of the longest run, partial sums of its rows == a solve of each duration
    base = _plan(_scene(3.0), cross_section_at="end")
    curve = base.vs_duration([1.0, 2.0, 3.0])
    for d, p in zip(curve.sd("geometry.surface_thickness")[0], curve.curves[0]):
        own = _plan(_scene(d), cross_section_at="end")
        for n in FREE:
            assert p.stderr[n] == pytest.approx(own.stderr[n], rel=1e-6), (d, n)


def test_noise_units_and_the_nuisance_parameters():
    scene = _scene(1.0)
    phi = _plan(scene, noise=0.05, gain=None)
    for g in (0.5, 2.0):
        inten = _plan(scene, noise=0.05 * g, gain=g)
        for n in FREE:   # offset and gain fitted: the sd can only grow ...
            assert inten.stderr[n] >= phi.stderr[n] * (1 - 1e-9), n
            # ... and depends on noise / gain only
            assert inten.stderr[n] == pytest.approx(
                _plan(scene, noise=0.05, gain=1.0).stderr[n], rel=1e-6)
    assert _plan(scene, gain=0.7).nuisance == ("photometry.offset", "photometry.gain")
    assert phi.nuisance == ()
    linear = _plan(scene, gain=0.7, illumination="linear")
    assert len(linear.nuisance) == 4


def test_marginal_covariance_is_the_block_of_the_inverse():
    rng = np.random.default_rng(1)
    A = rng.standard_normal((40, 6)) * np.array([1e3, 1, 1e-2, 5, 1, 1])
    F = A.T @ A
    expected = np.linalg.inv(F)[:4, :4]
    np.testing.assert_allclose(marginal_covariance(F, 4), expected, rtol=1e-8)
    F[2, :] = F[:, 2] = 0.0                # a parameter the record does not see
    cov = marginal_covariance(F, 4)
    assert np.isinf(cov[2, 2]) and np.isfinite(cov[0, 0])


def test_compare_tabulates_variants():
    base = _plan(_scene(2.0), free=("geometry.surface_thickness",))
    comp = base.compare([{}, {"initial.count": 5}, {"initial.width": 10.0, "label": "wide"},
                         {"every_h": 1 / 30}, {"duration": 1.0}], durations=[1.0, 2.0])
    assert comp.labels == ("this plan", "initial.count=5", "wide", "every_h=0.03333",
                           "duration=1")
    h = "geometry.surface_thickness"
    sd = [p.stderr[h] for p in comp.plans]
    assert sd[0] == pytest.approx(base.stderr[h], rel=1e-9)
    assert sd[3] > sd[0]                   # half the rows
    assert comp.plans[4].duration == 1.0 and sd[4] > sd[0]
    assert "initial.count=5" in comp.summary()
    t, s = comp.sd(h)
    assert comp.required(h, s[0]) == pytest.approx(1.0)
    mid = np.sqrt(s[0] * s[1])             # halfway in log sd
    assert comp.required(h, mid) == pytest.approx(1.5)
    assert comp.required(h, 0.1 * s[-1]) is None
    fig = comp.figure(target={h: 0.05})
    assert len([a for a in fig.axes if a.get_visible()]) == 1
    assert isinstance(base.vs_duration([1.0, 2.0]), PlanComparison)
    assert "predicted sd" in base.summary()


@pytest.mark.parametrize("kwargs, name", [
    (dict(noise=0.0), "noise"), (dict(every_h=-1.0), "every_h"),
    (dict(illumination="wavy"), "illumination"), (dict(gain=0.0), "gain"),
    (dict(blur_mm=-1.0), "blur_mm"), (dict(cross_section_at=-2.0), "cross_section_at"),
    (dict(cross_section_at="start"), "cross_section_at"),
    (dict(free=("cross_section.blur_mm",)), "cross_section.blur_mm"),
    (dict(free=("flow.Q",)), "flow.Q")])
def test_bad_input_names_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name.replace(".", r"\.")):
        plan(_scene(1.0), **{"grid": GRID, **kwargs})


def test_bad_variants_and_durations():
    base = _plan(_scene(1.0), free=("geometry.surface_thickness",))
    with pytest.raises(ValueError, match="variants"):
        base.compare(["every_h"])
    with pytest.raises(ValueError, match="durations"):
        base.vs_duration([0.001])
    with pytest.raises(ValueError, match="sd"):
        base.vs_duration([1.0]).required("geometry.surface_thickness", 0.0)


@pytest.mark.slow
def test_predicted_sd_against_the_replicate_scatter():
    # 16 replicates x 3 parameters: the rms of (fitted - true) / predicted sd is 1 to
    # about +-10 % when the plan is right
    scene = _scene(2.0)
    run = solve(scene, GRID, scheme="kappa", rtol=1e-3)
    p = _plan(scene)
    z = [(r.values[n] - p.values[n]) / p.stderr[n]
         for r in (_fit(scene, run, seed=s) for s in range(1, 17)) for n in FREE]
    assert np.sqrt(np.mean(np.square(z))) == pytest.approx(1.0, abs=0.30)


@pytest.mark.slow
@pytest.mark.parametrize("duration", [1.0, 2.0, 3.0, 5.0])
def test_predicted_sd_of_every_default_parameter(duration):
    scene = _scene(duration)
    res = _fit(scene, solve(scene, GRID, scheme="kappa", rtol=1e-3), seed=11,
               free=DEFAULT_FREE)
    p = _plan(scene, free=DEFAULT_FREE)
    assert not p.warnings
    for n in p.names:
        assert p.stderr[n] == pytest.approx(res.stderr[n], rel=0.30), n


def test_a_loose_prediction_is_flagged():
    """At 0.5 h with every default parameter free the plan predicts the thickness 3.9 +- 1.7
    mm: the fit of seed 11 ends at 8.6 +- 4.0 mm (measured), so the linear prediction is
    no guide there, and the plan says so."""
    p = _plan(_scene(0.5), free=DEFAULT_FREE)
    assert [w.split(" is ")[0] for w in p.warnings] == [
        "the predicted sd of geometry.surface_thickness"]
    assert "warning: the predicted sd of geometry.surface_thickness" in p.summary()
    assert not _plan(_scene(1.0), free=DEFAULT_FREE).warnings
