"""The paper's RBF-network adaptive hybrid position/force controller (HPFTC).

Eqs. (40), (43), (46), (51), (56) and (57), with the ERRATA's signs:

    s^    = J+ (K+ E^_F + K- E^_X) + J- e^_x2                                (40)
    E^_F  = e^_F2 + K_fp e_F1,   E^_X = e^_X2 + K_pp e_X1                    (43)
    tau   = -K_d s^ + tau_e - D_c1(x1, x^2) + W^_c^T xi_c(x1, x^2) + v_c     (51)
    dW^_c/dt = -Gamma_c^-1 xi_c(x1, x^2) s^^T                  (56, ERRATA 3)
    v_c   = -rho_c sgn(s^)                                     (57, ERRATA 2)

-D_c1 of Eq. (46) is written here as M0 ddq_r + C0(q, v^) dq_r + G0 with the reference
velocity dq_r = J+ [K+ (dF_d - K_fp e_F) + K- (dX_d - K_pp e_X)] + J- dx_d and its
acceleration ddq_r = J+ [K+ (ddF_d - K_fp e^_F2) + K- (ddX_d - K_pp e^_X2)] + J- ddx_d,
so that s^ = v^ - dq_r. J+ is a (damped) pseudo-inverse and J- = I - J+ J.

Options beyond the paper: a boundary layer sat(s^/phi) for sgn (ERRATA 16), a damped
J+, ``jdot_feedforward``, which adds -J+ dJ v^ to ddq_r (Eq. 34's -J+ dJ dq term,
which the paper leaves inside the learned D_c2), and a null-space posture gain ``K_np``
that adds -K_np (q - x_d) to the J- part of dq_r (the paper's J- e^_x2 only damps the
null-space motion, so a redundant arm's posture would drift).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ..linalg import damped_pinv
from ..rbf import RBFConfig, build_rbf
from ..robot import ModelTerms
from ..robust import RobustConfig, switch
from ..schema import Gain, Num, Strict, as_vector
from .base import Controller, ControllerContext, Reference

__all__ = ["HPFTCConfig", "HPFTC"]


class HPFTCConfig(Strict):
    """Gains of the HPFTC; defaults are the paper's Sect. 5.1."""

    type: Literal["hpftc"] = "hpftc"
    K_pp: Gain = 25.0  # position error gain [1/s]
    K_fp: Gain = 100.0  # force error gain [1/s]
    K_d: Gain = 200.0  # damping on s^ [N m s/rad]
    gamma: Num = Field(5.0, ge=0)  # Gamma_c^-1 (the paper's Gamma = 0.2 I)
    rho: Gain = 50.0  # rho_c [N m]
    robust: RobustConfig = RobustConfig()
    rbf: RBFConfig = RBFConfig()
    damping: Num = Field(0.0, ge=0)  # damped least squares for J+ [m]
    jdot_feedforward: bool = False
    K_np: Gain = 0.0  # null-space posture gain [1/s]; 0 is the paper's J- e^_x2 term


class HPFTC(Controller):
    """State: the weights W^_c (N x n)."""

    name = "hpftc"

    def __init__(self, cfg: HPFTCConfig, ctx: ControllerContext):
        robot, env = ctx.nominal, ctx.env
        n, m, s = robot.n, env.m, env.s
        self.cfg = cfg
        self.dt = ctx.dt
        self.K_pp = as_vector(cfg.K_pp, m, "controller.K_pp")
        self.K_fp = as_vector(cfg.K_fp, s, "controller.K_fp")
        self.K_d = as_vector(cfg.K_d, n, "controller.K_d")
        self.rho = as_vector(cfg.rho, n, "controller.rho")
        self.K_np = as_vector(cfg.K_np, n, "controller.K_np")
        self._posture = bool(np.any(self.K_np))
        self.gamma = float(cfg.gamma)
        self.K_plus, self.K_minus, self.K = env.K_plus, env.K_minus, env.K
        self.net = build_rbf(cfg.rbf, robot.model.lowerPositionLimit, robot.model.upperPositionLimit,
                             "controller.rbf")
        self.I_n = np.eye(n)
        self._xin = np.zeros(2 * n)
        self.n = n
        self.reset()

    def reset(self) -> None:
        self.W = np.zeros((self.net.N, self.n))
        self.s_hat = np.zeros(self.n)

    def step(self, t, q, v_hat, F, tau_e, terms: ModelTerms, ref: Reference):
        M, C, G, X, J, dJ = terms
        Kp, Km = self.K_plus, self.K_minus
        Jp = damped_pinv(J, self.cfg.damping)  # J+ (n, m)
        Jm = self.I_n - Jp @ J  # J- (n, n)
        X2 = J @ v_hat  # X^_2 [m/s]
        e_F = F - ref.F_d  # e_F1 [N]
        e_X = X - ref.X_d  # e_X1 [m]
        e_F2 = self.K @ X2 - ref.dF_d  # e^_F2 [N/s]
        e_X2 = X2 - ref.dX_d  # e^_X2 [m/s]
        dx_r, ddx_r = ref.dx_d, ref.ddx_d  # joint-space reference of the null-space term
        if self._posture:
            dx_r = dx_r - self.K_np * (q - ref.x_d)
            ddx_r = ddx_r - self.K_np * (v_hat - ref.dx_d)
        dq_r = Jp @ (Kp @ (ref.dF_d - self.K_fp * e_F) + Km @ (ref.dX_d - self.K_pp * e_X)) + Jm @ dx_r
        ddq_r = Jp @ (Kp @ (ref.ddF_d - self.K_fp * e_F2) + Km @ (ref.ddX_d - self.K_pp * e_X2)) + Jm @ ddx_r
        s_hat = v_hat - dq_r  # Eq. (40): J+ (K+ E^_F + K- E^_X) + J- e^_x2, since K+ K + K- = I
        if self.cfg.jdot_feedforward:
            ddq_r = ddq_r - Jp @ (dJ @ v_hat)
        xin = self._xin
        xin[: self.n] = q
        xin[self.n:] = v_hat
        xi = self.net.features(xin)
        v_c = -self.rho * switch(s_hat, self.cfg.robust)
        tau = M @ ddq_r + C @ dq_r + G - self.K_d * s_hat + tau_e + xi @ self.W + v_c
        if self.gamma:
            self.W -= (self.dt * self.gamma) * np.outer(xi, s_hat)
        self.s_hat = s_hat
        return tau
