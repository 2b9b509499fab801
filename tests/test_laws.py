"""The observer's and the controller's laws on one step, and a closed-loop time series.

One step, from a known state with a network that activates:
- the NNO (Eqs. 14, 27, 28): dW^_o/dt = +Gamma_o^-1 xi_o x~1^T (ERRATA 3) and
  v_o = +[psi_M ||M0^-1 (tau - tau_e)|| / (lambda_min(M0^-1) - psi_M) + rho_o] sgn(x~1)
  (ERRATA 1), semi-implicit Euler (ERRATA 15);
- HPFTC (Eqs. 40, 43, 46, 51, 56, 57): tau = -K_d s^ + tau_e - D_c1 + W^_c^T xi_c + v_c,
  dW^_c/dt = -Gamma_c^-1 xi_c s^^T (ERRATA 3), v_c = -rho_c sgn(s^) (ERRATA 2).
xi is computed here from the network's centres, widths, scale and offset, and the
nominal model is ``eq61`` with the nominal parameters (ERRATA 12).

The time series: the paper's sgn scenario with true velocities and a semi-implicit Euler
plant, 2 s through the project's Simulation, against a closed-form simulation written
here (the arm, the wall, friction, disturbance and HPFTC, per the paper and the ERRATA).
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from hpf_pin.config import CONFIG_DIR, parse_config
from hpf_pin.controllers import Reference
from hpf_pin.controllers.base import ControllerContext
from hpf_pin.controllers.hpftc import HPFTC, HPFTCParams
from hpf_pin.environment import ContactEnvironment
from hpf_pin.observers.base import ObserverContext
from hpf_pin.observers.nno import NNObserver, NNOParams
from hpf_pin.rbf import RBFNetwork
from hpf_pin.robot import ModelTerms
from hpf_pin.robust import Robust
from hpf_pin.scenario import build_scenario

from .conftest import eq61

ACTUAL = (10.0, 8.0, 1.0, 1.0)  # m1, m2 [kg], l1, l2 [m] of the arm
NOMINAL = (8.0, 4.0, 1.1, 0.9)  # of M0, C0, G0 only (ERRATA 12)
K_WALL, X_WALL = 2000.0, 1.0  # [N/m], [m]
Q0 = np.array([np.pi / 3, -2 * np.pi / 3])  # [rad]: the tip at (1, 0)
DT = 1e-3  # [s]


# ------------------------------------------------------------------ the closed form
def tip(q):
    """X = L(q) [m] of the actual arm (l1 = l2 = 1 m)."""
    return np.array([np.cos(q[0]) + np.cos(q[0] + q[1]), np.sin(q[0]) + np.sin(q[0] + q[1])])


def tip_jacobian(q):
    s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-s1 - s12, -s12], [c1 + c12, c12]])


def wall_force(q):
    """F_e [N] (x, y) of the unilateral wall x = 1 m."""
    return np.array([K_WALL * max(tip(q)[0] - X_WALL, 0.0), 0.0])


def features(net: RBFNetwork, x):
    """xi_j = exp(-||S (x - o) - c_j||^2 / delta_j^2) (Eq. 9, ERRATA 9) from the network's attributes."""
    z = np.array(x, dtype=float)
    if net.offset is not None:
        z = z - net.offset
    if net.scale is not None:
        z = z * net.scale
    return np.exp(-np.sum((z[None, :] - net.centres) ** 2, axis=1) / net.widths**2)


def terms_at(q, v):
    """ModelTerms of the nominal M0, C0, G0 at (q, v) and the actual kinematics."""
    M0, C0, G0 = eq61(q, v, *NOMINAL)
    J = tip_jacobian(q)
    return ModelTerms(M0, C0, G0, tip(q), J, np.zeros_like(J))


# K = [k 0], K+ = [1/k; 0], K- = diag(0, 1) (ERRATA 8); J square: J+ = J^-1, J- = 0 (ERRATA 7)
K_SPLIT = np.array([[K_WALL, 0.0]])
K_PLUS = np.array([[1.0 / K_WALL], [0.0]])
K_MINUS = np.diag([0.0, 1.0])


def hpftc_law(q, v_hat, F, tau_e, ref: Reference, W, K_pp, K_fp, K_d, rho, xi):
    """(tau [N m], s^ [rad/s]) of Eqs. (40), (43), (46), (51), (57) with the ERRATA's signs."""
    M0, C0, G0 = eq61(q, v_hat, *NOMINAL)
    J = tip_jacobian(q)
    Ji = np.linalg.inv(J)  # J+; J- = I - J+ J = 0 drops the x_d terms
    X2 = J @ v_hat  # X^_2 [m/s]
    e_F1, e_X1 = F - ref.F_d, tip(q) - ref.X_d  # (36)
    e_F2, e_X2 = K_SPLIT @ X2 - ref.dF_d, X2 - ref.dX_d  # (37), F^_2 = K X^_2
    E_F, E_X = e_F2 + K_fp * e_F1, e_X2 + K_pp * e_X1  # (43)
    s = Ji @ (K_PLUS @ E_F + K_MINUS @ E_X)  # (40)
    D_c1 = (M0 @ (Ji @ (K_PLUS @ (K_fp * e_F2 - ref.ddF_d) + K_MINUS @ (K_pp * e_X2 - ref.ddX_d)))
            + C0 @ (Ji @ (K_PLUS @ (K_fp * e_F1 - ref.dF_d) + K_MINUS @ (K_pp * e_X1 - ref.dX_d))) - G0)  # (46)
    v_c = -rho * np.sign(s)  # (57), ERRATA 2
    return -K_d * s + tau_e - D_c1 + W.T @ xi + v_c, s  # (51)


# ------------------------------------------------------------------------ networks
def networks():
    """Two layouts that activate at the states below: the paper's diagonal with width 3,
    and per-input ranges around the state (inputs normalised by scale and offset)."""
    return {
        "diagonal_width3": RBFNetwork.diagonal(4, 20, -5.0, 5.0, 3.0),
        "ranges": RBFNetwork.from_ranges([[0.5, 1.5], [-2.5, -1.5], [-2.0, 2.0], [-2.0, 2.0]], 20, 1.0),
    }


NETS = list(networks())


def weights(N: int) -> np.ndarray:
    """A fixed non-zero W^ (N x 2), so that the network's output is part of the step."""
    return np.random.default_rng(7).normal(0.0, 2.0, size=(N, 2))


# ------------------------------------------------------------------- the observer
Q_K = np.array([1.04, -2.07])  # [rad] the measurement the model part uses
Q_NEXT = Q_K + DT * np.array([0.5, -1.0])  # [rad] the next measurement (the innovation's)
X1_TILDE = np.array([0.003, -0.002])  # [rad] x~1 = q_k+1 - x^1, both signs
X1 = Q_NEXT - X1_TILDE  # [rad] the estimate x^1
X2 = np.array([0.4, -0.9])  # [rad/s] the estimate x^2
TAU = np.array([60.0, -15.0])  # [N m]
TAU_E = np.array([8.0, 3.0])  # [N m]
NNO = dict(K1=10.0, K2=400.0, gamma=5.0, psi_M=0.02, rho=50.0)


def nno_step(two_link_nominal, net, W0, **changes):
    """(x^1, x^2, W^) after one predict (at q_k, with tau, tau_e) and update (with q_k+1)."""
    params = {**NNO, **changes}
    obs = NNObserver(NNOParams(**params, robust=Robust("sign"), rbf=net, integrator="semi_implicit",
                               innovation="current"), ObserverContext(two_link_nominal, DT, Q0))
    obs.x1, obs.x2, obs.W = X1.copy(), X2.copy(), W0.copy()
    obs.predict(Q_K, TAU, TAU_E, terms_at(Q_K, X2))
    x1, x2 = obs.update(Q_NEXT)
    return x1.copy(), x2.copy(), obs.W.copy()


def nno_law(net, W0, K1, K2, gamma, psi_M, rho):
    """The same step from Eqs. (14), (27), (28) with ERRATA 1, 3, 15."""
    M0, _, _ = eq61(Q_K, X2, *NOMINAL)
    a = np.linalg.solve(M0, TAU - TAU_E)  # M0^-1 (tau - tau_e)
    xi = features(net, np.concatenate([Q_K, X2]))  # xi_o(x1, x^2)
    x1t = Q_NEXT - X1
    lam = 1.0 / np.max(np.linalg.eigvalsh(M0))  # lambda_min(M0^-1)
    v_o = (psi_M * np.linalg.norm(a) / (lam - psi_M) + rho) * np.sign(x1t)  # (28), ERRATA 1
    x2 = X2 + DT * (-K1 * X2 + K2 * x1t + a + W0.T @ xi + v_o)  # (14), x^2 first
    x1 = X1 + DT * x2  # then x^1 with the new x^2 (ERRATA 15)
    return x1, x2, W0 + DT * gamma * np.outer(xi, x1t), xi  # (27), ERRATA 3


@pytest.mark.parametrize("name", NETS)
def test_nno_weight_law(two_link_nominal, name):
    """dW^_o = +dt gamma xi_o x~1^T on one step (Eq. 27, ERRATA 3)."""
    net = networks()[name]
    W0 = weights(net.N)
    _, _, W = nno_step(two_link_nominal, net, W0)
    _, _, _, xi = nno_law(net, W0, **NNO)
    assert xi.max() > 0.1  # the network activates: the law moves W^
    np.testing.assert_allclose(W - W0, DT * NNO["gamma"] * np.outer(xi, X1_TILDE), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", NETS)
def test_nno_step(two_link_nominal, name):
    """x^1, x^2 after one step = Eq. (14) with v_o of Eq. (28) (ERRATA 1) and +W^_o^T xi_o."""
    net = networks()[name]
    W0 = weights(net.N)
    x1, x2, _ = nno_step(two_link_nominal, net, W0)
    x1_ref, x2_ref, _, _ = nno_law(net, W0, **NNO)
    np.testing.assert_allclose(x2, x2_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(x1, x1_ref, rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", NETS)
def test_nno_network_and_robust_terms(two_link_nominal, name):
    """Each term alone, by difference: +dt W^_o^T xi_o and +dt rho_o sgn(x~1) in x^2."""
    net = networks()[name]
    W0 = weights(net.N)
    xi = features(net, np.concatenate([Q_K, X2]))
    _, with_net, _ = nno_step(two_link_nominal, net, W0)
    _, no_net, _ = nno_step(two_link_nominal, net, np.zeros_like(W0))
    np.testing.assert_allclose(with_net - no_net, DT * W0.T @ xi, rtol=0, atol=1e-12)
    assert np.min(np.abs(W0.T @ xi)) > 0.1  # [rad/s^2]: both joints
    _, robust, _ = nno_step(two_link_nominal, net, W0, psi_M=0.0)
    _, plain, _ = nno_step(two_link_nominal, net, W0, psi_M=0.0, rho=0.0)
    np.testing.assert_allclose(robust - plain, DT * NNO["rho"] * np.sign(X1_TILDE), rtol=0, atol=1e-12)


# ----------------------------------------------------------------- the controller
T_C = 0.4  # [s]
Q_C = np.array([1.43, -1.94])  # [rad]: the tip 13 mm into the wall (26 N), near X_d(T_C)
V_HAT = np.array([0.42, 0.43])  # [rad/s]: the tip moves up along the wall
GAINS = dict(K_pp=25.0, K_fp=100.0, K_d=200.0, gamma=5.0, rho=50.0)


def paper_reference(t: float) -> Reference:
    """F_d: triangle 20 <-> 24 N, period 2 s (ERRATA 11); X_d = (1, 1.5 (1 - e^-t)); x_d = q0."""
    tt = t % 2.0
    up = tt < 1.0
    F_d = 20.0 + 4.0 * tt if up else 24.0 - 4.0 * (tt - 1.0)
    e = np.exp(-t)
    z = np.zeros(2)
    return Reference(np.array([F_d]), np.array([4.0 if up else -4.0]), np.zeros(1),
                     np.array([1.0, 1.5 * (1.0 - e)]), np.array([0.0, 1.5 * e]), np.array([0.0, -1.5 * e]),
                     Q0.copy(), z, z.copy())


def wall_env():
    return ContactEnvironment.plane([X_WALL, 0.0], [1.0, 0.0], K_WALL, unilateral=True)


def hpftc_step(two_link_nominal, net, W0, **changes):
    """(tau [N m], s^, W^ after) of one HPFTC step at (T_C, Q_C, V_HAT) with the wall's force."""
    ctl = HPFTC(HPFTCParams(**{**GAINS, **changes}, robust=Robust("sign"), rbf=net),
                ControllerContext(two_link_nominal, wall_env(), DT))
    ctl.W = W0.copy()
    F_e = wall_force(Q_C)
    tau = ctl.step(T_C, Q_C, V_HAT, F_e[:1], tip_jacobian(Q_C).T @ F_e, terms_at(Q_C, V_HAT),
                   paper_reference(T_C))
    return tau.copy(), ctl.s_hat.copy(), ctl.W.copy()


def hpftc_reference(net, W0, **changes):
    g = {**GAINS, **changes}
    F_e = wall_force(Q_C)
    xi = features(net, np.concatenate([Q_C, V_HAT]))  # xi_c(x1, x^2)
    tau, s = hpftc_law(Q_C, V_HAT, F_e[:1], tip_jacobian(Q_C).T @ F_e, paper_reference(T_C), W0,
                       g["K_pp"], g["K_fp"], g["K_d"], g["rho"], xi)
    return tau, s, W0 - DT * g["gamma"] * np.outer(xi, s), xi  # (56), ERRATA 3


def test_controller_state_is_generic():
    """The state has s^ of both signs, far from 0, and J+ = J^-1 (so the law's J- = 0)."""
    _, s, _, _ = hpftc_reference(networks()["ranges"], weights(20))
    assert np.min(np.abs(s)) > 0.05 and s[0] * s[1] < 0
    assert wall_force(Q_C)[0] > 20.0
    J = tip_jacobian(Q_C)
    np.testing.assert_allclose(J.T @ np.linalg.solve(J @ J.T, np.eye(2)), np.linalg.inv(J), atol=1e-12)


@pytest.mark.parametrize("name", NETS)
def test_hpftc_weight_law(two_link_nominal, name):
    """dW^_c = -dt gamma xi_c s^^T on one step (Eq. 56, ERRATA 3), and s^ of Eq. (40)."""
    net = networks()[name]
    W0 = weights(net.N)
    _, s_hat, W = hpftc_step(two_link_nominal, net, W0)
    _, s, _, xi = hpftc_reference(net, W0)
    assert xi.max() > 0.1
    np.testing.assert_allclose(s_hat, s, rtol=0, atol=1e-12)
    np.testing.assert_allclose(W - W0, -DT * GAINS["gamma"] * np.outer(xi, s), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", NETS)
def test_hpftc_torque(two_link_nominal, name):
    """tau of Eq. (51): -K_d s^ + tau_e - D_c1 + W^_c^T xi_c - rho_c sgn(s^)."""
    net = networks()[name]
    W0 = weights(net.N)
    tau, _, _ = hpftc_step(two_link_nominal, net, W0)
    tau_ref, _, _, _ = hpftc_reference(net, W0)
    np.testing.assert_allclose(tau, tau_ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", NETS)
def test_hpftc_network_and_robust_terms(two_link_nominal, name):
    """Each term alone, by difference: +W^_c^T xi_c, -rho_c sgn(s^) (ERRATA 2) and -K_d s^."""
    net = networks()[name]
    W0 = weights(net.N)
    _, s, _, xi = hpftc_reference(net, W0)
    tau, _, _ = hpftc_step(two_link_nominal, net, W0)
    no_net, _, _ = hpftc_step(two_link_nominal, net, np.zeros_like(W0))
    np.testing.assert_allclose(tau - no_net, W0.T @ xi, rtol=0, atol=1e-10)
    assert np.min(np.abs(W0.T @ xi)) > 0.1  # [N m]: both joints
    no_robust, _, _ = hpftc_step(two_link_nominal, net, W0, rho=0.0)
    np.testing.assert_allclose(tau - no_robust, -GAINS["rho"] * np.sign(s), rtol=0, atol=1e-10)
    half_damping, _, _ = hpftc_step(two_link_nominal, net, W0, K_d=100.0)
    np.testing.assert_allclose(tau - half_damping, -100.0 * s, rtol=0, atol=1e-10)


# --------------------------------------------------------------- the time series
DURATION = 2.0  # [s]
F_TOL, X_TOL = 1e-9, 1e-9  # [N], [m]


def paper_oracle_run():
    """configs/paper_two_link.yaml with true velocities and a 1-substep semi-implicit Euler plant."""
    data = yaml.safe_load((CONFIG_DIR / "paper_two_link.yaml").read_text())
    data["observer"] = {"type": "oracle"}
    data["plant"].update(integrator="semi_implicit", substeps=1)
    data["simulation"]["duration"] = DURATION
    sim = build_scenario(parse_config(data, CONFIG_DIR))
    return sim.run()


def closed_form_run(duration: float, dt: float):
    """The loop in closed form: per period, measure F_e at q_k, HPFTC with true v_k, then the
    plant's v += dt a(t_k, q_k, v_k, tau), q += dt v, tau held over the period.

    Returns the logs F_e (N, 2) [N], X (N, 2) [m], tau (N, 2) [N m] and s^ (N, 2), row k at t_k.
    """
    net = RBFNetwork.diagonal(4, 20, -5.0, 5.0, 0.5)  # the paper's: 20 nodes on [-5, 5]^4, width 0.5
    gains = dict(K_pp=25.0, K_fp=100.0, K_d=200.0, rho=50.0)
    gamma = 5.0
    viscous = np.array([5.0, 3.0])  # [N m s/rad]
    W = np.zeros((20, 2))
    q, v = Q0.copy(), np.zeros(2)
    N = int(round(duration / dt))
    log = {k: np.zeros((N, 2)) for k in ("F_e", "X", "tau", "s_hat")}
    t_plant = 0.0  # the plant's clock: the sum of its steps
    for k in range(N):
        t = k * dt
        F_e = wall_force(q)  # measured at the start of the period
        J = tip_jacobian(q)
        xi = features(net, np.concatenate([q, v]))
        tau, s = hpftc_law(q, v, F_e[:1], J.T @ F_e, paper_reference(t), W, xi=xi, **gains)
        W = W - dt * gamma * np.outer(xi, s)
        log["F_e"][k], log["X"][k], log["tau"][k], log["s_hat"][k] = F_e, tip(q), tau, s
        M, C, G = eq61(q, v, *ACTUAL)
        tau_d = np.array([-3.0 * np.cos(5.0 * t_plant), 3.0 * np.sin(5.0 * t_plant)])
        a = np.linalg.solve(M, tau - J.T @ F_e - C @ v - G - viscous * v - tau_d)  # Eq. (1)
        v = v + dt * a
        q = q + dt * v
        t_plant += dt
    return log


@pytest.fixture(scope="module")
def series():
    return paper_oracle_run(), closed_form_run(DURATION, DT)


def test_series_is_the_sgn_scenario(series):
    """The run keeps contact after the first 0.1 s and chatters: s^ changes sign hundreds of times."""
    res, ref = series
    assert res.diverged is None and res.steps == int(round(DURATION / DT))
    assert ref["F_e"][100:, 0].min() > 15.0
    flips = np.sum(np.diff(np.sign(ref["s_hat"]), axis=0) != 0, axis=0)
    assert np.all(flips > 100)


def test_series_contact_force_and_position(series):
    """Contact force and tool position of the project's loop = the closed form, to 1e-9 over 2 s."""
    res, ref = series
    np.testing.assert_allclose(res["F_e"], ref["F_e"], rtol=0, atol=F_TOL)
    np.testing.assert_allclose(res["X"], ref["X"], rtol=0, atol=X_TOL)


def test_series_torque_and_sliding_variable(series):
    """The commanded torque and s^ of each period agree as well (the same sgn at every period)."""
    res, ref = series
    np.testing.assert_allclose(res["tau"], ref["tau"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(res["s_hat"], ref["s_hat"], rtol=0, atol=1e-11)
    np.testing.assert_array_equal(np.sign(res["s_hat"]), np.sign(ref["s_hat"]))
