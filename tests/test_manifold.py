"""Configurations on the joint manifold: continuous joints (nq = 2, nv = 1) and unaligned axes.

Kinova's j2s6s200 (example-robot-data) has three continuous joints. A tiny 3-joint arm,
written here once with a continuous first joint and once with a revolute one of wide
limits, must move, be observed and be charted the same.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hpf_pin.config import parse_config
from hpf_pin.descriptions import find_robot
from hpf_pin.environment import ContactEnvironment
from hpf_pin.errors import ConfigError, DimensionError, ModelError
from hpf_pin.methods import NNOConfig, RBFConfig
from hpf_pin.metrics import compute_metrics
from hpf_pin.observers import ObserverContext
from hpf_pin.plant import Plant
from hpf_pin.rbf import rbf_for
from hpf_pin.robot import RobotModel
from hpf_pin.scenario import build_scenario

KINOVA_EE = "j2s6s200_end_effector"
KINOVA_Q0 = [0.0, 2.9, 1.3, -2.07, 1.4, 0.0]  # [rad], one per DOF


def wrap(a):
    """Angles in (-pi, pi]."""
    return np.arctan2(np.sin(a), np.cos(a))


@pytest.fixture(scope="module")
def kinova():
    return RobotModel.from_urdf(find_robot("kinova"), KINOVA_EE)


def _samples(robot, k=6, seed=0):
    """(q (nq,), v (n,)) at random angles within the limits (continuous joints: any angle)."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.position_limits()
    lo, hi = np.maximum(lo, -3.0), np.minimum(hi, 3.0)
    return [(robot.from_chart(rng.uniform(lo, hi)), rng.uniform(-1.5, 1.5, robot.n)) for _ in range(k)]


# ------------------------------------------------------------ the kinova model
def test_kinova_has_three_continuous_joints(kinova):
    assert (kinova.n, kinova.nq) == (6, 9)
    kinds = [kinova.model.joints[i].shortname() for i in range(1, kinova.model.njoints)]
    assert kinds.count("JointModelRUBZ") == 3
    lo, hi = kinova.position_limits()
    assert lo.shape == hi.shape == (6,)
    assert np.allclose(lo[[0, 3, 5]], -np.pi) and np.allclose(hi[[0, 3, 5]], np.pi)
    j2 = kinova.model.joints[kinova.model.getJointId("j2s6s200_joint_2")]
    assert lo[1] == kinova.model.lowerPositionLimit[j2.idx_q] and hi[1] == kinova.model.upperPositionLimit[j2.idx_q]
    assert kinova.effort_limit.shape == (6,)


def test_kinova_mass_matrix_and_inverse_dynamics(kinova):
    rng = np.random.default_rng(1)
    for q, v in _samples(kinova):
        t = kinova.terms(q, v)
        assert np.allclose(t.M, t.M.T, atol=1e-12) and np.linalg.eigvalsh(t.M).min() > 0
        a = rng.normal(size=kinova.n)
        assert np.allclose(t.M @ a + t.C @ v + t.G, kinova.rnea(q, v, a), atol=1e-9)
        assert np.allclose(t.G, kinova.rnea(q, 0 * v, 0 * a), atol=1e-9)


def test_kinova_mdot_minus_2c_is_skew(kinova):
    eps = 1e-6
    for q, v in _samples(kinova):
        dM = (kinova.mass_matrix(kinova.integrate(q, eps * v)) - kinova.mass_matrix(kinova.integrate(q, -eps * v)))
        S = dM / (2 * eps) - 2 * kinova.coriolis_matrix(q, v)
        assert np.allclose(S, -S.T, atol=1e-6)


def test_kinova_jacobian_and_derivative_by_finite_differences(kinova):
    eps = 1e-6
    for q, v in _samples(kinova):
        X, J, dJ = kinova.kinematics(q, v)
        J_fd = np.column_stack([(kinova.ee_position(kinova.integrate(q, eps * e))
                                 - kinova.ee_position(kinova.integrate(q, -eps * e))) / (2 * eps)
                                for e in np.eye(kinova.n)])
        assert np.allclose(J, J_fd, atol=1e-7)
        dJ_fd = (kinova.jacobian(kinova.integrate(q, eps * v)) - kinova.jacobian(kinova.integrate(q, -eps * v)))
        assert np.allclose(dJ, dJ_fd / (2 * eps), atol=1e-6)


def test_kinova_pose_task_jacobian_by_finite_differences():
    robot = RobotModel.from_urdf(find_robot("kinova"), KINOVA_EE, task="pose")
    robot.set_orientation_reference(pin.utils.rpyToMatrix(0.3, -0.2, 0.5))
    eps = 1e-6
    for q, v in _samples(robot, k=3):
        X, J, dJ = robot.kinematics(q, v)
        J_fd = np.column_stack([(robot.ee_position(robot.integrate(q, eps * e))
                                 - robot.ee_position(robot.integrate(q, -eps * e))) / (2 * eps)
                                for e in np.eye(robot.n)])
        assert np.allclose(J, J_fd, atol=1e-6)


# ------------------------------------------------------------ the chart
def test_chart_round_trip_and_manifold_difference(kinova):
    rng = np.random.default_rng(2)
    for _ in range(20):
        theta = rng.uniform(-np.pi + 1e-9, np.pi, kinova.n)
        q = kinova.from_chart(theta)
        assert q.shape == (9,) and np.allclose(kinova.chart(q), theta, atol=1e-12, rtol=0)
        d = rng.uniform(-3.0, 3.0, kinova.n)
        q1 = kinova.integrate(q, d)
        assert np.allclose(kinova.difference(q, q1), d, atol=1e-12, rtol=0)
        expect = theta + d
        expect[[0, 3, 5]] = wrap(expect[[0, 3, 5]])  # the continuous joints' angles wrap
        assert np.allclose(kinova.chart(q1), expect, atol=1e-12, rtol=0)
    assert np.allclose(kinova.chart(kinova.neutral()), 0.0)
    batch = kinova.from_chart(np.zeros((4, 6)))  # rows of a log
    assert batch.shape == (4, 9) and np.allclose(kinova.chart(batch), 0.0)
    with pytest.raises(DimensionError, match="9 configuration coordinates"):
        kinova.chart(np.zeros(6))
    with pytest.raises(DimensionError, match="configuration of 9 coordinates.*from_chart"):
        kinova.mass_matrix(np.zeros(6))


def test_difference_across_pi_is_the_short_way(kinova):
    a, b = np.zeros(6), np.zeros(6)
    a[0], b[0] = np.pi - 0.1, -np.pi + 0.1
    assert kinova.difference(kinova.from_chart(a), kinova.from_chart(b))[0] == pytest.approx(0.2, abs=1e-12)


def test_locked_continuous_joint_takes_an_angle(kinova):
    rest = [f"j2s6s200_joint_{i}" for i in range(2, 7)]
    locked = RobotModel.from_urdf(find_robot("kinova"), KINOVA_EE, joints=rest, locked={"j2s6s200_joint_1": 0.7})
    assert (locked.n, locked.nq) == (5, 7)
    theta = np.array(KINOVA_Q0)
    theta[0] = 0.7
    assert np.allclose(locked.ee_position(locked.from_chart(theta[1:])), kinova.ee_position(kinova.from_chart(theta)),
                       atol=1e-12)


def test_rbf_limits_of_a_continuous_joint_are_the_chart_range(kinova):
    net = rbf_for(RBFConfig(layout="ranges", q_ranges="limits"), kinova, "observer.rbf")
    assert net.d == 12
    lo, hi = kinova.position_limits()
    assert np.allclose(net.offset[:6], 0.5 * (lo + hi)) and np.allclose(net.scale[[0, 3, 5]], 1.0 / np.pi)


def test_joints_with_several_dofs_are_rejected_naming_the_field():
    xml = _arm("continuous", "0 0 1").replace('name="j2" type="revolute"', 'name="j2" type="planar"')
    with pytest.raises(ModelError, match=r"'j2'.*JointModelPlanar.*nv=3.*robot.joints"):
        RobotModel.from_urdf_string(xml, "ee")
    # leaving it out of robot.joints locks it: the rest is a supported chain
    robot = RobotModel.from_urdf_string(xml, "ee", joints=["j1", "j3"])
    assert (robot.n, robot.nq) == (2, 3)
    with pytest.raises(ModelError, match="robot.locked: joint 'j2'.*only 1-DOF joints"):
        RobotModel.from_urdf_string(xml, "ee", joints=["j1", "j3"], locked={"j2": 0.1})


# ------------------------------------------------ continuous against revolute
def _arm(first: str, axis: str) -> str:
    """A 3-joint arm: j1 ``first`` (continuous or revolute, limits +-100) about ``axis``,
    j2 revolute about ``axis``, j3 prismatic along x."""
    def link(name, com):
        return (f'<link name="{name}"><inertial><origin xyz="{com}"/><mass value="1.5"/>'
                '<inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.04"/></inertial></link>')

    lim = '<limit lower="-100" upper="100" effort="100" velocity="10"/>'
    return f"""<robot name="arm"><link name="base"/>{link("l1", "0.25 0 0.02")}{link("l2", "0.2 0.01 0")}
      {link("l3", "0.1 0 0")}<link name="ee"/>
      <joint name="j1" type="{first}"><parent link="base"/><child link="l1"/><axis xyz="{axis}"/>{lim}</joint>
      <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/>
        <axis xyz="{axis}"/>{lim}</joint>
      <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0"/>
        <axis xyz="1 0 0"/>{lim}</joint>
      <joint name="jee" type="fixed"><parent link="l3"/><child link="ee"/><origin xyz="0.2 0 0"/></joint></robot>"""


AXES = {"aligned": "0 0 1", "unaligned": "0 0.6 0.8"}


def _pair(axis: str) -> tuple[RobotModel, RobotModel]:
    cont = RobotModel.from_urdf_string(_arm("continuous", axis), "ee")
    rev = RobotModel.from_urdf_string(_arm("revolute", axis), "ee")
    return cont, rev


def test_the_tiny_arm_has_the_joints_it_should():
    kinds = {}
    for name, axis in AXES.items():
        for robot in _pair(axis):
            kinds[name, robot.nq] = [robot.model.joints[i].shortname() for i in range(1, 4)]
    assert kinds["aligned", 4] == ["JointModelRUBZ", "JointModelRZ", "JointModelPX"]
    assert kinds["aligned", 3] == ["JointModelRZ", "JointModelRZ", "JointModelPX"]
    assert kinds["unaligned", 4][:2] == ["JointModelRevoluteUnboundedUnaligned", "JointModelRevoluteUnaligned"]
    assert kinds["unaligned", 3][0] == "JointModelRevoluteUnaligned"


THETA0 = np.array([np.pi - 0.05, 0.3, 0.05])  # j1 just below pi, turning up: it wraps
V0 = np.array([2.0, -1.0, 0.1])


def _tau(t):
    return np.array([1.0 * np.sin(5 * t), -0.5 * np.cos(3 * t), 2.0])  # [N m, N m, N]


def _far_plane() -> ContactEnvironment:
    return ContactEnvironment.plane([10.0, 0.0, 0.0], [1.0, 0.0, 0.0], 1e4)  # never touched


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit"])
@pytest.mark.parametrize("axis", AXES.values(), ids=AXES.keys())
def test_plant_on_a_continuous_joint_moves_as_on_a_revolute_one(axis, integrator):
    plants = [Plant(r, _far_plane(), r.from_chart(THETA0), V0, viscous=np.full(3, 0.1), substeps=2,
                    integrator=integrator) for r in _pair(axis)]
    dt, wrapped = 1e-3, False
    for k in range(500):
        tau = _tau(k * dt)
        for p in plants:
            p.step(tau, dt)
        (c, r) = plants
        theta_c, theta_r = c.robot.chart(c.q), r.robot.chart(r.q)
        assert np.allclose(wrap(theta_c - theta_r), 0.0, atol=1e-9, rtol=0)
        assert np.allclose(theta_c[1:], theta_r[1:], atol=1e-9, rtol=0)
        assert np.allclose(c.v, r.v, atol=1e-9, rtol=0)
        assert abs(np.hypot(c.q[0], c.q[1]) - 1.0) < 1e-12  # (cos, sin) stays on the circle
        if theta_r[0] > np.pi:  # the revolute angle passed pi: the chart wrapped
            wrapped = True
            assert -np.pi < theta_c[0] < 0
    assert wrapped


@pytest.mark.parametrize("case", ["wrap", "network"])
def test_nno_observes_a_continuous_joint_as_a_revolute_one(case):
    """Same estimates in the chart. Across the wrap the network is off (the revolute
    arm's network would see the unwrapped angle); away from it, it learns."""
    gamma, theta0 = (0.0, THETA0) if case == "wrap" else (5.0, np.array([0.2, 0.3, 0.05]))
    cfg = NNOConfig(K1=10.0, K2=400.0, gamma=gamma, rho=50.0, robust={"type": "sat", "phi": 1e-3}, model_term="nominal",
                    q_hat0=(theta0 + [0.05, -0.05, 0.01]).tolist(), rbf={"range": [-2, 2]})
    dt, out = 1e-3, []
    for robot in _pair(AXES["aligned"]):
        plant = Plant(robot, _far_plane(), robot.from_chart(theta0), V0 if case == "wrap" else 0.3 * V0)
        obs = cfg.build(ObserverContext(robot, dt, plant.q))
        est, err = [], []
        for k in range(1500):
            q, _ = plant.measure()
            q_hat, v_hat = obs.update(q)
            est.append(np.concatenate([robot.chart(q_hat), v_hat]))
            err.append(np.concatenate([robot.difference(q_hat, q), plant.v - v_hat]))
            tau = _tau(k * dt)
            obs.predict(q, tau, np.zeros(3), robot.terms(q, v_hat))
            plant.step(tau, dt)
        out.append((np.array(est), np.array(err), plant.robot.chart(plant.q)))
    (est_c, err_c, end_c), (est_r, err_r, end_r) = out
    if case == "wrap":
        assert end_r[0] > np.pi and end_c[0] == pytest.approx(wrap(end_r[0]), abs=1e-9)  # it crossed the wrap
    est_c[:, 0], est_r[:, 0] = wrap(est_c[:, 0]), wrap(est_r[:, 0])
    assert np.allclose(wrap(est_c - est_r), 0.0, atol=1e-8, rtol=0)
    assert np.allclose(err_c, err_r, atol=1e-8, rtol=0)
    rms = lambda e: float(np.sqrt(np.mean(e * e)))  # noqa: E731
    start, late = slice(0, 100), slice(1000, None)
    assert rms(err_c[late, :3]) < 0.1 * rms(err_c[start, :3])  # [rad or m]
    assert rms(err_c[late, 3:]) < 0.1 * rms(err_c[start, 3:])  # [rad/s]


# ------------------------------------------------------------ a closed loop
def kinova_config(duration: float = 0.3) -> dict:
    """NNO + HPFTC on the kinova: the tool presses 5 N on a plane 1 cm ahead of it."""
    robot = RobotModel.from_urdf(find_robot("kinova"), KINOVA_EE)
    T = robot.ee_placement(robot.from_chart(np.array(KINOVA_Q0)))
    ahead = T.rotation[:, 2]  # the tool frame's z axis, where it points
    rbf = {"layout": "ranges", "nodes": 20, "width": 0.5, "q_ranges": "limits", "v_range": [-1, 1]}
    return {
        "name": "kinova_plane",
        "robot": {"name": "kinova", "ee_frame": KINOVA_EE, "q0": KINOVA_Q0},
        "nominal": {"all_links": {"mass_scale": 1.1}},
        "environment": {"type": "plane", "point": (T.translation + 0.01 * ahead).tolist(),
                        "normal": ahead.tolist(), "stiffness": 1e4},
        "task": {"force": [{"type": "ramp", "start": 0.0, "end": 5.0, "t0": 0.0, "t1": 0.3}],
                 "position": T.translation.tolist()},
        "observer": {"type": "nno", "gamma": 50.0, "robust": {"type": "sat", "phi": 1e-3}, "rbf": rbf},
        # K_d dt / M0_ii about 0.15 at q0, and robust gains within the effort limits
        "controller": {"type": "hpftc", "K_d": [15.0, 60.0, 25.0, 5.0, 5.0, 0.1], "gamma": 50.0,
                       "rho": [2.0, 2.0, 2.0, 0.5, 0.5, 0.1], "robust": {"type": "sat", "phi": 1e-2},
                       "rbf": rbf, "K_np": 5.0},
        "simulation": {"duration": duration, "dt": 1e-3, "settle_time": 0.0},
    }


def test_kinova_closed_loop_runs_with_joint_values_per_dof(kinova):
    data = kinova_config()
    T = kinova.ee_placement(kinova.from_chart(np.array(KINOVA_Q0)))
    assert np.linalg.norm(T.translation[:2]) > 0.2  # the tool is out in front of the base
    sim = build_scenario(parse_config(data))
    assert sim.plant.q.shape == (9,)
    r = sim.run()
    m = compute_metrics(r)
    assert m["diverged"] is None and r.steps == 300
    for key in ("q", "q_hat", "q_tilde", "v", "v_hat", "tau"):
        assert r[key].shape == (300, 6), key
    assert np.allclose(r["q"][0], KINOVA_Q0, atol=1e-12)
    assert np.all(np.abs(r["q"] - KINOVA_Q0) < 0.1)  # it holds its posture
    assert np.linalg.norm(r["X"][-1] - r["X"][0]) < 0.01  # [m]: moving towards the plane, not away
    assert m["max_torque_ratio"] < 1.0
    assert m["rms_position_estimation_error"] < 1e-2 and np.allclose(
        np.linalg.norm(r["q_tilde"], axis=1), np.linalg.norm(wrap(r["q"] - r["q_hat"]), axis=1), atol=1e-9)


def test_kinova_config_errors_name_the_field():
    data = kinova_config()
    data["robot"]["q0"] = KINOVA_Q0 + [0.0, 0.0, 0.0]  # nq values instead of one per DOF
    with pytest.raises(ConfigError, match="robot.q0: expected a scalar or 6 values, got 9"):
        build_scenario(parse_config(data))
    data = kinova_config()
    data["observer"]["q_hat0"] = [0.0] * 9
    with pytest.raises(ConfigError, match="observer.q_hat0: expected a scalar or 6 values"):
        build_scenario(parse_config(data))
