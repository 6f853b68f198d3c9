"""Loop-timing statistics over a sliding window (the nodes' /diagnostics)."""
from __future__ import annotations

import numpy as np
import pytest

from ptsmc_ros.runtime.loop_stats import LoopStats


def test_percentiles_and_shares_over_the_window() -> None:
    stats = LoopStats(window=1.0)
    t = 100.0
    for k in range(2000):  # 2 s at 1 kHz; compute 50 us, every 50th cycle 400 us and an overrun
        slow = k % 50 == 0
        stats.record(t, t + (4e-4 if slow else 5e-5), overruns=slow, clamped=k % 4 == 0)
        t += 1e-3
    s = stats.summary(now=t - 5e-4)  # half a period after the last cycle's window edge
    assert s.cycles == 1000  # the last second only
    assert s.period_p50 == pytest.approx(1e-3) and s.period_max == pytest.approx(1e-3)
    assert s.compute_p50 == pytest.approx(5e-5, rel=1e-6) and s.compute_p99 == pytest.approx(4e-4, rel=1e-6)
    assert (s.overruns, s.clamped) == (20, 250) and s.overrun_share == 0.02 and s.clamp_share == 0.25
    values = s.values()
    assert values["period p50 [ms]"] == pytest.approx(1.0) and values["rate [1/s]"] == pytest.approx(1000.0)


def test_a_pause_is_not_an_update_period() -> None:
    stats = LoopStats(window=10.0)
    stats.record(0.0, 0.001)
    stats.record(0.001, 0.002)
    stats.reset_period()
    stats.record(5.0, 5.001)
    stats.record(5.001, 5.002)
    assert stats.summary(now=5.01).period_max == pytest.approx(0.001)
    empty = LoopStats().summary(now=1e6)
    assert empty.cycles == 0 and np.isnan(empty.period_p50) and empty.overrun_share == 0.0


def test_skipped_inputs_count_each_against_the_inputs_received() -> None:
    """The controller's overruns are states it skipped: 3 cycles that each found 4 queued states
    controlled 3 and skipped 9 of 12 received, a share of 0.75 (not 3 overrun cycles of 3)."""
    stats = LoopStats(window=1.0, skipping=True)
    for k in range(3):
        stats.record(0.1 * k, 0.1 * k + 1e-4, overruns=3)
    s = stats.summary(now=0.3)
    assert (s.cycles, s.overruns) == (3, 9) and s.overrun_share == 0.75
    per_cycle = LoopStats(window=1.0)
    for k in range(4):
        per_cycle.record(0.1 * k, 0.1 * k + 1e-4, overruns=k % 2)
    assert per_cycle.summary(now=0.4).overrun_share == 0.5
