"""The declarative schema and PTSMCParams validation."""
from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptsmc_core import EXAMPLE1_PARAMS, PTSMC_SCHEMA, PTSMCParams
from ptsmc_core.schema import Field, Interval, Rule, Schema, build_dataclass

# (parameter, invalid value, text that must appear in the message)
VIOLATIONS = [
    ("alpha1", 0.0, "alpha1 = 0 must lie in (0, 1e+06]"),
    ("beta1", -1.0, "beta1 = -1"),
    ("p1", 2.0, "p1 = 2 must lie in [1, 2)"),
    ("p1", 0.5, "p1 = 0.5"),
    ("q1", 2.0, "q1 = 2 must lie in (2, 20]"),
    ("alpha2", 0.0, "alpha2 = 0"),
    ("p2", -1.0, "p2 = -1"),
    ("Tc1", 0.0, "Tc1 = 0"),
    ("Tc2", -2.0, "Tc2 = -2"),
    ("s0", -0.1, "s0 = -0.1"),
    ("q2", 2.1, "beta2*q2 = 2.1 must lie in (1.5, 2)"),
    ("beta2", 0.5, "beta2*q2 = 0.875 must lie in (1.5, 2)"),
    ("boundary_layer", "all", "boundary_layer = 'all' must be one of both, power"),
    ("Tc1", "1", "Tc1 = '1' must be of type double"),
    ("Tc1", float("nan"), "Tc1 = nan"),
]


@pytest.mark.parametrize("name,value,text", VIOLATIONS)
def test_each_violation_is_rejected_with_its_name(name, value, text):
    with pytest.raises(ValueError) as exc:
        PTSMCParams(**{**EXAMPLE1_PARAMS, name: value})
    assert text in str(exc.value)


@settings(max_examples=200, deadline=None)
@given(name=st.sampled_from(["alpha1", "beta1", "alpha2", "p2", "Tc1", "Tc2"]), value=st.floats(max_value=0.0))
def test_nonpositive_gains_rejected(name, value):
    with pytest.raises(ValueError, match=name):
        PTSMCParams(**{**EXAMPLE1_PARAMS, name: value})


@settings(max_examples=200, deadline=None)
@given(bq=st.floats(0.01, 5.0), q2=st.floats(0.1, 5.0))
def test_coupled_rule(bq, q2):
    values = {**EXAMPLE1_PARAMS, "beta2": bq / q2, "q2": q2}
    if 1.5 < values["beta2"] * values["q2"] < 2.0:
        PTSMCParams(**values)
    else:
        with pytest.raises(ValueError, match=r"beta2\*q2 = .* must lie in \(1.5, 2\)"):
            PTSMCParams(**values)


def test_int_is_coerced_to_double_and_unknown_rejected():
    p = PTSMCParams(**{**EXAMPLE1_PARAMS, "Tc1": 2})
    assert isinstance(p.Tc1, float) and p.Tc1 == 2.0
    with pytest.raises(TypeError):
        PTSMCParams(Tc3=1.0)
    with pytest.raises(ValueError, match="unknown parameter"):
        PTSMC_SCHEMA.validate({"Tc3": 1.0})


def test_schema_artefacts():
    table = PTSMC_SCHEMA.markdown_table()
    for f in PTSMC_SCHEMA:
        assert f"`{f.name}`" in table
    assert "beta2*q2" in table
    assert PTSMC_SCHEMA.defaults()["Tc1"] == 1.2


def test_generic_schema_arrays_lengths_and_rules():
    schema = Schema.of(
        [
            Field("joints", "string_array", ("a", "b"), "joint names", read_only=True),
            Field("b0", "double_array", (1.0, 1.0), "gains", Interval(0.0, None), length="joints"),
            Field("lo", "double", 0.0, "low"),
            Field("hi", "double", 1.0, "high"),
        ],
        [Rule("hi - lo", ("lo", "hi"), lambda v: v["hi"] - v["lo"], Interval(0.0, None, lo_open=True))],
    )
    assert schema.validate({"b0": [1, 2]})["b0"] == (1.0, 2.0)
    with pytest.raises(ValueError, match=r"b0\[1\] = -1 must be >= 0"):
        schema.validate({"b0": [1.0, -1.0]})
    with pytest.raises(ValueError, match="b0 has 3 elements, must have one per joints"):
        schema.validate({"b0": [1.0, 1.0, 1.0]})
    with pytest.raises(ValueError, match="hi - lo = -1 must be > 0"):
        schema.validate({"lo": 1.0, "hi": 0.0})
    Cls = build_dataclass("Cfg", schema)
    assert Cls().b0 == (1.0, 1.0)
    with pytest.raises(ValueError):
        Cls(lo=5.0)
