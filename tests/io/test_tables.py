"""The one CSV writer/reader: exact floats, typed read-back, the layout export's tables use."""

import math

import numpy as np
import pytest

from mol_drum.io import tables


def test_rows_round_trip_with_types_and_full_precision(tmp_path):
    x = 0.1 + 0.2                       # 0.30000000000000004: lost by "%.6g"
    rows = [{"name": "a, with comma", "value": x, "n": np.int64(7), "ok": np.True_,
             "tol": np.float64(1e-4), "note": None},
            {"name": "b", "value": float("nan"), "n": -3, "ok": False, "tol": None,
             "extra": "not written"}]
    fields = ["name", "value", "n", "ok", "tol", "note"]
    path = tables.write_rows(tmp_path / "sub" / "t.csv", rows, fields)
    assert path.read_text().splitlines()[0] == ",".join(fields)
    assert "not written" not in path.read_text()
    back = tables.read_rows(path)
    assert back[0] == {"name": "a, with comma", "value": x, "n": 7, "ok": True, "tol": 1e-4,
                       "note": None}
    assert type(back[0]["n"]) is int and type(back[0]["ok"]) is bool
    assert math.isnan(back[1]["value"]) and back[1]["n"] == -3 and back[1]["ok"] is False
    assert back[1]["tol"] is None and back[1]["note"] is None


def test_text_fields_stay_text(tmp_path):
    path = tables.write_rows(tmp_path / "t.csv", [{"curve": "1e-3", "v": "1e-3"}],
                             ["curve", "v"])
    assert tables.read_rows(path, text={"curve"}) == [{"curve": "1e-3", "v": 1e-3}]


def test_numpy_scalars_are_written_as_plain_numbers(tmp_path):
    path = tables.write_rows(tmp_path / "t.csv", [{"a": np.float64(2.5), "b": np.float32(0.5)}],
                             ["a", "b"])
    assert path.read_text() == "a,b\n2.5,0.5\n"


def test_array_layout_and_exact_read_back(tmp_path):
    values = np.array([[0.0, 1 / 3, -1e-300], [2.0, np.inf, 5e-324]])
    path = tables.write_array(tmp_path / "a.csv", ["time_h", "0.5", "1.5"], values)
    # the layout of a run's tables (export): header line, then repr of every float
    assert path.read_text() == ("time_h,0.5,1.5\n0.0,0.3333333333333333,-1e-300\n"
                                "2.0,inf,5e-324\n")
    header, back = tables.read_array(path)
    assert header == ["time_h", "0.5", "1.5"]
    np.testing.assert_array_equal(back, values)


def test_empty_array_reads_back_with_its_shape(tmp_path):
    path = tables.write_array(tmp_path / "a.csv", ["t", "m"], np.empty((0, 2)))
    header, back = tables.read_array(path)
    assert header == ["t", "m"] and back.shape == (0, 2)


@pytest.mark.parametrize("shape", [(3,), (2, 3), (1, 2, 2)])
def test_array_must_match_the_header(tmp_path, shape):
    with pytest.raises(ValueError, match=r"values must have shape \(n_rows, 2\)"):
        tables.write_array(tmp_path / "a.csv", ["a", "b"], np.zeros(shape))


def test_array_comments_bom_and_empty_fields(tmp_path):
    path = tables.write_array(tmp_path / "c.csv", ["r_mm", "0.5"], [[20.0, 0.25]],
                              comments=["kind=photo", "t_h=5.0"])
    assert path.read_text() == "# kind=photo\n# t_h=5.0\nr_mm,0.5\n20.0,0.25\n"
    assert tables.read_array(path, comments=True) == (
        ["kind=photo", "t_h=5.0"], ["r_mm", "0.5"], pytest.approx(np.array([[20.0, 0.25]])))
    header, _ = tables.read_array(path)
    assert header == ["r_mm", "0.5"]
    excel = tmp_path / "e.csv"
    excel.write_bytes(b"\xef\xbb\xbft,a\r\n1,\r\n")
    header, back = tables.read_array(excel)
    assert header == ["t", "a"] and back[0, 0] == 1.0 and np.isnan(back[0, 1])
    (tmp_path / "r.csv").write_text("t,a\n1,2,3\n")
    with pytest.raises(ValueError, match="r.csv: every row must hold 2 fields"):
        tables.read_array(tmp_path / "r.csv")
    (tmp_path / "w.csv").write_text("t,a\n1,two\n")
    with pytest.raises(ValueError, match="w.csv: could not convert"):
        tables.read_array(tmp_path / "w.csv")
