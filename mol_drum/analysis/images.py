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

from .._checks import require_number

__all__ = ["read_image", "load_pixels", "image_size", "channel_of", "check_crop", "CHANNELS",
           "MAX_PIXELS"]

#: Named channels (see the module docstring); "r", "g", "b" are short for red, green, blue.
CHANNELS = ("luma", "red", "green", "blue", "redness", "saturation", "r", "g", "b")

#: Largest image accepted (pixels): a 8000 x 6000 camera frame fits, a 20000 x 20000 bomb not.
MAX_PIXELS = 50_000_000

_LUMA = np.array([0.299, 0.587, 0.114])
_SHORT = {"r": "red", "g": "green", "b": "blue"}
_REFUSED = {"CMYK": "CMYK (print colours)", "LAB": "CIE L*a*b*", "HSV": "HSV"}


def _open(path):
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such image file")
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
        return _check_size(path, img, max_pixels)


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
               max_pixels: int = MAX_PIXELS):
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
    data, alpha, scale = load_pixels(path, max_pixels)
    if crop is not None:
        crop = check_crop(crop, data.shape[:2])
    if crop is not None:
        r0, r1, c0, c1 = crop
        data = data[r0:r1, c0:c1]
        alpha = None if alpha is None else alpha[r0:r1, c0:c1]
    values = channel_of(data, scale, channel, path)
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


def load_pixels(path, max_pixels: int = MAX_PIXELS):
    """(raw pixels (h, w) or (h, w, 3), alpha (h, w) or None, full scale) of an image file,
    its size checked before decoding (see :func:`read_image` for the errors)."""
    path, img = _open(path)
    with img:
        _check_size(path, img, max_pixels)
        try:
            return _decode(path, img)
        except OSError as exc:
            raise ValueError(f"{path}: the image data cannot be decoded ({exc})") from None


def channel_of(data, scale, channel, path="image") -> np.ndarray:
    """Intensity (h, w) in [0, 1] of raw pixels ``data`` (h, w) or (h, w, 3) of full scale
    ``scale`` (255, 65535 or 1), by ``channel`` (see the module docstring)."""
    _check_channel(channel)
    if data.ndim == 2:
        if channel in ("redness", "saturation"):
            raise ValueError(f"{path}: channel={channel!r} needs a colour image, this one is "
                             "grey: use channel='luma'")
        grey = data.astype(float)
        return grey / scale if scale != 1.0 else grey
    rgb = data.astype(float) / scale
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
    r0, r1, c0, c1 = (require_number(f"crop[{k}]", v, integer=True)
                      for k, v in enumerate(crop))
    if not (0 <= r0 < r1 <= shape[0] and 0 <= c0 < c1 <= shape[1]):
        raise ValueError(f"crop = {tuple(crop)!r} is out of range: need 0 <= row0 < row1 <= "
                         f"{shape[0]} and 0 <= col0 < col1 <= {shape[1]}")
    return r0, r1, c0, c1


def _check_channel(channel):
    if not (callable(channel) or (isinstance(channel, str) and channel in CHANNELS)):
        raise ValueError(f"channel must be one of {CHANNELS} or a callable, got {channel!r}")


def _decode(path, img):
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
    rawmode = str(img.tile[0].args if img.tile else "")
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
