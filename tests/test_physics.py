"""The plant's joint physics (ptsmc_core.sim.physics) in both engines: position-limit stops, velocity
limits, damping and Coulomb friction against closed forms, link wrenches against ``pinocchio.aba``
with ``fext`` and against closed forms, continuous joints (nq != nv), and the fused loop
bit-identical to the Python-driven loop with all of them active.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_fused import assert_identical

from ptsmc_core.paper import CONTROLLERS
from ptsmc_core.references import HoldReference, SinusoidReference
from ptsmc_core.robot_control.factory import make_controller
from ptsmc_core.robots import ROBOT_NAMES, RobotSpec, build_robot, from_urdf, robot_pair
from ptsmc_core.scenario import PARAMS_DIR, Scenario
from ptsmc_core.sim.compiled_plant import CompiledTree
from ptsmc_core.sim.loop import simulate_robot
from ptsmc_core.sim.physics import LinkWrench, PhysicsTables, PlantPhysics
from ptsmc_core.sim.plant import PlantStepper

ENGINES = ("compiled", "pinocchio")
MASS, LEVER, IZZ = 2.0, 0.5, 0.05
INERTIA = IZZ + MASS * LEVER**2  # about the joint axis: 0.55 kg m^2


def one_joint(kind: str = "revolute", lower: float = -1.0, upper: float = 1.0, damping: float = 0.0,
              friction: float = 0.0, velocity: float = 10.0, axis: str = "0 0 1") -> str:
    """One link of mass 2 kg with its centre 0.5 m along x of a joint about ``axis`` (z: gravity,
    along -z, exerts no torque); a URDF string."""
    limit = ("" if kind == "continuous"
             else f'<limit lower="{lower}" upper="{upper}" effort="100" velocity="{velocity}"/>')
    return f"""<robot name="one_joint">
  <link name="base"/>
  <link name="arm"><inertial><origin xyz="{LEVER} 0 0"/><mass value="{MASS}"/>
    <inertia ixx="0.01" iyy="0.05" izz="{IZZ}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="j" type="{kind}"><parent link="base"/><child link="arm"/><axis xyz="{axis}"/>{limit}
    <dynamics damping="{damping}" friction="{friction}"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="arm"/><child link="tip"/>
    <origin xyz="1 0 0" rpy="0 0 0.5"/></joint>
</robot>"""


def run(plant, tau, t_end, engine, q0=0.0, dq0=0.0, dt=1e-3, n_sub=10, physics=None):
    """(t, q, dq) of the plant under a constant torque (one joint)."""
    stepper = PlantStepper(plant, [q0], [dq0], dt=dt, n_sub=n_sub, engine=engine, physics=physics)
    assert stepper.engine == engine
    rows = [(0.0, q0, dq0)]
    for _ in range(int(round(t_end / dt))):
        s = stepper.step(np.array([tau]))
        rows.append((s.t, float(s.q[0]), float(s.dq[0])))
    return np.array(rows).T, stepper


# -- position and velocity limits ---------------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
def test_a_joint_pushed_into_its_limit_stays_there(engine: str) -> None:
    """+50 N m on a +-1 rad joint: without the stop it runs away (t^2 law: 45 rad after 1 s, the
    reported 196 rad after ~2.1 s); with it, q stays at 1 rad with zero velocity."""
    plant = from_urdf(one_joint())
    (t, q, dq), stepper = run(plant, 50.0, 1.0, engine)
    free, _ = run(plant, 50.0, 1.0, engine, physics=PlantPhysics(joint_limits="off"))
    np.testing.assert_allclose(free[1], 0.5 * 50.0 / INERTIA * free[0] ** 2, rtol=1e-9, atol=1e-12)
    assert free[1][-1] > 45.0
    hit = np.argmax(q >= 1.0)
    t_hit = math.sqrt(2.0 / (50.0 / INERTIA))  # 0.148 s
    assert abs(t[hit] - t_hit) <= 1e-3 + 1e-9
    assert np.all(q <= 1.0) and np.all(q[hit:] == 1.0) and np.all(dq[hit:] == 0.0)
    # every sub-step from the crossing one on is clamped (the torque keeps pushing)
    after = 10 * (len(t) - 1 - hit)
    assert after + 1 <= stepper.limit_hits[0] <= after + 10
    # released: a torque away from the limit moves it back as from rest
    stepper.step(np.array([-50.0]))
    assert stepper.state.q[0] < 1.0 and stepper.state.dq[0] < 0.0


@pytest.mark.parametrize("engine", ENGINES)
def test_the_stop_is_inelastic_and_counted(engine: str) -> None:
    """Coasting at 3 rad/s into the lower limit -1: q clamped to -1, the velocity into the limit
    cancelled in the sub-step that crosses it; one sub-step counted; the velocity limit (2 rad/s)
    reported, not enforced, by default."""
    plant = from_urdf(one_joint(velocity=2.0))
    (t, q, dq), stepper = run(plant, 0.0, 0.5, engine, q0=0.0, dq0=-3.0)
    i = np.argmax(q <= -1.0)
    np.testing.assert_allclose(q[:i], -3.0 * t[:i], rtol=0, atol=1e-12)
    assert np.all(q[i:] == -1.0) and np.all(dq[i:] == 0.0)
    assert stepper.limit_hits.tolist() == [1]
    assert stepper.velocity_hits[0] == 10 * (i - 1) + 3  # 1 s / 3: the sub-steps at 3 rad/s
    enforced, s2 = run(plant, 0.0, 0.1, engine, q0=0.0, dq0=-3.0, physics=PlantPhysics(velocity_limits="enforce"))
    assert np.all(enforced[2][1:] == -2.0) and s2.velocity_hits[0] == 1


def test_the_paper_models_have_no_joint_physics() -> None:
    """The built-in models (the paper's) are unlimited and frictionless: the kernels take the
    rigid-body path, so the reproductions are unchanged."""
    for name in ROBOT_NAMES:
        tables = PhysicsTables(build_robot(name))
        assert not tables.active, name
        lower, upper = build_robot(name).position_limits
        assert np.all(np.isinf(lower)) and np.all(np.isinf(upper))


# -- damping and friction against closed forms --------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
def test_damping_decays_the_velocity_exponentially(engine: str) -> None:
    b, dq0 = 0.4, 2.0
    plant = from_urdf(one_joint(lower=0.0, upper=0.0, damping=b))  # [0, 0]: unlimited
    (t, q, dq), _ = run(plant, 0.0, 2.0, engine, dq0=dq0)
    decay = np.exp(-b * t / INERTIA)
    np.testing.assert_allclose(dq, dq0 * decay, rtol=1e-11, atol=0)
    np.testing.assert_allclose(q, dq0 * INERTIA / b * (1.0 - decay), rtol=1e-11, atol=1e-14)
    scaled, _ = run(plant, 0.0, 2.0, engine, dq0=dq0, physics=PlantPhysics(damping_scale=0.5))
    np.testing.assert_allclose(scaled[2], dq0 * np.exp(-0.5 * b * t / INERTIA), rtol=1e-11)
    off, _ = run(plant, 0.0, 0.2, engine, dq0=dq0, physics=PlantPhysics(damping_scale=0.0))
    assert np.all(off[2] == dq0)


@pytest.mark.parametrize("engine", ENGINES)
def test_coulomb_friction_decelerates_linearly_and_stops(engine: str) -> None:
    """f = 0.2 N m, dq0 = 1 rad/s: dq = dq0 - f t / I until the stop at t = I dq0 / f = 2.75 s
    (tanh(dq/eps) = 1 to 4e-9 while dq > 10 eps); then the regularised law lets dq decay with the
    time constant eps I / f = 27.5 ms, never reversing. The distance is I dq0^2 / (2 f) plus the
    regularisation's (I / f) eps^2 int_0^inf x (coth x - 1) dx = (I / f) eps^2 pi^2 / 12."""
    f, dq0, eps = 0.2, 1.0, 0.01
    plant = from_urdf(one_joint(lower=0.0, upper=0.0, friction=f))
    (t, q, dq), _ = run(plant, 0.0, 3.5, engine, dq0=dq0)
    t_stop = INERTIA * dq0 / f
    sliding = dq > 10 * eps
    np.testing.assert_allclose(dq[sliding], dq0 - f * t[sliding] / INERTIA, rtol=0, atol=1e-7)
    np.testing.assert_allclose(q[sliding], dq0 * t[sliding] - 0.5 * f / INERTIA * t[sliding] ** 2, rtol=0, atol=1e-7)
    assert abs(t[np.argmax(~sliding)] - (t_stop - 10 * eps * INERTIA / f)) < 2e-3
    assert 0.0 < dq[-1] < 1e-6  # 27 time constants after the stop; never reversed
    assert np.all(dq >= 0.0)
    np.testing.assert_allclose(q[-1], INERTIA * dq0**2 / (2 * f) + INERTIA / f * eps**2 * math.pi**2 / 12, rtol=0,
                               atol=1e-7)
    assert INERTIA / f * eps**2 * math.pi**2 / 12 > 1e-4  # (the term is resolved)
    # below the friction level the regularised law creeps at eps atanh(tau / f) (stiction's stand-in)
    (_, _, creep), _ = run(plant, 0.1, 1.0, engine)
    assert abs(creep[-1] - eps * math.atanh(0.1 / f)) < 1e-9


# -- link wrenches --------------------------------------------------------------------------------
def _pin_fext(robot, q, wrenches, data):
    """pinocchio's fext for ``wrenches`` [(frame, force, torque, world)], built with pinocchio's own types."""
    model = robot.model
    q_pin = robot.pin_configuration(q)
    pin.forwardKinematics(model, data, q_pin)
    pin.updateFramePlacements(model, data)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for frame, force, torque, world in wrenches:
        fid = model.getFrameId(frame)
        joint = model.frames[fid].parentJoint
        if world:  # a wrench at the frame's origin with world axes: in the joint frame via oMi^-1 (as a force at o_f)
            at = pin.SE3(np.eye(3), data.oMf[fid].translation)
            fext[joint] += data.oMi[joint].actInv(at.act(pin.Force(np.array(force), np.array(torque))))
        else:
            fext[joint] += model.frames[fid].placement.act(pin.Force(np.array(force), np.array(torque)))
    return q_pin, fext


@pytest.mark.parametrize("name", ["two_link", "rrp_b", "ur5", "panda", "kinova"])
def test_compiled_aba_with_wrenches_matches_pinocchio(name: str) -> None:
    robot = build_robot(name)
    tree = CompiledTree(robot.model)
    frames = [f.name for f in robot.model.frames if f.parentJoint > 0]
    rng = np.random.default_rng(11)
    data = robot.model.createData()
    for _k in range(60):
        q = rng.uniform(-math.pi, math.pi, robot.nv)
        v = rng.normal(scale=2.0, size=robot.nv)
        tau = rng.normal(scale=10.0, size=robot.nv)
        chosen = [(frames[i], tuple(rng.normal(scale=20.0, size=3)), tuple(rng.normal(scale=5.0, size=3)),
                   bool(rng.integers(2))) for i in rng.choice(len(frames), size=3)]
        tables = PhysicsTables(robot, PlantPhysics.off().with_wrenches(
            [LinkWrench(f, force, torque, axes="world" if world else "local") for f, force, torque, world in chosen]))
        q_pin, fext = _pin_fext(robot, q, chosen, data)
        ref = pin.aba(robot.model, data, q_pin, v, tau, fext).copy()
        got = tree.forward_dynamics(q, v, tau, tables.wrench_table, 0.0)
        np.testing.assert_allclose(got, ref, rtol=1e-11, atol=1e-11 * np.abs(ref).max())
        # the reference engine's fext (PhysicsTables.fext) is the same
        mine = tables.fext(q_pin, 0.0, robot.model.createData())
        np.testing.assert_allclose(pin.aba(robot.model, data, q_pin, v, tau, mine), ref, rtol=1e-11,
                                   atol=1e-11 * np.abs(ref).max())


@pytest.mark.parametrize("engine", ENGINES)
def test_a_wrench_window_gives_its_impulse(engine: str) -> None:
    """A force of 4 N along y and a torque of 0.5 N m along z of the tip frame (1 m out along x,
    turned 0.5 rad about z) for 0.25 s on the free joint: the torque about the axis is
    4 cos(0.5) + 0.5, and the velocity gained is that torque * 0.25 / I exactly (RK4 weighs the
    stage times inside the window; the edges lie a quarter sub-step after a sub-step start, so the
    partial sub-steps add up to 5/6 + 1/6). A world-axes force at the tip exerts 3 cos q."""
    plant = from_urdf(one_joint(lower=0.0, upper=0.0))
    local = LinkWrench("tip", (0.0, 4.0, 0.0), (0.0, 0.0, 0.5), t_start=0.1 + 2.5e-5, duration=0.25)
    (t, q, dq), _ = run(plant, 0.0, 0.5, engine, physics=PlantPhysics(wrenches=(local,)))
    torque = 4.0 * math.cos(0.5) + 0.5  # the frame's y axis is rotated by 0.5 rad about z, 1 m out along x
    assert np.all(dq[t <= 0.1 + 1e-12] == 0.0)
    np.testing.assert_allclose(dq[-1], torque * 0.25 / INERTIA, rtol=1e-11)
    # world axes: force (0, 3, 0) at the tip (1 m out): torque 3 cos q; from q0 = -pi/3 with a
    # counter-torque the joint holds while the torques balance
    world = LinkWrench("tip", (0.0, 3.0, 0.0), axes="world")
    (_, qw, dqw), _ = run(plant, -3.0 * math.cos(-math.pi / 3), 0.3, engine, q0=-math.pi / 3,
                          physics=PlantPhysics(wrenches=(world,)))
    np.testing.assert_allclose(qw, -math.pi / 3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(dqw, 0.0, atol=1e-12)


def test_unknown_or_fixed_frames_are_refused() -> None:
    plant = build_robot("ur5")
    with pytest.raises(ValueError, match="unknown frame 'tool9'; the model's links: \\['shoulder_link'"):
        PhysicsTables(plant, PlantPhysics(wrenches=(LinkWrench("tool9", (1.0, 0.0, 0.0)),)))
    with pytest.raises(ValueError, match="fixed to the base"):
        PhysicsTables(plant, PlantPhysics(wrenches=(LinkWrench("base_link", (1.0, 0.0, 0.0)),)))
    with pytest.raises(ValueError, match="force = .* must be 3 finite numbers"):
        LinkWrench("tool0", (float("nan"), 0.0, 0.0))


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_engines_agree_with_every_feature_active(name: str) -> None:
    """Limits hit, damping, friction (set on the model), local and world wrenches in windows:
    the compiled engine equals the Pinocchio engine to round-off."""
    runs = []
    for engine in ENGINES:
        plant = build_robot(name)
        plant.model.friction = np.full(plant.nv, 0.3)
        plant.model.damping = np.full(plant.nv, 0.2)
        tip, middle = {"ur5": ("tool0", "forearm_link"), "panda": ("panda_hand", "panda_link4")}[name]
        wrenches = (LinkWrench(tip, (5.0, -20.0, 30.0), (1.0, 0.0, -2.0), 0.02, 0.1, "world"),
                    LinkWrench(middle, (0.0, 15.0, 0.0), (0.0, 3.0, 0.0), 0.05, math.inf))
        stepper = PlantStepper(plant, plant.home, dt=1e-3, n_sub=10, engine=engine,
                               physics=PlantPhysics(wrenches=wrenches))
        tau = 0.6 * plant.effort_limit * np.where(np.arange(plant.nv) % 2 == 0, 1.0, -1.0)
        states = [stepper.step(tau).q.copy() for _ in range(400)]
        runs.append((np.array(states), stepper.limit_hits.copy()))
    (a, hits_a), (b, hits_b) = runs
    assert hits_a.sum() > 0 and np.array_equal(hits_a, hits_b)
    assert np.abs(a - b).max() < 1e-9


# -- continuous joints ----------------------------------------------------------------------------
def test_a_continuous_joint_is_an_unwrapped_angle() -> None:
    """A continuous joint spun by a constant torque: its position is the angle, past pi and on
    (0.5 tau/I t^2), identical in the compiled engine to the same joint as an unlimited revolute
    one, and equal in the Pinocchio engine (which integrates the (cos, sin) model)."""
    cont, rev = from_urdf(one_joint("continuous")), from_urdf(one_joint(lower=0.0, upper=0.0))
    assert (cont.nq, cont.nv, rev.nq) == (2, 1, 1) and cont.continuous.tolist() == [True]
    assert cont.position_limits == (np.array([-np.inf]), np.array([np.inf]))
    (t, q, dq), _ = run(cont, 2.0, 2.0, "compiled")
    (_, q_rev, dq_rev), _ = run(rev, 2.0, 2.0, "compiled")
    assert np.array_equal(q, q_rev) and np.array_equal(dq, dq_rev)
    np.testing.assert_allclose(q, 1.0 / INERTIA * t**2, rtol=1e-10, atol=1e-14)
    assert q[-1] > 2 * math.pi
    (_, q_pin, _), _ = run(cont, 2.0, 2.0, "pinocchio")
    np.testing.assert_allclose(q_pin, q, rtol=1e-12, atol=1e-12)


def test_kinova_dynamics_in_joint_coordinates() -> None:
    """kinova (continuous joints 1, 4, 6): M, C dq + G, G, ABA and RNEA from the angles equal
    Pinocchio on (cos, sin); the compiled ABA/RNEA equal Pinocchio's."""
    robot = build_robot("kinova")
    model, data = robot.model, robot.model.createData()
    assert (robot.nq, robot.nv) == (9, 6) and robot.continuous.tolist() == [True, False, False, True, False, True]
    tree = CompiledTree(model)
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = rng.uniform(-4.0, 4.0, 6)
        v, a = rng.normal(size=6), rng.normal(size=6)
        qp = np.concatenate([[math.cos(q[0]), math.sin(q[0])], q[1:3], [math.cos(q[3]), math.sin(q[3])], q[4:5],
                             [math.cos(q[5]), math.sin(q[5])]])
        M = pin.crba(model, data, qp)
        np.testing.assert_allclose(robot.mass_matrix(q), np.triu(M) + np.triu(M, 1).T, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(robot.nonlinear_effects(q, v), pin.nonLinearEffects(model, data, qp, v), atol=1e-12)
        tau = pin.rnea(model, data, qp, v, a).copy()
        np.testing.assert_allclose(robot.inverse_dynamics(q, v, a), tau, atol=1e-12)
        np.testing.assert_allclose(tree.inverse_dynamics(q, v, a), tau, rtol=1e-12, atol=1e-12 * np.abs(tau).max())
        ddq = pin.aba(model, data, qp, v, tau).copy()
        np.testing.assert_allclose(tree.forward_dynamics(q, v, tau), ddq, rtol=1e-11, atol=1e-11 * np.abs(ddq).max())
        np.testing.assert_allclose(robot.forward_dynamics_fn()(q, v, tau), a, rtol=1e-9, atol=1e-9)


def _kinova_hold(loop: str, t_end: float = 2.5):
    plant, nominal = robot_pair(RobotSpec("kinova"), RobotSpec("kinova", inertia_scale=1.2))
    name, values = CONTROLLERS["proposed_adaptive"]
    ctrl = make_controller(name, nominal, {**values, "b0": (2.0,), "b1": (0.5,), "b2": (0.5,)})
    q0 = plant.home + np.array([0.2, 0.1, -0.1, 0.2, 0.1, -0.2])
    return plant, simulate_robot(plant, ctrl, HoldReference(plant.home), q0, None, t_end, dt_control=1e-3,
                                 dt_plant=1e-4, loop=loop)


def test_kinova_holds_its_home_pose_offline_and_fused_equals_python() -> None:
    plant, fused = _kinova_hold("fused")
    assert fused.metadata["engine"] == "compiled" and fused.metadata["loop"] == "fused"
    # a 0.2 rad error settled within Tc1 + Tc2 = 2 s
    assert np.abs(fused.e[0]).max() == pytest.approx(0.2) and np.abs(fused.e[-1]).max() < 1e-3
    _, python = _kinova_hold("python")
    assert_identical(python, fused)


# -- the fused loop with the features active ------------------------------------------------------
def _limited_two_link():
    """The two-link arm with limits, damping and friction on the model (not a paper model)."""
    plant, nominal = robot_pair(RobotSpec("two_link"), RobotSpec("two_link_nominal"))
    model = plant.model
    model.lowerPositionLimit, model.upperPositionLimit = np.array([-1.2, -0.3]), np.array([0.9, 1.0])
    model.damping, model.friction = np.array([0.5, 0.3]), np.array([1.0, 2.0])
    model.upperVelocityLimit = np.array([2.0, 3.0])
    model.lowerVelocityLimit = -model.upperVelocityLimit
    from ptsmc_core.robots import RobotModel

    return RobotModel(model, "two_link_limited", effort_limit=plant.effort_limit), nominal


@pytest.mark.parametrize("velocity_limits", ["report", "enforce"])
def test_fused_loop_bit_identical_with_limits_friction_and_wrenches(velocity_limits: str) -> None:
    plant, nominal = _limited_two_link()
    name, values = CONTROLLERS["proposed_adaptive"]
    wrenches = (LinkWrench("link2", (0.0, -30.0, 0.0), (0.0, 0.0, 5.0), 0.1, 0.2, "world"),
                LinkWrench("link1", (10.0, 5.0, 0.0), t_start=0.25, duration=math.inf))
    physics = PlantPhysics(velocity_limits=velocity_limits, wrenches=wrenches)
    runs = []
    for loop in ("python", "fused"):
        ctrl = make_controller(name, nominal, values)
        runs.append(simulate_robot(plant, ctrl, SinusoidReference((1.5, 1.2), 3.0, 0.0, (0.0, 0.3)), (0.0, 0.3),
                                   None, 0.6, dt_control=1e-3, dt_plant=2.5e-4, loop=loop, physics=physics))
    python, fused = runs
    assert fused.metadata["loop"] == "fused"
    assert_identical(python, fused)
    assert python.metadata["limit_hits"] == fused.metadata["limit_hits"] and sum(python.metadata["limit_hits"]) > 0
    assert python.metadata["velocity_limit_hits"] == fused.metadata["velocity_limit_hits"]
    assert sum(python.metadata["velocity_limit_hits"]) > 0
    assert np.all(python.q >= [-1.2, -0.3]) and np.all(python.q <= [0.9, 1.0])


def test_scenario_link_wrench_runs_fused_and_bit_identical() -> None:
    """The ur5 scenario with a scripted world-axes wrench on tool0 (the parameter path)."""
    from ptsmc_core.scenario import load_params_file

    controller, sim = load_params_file(PARAMS_DIR / "ur5.yaml")
    sim = {**sim, "link_wrench": ["{frame: tool0, force: [0.0, 0.0, -40.0], t_start: 0.2, duration: 0.3, axes: world}"]}
    scenario = Scenario.from_values(controller, sim)
    fused, python = scenario.simulate(0.6), scenario.simulate(0.6, loop="python")
    assert fused.metadata["loop"] == "fused"
    assert_identical(python, fused)
    plain = Scenario.from_values(controller, {**sim, "link_wrench": []}).simulate(0.6)
    assert np.array_equal(plain.q[:201], fused.q[:201]) and not np.array_equal(plain.q[-1], fused.q[-1])


@settings(max_examples=20, deadline=None)
@given(st.floats(-60.0, 60.0), st.floats(-3.0, 3.0))
def test_limits_hold_for_any_torque_and_start_velocity(tau: float, dq0: float) -> None:
    """Whatever the torque and initial speed, q never leaves [-1, 1] and never moves into a limit it rests on."""
    (_, q, dq), _ = run(_one_joint(), tau, 0.3, "compiled", dq0=dq0)
    assert np.all(np.abs(q) <= 1.0)
    at_upper, at_lower = q == 1.0, q == -1.0
    assert np.all(dq[at_upper] <= 0.0) and np.all(dq[at_lower] >= 0.0)


@functools.cache
def _one_joint():
    return from_urdf(one_joint())
