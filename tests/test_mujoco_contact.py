"""The MuJoCo plant's compliant surface (hpf_pin.plants.mujoco_contact) against the native plant's spring.

A plate on the environment's spring, touched through a small frictionless tool sphere: contact starts
where the native plane is, a steady press gives the native depth and force, and the closed-loop presets
give the native plant's metrics.
"""

from __future__ import annotations

import numpy as np
import pytest

from hpf_pin.config import load_config
from hpf_pin.environment import ContactEnvironment
from hpf_pin.errors import ConfigError
from hpf_pin.metrics import compute_metrics
from hpf_pin.robot import RobotModel
from hpf_pin.scenario import build_scenario

from .conftest import CONFIGS

pytest.importorskip("mujoco")

from hpf_pin.plants.mujoco_contact import PLATE_OMEGA_H, auto_plate_mass, plane_of  # noqa: E402
from hpf_pin.plants.mujoco_plant import build_mujoco_plant  # noqa: E402

DT = 1e-3


def _scenario(name: str):
    cfg = load_config(CONFIGS / f"{name}.yaml")
    return cfg, build_scenario(cfg)


def _mujoco(cfg, sim, robot=None, env=None, **kw):
    """The MuJoCo plant of a scenario's native plant (same arm, terms, surface)."""
    native = sim.plant
    robot = native.robot if robot is None else robot
    pc = cfg.plant
    terms = dict(viscous=native.viscous.copy(), coulomb=native.coulomb.copy(), disturbance=native.disturbance,
                 integrator=pc.integrator)
    terms.update(kw)
    return build_mujoco_plant(cfg.urdf_path().read_text(), robot, sim.env if env is None else env, native.q0,
                              native.v0, dict(cfg.robot.locked), dt=sim.dt, substeps=pc.substeps,
                              joint_limits=pc.joint_limits, **terms)


def _at_depth(robot: RobotModel, q0: np.ndarray, normal: np.ndarray, point: np.ndarray, depth: float):
    """A configuration near q0 with the tool at ``depth`` [m] beyond the plane (Newton steps along J^+ n)."""
    q = q0.copy()
    for _ in range(20):
        X = robot.ee_position(q)
        J = robot.jacobian(q)
        error = depth - float(normal @ (X - point))
        q = robot.integrate(q, np.linalg.pinv(J) @ (error * normal))
    return q


@pytest.fixture(scope="module")
def ur5():
    cfg, sim = _scenario("ur5_table")
    return cfg, sim, _mujoco(cfg, sim)


def test_contact_starts_where_the_native_plane_is_and_pushes_as_its_spring(ur5):
    """The tool set 1 mm short of the plane, then 1 and 2 mm beyond it (the plate follows it, as when q is
    set by hand): no force, then the native plant's k depth within 1 %."""
    _, sim, mj = ur5
    native, env = sim.plant, sim.env
    normal, k = env.U_s[:, 0], float(env.U_s[:, 0] @ env.K_e @ env.U_s[:, 0])
    for depth in (-1e-3, 1e-3, 2e-3):
        q = _at_depth(native.robot, native.q0, normal, env.X_e, depth)
        for plant in (native, mj):
            plant.q, plant.v = q, np.zeros(native.robot.n)
            plant.forget_measurement()
        F_native, F_mj = native.measure()[1], mj.measure()[1]
        assert float(normal @ F_native) == pytest.approx(max(k * depth, 0.0), rel=1e-6, abs=1e-9)
        if depth < 0:
            assert np.array_equal(F_mj, np.zeros(3))
        else:
            assert np.linalg.norm(F_mj - F_native) < 0.01 * k * depth, (depth, F_mj, F_native)
    native.reset()
    mj.reset()


def test_a_steady_press_reaches_the_native_depth_and_force(ur5):
    """Gravity compensation plus J^T (30 N along the normal), joints damped: after 1.5 s both plants press
    30 N, at depths 3 mm within 1 um of each other (the near-rigid contact's penetration)."""
    cfg, sim, _ = ur5
    native = sim.plant
    env, n = sim.env, native.robot.n
    normal = env.U_s[:, 0]
    mj = _mujoco(cfg, sim, viscous=np.full(n, 20.0), disturbance=None)
    saved = native.viscous.copy(), native.disturbance
    native.viscous, native.disturbance = np.full(n, 20.0), None
    try:
        depths = []
        for plant in (native, mj):
            plant.reset()
            for _ in range(1500):
                plant.measure()
                _, J = plant.measured_kinematics()
                plant.step(native.robot.gravity(plant.q) + J.T @ (30.0 * normal), DT)
            _, F = plant.measure()
            X, _ = plant.measured_kinematics()
            assert float(normal @ F) == pytest.approx(30.0, rel=1e-4)
            depths.append(float(normal @ (X - env.X_e)))
        assert depths[0] == pytest.approx(3e-3, rel=1e-4)
        assert abs(depths[1] - depths[0]) < 1e-6
    finally:
        native.viscous, native.disturbance = saved
        native.reset()


def test_free_space_environment_switches_the_contact_off_and_back(ur5):
    _, sim, mj = ur5
    robot, env = mj.robot, sim.env
    q = _at_depth(robot, mj.q0, env.U_s[:, 0], env.X_e, 2e-3)
    mj.q = q
    assert np.linalg.norm(mj.measure()[1]) > 10.0

    class NoContact:  # what the stability check assigns: an environment without a surface
        m, D_e = 3, None

    mj.env = NoContact()
    mj.q = q
    assert np.array_equal(mj.measure()[1], np.zeros(3))
    mj.env = env
    mj.q = q
    assert np.linalg.norm(mj.measure()[1]) > 10.0
    other = ContactEnvironment.plane(env.X_e + 0.1, env.U_s[:, 0], 1e4)
    with pytest.raises(ConfigError, match="the MuJoCo plant's surface is part of its model"):
        mj.env = other
    mj.reset()


def test_a_stiffness_matrix_or_a_surface_that_pulls_is_refused(ur5):
    _, sim, mj = ur5
    robot, q0 = mj.robot, mj.q0
    matrix = ContactEnvironment(np.diag([1e4, 1e4, 0.0]), sim.env.X_e)
    with pytest.raises(ConfigError) as info:
        plane_of(matrix, robot, q0)
    assert "\n" not in str(info.value) and "needs a plane (environment.type: plane)" in str(info.value)
    pulling = ContactEnvironment.plane(sim.env.X_e, sim.env.U_s[:, 0], 1e4, unilateral=False)
    with pytest.raises(ConfigError, match="environment.unilateral: false: a MuJoCo contact only pushes"):
        plane_of(pulling, robot, q0)


def test_the_plate_mass_follows_the_spring_and_the_step():
    cfg, sim = _scenario("ur5_table")
    plane = plane_of(sim.env, sim.plant.robot, sim.plant.q0)
    h = sim.dt / cfg.plant.substeps
    m = auto_plate_mass(plane, h)
    assert plane.stiffness == pytest.approx(1e4) and np.allclose(plane.normal, [0, 0, -1])
    assert np.sqrt(plane.stiffness / m) * h == pytest.approx(PLATE_OMEGA_H)  # 1.1 g at 1e4 N/m and 0.5 ms
    assert 1.0e-3 < m < 1.2e-3  # [kg]


def test_a_pose_task_reports_the_force_in_its_position_rows():
    cfg, sim = _scenario("ur5_table")
    pose = RobotModel.from_urdf(cfg.urdf_path(), "tool0", task="pose")
    env6 = ContactEnvironment.plane(sim.env.X_e, sim.env.U_s[:, 0], 1e4, m=6)
    mj = _mujoco(cfg, sim, robot=pose, env=env6)
    q = _at_depth(sim.plant.robot, mj.q0, sim.env.U_s[:, 0], sim.env.X_e, 2e-3)
    mj.q = q
    F = mj.measure()[1]
    assert F.shape == (6,) and np.array_equal(F[3:], np.zeros(3))
    assert F[2] == pytest.approx(-20.0, rel=0.01)  # 20 N along the downward normal


def _press(mj, robot, normal: np.ndarray, tangent: np.ndarray, push: float, along: float, steps: int = 1500):
    """Gravity compensation plus J^T (push normal), and from period 500 on also J^T (along tangent) [N]; returns
    (F_e, the tool's travel along the tangent [m] since period 500)."""
    for k in range(steps):
        mj.measure()
        X, J = mj.measured_kinematics()
        if k == 500:
            X0 = X.copy()
        f = push * normal + (along * tangent if k >= 500 else 0.0)
        mj.step(robot.gravity(mj.q) + J.T @ f, DT)
    F = mj.measure()[1]
    X, _ = mj.measured_kinematics()
    return F, float(tangent @ (X - X0))


@pytest.mark.parametrize("mu", [1.0, 0.2])
def test_a_rigid_surface_pushes_back_and_holds_or_lets_slide_by_its_friction(ur5, mu):
    """30 N pressed on ur5_table's table, then 10 N along x: with mu = 1 the friction holds the tool (MuJoCo's
    soft friction lets it creep a few millimetres) and takes nearly all of the 10 N; with mu = 0.2 it
    slides, braked by mu times the normal force."""
    cfg, sim, _ = ur5
    robot, env, n = sim.plant.robot, sim.env, sim.plant.robot.n
    normal, tangent = env.U_s[:, 0], np.array([1.0, 0.0, 0.0])
    mj = _mujoco(cfg, sim, viscous=np.full(n, 20.0), disturbance=None, contact="rigid", mu=mu)
    assert mj.arm.model.nv == n  # no plate: the surface is fixed
    mj.q = _at_depth(robot, mj.q0, normal, env.X_e, -1e-3)
    assert np.array_equal(mj.measure()[1], np.zeros(3))  # 1 mm short of the native plane: no contact
    F, travel = _press(mj, robot, normal, tangent, 30.0, 10.0)
    F_n, F_t = float(normal @ F), float(tangent @ F)
    assert 28.0 < F_n < 34.0
    if mu == 1.0:
        assert 8.0 < F_t < 10.5 and abs(travel) < 5e-3
    else:
        assert F_t == pytest.approx(mu * F_n, rel=0.02) and travel > 10e-3


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_two_link", "ur5_table", "panda_wall"])
def test_closed_loop_presets_on_the_compliant_plate_match_the_native_plant(name):
    """The whole 10 s preset on either plant: RMS force and position errors within 5 % of the native plant's,
    the contact-force traces within an RMS of 5 % of max |F_d|."""
    cfg, sim = _scenario(name)
    native = sim.run()
    sim.plant = _mujoco(cfg, sim)
    mujoco_run = sim.run()
    a, b = compute_metrics(native), compute_metrics(mujoco_run)
    assert mujoco_run.diverged is None
    for key in ("rms_force_error", "rms_position_error"):
        assert abs(b[key] - a[key]) <= 0.05 * a[key], (key, a[key], b[key])
    F_d = np.max(np.abs(native.arrays["F_d"]))
    trace = np.sqrt(np.mean(np.sum((native.arrays["F_e"] - mujoco_run.arrays["F_e"]) ** 2, axis=1)))
    assert trace <= 0.05 * F_d


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["implicit", "implicitfast"])
def test_mujocos_implicit_integrators_agree_with_rk4_on_a_preset(integrator):
    """ur5_table on the compliant plate, 10 s: MuJoCo's first-order implicit integrators give RMS force and
    position errors within 5 % of RK4's (docs/plants.md measures 3.5 % and 2.5 %) and a contact-force trace
    within an RMS of 1 % of max |F_d| (measured 0.17 %); the integrator is not RK4 (the traces differ)."""
    cfg, sim = _scenario("ur5_table")
    runs = {}
    for name in ("rk4", integrator):
        pc = cfg.plant.model_copy(update={"engine": "mujoco", "integrator": name})
        runs[name] = build_scenario(cfg.model_copy(update={"plant": pc})).run()
    a, b = compute_metrics(runs["rk4"]), compute_metrics(runs[integrator])
    assert runs[integrator].diverged is None
    for key in ("rms_force_error", "rms_position_error"):
        assert abs(b[key] - a[key]) <= 0.05 * a[key], (key, a[key], b[key])
    F_d = np.max(np.abs(runs["rk4"].arrays["F_d"]))
    trace = np.sqrt(np.mean(np.sum((runs["rk4"].arrays["F_e"] - runs[integrator].arrays["F_e"]) ** 2, axis=1)))
    assert 1e-6 * F_d < trace <= 0.01 * F_d


def test_the_stability_check_linearises_the_mujoco_loop_as_the_native_one():
    """The check sets states by hand and differentiates the period map: the plate follows the tool, so the
    map is a function of the loop's state; the spectral radii in contact and in free space agree."""
    from hpf_pin.stability import check_stability

    cfg, sim = _scenario("ur5_table")
    native = check_stability(sim)
    mujoco_cfg = cfg.model_copy(update={"plant": cfg.plant.model_copy(update={"engine": "mujoco"})})
    mj = check_stability(build_scenario(mujoco_cfg))
    assert native.settled and mj.settled and mj.stable == native.stable
    assert abs(mj.spectral_radius - native.spectral_radius) < 1e-5
    assert abs(mj.free_space_radius - native.free_space_radius) < 1e-6
    assert mj.contact_force[0] == pytest.approx(native.contact_force[0], rel=1e-4)
