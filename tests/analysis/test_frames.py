"""Diagram.from_frames: natural order, the band, exposure normalisation, bad frames, video."""

import warnings

import numpy as np
import pytest
from PIL import Image

from mol_drum.analysis.diagram import Diagram

H, W = 40, 60
BAND = (10, 14)
COLS = (5, 55)
CARD = (30, 38, 0, 4)


def _scene(i):
    """Frame i's light: a dark pulse moving right on white, reflectance of the card 0.9."""
    x = np.arange(W)
    refl = 0.9 - 0.6 * np.exp(-(x - 20 - i) ** 2 / 8.0)
    img = np.tile(refl, (H, 1))
    img[CARD[0]:CARD[1], CARD[2]:CARD[3]] = 0.9
    return img


def _write(folder, n, gains=None, sizes=None):
    folder.mkdir(exist_ok=True)
    for i in range(n):
        light = _scene(i) * (1.0 if gains is None else gains[i])
        a = np.round(255 * np.clip(light, 0, 1)).astype(np.uint8)
        if sizes and i in sizes:
            a = a[:-2]
        Image.fromarray(np.stack([a, a, a], -1)).save(folder / f"frame_{i + 1}.png")
    return folder


def _truth(n):
    return np.array([_scene(i)[BAND[0]:BAND[1], COLS[0]:COLS[1]].mean(axis=0)
                     for i in range(n)])


def test_frames_in_natural_order_with_times_and_calibration(tmp_path):
    folder = _write(tmp_path / "f", 12)
    d = Diagram.from_frames(folder, x_mm=(0, 345), cols=COLS, rows=BAND, every_h=1 / 120,
                            t0_h=0.5)
    assert d.shape == (12, 50) and d.kind == "intensity"
    assert np.allclose(d.t, 0.5 + np.arange(12) / 120)
    assert np.allclose(d.x, (np.arange(50) + 0.5) * 6.9)
    assert np.max(np.abs(d.values - _truth(12))) < 0.5 / 255 + 1e-12   # frame_10 after _9
    same = Diagram.from_frames(str(folder / "frame_*.png"), x_mm=(0, 345), cols=COLS,
                               rows=BAND, times_h=np.arange(12) / 120 + 0.5)
    assert np.array_equal(same.values, d.values)


def test_exposure_flicker_is_removed_by_the_card_and_by_the_median(tmp_path):
    gains = 1.0 + 0.1 * np.sin(np.arange(12) * 1.7)          # +-10 % flicker
    folder = _write(tmp_path / "f", 12, gains=gains)
    opts = dict(x_mm=(0, 345), cols=COLS, rows=BAND, every_h=1 / 120)
    raw = Diagram.from_frames(folder, **opts)
    card = Diagram.from_frames(folder, exposure=CARD, **opts)
    med = Diagram.from_frames(folder, exposure="median", **opts)
    truth = _truth(12)
    assert np.max(np.abs(raw.values - truth)) > 0.05
    assert np.max(np.abs(card.values - truth / 0.9)) < 0.01
    rel = med.values / med.values.mean(axis=1, keepdims=True)
    assert np.max(np.abs(rel - truth / truth.mean(axis=1, keepdims=True))) < 0.01
    inv = Diagram.from_frames(folder, exposure=CARD, invert=True, **opts)
    assert np.allclose(inv.values, 1 - card.values)


def test_a_bad_frame_is_named_or_skipped_and_reported(tmp_path):
    folder = _write(tmp_path / "f", 8, sizes={4})
    (folder / "frame_7.png").write_bytes(b"broken")
    opts = dict(x_mm=(0, 345), cols=COLS, rows=BAND, every_h=0.5)
    with pytest.raises(ValueError, match="frame_5.png: frame of 60 x 38 pixels"):
        Diagram.from_frames(folder, **opts)
    seen = []

    class Rec:
        def update(self, done, total, **info):
            seen.append((done, total, info.get("skipped")))

        def close(self):
            pass

    with pytest.warns(UserWarning, match=r"skipped 2 bad frame\(s\): frame_5.png.*frame_7.png"):
        d = Diagram.from_frames(folder, skip_bad=True, progress=Rec(), **opts)
    assert np.allclose(d.t, [0, 0.5, 1.0, 1.5, 2.5, 3.5])         # the others keep their times
    assert seen[-1] == (8, 8, 2) and len(seen) == 8
    with pytest.raises(ValueError, match="missing.png: no such image"):
        Diagram.from_frames([folder / "frame_1.png", folder / "missing.png"], **opts)


@pytest.mark.parametrize("kw, word", [
    (dict(rows=(10, 99)), "rows"), (dict(cols=(5, 5)), "cols"), (dict(every_h=None), "every_h"),
    (dict(times_h=[0, 1]), "times_h"), (dict(exposure="mean"), "exposure"),
    (dict(exposure=(0, 99, 0, 4)), "exposure"), (dict(t0_h=-1.0), "t0_h"),
])
def test_bad_options_are_named(tmp_path, kw, word):
    folder = _write(tmp_path / "f", 3)
    opts = dict(x_mm=(0, 345), cols=COLS, rows=BAND, every_h=0.5) | kw
    if "times_h" in kw:
        opts.pop("every_h")
    with pytest.raises(ValueError, match=word):
        Diagram.from_frames(folder, skip_bad=True, **opts)
    with pytest.raises(ValueError, match="holds no image frames"):
        Diagram.from_frames(tmp_path, x_mm=(0, 345), cols=COLS, rows=BAND, every_h=0.5)


def test_an_animation_is_read_frame_by_frame(tmp_path):
    iio = pytest.importorskip("imageio.v3")
    frames = [np.round(255 * _scene(i)).astype(np.uint8) for i in range(5)]
    iio.imwrite(tmp_path / "v.gif", np.stack([np.stack([f] * 3, -1) for f in frames]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d = Diagram.from_frames(tmp_path / "v.gif", x_mm=(0, 345), cols=COLS, rows=BAND,
                                every_h=0.25)
    assert d.shape == (5, 50) and np.allclose(d.t, np.arange(5) * 0.25)
    assert np.max(np.abs(d.values - _truth(5))) < 2 / 255
