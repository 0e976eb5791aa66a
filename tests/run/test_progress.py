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
