"""The one image reader of mol_drum: a file of pixels to intensities in [0, 1] and a validity mask.

Every image source goes through :func:`read_image`: :meth:`Diagram.from_image
<mol_drum.analysis.diagram.Diagram.from_image>`,
:meth:`~mol_drum.analysis.diagram.Diagram.from_frames` (every camera frame),
:meth:`~mol_drum.analysis.diagram.Diagram.from_figure` and
:meth:`CrossSection.from_image <mol_drum.analysis.cross_section.CrossSection.from_image>`. So the
same file gives the same numbers everywhere, and the same refusals:

* the size is checked from the header, before any pixel is decoded: more than
  :data:`MAX_PIXELS` pixels (a decompression bomb, or a frame far larger than a camera's) is a
  ``ValueError``;
* alpha becomes the mask: a pixel that is not fully opaque is invalid (``valid`` False), never
  read as data (a transparent pixel stored as black would otherwise read as full tracer);
* the EXIF orientation is applied (``ImageOps.exif_transpose``): a camera mounted upside down
  writes its frames rotated with a tag that makes viewers show them upright, and the pixel
  rows and columns of every option are those the viewer shows; an orientation tag outside
  1..8 is refused, naming it;
* short data is refused: Pillow's ``LOAD_TRUNCATED_IMAGES`` is switched off while decoding (a
  file cut inside its data is an error, never grey or black rows), and a PNG whose complete
  zlib stream holds fewer rows than its header says (a writer that crashed, a bad converter)
  is refused, naming the rows it holds;
* JPEG chroma subsampling is reported (:func:`chroma_subsampling`): a colour channel of a
  4:2:0 JPEG mixes full-resolution luma with half-resolution chroma, a blur no single Gaussian
  describes, so :func:`read_image` warns when a colour channel of such a file is used
  (``luma`` is sharp: JPEG keeps it at full resolution; docs/camera.md has the measurement);
* modes: 1-bit, 8-bit grey, grey + alpha, palette (with or without transparency), RGB, RGBA,
  YCbCr (JPEG) at 8 bits; 16-bit grey at 16 bits; 32-bit float grey as is. 16-bit colour is
  read at 8-bit precision (Pillow reduces it), with a warning. CMYK, LAB and HSV are refused
  by name: their conversion to light intensity needs a colour profile mol_drum does not have.

Channels (what "intensity" means for a colour image, RGB in [0, 1]; :data:`CHANNELS`):

========== ===================================================================================
luma       0.299 R + 0.587 G + 0.114 B (Rec. 601), the paper's grey-scaling: brightness.
           Coloured beads on white are dark: use ``invert=True``.
red, green one channel (``r``, ``g``, ``b`` are short names). For red beads on white,
blue       ``green`` (or ``blue``) with ``invert`` sees the beads most strongly: red beads
           absorb green, white reflects it.
redness    R - (G + B) / 2, clipped to [0, 1]: zero on white, grey and black, high on red beads
           (no ``invert``). Assumes red tracer on an uncoloured background; it scales with the
           exposure like any channel.
saturation (max - min) / max of R, G, B (HSV saturation), 0 where max = 0: independent of the
           exposure, but noisy in dark pixels. Assumes a coloured tracer on an uncoloured
           background.
========== ===================================================================================

Grey images ignore ``luma``, ``red``, ``green`` and ``blue`` (all equal the grey level) and
refuse ``redness`` and ``saturation`` (there is no colour).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from .._checks import require_choice, require_number
from .frame_files import not_a_file
from .saturation import Saturation

__all__ = ["read_image", "load_pixels", "image_size", "channel_of", "check_crop",
           "chroma_subsampling", "sharp_channel_note", "float_range_note", "dark_pixels",
           "CHANNELS", "MAX_PIXELS", "SHARP_CHANNELS"]

#: Named channels (see the module docstring); "r", "g", "b" are short for red, green, blue.
CHANNELS = ("luma", "red", "green", "blue", "redness", "saturation", "r", "g", "b")

#: Largest image accepted (pixels): a 8000 x 6000 camera frame fits, a 20000 x 20000 bomb not.
MAX_PIXELS = 50_000_000

#: Channels a chroma-subsampled JPEG holds at full resolution (luma, and grey images' level).
SHARP_CHANNELS = ("luma",)

#: EXIF tags (Pillow's numbers): orientation (IFD0).
ORIENTATION_TAG = 0x0112

_LUMA = np.array([0.299, 0.587, 0.114])
_SHORT = {"r": "red", "g": "green", "b": "blue"}
_REFUSED = {"CMYK": "CMYK (print colours)", "LAB": "CIE L*a*b*", "HSV": "HSV"}


def _open(path):
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: {not_a_file(path)}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img = Image.open(path)
    except Image.DecompressionBombError as exc:
        raise ValueError(f"{path}: refused before decoding: {exc}") from None
    except UnidentifiedImageError:
        raise ValueError(f"{path}: not an image Pillow can read (PNG, TIFF, JPEG, ...)") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({exc})") from None
    return path, img


def image_size(path, max_pixels: int = MAX_PIXELS) -> tuple[int, int]:
    """(height, width) in pixels from the image header, without decoding it.

    Raises
    ------
    ValueError
        Naming the file: missing, not an image, or more than ``max_pixels`` pixels.
    """
    path, img = _open(path)
    with img:
        h, w = _check_size(path, img, max_pixels)
        return (w, h) if _orientation(path, img) >= 5 else (h, w)


def _check_size(path, img, max_pixels):
    w, h = img.size
    if w * h > max_pixels:
        raise ValueError(f"{path}: {w} x {h} pixels ({w * h / 1e6:.0f} Mpx) is more than the "
                         f"{max_pixels / 1e6:.0f} Mpx an image may have (a decompression bomb,"
                         " or crop/downscale it first); refused before decoding")
    if w < 1 or h < 1:
        raise ValueError(f"{path}: the image is empty ({w} x {h} pixels)")
    return h, w


def read_image(path, *, channel="luma", invert: bool = False, crop=None,
               max_pixels: int = MAX_PIXELS, dark=None, info=None):
    """Read an image as intensities in [0, 1] (row 0 at the top) and a validity mask.

    Parameters
    ----------
    path : str or path-like
    channel : str or callable
        One of :data:`CHANNELS`, or a function of the float RGB array (h, w, 3) in [0, 1]
        returning (h, w).
    invert : bool
        Return 1 - value (the tracer dark on a light background).
    crop : (row0, row1, col0, col1), optional
        Keep pixel rows row0..row1-1 and columns col0..col1-1 only (decoded whole, converted
        to floats only inside the crop).
    max_pixels : int
        Refuse larger images before decoding.
    dark : str, path-like or float, optional
        The camera's black level, subtracted from the raw pixels before the channel (and
        ``invert``): a lens-cap frame of the same size (read by this reader), or a level in
        [0, 1) of full scale (see :func:`dark_pixels`).
    info : dict, optional
        Receives :func:`load_pixels`'s ``info`` and ``"saturation"``: the crop's raw pixels
        at full scale, counted (:class:`~mol_drum.analysis.saturation.Saturation`).

    Returns
    -------
    values : ndarray (h, w) of float
        NaN where the pixel is invalid.
    valid : ndarray (h, w) of bool or None
        False where the pixel is not fully opaque; None when every pixel is valid.

    Raises
    ------
    ValueError
        Naming the file: missing, unreadable or truncated, too large, a refused mode, a bad
        channel or crop.
    """
    _check_channel(channel)
    info = {} if info is None else info
    data, alpha, scale = load_pixels(path, max_pixels, info=info)
    note = sharp_channel_note(channel, info.get("subsampling"), Path(path).name)
    if note and data.ndim == 3:
        warnings.warn(note, stacklevel=2)
    black = dark_pixels(dark, data.shape, max_pixels)
    if crop is not None:
        crop = check_crop(crop, data.shape[:2])
    box = crop or (0, data.shape[0], 0, data.shape[1])
    info["saturation"] = Saturation(box, channel).add(data, alpha, scale)
    if crop is not None:
        r0, r1, c0, c1 = crop
        data = data[r0:r1, c0:c1]
        alpha = None if alpha is None else alpha[r0:r1, c0:c1]
        black = black if np.ndim(black) == 0 else black[r0:r1, c0:c1]
    if scale == 1.0:
        note = float_range_note(data, Path(path).name)
        if note:
            warnings.warn(note, stacklevel=2)
    values = channel_of(data, scale, channel, path, dark=black)
    if invert:
        values = 1.0 - values
    valid = None
    if alpha is not None:
        valid = alpha == 255
        if valid.all():
            valid = None
        else:
            values[~valid] = np.nan
    return values, valid


def load_pixels(path, max_pixels: int = MAX_PIXELS, *, info=None):
    """(raw pixels (h, w) or (h, w, 3), alpha (h, w) or None, full scale) of an image file,
    its size checked before decoding, upright by its EXIF orientation, refused when its data
    is short (see :func:`read_image` for the errors).

    ``info``, a dict if given, receives ``"subsampling"`` (:func:`chroma_subsampling`) and
    ``"orientation"`` (the EXIF tag, 1 when absent).
    """
    from PIL import ImageFile

    path, img = _open(path)
    with img:
        _check_size(path, img, max_pixels)
        rawmode = str(img.tile[0].args if img.tile else "")
        if info is not None:
            info["subsampling"] = chroma_subsampling(img)
        lenient = ImageFile.LOAD_TRUNCATED_IMAGES
        try:
            ImageFile.LOAD_TRUNCATED_IMAGES = False   # a cut file is an error, never grey rows
            _check_png_rows(path, img)
            turn = _orientation(path, img)
            img.load()
        except OSError as exc:
            raise ValueError(f"{path}: the image data cannot be decoded ({exc})") from None
        finally:
            ImageFile.LOAD_TRUNCATED_IMAGES = lenient
        if info is not None:
            info["orientation"] = turn
        if turn != 1:
            from PIL import ImageOps

            img = ImageOps.exif_transpose(img)
        return _decode(path, img, rawmode)


def chroma_subsampling(img) -> str | None:
    """``"4:4:4"``, ``"4:2:2"`` or ``"4:2:0"`` for an opened colour JPEG (Pillow's
    ``JpegImagePlugin.get_sampling``), None for any other image."""
    if getattr(img, "format", None) != "JPEG" or img.mode not in ("RGB", "YCbCr"):
        return None
    from PIL import JpegImagePlugin

    return {0: "4:4:4", 1: "4:2:2", 2: "4:2:0"}.get(JpegImagePlugin.get_sampling(img))


def sharp_channel_note(channel, subsampling, name) -> str | None:
    """The warning for a colour channel of a chroma-subsampled JPEG, or None when the channel
    is sharp (``luma``) or the file holds chroma at full resolution."""
    if subsampling in (None, "4:4:4") or channel in SHARP_CHANNELS:
        return None
    shown = channel if isinstance(channel, str) else "a callable channel"
    return (f"{name}: channel={shown!r} of a {subsampling} JPEG: JPEG keeps colour at half "
            "resolution, so a colour channel is blurred by a point-spread function no single "
            "Gaussian describes (pulse widths, and D, come out biased); channel='luma' is "
            "held at full resolution (docs/camera.md)")


def float_range_note(data, name) -> str | None:
    """The warning for float pixels outside [0, 1] (a float image is read as is, so 0..255
    data would read as intensities far above 1), or None."""
    finite = data[np.isfinite(data)]
    if finite.size and (finite.min() < -1e-6 or finite.max() > 1 + 1e-6):
        return (f"{name}: float pixels span {finite.min():g}..{finite.max():g}, outside the "
                "0..1 a float image must hold; scale them to 0..1 first")
    return None


def dark_pixels(dark, shape, max_pixels: int = MAX_PIXELS):
    """The camera's black level in [0, 1) of full scale: 0.0 for None, a level (a float in
    [0, 1)), or a lens-cap frame (a file of ``shape[:2]`` pixels, grey or colour) as raw
    pixels (h, w) or (h, w, 3) divided by their full scale, for :func:`channel_of`'s
    ``dark``.

    Subtracted before the exposure and flat-field divisions: with a black level b under the
    image, (b + L r) / (b + L r_card) is not r / r_card, and is not one constant map when the
    light L flickers.
    """
    if dark is None:
        return 0.0
    if isinstance(dark, (str, Path)):
        data, _, scale = load_pixels(dark, max_pixels)
        if data.shape[:2] != tuple(shape[:2]):
            raise ValueError(f"dark: {Path(dark).name} is {data.shape[1]} x {data.shape[0]} "
                             f"pixels, the image {shape[1]} x {shape[0]}")
        return data.astype(float) / scale
    return require_number("dark", dark, 0.0, 1.0, hi_open=True, unit="of full scale")


def channel_of(data, scale, channel, path="image", *, dark=0.0) -> np.ndarray:
    """Intensity (h, w) in [0, 1] of raw pixels ``data`` (h, w) or (h, w, 3) of full scale
    ``scale`` (255, 65535 or 1), by ``channel`` (see the module docstring), after subtracting
    ``dark`` (the black level in [0, 1) of full scale, a number or pixels of ``data``'s shape:
    :func:`dark_pixels`)."""
    _check_channel(channel)
    if data.ndim == 2:
        if channel in ("redness", "saturation"):
            raise ValueError(f"{path}: channel={channel!r} needs a colour image, this one is "
                             "grey: use channel='luma'")
        grey = data.astype(float)
        grey = grey / scale if scale != 1.0 else grey
        return grey - (dark @ _LUMA if np.ndim(dark) == 3 else dark)
    rgb = data.astype(float) / scale - (dark[..., None] if np.ndim(dark) == 2 else dark)
    if callable(channel):
        out = np.asarray(channel(rgb), dtype=float)
        if out.shape != rgb.shape[:2]:
            raise ValueError(f"channel: the callable must return shape {rgb.shape[:2]}, got "
                             f"{out.shape}")
        return out
    name = _SHORT.get(channel, channel)
    if name == "luma":
        return rgb @ _LUMA
    if name in ("red", "green", "blue"):
        return rgb[..., ("red", "green", "blue").index(name)].copy()
    if name == "redness":
        return np.clip(rgb[..., 0] - 0.5 * (rgb[..., 1] + rgb[..., 2]), 0.0, 1.0)
    top = rgb.max(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        sat = (top - rgb.min(axis=-1)) / top
    return np.where(top > 0, sat, 0.0)


def check_crop(crop, shape):
    """(row0, row1, col0, col1) as ints inside ``shape`` (h, w), or ValueError naming crop."""
    if isinstance(crop, (str, bytes)) or not hasattr(crop, "__len__") or len(crop) != 4:
        raise ValueError(f"crop must be (row0, row1, col0, col1), got {crop!r}")
    r0 = require_number("crop[0]", crop[0], 0, shape[0] - 1, integer=True)
    r1 = require_number("crop[1]", crop[1], r0 + 1, shape[0], integer=True)
    c0 = require_number("crop[2]", crop[2], 0, shape[1] - 1, integer=True)
    c1 = require_number("crop[3]", crop[3], c0 + 1, shape[1], integer=True)
    return r0, r1, c0, c1


def _check_channel(channel):
    if not callable(channel):
        require_choice("channel", channel, CHANNELS, also="a callable")


def _orientation(path, img) -> int:
    """The EXIF orientation tag of an opened image (1 when absent), refused outside 1..8."""
    if img.format == "PNG" and "exif" not in img.info and b"eXIf" not in \
            Path(path).read_bytes():
        return 1                  # Pillow would decode the whole PNG to look for the chunk
    try:
        turn = img.getexif().get(ORIENTATION_TAG, 1)
    except Exception:  # noqa: BLE001 - a damaged EXIF block: Pillow's errors vary by format
        return 1
    if turn not in range(1, 9):
        raise ValueError(f"{path}: EXIF Orientation tag (0x0112) = {turn!r} is not one of "
                         "1..8; cannot tell which way up the image is")
    return int(turn)


_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}
_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2),
          (0, 1, 1, 2))


def _check_png_rows(path, img):
    """ValueError when a PNG's zlib stream, complete or not, holds fewer bytes than its
    header's rows need (Pillow then fills the missing rows with 0)."""
    if getattr(img, "format", None) != "PNG":
        return
    import struct
    import zlib

    raw = Path(path).read_bytes()
    w, h, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", raw[16:29])
    bits = depth * _PNG_CHANNELS.get(colour, 1)
    passes = _ADAM7 if interlace else ((0, 0, 1, 1),)
    need = 0
    for x0, y0, dx, dy in passes:
        pw, ph = -(-(w - x0) // dx), -(-(h - y0) // dy)
        if pw > 0 and ph > 0:
            need += ph * (1 + -(-(pw * bits) // 8))
    z, got, pos = zlib.decompressobj(), 0, 8
    try:
        while pos + 8 <= len(raw) and got < need:
            n, kind = struct.unpack(">I4s", raw[pos:pos + 8])
            if kind == b"IDAT":
                got += len(z.decompress(raw[pos + 8:pos + 8 + n], need - got + 1))
            pos += 12 + n
    except zlib.error:
        return                                  # Pillow's own decoder reports it
    if got < need:
        rows = got * h // need if need else 0
        raise ValueError(f"{path}: the PNG's pixel data holds about {rows} of the {h} rows "
                         "its header declares (a short or cut file); refused")


def _decode(path, img, rawmode=""):
    """(raw array, alpha or None, full scale) of an opened Pillow image."""
    mode = img.mode
    if mode in _REFUSED:
        raise ValueError(f"{path}: {_REFUSED[mode]} images are refused: their light "
                         "intensity depends on a colour profile mol_drum cannot apply; "
                         "convert the image to RGB or grey with your profile first")
    if mode.startswith("I;16"):
        return np.asarray(img, dtype=np.uint16), None, 65535.0
    if mode == "I":
        a = np.asarray(img)
        if a.size and (a.min() < 0 or a.max() > 65535):
            raise ValueError(f"{path}: 32-bit integer images are refused: need 8- or 16-bit "
                             "pixels")
        return a.astype(np.uint16), None, 65535.0
    if mode == "F":
        return np.asarray(img, dtype=float), None, 1.0
    if mode in ("RGB", "RGBA", "LA") and ";16" in rawmode:
        warnings.warn(f"{path}: 16-bit colour is read at 8-bit precision (Pillow reduces "
                      "it); save 16-bit grey to keep the precision", stacklevel=3)
    if mode in ("1", "L") and "transparency" not in img.info:
        return np.asarray(img.convert("L")), None, 255.0
    if mode in ("LA", "La"):
        a = np.asarray(img.convert("LA"))
        return a[..., 0], a[..., 1], 255.0
    if mode in ("RGBA", "RGBa", "PA") or "transparency" in img.info:
        a = np.asarray(img.convert("RGBA"))
        return a[..., :3], a[..., 3], 255.0
    if mode in ("P", "RGB", "RGBX", "YCbCr"):
        return np.asarray(img.convert("RGB")), None, 255.0
    raise ValueError(f"{path}: image mode {mode!r} is not supported: need grey, RGB(A) or "
                     "palette pixels")
