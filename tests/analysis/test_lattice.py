"""The lattice Diagram and CrossSection share: one mask meaning, noise, CSV (new and old)."""

import dataclasses
import warnings

import numpy as np
import pytest

from mol_drum.analysis.cross_section import CrossSection
from mol_drum.analysis.diagram import Diagram
from mol_drum.analysis.lattice import Lattice, calibration, lattice_mask, pixel_centres

X = np.array([0.5, 1.5, 2.5, 3.5, 4.5])
ROWS = np.array([0.0, 0.1, 0.2, 0.3])


def _pair(**kw):
    v = np.arange(20.0).reshape(4, 5) / 20
    return (Diagram(X, ROWS, v, **kw),
            CrossSection(X, ROWS + 20.0, v, t_h=5.0, **kw))


def test_one_true_in_a_4x5_mask_leaves_19_valid_pixels_in_both():
    m = np.zeros((4, 5), bool)
    m[2, 3] = True
    d = Diagram(X, ROWS, np.ones((4, 5)), mask=m)
    with pytest.warns(FutureWarning, match="True = invalid.*valid="):
        cs = CrossSection(X, ROWS + 20, np.ones((4, 5)), t_h=1.0, mask=m)
    assert d.valid.sum() == 19 and cs.valid.sum() == 19
    assert not d.valid[2, 3] and not cs.valid[2, 3]
    assert np.array_equal(d.mask, cs.mask) and isinstance(cs, Lattice)


def test_valid_is_the_complement_of_mask_in_both():
    m = np.zeros((4, 5), bool)
    m[0, :2] = True
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        by_mask = _pair(mask=m)
    with warnings.catch_warnings():
        warnings.simplefilter("error")              # valid= never warns
        by_valid = _pair(valid=~m)
        all_valid = _pair(valid=np.ones((4, 5), bool))
    for a, b in zip(by_mask, by_valid):
        assert a == b and np.array_equal(a.valid, ~m) and a.valid.sum() == 18
    assert all(r.mask is None for r in all_valid)
    for cls_args in ((Diagram, (X, ROWS)), (CrossSection, (X, ROWS + 20))):
        cls, axes = cls_args
        extra = {} if cls is Diagram else {"t_h": 1.0}
        with pytest.raises(ValueError, match="not both"), warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            cls(*axes, np.ones((4, 5)), mask=m, valid=~m, **extra)
        with pytest.raises(ValueError, match="valid must be a bool array"):
            cls(*axes, np.ones((4, 5)), valid=np.ones((4, 5), int), **extra)


def test_nan_only_where_masked_in_both():
    v = np.ones((4, 5))
    v[1, 1] = np.nan
    for make in (lambda **k: Diagram(X, ROWS, v, **k),
                 lambda **k: CrossSection(X, ROWS + 20, v, t_h=1.0, **k)):
        with pytest.raises(ValueError, match="finite outside the mask.*row 1, column 1"):
            make()
        ok = np.ones((4, 5), bool)
        ok[1, 1] = False
        assert make(valid=ok).valid.sum() == 19
        ok[1, 1] = True
        with pytest.raises(ValueError, match="finite outside the mask"):
            make(valid=ok)


def test_with_values_keeps_the_lattice_mask_sigma_and_time():
    ok = np.ones((4, 5), bool)
    ok[3, 4] = False
    d, cs = _pair(valid=ok, sigma=0.1)
    for rec in (d, cs):
        other = rec.with_values(np.zeros((4, 5)))
        assert np.array_equal(other.mask, rec.mask) and other.sigma == 0.1
        assert np.array_equal(other.axes[0], rec.axes[0]) and not other.values.any()
    assert cs.with_values(np.zeros((4, 5)), kind="model").t_h == 5.0
    with pytest.raises(AttributeError):                 # frozen
        cs.t_h = 1.0
    with pytest.warns(FutureWarning):                   # replace passes mask=, numpy's meaning
        again = dataclasses.replace(cs, t_h=2.0)
    assert again.t_h == 2.0 and np.array_equal(again.mask, cs.mask)


def test_noise_sigma_along_each_record_own_axis_and_on_an_empty_mask():
    rng = np.random.default_rng(3)
    x = np.arange(400) + 0.5
    rows = np.arange(300) * 0.01
    noisy = 0.5 + 0.02 * rng.standard_normal((300, 400))
    d = Diagram(x, rows, noisy)
    cs = CrossSection(x, rows + 20, noisy, t_h=1.0)
    assert d.noise_sigma() == pytest.approx(0.02, rel=0.03)
    assert cs.noise_sigma() == pytest.approx(0.02, rel=0.03)
    # a smooth ramp along x, noise-free in time: each record looks along its own axis
    ramp = np.broadcast_to(np.linspace(0, 1, 400) ** 2, (300, 400))
    assert Diagram(x, rows, ramp).noise_sigma() == 0.0
    assert Diagram(x, rows, ramp).noise_sigma(axis=1) > 0
    # no three neighbouring valid pixels: nan (the guard), not a numpy warning or error
    sparse_valid = np.zeros((300, 400), bool)
    sparse_valid[::2, ::2] = True
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.isnan(Diagram(x, rows, noisy, valid=sparse_valid).noise_sigma())
        assert np.isnan(CrossSection(x, rows + 20, noisy, t_h=1.0,
                                     valid=sparse_valid).noise_sigma())
    assert CrossSection(x, rows + 20, noisy, t_h=1.0, sigma=0.05).noise_sigma() == 0.05
    with pytest.raises(ValueError, match="at least 3 pixels along t"):
        Diagram(x, rows[:2], noisy[:2]).noise_sigma()
    with pytest.raises(ValueError, match="axis"):
        d.noise_sigma(axis=2)


def test_csv_round_trip_through_io_tables_for_both(tmp_path):
    ok = np.ones((4, 5), bool)
    ok[1, 2] = False
    v = np.arange(20.0).reshape(4, 5) / 7
    d = Diagram(X, ROWS, np.where(ok, v, np.nan), valid=ok, kind="intensity")
    faces = np.r_[19.95, 20.05, 20.15, 20.25, 20.4]
    cs = CrossSection(X, ROWS + 20, np.where(ok, v, np.nan), t_h=4.5, kind="model",
                      sigma=0.02, valid=ok, r_faces=faces)
    dp = d.to_csv(tmp_path / "d.csv")
    cp = cs.to_csv(tmp_path / "cs.csv")
    assert Diagram.from_csv(dp, kind="intensity") == d
    back = CrossSection.from_csv(cp)
    assert back == cs and back.r_edges[2] == 20.15 and back.valid.sum() == 19
    # one layout: the same body lines, masked pixels as nan, the metadata as comments
    body_d = dp.read_text(encoding="utf-8").splitlines()
    body_c = cp.read_text(encoding="utf-8").splitlines()
    assert body_c[0].startswith("# mol_drum cross-section: t_h=4.5, kind=model")
    assert body_c[1].startswith("# r_faces=19.95 20.05")
    assert body_d[0].startswith("time_h,0.5,1.5") and body_c[2].startswith("r_mm,0.5,1.5")
    assert body_d[2].split(",")[3] == "nan" == body_c[4].split(",")[3]


def test_csv_files_written_before_the_change_still_read(tmp_path):
    # CrossSection.to_csv before this release: UTF-8 by hand, faces after the first line,
    # invalid pixels as empty fields
    old = tmp_path / "old_cs.csv"
    old.write_text("# mol_drum cross-section: t_h=4.5, kind=photo, sigma=0.02\n"
                   "# r_faces=20.0 20.5 21.5\n"
                   "r_mm,0.5,1.5,2.5\n"
                   "20.25,0.1,,0.3\n"
                   "21.0,0.4,0.5,0.6\n", encoding="utf-8")
    cs = CrossSection.from_csv(old)
    assert cs.t_h == 4.5 and cs.kind == "photo" and cs.sigma == 0.02
    assert np.array_equal(cs.r_edges, [20.0, 20.5, 21.5])
    assert cs.valid.sum() == 5 and not cs.valid[0, 1]
    assert cs.values[1, 2] == 0.6
    # a diagram.csv saved by Excel: byte-order mark, an empty field
    excel = tmp_path / "excel.csv"
    excel.write_bytes(b"\xef\xbb\xbftime_h,0.5,1.5\r\n0.0,0.25,\r\n0.5,0.5,0.75\r\n")
    d = Diagram.from_csv(excel)
    assert d.t.tolist() == [0.0, 0.5] and d.mask.tolist() == [[False, True], [False, False]]
    (tmp_path / "bad.csv").write_text("r_mm,1,2\n0,1,2\n")
    with pytest.raises(ValueError, match="bad.csv: not a mol_drum cross-section"):
        CrossSection.from_csv(tmp_path / "bad.csv")
    (tmp_path / "ragged.csv").write_text("time_h,1,2\n0,1\n")
    with pytest.raises(ValueError, match="ragged.csv: every row must hold 3 fields"):
        Diagram.from_csv(tmp_path / "ragged.csv")


def test_calibration_helpers():
    assert calibration("x_mm", (0, 345)) == (0.0, 345.0)
    with pytest.raises(ValueError, match=r"x_mm\[1\] = 5 is out of range: need x_mm\[1\] > 5"):
        calibration("x_mm", (5, 5))
    with pytest.raises(ValueError, match="t_h must be two numbers"):
        calibration("t_h", "0,1")
    assert pixel_centres(0.0, 10.0, 4).tolist() == [1.25, 3.75, 6.25, 8.75]
    assert pixel_centres(40.0, 20.0, 2).tolist() == [35.0, 25.0]
    assert lattice_mask((2, 2)) is None
