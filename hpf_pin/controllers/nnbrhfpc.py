"""NNBRHFPC: an RBF-network hybrid controller with a fixed sliding-mode bound.

A reconstruction in the spirit of ref. [18] (Ghajar, Keshmiri and Bahrami 2018,
"neural-network-based robust hybrid force/position control"), not a transcription:
ref. [18]'s equations were not at hand, so this is the standard form of its class
(BASELINES.md), on the same sliding variable s^ = v^ - dq_r, the same K split and the
same J+, J- as HPFTC (:mod:`.hybrid`):

    tau    = M0 ddq_r + C0(q, v^) dq_r + G0 + W^^T h(q, v^) - K_d s^
             + J^T U_s (lambda_d + K_f lambda~) - rho sgn(s^)
    dW^/dt = -Gamma h s^^T - sigma Gamma W^       (sigma-modification)

with lambda~ = F_d - F. Its rho is fixed, where IHPFC adapts its bound. The nominal part
M0 ddq_r + C0 dq_r + G0 is fed forward and the network learns only the rest, as in
HPFTC and every baseline here. Signs: as in :mod:`.ihpfc` (each dissipative term
opposes s^; tau has +W^^T h, so the gradient part of the law is -Gamma h s^T).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arrays import as_vector
from ..robot import ModelTerms
from ..robust import switch
from .base import ControllerContext, Reference
from .hybrid import RBFHybridController, RBFParams, SlidingTerms, nonnegative_vector

__all__ = ["NNBRHFPCParams", "NNBRHFPC"]


@dataclass(frozen=True)
class NNBRHFPCParams(RBFParams):
    """NNBRHFPC's gains (reconstruction)."""

    K_f: Any = 0.0  # force error gain in J^T (lambda_d + K_f lambda~) [-]
    sigma: Any = 0.0  # sigma-modification [1/s]
    rho: Any = 50.0  # fixed robust bound [N m]


class NNBRHFPC(RBFHybridController):
    """State: the weights W^ (N x n)."""

    name = "nnbrhfpc"
    robust_fields = ("rho",)
    learning_fields = ("gamma",)

    def _init(self, cfg: NNBRHFPCParams, ctx: ControllerContext) -> None:
        self.K_f = nonnegative_vector(cfg.K_f, self.s, "controller.K_f")
        self.rho = as_vector(cfg.rho, self.n, "controller.rho")
        self.sigma = float(cfg.sigma)

    def _torque(self, q, v_hat, F, tau_e, terms: ModelTerms, ref: Reference, sl: SlidingTerms):
        s_hat = sl.s_hat
        h = self.features(q, v_hat)
        tau = (self.nominal_feedforward(terms, sl) + h @ self.W - self.K_d @ s_hat
               + self.force_term(terms.J, F, ref.F_d, self.K_f)
               - self.rho * switch(s_hat, self.cfg.robust))
        if self.gamma:
            self.W -= (self.dt * self.gamma) * (np.outer(h, s_hat) + self.sigma * self.W)
        return tau
