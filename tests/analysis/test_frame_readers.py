"""Diagram.from_frames cannot be fooled (issue 28 item 2: reliability-3 R3-4, R3-5, R3-6,
R3-10), reads the camera's clock (issue 27 item 1) and a dark frame (issue 29 item 2)."""

import warnings
from datetime import datetime, timedelta

import numpy as np
import pytest
from PIL import Image

from mol_drum.analysis.diagram import Diagram

H, W = 20, 30
BAND, COLS, CARD = (4, 8), (2, 28), (14, 18, 0, 2)


def _light(i):
    """Frame i's reflectance: a dark pulse at column 8 + i, the card 0.9."""
    x = np.arange(W)
    img = np.tile(0.9 - 0.6 * np.exp(-(x - 8 - i) ** 2 / 6.0), (H, 1))
    img[CARD[0]:CARD[1], CARD[2]:CARD[3]] = 0.9
    return img


def _grey8(a):
    return np.round(255 * np.clip(a, 0, 1)).astype(np.uint8)


def _save(path, a, colour=True, **kw):
    Image.fromarray(np.stack([a] * 3, -1) if colour else a).save(path, **kw)


def _row(i):
    return _light(i)[BAND[0]:BAND[1], COLS[0]:COLS[1]].mean(axis=0)


OPTS = dict(x_mm=(0, 26), cols=COLS, rows=BAND, every_h=0.1)


def test_decimal_and_mixed_case_names_are_ordered_as_numbers(tmp_path):
    f = tmp_path / "f"
    f.mkdir()
    names = ["t_0min.png", "t_0.25min.png", "t_0.5min.png", "t_0.75min.png", "t_1min.png",
             "t_1.25min.png", "T_1.5MIN.PNG", "t_10min.png"]
    for i, n in enumerate(names):
        _save(f / n, _grey8(_light(i)))
    d = Diagram.from_frames(f, **OPTS)
    truth = np.array([_row(i) for i in range(len(names))])
    assert np.max(np.abs(d.values - truth)) < 0.5 / 255 + 1e-12


@pytest.mark.parametrize("twin", ["frame_01.png", "Frame_1.PNG"])
def test_two_files_with_the_same_place_in_the_order_are_refused(tmp_path, twin):
    f = tmp_path / "f"
    f.mkdir()
    for i in range(3):
        _save(f / f"frame_{i}.png", _grey8(_light(i)))
    _save(f / twin, _grey8(_light(1)))
    with pytest.raises(ValueError, match="same place in the order"):
        Diagram.from_frames(f, **OPTS)


def test_hidden_files_are_never_frames_and_skipped_frames_keep_their_times(tmp_path):
    f = tmp_path / "f"
    f.mkdir()
    for i in range(4):
        _save(f / f"frame_{i}.png", _grey8(_light(i)))
        (f / f"._frame_{i}.png").write_bytes(b"\x00\x05\x16\x07 AppleDouble")
    d = Diagram.from_frames(f, **OPTS)
    assert np.allclose(d.t, [0, 0.1, 0.2, 0.3])
    d = Diagram.from_frames(str(f / "*frame_*.png"), **OPTS)
    assert np.allclose(d.t, [0, 0.1, 0.2, 0.3])


def test_alpha_is_respected_in_the_exposure_box_and_the_flat(tmp_path):
    f = tmp_path / "f"
    f.mkdir()
    for i in range(3):
        a = _grey8(_light(i))
        rgba = np.dstack([a, a, a, np.full_like(a, 255)])
        rgba[CARD[0]:CARD[1], 0, :3] = 60               # half the card: transparent grey
        rgba[CARD[0]:CARD[1], 0, 3] = 0
        Image.fromarray(rgba).save(f / f"frame_{i}.png")
    flat = np.dstack([np.full((H, W, 3), 255, np.uint8), np.full((H, W), 255, np.uint8)])
    flat[BAND[0], :, :3], flat[BAND[0], :, 3] = 10, 0   # a transparent row of the flat
    flat[CARD[0]:CARD[1], 0, :3], flat[CARD[0]:CARD[1], 0, 3] = 10, 0
    Image.fromarray(flat).save(tmp_path / "flat.png")
    d = Diagram.from_frames(f, exposure=CARD, flat=tmp_path / "flat.png", **OPTS)
    truth = np.array([_row(i) for i in range(3)]) / 0.9
    assert np.max(np.abs(d.values - truth)) < 0.01
    rgba[CARD[0]:CARD[1], CARD[2]:CARD[3], 3] = 0
    Image.fromarray(rgba).save(f / "frame_2.png")
    with pytest.raises(ValueError, match="frame_2.png: the exposure box .* no opaque pixel"):
        Diagram.from_frames(f, exposure=CARD, **OPTS)


def test_the_majority_size_decides_which_frame_is_another_size(tmp_path):
    f = tmp_path / "f"
    f.mkdir()
    _save(f / "frame_0.png", _grey8(np.ones((H + 4, W + 2))))   # the odd one out is first
    for i in range(1, 6):
        _save(f / f"frame_{i}.png", _grey8(_light(i)))
    with pytest.warns(UserWarning, match=r"skipped 1 bad frame\(s\): frame_0.png: frame of 32"):
        d = Diagram.from_frames(f, skip_bad=True, **OPTS)
    assert np.allclose(d.t, [0.1, 0.2, 0.3, 0.4, 0.5]) and d.shape[0] == 5
    with pytest.raises(ValueError, match="frame_0.png: frame of 32 x 24 pixels, most"):
        Diagram.from_frames(f, **OPTS)


def test_a_grey_frame_among_colour_frames_and_float_frames_outside_0_1_are_flagged(tmp_path):
    f = tmp_path / "f"
    f.mkdir()
    for i in range(4):
        _save(f / f"frame_{i}.png", _grey8(_light(i)), colour=i != 2)
    with pytest.warns(UserWarning, match="1 grey frame.*among 3 colour frames.*frame_2.png"):
        Diagram.from_frames(f, channel="green", **OPTS)
    g = tmp_path / "g"
    g.mkdir()
    for i in range(3):
        Image.fromarray((255 * _light(i)).astype(np.float32)).save(g / f"frame_{i}.tif")
    with pytest.warns(UserWarning, match="3 float frame.*outside 0..1"):
        d = Diagram.from_frames(g, **OPTS)
    assert d.shape[0] == 3              # flagged, and read as they are


def test_colour_channels_of_420_jpeg_frames_warn_once(tmp_path):
    f = tmp_path / "f"
    f.mkdir()
    for i in range(3):
        _save(f / f"frame_{i}.jpg", _grey8(_light(i)), quality=95, subsampling="4:2:0")
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        Diagram.from_frames(f, channel="red", **OPTS)
        Diagram.from_frames(f, channel="luma", **OPTS)
    notes = [str(w.message) for w in seen]
    assert len(notes) == 1 and "3 frame(s): channel='red' of a 4:2:0 JPEG" in notes[0]


def _exif_frame(path, i, when, subsec=None):
    exif = Image.Exif()
    sub = exif.get_ifd(0x8769)
    sub[0x9003] = when.strftime("%Y:%m:%d %H:%M:%S")
    if subsec is not None:
        sub[0x9291] = subsec
    _save(path, _grey8(_light(i)), exif=exif.tobytes(), quality=95)


def test_the_cameras_clock_gives_the_times_and_names_a_dropped_shot(tmp_path):
    f = tmp_path / "f"
    f.mkdir()
    start = datetime(2026, 12, 24, 9, 30, 0)
    seconds = [0.0, 30.25, 60.5, 120.75, 150.0, 180.5]    # frame_3 after a dropped shot
    for i, s in enumerate(seconds):
        when = start + timedelta(seconds=s)
        _exif_frame(f / f"frame_{i}.jpg", i, when.replace(microsecond=0),
                    subsec=f"{when.microsecond // 10000:02d}")
    opts = {k: v for k, v in OPTS.items() if k != "every_h"}
    with pytest.warns(UserWarning, match=r"1 interval.*frame_2.jpg -> frame_3.jpg: 60.25 s"):
        d = Diagram.from_frames(f, times="exif", **opts)
    assert np.allclose(d.t, np.array(seconds) / 3600, atol=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = Diagram.from_frames(f, times="exif", t0="2026-12-24T09:29:00", t0_h=1.0, **opts)
    assert np.allclose(d.t, 1.0 + (60 + np.array(seconds)) / 3600, atol=1e-9)
    _save(f / "frame_9.jpg", _grey8(_light(9)))                      # no EXIF
    with pytest.raises(ValueError, match="frame_9.jpg holds no EXIF DateTimeOriginal"):
        Diagram.from_frames(f, times="exif", **opts)


def test_times_from_a_csv(tmp_path):
    f = tmp_path / "f"
    f.mkdir()
    for i in range(3):
        _save(f / f"frame_{i}.png", _grey8(_light(i)))
    (tmp_path / "t.csv").write_text("file,t_s\nframe_2.png,70\nframe_0.png,10\n"
                                    "frame_1.png,40\n")
    opts = {k: v for k, v in OPTS.items() if k != "every_h"}
    d = Diagram.from_frames(f, times=tmp_path / "t.csv", **opts)
    assert np.allclose(d.t, np.array([10, 40, 70]) / 3600)
    (tmp_path / "t.csv").write_text("file,t_h\nframe_0.png,0\nframe_1.png,0.1\n")
    with pytest.raises(ValueError, match="no time for frame_2.png"):
        Diagram.from_frames(f, times=tmp_path / "t.csv", **opts)


def test_a_black_level_under_the_image_is_exact_with_dark_and_biased_without(tmp_path):
    f = tmp_path / "f"
    f.mkdir()
    black, gains = 0.06, [1.0, 0.8, 1.15, 0.9]             # a black level, flickering light
    for i, g in enumerate(gains):
        raw = black + 0.9 * g * _light(i)
        Image.fromarray(np.round(65535 * raw).astype(np.uint16)).save(f / f"frame_{i}.png")
    Image.fromarray(np.round(65535 * (black + 0.9 * np.ones((H, W)))).astype(np.uint16)
                    ).save(tmp_path / "flat.png")
    Image.fromarray(np.full((H, W), round(65535 * black), np.uint16)).save(tmp_path / "cap.png")
    truth = np.array([_row(i) for i in range(4)]) / 0.9          # reflectance / card's
    opts = dict(OPTS, exposure=CARD, flat=tmp_path / "flat.png")
    biased = Diagram.from_frames(f, **opts)
    assert np.max(np.abs(biased.values - truth)) > 0.02
    for dark in (tmp_path / "cap.png", black):
        d = Diagram.from_frames(f, dark=dark, **opts)
        assert np.max(np.abs(d.values - truth)) < 2e-4
    with pytest.raises(ValueError, match="dark"):
        Diagram.from_frames(f, dark=1.5, **opts)


def _parsed(argv):
    import argparse

    from mol_drum.analysis import cli

    parser = argparse.ArgumentParser()
    cli.register(parser.add_subparsers())
    return cli, parser.parse_args(["analyse", *argv])


def test_analyse_takes_times_and_dark_on_the_command_line(tmp_path, capsys):
    from mol_drum.__main__ import main

    f = tmp_path / "f"
    f.mkdir()
    for i in range(3):
        _save(f / f"frame_{i}.png", _grey8(0.05 + 0.9 * _light(i)))
    (tmp_path / "t.csv").write_text("file,t_h\nframe_0.png,0\nframe_1.png,0.5\nframe_2.png,1\n")
    base = [str(f), "--x-mm", "0,26", "--cols", "2,28", "--rows", "4,8", "--out",
            str(tmp_path / "r")]
    cli, args = _parsed([*base, "--times", str(tmp_path / "t.csv"), "--dark", "0.05"])
    d = cli.read_input(args)
    assert np.allclose(d.t, [0, 0.5, 1])
    truth = 0.9 * np.array([_row(i) for i in range(3)])
    assert np.max(np.abs(d.values - truth)) < 0.5 / 255 + 1e-9
    assert main(["analyse", *base, "--times", "exif", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "frame_0.png holds no EXIF DateTimeOriginal" in err and "\n" not in err
    assert main(["analyse", *base, "--every-h", "0.1", "--dark", "dark.png", "--quiet"]) == 2
    assert "--dark dark.png" in capsys.readouterr().err


def test_a_dark_photo_under_the_cross_section(tmp_path):
    from mol_drum.analysis.cross_section import CrossSection

    refl = _light(3)
    Image.fromarray(_grey8(0.1 + 0.8 * refl)).save(tmp_path / "cut.png")
    kw = dict(x_mm=(0, 30), r_mm=(40, 20), t_h=1.0)
    cs = CrossSection.from_image(tmp_path / "cut.png", dark=0.1, **kw)
    assert np.max(np.abs(cs.values - 0.8 * refl[::-1])) < 0.5 / 255 + 1e-9
    raw = CrossSection.from_image(tmp_path / "cut.png", **kw)
    assert np.max(np.abs(raw.values - 0.8 * refl[::-1])) > 0.09
