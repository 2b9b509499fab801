"""Eq. (1) term by term, against the paper's two-link arm in closed form.

    M(q) ddq + C(q, dq) dq + G(q) + F_n(dq) + tau_d(t) = tau - J^T(q) F_e(q)          (1)

M, C, G are ``eq61`` (conftest); the tip position and Jacobian, the wall's force, the
friction and the disturbance are written here, without Pinocchio. Each term is switched
on alone (friction viscous, friction Coulomb, disturbance, contact, none), so that a
dropped term or a flipped sign in the plant fails the test of that term:
``Plant.acceleration``, one ``Plant.step`` of each integrator (semi-implicit Euler on the
numpy path, RK4 on the compiled path of :mod:`hpf_pin.kernels.plant`) from a known state
over a short period, and the paper's plant as the config builds it.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from hpf_pin.config import CONFIG_DIR, parse_config
from hpf_pin.environment import ContactEnvironment
from hpf_pin.plant import Plant
from hpf_pin.scenario import build_scenario
from hpf_pin.trajectories import Sine, VectorTrajectory

from .conftest import eq61

# The actual arm (ERRATA 12, 13): point masses at the link tips, gravity -9.8 along y.
L1, L2 = 1.0, 1.0  # [m]
M1, M2 = 10.0, 8.0  # [kg]
GRAVITY = 9.8  # [m/s^2]
K_WALL, X_WALL = 2000.0, 1.0  # [N/m], [m]: the wall x = 1 m, unilateral

Q_CONTACT = np.array([1.04, -2.07])  # [rad]: the tip 21 mm into the wall (42 N)
Q_FREE = np.array([1.2, -2.3])  # [rad]: the tip 184 mm off the wall (a spring would pull 368 N)
V0 = np.array([0.7, -1.3])  # [rad/s]
TAU = np.array([15.0, -4.0])  # [N m]
T0 = 0.37  # [s]
VISCOUS = np.array([5.0, 3.0])  # [N m s/rad] (ERRATA 6)
COULOMB = np.array([2.0, 1.5])  # [N m]
SINE = (np.array([2.5, -1.5]), np.array([5.0, 3.0]), np.array([0.4, 0.0]))  # amplitude [N m], omega, phase

# term -> (state, plant keyword arguments, closed-form keyword arguments). "none" is M, C, G
# alone with the tip off the wall: its "term" is the unilateral clip (a wall that pulled shows).
CASES = {
    "none": (Q_FREE, {}, {}),
    "viscous": (Q_FREE, {"viscous": VISCOUS}, {"viscous": VISCOUS}),
    "coulomb": (Q_FREE, {"coulomb": COULOMB}, {"coulomb": COULOMB}),
    "disturbance": (Q_FREE, {"disturbance": VectorTrajectory([Sine(a, w, p) for a, w, p in zip(*SINE)])},
                    {"disturbance": lambda t: SINE[0] * np.sin(SINE[1] * t + SINE[2])}),
    "contact": (Q_CONTACT, {}, {}),
}


# ------------------------------------------------------------------ the closed form
def tip(q):
    """X = L(q) [m] of the two-link arm."""
    return np.array([L1 * np.cos(q[0]) + L2 * np.cos(q[0] + q[1]), L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1])])


def tip_jacobian(q):
    """J(q) = dX/dq [m/rad]."""
    s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])


def wall_force(q):
    """F_e [N] (x, y): the unilateral spring of the wall x = 1 m."""
    return np.array([K_WALL * max(tip(q)[0] - X_WALL, 0.0), 0.0])


def eq1(t, q, v, tau, viscous=None, coulomb=None, disturbance=None, contact=True):
    """ddq [rad/s^2] of Eq. (1) in closed form; ``disturbance`` is tau_d(t) [N m]."""
    M, C, G = eq61(q, v, M1, M2, L1, L2, GRAVITY)
    rhs = tau - C @ v - G
    if viscous is not None:
        rhs = rhs - viscous * v
    if coulomb is not None:
        rhs = rhs - coulomb * np.sign(v)
    if disturbance is not None:
        rhs = rhs - disturbance(t)
    if contact:
        rhs = rhs - tip_jacobian(q).T @ wall_force(q)
    return np.linalg.solve(M, rhs)


def semi_implicit(f, t, q, v, dt):
    """One step: v += dt a(t, q, v), then q += dt v."""
    v = v + dt * f(t, q, v)
    return q + dt * v, v


def rk4(f, t, q, v, h):
    """One classical RK4 step of (dq, dv) = (v, a(t, q, v))."""
    a1 = f(t, q, v)
    q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
    a2 = f(t + 0.5 * h, q2, v2)
    q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
    a3 = f(t + 0.5 * h, q3, v3)
    q4, v4 = q + h * v3, v + h * a3
    a4 = f(t + h, q4, v4)
    return q + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4), v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)


# ------------------------------------------------------------------------ the plant
def wall():
    return ContactEnvironment.plane([X_WALL, 0.0], [1.0, 0.0], K_WALL, unilateral=True)


def plant_for(robot, q, plant_kw, integrator="semi_implicit", substeps=1):
    plant = Plant(robot, wall(), q, V0, substeps=substeps, integrator=integrator, **plant_kw)
    plant.t = T0
    return plant


def term_effect(case, q, v, t=T0):
    """ddq(with the term) - ddq(without it) [rad/s^2] in the closed form."""
    _, _, ref_kw = CASES[case]
    if case == "contact":
        return eq1(t, q, v, TAU) - eq1(t, q, v, TAU, contact=False)
    if case == "none":  # the pull of a two-sided spring on the free tip
        pull = np.array([K_WALL * (tip(q)[0] - X_WALL), 0.0])
        M, _, _ = eq61(q, v, M1, M2, L1, L2, GRAVITY)
        return np.linalg.solve(M, tip_jacobian(q).T @ pull)
    return eq1(t, q, v, TAU, **ref_kw) - eq1(t, q, v, TAU)


def closed_form(case):
    """a(t, q, v) of the closed form with the case's term on."""
    _, _, ref_kw = CASES[case]
    return lambda t, q, v: eq1(t, q, v, TAU, **ref_kw)


# ------------------------------------------------------------------------- the tests
def test_closed_form_kinematics(two_link):
    """The tip and Jacobian written here are the URDF's (so the wall sees the same tip)."""
    for q in (Q_CONTACT, Q_FREE, np.array([np.pi / 3, -2 * np.pi / 3])):
        np.testing.assert_allclose(two_link.ee_position(q), tip(q), rtol=0, atol=1e-14)
        np.testing.assert_allclose(two_link.jacobian(q), tip_jacobian(q), rtol=0, atol=1e-14)
    np.testing.assert_allclose(tip([np.pi / 3, -2 * np.pi / 3]), [1.0, 0.0], atol=1e-15)  # ERRATA 12
    assert tip(Q_CONTACT)[0] - X_WALL > 0.02 and tip(Q_FREE)[0] - X_WALL < -0.18


@pytest.mark.parametrize("case", list(CASES))
def test_term_matters(case):
    """Each case's term moves ddq by far more than the tolerances below (else they test nothing)."""
    q = CASES[case][0]
    assert np.min(np.abs(term_effect(case, q, V0))) > 0.1  # [rad/s^2], both joints


@pytest.mark.parametrize("case", list(CASES))
def test_acceleration_term_by_term(two_link, case):
    """Plant.acceleration = the closed-form Eq. (1) with the one term on."""
    q, plant_kw, _ = CASES[case]
    plant = plant_for(two_link, q, plant_kw)
    a = plant.acceleration(T0, q, V0, TAU)
    np.testing.assert_allclose(a, closed_form(case)(T0, q, V0), rtol=0, atol=1e-12)


@pytest.mark.parametrize("case", list(CASES))
def test_measured_contact_force(two_link, case):
    """What leaves the plant: q and the wall's force at q (zero off the wall: it never pulls)."""
    q, plant_kw, _ = CASES[case]
    for integrator in ("semi_implicit", "rk4"):  # the numpy and the compiled path
        plant = plant_for(two_link, q, plant_kw, integrator)
        q_meas, F_e = plant.measure()
        np.testing.assert_array_equal(q_meas, q)
        np.testing.assert_allclose(F_e, wall_force(q), rtol=0, atol=1e-10)


DT = 1e-4  # [s]: a short period; the predictions below are exact steps, not first-order


@pytest.mark.parametrize("measured", [False, True], ids=["cold", "after_measure"])
@pytest.mark.parametrize("integrator", ["semi_implicit", "rk4"])
@pytest.mark.parametrize("case", list(CASES))
def test_step_term_by_term(two_link, case, integrator, measured):
    """One Plant.step over DT from (T0, q, V0), tau held, = the same scheme on the closed form.

    The step's mean acceleration (v1 - v0) / DT and mean velocity (q1 - q0) / DT are
    compared, so that a dropped term shows at its full size (about 1 rad/s^2 and more).
    ``after_measure``: as in the loop, measure() first; the step reuses that contact.
    """
    q, plant_kw, _ = CASES[case]
    plant = plant_for(two_link, q, plant_kw, integrator)
    if measured:
        plant.measure()
    plant.step(TAU, DT)
    scheme = semi_implicit if integrator == "semi_implicit" else rk4
    q1, v1 = scheme(closed_form(case), T0, q, V0, DT)
    np.testing.assert_allclose((plant.v - V0) / DT, (v1 - V0) / DT, rtol=0, atol=1e-10)
    np.testing.assert_allclose((plant.q - q) / DT, (q1 - q) / DT, rtol=0, atol=1e-10)
    assert plant.t == pytest.approx(T0 + DT, abs=1e-15)


def paper_plant(integrator: str, substeps: int) -> Plant:
    """The plant of configs/paper_two_link.yaml, built through the config path."""
    data = yaml.safe_load((CONFIG_DIR / "paper_two_link.yaml").read_text())
    data["plant"].update(integrator=integrator, substeps=substeps)
    return build_scenario(parse_config(data, CONFIG_DIR)).plant


def paper_eq1(t, q, v, tau):
    """The paper's plant: viscous [5, 3], tau_d = (-3 cos 5t, 3 sin 5t), the wall."""
    return eq1(t, q, v, tau, viscous=np.array([5.0, 3.0]),
               disturbance=lambda t: np.array([-3.0 * np.cos(5.0 * t), 3.0 * np.sin(5.0 * t)]))


@pytest.mark.parametrize("integrator,substeps", [("semi_implicit", 1), ("rk4", 2)])
def test_paper_plant_from_config(integrator, substeps):
    """configs/paper_two_link.yaml's plant: every term of Eq. (1) at once, from the config path."""
    plant = paper_plant(integrator, substeps)
    np.testing.assert_allclose(plant.q, [np.pi / 3, -2 * np.pi / 3], atol=1e-15)
    plant.q, plant.v, plant.t = Q_CONTACT.copy(), V0.copy(), T0
    a = plant.acceleration(T0, Q_CONTACT, V0, TAU)
    np.testing.assert_allclose(a, paper_eq1(T0, Q_CONTACT, V0, TAU), rtol=0, atol=1e-10)
    plant.measure()
    dt = 1e-3  # [s], the paper's period
    plant.step(TAU, dt)
    def f(t, q, v):
        return paper_eq1(t, q, v, TAU)

    q, v, t, h = Q_CONTACT, V0, T0, dt / substeps
    scheme = semi_implicit if integrator == "semi_implicit" else rk4
    for _ in range(substeps):
        q, v = scheme(f, t, q, v, h)
        t += h
    np.testing.assert_allclose((plant.v - V0) / dt, (v - V0) / dt, rtol=0, atol=1e-9)
    np.testing.assert_allclose((plant.q - Q_CONTACT) / dt, (q - Q_CONTACT) / dt, rtol=0, atol=1e-9)
