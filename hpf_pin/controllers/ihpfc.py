"""IHPFC: an RBF-network hybrid controller with an adaptive robust bound.

A reconstruction in the spirit of ref. [19] (Rani and Kumar 2018, "intelligent hybrid
force/position control"), not a transcription: ref. [19]'s equations were not at hand,
so this is the standard form of its class (BASELINES.md), on the same sliding variable
s^ = v^ - dq_r, the same K split and the same J+, J- as HPFTC (:mod:`.hybrid`):

    tau     = M0 ddq_r + C0(q, v^) dq_r + G0 + W^^T h(q, v^) - K_d s^
              + J^T U_s (lambda_d + K_f lambda~) - delta^ sgn(s^)
    d delta^/dt = gamma_delta ||s^||                  (clipped to [0, delta_max])
    dW^/dt  = -Gamma h s^^T - kappa Gamma ||s^|| W^   (e-modification)

with lambda = F, lambda~ = F_d - F, and U_s the force directions (force coordinates to
task wrench). Like every baseline here, the nominal part M0 ddq_r + C0 dq_r + G0 of the
dynamics M ddq_r + C dq_r + G + F is fed forward and the network learns only the rest,
as HPFTC does.

Signs, against s^ (s^ > 0: faster than the reference). With M ds^/dt = tau - (M ddq_r +
C dq_r + G + F + tau_d + tau_e) - C s^ and V = s^T M s / 2 + tr(W~^T Gamma^-1 W~) / 2,
W~ = W - W^: -K_d s^ and -delta^ sgn(s^) give s^T(.) <= 0; the weight law makes the
W~ terms cancel (tau has +W^^T h, so dW^/dt = -Gamma h s^T); the force term pushes
along the force direction when F < F_d; and the bound grows while s^ != 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..robot import ModelTerms
from ..robust import switch
from .base import ControllerContext, Reference
from .hybrid import RBFHybridController, RBFParams, SlidingTerms, nonnegative_vector

__all__ = ["IHPFCParams", "IHPFC"]


@dataclass(frozen=True)
class IHPFCParams(RBFParams):
    """IHPFC's gains (reconstruction)."""

    K_f: Any = 0.0  # force error gain in J^T (lambda_d + K_f lambda~) [-]
    kappa: Any = 0.0  # e-modification [s/rad]
    delta0: Any = 0.0  # delta^(0) [N m]
    gamma_delta: Any = 50.0  # rate of the bound [N m / rad]
    delta_max: Any = None  # cap of delta^ [N m]; None: no cap


class IHPFC(RBFHybridController):
    """State: the weights W^ (N x n) and the robust bound delta^ [N m]."""

    name = "ihpfc"
    robust_fields = ("delta", "gamma_delta")
    learning_fields = ("gamma",)
    _state_attrs = ("W", "s_hat", "delta")

    def _init(self, cfg: IHPFCParams, ctx: ControllerContext) -> None:
        self.K_f = nonnegative_vector(cfg.K_f, self.s, "controller.K_f")
        self.kappa = float(cfg.kappa)
        self.gamma_delta = float(cfg.gamma_delta)
        self.delta_max = np.inf if cfg.delta_max is None else float(cfg.delta_max)

    def reset(self) -> None:
        super().reset()
        self.delta = float(self.cfg.delta0)

    def _torque(self, q, v_hat, F, tau_e, terms: ModelTerms, ref: Reference, sl: SlidingTerms):
        s_hat = sl.s_hat
        h = self.features(q, v_hat)
        tau = (self.nominal_feedforward(terms, sl) + h @ self.W - self.K_d @ s_hat
               + self.force_term(terms.J, F, ref.F_d, self.K_f)
               - self.delta * switch(s_hat, self.cfg.robust))
        dt, s_norm = self.dt, float(np.linalg.norm(s_hat))
        if self.gamma:
            self.W -= (dt * self.gamma) * (np.outer(h, s_hat) + (self.kappa * s_norm) * self.W)
        self.delta = min(max(self.delta + dt * self.gamma_delta * s_norm, 0.0), self.delta_max)
        return tau
