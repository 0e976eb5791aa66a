"""The readers warn about saturated (clipped) pixels: Diagram.from_frames counts the band's raw
values at full scale (and the flat's), CrossSection.from_image its photo's."""

import re
import warnings

import numpy as np
import pytest
from PIL import Image

from mol_drum.analysis.cross_section import CrossSection
from mol_drum.analysis.diagram import Diagram

H, W, N = 20, 60, 3
BAND = (4, 16)
OPTS = dict(x_mm=(0, 60), cols=(0, W), rows=BAND, every_h=0.1)
CLIPPED = "at full scale"


def _scene(i, gain=1.0, full=255):
    """Frame i (RGB floats in units of full scale, not yet clipped): cream beads lit by a lamp
    brighter on the right, with grain, so the right end of the band reaches full scale."""
    rng = np.random.default_rng(i)
    lamp = 0.975 * (1 + 0.06 * np.arange(W) / (W - 1))     # 6 % brighter on the right
    light = gain * (0.04 + 0.9 * lamp)[None, :, None] * np.ones((H, W, 3))
    return (light + rng.normal(0, 0.02, (H, W, 1))) * full       # grain in the luma


def _write(folder, images, suffix=".png", **kw):
    folder.mkdir(exist_ok=True)
    paths = []
    for i, a in enumerate(images):
        p = folder / f"frame_{i}{suffix}"
        Image.fromarray(a).save(p, **kw)
        paths.append(p)
    return paths


def _uint8(a):
    return np.clip(np.round(a), 0, 255).astype(np.uint8)


def _saturation_warnings(record):
    return [str(w.message) for w in record if CLIPPED in str(w.message)]


def _read(paths, **kw):
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        Diagram.from_frames(paths, **(OPTS | kw))
    return _saturation_warnings(record)


@pytest.mark.parametrize("suffix", [".png", ".jpg"])
def test_frames_with_1_percent_of_the_band_clipped_warn_naming_the_share_and_the_columns(
        tmp_path, suffix):
    paths = _write(tmp_path / "f", [_uint8(_scene(i)) for i in range(N)], suffix, quality=95)
    band = np.array([np.asarray(Image.open(p).convert("RGB"))[BAND[0]:BAND[1]]
                     for p in paths])                   # decoded by Pillow, not mol_drum
    hit = (band == 255).any(axis=-1)
    share = hit.mean()
    assert 0.005 < share < 0.03                         # the scene is what the test says
    (msg,) = _read(paths)
    assert f"{100 * share:.3g} % of the band's values" in msg
    assert f"{N} of {N} frames have some" in msg
    first, last, held = map(int, re.search(r"columns (\d+)-(\d+) hold (\d+) %", msg).groups())
    per_column = hit.sum(axis=(0, 1))
    inside = per_column[first:last + 1].sum() / per_column.sum()
    assert inside >= 0.8 and held == round(100 * inside)
    for a, b in ((first + 1, last), (first, last - 1)):  # the narrowest such run
        assert per_column[a:b + 1].sum() / per_column.sum() < 0.8
    assert first > W // 2                               # the lamp's bright side
    assert "lower the exposure or the light" in msg and "too dark" in msg


def test_the_same_frames_15_percent_dimmer_do_not_warn(tmp_path):
    paths = _write(tmp_path / "f", [_uint8(_scene(i, gain=0.85)) for i in range(N)])
    assert np.asarray(Image.open(paths[0])).max() < 255
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Diagram.from_frames(paths, **OPTS)


def test_a_clipped_flat_warns_naming_the_flat(tmp_path):
    paths = _write(tmp_path / "f", [_uint8(_scene(i, gain=0.8)) for i in range(N)])
    flat = tmp_path / "flat.png"
    Image.fromarray(_uint8(_scene(9, gain=1.05))).save(flat)
    msgs = _read(paths, flat=flat, invert=True)
    assert len(msgs) == 1 and msgs[0].startswith("flat: flat.png:")
    assert "divides every row" in msgs[0] and "too dark (invert=True)" in msgs[0]
    Image.fromarray(_uint8(_scene(9, gain=0.85))).save(flat)
    assert _read(paths, flat=flat) == []


def test_red_counts_only_red_and_luma_any_of_the_three(tmp_path):
    a = np.full((H, W, 3), 150, np.uint8)
    a[BAND[0]:BAND[1], 40:44, 2] = 255                  # blue only at full scale: 6.7 %
    paths = _write(tmp_path / "f", [a] * N)
    assert _read(paths, channel="red") == []
    assert _read(paths, channel="g") == []
    for channel in ("blue", "luma", "saturation"):
        (msg,) = _read(paths, channel=channel)
        assert "6.67 %" in msg and "columns 40-43 hold 100 %" in msg


def test_16_bit_grey_counts_65535(tmp_path):
    a = np.full((H, W), 40000, np.uint16)
    a[BAND[0], 10:12] = 65535                           # 2 of 720 values: 0.28 %
    a[:BAND[0], :] = 65535                              # outside the band: not counted
    a[BAND[0] + 1, 20] = 65534                          # under full scale: not counted
    paths = _write(tmp_path / "f", [a] * N)
    assert Image.open(paths[0]).mode.startswith("I;16")
    (msg,) = _read(paths)
    assert "0.278 %" in msg and "(65535)" in msg and "columns 10-11" in msg


def test_transparent_pixels_are_not_counted(tmp_path):
    a = np.full((H, W, 4), 150, np.uint8)
    a[..., 3] = 255
    a[BAND[0]:BAND[1], 30:40, :3] = 255
    paths = _write(tmp_path / "f", [a] * N)
    assert len(_read(paths)) == 1
    a[BAND[0]:BAND[1], 30:40, 3] = 0                    # the clipped pixels transparent
    paths = _write(tmp_path / "g", [a] * N)
    assert _read(paths) == []


def test_float_frames_count_1_and_leave_values_above_it_to_their_own_warning(tmp_path):
    a = np.full((H, W), 0.5, np.float32)
    a[BAND[0], :6] = 1.0                                # 6 of 720: 0.833 %
    paths = _write(tmp_path / "f", [a] * N, ".tif")
    (msg,) = _read(paths)
    assert "0.833 %" in msg and "1.0, a float image's" in msg
    paths = _write(tmp_path / "g", [a * 255] * N, ".tif")    # 0..255 floats
    assert _read(paths) == []


def test_a_clipped_section_photo_warns(tmp_path):
    opts = dict(x_mm=(0, 60), r_mm=(40, 20), t_h=5.0)
    bright, dim = tmp_path / "bright.png", tmp_path / "dim.png"
    Image.fromarray(_uint8(_scene(0))).save(bright)
    Image.fromarray(_uint8(_scene(0, gain=0.85))).save(dim)
    with pytest.warns(UserWarning, match="section photo bright.png: .* of the crop's values") \
            as seen:
        CrossSection.from_image(bright, crop=(0, H, 0, W), **opts)
    assert sum("section photo" in str(w.message) for w in seen) == 1     # once per photo
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        CrossSection.from_image(dim, **opts)
        CrossSection.from_image(bright, crop=(0, H, 0, W // 2), **opts)   # the dim half


def test_a_clipped_exposure_box_warns_naming_the_box(tmp_path):
    """A white card in the exposure box at full scale divides every frame by a reference that
    reads too dark; a grey card under full scale does not warn."""
    box = (0, 4, 0, 12)

    def frames(card):
        out = []
        for i in range(N):
            a = _uint8(_scene(i, gain=0.85))                 # the band well under full scale
            a[box[0]:box[1], box[2]:box[3]] = card
            out.append(a)
        return out

    white = _read(_write(tmp_path / "white", frames(255)), exposure=box)
    assert len(white) == 1 and white[0].startswith(f"exposure box {box}")
    assert "grey card" in white[0]
    assert _read(_write(tmp_path / "grey", frames(180)), exposure=box) == []
