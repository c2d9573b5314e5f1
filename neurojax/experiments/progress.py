"""Progress of long commands on stderr: done/total, rate and ETA.

On a terminal one line is redrawn in place (at most every `redraw_s`); elsewhere (logs, CI, pipes)
a plain line is printed at the start, every `every_s` seconds and at the end, so logs stay short.
"""
from __future__ import annotations

import math
import sys
import time
from typing import TextIO


def duration(seconds: float) -> str:
    """m:ss or h:mm:ss; "?" for an unknown (non-finite) duration."""
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    h, m, s = s // 3600, s // 60 % 60, s % 60
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


def line(label: str, done: int, total: int, unit: str, elapsed_s: float, rate: float | None = None) -> str:
    """`label: done/total unit (pct) | rate unit/s | elapsed | ETA`; the rate defaults to done / elapsed."""
    pct = 100.0 * done / total if total else 100.0
    if rate is None:
        rate = done / elapsed_s if elapsed_s > 0 and done > 0 else math.nan
    eta = 0.0 if done >= total else (total - done) / rate if rate > 0 else math.nan
    rate_txt = f"{rate:.3g}" if math.isfinite(rate) else "?"
    return (f"{label}: " if label else "") + (f"{done}/{total} {unit} ({pct:.0f}%) | {rate_txt} {unit}/s | "
                                               f"elapsed {duration(elapsed_s)} | ETA {duration(eta)}")


class Progress:
    """A progress line for `total` items of `unit`; use as a context manager and call `update` or `set`.

    The first update's time includes JIT compilation, so the rate counts only the items done after
    it, and rate and ETA show "?" until a second update.
    """

    def __init__(self, total: int, unit: str, label: str, stream: TextIO | None = None,
                 every_s: float = 5.0, redraw_s: float = 0.1) -> None:
        self.total, self.unit, self.label = int(total), unit, label
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every_s = redraw_s if self.tty else every_s
        self.done = 0
        self.t0 = time.monotonic()
        self._shown = -math.inf
        self._open = False
        self._first: tuple[float, int] | None = None

    def __enter__(self) -> Progress:
        self._show(force=True)
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def update(self, n: int = 1) -> None:
        """Count `n` more items done."""
        self.set(self.done + n)

    def set(self, done: int) -> None:
        """Set the count of items done."""
        before, self.done = self.done, min(int(done), self.total)
        if self._first is None:
            self._first = (time.monotonic(), self.done)
        self._show(force=before < self.total <= self.done)

    def rate(self, now: float) -> float:
        """Items per second since the first update (the one that compiled); unknown before the second
        unless all are done."""
        if self._first is not None and self.done > self._first[1] and now > self._first[0]:
            return (self.done - self._first[1]) / (now - self._first[0])
        finished = self.done >= self.total and now > self.t0
        return self.done / (now - self.t0) if finished else math.nan

    def print(self, text: str) -> None:
        """Print a line of log above the progress line (a terminal's line is cleared, then redrawn)."""
        if self.tty and self._open:
            self.stream.write("\r\x1b[K")
            self._open = False
        self.stream.write(text + "\n")
        self.stream.flush()
        if self.tty:
            self._show(force=True)

    def close(self) -> None:
        """End the line (a terminal gets its newline; an unfinished count is shown as it stands)."""
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False

    def _show(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._shown < self.every_s:
            return
        self._shown = now
        text = line(self.label, self.done, self.total, self.unit, now - self.t0, self.rate(now))
        if self.tty:
            self.stream.write(f"\r{text}\x1b[K")
            self._open = True
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
