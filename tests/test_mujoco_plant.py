"""The MuJoCo plant (hpf_pin.plants.mujoco_plant) in free space: the native plant's interface and trajectories.

Each test drives the native plant and the MuJoCo plant with the same torques and compares their states;
the arms are the actual models of tests/test_mujoco_model.py.
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from hpf_pin.errors import ConfigError, DimensionError
from hpf_pin.plant import Plant
from hpf_pin.trajectories import Sine, VectorTrajectory

from .test_mujoco_model import DT, SUBSTEPS, _actual, _free_space, _start

pytest.importorskip("mujoco")

from hpf_pin.plants.mujoco_model import build_arm  # noqa: E402
from hpf_pin.plants.mujoco_plant import MujocoPlant  # noqa: E402


def _pair(name: str, v0: float = 0.0, **kw):
    """(robot, native plant, MuJoCo plant) of one actual arm, from the same q0 (middle of its ranges)."""
    robot, xml, locked = _actual(name)
    q0 = _start(robot)
    env = _free_space(robot, q0)
    v = np.full(robot.n, v0)
    native = Plant(robot, env, q0, v, **kw)
    mj = MujocoPlant(robot, build_arm(xml, robot, locked), env, q0, v, **kw)
    return robot, native, mj


def _drive(robot, plants, steps: int, gain: float = 1.0, measure: bool = True):
    """Gravity compensation (at the first plant's q) plus a sine per joint of ``gain`` rad/s^2 times the
    joint's effective inertia, into every plant; returns the largest |q (-) q_first| over the run."""
    first = plants[0]
    q0 = first.q
    amplitude = gain / np.diag(np.linalg.inv(robot.mass_matrix(q0)))
    phase = np.arange(robot.n)
    worst = 0.0
    for k in range(steps):
        tau = robot.gravity(first.q) + amplitude * np.sin(2 * np.pi * k * DT + phase)
        for p in plants:
            if measure:
                p.measure()
            p.step(tau, DT)
        for p in plants[1:]:
            worst = max(worst, float(np.max(np.abs(robot.difference(first.q, p.q)))))
    return worst


@pytest.mark.parametrize("name", ["ur5", "kinova"])
def test_viscous_friction_and_a_sine_disturbance_as_the_native_plant(name):
    """Viscous friction is MuJoCo's joint damping, the disturbance an applied force (its Simpson average
    per physics step): 1 s of the preset-sized terms stays within 1e-6 rad of the native plant."""
    robot, xml, locked = _actual(name)
    n = robot.n
    dist = VectorTrajectory([Sine(3.0 if j < 3 else 0.6, 5.0, 0.5 * j) for j in range(n)])  # [N m], ur5_table's
    kw = dict(viscous=np.linspace(5.0, 1.0, n), disturbance=dist, substeps=SUBSTEPS)
    _, native, mj = _pair(name, v0=0.5, **kw)
    assert np.allclose(mj.viscous, kw["viscous"]) and mj.disturbance is dist
    worst = _drive(robot, [native, mj], 1000)
    moved = float(np.max(np.abs(robot.difference(native.q0, native.q))))
    assert moved > 0.1
    assert worst < 1e-6, f"{name}: {worst:.2e}"
    _, bare, _ = _pair(name, v0=0.5, substeps=SUBSTEPS)  # without the terms: another trajectory
    _drive(robot, [bare], 1000)
    assert float(np.max(np.abs(robot.difference(bare.q, mj.q)))) > 1e-3


def test_semi_implicit_euler_is_mujocos_euler():
    robot, native, mj = _pair("ur5", v0=0.5, substeps=SUBSTEPS, integrator="semi_implicit")
    assert _drive(robot, [native, mj], 500) < 1e-8
    rk4 = _pair("ur5", v0=0.5, substeps=SUBSTEPS)[2]
    _drive(robot, [rk4], 500)
    assert float(np.max(np.abs(robot.difference(rk4.q, mj.q)))) > 1e-6  # the integrator is not RK4's
    with pytest.raises(ConfigError, match="plant.integrator: 'verlet' is not one of"):
        mj.integrator = "verlet"


def test_reset_state_setters_and_measurements():
    robot, native, mj = _pair("panda", v0=0.3, substeps=SUBSTEPS)
    q0, v0 = mj.q0.copy(), mj.v0.copy()
    _drive(robot, [mj], 50)
    assert mj.t == pytest.approx(50 * DT) and not np.allclose(mj.q, q0)
    q, F_e = mj.measure()
    X, J = mj.measured_kinematics()
    Xr, Jr, _ = robot.kinematics(q, np.zeros(robot.n), with_dJ=False)
    assert np.array_equal(F_e, np.zeros(robot.m)) and np.allclose(X, Xr) and np.allclose(J, Jr)
    q[:] = 0.0  # fresh arrays: the plant's state is untouched
    assert not np.allclose(mj.q, 0.0)
    mj.reset()
    assert mj.t == 0.0 and np.allclose(mj.q, q0) and np.array_equal(mj.v, v0)
    native.q, native.v = robot.integrate(q0, np.full(robot.n, 0.1)), np.full(robot.n, -0.2)
    mj.q, mj.v = native.q, native.v  # set by hand, as the stability check does
    mj.forget_measurement()
    assert _drive(robot, [native, mj], 100) < 1e-9
    assert np.array_equal(mj.true_velocity(), mj.v)
    with pytest.raises(DimensionError, match="plant.v: expected 7 joint velocities, got shape"):
        mj.v = np.zeros(6)
    with pytest.raises(DimensionError, match="plant.q: expected 7 coordinates"):
        mj.q = np.zeros(9)


def test_copies_and_pickles_run_the_same_trajectory():
    robot, _, mj = _pair("kinova", v0=0.3, substeps=SUBSTEPS)
    _drive(robot, [mj], 20)
    twins = [copy.deepcopy(mj), pickle.loads(pickle.dumps(mj))]
    for twin in twins:
        assert np.array_equal(twin.q, mj.q) and twin.t == mj.t
    assert _drive(robot, [mj] + twins, 100) == 0.0


def test_joint_limits_stop_the_arm_and_can_be_switched_off():
    """A torque pushing joint 1 of the two-link arm beyond its upper limit (3.14159 rad): MuJoCo's
    limit holds it within 1 % of a radian of it, as the native stop; without limits it goes through."""
    robot, xml, locked = _actual("two_link")
    q0 = robot.from_chart(np.array([3.0, 0.0]))
    env = _free_space(robot, q0)
    plants = [Plant(robot, env, q0, np.zeros(2)), MujocoPlant(robot, build_arm(xml, robot, locked), env, q0,
                                                              np.zeros(2))]
    tau = np.array([400.0, 0.0])  # [N m], beside gravity
    upper = robot.position_limits()[1][0]
    for plant in plants:
        for _ in range(500):
            plant.step(robot.gravity(plant.q) + tau, DT)
        assert upper < plant.q[0] < upper + 0.01, type(plant).__name__
    free = plants[1]
    free.reset()
    free.joint_limits = False
    assert not free.joint_limits
    for _ in range(500):
        free.step(robot.gravity(free.q) + tau, DT)
    assert free.q[0] > upper + 0.1


def test_a_diverging_run_stays_non_finite_and_writes_nothing(tmp_path, monkeypatch, capfd):
    """MuJoCo's automatic reset is off: an exploding state is not silently put back at q0. MuJoCo's warnings
    are counted, neither printed nor appended to MUJOCO_LOG.TXT in the working directory."""
    monkeypatch.chdir(tmp_path)
    robot, _, mj = _pair("ur5", substeps=SUBSTEPS)
    mj.step(np.full(robot.n, 1e300), DT)
    mj.step(np.full(robot.n, 1e300), DT)
    assert not np.all(np.isfinite(mj.v))
    assert sum(int(w.number) for w in mj._data.warning) > 0
    assert list(tmp_path.iterdir()) == []
    out = capfd.readouterr()
    assert "WARNING" not in out.out + out.err
