"""One progress protocol for every long operation; the library itself only logs.

A reporter has ``update(done, total, **info)`` and ``close()``. ``done`` and ``total`` are in
the operation's own unit: a solve reports simulated hours ``(t, t_end)``, a sweep points, a
fit solves (``total`` may be an estimate), the validation rows. ``info`` holds optional
extras, all keywords: ``unit`` ("h", "points", "solves", "rows"), ``failed`` (how many gave
no answer), ``stage`` (what is being done), ``cost``. ``close()`` is called once at the end,
whether the operation finished or failed, and must be safe to call twice.

:func:`as_progress` is what every entry point calls on its ``progress=`` argument: None
becomes the silent :class:`NoProgress`, a reporter whose ``update`` takes no keywords (the
older ``update(t, t_end)``) is handed ``done`` and ``total`` only, and anything without a
callable ``update`` is refused with a ``ValueError`` naming ``progress``.
:class:`TextProgress` renders any operation on a stream, plain lines when the stream is not
a terminal (a log file gets one line per report, never carriage returns).

Why not tqdm or rich: neither is installed or a dependency, and what is needed here is one
status line redrawn on a terminal and plain lines otherwise, which :class:`StatusLine` does in
40 lines; the libraries would add a dependency for bars this package does not draw.
"""

from __future__ import annotations

import inspect
import sys
import time
from typing import Protocol, runtime_checkable

__all__ = ["Progress", "NoProgress", "TextProgress", "StatusLine", "as_progress"]


@runtime_checkable
class Progress(Protocol):
    """A progress reporter: ``update(done, total, **info)`` and ``close()``.

    See the module docstring for the units of ``done``/``total`` and the keys of ``info``.
    """

    def update(self, done: float, total: float, **info) -> None: ...

    def close(self) -> None: ...


def as_progress(progress, **defaults) -> Progress:
    """``progress`` as a :class:`Progress`.

    Parameters
    ----------
    progress : Progress, object with ``update``, or None
        None is :class:`NoProgress`. An object with ``update`` and no ``close`` gets a
        ``close`` that does nothing; an ``update`` that takes no ``**info`` is called with
        ``(done, total)`` only.
    **defaults
        ``info`` added to every update that does not give it (e.g. ``unit="h"``).

    Raises
    ------
    ValueError
        ``progress`` has no callable ``update``.
    """
    if progress is None:
        return NoProgress()
    update = getattr(progress, "update", None)
    if not callable(update):
        raise ValueError("progress must be None or an object with update(done, total, "
                         f"**info) (and optionally close()), got {type(progress).__name__}")
    takes_info = _takes_keywords(update)
    if takes_info and not defaults and callable(getattr(progress, "close", None)):
        return progress
    return _Adapted(progress, takes_info, defaults)


def _takes_keywords(fn) -> bool:
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.kind is p.VAR_KEYWORD for p in params)


class _Adapted:
    """A reporter seen through the protocol: extras merged in or dropped, ``close`` added."""

    def __init__(self, inner, takes_info: bool, defaults: dict):
        self.inner, self.takes_info, self.defaults = inner, takes_info, defaults

    def update(self, done: float, total: float, **info) -> None:
        if self.takes_info:
            self.inner.update(done, total, **{**self.defaults, **info})
        else:
            self.inner.update(done, total)

    def close(self) -> None:
        close = getattr(self.inner, "close", None)
        if callable(close):
            close()


class NoProgress:
    """The silent default."""

    def update(self, done: float, total: float, **info) -> None:
        pass

    def close(self) -> None:
        pass


class StatusLine:
    """One status line on a stream: redrawn in place on a terminal, appended otherwise.

    The writer of :class:`TextProgress`; :meth:`close` ends a line left open by an
    unfinished (failed or interrupted) operation and is safe to call twice.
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
    """Progress of any operation with elapsed and remaining wall time.

    On a terminal one line is redrawn (with a bar, at most every ``redraw_s``); otherwise a
    plain line is written at the start, at most every ``every_s`` seconds of wall time, and
    at the end. Simulated time reads ``t = 1.250 / 5 h``; other units
    ``points: 3/10 done, 1 failed, 7 remaining``.

    Parameters
    ----------
    stream : file, default sys.stderr
    every_s : float
        Minimum wall time between plain lines (s), default 5.
    width : int
        Bar width (characters) on a terminal.
    redraw_s : float
        Minimum wall time between redraws on a terminal (s), default 0.1.
    unit : str
        The unit when an update does not name one: "h" (default, a solve) or e.g. "points".
    """

    def __init__(self, stream=None, every_s: float = 5.0, width: int = 30,
                 redraw_s: float = 0.1, unit: str = "h"):
        super().__init__(stream)
        self.every_s = every_s
        self.width = width
        self.redraw_s = redraw_s
        self.unit = unit
        self._start = None
        self._last = -float("inf")

    def update(self, done: float, total: float, **info) -> None:
        now = time.perf_counter()
        if self._start is None:
            self._start = now
        share = min(done / total, 1.0) if total > 0 else 1.0
        interval = self.redraw_s if self.tty else self.every_s
        if now - self._last < interval and share < 1.0:
            return
        self._last = now
        elapsed = now - self._start
        remaining = (f"{elapsed * (1 - share) / share:.1f} s" if share > 0 and elapsed > 0
                     else "? s")
        unit = info.get("unit", self.unit)
        if unit == "h":
            text = (f"t = {done:6.3f} / {total:g} h  {100 * share:5.1f} %  "
                    f"elapsed {elapsed:6.1f} s  remaining {remaining:>8}")
        else:
            failed = info.get("failed")
            text = (f"{unit}: {done:g}/{total:g} done, "
                    + (f"{failed} failed, " if failed is not None else "")
                    + f"{max(total - done, 0):g} remaining; elapsed {elapsed:.1f} s, "
                    f"ETA {remaining}")
        if info.get("stage"):
            text += f"  ({info['stage']})"
        n = int(round(self.width * share))
        bar = f"[{'#' * n}{'.' * (self.width - n)}] " if self.tty and unit == "h" else ""
        self.write_status(bar + text, finished=share >= 1.0)
