"""The one image reader: alpha as mask, modes handled or refused by name, sizes before decoding."""

import struct
import warnings
import zlib

import numpy as np
import pytest
from PIL import Image

from mol_drum.analysis.diagram import Diagram
from mol_drum.analysis.images import MAX_PIXELS, read_image
from mol_drum.analysis.pulses import track_pulses


def _png(path, array, color_type, depth=8, size=None):
    """A PNG written by hand (16-bit colour, or a header declaring ``size`` = (w, h))."""
    h, w = array.shape[:2]
    dt = ">u2" if depth == 16 else "u1"
    raw = b"".join(b"\x00" + array[i].astype(dt).tobytes() for i in range(h))
    W, H = size or (w, h)

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(
            ">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(
        ">IIBBBBB", W, H, depth, color_type, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b""))
    return path


def _pulses_rgba(transparent_cols):
    """Dark pulses on white, 1 mm pixels over 345 mm; the left columns transparent black."""
    x = np.arange(345) + 0.5
    phi = sum(np.exp(-(x - c) ** 2 / 18) for c in (43, 86, 129, 172, 215, 258, 301))
    grey = np.round(255 * (1 - 0.8 * phi))
    rgba = np.stack([grey, grey, grey, np.full_like(grey, 255)], axis=-1)
    img = np.tile(rgba, (20, 1, 1)).astype(np.uint8)
    img[:, :transparent_cols] = 0                    # transparent and stored as black
    return img


def test_alpha_becomes_the_mask_and_the_pulses_under_it_are_not_lost(tmp_path):
    """reliability-2 N3: transparent pixels read as full tracer after --invert."""
    Image.fromarray(_pulses_rgba(30)).save(tmp_path / "rgba.png")
    d = Diagram.from_image(tmp_path / "rgba.png", x_mm=(0, 345), t_h=(0, 1), invert=True)
    assert d.mask is not None and d.mask[:, :30].all() and not d.mask[:, 30:].any()
    assert np.isnan(d.values[:, :30]).all()
    tracks = track_pulses(d)
    assert np.allclose(tracks.centre[0], [43, 86, 129, 172, 215, 258, 301], atol=0.3)


def test_opaque_alpha_gives_no_mask_and_grey_alpha_is_masked(tmp_path):
    Image.fromarray(_pulses_rgba(0)).save(tmp_path / "opaque.png")
    values, valid = read_image(tmp_path / "opaque.png")
    assert valid is None and np.isfinite(values).all()
    la = np.zeros((4, 6, 2), np.uint8)
    la[..., 0], la[..., 1] = 200, 255
    la[1, 2, 1] = 128                                # half transparent: a blend, not data
    Image.fromarray(la, "LA").save(tmp_path / "la.png")
    values, valid = read_image(tmp_path / "la.png")
    assert valid.sum() == 23 and not valid[1, 2]
    assert np.allclose(values[valid], 200 / 255)


def test_palette_with_transparency(tmp_path):
    img = Image.new("P", (5, 3))
    img.putpalette([255, 255, 255, 200, 0, 0] + [0] * 762)
    a = np.zeros((3, 5), np.uint8)
    a[:, 1] = 1
    a[0, 4] = 2
    img = Image.fromarray(a, "P")
    img.putpalette([255, 255, 255, 200, 0, 0, 0, 0, 0] + [0] * 759)
    img.info["transparency"] = 2
    img.save(tmp_path / "p.png", transparency=2)
    values, valid = read_image(tmp_path / "p.png", channel="red")
    assert not valid[0, 4] and valid.sum() == 14
    assert np.allclose(values[:, 1], 200 / 255) and np.allclose(values[1:, 0], 1.0)


def test_cmyk_is_refused_by_name(tmp_path):
    Image.new("CMYK", (4, 4)).save(tmp_path / "c.jpg")
    with pytest.raises(ValueError, match="c.jpg: CMYK"):
        read_image(tmp_path / "c.jpg")


def test_sixteen_bit_colour_is_read_at_eight_bits_with_a_warning(tmp_path):
    a = (np.arange(60).reshape(4, 5, 3) * 1000).astype(np.uint16)
    _png(tmp_path / "rgb16.png", a, 2, depth=16)
    with pytest.warns(UserWarning, match="16-bit colour"):
        values, _ = read_image(tmp_path / "rgb16.png", channel="red")
    assert np.allclose(values, (a[..., 0] >> 8) / 255)
    g = (np.arange(20).reshape(4, 5) * 3000).astype(np.uint16)
    _png(tmp_path / "g16.png", g, 0, depth=16)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        values, _ = read_image(tmp_path / "g16.png")
    assert np.allclose(values, g / 65535)


@pytest.mark.parametrize("size", [(20000, 20000), (8000, 8000)])
def test_bombs_and_absurd_sizes_are_refused_before_decoding(tmp_path, size):
    """reliability-2 N9: a 100-byte PNG declaring 20000 x 20000 was a traceback; 64 Mpx only
    a raw warning. Neither is decoded (a tiny IDAT: decoding would fail as truncated)."""
    path = _png(tmp_path / "bomb.png", np.zeros((1, 1), np.uint8), 0, size=size)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="bomb.png.*refused before decoding"):
            Diagram.from_image(path, x_mm=(0, 345), t_h=(0, 1))
    assert size[0] * size[1] > MAX_PIXELS


def test_missing_unreadable_and_truncated_files_name_the_file(tmp_path):
    with pytest.raises(ValueError, match="nope.png: no such image"):
        read_image(tmp_path / "nope.png")
    (tmp_path / "text.png").write_text("not an image")
    with pytest.raises(ValueError, match="text.png: not an image"):
        read_image(tmp_path / "text.png")
    Image.fromarray(np.zeros((50, 50), np.uint8) + 7).save(tmp_path / "t.png")
    data = (tmp_path / "t.png").read_bytes()
    (tmp_path / "t.png").write_bytes(data[:60])
    with pytest.raises(ValueError, match="t.png"):
        read_image(tmp_path / "t.png")


def test_channels_for_red_beads_on_white(tmp_path):
    rgb = np.array([[[255, 255, 255], [200, 40, 40], [128, 128, 128], [0, 0, 0]]], np.uint8)
    Image.fromarray(rgb).save(tmp_path / "c.png")
    red, _ = read_image(tmp_path / "c.png", channel="redness")
    assert np.allclose(red, [[0, 160 / 255, 0, 0]])
    sat, _ = read_image(tmp_path / "c.png", channel="saturation")
    assert np.allclose(sat, [[0, 0.8, 0, 0]])
    green, _ = read_image(tmp_path / "c.png", channel="green", invert=True)
    assert np.allclose(green, [[0, 1 - 40 / 255, 1 - 128 / 255, 1]])
    short, _ = read_image(tmp_path / "c.png", channel="g", invert=True)
    assert np.array_equal(short, green)
    Image.fromarray(rgb[..., 0]).save(tmp_path / "grey.png")
    with pytest.raises(ValueError, match="needs a colour image"):
        read_image(tmp_path / "grey.png", channel="redness")
    with pytest.raises(ValueError, match=r"^channel must be one of 'luma', .* or a callable; "
                                         r"got 'hue'$"):
        read_image(tmp_path / "grey.png", channel="hue")
