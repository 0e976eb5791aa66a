"""Flicker where it happens (issue 29 item 1): a lamp's flicker scales the raw light, before
the reader's ``invert``, so on an inverted record I = c - R the row factors multiply
c - I (``Photometry(flicker="raw")``, the default), not I (``flicker="signal"``, the model
before it, which turns the flicker into a change of the tracer's amplitude and biases D).

The records are :func:`mol_drum.inverse.synthetic.raw_camera_diagram`: reflectances under a
lamp that drifts 3 % over the hour and flickers 1 % per frame, noise on the raw light, then
1 - raw; no offset, gain or row factor of the fit's map makes them.
"""

import numpy as np
import pytest
from PIL import Image

from mol_drum import Grid, solve
from mol_drum.analysis.diagram import Diagram
from mol_drum.inverse import Photometry, fit
from mol_drum.inverse.synthetic import lamp_factors, raw_camera_diagram
from mol_drum.numerics.method import Solver
from mol_drum.verification.inverse_recovery import TRUTH

D = "diffusion.surface_axial"
GRID, SOLVER = Grid(230, 8, 6), Solver(scheme="vanleer")
START = TRUTH.replace(**{D: 30.0, "diffusion.surface_radial": 30.0, "flow.A[0]": 20.0})


@pytest.fixture(scope="module")
def run_1h():
    return solve(TRUTH.replace(duration=1.0), GRID, solver=SOLVER)


# ---------------------------------------------------------------- the record says invert
def test_readers_record_invert_and_csv_keeps_it(tmp_path):
    rng = np.random.default_rng(0)
    frames = tmp_path / "frames"
    frames.mkdir()
    pix = [rng.integers(20, 235, (4, 10), dtype=np.uint8) for _ in range(3)]
    for i, p in enumerate(pix):
        Image.fromarray(p).save(frames / f"f_{i}.png")
    kw = dict(x_mm=(0, 10), cols=(0, 10), rows=(1, 3), every_h=0.1)
    inv = Diagram.from_frames(frames, invert=True, **kw)
    assert inv.inverted == 1.0
    assert Diagram.from_frames(frames, **kw).inverted is None
    expect = 1 - np.array([p[1:3].mean(axis=0) for p in pix]) / 255
    assert np.allclose(inv.values, expect, atol=1e-12)      # c = 1: values are 1 - light
    Image.fromarray(pix[0]).save(tmp_path / "st.png")
    img = Diagram.from_image(tmp_path / "st.png", x_mm=(0, 10), t_h=(0, 1), invert=True)
    assert img.inverted == 1.0 and img.window(t=(0, 0.5)).inverted == 1.0
    back = Diagram.from_csv(inv.to_csv(tmp_path / "d.csv"), kind="intensity")
    assert back.inverted == 1.0 and back == inv
    assert back != Diagram(inv.x, inv.t, inv.values, kind="intensity")
    plain = Diagram.from_csv(img._replace(inverted=None).to_csv(tmp_path / "p.csv"),
                             kind="intensity")
    assert plain.inverted is None
    bad = tmp_path / "bad.csv"
    bad.write_text((tmp_path / "d.csv").read_text().replace("inverted=1.0", "inverted=white"))
    with pytest.raises(ValueError, match="inverted="):
        Diagram.from_csv(bad)
    with pytest.raises(ValueError, match="inverted"):
        Diagram(inv.x, inv.t, inv.values, inverted=-1.0)
    with pytest.raises(ValueError, match="flicker"):
        Photometry(exposure="row", flicker="sensor")


# ---------------------------------------------------------------- the map and its Jacobian
def _forward(data, photometry):
    from mol_drum.inverse.forward import Forward, Record
    from mol_drum.inverse.parameters import ParameterSpec
    from mol_drum.run.progress import as_progress

    spec = ParameterSpec.build(TRUTH, (D,), {})
    rec = Record("diagram", data, 0.035, photometry, (0.0, 345.0))
    return Forward([rec], TRUTH.replace(duration=1.0), spec, (), GRID, SOLVER, None,
                   as_progress(None)), spec


@pytest.mark.parametrize("flicker", ["raw", "signal"])
def test_raw_map_is_exact_and_its_linear_columns_are_the_residuals_derivative(run_1h,
                                                                              flicker):
    """On a clean record at the truth the raw-domain model has no residual (the lamp's
    factors are the row factors, offset 1 - mu background, gain mu (background - tracer),
    mu the lamp's mean), the signal-domain one has; and, at that zero residual, the
    analytic offset and gain columns (the row factors projected out) equal finite
    differences of the residual, which re-solves the factors at every evaluation."""
    data = raw_camera_diagram(run_1h, noise=0.0, seed=3)
    lamp = lamp_factors(data.t, seed=3)
    if flicker == "signal":       # a record whose factors multiply the values themselves
        steady = raw_camera_diagram(run_1h, noise=0.0, drift=0.0, flicker=0.0)
        data = steady.with_values((lamp / lamp.mean())[:, None] * steady.values)
        data = data._replace(inverted=None)
        theta = np.r_[TRUTH.diffusion.surface_axial, 0.15, 0.70]
    else:
        theta = np.r_[TRUTH.diffusion.surface_axial, 1 - lamp.mean() * 0.85,
                      lamp.mean() * 0.70]
    fwd, _ = _forward(data, Photometry(blur_mm=1.5, exposure="row", flicker=flicker))
    r0 = fwd.residual(theta)
    assert np.max(np.abs(r0)) < 1e-6                    # in noise units (sigma 0.035)
    if flicker == "raw":
        other, _ = _forward(data, Photometry(blur_mm=1.5, exposure="row", flicker="signal"))
        assert np.max(np.abs(other.residual(theta))) > 0.05
    J = fwd.jacobian(theta)
    for j in (1, 2):
        h = 1e-5
        th = theta.copy()
        th[j] += h
        th2 = theta.copy()
        th2[j] -= h
        fd = (fwd.residual(th) - fwd.residual(th2)) / (2 * h)
        assert np.allclose(fd, J[:, j], rtol=1e-5, atol=1e-5 * np.abs(J[:, j]).max()), j


# ---------------------------------------------------------------- D
@pytest.mark.slow
def test_d_is_unbiased_with_raw_flicker_and_biased_with_the_signal_model(run_1h):
    """Seeds 1 and 2 of validation/flicker.py (6 seeds there: raw -0.08 % of D, -0.11 sd;
    signal +5.6 %, +7.7 sd)."""
    for seed in (1, 2):
        data = raw_camera_diagram(run_1h, seed=seed)
        got = {}
        for flicker in ("raw", "signal"):
            res = fit(data, START, free=(D, "flow.A[0]"), start="scene", polish=None,
                      grid=GRID, solver=SOLVER,
                      photometry=Photometry(blur_mm=1.5, exposure="row", flicker=flicker))
            got[flicker] = (res.values[D] - TRUTH.diffusion.surface_axial, res.stderr[D])
        assert abs(got["raw"][0]) < 2 * got["raw"][1], seed
        assert abs(got["signal"][0]) > 2 * got["signal"][1], seed
        assert abs(got["signal"][0]) > 3 * abs(got["raw"][0]) + got["raw"][1], seed
