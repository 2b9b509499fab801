"""The paper's RBF-network velocity observer (NNO), Eqs. (14), (27) and (28).

    dx^1/dt = x^2
    dx^2/dt = -K1 x^2 + K2 x~1 + M0^-1(x1) (tau - tau_e) + W^_o^T xi_o(x1, x^2) + v_o
    dW^_o/dt = +Gamma_o^-1 xi_o(x1, x^2) x~1^T                     (ERRATA 3)
    v_o = +[psi_M ||M0^-1 (tau - tau_e)|| / (lambda_min(M0^-1) - psi_M) + rho_o] sgn(x~1)
                                                                   (ERRATA 1)
with x~1 = q (-) x^1. Departures from the printed text: the signs of Eqs. (27) and (28)
(ERRATA 1, 3), the squared RBF norm (ERRATA 9), ``gamma`` is Gamma^-1 (ERRATA 10), and
the optional boundary layer sat(x~1/phi) for sgn (ERRATA 16).

On the joint manifold: x^1 (nq,) is a configuration and advances by x^1 (+) dt x^2;
x~1 = q (-) x^1 is the manifold difference (:meth:`RobotModel.difference`, q - x^1
unless a joint is continuous); the network's input is (chart(q), x^2), n values each.

Discretisation (ERRATA 15): explicit Euler rings at the paper's gains at 1 kHz, so the
default is semi-implicit Euler: x^2 is updated first and x^1 uses the new x^2. The step
from t_k-1 to t_k takes its innovation x~1 from the newest measurement q_k (``innovation:
current``, the default), so the estimate the controller uses at t_k has seen q_k. It is
split in two: ``predict`` computes the model part over the period (M0^-1 (tau - tau_e),
the network, the robust gain) with that period's torque, and ``update`` completes the
step when q_k arrives. With
``innovation: previous`` it uses q_k-1: the estimate then lags one period, which is
harmless on the two-link arm but destabilises the observer-controller loop of a UR5
(measured on configs/ur5_table.yaml: 16 N RMS force error against 0.39 N).

Option beyond the paper: ``model_term: nominal`` feeds the nominal Coriolis and gravity
forward, M0^-1 (tau - tau_e - C0(x1, x^2) x^2 - G0), so that the network and the robust
term only carry the residual of D_o (Eq. 11) instead of the whole gravity acceleration.
The -K1 x^2 term stays, so the error dynamics keep the damping of Eq. (19).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arrays import as_vector
from ..errors import ConfigError
from ..kernels.nno import nno_correct, nno_model_part
from ..robot import ModelTerms
from ..robust import Robust, robust_kind
from .base import Observer, ObserverContext

__all__ = ["NNOParams", "NNObserver"]


@dataclass(frozen=True)
class NNOParams:
    """The NNO's gains and options (see NNObserver); defaults are the paper's Sect. 5.1."""

    K1: Any = 10.0  # [1/s]
    K2: Any = 400.0  # [1/s^2]
    gamma: Any = 5.0  # Gamma_o^-1 (the paper's Gamma = 0.2 I)
    psi_M: Any = 1e-8  # bound of ||Delta M|| [kg m^2]
    rho: Any = 50.0  # rho_o [rad/s^2]
    robust: Any = Robust()
    rbf: Any = None  # the RBFNetwork on (chart(q), v); None: none given
    integrator: Any = "semi_implicit"
    model_term: Any = "paper"  # "nominal": also feed forward -M0^-1 (C0 x^2 + G0)
    innovation: Any = "current"  # which measurement x~1 uses (see module doc)
    q_hat0: Any = None  # [rad] one per DOF (a continuous joint's angle); default: the measured q(0)
    v_hat0: Any = None  # [rad/s]; default: zero


class NNObserver(Observer):
    """State: x^1 (nq,), x^2 [rad/s] (n,) and the weights W^_o (N x n)."""

    name = "nno"
    state_fields = (("x1", "q"), ("x2", "v"))
    _state_attrs = ("x1", "x2", "W", "_pending")
    robust_fields = ("rho", "psi_M")
    learning_fields = ("gamma",)

    def __init__(self, cfg: NNOParams, ctx: ObserverContext):
        robot = ctx.nominal
        n = robot.n
        self.robot, self.n = robot, n
        self.cfg = cfg
        self.dt = ctx.dt
        self.K1 = as_vector(cfg.K1, n, "observer.K1")
        self.K2 = as_vector(cfg.K2, n, "observer.K2")
        self.rho = as_vector(cfg.rho, n, "observer.rho")
        self.gamma = float(cfg.gamma)
        self.psi_M = float(cfg.psi_M)
        self._nominal_term = cfg.model_term == "nominal"
        self._current = cfg.innovation == "current"
        self.net = cfg.rbf
        self._kind, self._phi = robust_kind(cfg.robust)
        self._flat = robot.nq == robot.n  # q is a plain vector: q (-) x = q - x, q (+) d = q + d
        self._semi = cfg.integrator == "semi_implicit"
        if self.psi_M > 0.0:
            lam0 = 1.0 / np.linalg.eigvalsh(robot.mass_matrix(np.asarray(ctx.q0, dtype=float)))[-1]
            if self.psi_M >= lam0:
                raise ConfigError(f"observer.psi_M: {self.psi_M:g} must be below lambda_min(M0^-1) = {lam0:.4g} "
                                  "at q0 (Assumption 2), or the robust gain of Eq. (28) is undefined")
        self.x1_0 = (np.array(ctx.q0, dtype=float) if cfg.q_hat0 is None
                     else robot.from_chart(as_vector(cfg.q_hat0, n, "observer.q_hat0")))
        self.x2_0 = as_vector(0.0 if cfg.v_hat0 is None else cfg.v_hat0, n, "observer.v_hat0")
        self._xin = np.zeros(2 * n)
        self.reset()

    def reset(self) -> None:
        self.x1 = self.x1_0.copy()
        self.x2 = self.x2_0.copy()
        self.W = np.zeros((self.net.N, self.n))
        self._pending = None  # the period's model part, waiting for the next measurement

    def estimate(self, q):
        return self.x1, self.x2

    def clear_pending(self) -> None:
        self._pending = None

    def update(self, q):
        """Finish the step to t_k with the innovation x~1 = q_k (-) x^1 (``innovation: current``)."""
        if self._current and self._pending is not None:
            self._correct(q, self._pending)
            self._pending = None
        return self.x1, self.x2

    def predict(self, q, tau, tau_e, terms: ModelTerms) -> None:
        """The model part of the step over the period, with the applied tau and tau_e [N m].

        With ``innovation: current`` the step waits for the next measurement (``update``);
        with ``previous`` it completes now, with the innovation from this period's q.
        """
        part = self._model_part(q, tau, tau_e, terms)
        if self._current:
            self._pending = part
        else:
            self._correct(q, part)

    def _model_part(self, q, tau, tau_e, terms: ModelTerms):
        """(a, xi, xi W, robust gain) of Eqs. (14) and (28) over the period [rad/s^2, -, rad/s^2, rad/s^2]."""
        net = self.net
        q_chart = q if self._flat else self.robot.chart(q)
        a, xi, xiW, gain, lam = nno_model_part(terms.M, tau - tau_e, terms.C, terms.G, self._nominal_term, q_chart,
                                               self.x2, self._xin, net.centres, net._inv_w2, net.offset_k,
                                               net.scale_k, self.W, self.rho, self.psi_M)
        if self.psi_M > 0.0 and not lam > self.psi_M:
            raise FloatingPointError(f"observer.psi_M = {self.psi_M:g} reached lambda_min(M0^-1) = {lam:.4g}")
        return a, xi, xiW, gain

    def _correct(self, q_meas, part) -> None:
        """The semi-implicit (or explicit) Euler step with the innovation from ``q_meas``."""
        robot = self.robot
        a, xi, xiW, gain = part
        x1t = q_meas - self.x1 if self._flat else robot.difference(self.x1, q_meas)  # x~1 = q (-) x^1 [rad]
        dq, self.x2 = nno_correct(x1t, self.x1, self.x2, a, xi, xiW, gain, self.K1, self.K2, self.W, self.gamma,
                                  self.dt, self._kind, self._phi, self._semi)
        self.x1 = self.x1 + dq if self._flat else robot.integrate(self.x1, dq)
