"""NNAHPFC: a two-layer feedforward (sigmoid) network hybrid controller, Lewis-type laws.

A reconstruction in the spirit of ref. [17] (Kumar et al. 2011, "neural network based
hybrid force/position control"), not a transcription: ref. [17]'s equations were not at
hand, so this is the standard form of its class (BASELINES.md; the laws are those of
Lewis, Yesildirek and Liu), on the same sliding variable s^ = v^ - dq_r, the same K
split and the same J+, J- as HPFTC (:mod:`.hybrid`):

    tau    = M0 ddq_r + C0(q, v^) dq_r + G0 + W^^T sigma(V^^T x) - K_d s^
             + J^T U_s (lambda_d + K_f lambda~) - v
    dW^/dt = -F_W sigma^ s^^T + F_W sigma^' V^^T x s^^T - kappa F_W ||s^|| W^
    dV^/dt = -G_V x (sigma^'^T W^ s^)^T - kappa G_V ||s^|| V^
    v      = K_z (||Z^||_F + Z_B) s^,   Z^ = diag(W^, V^)

with sigma^' = diag(sigma^)(I - diag(sigma^)), the input x = [1, c (chart(q), v^, dq_r, ddq_r)]
(c = ``input_scale``) and sigma^ = [1, sigmoid(V^^T x)] (the 1 is the output bias).
W^(0) = 0 and V^(0) is uniform in +-``v_init`` (seeded), as Lewis does. The nominal part
M0 ddq_r + C0 dq_r + G0 is fed forward and the network learns only the rest, as in
HPFTC and every baseline here.

Signs, against s^ (s^ > 0: faster than the reference). Lewis writes r = -s^ (his
errors are q_d - q), so each of his laws changes sign once: with W~ = W - W^ and the
Taylor split W^T sigma - W^^T sigma^ = W~^T (sigma^ - sigma^' V^^T x) + W^^T sigma^' V~^T x
+ w, the laws above cancel the W~ and V~ terms of dV/dt for V = s^T M s / 2 +
tr(W~^T F_W^-1 W~) / 2 + tr(V~^T G_V^-1 V~) / 2, and -v opposes s^.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arrays import as_vector
from ..robot import ModelTerms
from .base import ControllerContext, Reference
from .hybrid import HybridController, HybridParams, SlidingTerms, nonnegative_vector

__all__ = ["NNAHPFCParams", "NNAHPFC"]


@dataclass(frozen=True)
class NNAHPFCParams(HybridParams):
    """NNAHPFC's gains (reconstruction)."""

    K_f: Any = 0.0  # force error gain in J^T (lambda_d + K_f lambda~) [-]
    hidden: Any = 10  # hidden sigmoid nodes L
    F_W: Any = 5.0  # output-layer rate
    G_V: Any = 5.0  # hidden-layer rate
    kappa: Any = 0.0  # e-modification [s/rad]
    K_z: Any = 0.0  # robust gain [N m s/rad]
    Z_B: Any = 10.0  # bound of the ideal weights ||Z||_F
    input_scale: Any = 1.0  # c, per input of (q, v^, dq_r, ddq_r) or one for all
    v_init: Any = 0.1  # V^(0) uniform in +-v_init
    seed: Any = 0


class NNAHPFC(HybridController):
    """State: the output weights W^ ((L+1) x n) and the hidden weights V^ ((4n+1) x L)."""

    name = "nnahpfc"
    robust_fields = ("K_z",)
    learning_fields = ("F_W", "G_V")
    _state_attrs = ("W", "V", "s_hat")

    def _init(self, cfg: NNAHPFCParams, ctx: ControllerContext) -> None:
        n = self.n
        self.K_f = nonnegative_vector(cfg.K_f, self.s, "controller.K_f")
        self.c = as_vector(cfg.input_scale, 4 * n, "controller.input_scale")
        self.L = int(cfg.hidden)
        self.F_W, self.G_V = float(cfg.F_W), float(cfg.G_V)
        self.kappa, self.K_z, self.Z_B = float(cfg.kappa), float(cfg.K_z), float(cfg.Z_B)
        self._x = np.ones(4 * n + 1)
        rng = np.random.default_rng(cfg.seed)
        self.V0 = rng.uniform(-cfg.v_init, cfg.v_init, size=(4 * n + 1, self.L))

    def reset(self) -> None:
        self.W = np.zeros((self.L + 1, self.n))
        self.V = self.V0.copy()
        self.s_hat = np.zeros(self.n)

    def _torque(self, q, v_hat, F, tau_e, terms: ModelTerms, ref: Reference, sl: SlidingTerms):
        n, s_hat = self.n, sl.s_hat
        x = self._x  # [1, c (chart(q), v^, dq_r, ddq_r)]
        x[1:n + 1] = self.robot.chart(q)
        x[n + 1:2 * n + 1] = v_hat
        x[2 * n + 1:3 * n + 1] = sl.dq_r
        x[3 * n + 1:] = sl.ddq_r
        x[1:] *= self.c
        sg = 1.0 / (1.0 + np.exp(-np.clip(x @ self.V, -50.0, 50.0)))  # sigmoid(V^T x), (L,)
        sig = np.concatenate(([1.0], sg))  # with the output bias, (L+1,)
        dsg = sg * (1.0 - sg)  # diagonal of sigma', (L,)
        W, V = self.W, self.V
        z_norm = np.sqrt(np.sum(W * W) + np.sum(V * V))  # ||Z^||_F
        v_rob = self.K_z * (z_norm + self.Z_B) * s_hat
        tau = (self.nominal_feedforward(terms, sl) + sig @ W - self.K_d @ s_hat
               + self.force_term(terms.J, F, ref.F_d, self.K_f) - v_rob)
        dt, s_norm = self.dt, float(np.linalg.norm(s_hat))
        # sigma'_aug V^T x: zero for the bias row
        sVx = np.concatenate(([0.0], dsg * (x @ V)))
        Ws = dsg * (W[1:] @ s_hat)  # sigma'^T W^ s^ over the hidden nodes, (L,)
        dW = -np.outer(sig - sVx, s_hat) - (self.kappa * s_norm) * W
        dV = -np.outer(x, Ws) - (self.kappa * s_norm) * V
        self.W = W + (dt * self.F_W) * dW
        self.V = V + (dt * self.G_V) * dV
        return tau
