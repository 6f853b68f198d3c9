"""Progress reporting for long reproduction runs (stderr, throttled)."""
from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO


class Progress:
    """Prints ``label: 45%`` on stderr for runs that take more than ``after`` s.

    ``task(label, total)`` returns a callback taking the current value (e.g.
    simulated time); ``done()`` closes the line with the elapsed time.
    """

    def __init__(self, stream: TextIO = sys.stderr, after: float = 1.0, every: float = 0.25) -> None:
        self.stream, self.after, self.every = stream, after, every
        self._label, self._total, self._t0, self._last, self._shown = "", 1.0, 0.0, 0.0, False

    def task(self, label: str, total: float) -> Callable[[float], None]:
        self._label, self._total = label, total
        self._t0 = self._last = time.monotonic()
        self._shown = False
        return self.update

    def update(self, value: float) -> None:
        now = time.monotonic()
        if now - self._t0 < self.after or now - self._last < self.every:
            return
        self._last, self._shown = now, True
        pct = 100.0 * min(1.0, value / self._total) if self._total else 100.0
        self.stream.write(f"\r  {self._label}: {pct:5.1f}%  ({now - self._t0:.1f} s)")
        self.stream.flush()

    def done(self) -> float:
        elapsed = time.monotonic() - self._t0
        if self._shown:
            self.stream.write(f"\r  {self._label}: done in {elapsed:.1f} s        \n")
            self.stream.flush()
        return elapsed


def silent(_: float) -> None:
    """A progress callback that does nothing."""
