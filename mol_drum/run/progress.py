"""Progress reporters handed to ``solve``; the library itself only logs."""

from __future__ import annotations

import sys
import time
from typing import Protocol, runtime_checkable

__all__ = ["Progress", "NoProgress", "TextProgress", "as_progress"]


@runtime_checkable
class Progress(Protocol):
    """What ``solve`` and the baseline do with a progress reporter.

    ``update(t, t_end)`` after every sample time (h, ``t`` from 0 to ``t_end``), from the
    integrator; ``close()`` once at the end of the run, whether it finished or failed, from
    the caller (``solve``, the baseline). ``close`` must be safe to call more than once.
    """

    def update(self, t: float, t_end: float) -> None: ...

    def close(self) -> None: ...


def as_progress(progress) -> Progress:
    """``progress`` as a :class:`Progress`: ``None`` is :class:`NoProgress`, an object with
    ``update`` and no ``close`` gets a ``close`` that does nothing.

    Raises
    ------
    ValueError
        ``progress`` has no callable ``update``.
    """
    if progress is None:
        return NoProgress()
    if not callable(getattr(progress, "update", None)):
        raise ValueError("progress must be None or an object with update(t, t_end) "
                         f"(and optionally close()), got {type(progress).__name__}")
    if callable(getattr(progress, "close", None)):
        return progress
    return _UpdateOnly(progress)


class _UpdateOnly:
    """An ``update``-only reporter with the ``close`` of the protocol (which does nothing)."""

    def __init__(self, inner):
        self.inner = inner

    def update(self, t: float, t_end: float, **info) -> None:
        self.inner.update(t, t_end, **info)

    def close(self) -> None:
        pass


class NoProgress:
    """The silent default."""

    def update(self, t: float, t_end: float, **info) -> None:
        pass

    def close(self) -> None:
        pass


class StatusLine:
    """One status line on a stream: redrawn in place on a terminal, appended otherwise.

    The shared writer of :class:`TextProgress` and of the batch progress over points;
    :meth:`close` ends a line left open by an unfinished (failed or interrupted) run and is
    safe to call twice.
    """

    def __init__(self, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._open_line = False

    def write_status(self, text: str, finished: bool) -> None:
        """Show ``text``; ``finished`` ends the line on a terminal."""
        if self.tty:
            self.stream.write("\r" + text)
            self._open_line = not finished
            if finished:
                self.stream.write("\n")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End a line left open (a failed or interrupted run); safe to call twice."""
        if self._open_line:
            self.stream.write("\n")
            self.stream.flush()
            self._open_line = False


class TextProgress(StatusLine):
    """Progress over simulated time with elapsed and remaining wall time.

    On a terminal one line is redrawn as a bar (at most every ``redraw_s``); otherwise a
    plain line is written at the start, at most every ``every_s`` seconds of wall time, and
    at the end.

    Parameters
    ----------
    stream : file, default sys.stderr
    every_s : float
        Minimum wall time between plain lines (s), default 5.
    width : int
        Bar width (characters) on a terminal.
    redraw_s : float
        Minimum wall time between redraws of the bar (s), default 0.1.
    """

    def __init__(self, stream=None, every_s: float = 5.0, width: int = 30,
                 redraw_s: float = 0.1):
        super().__init__(stream)
        self.every_s = every_s
        self.width = width
        self.redraw_s = redraw_s
        self._start = None
        self._last = -float("inf")

    def update(self, t: float, t_end: float) -> None:
        now = time.perf_counter()
        if self._start is None:
            self._start = now
        done = min(t / t_end, 1.0) if t_end > 0 else 1.0
        interval = self.redraw_s if self.tty else self.every_s
        if now - self._last < interval and done < 1.0:
            return
        self._last = now
        elapsed = now - self._start
        remaining = (f"{elapsed * (1 - done) / done:6.1f} s" if done > 0 and elapsed > 0
                     else "     ? s")
        text = (f"t = {t:6.3f} / {t_end:g} h  {100 * done:5.1f} %  "
                f"elapsed {elapsed:6.1f} s  remaining {remaining}")
        n = int(round(self.width * done))
        bar = f"[{'#' * n}{'.' * (self.width - n)}] " if self.tty else ""
        self.write_status(bar + text, finished=done >= 1.0)
