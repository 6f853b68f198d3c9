"""Theorem 1's law (eq. 13-15) against the test values of docs/equations.md#test-values and its theory."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from ptsmc_core import EXAMPLE1_PARAMS, EXAMPLE3_PARAMS, PTSMCParams, control_law, eta, surface
from ptsmc_core.control_law import ETA_MAX

EX1 = PTSMCParams(**EXAMPLE1_PARAMS)
EX3 = PTSMCParams(**EXAMPLE3_PARAMS)

# docs/equations.md#test-values: params, x1, x2, k, s_a, s, u (independent implementation)
SPEC_VALUES = [
    (EX1, 1.0, 0.0, 0.0, 168.446148, 12.9786805, -47.511798),
    (EX1, 1.0, -2.0, 0.0, 164.446148, 10.8236558, -18.5363554),
    (EX1, -0.5, 3.0, 0.0, -48.2900635, -3.94910523, -9.51404613),
    (EX1, 0.01, 0.02, 0.0, 0.15894746, 0.418682154, -8.03824127),
    (EX3, 1.2, 0.0, 9.5, 27.1789635, 5.21334475, -33.3953345),
    (EX3, -0.3, 0.5, 12.0, -5.00038673, -1.73615445, 25.3031283),
    (EX3, 0.001, -0.002, 10.0, 0.00988403494, 0.0974184839, -16.776895),
]


@pytest.mark.parametrize("prm,x1,x2,k,s_a,s,u", SPEC_VALUES)
def test_spec_values_scalar_and_array(prm, x1, x2, k, s_a, s, u):
    # the spec prints 9 significant digits: compare to that precision (~1e-9 relative)
    for out in (control_law(x1, x2, prm, k), control_law(np.array([x1, x1]), np.array([x2, x2]), prm, k)):
        got_u, got_s, got_sa = (np.ravel(v)[0] for v in out)
        assert got_sa == pytest.approx(s_a, rel=1e-8)
        assert got_s == pytest.approx(s, rel=1e-8)
        assert got_u == pytest.approx(u, rel=1e-8)


def test_array_path_equals_scalar_path_and_broadcasts():
    rng = np.random.default_rng(0)
    x1, x2, k = rng.normal(size=50) * 3, rng.normal(size=50) * 3, rng.uniform(0, 10, size=50)
    u, s, sa = control_law(x1, x2, EX3, k)
    for i in range(50):
        su, ss, ssa = control_law(float(x1[i]), float(x2[i]), EX3, float(k[i]))
        assert (u[i], s[i], sa[i]) == pytest.approx((su, ss, ssa), rel=1e-13, abs=1e-300)
    ub, _, _ = control_law(x1[:, None], x2[None, :5], EX3, 2.0)
    assert ub.shape == (50, 5)


def test_origin_gives_zero():
    assert control_law(0.0, 0.0, EX3, 5.0).u == 0.0
    assert np.all(control_law(np.zeros(3), np.zeros(3), EX1).u == 0.0)


def test_gamma_constants_against_table_and_quadrature():
    assert EX1.gamma1 == pytest.approx(4.451651, abs=1e-6)
    assert EX3.gamma1 == pytest.approx(1.884479, abs=1e-6)
    assert EX1.gamma2 == pytest.approx(20.388303, abs=1e-6)
    assert EX3.gamma2 == pytest.approx(25.497556, abs=1e-6)
    for prm in (EX1, EX3):  # Lemma 2: γ = ∫_0^∞ (α z^p + β z^q)^(-1/2) dz
        f = lambda z, prm=prm: (prm.alpha1 * z**prm.p1 + prm.beta1 * z**prm.q1) ** -0.5
        val = quad(f, 0, 1, limit=200)[0] + quad(f, 1, math.inf, limit=200)[0]
        assert prm.gamma1 == pytest.approx(val, rel=1e-8)


def test_gamma_is_read_only_and_params_frozen():
    with pytest.raises(AttributeError):
        EX1.gamma1 = 1.0
    with pytest.raises(AttributeError):  # frozen dataclass: FrozenInstanceError
        EX1.Tc1 = 3.0
    assert EX1.replace(Tc1=2.0).Tc1 == 2.0


def _ds_dt_fd(x1, x2, u, delta, prm, h=1e-7):
    """ds/dt along the flow (x1' = x2, x2' = u + Δ) by central differences."""
    f1, f2 = x2, u + delta
    sp, _ = surface(x1 + h * f1, x2 + h * f2, prm)
    sm, _ = surface(x1 - h * f1, x2 - h * f2, prm)
    return (sp - sm) / (2 * h)


@settings(max_examples=200, deadline=None)
@given(
    x1=st.floats(-3, 3).filter(lambda v: abs(v) > 1e-2),
    x2=st.floats(-3, 3),
    delta=st.floats(-5, 5),
    k=st.floats(0, 10),
)
def test_eq17_sliding_variable_derivative(x1, x2, delta, k):
    """Eq. (17): ds/dt = -η + (Δ - k sign s)(1 + |x2|/sqrt|s_a|) at every state."""
    prm = EX1
    u, s, s_a = control_law(x1, x2, prm, k)
    if abs(s) < 1e-3 or abs(s_a) < 1e-3:
        return  # sign(s) and sqrt|s_a| are not differentiable there
    expected = -eta(s, prm) + (delta - k * np.sign(s)) * (1 + abs(x2) / math.sqrt(abs(s_a)))
    got = _ds_dt_fd(x1, x2, u, delta, prm)
    assert got == pytest.approx(float(expected), rel=1e-5, abs=1e-5 * (1 + abs(u)))


valid_params = st.builds(
    lambda a1, b1, p1, q1, a2, bq, p2, q2, Tc1, Tc2, s0: PTSMCParams(
        alpha1=a1, beta1=b1, p1=p1, q1=q1, alpha2=a2, beta2=bq / q2, p2=p2, q2=q2, Tc1=Tc1, Tc2=Tc2, s0=s0
    ),
    a1=st.floats(1e-3, 1e6), b1=st.floats(1e-3, 1e6), p1=st.floats(1.0, 1.99), q1=st.floats(2.01, 20),
    a2=st.floats(1e-6, 1e3), bq=st.floats(1.501, 1.999), p2=st.floats(0.05, 10), q2=st.floats(0.1, 10),
    Tc1=st.floats(1e-3, 1e3), Tc2=st.floats(1e-3, 1e3), s0=st.one_of(st.just(0.0), st.floats(1e-6, 10)),
)
wide = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(prm=valid_params, x1=wide, x2=wide, k=st.floats(0, 1e6))
def test_finite_for_wide_inputs_and_extreme_gains(prm, x1, x2, k):
    out = control_law(x1, x2, prm, k)
    assert all(math.isfinite(v) for v in out)
    arr = control_law(np.array([x1, -x1, 0.0]), np.array([x2, x2, 0.0]), prm, k)
    assert all(np.all(np.isfinite(v)) for v in arr)
    assert abs(out.u) <= ETA_MAX + abs(k) + 1e300  # the documented caps hold


@settings(max_examples=100, deadline=None)
@given(x1=st.floats(-1e300, 1e300), x2=st.floats(-1e300, 1e300))
def test_finite_for_every_finite_input(x1, x2):
    out = control_law(x1, x2, EX3, 9.5)
    assert all(math.isfinite(v) for v in out)


def test_saturation_is_reported():
    assert not control_law(1.0, 0.0, EX1).saturated
    assert control_law(1000.0, 0.0, EX1).saturated  # s ~ 1e5: exp term ~ e^(5e6)
    sat = control_law(np.array([1.0, 1000.0]), np.zeros(2), EX1).saturated
    assert sat.tolist() == [False, True]


def test_boundary_layer_variants():
    both = EX3
    power = EX3.replace(boundary_layer="power")
    x1, x2, k = 1e-4, 0.0, 10.0
    u_both, s, _ = control_law(x1, x2, both, k)
    u_power, _, _ = control_law(x1, x2, power, k)
    # the only difference is k sign(s) versus k s/(|s| + s0)
    assert u_power - u_both == pytest.approx(-k * np.sign(s) + k * s / (abs(s) + both.s0), rel=1e-12)
    # with s0 = 0 both variants equal the unsmoothed law
    plain = EX3.replace(s0=0.0)
    assert control_law(x1, x2, plain, k).u == control_law(x1, x2, plain.replace(boundary_layer="power"), k).u
