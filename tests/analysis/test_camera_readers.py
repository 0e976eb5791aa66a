"""The one image reader cannot be fooled (issue 28 item 2, reliability-3 R3-3, R3-7; issue 29
item 0): EXIF orientation, short pixel data, JPEG chroma subsampling, float range, dark level."""

import struct
import warnings
import zlib

import numpy as np
import pytest
from PIL import Image, ImageFile

from mol_drum.analysis.cross_section import CrossSection
from mol_drum.analysis.diagram import Diagram
from mol_drum.analysis.images import image_size, read_image

# the transposition that stores an upright image under each EXIF orientation (its inverse is
# what a viewer applies)
_STORE = {2: Image.Transpose.FLIP_LEFT_RIGHT, 3: Image.Transpose.ROTATE_180,
          4: Image.Transpose.FLIP_TOP_BOTTOM, 5: Image.Transpose.TRANSPOSE,
          6: Image.Transpose.ROTATE_90, 7: Image.Transpose.TRANSVERSE,
          8: Image.Transpose.ROTATE_270}


def _upright(h=12, w=20):
    """An asymmetric grey image: no flip or turn leaves it unchanged."""
    y, x = np.mgrid[0:h, 0:w]
    return (10 * x + 3 * y + 7).astype(np.uint8)


def _stored(path, upright, orientation, **save):
    img = Image.fromarray(upright).transpose(_STORE[orientation])
    exif = Image.Exif()
    exif[0x0112] = orientation
    img.save(path, exif=exif.tobytes(), **save)


@pytest.mark.parametrize("orientation", range(2, 9))
def test_exif_orientation_is_applied_everywhere_an_image_is_read(tmp_path, orientation):
    up = _upright()
    _stored(tmp_path / "o.png", up, orientation)
    values, _ = read_image(tmp_path / "o.png")
    assert values.shape == up.shape and np.array_equal(values, up / 255)
    assert image_size(tmp_path / "o.png") == up.shape          # the viewer's size
    d = Diagram.from_image(tmp_path / "o.png", x_mm=(0, 20), t_h=(0, 1.2))
    assert np.array_equal(d.values, up / 255)
    cs = CrossSection.from_image(tmp_path / "o.png", x_mm=(0, 20), r_mm=(20, 40), t_h=1)
    assert np.array_equal(cs.values, up / 255)


def test_exif_orientation_of_jpeg_frames_is_applied(tmp_path):
    up = np.repeat(np.repeat(_upright(6, 10), 8, 0), 8, 1)   # smooth at JPEG's 8 px blocks
    (tmp_path / "f").mkdir()
    for i in range(3):
        _stored(tmp_path / "f" / f"frame_{i}.jpg", up, 3, quality=100)
    d = Diagram.from_frames(tmp_path / "f", x_mm=(0, 80), cols=(0, 80), rows=(0, 48),
                            every_h=0.1)
    assert np.max(np.abs(d.values[0] - up.mean(axis=0) / 255)) < 0.01


def test_a_bad_orientation_tag_is_refused_by_name(tmp_path):
    img = Image.fromarray(_upright())
    exif = Image.Exif()
    exif[0x0112] = 12
    img.save(tmp_path / "o.png", exif=exif.tobytes())
    with pytest.raises(ValueError, match="Orientation"):
        read_image(tmp_path / "o.png")


def _chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(
        ">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def _short_png(path, w=200, h=100, rows=10):
    """A well-formed PNG whose complete zlib stream holds ``rows`` of its ``h`` rows."""
    raw = b"".join(b"\x00" + bytes([200]) * w for _ in range(rows))
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0,
                                                                         0, 0))
                     + _chunk(b"IDAT", zlib.compress(raw)) + _chunk(b"IEND", b""))


def test_a_png_whose_data_holds_fewer_rows_than_its_header_is_refused(tmp_path):
    _short_png(tmp_path / "short.png")
    with pytest.raises(ValueError, match=r"short\.png.*10 of the 100 rows"):
        read_image(tmp_path / "short.png")
    with pytest.raises(ValueError, match="short.png"):
        Diagram.from_image(tmp_path / "short.png", x_mm=(0, 1), t_h=(0, 1))
    _short_png(tmp_path / "full.png", rows=100)                 # the same writer, complete
    assert np.all(read_image(tmp_path / "full.png")[0] == 200 / 255)


def test_a_cut_file_is_refused_even_when_pillow_was_told_to_load_truncated_images(tmp_path):
    Image.fromarray(np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8)
                    ).save(tmp_path / "a.jpg", quality=90)
    data = (tmp_path / "a.jpg").read_bytes()
    (tmp_path / "cut.jpg").write_bytes(data[:len(data) // 2])
    old = ImageFile.LOAD_TRUNCATED_IMAGES
    ImageFile.LOAD_TRUNCATED_IMAGES = True          # as another library may have set it
    try:
        with pytest.raises(ValueError, match="cut.jpg"):
            read_image(tmp_path / "cut.jpg")
    finally:
        ImageFile.LOAD_TRUNCATED_IMAGES = old
    assert ImageFile.LOAD_TRUNCATED_IMAGES is old


def test_a_colour_channel_of_a_420_jpeg_warns_and_luma_does_not(tmp_path):
    a = np.random.default_rng(1).integers(0, 255, (32, 32, 3), dtype=np.uint8)
    Image.fromarray(a).save(tmp_path / "s420.jpg", quality=90, subsampling="4:2:0")
    Image.fromarray(a).save(tmp_path / "s444.jpg", quality=90, subsampling="4:4:4")
    with pytest.warns(UserWarning, match="4:2:0 JPEG") as seen:
        read_image(tmp_path / "s420.jpg", channel="green")
    assert sum("4:2:0 JPEG" in str(w.message) for w in seen) == 1      # one warning a file
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_image(tmp_path / "s420.jpg", channel="luma")[0].shape == (32, 32)
        assert read_image(tmp_path / "s444.jpg", channel="green")[0].shape == (32, 32)


def test_float_pixels_outside_0_1_are_flagged(tmp_path):
    Image.fromarray(np.full((4, 5), 200.0, dtype=np.float32)).save(tmp_path / "f.tif")
    with pytest.warns(UserWarning, match="outside the 0..1"):
        read_image(tmp_path / "f.tif")
    Image.fromarray(np.full((4, 5), 0.5, dtype=np.float32)).save(tmp_path / "g.tif")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.all(read_image(tmp_path / "g.tif")[0] == 0.5)


# -- messages that say what the user did (reliability-3 R3-17, the camera rows) -------------

def _red_frames(folder, n=3):
    folder.mkdir()
    for i in range(n):
        a = np.full((12, 20, 3), 230, np.uint8)
        a[:, 5 + i, 1:] = 40                              # a red bead on white
        Image.fromarray(a).save(folder / f"f{i}.png")
    return folder


FRAMES = dict(x_mm=(0, 20), cols=(0, 20), rows=(2, 10), every_h=0.1)


@pytest.mark.parametrize("channel", ["redness", "saturation"])
def test_a_flat_field_in_a_channel_that_is_zero_on_white_is_refused_naming_both(tmp_path,
                                                                                 channel):
    f = _red_frames(tmp_path / "f")
    Image.fromarray(np.full((12, 20, 3), 250, np.uint8)).save(tmp_path / "flat.png")
    with pytest.raises(ValueError, match=rf"^flat = '.*flat\.png': channel='{channel}' is "
                                         "zero on a white target"):
        Diagram.from_frames(f, **FRAMES, channel=channel, flat=tmp_path / "flat.png")
    Diagram.from_frames(f, **FRAMES, channel="green", invert=True, flat=tmp_path / "flat.png")


def test_a_flat_that_cannot_be_read_is_named_and_never_skipped_as_a_frame(tmp_path):
    f = _red_frames(tmp_path / "f")
    with pytest.raises(ValueError, match=r"^flat: .*nope\.png: no such image file"):
        Diagram.from_frames(f, **FRAMES, flat=tmp_path / "nope.png", skip_bad=True)


def test_a_frame_that_is_a_folder_a_link_loop_or_a_dangling_link_says_so(tmp_path):
    f = _red_frames(tmp_path / "f")
    (f / "f3.png").mkdir()
    (f / "f4.png").symlink_to("f5.png")
    (f / "f5.png").symlink_to("f4.png")
    (f / "f6.png").symlink_to("gone.png")
    cases = {"f3.png": "a folder, not an image file",
             "f4.png": "a symbolic link loop",
             "f6.png": "a symbolic link to gone.png, which does not exist"}
    for name, words in cases.items():
        with pytest.raises(ValueError, match=rf"{name}: {words}"):
            Diagram.from_frames([f / "f0.png", f / name], **FRAMES)
    with pytest.warns(UserWarning, match="skipped 4 bad frame") as seen:
        d = Diagram.from_frames(f, **FRAMES, skip_bad=True)
    assert d.shape[0] == 3 and all(w in str(seen[0].message) for w in cases.values())


def test_a_reversed_r_mm_is_named_when_no_boundary_shows(tmp_path):
    from mol_drum.analysis.layers import estimate_thickness
    from tests.analysis.test_cross_section import RI, RS, L, _photo, _section

    _photo(tmp_path / "cut.jpg", _section()[2])
    upright = CrossSection.from_image(tmp_path / "cut.jpg", x_mm=(0, L), r_mm=(RS, RI),
                                      t_h=5.0, invert=True)
    assert estimate_thickness(upright).thickness == pytest.approx(3.6, abs=0.1)
    reversed_ = CrossSection.from_image(tmp_path / "cut.jpg", x_mm=(0, L), r_mm=(RI, RS),
                                        t_h=5.0, invert=True)
    with pytest.raises(ValueError, match=r"r_mm looks reversed: read the other way up "
                                         r"\(r_mm = \(40, 20\), the outer wall at the top"):
        estimate_thickness(reversed_)
    flat = CrossSection(upright.x, upright.r, np.full(upright.shape, 0.5), t_h=5.0)
    with pytest.raises(ValueError, match=r"and r_mm the radii of the photo's top and bottom"):
        estimate_thickness(flat)
