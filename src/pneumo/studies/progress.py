"""Progress of a study: a bar redrawn in place on a terminal, a few plain lines otherwise.

On a terminal the line shows runs done, runs per second and the time left,
redrawn at most ten times a second.  When the stream is not a terminal (a
pipe, a log file) a plain line is written at every tenth of the runs, so logs
stay short and readable.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


def _clock(seconds: float) -> str:
    """``h:mm:ss`` or ``m:ss``.

    >>> _clock(75), _clock(3725)
    ('1:15', '1:02:05')
    """
    s = max(0, round(seconds))
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """Counts finished runs and reports them on ``stream`` (standard error by default).

    Parameters
    ----------
    total : int
        Runs in the study.
    done : int
        Runs already done (from a journal) when it starts.
    stream : file, optional
        Where to write; default ``sys.stderr``.
    enabled : bool
        False writes nothing.
    tty : bool, optional
        Draw the bar (True) or write plain lines (False); default: whether
        ``stream`` is a terminal.
    """

    WIDTH = 24

    def __init__(self, total: int, done: int = 0, stream: TextIO | None = None,
                 enabled: bool = True, tty: bool | None = None):
        self.total = total
        self.done = done
        self.failed = 0
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled and total > 0
        self.tty = bool(self.stream.isatty()) if tty is None else tty
        self._start_done = done
        self._t0 = time.monotonic()
        self._last_draw = 0.0
        self._next_line = done + max(1, total // 10)

    def _text(self) -> str:
        elapsed = time.monotonic() - self._t0
        ran = self.done - self._start_done
        rate = ran / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        eta = _clock(left) if left == left else "?"
        failed = f", {self.failed} failed" if self.failed else ""
        return (f"{self.done}/{self.total} runs{failed}, {rate:.0f} runs/s, "
                f"{eta} left")

    def update(self, n: int, failed: int = 0) -> None:
        """Count ``n`` more finished runs, ``failed`` of them with an error."""
        self.done += n
        self.failed += failed
        if not self.enabled:
            return
        now = time.monotonic()
        if self.tty:
            if now - self._last_draw >= 0.1 or self.done >= self.total:
                self._last_draw = now
                filled = int(self.WIDTH * self.done / self.total)
                bar = "#" * filled + "-" * (self.WIDTH - filled)
                self.stream.write(f"\r[{bar}] {self._text()}\x1b[K")
                self.stream.flush()
        elif self.done >= self._next_line or self.done >= self.total:
            while self._next_line <= self.done:
                self._next_line += max(1, self.total // 10)
            self.stream.write(f"sweep: {self._text()}\n")
            self.stream.flush()

    def close(self) -> None:
        """End the bar's line on a terminal."""
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()
