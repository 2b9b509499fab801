"""Finite difference of q through a first-order low-pass filter: what practitioners do.

    v_raw[k] = (q[k] (-) q[k-1]) / dt       (the manifold difference, RobotModel.difference)
    v^[k]    = v^[k-1] + a (v_raw[k] - v^[k-1]),   a = 1 - exp(-2 pi f_c dt)

i.e. the exact zero-order-hold discretisation of dv^/dt = 2 pi f_c (v_raw - v^). The
estimate at t_k uses q up to t_k, so it lags the true velocity by about
dt/2 + 1/(2 pi f_c). No model is used; q^ is the measured q.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arrays import as_vector
from .base import Observer, ObserverContext

__all__ = ["FDParams", "FiniteDifferenceObserver"]


@dataclass(frozen=True)
class FDParams:
    """The filtered finite difference's cut-off and initial estimate."""

    cutoff: Any = 50.0  # f_c [Hz]
    v_hat0: Any = None  # [rad/s]; default: zero


class FiniteDifferenceObserver(Observer):
    """State: the previous measurement q[k-1] (nq,) and the filtered estimate v^ [rad/s]."""

    name = "fd"
    state_fields = (("q_prev", "q"), ("v_hat", "v"))
    _state_attrs = ("q_prev", "v_hat", "_first")

    def __init__(self, cfg: FDParams, ctx: ObserverContext):
        n = ctx.nominal.n
        self.robot = ctx.nominal
        self.cfg = cfg
        self.dt = ctx.dt
        self.q0 = np.asarray(ctx.q0, dtype=float).copy()
        self.a = 1.0 - np.exp(-2.0 * np.pi * cfg.cutoff * ctx.dt)  # filter coefficient in (0, 1)
        self.v_hat0 = as_vector(0.0 if cfg.v_hat0 is None else cfg.v_hat0, n, "observer.v_hat0")
        self.reset()

    def reset(self) -> None:
        self.q_prev = self.q0.copy()
        self.v_hat = self.v_hat0.copy()
        self._first = True

    def estimate(self, q):
        return self.q_prev, self.v_hat

    def clear_pending(self) -> None:
        self._first = False

    def update(self, q):
        if self._first:  # no previous sample: keep v^0
            self._first = False
        else:
            v_raw = self.robot.difference(self.q_prev, q) / self.dt
            self.v_hat = self.v_hat + self.a * (v_raw - self.v_hat)
        self.q_prev = np.array(q, dtype=float)
        return self.q_prev, self.v_hat
