"""Loop-timing statistics over a sliding window, as ros2_control reports for its update loop.

Each control cycle records its wall time, how long its own work took, its overruns (how far the node
fell behind: the sim's step on a stale command counts 1, the controller's states skipped at one
wake-up count each) and whether its command hit the effort limit. :meth:`LoopStats.summary`
reduces the cycles of the last ``window`` seconds to percentiles and shares for ``/diagnostics``.
Recording is a few stores into preallocated arrays (no allocation per cycle); the reduction runs
at the diagnostics rate.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

#: Cycles kept: 2 s at 2 kHz (the window is cut from these by wall time).
CAPACITY = 4096


@dataclass(frozen=True)
class LoopSummary:
    """The last window: cycles, update period and compute time percentiles [s], shares."""

    cycles: int
    window: float
    period_p50: float
    period_p99: float
    period_max: float
    compute_p50: float
    compute_p99: float
    overruns: int
    clamped: int
    skipping: bool = False  #: overruns are skipped inputs, not cycles (the controller)

    @property
    def rate(self) -> float:
        """Cycles per second of wall time."""
        return self.cycles / self.window if self.window > 0.0 else 0.0

    @property
    def overrun_share(self) -> float:
        """Overrun cycles per cycle; for a skipping node, skipped inputs per input received."""
        total = self.cycles + self.overruns if self.skipping else self.cycles
        return self.overruns / total if total else 0.0

    @property
    def clamp_share(self) -> float:
        return self.clamped / self.cycles if self.cycles else 0.0

    def values(self) -> dict[str, float | int]:
        """The /diagnostics keys (periods in ms, compute times in us)."""
        return {
            "window [s]": self.window, "cycles in window": self.cycles, "rate [1/s]": self.rate,
            "period p50 [ms]": 1e3 * self.period_p50, "period p99 [ms]": 1e3 * self.period_p99,
            "period max [ms]": 1e3 * self.period_max,
            "compute p50 [us]": 1e6 * self.compute_p50, "compute p99 [us]": 1e6 * self.compute_p99,
            "overruns in window": self.overruns, "overrun share": self.overrun_share,
            "clamped in window": self.clamped, "clamp share": self.clamp_share,
        }


class LoopStats:
    """Per-cycle records in a ring buffer; ``summary()`` over the last ``window`` seconds."""

    def __init__(self, window: float = 1.0, capacity: int = CAPACITY, skipping: bool = False) -> None:
        self.window = float(window)
        self.skipping = skipping
        self._wall = np.full(capacity, -np.inf)
        self._period = np.zeros(capacity)
        self._compute = np.zeros(capacity)
        self._overrun = np.zeros(capacity, dtype=np.int64)
        self._clamped = np.zeros(capacity, dtype=bool)
        self._i = 0
        self._last = None  # wall time of the previous cycle

    def record(self, start: float, end: float, overruns: int = 0, clamped: bool = False) -> None:
        """One cycle that began at ``start`` and finished its work at ``end`` (``time.monotonic()``),
        with its ``overruns`` (0 or 1 for the sim; the states skipped for the controller)."""
        i = self._i
        self._wall[i] = start
        self._period[i] = start - self._last if self._last is not None else np.nan
        self._compute[i] = end - start
        self._overrun[i] = overruns
        self._clamped[i] = clamped
        self._last = start
        self._i = (i + 1) % self._wall.size

    def reset_period(self) -> None:
        """Forget the previous cycle's time (after a pause: the gap is not an update period)."""
        self._last = None

    def summary(self, now: float | None = None) -> LoopSummary:
        now = time.monotonic() if now is None else now
        recent = self._wall > now - self.window
        n = int(recent.sum())
        if n == 0:
            return LoopSummary(0, self.window, *(np.nan,) * 5, 0, 0, self.skipping)
        periods = self._period[recent]
        periods = periods[np.isfinite(periods)]
        compute = self._compute[recent]
        p50, p99, pmax = (np.percentile(periods, 50), np.percentile(periods, 99), periods.max()) \
            if periods.size else (np.nan, np.nan, np.nan)
        return LoopSummary(n, self.window, float(p50), float(p99), float(pmax),
                           float(np.percentile(compute, 50)), float(np.percentile(compute, 99)),
                           int(self._overrun[recent].sum()), int(self._clamped[recent].sum()), self.skipping)


class LatencyStats:
    """The command latency of the sim: from a state's first publication to the arrival of the
    command that answers it, over the last ``window`` seconds (a ring buffer, as :class:`LoopStats`)."""

    def __init__(self, window: float = 1.0, capacity: int = CAPACITY) -> None:
        self.window = float(window)
        self._wall = np.full(capacity, -np.inf)
        self._latency = np.zeros(capacity)
        self._i = 0

    def record(self, arrived: float, latency: float) -> None:
        i = self._i
        self._wall[i] = arrived
        self._latency[i] = latency
        self._i = (i + 1) % self._wall.size

    def values(self, now: float | None = None) -> dict[str, float | int]:
        """The /diagnostics keys (in ms; NaN with no answered state in the window)."""
        now = time.monotonic() if now is None else now
        latency = self._latency[self._wall > now - self.window]
        p50, p99, pmax = (np.percentile(latency, 50), np.percentile(latency, 99), latency.max()) \
            if latency.size else (np.nan, np.nan, np.nan)
        return {"command latency p50 [ms]": 1e3 * float(p50), "command latency p99 [ms]": 1e3 * float(p99),
                "command latency max [ms]": 1e3 * float(pmax)}
