"""Messages say what the user did, on one line, with the exit status of bad input (2):
deeply nested files, values a scene cannot hold, long values, Python's warnings, the
numbers of from_frames and fit, the files plot and movie write (docs/reliability.md)."""

import errno
import pathlib
import warnings

import numpy as np
import pytest
from PIL import Image

from mol_drum import Diagram, Grid
from mol_drum.__main__ import main

QUICK = ["--grid", "11,2,1", "--quiet", "--no-figures"]


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


def _one_line(capsys, *words, absent=("Traceback", "Errno", ".md-")):
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err[:2000]
    assert len(err) < 1100
    for word in words:
        assert word in err, err
    for word in absent:
        assert word not in err, err
    return err


@pytest.mark.parametrize("text", ["duration = " + "[" * 5000 + "]" * 5000,
                                  "duration = " + "{a = " * 3000 + "1" + "}" * 3000])
def test_a_deeply_nested_scene_file_is_one_line_and_rc_2(tmp_path, capsys, text):
    (tmp_path / "deep.toml").write_text(text + "\n")
    assert main(["run", "deep.toml", *QUICK, "--out", "o"]) == 2
    _one_line(capsys, "deep.toml", "nested too deeply")


def test_a_date_in_a_scene_file_is_a_read_error(tmp_path, capsys):
    (tmp_path / "dt.toml").write_text("duration = 1979-05-27T07:32:00Z\n")
    assert main(["run", "dt.toml", *QUICK, "--out", "o"]) == 2
    err = _one_line(capsys, "duration", "date/time")
    assert "cannot write" not in err


def test_a_huge_value_gives_a_short_message(tmp_path, capsys):
    (tmp_path / "c.toml").write_text("[initial]\ncentres = [" + ", ".join(["-5.0"] * 100000)
                                     + "]\n")
    assert main(["run", "c.toml", *QUICK, "--out", "o"]) == 2
    _one_line(capsys, "centres", "characters cut")


def test_warnings_reach_the_terminal_as_one_line(tmp_path, capsys, monkeypatch):
    import mol_drum.io.cli as cli
    real = cli.solve

    def solve(*args, **kwargs):
        warnings.warn("something to know\nover two lines", UserWarning, stacklevel=1)
        return real(*args, **kwargs)

    monkeypatch.setattr(cli, "solve", solve)
    assert main(["run", *QUICK, "--out", "o"]) == 0
    err = capsys.readouterr().err
    assert "mol_drum: warning: something to know over two lines\n" in err
    assert "UserWarning" not in err and "warnings.warn" not in err and ".py:" not in err


@pytest.mark.parametrize("grid", [(172, 6, 4), [172, 6, 4], "172,6,4"])
def test_fit_grid_of_the_wrong_type_is_a_value_error(grid):
    from mol_drum import fit
    d = Diagram(np.linspace(0, 345, 10), np.linspace(0, 1, 5), np.zeros((5, 10)))
    with pytest.raises(ValueError, match="grid must be a Grid"):
        fit(d, grid=grid)
    with pytest.raises(ValueError, match="polish must be a Polish or None, got"):
        fit(d, polish=grid, grid=Grid(11, 2, 1))


def _frames(folder, n=4):
    folder.mkdir()
    for i in range(n):
        a = np.full((20, 30), 100 + 10 * i, dtype=np.uint8)
        Image.fromarray(np.stack([a, a, a], -1)).save(folder / f"frame_{i}.png")
    return folder


@pytest.mark.parametrize("option, value, name", [
    ("exposure", (2.7, 6.2, 2.9, 12.5), "exposure[0]"),
    ("exposure", (True, 6, 2, 12), "exposure[0]"),
    ("exposure", ("2", "6", "2", "12"), "exposure[0]"),
    ("times_h", ["0", "1", "2", "3"], "times_h[0]"),
    ("every_h", 1e-300, "every_h"),
    ("every_h", 1e300, "every_h"),
    ("invert", 1, "invert"),
    ("skip_bad", "no", "skip_bad"),
    ("x_mm", (0, 1e-320), "x_mm"),
])
def test_from_frames_checks_its_numbers_and_flags(tmp_path, option, value, name):
    frames = _frames(tmp_path / "f")
    kwargs = dict(x_mm=(0, 345), cols=(0, 30), rows=(5, 10), every_h=0.01)
    if option == "times_h":
        kwargs.pop("every_h")
    kwargs[option] = value
    with pytest.raises(ValueError, match=name.replace("[", r"\[").replace("]", r"\]")):
        Diagram.from_frames(frames, **kwargs)


def test_track_of_a_calibration_without_width_and_of_a_gif(tmp_path, capsys):
    a = (np.random.default_rng(1).random((40, 60)) * 255).astype(np.uint8)
    Image.fromarray(a).save(tmp_path / "st.png")
    assert main(["track", "st.png", "--x-mm", "0,345", "--t-h", "0,1e-300", "--out", "t"]) == 2
    _one_line(capsys, "t_h", absent=("DLASCL", "SVD", "Traceback"))
    Image.fromarray(a).save(tmp_path / "anim.gif")
    assert main(["track", "anim.gif", "--out", "t"]) == 2
    err = _one_line(capsys, "--x-mm")
    assert "UTF-8" not in err


@pytest.fixture
def run_folder(tmp_path):
    assert main(["run", "--grid", "11,2,1", "--quiet", "--no-figures", "--out", "r"]) == 0
    return tmp_path / "r"


def test_movie_messages_name_the_users_file(run_folder, tmp_path, capsys):
    (tmp_path / "small.toml").write_text("x = 1\n")
    capsys.readouterr()
    assert main(["movie", "r", "--out", "a2/m.avi"]) == 2
    _one_line(capsys, "m.avi")
    assert main(["movie", "r", "--out", "small.toml/m.gif"]) == 2
    _one_line(capsys, "small.toml", "not a folder")


def test_plot_into_a_folder_that_cannot_be_written_stops_before_drawing(
        run_folder, capsys, monkeypatch):
    drawn = []
    monkeypatch.setattr("mol_drum.io.plot.run_figures", lambda *a, **k: drawn.append(1))
    real = pathlib.Path.mkdir

    def mkdir(self, *args, **kwargs):       # a read-only file system (root ignores chmod)
        if self.name.startswith(".md-probe"):
            raise OSError(errno.EROFS, "Read-only file system")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "mkdir", mkdir)
    capsys.readouterr()
    assert main(["plot", "r"]) == 2
    _one_line(capsys, "r", "Read-only file system")
    assert drawn == []


@pytest.mark.parametrize("args, words", [
    (["--dask", "local", "--dask-workers", "100000"], ["--dask-workers", "cores"]),
    (["--dask", "tcp://:99999"], ["port", "65535"]),
    (["--workers", "100000"], ["--workers", "cores"])])
def test_engine_options_have_sane_limits(tmp_path, capsys, args, words):
    assert main(["sweep", "--vary", "flow.A[0]=20", "--grid", "11,2,1", "--quiet",
                 "--out", "s", *args]) == 2
    _one_line(capsys, *words)


def test_rebin_onto_more_cells_than_the_diagram_has_is_refused(monkeypatch):
    """Diagram.rebin(10**7, 10**7) raised a bare MemoryError (135 GiB asked for). A number
    of cells is at most the diagram's; given edges may be finer (another record's cells: the
    model's 690 onto a figure's 403 columns) while their overlap matrix fits in memory."""
    d = Diagram(np.linspace(0, 345, 10), np.linspace(0, 1, 5), np.zeros((5, 10)))
    with pytest.raises(ValueError, match=r"t_edges .*<= 5"):
        d.rebin(10**7, 10**7)
    assert d.rebin(None, np.linspace(0, 345, 31)).values.shape == (5, 30)
    monkeypatch.setattr("mol_drum.analysis.diagram.available_memory", lambda: 10**6)
    with pytest.raises(ValueError, match=r"x_edges: 999999 cells onto 10 need .* available"):
        d.rebin(None, np.linspace(0, 345, 10**6))
    assert d.rebin(5, 10).values.shape == (5, 10)
