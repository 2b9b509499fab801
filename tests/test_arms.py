"""Model properties and closed loops on several arms: the two-link, a UR5, a Panda and a Kinova.

The arms' URDFs are example-robot-data's, found through the installed distribution.
Finite differences move q on the joint manifold (``RobotModel.integrate``): the Kinova
has continuous joints.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hpf_pin.config import load_config, parse_config
from hpf_pin.descriptions import find_robot, package_dirs_for
from hpf_pin.errors import ConfigError, FrameNotFound, ModelError
from hpf_pin.linalg import damped_pinv
from hpf_pin.metrics import compute_metrics
from hpf_pin.robot import RobotModel
from hpf_pin.scenario import build_scenario

from .conftest import CONFIGS, PAPER_GRAVITY, TWO_LINK

PANDA_JOINTS = [f"panda_joint{i}" for i in range(1, 8)]


def _robot(name: str, task: str = "position") -> RobotModel:
    if name == "two_link":
        return RobotModel.from_urdf(TWO_LINK, "ee", gravity=PAPER_GRAVITY, task_axes=["x", "y"], task=task)
    if name == "ur5":
        return RobotModel.from_urdf(find_robot("ur5"), "tool0", task=task)
    if name == "panda":
        return RobotModel.from_urdf(find_robot("panda"), "panda_hand_tcp", joints=PANDA_JOINTS, task=task)
    if name == "kinova":
        return RobotModel.from_urdf(find_robot("kinova"), "j2s6s200_end_effector", task=task)
    raise ValueError(name)


ROBOTS = [("two_link", "position"), ("ur5", "position"), ("ur5", "pose"), ("panda", "position"),
          ("panda", "pose"), ("kinova", "position")]


@pytest.fixture(scope="module", params=ROBOTS, ids=lambda p: f"{p[0]}-{p[1]}")
def arm(request):
    robot = _robot(*request.param)
    if request.param[1] == "pose":  # a reference away from the identity, to exercise Jlog3
        robot.set_orientation_reference(pin.utils.rpyToMatrix(0.3, -0.2, 0.5))
    return robot


def _samples(robot, k=6, seed=0):
    """(q (nq,), v (n,)) pairs, q from random joint values within the limits (at most +-2.5)."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.position_limits()
    lo, hi = np.maximum(lo, -2.5), np.minimum(hi, 2.5)
    return [(robot.from_chart(rng.uniform(lo, hi)), rng.uniform(-1.5, 1.5, robot.n)) for _ in range(k)]


def test_inverse_dynamics_matches_rnea(arm):
    for q, v in _samples(arm):
        a = np.random.default_rng(1).normal(size=arm.n)
        t = arm.terms(q, v)
        assert np.allclose(t.M @ a + t.C @ v + t.G, pin.rnea(arm.model, arm.model.createData(), q, v, a), atol=1e-8)
        assert np.allclose(t.M, t.M.T) and np.linalg.eigvalsh(t.M).min() > 0


def test_mdot_minus_2c_is_skew(arm):
    eps = 1e-6
    for q, v in _samples(arm):
        dM = (arm.mass_matrix(arm.integrate(q, eps * v)) - arm.mass_matrix(arm.integrate(q, -eps * v))) / (2 * eps)
        S = dM - 2 * arm.coriolis_matrix(q, v)
        assert np.allclose(S, -S.T, atol=1e-5)


def test_task_jacobian_and_derivative_by_finite_differences(arm):
    eps = 1e-6
    for q, v in _samples(arm):
        X, J, dJ = arm.kinematics(q, v)
        assert J.shape == (arm.m, arm.n)
        J_fd = np.column_stack([(arm.ee_position(arm.integrate(q, eps * e))
                                 - arm.ee_position(arm.integrate(q, -eps * e))) / (2 * eps) for e in np.eye(arm.n)])
        assert np.allclose(J, J_fd, atol=1e-6)
        dJ_fd = (arm.jacobian(arm.integrate(q, eps * v)) - arm.jacobian(arm.integrate(q, -eps * v))) / (2 * eps)
        assert np.allclose(dJ, dJ_fd, atol=1e-4)
        # independently of any Jacobian code: along q(t) = q (+) (v t + a t^2 / 2),
        # d2X/dt2 = J a + dJ v, with d2X/dt2 from second differences of X = L(q)
        # (every joint's chart value moves by v t + a t^2 / 2, continuous ones too)
        a = np.random.default_rng(2).normal(size=arm.n)
        h = 1e-4
        Xs = [arm.ee_position(arm.integrate(q, v * s + 0.5 * a * s * s)) for s in (-h, 0.0, h)]
        ddX = (Xs[0] - 2 * Xs[1] + Xs[2]) / (h * h)
        assert np.allclose(ddX, J @ a + dJ @ v, atol=2e-4)


def test_null_space_projector_identities(arm):
    for q, _ in _samples(arm):
        J = arm.jacobian(q)
        Jp = damped_pinv(J)
        Jm = np.eye(arm.n) - Jp @ J
        assert np.allclose(J @ Jm, 0, atol=1e-8)  # J J- = 0
        assert np.allclose(Jm @ Jm, Jm, atol=1e-8)  # idempotent
        assert np.linalg.matrix_rank(Jm, tol=1e-8) == arm.n - arm.m
        # damping keeps J+ bounded near a singularity and tends to the plain inverse
        assert np.allclose(damped_pinv(J, 1e-6), Jp, atol=1e-6)


def test_pose_task_orientation_is_the_so3_log():
    robot = _robot("ur5", "pose")
    q = np.array([0.1, -1.2, 1.4, -1.5, -1.4, 0.3])
    R0 = robot.ee_placement(q).rotation
    robot.set_orientation_reference(R0)
    assert np.allclose(robot.ee_position(q)[3:], 0, atol=1e-12)
    dq = np.zeros(6)
    dq[5] = 0.1  # wrist 3 turns about the tool's own axis
    r = robot.ee_position(robot.integrate(q, dq))[3:]
    assert np.linalg.norm(r) == pytest.approx(0.1, rel=1e-9)
    J6 = pin.computeFrameJacobian(robot.model, robot.model.createData(), q, robot.ee_frame_id,
                                  pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    axis = J6[3:, 5] / np.linalg.norm(J6[3:, 5])  # wrist 3's axis in world coordinates
    assert np.allclose(r, 0.1 * axis, atol=1e-9)  # the rotation vector, in world axes


def test_robots_by_name_resolve_their_meshes():
    path = find_robot("ur5")
    assert path.name == "ur5_robot.urdf" and path.is_file()
    model = pin.buildModelFromUrdf(str(path))
    geom = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.VISUAL, package_dirs=package_dirs_for(path))
    files = [g.meshPath for g in geom.geometryObjects if g.meshPath]
    assert len(files) >= 6 and all(__import__("os").path.isfile(f) for f in files)
    with pytest.raises(ConfigError, match="not an example-robot-data robot.*ur5"):
        find_robot("not_a_robot")


def test_tree_needs_a_joint_list_and_bad_lists_are_named():
    with pytest.raises(ModelError, match="not a serial chain.*robot.joints"):
        RobotModel.from_urdf(find_robot("panda"), "panda_hand_tcp")
    with pytest.raises(ModelError, match=r"robot.joints: 'panda_joint9' is not a joint.*panda_joint1"):
        RobotModel.from_urdf(find_robot("panda"), "panda_hand_tcp", joints=PANDA_JOINTS[:6] + ["panda_joint9"])
    with pytest.raises(ModelError, match="robot.locked.*also in robot.joints"):
        RobotModel.from_urdf(find_robot("panda"), "panda_hand_tcp", joints=PANDA_JOINTS,
                             locked={"panda_joint7": 0.0})
    with pytest.raises(FrameNotFound, match="tool9.*tool0"):
        RobotModel.from_urdf(find_robot("ur5"), "tool9")
    panda = _robot("panda")
    assert panda.n == 7 and panda.joint_names == PANDA_JOINTS


def test_locked_joints_keep_their_value():
    a = RobotModel.from_urdf(find_robot("panda"), "panda_leftfinger", joints=PANDA_JOINTS,
                             locked={"panda_finger_joint1": 0.04})
    b = RobotModel.from_urdf(find_robot("panda"), "panda_leftfinger", joints=PANDA_JOINTS,
                             locked={"panda_finger_joint1": 0.0})
    q = np.zeros(7)
    assert np.linalg.norm(a.ee_position(q) - b.ee_position(q)) == pytest.approx(0.04, abs=1e-9)


def _short(name, duration, **sim):
    cfg = load_config(CONFIGS / name)
    data = cfg.model_dump(mode="json")
    data["simulation"].update(duration=duration, **sim)
    return parse_config(data, cfg.base_dir)


@pytest.mark.slow
def test_ur5_approaches_makes_contact_and_meets_its_bounds():
    """Issue 3 bounds (1 N, 0.5 mm, no torque above the URDF limits) over [contact + 2 s, 5 s]."""
    cfg = _short("ur5_table.yaml", 5.0)
    assert cfg.observer.type == "nno"
    r = build_scenario(cfg).run()
    m = compute_metrics(r)
    assert m["diverged"] is None
    # the tool starts 2 cm above the table: no force, then contact within the first second
    assert 0.2 < m["contact_time"] < 1.0
    before = r["t"] < m["contact_time"]
    assert np.all(r["F"][before] == 0) and r["X"][0, 2] - cfg.environment.point[2] == pytest.approx(0.02, abs=1e-4)
    assert m["rms_force_error"] <= 1.0
    assert m["rms_position_error"] <= 0.5e-3
    assert m["max_torque_ratio"] <= 1.0 and m["torque_limit_steps"] == 0


@pytest.mark.slow
def test_panda_redundant_wall_meets_the_same_bounds():
    m = compute_metrics(build_scenario(_short("panda_wall.yaml", 4.0)).run())
    assert m["diverged"] is None and m["contact_time"] < 1.0
    assert m["rms_force_error"] <= 1.0 and m["rms_position_error"] <= 0.5e-3
    assert m["max_torque_ratio"] <= 1.0


def test_singularity_warns_once(paper_cfg):
    data = paper_cfg.model_dump(mode="json")
    data["robot"]["q0"] = [0.0, 1e-4]  # stretched out: the two-link Jacobian is singular
    data["observer"]["q_hat0"] = data["robot"]["q0"]
    data["environment"]["point"] = [3.0, 0.0]  # out of reach: no contact
    data["simulation"].update(duration=0.05, singularity_threshold=1e-2)
    data["controller"]["damping"] = 0.05
    with pytest.warns(RuntimeWarning, match="near a singularity") as rec:
        r = build_scenario(parse_config(data, paper_cfg.base_dir)).run()
    assert len([w for w in rec if "singularity" in str(w.message)]) == 1
    assert r.arrays["manipulability"][0] < 1e-2 and np.all(np.isfinite(r["tau"]))


def test_torque_limits_are_reported_and_clipped(tmp_path, paper_cfg):
    urdf = tmp_path / "weak.urdf"
    urdf.write_text(TWO_LINK.read_text().replace('effort="1000"', 'effort="60"'))
    data = paper_cfg.model_dump(mode="json")
    data["robot"]["urdf"] = str(urdf)
    data["simulation"]["duration"] = 0.5
    with pytest.warns(RuntimeWarning, match="torque limit hit.*not clipped"):
        m = compute_metrics(build_scenario(parse_config(data, tmp_path)).run())
    assert m["max_torque_ratio"] > 1.0 and m["torque_limit_steps"] > 0
    data["simulation"]["clip_torque"] = True
    with pytest.warns(RuntimeWarning, match=r"\(clipped\)"):
        r = build_scenario(parse_config(data, tmp_path)).run()
    assert np.max(np.abs(r["tau"])) <= 60.0 + 1e-9 and np.max(np.abs(r["tau_cmd"])) > 60.0


def test_ur5_needs_the_newest_measurement_in_the_observer():
    """With x~1 from q_k-1 the estimate lags a period and the UR5's loop oscillates."""
    out = {}
    for innovation in ("current", "previous"):
        cfg = _short("ur5_table.yaml", 1.0)
        data = cfg.model_dump(mode="json")
        data["observer"]["innovation"] = innovation
        out[innovation] = compute_metrics(build_scenario(parse_config(data, cfg.base_dir)).run())
    assert (out["previous"]["rms_velocity_estimation_error_full"]
            > 10 * out["current"]["rms_velocity_estimation_error_full"])


@pytest.mark.parametrize("K_np", [0.0, 5.0])
def test_redundant_sliding_variable_is_eq40_with_its_null_space_term(K_np):
    """On the 7-joint Panda (J- != 0): s^ = J+ (K+ E^_F + K- E^_X) + J- (e^_x2 + K_np e_x1)."""
    cfg = _short("panda_wall.yaml", 0.01)
    data = cfg.model_dump(mode="json")
    data["controller"].update(K_np=K_np, damping=0.0)
    sim = build_scenario(parse_config(data, cfg.base_dir))
    q = np.array(cfg.robot.q0) + 0.05
    v = np.linspace(-0.2, 0.3, 7)
    terms = sim.nominal.terms(q, v)
    ref = sim.refs(0.4)
    F = np.array([12.0])
    sl = sim.controller.reference(q, v, F, terms, ref)
    env, c = sim.env, sim.controller
    E_F = env.K @ terms.J @ v - ref.dF_d + c.K_fp * (F - ref.F_d)
    E_X = terms.J @ v - ref.dX_d + c.K_pp * (terms.X - ref.X_d)
    null = sl.Jm @ (v - ref.dx_d + K_np * sim.nominal.difference(sim.nominal.from_chart(ref.x_d), q))
    assert np.linalg.norm(null) > 1e-3  # the null-space branch is exercised
    np.testing.assert_allclose(sl.s_hat, sl.Jp @ (env.K_plus @ E_F + env.K_minus @ E_X) + null, atol=1e-9)
    np.testing.assert_allclose(terms.J @ sl.Jm, 0.0, atol=1e-9)
