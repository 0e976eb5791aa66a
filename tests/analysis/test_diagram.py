"""Diagram: validation, mol_drum's diagram.csv read exactly, images read to the quantisation."""

import numpy as np
import pytest
from PIL import Image

from mol_drum import Grid, Observe, Scene, solve
from mol_drum.analysis.diagram import Diagram


def _small():
    x = np.arange(10) + 0.5
    t = np.arange(4) / 120
    return x, t, np.linspace(0, 1, 40).reshape(4, 10)


def test_one_home_front_door_and_no_copy_in_inverse():
    import mol_drum
    import mol_drum.inverse

    assert mol_drum.Diagram is Diagram and not hasattr(mol_drum.inverse, "Diagram")


@pytest.mark.parametrize("change, word", [
    (dict(values=np.zeros((3, 10))), "shape"),
    (dict(x=np.r_[0.5, 0.4, np.arange(2, 10) + 0.5]), "x must be strictly increasing"),
    (dict(t=np.array([0.0, 0.02, 0.01, 0.03])), "t must be strictly increasing"),
    (dict(t=np.array([-0.1, 0.0, 0.1, 0.2])), "t must be times >= 0"),
    (dict(kind="rgb"), "kind"),
    (dict(sigma=0.0), "sigma"),
    (dict(sigma=np.ones((2, 2))), "sigma"),
    (dict(mask=np.zeros((4, 10), int)), "mask"),
])
def test_bad_inputs_name_the_argument(change, word):
    x, t, v = _small()
    args = dict(x=x, t=t, values=v) | change
    with pytest.raises(ValueError, match=word):
        Diagram(args.pop("x"), args.pop("t"), args.pop("values"), **args)


def test_nan_needs_a_mask():
    x, t, v = _small()
    v[2, 3] = np.nan
    with pytest.raises(ValueError, match="finite outside the mask.*row 2, column 3"):
        Diagram(x, t, v)
    mask = np.zeros(v.shape, bool)
    mask[2, 3] = True
    d = Diagram(x, t, v, mask=mask)
    assert d.valid.sum() == v.size - 1


def test_run_folder_csv_reads_back_exactly(tmp_path):
    scene = Scene(duration=0.2, observe=Observe(diagram_every=0.05))
    res = solve(scene, Grid(23, 2, 2))
    res.to_csv(tmp_path)
    d = Diagram.from_csv(tmp_path / "diagram.csv")
    assert d == Diagram.from_result(res)
    assert np.array_equal(d.values, res.diagram) and np.array_equal(d.x, res.x)
    assert d.length == pytest.approx(scene.geometry.length, rel=1e-12)


def test_to_csv_round_trip_with_mask(tmp_path):
    x, t, v = _small()
    v = v + np.pi / 7                        # not short decimals
    mask = np.zeros(v.shape, bool)
    mask[1, 2] = True
    d = Diagram(x, t, v, mask=mask)
    back = Diagram.from_csv(d.to_csv(tmp_path / "d.csv"))
    assert np.array_equal(back.mask, mask)
    assert np.array_equal(back.values[~mask], v[~mask])


def test_from_csv_rejects_other_tables(tmp_path):
    p = tmp_path / "mass.csv"
    p.write_text("time_s,total\n0,1\n")
    with pytest.raises(ValueError, match="time_h"):
        Diagram.from_csv(p)


def _render(path, values, bits, rgb=False):
    full = 255 if bits == 8 else 65535
    q = np.round(np.clip(values, 0, 1) * full)
    if bits == 8:
        a = q.astype(np.uint8)
        img = Image.fromarray(np.stack([a, a // 2, a], axis=-1) if rgb else a)
    else:
        img = Image.fromarray(q.astype(np.uint16))
    img.save(path)
    return q / full


@pytest.mark.parametrize("bits", [8, 16])
def test_image_reads_back_to_the_quantisation(tmp_path, bits):
    rng = np.random.default_rng(1)
    values = rng.uniform(0, 1, (30, 69))
    q = _render(tmp_path / "d.png", values, bits)
    d = Diagram.from_image(tmp_path / "d.png", x_mm=(0.0, 345.0), t_h=(0.0, 5.0))
    assert d.kind == "intensity" and d.shape == (30, 69)
    assert np.allclose(d.x, (np.arange(69) + 0.5) * 5.0, rtol=0, atol=1e-12)
    assert np.allclose(d.t, (np.arange(30) + 0.5) * 5.0 / 30, rtol=0, atol=1e-12)
    assert np.array_equal(d.values, q)
    assert np.max(np.abs(d.values - values)) <= 0.5 / (255 if bits == 8 else 65535) + 1e-12


def test_image_invert_crop_and_channels(tmp_path):
    values = np.tile(np.linspace(0, 1, 20), (10, 1))
    q = _render(tmp_path / "c.png", values, 8, rgb=True)
    d = Diagram.from_image(tmp_path / "c.png", x_mm=(10, 20), t_h=(1, 2), crop=(2, 8, 5, 15),
                           channel="r", invert=True)
    assert d.shape == (6, 10)
    assert np.allclose(d.values, 1 - q[2:8, 5:15])
    assert np.allclose(d.x, 10 + (np.arange(10) + 0.5))
    g = Diagram.from_image(tmp_path / "c.png", x_mm=(0, 1), t_h=(0, 1), channel="g")
    assert np.allclose(g.values, np.floor(q * 255 / 2) / 255)
    luma = Diagram.from_image(tmp_path / "c.png", x_mm=(0, 1), t_h=(0, 1))
    assert np.allclose(luma.values, (0.299 + 0.114) * q + 0.587 * np.floor(q * 255 / 2) / 255)


@pytest.mark.parametrize("kw, word", [
    (dict(x_mm=(5.0, 5.0)), "x_mm"),
    (dict(t_h=(1.0, 0.0)), "t_h"),
    (dict(crop=(0, 50, 0, 5)), "crop"),
    (dict(channel="hue"), "channel"),
])
def test_bad_image_options(tmp_path, kw, word):
    _render(tmp_path / "d.png", np.zeros((4, 4)), 8)
    args = dict(x_mm=(0, 1), t_h=(0, 1)) | kw
    with pytest.raises(ValueError, match=word):
        Diagram.from_image(tmp_path / "d.png", **args)


def test_noise_estimate_from_time_differences():
    x = np.arange(345) + 0.5
    t = np.arange(601) / 120
    clean = np.exp(-(x[None, :] - 100 - 20 * t[:, None]) ** 2 / (2 * (4 + 60 * t[:, None])))
    noisy = clean + 0.035 * np.random.default_rng(0).standard_normal(clean.shape)
    assert Diagram(x, t, noisy).noise_sigma() == pytest.approx(0.035, rel=0.01)
    assert Diagram(x, t, clean).noise_sigma() < 1e-3
    assert Diagram(x, t, noisy, sigma=0.05).noise_sigma() == 0.05


def test_window():
    x, t, v = _small()
    w = Diagram(x, t, v).window(x=(2, 6), t=(0.005, 1))
    assert np.array_equal(w.x, x[2:6]) and np.array_equal(w.t, t[1:])
    with pytest.raises(ValueError, match="x window"):
        Diagram(x, t, v).window(x=(100, 200))


def test_rebin_undoes_an_upsampling_and_skips_masked_pixels():
    rng = np.random.default_rng(3)
    native = rng.uniform(0, 1, (6, 5))
    up = np.repeat(np.repeat(native, 3, axis=0), 2, axis=1)        # a figure's resampling
    d = Diagram.on_pixels(up, x_mm=(0, 50), t_h=(0, 1.2))
    back = d.rebin(6, 5)
    assert np.allclose(back.values, native, rtol=0, atol=1e-12)
    assert np.allclose(back.x, (np.arange(5) + 0.5) * 10) and back.t[0] == pytest.approx(0.1)
    mask = np.zeros(up.shape, bool)
    mask[0, 0] = True
    bad = up.copy()
    bad[0, 0] = 99.0
    b = Diagram.on_pixels(bad, x_mm=(0, 50), t_h=(0, 1.2), mask=mask).rebin(6, 5)
    assert np.allclose(b.values, native, rtol=0, atol=1e-12)     # the masked pixel unused
    with pytest.raises(ValueError, match="x_edges"):
        d.rebin(x_edges=[10, 5])
