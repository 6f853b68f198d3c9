"""Table 2 metrics on synthetic signals with known answers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ptsmc_core import metrics as m


@pytest.fixture
def t():
    return np.round(np.arange(0, 50001) * 1e-4, 12)  # 0 ... 5 s at 1e-4


def test_definitions_cover_all_metrics():
    assert set(m.DEFINITIONS) == {"ts", "e_ss", "tau_max", "iae", "eci"}
    assert all(isinstance(v, str) and len(v) > 30 for v in m.DEFINITIONS.values())


def test_settling_time_exponential(t):
    e = np.exp(-5.0 * t)  # |e| < 1e-3 after ln(1000)/5 = 1.3816 s
    ts = m.settling_time(t, e)
    assert ts == pytest.approx(math.log(1000.0) / 5.0, abs=1.01e-4)
    assert t[t >= ts][0] == ts  # a sample time


def test_settling_time_last_excursion_counts(t):
    e = np.zeros_like(t)
    e[:100] = 1.0
    e[20000] = -2e-3  # a late excursion at t = 2 s resets the settling time
    assert m.settling_time(t, e) == pytest.approx(2.0001)
    assert m.settling_time(t, np.zeros_like(t)) == 0.0
    assert m.settling_time(t, np.ones_like(t)) == math.inf
    e2 = np.column_stack([np.exp(-2 * t), np.exp(-4 * t)])
    np.testing.assert_allclose(m.settling_time(t, e2), [math.log(1000) / 2, math.log(1000) / 4], atol=1.01e-4)


def test_steady_state_window(t):
    mask = m.steady_state_mask(t, 1.0)
    assert mask.sum() == 10001 and t[mask][0] == pytest.approx(4.0)
    short = t[:3001]  # a 0.3 s run: the window is the whole run
    assert m.steady_state_mask(short, 1.0).all()


def test_e_ss_and_iae(t):
    e = np.where(t < 4.0, 1.0, 0.0) + 1e-6 * np.sin(2 * np.pi * 10 * t) * (t >= 4.0)
    assert m.steady_state_error(t, e) == pytest.approx(1e-6, rel=1e-6)
    # constant |e| = c on the 10001 window samples: IAE = 10001 c
    c = np.full_like(t, 3e-7)
    c[:100] = 5.0
    assert m.iae(t, c) == pytest.approx(10001 * 3e-7)
    assert m.steady_state_error(t, -c) == pytest.approx(3e-7)


def test_tau_max_and_eci(t):
    tau = np.column_stack([10.0 * np.sin(2 * np.pi * t), np.full_like(t, -2.0)])
    np.testing.assert_allclose(m.tau_max(tau), [10.0, 2.0], rtol=1e-9)
    # sum of 100 sin^2 over 5 whole periods at 10000 samples/period = 50 * 25000 (+ end sample 0)
    np.testing.assert_allclose(m.eci(tau), [100.0 * 25000.0, 4.0 * t.size], rtol=1e-9)
    assert m.eci(np.array([3.0, 4.0])) == 25.0


def test_metrics_from_arrays_and_run(t):
    e = np.column_stack([np.exp(-5 * t), np.ones_like(t)])
    tau = np.column_stack([np.ones_like(t), 2 * np.ones_like(t)])
    rows = m.metrics_from_arrays(t, e, tau)
    assert len(rows) == 2 and set(rows[0]) == {"ts", "e_ss", "tau_max", "iae", "eci"}
    assert rows[1]["ts"] is None
    assert rows[1]["e_ss"] == 1.0 and rows[1]["iae"] == 10001.0 and rows[1]["eci"] == 4.0 * t.size

    class Run:
        pass

    run = Run()
    run.t, run.e, run.tau = t, e, tau
    assert m.joint_metrics(run) == rows
    settings = m.metric_settings(t)
    assert settings["n_ss_samples"] == 10001 and settings["dt_sample"] == pytest.approx(1e-4)
