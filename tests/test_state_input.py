"""The controller's joint-state input: the bytes path the node runs equals the message path.

Random joint states (the controlled joints in any order among extra ones, missing, duplicated,
arrays of wrong lengths, non-finite values): ``from_bytes(serialize(m))`` and ``from_message(m)``
give the same state bit for bit (and the controller the same command), or the same reason to refuse.
"""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from ptsmc_core.scenario import PARAMS_DIR, ControllerConfig, load_params_file
from ptsmc_ros.controller.state_input import LAYOUTS, StateInput

JOINTS = ("joint1", "joint2")
finite = st.floats(-10.0, 10.0, allow_nan=False)
value = st.one_of(finite, finite, finite, st.sampled_from([float("nan"), float("inf"), 1e300]))


@st.composite
def joint_state(draw) -> JointState:
    names = draw(st.permutations(list(JOINTS) + draw(st.lists(st.sampled_from(["a", "b", "joint1", "x"]),
                                                              max_size=3))))
    if draw(st.integers(0, 9)) == 0:
        names = [n for n in names if n != "joint2"]  # a missing joint
    n = len(names)
    m = JointState(name=names)
    m.header.stamp.sec, m.header.stamp.nanosec = draw(st.integers(-2, 10**6)), draw(st.integers(0, 999_999_999))
    m.position = draw(st.lists(value, min_size=n, max_size=n)) if draw(st.integers(0, 9)) else [0.0] * (n + 1)
    m.velocity = draw(st.lists(value, min_size=n, max_size=n)) if draw(st.integers(0, 9)) else []
    m.effort = draw(st.sampled_from([[], [0.0] * n, [0.0]]))
    return m


CONFIG = ControllerConfig.from_values(load_params_file(PARAMS_DIR / "example4.yaml")[0])


@settings(max_examples=500, deadline=None)
@given(st.lists(joint_state(), min_size=1, max_size=5))
def test_bytes_and_messages_give_the_same_states_and_commands(messages: list[JointState]) -> None:
    by_bytes, by_message = StateInput(JOINTS), StateInput(JOINTS)
    controllers = CONFIG.controller(), CONFIG.controller()
    for m in messages:
        a, b = by_bytes.from_bytes(serialize_message(m)), by_message.from_message(m)
        assert type(a) is type(b)
        if isinstance(a, str):
            assert a == b
            continue
        assert a.stamp_ns == b.stamp_ns and np.array_equal(a.q, b.q) and np.array_equal(a.dq, b.dq)
        ref = CONFIG.reference(a.q)(a.t)
        taus = [c.update(s.t, s.q, s.dq, ref) for c, s in zip(controllers, (a, b))]
        assert np.array_equal(taus[0].view(np.uint64), taus[1].view(np.uint64))  # bit for bit (NaN too)


def test_refusals_name_the_reason() -> None:
    state = StateInput(JOINTS)
    m = JointState(name=["joint1", "joint2", "joint1"], position=[0.0] * 3, velocity=[0.0] * 3)
    assert state.from_message(m) == "duplicate joint names ['joint1']"
    m = JointState(name=["joint2"], position=[0.0], velocity=[0.0])
    assert state.from_message(m).startswith("missing joints ['joint1']")
    m = JointState(name=list(JOINTS), position=[0.0, 0.0], velocity=[])
    assert state.from_message(m) == "empty velocity"
    m = JointState(name=list(JOINTS), position=[0.0, float("nan")], velocity=[0.0, 0.0])
    assert state.from_message(m) == "non-finite position or velocity"
    assert state.from_bytes(b"\x00\x01\x00\x00\x01").startswith("malformed message (")
    m = JointState(name=list(JOINTS), position=[0.0, 0.0], velocity=[0.0, 0.0])
    m.header.stamp.sec = -5  # a time before the epoch: the law's elapsed time would be negative
    assert state.from_message(m) == state.from_bytes(serialize_message(m)) == "negative stamp (-5 s)"


def test_the_name_layouts_remembered_are_bounded() -> None:
    state = StateInput(JOINTS)
    for i in range(10 * LAYOUTS):
        m = JointState(name=[*JOINTS, f"extra{i}"], position=[0.0] * 3, velocity=[0.0] * 3)
        assert not isinstance(state.from_bytes(serialize_message(m)), str)
    assert len(state._layouts) == LAYOUTS
    big = JointState(name=[f"j{i}" for i in range(2000)] + list(JOINTS), position=[0.0] * 2002, velocity=[0.0] * 2002)
    assert not isinstance(state.from_bytes(serialize_message(big)), str)
