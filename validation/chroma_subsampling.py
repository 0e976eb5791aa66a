"""Which channel of a chroma-subsampled JPEG frame keeps a tracer pulse's width (issue 29 item 0).

A JPEG at 4:2:0 keeps luma (Y) at full resolution and the two colour differences (Cb, Cr) at
half resolution in both directions; a colour channel (R, G or B) is Y plus a mix of the
upsampled Cb and Cr, so a coloured tracer's profile in it is blurred by a point-spread
function no single Gaussian describes. D is read from how the pulses' variance grows, so
what matters is a variance error that depends on the width: the slope of the fitted
variance against the true one, minus 1, is D's relative bias.

Synthetic frames: two tracers, red beads (RGB 0.80, 0.15, 0.15) on white (0.90) and blue
beads (0.15, 0.25, 0.70) on cream (0.90, 0.85, 0.70, the usability trial's record), with a
Gaussian concentration profile (peak 0.8) of standard deviation s (3 .. 14 px, 64 sub-pixel
centres each) along x, uniform along y, with grain noise (sd 0.01 per pixel and channel, so
that 8-bit rounding is dithered as in a camera; the 32 rows averaged), saved as JPEG
(quality 90 and 95, subsampling 4:2:0) and, as the controls, JPEG 4:4:4 and lossless PNG;
read by mol_drum's one reader (``read_image``) with ``channel="luma"`` and the two colour
channels in which the tracer has contrast (green and blue for red beads, red and green for
blue beads), all inverted (the beads are darker in each), the band averaged and a Gaussian
on a constant fitted by least squares. The truth is s, known exactly.

Usage: python validation/chroma_subsampling.py   (writes chroma_subsampling.csv and .png here)
"""

import csv
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
from PIL import Image
from scipy.optimize import curve_fit

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mol_drum.analysis.images import read_image  # noqa: E402

TRACERS = {"red on white": (np.array([0.80, 0.15, 0.15]), np.array([0.90, 0.90, 0.90])),
           "blue on cream": (np.array([0.15, 0.25, 0.70]), np.array([0.90, 0.85, 0.70]))}
H, W = 32, 200
WIDTHS = np.array([3.0, 4.5, 6.5, 9.0, 11.5, 14.0])          # px
CENTRES = 64
GRAIN = 0.01
CHANNELS = ("red", "green", "blue", "luma")
#: The channels in which each tracer has contrast (red beads barely change red, blue beads
#: on cream blue).
SEEN = {"red on white": ("green", "blue", "luma"), "blue on cream": ("red", "green", "luma")}
CASES = [("4:2:0", 90), ("4:2:0", 95), ("4:4:4", 95), ("png", 0)]


def _frame(s, c, tracer, rng):
    bead, back = TRACERS[tracer]
    x = np.arange(W) + 0.5
    phi = 0.8 * np.exp(-(x - c) ** 2 / (2 * s * s))
    rgb = back[None, :] * (1 - phi[:, None]) + bead[None, :] * phi[:, None]
    img = np.tile(rgb[None], (H, 1, 1)) + GRAIN * rng.standard_normal((H, W, 3))
    return np.round(255 * np.clip(img, 0, 1)).astype(np.uint8)


def _gauss(x, a, b, c, s):
    return a + b * np.exp(-(x - c) ** 2 / (2 * s * s))


def _width(profile, c0, s0):
    x = np.arange(W) + 0.5
    p0 = (np.median(profile), profile.max() - np.median(profile), c0, s0)
    popt, _ = curve_fit(_gauss, x, profile, p0=p0, maxfev=20000)
    return abs(popt[3])


def measure(folder):
    rows = []
    for tracer in TRACERS:
        for sub, quality in CASES:
            rng = np.random.default_rng(29)            # the same frames in every case
            for s in WIDTHS:
                fitted = {ch: [] for ch in SEEN[tracer]}
                for c in W / 2 + rng.uniform(-4, 4, CENTRES):
                    frame = Image.fromarray(_frame(s, c, tracer, rng))
                    path = Path(folder) / ("f.png" if sub == "png" else "f.jpg")
                    if sub == "png":
                        frame.save(path)
                    else:
                        frame.save(path, quality=quality, subsampling=sub)
                    for ch in SEEN[tracer]:
                        with warnings.catch_warnings():
                            warnings.simplefilter("ignore")        # the 4:2:0 warning
                            values, _ = read_image(path, channel=ch, invert=True)
                        fitted[ch].append(_width(values.mean(axis=0), c, s))
                for ch in SEEN[tracer]:
                    w = np.array(fitted[ch])
                    rows.append({"tracer": tracer, "subsampling": sub, "quality": quality,
                                 "channel": ch, "s_true_px": s, "s_fit_px": float(w.mean()),
                                 "s_fit_sd_px": float(w.std(ddof=1)),
                                 "var_error_px2": float((w ** 2).mean() - s * s)})
    return rows


def d_bias(rows):
    """Per (subsampling, quality, channel): the slope of fitted against true variance over
    the widths, minus 1 (D's relative bias), and the mean width error."""
    out = []
    keys = list(dict.fromkeys((r["tracer"], r["subsampling"], r["quality"], r["channel"])
                              for r in rows))
    for key in keys:
        sel = [r for r in rows
               if (r["tracer"], r["subsampling"], r["quality"], r["channel"]) == key]
        v_true = np.array([r["s_true_px"] ** 2 for r in sel])
        v_fit = v_true + np.array([r["var_error_px2"] for r in sel])
        slope = np.polyfit(v_true, v_fit, 1)[0]
        err = np.mean([r["s_fit_px"] / r["s_true_px"] - 1 for r in sel])
        blur = np.sqrt(max(np.mean(v_fit - v_true), 0.0))
        out.append({"tracer": key[0], "subsampling": key[1], "quality": key[2],
                    "channel": key[3], "d_bias_percent": 100 * (slope - 1),
                    "mean_width_error_percent": 100 * err, "effective_blur_px": blur})
    return out


def figure(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(TRACERS), len(CASES), figsize=(13, 6.4), sharex=True,
                             sharey="row", squeeze=False)
    for row, tracer in zip(axes, TRACERS):
        for ax, (sub, q) in zip(row, CASES):
            for ch, colour in zip(CHANNELS, ("tab:red", "tab:green", "tab:blue", "k")):
                if ch not in SEEN[tracer]:
                    continue
                sel = [r for r in rows if (r["tracer"], r["subsampling"], r["quality"],
                                           r["channel"]) == (tracer, sub, q, ch)]
                ax.plot([r["s_true_px"] for r in sel], [r["var_error_px2"] for r in sel],
                        "o-", color=colour, label=ch)
            ax.axhline(0, color="0.6", lw=0.8)
            ax.set_title(f"{tracer}: " + ("PNG" if sub == "png" else f"JPEG {sub} q{q}"),
                         fontsize=9)
        row[0].set_ylabel("fitted variance - s$^2$ (px$^2$)")
    for ax in axes[-1]:
        ax.set_xlabel("true width s (px)")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main():
    here = Path(__file__).resolve().parent
    with tempfile.TemporaryDirectory() as tmp:
        rows = measure(tmp)
    with open(here / "chroma_subsampling.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = d_bias(rows)
    with open(here / "chroma_subsampling_summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(summary[0]))
        w.writeheader()
        w.writerows(summary)
    figure(rows, here / "chroma_subsampling.png")
    print(f"{'tracer':>13} {'file':>6} {'q':>3} {'channel':>7} {'D bias %':>9} "
          f"{'width err %':>12} {'blur px':>8}")
    for s in summary:
        print(f"{s['tracer']:>13} {s['subsampling']:>6} {s['quality']:>3} {s['channel']:>7} "
              f"{s['d_bias_percent']:>9.3f} {s['mean_width_error_percent']:>12.3f} "
              f"{s['effective_blur_px']:>8.3f}")


if __name__ == "__main__":
    main()
