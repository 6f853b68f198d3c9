"""Joint-limit events of the plant on ``/diagnostics``: position-limit contacts and velocity limits.

The stepper counts, per joint, the RK4 sub-steps clamped at a position limit and the sub-steps
over a velocity limit (:mod:`ptsmc_core.sim.physics`). After each control period
:meth:`LimitMonitor.after_step` compares the totals with the last ones (two integers: nothing
else happens per step while no limit is touched) and files the per-joint increments in buckets
of :data:`BUCKET` s of wall time; :meth:`LimitMonitor.status` reduces the last
``diagnostics_window`` at the diagnostics rate.

Level: WARN while a joint is at a position limit (clamped during the last period, or resting
exactly on the limit), and while a velocity limit was exceeded in the window (``velocity_limits:
report``; with ``enforce`` the joint was held at the limit); otherwise this adds nothing.
"""
from __future__ import annotations

import time
from collections import deque

import numpy as np

from ptsmc_core.sim.physics import F_LIMITS, H_POSITION, H_VELOCITY
from ptsmc_core.sim.plant import PlantStepper

BUCKET = 0.1  #: [s] of wall time per bucket
MAX_BUCKETS = 700  #: 60 s windows and a little more


class LimitMonitor:
    """Limit events of ``stepper`` per joint, over a sliding wall-time window."""

    def __init__(self, stepper: PlantStepper, joint_names: list[str], window: float) -> None:
        self.stepper = stepper
        self.names = list(joint_names)
        self.window = window
        n = len(self.names)
        self._hits = stepper.tables.hits
        self._last = self._hits.copy()
        self._buckets: deque[tuple[float, np.ndarray, np.ndarray]] = deque(maxlen=MAX_BUCKETS)
        self._in_contact = np.zeros(n, dtype=bool)  # clamped during the last period, per joint
        self._contact = False  # any of them
        self.lower, self.upper = stepper.tables.lower, stepper.tables.upper
        self.stops = bool(stepper.tables.flags[F_LIMITS])

    def after_step(self) -> None:
        """File the events of the period just integrated."""
        hits, last, n = self._hits, self._last, len(self.names)
        if hits[H_POSITION, n] == last[H_POSITION, n] and hits[H_VELOCITY, n] == last[H_VELOCITY, n]:
            if self._contact:
                self._in_contact[:] = False
                self._contact = False
            return
        diff = hits - last
        last[:] = hits
        self._in_contact = diff[H_POSITION, :n] > 0
        self._contact = bool(self._in_contact.any())
        now = time.monotonic()
        steps = (diff > 0).astype(np.int64)  # this period touched a limit, per joint (last column: any)
        if self._buckets and now - self._buckets[-1][0] < BUCKET:
            _, subs, periods = self._buckets[-1]
            subs += diff
            periods += steps
        else:
            self._buckets.append((now, diff, steps))

    def reset_counts(self) -> None:
        """``~/reset``: the window starts afresh (the totals since start are kept)."""
        self._buckets.clear()
        self._in_contact[:] = False
        self._contact = False

    def _window(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.names) + 1
        subs, periods = np.zeros((2, n), dtype=np.int64), np.zeros((2, n), dtype=np.int64)
        for t, s, p in self._buckets:
            if now - t <= self.window:
                subs += s
                periods += p
        return subs, periods

    def status(self, now: float) -> tuple[str | None, dict[str, object]]:
        """(a WARN message or None, the /diagnostics keys)."""
        q = self.stepper.state.q
        at = self._in_contact | (q <= self.lower) | (q >= self.upper) if self.stops else self._in_contact
        n = len(self.names)
        subs, periods = self._window(now)
        over = subs[H_VELOCITY, :n] > 0
        total = self._hits[:, n]
        values = {
            "joints at a position limit": ", ".join(
                f"{name} ({'lower' if q[i] <= self.lower[i] else 'upper'})"
                for i, name in enumerate(self.names) if at[i]),
            "position-limit steps in window": int(periods[H_POSITION, n]),
            "position-limit sub-steps in window": int(subs[H_POSITION, n]),
            "position-limit sub-steps since start": int(total[H_POSITION]),
            "joints over a velocity limit in window": ", ".join(j for i, j in enumerate(self.names) if over[i]),
            "velocity-limit steps in window": int(periods[H_VELOCITY, n]),
            "velocity-limit sub-steps since start": int(total[H_VELOCITY]),
        }
        message = None
        if at.any():
            message = f"at a position limit: {values['joints at a position limit']}"
        if over.any():
            enforced = self.stepper.physics.velocity_limits == "enforce"
            text = (f"{'held at' if enforced else 'over'} the velocity limit in the window: "
                    f"{values['joints over a velocity limit in window']}")
            message = text if message is None else f"{message}; {text}"
        return message, values
