"""The actual arm in MuJoCo (hpf_pin.plants.mujoco_model) against Pinocchio and the native plant.

On the actual models of the two-link arm, the UR5, the Panda (fingers locked) and the Kinova (three
continuous joints): MuJoCo's mass matrix and bias force agree with Pinocchio's CRBA and RNEA(q, v, 0) at
random states, and in free space, under one torque sequence, MuJoCo's RK4 and the native plant's give the
same joint trajectories.
"""

from __future__ import annotations

import numpy as np
import pytest

from hpf_pin.config import load_config
from hpf_pin.descriptions import find_robot
from hpf_pin.environment import ContactEnvironment
from hpf_pin.errors import ModelError
from hpf_pin.plant import Plant
from hpf_pin.robot import RobotModel
from hpf_pin.scenario import build_models

from .conftest import CONFIGS

mujoco = pytest.importorskip("mujoco")

from hpf_pin.plants.mujoco_model import BOUND, TOOL_SITE, arm_spec, build_arm, compile_spec  # noqa: E402

PRESETS = {"two_link": "paper_two_link.yaml", "ur5": "ur5_table.yaml", "panda": "panda_wall.yaml"}
ARMS = ["two_link", "ur5", "panda", "kinova"]


def _actual(name: str) -> tuple[RobotModel, str, dict]:
    """(the actual arm as the scenario builds it, its URDF text, its locked joints' values)."""
    if name == "kinova":  # no preset: the whole URDF (joints 1, 4 and 6 are continuous)
        path = find_robot("kinova")
        return RobotModel.from_urdf(path, "j2s6s200_end_effector"), path.read_text(), {}
    cfg = load_config(CONFIGS / PRESETS[name])
    return build_models(cfg).actual, cfg.urdf_path().read_text(), dict(cfg.robot.locked)


@pytest.fixture(scope="module", params=ARMS)
def arm(request):
    robot, xml, locked = _actual(request.param)
    return request.param, robot, xml, locked, build_arm(xml, robot, locked, source=request.param)


def _states(robot: RobotModel, k: int = 20, seed: int = 7):
    """k (q (nq,), v (n,)): joint values uniform in the URDF ranges (a continuous joint's in two turns),
    velocities in [-2, 2] rad/s."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.position_limits()
    lo = np.where(robot.position_limited, lo, -2 * np.pi)
    hi = np.where(robot.position_limited, hi, 2 * np.pi)
    return [(robot.from_chart(rng.uniform(lo, hi)), rng.uniform(-2.0, 2.0, robot.n)) for _ in range(k)]


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def test_mass_matrix_and_bias_force_agree_with_crba_and_rnea(arm):
    name, robot, _, _, marm = arm
    data = mujoco.MjData(marm.model)
    worst_M = worst_b = worst_site = 0.0
    for q, v in _states(robot):
        marm.set_state(data, q, v)
        mujoco.mj_forward(marm.model, data)
        worst_M = max(worst_M, _relative(marm.mass_matrix(data), robot.mass_matrix(q)))  # Frobenius
        worst_b = max(worst_b, _relative(marm.bias(data), robot.rnea(q, v, np.zeros(robot.n))))
        tool = robot.ee_placement(q)
        worst_site = max(worst_site, np.linalg.norm(data.site_xpos[marm.site] - tool.translation)
                         + np.linalg.norm(data.site_xmat[marm.site].reshape(3, 3) - tool.rotation))
    assert worst_M < 1e-8, f"{name}: mass matrix {worst_M:.2e}"
    assert worst_b < 1e-8, f"{name}: bias force {worst_b:.2e}"
    assert worst_site < 1e-12, f"{name}: tool site {worst_site:.2e}"


def test_the_model_has_only_the_arm(arm):
    name, robot, _, _, marm = arm
    m = marm.model
    assert (m.nq, m.nv, m.ngeom, m.nmesh, m.neq, m.nu, m.ntendon) == (robot.n, robot.n, 0, 0, 0, 0, 0)
    assert not np.any(m.dof_damping) and not np.any(m.dof_frictionloss) and not np.any(m.dof_armature)
    assert not np.any(m.jnt_stiffness)
    assert np.allclose(m.opt.gravity, robot.model.gravity.linear)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert list(marm.dofs) == list(range(robot.n))  # a serial chain: the same order, found by name
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, m.dof_jntid[d]) for d in marm.dofs]
    assert names == robot.joint_names
    assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, marm.site) == TOOL_SITE


def test_joint_limits_are_the_urdf_ranges_and_continuous_joints_have_none(arm):
    _, robot, xml, locked, marm = arm
    m = marm.model
    lo, hi = robot.position_limits()
    limited = robot.position_limited
    assert list(m.jnt_limited.astype(bool)) == list(limited)
    assert np.array_equal(m.jnt_range[limited], np.column_stack([lo, hi])[limited])
    free = compile_spec(arm_spec(xml, robot, locked, joint_limits=False))
    assert not np.any(free.jnt_limited)


def test_panda_urdf_damping_is_removed_and_the_fingers_are_fixed_at_their_locked_value():
    robot, xml, locked = _actual("panda")
    assert 'damping="0.003"' in xml and locked == {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}
    marm = build_arm(xml, robot, locked)
    shut = build_arm(xml, robot, {})  # the fingers at 0 m instead of 0.02 m: another inertia
    data, other = mujoco.MjData(marm.model), mujoco.MjData(shut.model)
    q, v = _states(robot, k=1)[0]
    for d, a in ((data, marm), (other, shut)):
        a.set_state(d, q, v)
        mujoco.mj_forward(a.model, d)
    M = robot.mass_matrix(q)
    assert _relative(marm.mass_matrix(data), M) < 1e-10
    assert _relative(shut.mass_matrix(other), M) > 1e-6


def test_point_masses_need_the_inertia_bound(arm):
    name, robot, xml, locked, _ = arm
    spec = arm_spec(xml, robot, locked)
    assert spec.compiler.boundinertia == spec.compiler.boundmass == BOUND <= 1e-10
    if name == "two_link":  # point masses: MuJoCo refuses them without the bounds, in one line
        spec.compiler.boundinertia = spec.compiler.boundmass = 0.0
        with pytest.raises(ModelError) as info:
            compile_spec(spec, "robot.urdf: two_link.urdf")
        text = str(info.value)
        assert "\n" not in text and text.startswith("robot.urdf: two_link.urdf: MuJoCo cannot compile the model: ")
        assert "mass and inertia of moving bodies must be larger than mjMINVAL" in text


_TRIANGLE = """<robot name="r"><link name="base"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="mid"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<link name="mid"/>
<joint name="j2" type="revolute"><parent link="mid"/><child link="l2"/><axis xyz="0 1 0"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<link name="l2"><inertial><origin xyz="1 0 0"/><mass value="1"/>
<inertia ixx="1" iyy="1" izz="2.0000005" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"""


def test_a_urdf_mujoco_refuses_is_one_line_with_mujocos_message():
    robot = RobotModel.from_urdf_string(_TRIANGLE, "l2")  # within Pinocchio's tolerance of the triangle inequality
    with pytest.raises(ModelError) as info:
        build_arm(_TRIANGLE, robot, source="robot.urdf: r.urdf")
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith("robot.urdf: r.urdf: MuJoCo cannot compile the model: "
                           "Error: inertia must satisfy A + B >= C")
    assert "Element name 'l2'" in text


def test_a_massless_link_between_two_joints_compiles():
    xml = _TRIANGLE.replace('izz="2.0000005"', 'izz="1"')
    robot = RobotModel.from_urdf_string(xml, "l2")
    marm = build_arm(xml, robot)
    data = mujoco.MjData(marm.model)
    q, v = _states(robot, k=1)[0]
    marm.set_state(data, q, v)
    mujoco.mj_forward(marm.model, data)
    assert _relative(marm.mass_matrix(data), robot.mass_matrix(q)) < 1e-10


# ------------------------------------------------------------------ open loop, free space
DT, SUBSTEPS, DURATION = 1e-3, 2, 1.0


def _start(robot: RobotModel, seed: int = 3) -> np.ndarray:
    """A configuration (nq,) in the middle half of each joint's range (a continuous joint's: anywhere)."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.position_limits()
    mid, half = 0.5 * (lo + hi), 0.25 * (hi - lo)
    theta = np.where(robot.position_limited, rng.uniform(mid - half, mid + half), rng.uniform(-np.pi, np.pi))
    return robot.from_chart(theta)


def _free_space(robot: RobotModel, q0: np.ndarray) -> ContactEnvironment:
    """A surface 100 m beyond the tool: the native plant never touches it."""
    X0 = robot.ee_position(q0)
    normal = np.zeros(robot.m)
    normal[0] = 1.0
    return ContactEnvironment.plane(X0 + 100.0 * normal, normal, 1e4, m=robot.m)


def test_open_loop_trajectories_agree_with_the_native_plant(arm):
    """Gravity compensation plus a sine per joint (amplitude 1 rad/s^2 times the joint's effective inertia
    1 / (M^-1)_jj at q0), held per control period, the same torques into both plants for 1 s: the joint
    values within 1e-5 rad (or m) all along, within the joints' ranges (the stops play no part)."""
    name, robot, _, _, marm = arm
    q0 = _start(robot)
    native = Plant(robot, _free_space(robot, q0), q0, np.zeros(robot.n), substeps=SUBSTEPS)
    m = marm.model
    m.opt.timestep = DT / SUBSTEPS
    data = mujoco.MjData(m)
    marm.set_state(data, q0, np.zeros(robot.n))
    amplitude = 1.0 / np.diag(np.linalg.inv(robot.mass_matrix(q0)))
    lo, hi = robot.position_limits()
    phase = np.arange(robot.n)
    worst, travel = 0.0, 0.0
    for k in range(int(round(DURATION / DT))):
        tau = robot.gravity(native.q) + amplitude * np.sin(2 * np.pi * k * DT + phase)
        native.step(tau, DT)
        data.qfrc_applied[marm.dofs] = tau
        mujoco.mj_step(m, data, nstep=SUBSTEPS)
        worst = max(worst, float(np.max(np.abs(robot.difference(native.q, marm.configuration(data))))))
        travel = max(travel, float(np.max(np.abs(robot.difference(q0, native.q)))))
        theta = robot.chart(native.q)
        assert not np.any(robot.position_limited & ((theta < lo) | (theta > hi))), f"{name}: a joint reached a limit"
    assert abs(data.time - DURATION) < 1e-9
    assert travel > 0.05, f"{name}: the arm hardly moved ({travel:.3g})"
    assert worst < 1e-5, f"{name}: the trajectories differ by {worst:.2e}"
