"""Progress reporters handed to ``solve``; the library itself only logs."""

from __future__ import annotations

import sys
import time

__all__ = ["NoProgress", "TextProgress"]


class NoProgress:
    """The silent default."""

    def update(self, t: float, t_end: float) -> None:
        pass

    def close(self) -> None:
        pass


class TextProgress:
    """Progress over simulated time with elapsed and remaining wall time.

    On a terminal one line is redrawn as a bar; otherwise a plain line is written at most
    every ``every_s`` seconds of wall time.

    Parameters
    ----------
    stream : file, default sys.stderr
    every_s : float
        Minimum wall time between plain lines (s), default 5.
    """

    def __init__(self, stream=None, every_s: float = 5.0, width: int = 30):
        self.stream = stream if stream is not None else sys.stderr
        self.every_s = every_s
        self.width = width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._start = None
        self._last = -float("inf")

    def update(self, t: float, t_end: float) -> None:
        now = time.perf_counter()
        if self._start is None:
            self._start = now
        done = t / t_end if t_end > 0 else 1.0
        if not self.tty and now - self._last < self.every_s and done < 1.0:
            return
        self._last = now
        elapsed = now - self._start
        eta = elapsed * (1 - done) / done if done > 0 else float("nan")
        text = (f"t = {t:6.3f} / {t_end:g} h  {100 * done:5.1f} %  "
                f"elapsed {elapsed:6.1f} s  remaining {eta:6.1f} s")
        if self.tty:
            n = int(round(self.width * done))
            self.stream.write(f"\r[{'#' * n}{'.' * (self.width - n)}] {text}")
            if done >= 1.0:
                self.stream.write("\n")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        pass
