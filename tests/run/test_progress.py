"""The progress protocol: update after every sample, close once the run ends, whatever happens."""

import pytest

from mol_drum import IntegrationError, Scene, TextProgress, solve
from mol_drum.run.progress import NoProgress, Progress, as_progress
from mol_drum.verification import baseline


class UpdateOnly:
    """What the docstrings used to ask for: ``update`` and nothing else."""

    def __init__(self):
        self.calls = []

    def update(self, t, t_end):
        self.calls.append((t, t_end))


class Recording(UpdateOnly):
    def __init__(self, fail_after=None):
        super().__init__()
        self.closed = 0
        self.fail_after = fail_after

    def update(self, t, t_end):
        super().update(t, t_end)
        if self.fail_after is not None and len(self.calls) > self.fail_after:
            raise KeyboardInterrupt

    def close(self):
        self.closed += 1


@pytest.mark.parametrize("run", [solve, baseline.solve], ids=["solve", "baseline"])
def test_update_only_progress_is_enough(run, tiny_grid):
    p = UpdateOnly()
    res = run(Scene(duration=0.5), tiny_grid, progress=p)
    assert len(p.calls) == res.diagram_times.size          # t = 0, every 0.01 h, t_end
    assert p.calls[0] == (0.0, 0.5) and p.calls[-1] == (0.5, 0.5)


@pytest.mark.parametrize("run", [solve, baseline.solve], ids=["solve", "baseline"])
def test_progress_closed_once_after_success(run, tiny_grid):
    p = Recording()
    run(Scene(duration=0.2), tiny_grid, progress=p)
    assert p.closed == 1


def test_failed_run_closes_the_progress(tiny_grid):
    p = Recording()
    with pytest.raises(IntegrationError):
        solve(Scene(duration=1.0), tiny_grid, max_steps=3, progress=p)
    assert p.closed == 1


@pytest.mark.parametrize("run", [solve, baseline.solve], ids=["solve", "baseline"])
def test_interrupted_run_closes_the_progress(run, tiny_grid):
    p = Recording(fail_after=3)
    with pytest.raises(KeyboardInterrupt):
        run(Scene(duration=0.5), tiny_grid, progress=p)
    assert p.closed == 1 and len(p.calls) == 4


def test_as_progress():
    assert isinstance(as_progress(None), NoProgress)
    text = TextProgress()
    assert as_progress(text) is text
    wrapped = as_progress(UpdateOnly())
    assert isinstance(wrapped, Progress)
    wrapped.close()
    assert isinstance(TextProgress(), Progress) and not isinstance(UpdateOnly(), Progress)
    with pytest.raises(ValueError, match="progress"):
        as_progress(object())


class Keywords:
    """A reporter of the protocol: update(done, total, **info)."""

    def __init__(self):
        self.calls, self.closed = [], 0

    def update(self, done, total, **info):
        self.calls.append((done, total, info))

    def close(self):
        self.closed += 1


def test_solve_reports_hours_with_the_unit(tiny_grid):
    p = Keywords()
    solve(Scene(duration=0.1), tiny_grid, progress=p)
    assert p.calls[-1] == (0.1, 0.1, {"unit": "h"}) and p.closed == 1


@pytest.mark.parametrize("junk", [object(), print, "text", 3])
def test_as_progress_refuses_junk_naming_progress(junk, tiny_grid):
    from mol_drum import sweep

    with pytest.raises(ValueError, match="progress must be"):
        as_progress(junk)
    with pytest.raises(ValueError, match="progress"):
        sweep(Scene(duration=0.1), {"duration": [0.1]}, tiny_grid, progress=junk)


def test_sweep_takes_text_progress_with_plain_lines(tiny_grid):
    import io

    from mol_drum import sweep

    stream = io.StringIO()          # not a terminal
    s = sweep(Scene(duration=0.1), {"diffusion.surface_axial": [20.0, 30.0]}, tiny_grid,
              progress=TextProgress(stream))
    text = stream.getvalue()
    assert len(s) == 2 and not s.errors
    assert "\r" not in text and text.endswith("\n")
    assert "points: 2/2 done, 0 failed, 0 remaining" in text.splitlines()[-1]


def test_sweep_progress_counts_points_and_failures(tiny_grid):
    from mol_drum import sweep

    p = Keywords()
    sweep(Scene(duration=0.1), {"diffusion.surface_axial": [20.0, -1.0, 30.0]}, tiny_grid,
          progress=p)
    done, total, info = p.calls[-1]
    assert (done, total, info["failed"], info["unit"]) == (3, 3, 1, "points") and p.closed == 1


def test_validation_reports_rows(monkeypatch):
    from mol_drum.verification import validate
    from mol_drum.verification.validate.cases import Row

    monkeypatch.setitem(validate.CHECKS, "fake-a", lambda ctx: Row("fake-a", 1.0, "<= 2", True))
    monkeypatch.setitem(validate.CHECKS, "fake-b", lambda ctx: Row("fake-b", 3.0, "<= 2", False))
    p = Keywords()
    rows, _ = validate.run(names=["fake-a", "fake-b"], progress=p)
    assert [c[:2] for c in p.calls] == [(1, 2), (2, 2)]
    assert p.calls[-1][2]["unit"] == "rows" and p.calls[-1][2]["failed"] == 1
    assert p.calls[0][2]["row"] is rows[0] and p.closed == 1
    with pytest.raises(ValueError, match="progress"):
        validate.run(names=["fake-a"], progress=lambda row: None)
