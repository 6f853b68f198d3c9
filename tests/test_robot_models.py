"""Robot-model layer: Pinocchio models against closed forms, dynamics identities, loaders, registry."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptsmc_core.robots import (
    HOME_CONFIGURATIONS,
    ROBOT_NAMES,
    RRP_A_LABEL,
    RRP_B_LABEL,
    RRP_DEFAULT,
    TWO_LINK_EFFORT_LIMIT,
    TWO_LINK_LABEL,
    TWO_LINK_NOMINAL,
    TWO_LINK_TRUE,
    RobotModel,
    RobotSpec,
    RRPParams,
    TwoLinkParams,
    build_robot,
    build_rrp_a,
    build_rrp_b,
    build_two_link,
    configure_model,
    from_urdf,
    robot_pair,
    rrp_a_closed_form,
    rrp_b_closed_form,
    two_link_closed_form,
)

TOL = 1e-10
angle = st.floats(-np.pi, np.pi)
speed = st.floats(-5.0, 5.0)
positive = st.floats(0.1, 10.0)

TINY_URDF = """<?xml version="1.0"?>
<robot name="tiny">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.5 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.4 0 0"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
  </link>
  <link name="link3">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="link1"/><axis xyz="0 0 1"/>
    <limit effort="40" velocity="3" lower="-2" upper="2"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="1 0 0"/><axis xyz="0 1 0"/>
    <limit effort="20" velocity="3" lower="-2" upper="2"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="link2"/><child link="link3"/><origin xyz="0.8 0 0"/><axis xyz="0 1 0"/>
    <limit effort="5" velocity="4" lower="-2" upper="2"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def two_link() -> RobotModel:
    return build_two_link()


@pytest.fixture(scope="module")
def ur5() -> RobotModel:
    return build_robot("ur5")


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return build_robot("panda")


def random_states(nv: int, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, nv), rng.uniform(-5, 5, nv), rng.uniform(-20, 20, nv)) for _ in range(count)]


def d_mass_dt(robot: RobotModel, q: np.ndarray, dq: np.ndarray, h: float = 1e-6) -> np.ndarray:
    return (robot.mass_matrix(q + h * dq) - robot.mass_matrix(q - h * dq)) / (2 * h)


# --- two-link arm -------------------------------------------------------------------------------


@settings(max_examples=100, deadline=None, derandomize=True)
@given(
    q=st.tuples(angle, angle),
    dq=st.tuples(speed, speed),
    masses=st.tuples(positive, positive, positive, positive),
)
def test_two_link_matches_closed_form(q, dq, masses):
    params = TwoLinkParams(m1=masses[0], m2=masses[1], I1=masses[2], I2=masses[3])
    robot = build_two_link(params)
    q, dq = np.array(q), np.array(dq)
    M, C, Cdq, G = two_link_closed_form(params, q, dq)
    np.testing.assert_allclose(robot.mass_matrix(q), M, rtol=0, atol=TOL)
    np.testing.assert_allclose(robot.gravity(q), G, rtol=0, atol=TOL)
    np.testing.assert_allclose(robot.nonlinear_effects(q, dq) - robot.gravity(q), Cdq, rtol=0, atol=TOL)
    np.testing.assert_allclose(robot.coriolis_matrix(q, dq), C, rtol=0, atol=TOL)


def test_two_link_true_and_nominal_at_q0():
    q = np.array([-1.0, 0.0])
    true, nominal = build_two_link(TWO_LINK_TRUE), build_two_link(TWO_LINK_NOMINAL)
    np.testing.assert_allclose(true.mass_matrix(q), [[10.36, 2.16], [2.16, 5.96]], atol=1e-12)
    np.testing.assert_allclose(true.gravity(q), [16.944, 6.354], atol=5e-4)
    np.testing.assert_allclose(nominal.mass_matrix(q), [[9.192, 1.152], [1.152, 6.512]], atol=1e-12)
    np.testing.assert_allclose(nominal.gravity(q), [10.802, 3.389], atol=5e-4)


def test_two_link_metadata(two_link):
    assert two_link.joint_names == ["joint1", "joint2"]
    assert two_link.label == TWO_LINK_LABEL
    assert (two_link.nq, two_link.nv) == (2, 2)
    np.testing.assert_array_equal(two_link.armature, [5.0, 5.0])
    np.testing.assert_array_equal(two_link.effort_limit, TWO_LINK_EFFORT_LIMIT)  # the documented rating
    assert np.all(np.isinf(two_link.position_limits[1])) and np.all(np.isneginf(two_link.position_limits[0]))
    assert "two_link" in repr(two_link)


@pytest.mark.parametrize("build", [build_two_link, build_rrp_a, build_rrp_b])
def test_skew_symmetry_of_mdot_minus_2c(build):
    robot = build()
    for q, dq, _ in random_states(robot.nv, 20, seed=1):
        N = d_mass_dt(robot, q, dq) - 2 * robot.coriolis_matrix(q, dq)
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-6)


# --- RRP stand-ins ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("build", "closed_form"), [(build_rrp_a, rrp_a_closed_form), (build_rrp_b, rrp_b_closed_form)]
)
def test_rrp_matches_closed_form(build, closed_form):
    params = RRPParams(l1=0.35, l2=0.45, m1=1.7, m2=2.3, m3=0.9)
    robot = build(params)
    for q, dq, _ in random_states(3, 60, seed=2):
        M, Cdq, G = closed_form(params, q, dq)
        np.testing.assert_allclose(robot.mass_matrix(q), M, rtol=0, atol=TOL)
        np.testing.assert_allclose(robot.gravity(q), G, rtol=0, atol=TOL)
        np.testing.assert_allclose(robot.nonlinear_effects(q, dq) - G, Cdq, rtol=0, atol=TOL)
        np.testing.assert_allclose(robot.coriolis_matrix(q, dq) @ dq, Cdq, rtol=0, atol=TOL)


def test_rrp_numbers_at_q0():
    q0 = np.array([1.0, 0.0, 0.8])
    a, b = build_rrp_a(), build_rrp_b()
    M = a.mass_matrix(q0)
    np.testing.assert_allclose(M, [[1.65, 0.84, 0], [0.84, 0.48, 0], [0, 0, 1]], atol=1e-12)
    assert np.linalg.eigvalsh(M).min() == pytest.approx(0.041, abs=5e-4)
    np.testing.assert_allclose(a.gravity(q0), [0, 0, 9.8], atol=1e-12)
    np.testing.assert_allclose(b.gravity(q0), [18.53, 10.59, 8.25], atol=5e-3)
    assert RRP_A_LABEL in a.label and RRP_B_LABEL in b.label
    assert "RRP stand-in A (SCARA-type)" in a.label and "RRP stand-in B (vertical plane)" in b.label
    for robot in (a, b):
        lower, upper = robot.position_limits
        assert lower[2] == -np.inf and upper[2] == np.inf


# --- dynamics identities ------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["two_link", "rrp_a", "rrp_b", "ur5", "panda"])
def test_forward_inverse_dynamics_roundtrip(name, request):
    robot = request.getfixturevalue(name) if name in ("ur5", "panda") else build_robot(name)
    for q, dq, ddq in random_states(robot.nv, 10, seed=3):
        tau = robot.inverse_dynamics(q, dq, ddq)
        np.testing.assert_allclose(robot.forward_dynamics(q, dq, tau), ddq, rtol=1e-9, atol=1e-8)
        M = robot.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        expected = np.linalg.solve(M, tau - robot.nonlinear_effects(q, dq))
        np.testing.assert_allclose(robot.forward_dynamics(q, dq, tau), expected, rtol=1e-9, atol=1e-8)
        np.testing.assert_allclose(tau, M @ ddq + robot.nonlinear_effects(q, dq), rtol=1e-9, atol=1e-8)


def test_results_are_independent_arrays(two_link):
    M1 = two_link.mass_matrix([0.1, 0.2])
    M2 = two_link.mass_matrix([1.0, 2.0])
    assert not np.shares_memory(M1, M2)
    np.testing.assert_allclose(M1, two_link_closed_form(TWO_LINK_TRUE, [0.1, 0.2], [0, 0])[0], atol=TOL)


def test_copy_and_with_effort_limit_are_independent(two_link):
    clone = two_link.copy()
    assert clone.model is not two_link.model and clone.data is not two_link.data
    clone.model.armature = np.array([1.0, 1.0])
    np.testing.assert_array_equal(two_link.armature, [5.0, 5.0])
    limited = two_link.with_effort_limit([30.0, 20.0])
    np.testing.assert_array_equal(limited.effort_limit, [30.0, 20.0])
    np.testing.assert_array_equal(two_link.effort_limit, TWO_LINK_EFFORT_LIMIT)
    with pytest.raises(ValueError, match="effort_limit"):
        two_link.with_effort_limit([30.0])
    with pytest.raises(ValueError, match="effort_limit"):
        two_link.with_effort_limit([30.0, 0.0])


def test_robot_model_rejects_non_one_dof_joints():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(ValueError, match="one-DOF revolute, continuous or prismatic joints"):
        RobotModel(model, "bad")
    floating = pin.Model()
    floating.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
    with pytest.raises(ValueError, match="floating base"):
        configure_model(floating, name="floaty")


# --- example-robot-data -------------------------------------------------------------------------


def test_ur5(ur5):
    assert ur5.nv == 6 and len(ur5.joint_names) == 6
    np.testing.assert_array_equal(ur5.effort_limit, [150, 150, 150, 28, 28, 28])


def test_panda_reduced_to_arm(panda):
    assert panda.nv == 7 and panda.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    np.testing.assert_array_equal(panda.effort_limit, [87] * 4 + [12] * 3)
    home = (0, -np.pi / 4, 0, -3 * np.pi / 4, 0, np.pi / 2, np.pi / 4)
    np.testing.assert_allclose(panda.home, home, atol=1e-15)
    np.testing.assert_allclose(HOME_CONFIGURATIONS["panda"], home, atol=1e-15)


def test_double_pendulum_simple_gets_sane_limits():
    robot = build_robot("double_pendulum_simple")
    assert robot.nv == 2
    assert np.all(np.isfinite(robot.effort_limit)) and np.all(robot.effort_limit > 0)
    assert np.all(np.isfinite(robot.velocity_limit)) and np.all(robot.velocity_limit > 0)
    assert np.all(np.isinf(robot.position_limits[0])) and np.all(np.isinf(robot.position_limits[1]))
    assert np.abs(robot.gravity([0.3, -0.2])).max() <= 0.75


def test_erd_models_are_independent(ur5):
    other = build_robot("ur5", armature=[0.1] * 6)
    np.testing.assert_array_equal(ur5.armature, 0.0)
    q = np.full(6, 0.3)
    np.testing.assert_allclose(np.diag(other.mass_matrix(q) - ur5.mass_matrix(q)), 0.1, atol=1e-12)


def test_inertia_and_mass_scale_erd(ur5):
    q = np.array([0.1, -0.5, 0.7, 0.2, -0.3, 0.4])
    scaled = build_robot("ur5", inertia_scale=1.2)
    np.testing.assert_allclose(scaled.mass_matrix(q), 1.2 * ur5.mass_matrix(q), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(scaled.gravity(q), 1.2 * ur5.gravity(q), rtol=1e-12, atol=1e-12)
    heavier = build_robot("ur5", mass_scale=1.5)
    np.testing.assert_allclose(heavier.gravity(q), 1.5 * ur5.gravity(q), rtol=1e-12, atol=1e-12)


def test_erd_errors():
    with pytest.raises(ValueError, match="valid: built-in"):
        build_robot("no_such_robot")
    with pytest.raises(ValueError, match="available joints"):
        build_robot("ur5", joints=("elbow_joint", "not_a_joint"))
    with pytest.raises(ValueError, match="kinematic order"):
        build_robot("ur5", joints=("elbow_joint", "shoulder_lift_joint"))
    with pytest.raises(ValueError, match="armature must have 6"):
        build_robot("ur5", armature=(0.1, 0.1))
    with pytest.raises(ValueError, match="effort_limit must have 7"):
        build_robot("panda", effort_limit=(1.0,) * 9)


# --- URDF strings and files ---------------------------------------------------------------------


def test_urdf_string_full_model():
    robot = from_urdf(TINY_URDF)
    assert robot.name == "tiny" and robot.joint_names == ["shoulder", "elbow", "wrist"]
    np.testing.assert_array_equal(robot.effort_limit, [40, 20, 5])
    np.testing.assert_array_equal(robot.velocity_limit, [3, 3, 4])
    np.testing.assert_array_equal(robot.position_limits[0], [-2, -2, -2])
    np.testing.assert_array_equal(robot.armature, 0.0)


def test_urdf_string_subset_armature_and_effort():
    full = from_urdf(TINY_URDF)
    robot = from_urdf(TINY_URDF, joints=["shoulder", "elbow"], armature=[0.5, 0.25], effort_limit=[10.0, 8.0])
    assert robot.joint_names == ["shoulder", "elbow"] and robot.nv == 2
    np.testing.assert_array_equal(robot.armature, [0.5, 0.25])
    np.testing.assert_array_equal(robot.effort_limit, [10.0, 8.0])
    q = np.array([0.4, -0.7])
    expected = full.mass_matrix(np.append(q, 0.0))[:2, :2] + np.diag([0.5, 0.25])
    np.testing.assert_allclose(robot.mass_matrix(q), expected, atol=1e-12)
    np.testing.assert_allclose(robot.gravity(q), full.gravity(np.append(q, 0.0))[:2], atol=1e-12)


def test_urdf_file_and_registry_paths(tmp_path):
    path = tmp_path / "tiny.urdf"
    path.write_text(TINY_URDF)
    q = np.array([0.2, 0.3, -0.4])
    reference = from_urdf(TINY_URDF).mass_matrix(q)
    np.testing.assert_allclose(from_urdf(path).mass_matrix(q), reference, atol=1e-14)
    np.testing.assert_allclose(build_robot(str(path)).mass_matrix(q), reference, atol=1e-14)
    np.testing.assert_allclose(build_robot(TINY_URDF, inertia_scale=1.2).mass_matrix(q), 1.2 * reference, atol=1e-12)
    with pytest.raises(FileNotFoundError):
        from_urdf(tmp_path / "missing.urdf")


def test_urdf_errors():
    with pytest.raises(ValueError, match="available joints"):
        from_urdf(TINY_URDF, joints=["shoulder", "knee"])
    with pytest.raises(ValueError, match="armature must have 3"):
        from_urdf(TINY_URDF, armature=[0.1, 0.1])
    with pytest.raises(ValueError, match="inertia_scale"):
        from_urdf(TINY_URDF, inertia_scale=-1.0)
    continuous = TINY_URDF.replace('name="wrist" type="revolute"', 'name="wrist" type="continuous"')
    robot = from_urdf(continuous)  # configured by its angle (nq = 4, nv = 3)
    assert (robot.nq, robot.nv, robot.home.tolist(), robot.continuous.tolist()) == (4, 3, [0.0] * 3,
                                                                                      [False, False, True])
    assert robot.position_limits[1].tolist() == [2.0, 2.0, np.inf]
    assert from_urdf(continuous, joints=["shoulder", "elbow"]).nv == 2


def test_malformed_position_limits_are_refused_in_one_line(capfd):
    swapped = TINY_URDF.replace('velocity="3" lower="-2" upper="2"/>\n  </joint>\n  <joint name="elbow"',
                                'velocity="3" lower="2" upper="-2"/>\n  </joint>\n  <joint name="elbow"')
    assert swapped != TINY_URDF
    with pytest.raises(ValueError, match=r"^tiny: joint 'shoulder' has the position limits \[2, -2\]: a limit must be "
                                         r"a number and lower <= upper$"):
        from_urdf(swapped)
    nan = TINY_URDF.replace('lower="-2" upper="2"/>\n  </joint>\n  <joint name="elbow"',
                            'lower="nan" upper="2"/>\n  </joint>\n  <joint name="elbow"')
    capfd.readouterr()
    with pytest.raises(ValueError) as info:
        from_urdf(nan)
    assert str(info.value) == ("The XML stream does not contain a valid URDF model: joint [shoulder]: lower value "
                               "(nan) is not a valid float")
    assert capfd.readouterr() == ("", "")  # the parser's own lines went into the message
    model = build_two_link().model
    model.lowerPositionLimit = np.array([0.0, float("nan")])
    with pytest.raises(ValueError, match="joint 'joint2' has the position limits \\[nan, "):
        RobotModel(model, "two_link")


# --- registry -----------------------------------------------------------------------------------


def test_registry_names_and_builtin_params():
    assert ROBOT_NAMES == ("two_link", "two_link_nominal", "rrp_a", "rrp_b")
    q, dq = np.array([0.3, -1.1]), np.array([0.5, 2.0])
    robot = build_robot("two_link", params={"m1": 0.6})
    np.testing.assert_allclose(robot.mass_matrix(q), two_link_closed_form(TwoLinkParams(m1=0.6), q, dq)[0], atol=TOL)
    nominal = build_robot(RobotSpec("two_link_nominal"))
    assert nominal.name == "two_link_nominal"
    np.testing.assert_allclose(nominal.gravity(q), two_link_closed_form(TWO_LINK_NOMINAL, q, dq)[3], atol=TOL)
    with pytest.raises(ValueError, match="valid params"):
        build_robot("two_link", params={"m3": 1.0})
    with pytest.raises(ValueError, match="params apply"):
        build_robot("ur5", params={"m1": 1.0})
    with pytest.raises(ValueError, match="inertia_scale"):
        RobotSpec("two_link", inertia_scale=0.0)


def test_builtin_scales():
    q, dq = np.array([0.3, -1.1]), np.array([0.5, 2.0])
    scaled = build_robot("two_link", inertia_scale=1.2, mass_scale=0.5)
    expected = TwoLinkParams(m1=0.5 * 0.6, m2=1.5 * 0.6, I1=6.0, I2=6.0)
    M, _, Cdq, G = two_link_closed_form(expected, q, dq)
    np.testing.assert_allclose(scaled.mass_matrix(q), M, atol=TOL)
    np.testing.assert_allclose(scaled.nonlinear_effects(q, dq), Cdq + G, atol=TOL)
    q3 = np.array([0.4, 0.9, -0.3])
    reference = build_rrp_b(RRP_DEFAULT)
    heavy = build_robot("rrp_b", inertia_scale=1.2)
    np.testing.assert_allclose(heavy.mass_matrix(q3), 1.2 * reference.mass_matrix(q3), atol=TOL)
    np.testing.assert_allclose(heavy.gravity(q3), 1.2 * reference.gravity(q3), atol=TOL)


def test_builtin_spec_options():
    robot = build_robot("rrp_a", armature=(0.1, 0.2, 0.3), effort_limit=(10, 10, 50))
    np.testing.assert_array_equal(robot.effort_limit, [10, 10, 50])
    q = np.array([0.2, 0.5, 0.1])
    np.testing.assert_allclose(
        robot.mass_matrix(q), build_rrp_a().mass_matrix(q) + np.diag([0.1, 0.2, 0.3]), atol=TOL
    )
    planar = build_robot("rrp_b", joints=("joint1", "joint2"))
    assert planar.nv == 2 and planar.label == RRP_B_LABEL
    spec = RobotSpec("rrp_a", joints=["joint1", "joint2"], effort_limit=[1, 2])
    assert spec.joints == ("joint1", "joint2") and spec.effort_limit == (1.0, 2.0)
    assert hash(RobotSpec("two_link", params={"m1": 0.6})) == hash(RobotSpec("two_link", params={"m1": 0.6}))


def test_robot_pair():
    true, nominal = robot_pair(RobotSpec("two_link"), RobotSpec("two_link_nominal"))
    q = np.array([-1.0, 0.0])
    np.testing.assert_allclose(true.mass_matrix(q)[0, 1], 2.16, atol=1e-12)
    np.testing.assert_allclose(nominal.mass_matrix(q)[0, 1], 1.152, atol=1e-12)
    assert true.model is not nominal.model
    perturbed_true, perturbed_nominal = robot_pair("rrp_a", RobotSpec("rrp_a", mass_scale=0.8))
    assert perturbed_nominal.mass_matrix([0, 0, 0])[2, 2] == pytest.approx(0.8)
    with pytest.raises(ValueError, match="nv"):
        robot_pair("two_link", "rrp_a")
