"""Raibert and Craig's hybrid position/force control, with computed torque on the nominal model.

The classical baseline (ref. [1]), in its textbook computed-torque form: the selection
matrix S is the position projector K- of the environment, and I - S = K+ K its force
complement, so it runs on the same K split as every other controller here:

    a_X = ddX_d - K_v (X^_2 - dX_d) - K_p (X - X_d)                     [m/s^2]
    a_F = ddF_d - K_Fv (K X^_2 - dF_d) - K_Fp e_F - K_Fi int e_F dt     [N/s^2]
    a_n = ddx_d - K_nv (v^ - dx_d) - K_np (q (-) x_d)                   [rad/s^2]
    tau = M0 [J+ (K- a_X + K+ a_F - dJ v^) + J- a_n] + C0(q, v^) v^ + G0 + J^T U_s F_d

with e_F = F - F_d, X^_2 = J v^ and q (-) x_d the manifold difference from the posture's
configuration (:meth:`RobotModel.difference`; q - x_d unless a joint is continuous).
Since F = K (X - X_e), ddF = K ddX, so K+ a_F is the task acceleration that makes the
force error obey a PI-D law (a force PI with damping on its rate). a_n acts only in the null space J-
(zero for a square J). There
is no learning and no robust term: model errors show as steady-state errors, which
the force integral removes in the force subspace but nothing removes in the position
subspace. J+ and J- are computed as in :mod:`.hybrid` (damped pseudo-inverse).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arrays import as_vector
from ..errors import ConfigError
from ..linalg import damped_pinv
from ..robot import ModelTerms
from .base import Controller, ControllerContext, Reference

__all__ = ["RaibertCraigParams", "RaibertCraig"]


@dataclass(frozen=True)
class RaibertCraigParams:
    """Raibert-Craig's gains."""

    K_p: Any = 625.0  # position stiffness [1/s^2]
    K_v: Any = 50.0  # position damping [1/s]
    K_Fp: Any = 625.0  # force error gain [1/s^2]
    K_Fv: Any = 50.0  # force rate gain [1/s]
    K_Fi: Any = 2000.0  # force integral gain [1/s^3]; Hurwitz needs K_Fv K_Fp > K_Fi
    K_np: Any = 100.0  # null-space posture stiffness [1/s^2]
    K_nv: Any = 20.0  # null-space posture damping [1/s]
    damping: Any = 0.0  # damped least squares for J+ [m]


class RaibertCraig(Controller):
    """State: the force error integral [N s]."""

    name = "raibert_craig"
    state_fields = (("int_e_F", "v"),)
    _state_attrs = ("int_e_F",)

    def __init__(self, cfg: RaibertCraigParams, ctx: ControllerContext):
        env = ctx.env
        n, m, s = ctx.nominal.n, env.m, env.s
        self.cfg, self.dt, self.n, self.robot = cfg, ctx.dt, n, ctx.nominal
        self.K, self.K_plus, self.K_minus, self.U_s = env.K, env.K_plus, env.K_minus, env.U_s
        self.K_p = as_vector(cfg.K_p, m, "controller.K_p")
        self.K_v = as_vector(cfg.K_v, m, "controller.K_v")
        self.K_Fp = as_vector(cfg.K_Fp, s, "controller.K_Fp")
        self.K_Fv = as_vector(cfg.K_Fv, s, "controller.K_Fv")
        self.K_Fi = as_vector(cfg.K_Fi, s, "controller.K_Fi")
        self.K_np = as_vector(cfg.K_np, n, "controller.K_np")
        self.K_nv = as_vector(cfg.K_nv, n, "controller.K_nv")
        for name in ("K_p", "K_v", "K_Fp", "K_Fv", "K_np", "K_nv"):
            if not np.all(getattr(self, name) > 0):
                raise ConfigError(f"controller.{name}: must be > 0, got {getattr(self, name).tolist()}")
        if np.any(self.K_Fi < 0) or np.any(self.K_Fi >= self.K_Fv * self.K_Fp):
            raise ConfigError(f"controller.K_Fi: need 0 <= K_Fi < K_Fv K_Fp for a stable force loop, "
                              f"got {self.K_Fi.tolist()}")
        self.I_n = np.eye(n)
        self.reset()

    def reset(self) -> None:
        self.int_e_F = np.zeros(len(self.K_Fi))

    def step(self, t, q, v_hat, F, tau_e, terms: ModelTerms, ref: Reference):
        M, C, G, X, J, dJ = terms
        Jp = damped_pinv(J, self.cfg.damping)  # J+ (n, m)
        Jm = self.I_n - Jp @ J  # J- (n, n)
        X2 = J @ v_hat  # X^_2 [m/s]
        e_F = F - ref.F_d  # [N]
        a_X = ref.ddX_d - self.K_v * (X2 - ref.dX_d) - self.K_p * (X - ref.X_d)
        a_F = ref.ddF_d - self.K_Fv * (self.K @ X2 - ref.dF_d) - self.K_Fp * e_F - self.K_Fi * self.int_e_F
        e_x = self.robot.difference(self.robot.from_chart(ref.x_d), q)  # q (-) x_d [rad]
        a_n = ref.ddx_d - self.K_nv * (v_hat - ref.dx_d) - self.K_np * e_x
        a_q = Jp @ (self.K_minus @ a_X + self.K_plus @ a_F - dJ @ v_hat) + Jm @ a_n
        tau = M @ a_q + C @ v_hat + G + J.T @ (self.U_s @ ref.F_d)
        self.int_e_F = self.int_e_F + self.dt * e_F
        return tau
