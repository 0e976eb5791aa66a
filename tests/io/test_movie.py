import argparse

import numpy as np
import pytest
from PIL import Image

from mol_drum import Observe, Scene, solve
from mol_drum.io import movie
from mol_drum.io.export import save


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, grid_s):
    """0.5 h on 40 x (3 + 2) cells: 11 diagram rows, snapshots at 0.2 and 0.5 h."""
    scene = Scene(duration=0.5, observe=Observe(diagram_every=0.05, snapshots=(0.2, 0.5)))
    folder = tmp_path_factory.mktemp("run")
    result = solve(scene, grid_s)
    save(result, folder, name="tiny")
    return folder, result


def _frames(path):
    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB")))
        return out


def test_frames_are_kept_diagram_rows_thinned_evenly(run_dir):
    _, result = run_dir
    np.testing.assert_array_equal(movie.frame_times(result), result.diagram_times)
    np.testing.assert_array_equal(movie.frame_times(result, max_frames=4),
                                  result.diagram_times[[0, 3, 7, 10]])
    with pytest.raises(ValueError, match="max_frames"):
        movie.frame_times(result, max_frames=0)


@pytest.mark.slow
def test_gif_decodes_with_one_frame_per_kept_row(run_dir, tmp_path):
    _, result = run_dir
    path = movie.write_movie(result, tmp_path / "m.gif", fps=5, max_frames=6, dpi=40)
    frames = _frames(path)
    assert len(frames) == len(movie.frame_times(result, 6)) == 6
    with Image.open(path) as im:
        assert im.info["duration"] == 200
    assert frames[0].shape == (240, 280, 3)         # 7 x 6 inches at 40 dpi
    # the diagram (upper half) fills in: each frame has more grey pixels than the one before
    top = [f[:120].astype(int) for f in frames]
    grey = [int(((f.mean(axis=2) < 200) & (np.ptp(f, axis=2) < 10)).sum()) for f in top]
    assert all(b > a for a, b in zip(grey, grey[1:]))
    assert not np.array_equal(frames[1][120:], frames[3][120:])   # snapshot 0.2 h shown


def test_run_without_diagram_animates_its_snapshots(tmp_path, grid_s):
    scene = Scene(duration=0.2, observe=Observe(diagram_every=None, snapshots=(0.1, 0.2)))
    result = solve(scene, grid_s)
    frames = _frames(movie.write_movie(result, tmp_path / "s.gif", dpi=30))
    assert len(frames) == 2 and not np.array_equal(frames[0], frames[1])


def test_bad_arguments(run_dir, tmp_path, monkeypatch):
    _, result = run_dir
    with pytest.raises(ValueError, match="gif or .mp4"):
        movie.write_movie(result, tmp_path / "m.avi")
    for fps in (0, True, float("nan"), "5"):     # True was a frame rate of 1 (F10)
        with pytest.raises(ValueError, match="fps"):
            movie.write_movie(result, tmp_path / "m.gif", fps=fps)
    monkeypatch.setattr(movie.shutil, "which", lambda name: None)
    with pytest.raises(ValueError, match="ffmpeg"):
        movie.write_movie(result, tmp_path / "m.mp4")
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_command_line(run_dir, tmp_path, capsys):
    folder, result = run_dir
    out = tmp_path / "a.gif"
    assert movie.main([str(folder), "--out", str(out), "--max-frames", "3"]) == 0
    assert len(_frames(out)) == 3
    assert movie.main([str(tmp_path / "missing")]) == 2
    assert "result.npz is missing" in capsys.readouterr().err
    parser = argparse.ArgumentParser()
    movie.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["movie", str(folder), "--max-frames", "2"])
    assert args.handler(args) == 0
    assert len(_frames(folder / "movie.gif")) == 2


def test_dpi_is_checked(run_dir, tmp_path, monkeypatch):
    _, result = run_dir
    monkeypatch.setattr(movie, "_frames", lambda *a: pytest.fail("drew before the check"))
    for dpi in (0, 5000, 80.5, True, "80"):
        with pytest.raises(ValueError, match="dpi"):
            movie.write_movie(result, tmp_path / "m.gif", dpi=dpi)
    assert not list(tmp_path.iterdir())


def test_a_movie_that_cannot_fit_is_refused_before_drawing(run_dir, tmp_path, monkeypatch):
    """The frames of a GIF are all held at once (5 bytes a pixel); a movie they would not
    fit is refused before the first frame, naming --max-frames."""
    _, result = run_dir
    est = movie.estimate_movie(result, 11, 80)
    assert est.parts["movie frames"][0] == 5 * 560 * 480 * 11
    mp4 = movie.estimate_movie(result, 11, 80, gif=False)
    assert mp4.parts["movie frames"][0] == 3 * 560 * 480 * 2
    import mol_drum.run.budget as budget
    monkeypatch.setattr(budget, "available_memory", lambda: est.total - 1)
    drawn = []
    monkeypatch.setattr(movie, "_frames", lambda *a: drawn.append(1) or iter(()))
    with pytest.raises(ValueError, match=r"this movie needs .*movie frames.*--max-frames"):
        movie.write_movie(result, tmp_path / "m.gif", max_frames=11)
    assert not drawn and not list(tmp_path.iterdir())
