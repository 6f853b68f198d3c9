"""Reference trajectories and disturbance profiles."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ptsmc_core.disturbances import (
    DISTURBANCE_KINDS,
    Noise,
    Ramp,
    Sine,
    Step,
    Sum,
    Window,
    Zero,
    example3_disturbance,
    example5_disturbance,
    example6_disturbance,
    make_disturbance,
)
from ptsmc_core.references import (
    CallableReference,
    ExponentialReference,
    HoldReference,
    SampledReference,
    SinusoidReference,
    make_reference,
)

TIMES = (0.0, 0.37, 1.0, 2.5)


def central(ref, t, h=1e-5):
    """(dq, ddq) of ref(t).q by central differences, and dq' from ref(t).dq."""
    qp, qm, q0 = ref(t + h).q, ref(t - h).q, ref(t).q
    return (qp - qm) / (2 * h), (ref(t + h).dq - ref(t - h).dq) / (2 * h), (qp - 2 * q0 + qm) / h**2


@pytest.mark.parametrize("ref", [ExponentialReference(), SinusoidReference(), make_reference("sine", amplitude=2.0,
                                 omega=(1.0, 3.0), phase=0.3, offset=(0.1, -0.2))], ids=["exp", "sine", "sine2"])
def test_analytic_derivatives_match_finite_differences(ref):
    for t in TIMES:
        r = ref(t)
        dq_fd, ddq_fd, _ = central(ref, t)
        np.testing.assert_allclose(r.dq, dq_fd, atol=1e-8)
        np.testing.assert_allclose(r.ddq, ddq_fd, atol=1e-7)


def test_paper_exponential_values():
    for t in TIMES:
        r = make_reference("paper_exponential")(t)
        e1, e4 = math.exp(-t), math.exp(-4 * t)
        np.testing.assert_allclose(r.q, [1.25 - 7 / 5 * e1 + 7 / 20 * e4, 1.25 + e1 - 1 / 4 * e4], rtol=1e-15)
        np.testing.assert_allclose(r.dq, [7 / 5 * e1 - 7 / 5 * e4, -e1 + e4], atol=1e-15)
        np.testing.assert_allclose(r.ddq, [-7 / 5 * e1 + 28 / 5 * e4, e1 - 4 * e4], atol=1e-15)
    r0 = ExponentialReference()(0.0)
    np.testing.assert_allclose(r0.q, [0.2, 2.0])
    np.testing.assert_allclose(r0.dq, [0.0, 0.0], atol=1e-15)
    with pytest.raises(ValueError, match="coeffs has shape"):
        ExponentialReference(offset=(1.0, 2.0, 3.0))


def test_example6_sine_values():
    ref = make_reference("sine")
    for t in TIMES:
        np.testing.assert_allclose(ref(t).q, [1.4 * math.sin(2 * t), 1.4 * math.cos(2 * t), math.sin(2 * t)],
                                   atol=1e-15)
    with pytest.raises(ValueError, match="incompatible lengths"):
        SinusoidReference(amplitude=(1.0, 2.0), phase=(0.0, 0.0, 0.0))


def test_hold_and_make_reference_errors():
    r = make_reference("hold", q=(0.5, -1.0))(3.0)
    np.testing.assert_array_equal(r.q, [0.5, -1.0])
    np.testing.assert_array_equal(r.dq, [0.0, 0.0])
    np.testing.assert_array_equal(HoldReference(2.0)(0.0).ddq, [0.0])
    with pytest.raises(ValueError, match="must be one of paper_exponential, sine, hold"):
        make_reference("spline")


def test_callable_reference_numeric_and_given_derivatives():
    fn = lambda t: np.array([math.sin(3 * t), t**3])
    ref = CallableReference(fn)
    for t in (0.0, 0.4, 7.0):
        r = ref(t)
        np.testing.assert_allclose(r.dq, [3 * math.cos(3 * t), 3 * t**2], rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(r.ddq, [-9 * math.sin(3 * t), 6 * t], rtol=1e-5, atol=1e-5)
    exact = CallableReference(fn, lambda t: [1.0, 2.0], lambda t: [3.0, 4.0])(0.5)
    np.testing.assert_array_equal(exact.dq, [1.0, 2.0])
    np.testing.assert_array_equal(exact.ddq, [3.0, 4.0])


def test_sampled_reference_spline():
    t = np.linspace(0.0, 2.0, 21)
    q = np.column_stack((np.sin(t), t**2))
    ref = SampledReference(t, q)
    for k in (0, 7, 20):
        np.testing.assert_allclose(ref(t[k]).q, q[k], atol=1e-14)
    np.testing.assert_allclose(ref(0.0).dq, [0.0, 0.0], atol=1e-14)  # clamped ends
    for tt in (0.33, 1.51):
        dq_fd, ddq_fd, _ = central(ref, tt, h=1e-6)
        np.testing.assert_allclose(ref(tt).dq, dq_fd, atol=1e-7)
        np.testing.assert_allclose(ref(tt).ddq, ddq_fd, atol=1e-5)
    before, after = ref(-1.0), ref(5.0)  # held at the ends
    np.testing.assert_array_equal(before.q, q[0])
    np.testing.assert_array_equal(after.q, q[-1])
    np.testing.assert_array_equal(after.dq, [0.0, 0.0])
    np.testing.assert_allclose(ref(0.5).q, [math.sin(0.5), 0.25], atol=2e-3)
    assert SampledReference([0.0, 1.0, 2.0], [0.0, 1.0, 0.5])(0.5).q.shape == (1,)


def test_sampled_reference_hermite_is_exact_on_polynomials():
    t = np.array([0.0, 0.7, 1.5, 3.0])
    cubic = SampledReference(t, np.column_stack((t**3, -t)), np.column_stack((3 * t**2, -np.ones(4))))
    quintic = SampledReference(t, t**5, 5 * t**4, 20 * t**3)
    for tt in (0.2, 1.1, 2.9):
        r = cubic(tt)
        np.testing.assert_allclose(r.q, [tt**3, -tt], rtol=1e-12)
        np.testing.assert_allclose(r.ddq, [6 * tt, 0.0], atol=1e-10)
        r = quintic(tt)
        np.testing.assert_allclose([r.q[0], r.dq[0], r.ddq[0]], [tt**5, 5 * tt**4, 20 * tt**3], rtol=1e-10)


@pytest.mark.parametrize("args, match", [
    (([0.0, 1.0, 1.0], [0.0, 1.0, 2.0]), "strictly increasing"),
    (([0.0, 2.0, 1.0], [0.0, 1.0, 2.0]), "strictly increasing"),
    (([0.0, np.nan], [0.0, 1.0]), "finite"),
    (([0.0], [0.0]), "at least 2 times"),
    (([[0.0, 1.0]], [0.0, 1.0]), "1-D array"),
    (([0.0, 1.0, 2.0], [0.0, 1.0]), r"q has shape \(2,\), must be \(3, n_joints\)"),
    (([0.0, 1.0], [[0.0, 1.0], [1.0, np.inf]]), "q must be finite"),
    (([0.0, 1.0], [[0.0, 1.0], [1.0, 2.0]], [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
     r"dq has shape \(2, 3\), must be \(2, 2\)"),
    (([0.0, 1.0], [0.0, 1.0], None, [0.0, 0.0]), "ddq given without dq"),
])
def test_sampled_reference_validation(args, match):
    with pytest.raises(ValueError, match=match):
        SampledReference(*args)


# ----------------------------------------------------------------------------- disturbances


def test_example3_values():
    d = make_disturbance("example3", 2)
    for t in (0.0, 0.1234, 1.0, 3.7):
        fast = 0.5 * math.sin(200 * math.pi * t)
        want = [2 * math.sin(t) + fast, math.cos(2 * t) + fast]
        np.testing.assert_allclose(d(t), want, atol=1e-12)
    assert example3_disturbance()(0.0).shape == (2,)


def test_example5_values():
    d = example5_disturbance()
    np.testing.assert_allclose(d(0.0), [0.0, 0.0])
    np.testing.assert_allclose(d(0.3), [3.0, 3.0], rtol=1e-15)
    np.testing.assert_allclose(d(0.4999), [4.999, 4.999], rtol=1e-12)
    for t in (0.51, 0.77, 2.0):
        np.testing.assert_allclose(d(t), [5 * math.sin(20 * math.pi * t), 5 * math.cos(20 * math.pi * t)], atol=1e-12)


def test_example6_values():
    d = make_disturbance("example6", 3)
    for t in (0.0, 0.3, 1.9):
        want = [math.sin(10 * t) + 1, 2 * math.cos(10 * t) + 0.5, 2 * math.sin(10 * t) + 1]
        np.testing.assert_allclose(d(t), want, atol=1e-12)
    np.testing.assert_allclose(example6_disturbance()(0.0), [1.0, 2.5, 1.0], atol=1e-15)


def test_noise_is_seeded_and_held():
    a, b, c = (Noise((1.0, 2.0), seed=seed, dt_hold=1e-2) for seed in (7, 7, 8))
    times = [0.0, 0.004, 0.013, -0.02, 0.5, 0.013]
    va = [a(t).copy() for t in times]
    vb = [b(t).copy() for t in reversed(times)][::-1]  # another call order, same values
    for x, y in zip(va, vb):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(va[0], va[1])  # same hold interval
    assert not np.array_equal(va[1], va[2])
    assert not np.array_equal(a(0.3), c(0.3))
    samples = np.array([Noise(0.5, seed=1, dt_hold=1.0, n=3)(float(k)) for k in range(3000)])
    assert samples.shape == (3000, 3)
    assert abs(samples.std() - 0.5) < 0.02 and abs(samples.mean()) < 0.03
    with pytest.raises(ValueError, match="dt_hold"):
        Noise(1.0, dt_hold=0.0)


def test_terms_and_composition():
    np.testing.assert_array_equal(Step(1.0, (2.0, 3.0))(0.999), [0.0, 0.0])
    np.testing.assert_array_equal(Step(1.0, (2.0, 3.0))(1.0), [2.0, 3.0])
    ramp = Ramp(1.0, 3.0, (1.0, -2.0))
    np.testing.assert_array_equal([ramp(0.0)[0], ramp(2.0)[0], ramp(5.0)[0]], [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(ramp(5.0), [2.0, -4.0])
    pulse = Window(Sine(1.0, 0.0, offset=(4.0, 5.0)), 2.0, 0.5)  # like ApplyJointEffort
    np.testing.assert_array_equal(pulse(1.9), [0.0, 0.0])
    np.testing.assert_array_equal(pulse(2.0), [4.0, 5.0])
    np.testing.assert_array_equal(pulse(2.5), [0.0, 0.0])
    total = Zero(2) + Step(0.0, 1.0) + pulse
    assert isinstance(total, Sum) and len(total.terms) == 3
    np.testing.assert_array_equal(total(2.2), [5.0, 6.0])
    np.testing.assert_array_equal(sum([Step(0.0, 1.0), Step(0.0, 2.0)])(1.0), [3.0])
    with pytest.raises(ValueError, match="t1 = 0"):
        Ramp(1.0, 0.0, 1.0)


def test_make_disturbance():
    assert set(DISTURBANCE_KINDS) >= {"none", "example3", "example5", "example6"}
    np.testing.assert_array_equal(make_disturbance("none", 4)(1.0), np.zeros(4))
    sine = make_disturbance("sine", 3, amplitude=2.0, omega=1.0)
    assert sine(0.5).shape == (3,)
    assert make_disturbance("noise", 2, std=0.1, seed=3)(0.0).shape == (2,)
    with pytest.raises(ValueError, match="defined for 2 joints"):
        make_disturbance("example3", 3)
    with pytest.raises(ValueError, match="defined for 3 joints"):
        make_disturbance("example6", 2)
    with pytest.raises(ValueError, match="must be one of none"):
        make_disturbance("gust", 2)
    with pytest.raises(ValueError, match="gives 2 values"):
        make_disturbance("step", 3, t0=0.0, value=(1.0, 2.0))


def test_sine_frequency_is_bounded_and_an_infinite_argument_gives_nan() -> None:
    from ptsmc_core.disturbances import OMEGA_MAX, Sine

    with pytest.raises(ValueError, match=r"^omega = \[1e\+308\] must lie in \[-1e\+07, 1e\+07\] rad/s$"):
        Sine(1.0, 1e308)
    Sine(1.0, -OMEGA_MAX)  # the bound itself is allowed
    values = Sine([1.0, 2.0], [1.0, 3.0], offset=[0.0, 1.0]).values(math.inf)  # math.sin(inf) raises
    assert all(math.isnan(v) for v in values)  # numpy's and the compiled sin give nan; the plant reports it
