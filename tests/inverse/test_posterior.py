"""The posterior of a fit (FitResult.sample): its likelihood is the fit's, batched and single
solves agree, the chain's bookkeeping, and on a Gaussian case the posterior sd are the fit's.

All on a tiny grid, 40 x (3 + 2) kappa, with a 30 min record of 5 mm pixels: one solve costs
a few ms, so a chain of a few hundred steps runs in tens of seconds (the slow test)."""

import dataclasses
import importlib.util
import warnings

import numpy as np
import pytest

from mol_drum import Grid, solve
from mol_drum.analysis.diagram import Diagram
from mol_drum.inverse import FitLimits, Photometry, camera_diagram, fit
from mol_drum.numerics.method import Solver
from mol_drum.verification.inverse_recovery import TRUTH

#: The chain's tests need emcee (the [bayes] extra, in the test extra); importance sampling
#: and the likelihood do not.
needs_emcee = pytest.mark.skipif(importlib.util.find_spec("emcee") is None,
                                 reason="emcee (the [bayes] extra) is not installed")

from mol_drum.inverse.posterior import MIN_TAU_LENGTH, QUANTILES, _Likelihood  # noqa: E402

GRID = Grid(40, 3, 2)
SOLVER = Solver(scheme="kappa")
FREE = ("diffusion.surface_axial", "flow.A[0]")


def _fit(data):
    return fit(data, TRUTH.replace(**{"diffusion.surface_axial": 30.0}), free=FREE,
               start="scene", photometry=Photometry(blur_mm=1.5), polish=None, grid=GRID,
               solver=SOLVER, limits=FitLimits(basins=False))


@pytest.fixture(scope="module")
def truth_run():
    return solve(TRUTH.replace(duration=0.5), GRID, solver=SOLVER)


@pytest.fixture(scope="module")
def tiny(truth_run):
    return _fit(camera_diagram(truth_run, pixel_mm=5.0, blur_mm=1.5, noise=0.02, seed=3))


def test_log_posterior_is_the_fits_chi2_at_the_optimum(tiny):
    """At the fit's optimum the log posterior is -chi2 / (2 T) with the fit's own residuals
    (the same residual, camera and linear map), T = chi2/dof for white noise."""
    like = _Likelihood(tiny, "fit", None, True)
    r = tiny.residuals.values[tiny.data.valid] / tiny.noise_sigma
    assert like.kappa == pytest.approx(1.0)
    assert like.temperature["photometry"] == pytest.approx(tiny.chi2_dof_records["photometry"])
    assert like(like.centre[None])[0] == pytest.approx(-0.5 * float(r @ r) / like.t[0],
                                                       rel=1e-9)
    assert list(like.names) == list(tiny.values)


def test_batched_and_single_solves_agree_and_bounds_cost_nothing(tiny):
    batched = _Likelihood(tiny, "fit", None, True)
    single = _Likelihood(tiny, "fit", None, False)
    p = batched.start(6, 1.0, np.random.default_rng(1))
    a, b = batched(p), single(p)
    assert np.all(np.isfinite(a))
    # log p spans ~ 3 units over one sd; the block-diagonal run agrees to ~0.01 (measured 0.006)
    assert np.max(np.abs(a - b)) < 0.05
    assert np.ptp(a) > 0.5
    outside = p[:2].copy()
    outside[:, 0] = -1.0                       # D < 0: outside its bounds
    before = batched.n_evals
    assert np.all(batched(outside) == -np.inf)
    assert batched.n_evals == before           # no solve for a draw outside the bounds


@needs_emcee
def test_sample_mechanics(tiny):
    calls = []

    class Seen:
        def update(self, done, total, **info):
            calls.append((done, total, info["stage"]))

    with pytest.warns(RuntimeWarning, match=f"shorter than {MIN_TAU_LENGTH}"):
        post = tiny.sample(n_walkers=8, n_steps=12, seed=4, burn=2, progress=Seen())
    assert calls[0] == (1, 12, "sample") and calls[-1] == (12, 12, "sample")
    assert post.names == tuple(tiny.values)
    assert post.chain.shape == (10, 8, 4)
    assert post.samples.shape == (80, 4)
    assert post.log_prob.shape == (10, 8)
    assert 0 < post.acceptance <= 1
    assert set(post.tau) == set(post.names) and all(t > 0 for t in post.tau.values())
    assert post.n_effective == pytest.approx(80 / max(post.tau.values()))
    assert post.n_evaluations > 0 and post.n_failed == 0 and post.batched
    for q in post.intervals.values():
        assert list(q) == list(QUANTILES)
        assert np.all(np.diff(list(q.values())) >= 0)
    assert np.all(post.draws("flow.A[0]") == post.samples[:, 1])
    text = post.summary()
    assert "flow.A[0]" in text and "effective draws" in text and "warning:" in text
    fig = post.figure()
    assert len(fig.axes) == 16
    with pytest.warns(RuntimeWarning):
        again = tiny.sample(n_walkers=8, n_steps=12, seed=4, burn=2)
    assert np.array_equal(again.chain, post.chain)    # seeded: the same draws


@needs_emcee
def test_with_systematics_widens_the_draws_to_the_total(tiny):
    """The chain holds the statistical part; with_systematics adds the rest per parameter,
    sqrt(total^2 - stat^2), so a Gaussian posterior's sd becomes the total (the added
    draws: 80 x 4 with a fixed seed, their sd within 15 % of the asked)."""
    from mol_drum.inverse.systematics import Systematics

    with pytest.warns(RuntimeWarning):
        post = tiny.sample(n_walkers=8, n_steps=12, seed=4, burn=2)
    stat = post.fit_stderr
    total = {n: 3.0 * stat[n] for n in FREE}          # a systematic part 2.83 x the stat
    spread = Systematics(values=dict(tiny.values), stderr=dict(stat), shifts={},
                         systematic={n: np.sqrt(8.0) * stat[n] for n in FREE}, largest={},
                         total_stderr=total)
    wide = post.with_systematics(spread, seed=1)
    for n in FREE:
        assert wide.widened[n] == pytest.approx(np.sqrt(8.0) * stat[n], rel=1e-12)
        added = wide.draws(n) - post.draws(n)
        assert added.std() == pytest.approx(wide.widened[n], rel=0.15)
    assert set(wide.widened) == set(FREE)             # photometric coefficients: no total
    linear = [n for n in post.names if n not in FREE]
    assert len(linear) == 2
    for n in linear:
        assert np.array_equal(wide.draws(n), post.draws(n))
    assert "with_systematics" in wide.summary()
    with pytest.raises(ValueError, match="already widened"):
        wide.with_systematics(spread)
    with pytest.raises(ValueError, match="no total_stderr"):
        post.with_systematics(dataclasses.replace(spread, total_stderr={}))


def test_importance_sampling_gives_the_fits_gaussian(tiny):
    """Independent draws from the fit's Laplace approximation, weighted by the posterior: on
    this nearly Gaussian case most draws count (measured 76 % of 800) and the sd and medians
    are the fit's (sd ratios 0.99-1.05 measured with 800 draws; 300 here, whose own scatter
    is about 6 %)."""
    post = tiny.sample(method="importance", n_draws=300, seed=2)
    assert post.sampler == "importance" and post.chain.shape == (300, 1, 4)
    assert post.n_effective > 0.5 * 300
    assert post.weights.shape == (300,) and post.weights.sum() == pytest.approx(1.0)
    assert post.n_evaluations == 300 + max(300 // 4, 40 * 4)
    for name in post.names:
        assert post.sd[name] / post.fit_stderr[name] == pytest.approx(1.0, abs=0.2), name
        assert abs(post.intervals[name][50.0] - tiny.values[name]) < 0.3 * post.fit_stderr[name]
    assert "importance draws" in post.summary()


def test_a_proposal_that_misses_the_posterior_warns(tiny, monkeypatch):
    """A proposal 3x narrower than the posterior: few draws carry the weight, and it says
    so (the effective draws and the largest weight)."""
    import mol_drum.inverse.importance as imp

    monkeypatch.setattr(imp, "PROPOSAL_SCALE", 0.3)
    with pytest.warns(RuntimeWarning) as seen:
        post = tiny.sample(method="importance", n_draws=200, seed=2)
    notes = " ".join(str(w.message) for w in seen)
    assert "effective draws of 200" in notes and "of the weight" in notes
    assert post.n_effective < imp.MIN_EFFICIENCY * 200


@pytest.mark.parametrize("failing", ["pilot", "main"])
def test_no_finite_draw_is_an_error_naming_the_stage(tiny, monkeypatch, failing):
    """Every draw of a stage outside the posterior (bounds, failed solves): a ValueError,
    not a Posterior resampled from zero weights."""
    import mol_drum.inverse.importance as imp

    real, calls = imp._log_target, []

    def target(like, thetas, *args):
        calls.append(len(thetas))
        out = real(like, thetas, *args)
        stage = "pilot" if len(calls) == 1 else "main"
        return np.full_like(out, -np.inf) if stage == failing else out

    monkeypatch.setattr(imp, "_log_target", target)
    with pytest.raises(ValueError, match=f"no {failing} draw has a finite posterior"):
        tiny.sample(method="importance", n_draws=40, seed=2)
    assert len(calls) == (1 if failing == "pilot" else 2)


def test_the_t_proposals_density_is_scipys():
    from scipy.stats import multivariate_t

    from mol_drum.inverse.importance import _t_draws

    rng = np.random.default_rng(0)
    A = rng.standard_normal((3, 3))
    cov, mean = A @ A.T + 0.1 * np.eye(3), np.array([1.0, -2.0, 0.5])
    x, logq = _t_draws(rng, mean, cov, 7.0, 500)
    np.testing.assert_allclose(logq, multivariate_t(mean, cov, df=7.0).logpdf(x), rtol=1e-10)
    assert np.cov(x.T) == pytest.approx(cov * 7 / 5, rel=0.25)


@pytest.mark.parametrize("kw, match", [
    (dict(method="importance", n_walkers=8), "n_walkers"),
    (dict(method="importance", burn=3), "burn"),
    (dict(n_draws=100), "n_draws"), (dict(dof=5), "dof"),
    (dict(method="gibbs"), "method"),
    (dict(method="importance", n_draws=3), "n_draws"),
    (dict(method="importance", dof=2), "dof")])
def test_bad_sampler_options(tiny, kw, match):
    with pytest.raises(ValueError, match=match):
        tiny.sample(**kw)


@needs_emcee
@pytest.mark.parametrize("kw, match", [
    (dict(n_walkers=6), "n_walkers"), (dict(n_steps=5), "n_steps"),
    (dict(burn=20, n_steps=20), "burn"), (dict(grid="fine"), "grid"),
    (dict(grid="polish"), "polish=None"), (dict(ball=0.0), "ball"),
    (dict(batch="yes"), "batch")])
def test_bad_options(tiny, kw, match):
    with pytest.raises(ValueError, match=match):
        tiny.sample(**kw)


def test_correlated_pixels_raise_the_temperature(truth_run):
    """Noise shared by neighbouring pixels: the fit's variance inflation > 1 becomes the
    likelihood's effective-noise factor kappa (so the posterior widens as the fit's sd)."""
    clean = camera_diagram(truth_run, pixel_mm=5.0, blur_mm=1.5, noise=0.0)
    rng = np.random.default_rng(5)
    n = rng.standard_normal((clean.values.shape[0] + 3, clean.values.shape[1] + 3))
    smooth = sum(n[i:i + clean.values.shape[0], j:j + clean.values.shape[1]]
                 for i in range(4) for j in range(4)) / 4.0
    data = Diagram(clean.x, clean.t, clean.values + 0.02 * smooth, kind="intensity",
                   sigma=0.02)
    res = _fit(data)
    like = _Likelihood(res, "fit", None, True)
    infl = res.diagnostics["error_model"]["variance_inflation"]
    assert like.kappa > 2.0
    assert like.kappa == pytest.approx(np.exp(np.mean(np.log(list(infl.values())))))
    assert like.temperature["photometry"] == pytest.approx(
        res.chi2_dof_records["photometry"] * like.kappa)


@needs_emcee
@pytest.mark.slow
def test_gaussian_posterior_sd_are_the_fits(tiny):
    """2 mm^2/h of D over a 30 min record at 2 % noise: the model is nearly linear over a
    few sd, so the posterior is the fit's Gaussian and its sd must be the fit's (white
    noise, no polish: stderr is the statistical sd) within 20 %; measured 0.88-0.99 with
    ~200 effective draws (their own scatter ~5 %)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)    # < 50 tau: tails not needed here
        post = tiny.sample(n_walkers=16, n_steps=400, seed=1)
    assert post.n_effective > 150
    assert 0.2 < post.acceptance < 0.8
    for name in post.names:
        assert post.sd[name] / tiny.stderr[name] == pytest.approx(1.0, abs=0.2), name
        assert abs(post.intervals[name][50.0] - tiny.values[name]) < 0.3 * tiny.stderr[name]


def test_a_saved_fit_gives_the_same_likelihood(tiny, tmp_path):
    """load_fit's FitResult (data rebuilt as model + residuals, settings and diagnostics from
    fit.json) rebuilds the same forward model: the same log posterior at the same draws."""
    from mol_drum.inverse import load_fit

    tiny.save(tmp_path / "fit")
    back = load_fit(tmp_path / "fit")
    a, b = _Likelihood(tiny, "fit", None, True), _Likelihood(back, "fit", None, True)
    p = a.start(4, 1.0, np.random.default_rng(2))
    assert b.names == a.names and np.allclose(b.centre, a.centre)
    assert np.allclose(b(p), a(p), rtol=1e-6, atol=1e-6)


def test_a_joint_fit_weighs_each_record_by_its_own_temperature():
    """With a cross-section the likelihood has two records, each chi^2 divided by its own
    chi^2/dof (times kappa): at the optimum, the fit's residuals of both."""
    from scipy.interpolate import RegularGridInterpolator

    from mol_drum.analysis.cross_section import CrossSection
    from mol_drum.model.params import Observe

    truth = TRUTH.replace(duration=0.5, observe=Observe(snapshots=(0.5,)))
    run = solve(truth, GRID, solver=SOLVER)
    data = camera_diagram(run, pixel_mm=5.0, blur_mm=1.5, noise=0.02, seed=3)
    x, r = np.arange(69) * 5.0 + 2.5, 20 + (np.arange(20) + 0.5) * 1.0
    R, X = np.meshgrid(r, x, indexing="ij")
    phi = RegularGridInterpolator((run.r, run.x), run.snapshots[0.5], bounds_error=False,
                                  fill_value=None)(np.c_[R.ravel(), X.ravel()])
    noise = 0.05 * np.random.default_rng(1).standard_normal(R.shape)
    cs = CrossSection(x, r, phi.reshape(R.shape) + noise, t_h=0.5, sigma=0.05)
    res = fit(data, truth, free=FREE + ("geometry.surface_thickness",), start="scene",
              photometry=Photometry(blur_mm=1.5), polish=None, grid=GRID, solver=SOLVER,
              limits=FitLimits(basins=False), cross_section=cs)
    like = _Likelihood(res, "fit", None, True)
    post = res.sample(method="importance", n_draws=200, seed=3)     # both records' draws
    assert post.names == tuple(res.values) and post.n_effective > 0.5 * 200
    assert set(like.temperature) == {"photometry", "cross_section"}
    assert list(like.names) == list(res.values)
    chi2 = [float(np.nansum((res.residuals.values[res.data.valid] / 0.02) ** 2)),
            float(np.nansum((res.section_residuals.values[cs.valid] / 0.05) ** 2))]
    want = -0.5 * sum(c / like.temperature[k] for c, k in
                      zip(chi2, ("photometry", "cross_section")))
    assert like(like.centre[None])[0] == pytest.approx(want, rel=1e-6)
