"""A high-gain observer (HGO), in the spirit of ref. [24] (Su, Muller and Zheng 2007).

This is a reconstruction, not a transcription: ref. [24]'s equations were not at hand,
so this is the standard Khalil-type high-gain observer of its class, per joint:

    dq^/dt = v^ + (alpha1/eps) (q (-) q^)
    dv^/dt = (alpha2/eps^2) (q (-) q^) [+ M0^-1(q) (tau - tau_e - C0(q, v^) v^ - G0(q))]

with q (-) q^ the manifold difference (:meth:`RobotModel.difference`; q - q^ unless a
joint is continuous), and q^ advanced by q^ (+) dt dq^/dt.

with s^2 + alpha1 s + alpha2 Hurwitz (alpha1, alpha2 > 0); the bracketed model term is
optional (``model_term``, off by default: with a poor nominal model its error enters v^
as a bias of about eps (alpha1/alpha2) times the acceleration error; on the paper's
scenario, whose nominal masses are 20 to 50 % off, it makes the HGO several times worse). A high-gain observer
peaks at start-up when q^(0) != q(0).
Two cures (``anti_peaking``):

- ``ramp``: eps = 1/R(t), R growing linearly from 1/eps0 to 1/eps over ``t_ramp``;
- ``saturation``: the estimate handed to the controller (and to the model term) is
  v^ clipped to +-``v_max``; the observer's own state is not clipped (Khalil's global
  saturation of the estimate).

Discretisation: semi-implicit Euler, as the NNO (v^ first, then q^ with the new v^).
It is stable iff 0 < dt alpha1/eps < 2 and dt^2 alpha2/eps^2 < 4 - 2 dt alpha1/eps,
which is checked at construction for the final eps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..arrays import as_vector
from ..errors import ConfigError
from ..robot import ModelTerms
from .base import Observer, ObserverContext

__all__ = ["HGOParams", "HighGainObserver", "GainRamp", "EstimateSaturation"]


class GainRamp(NamedTuple):
    """eps = 1/R(t), R rising linearly from 1/eps0 to 1/eps over t_ramp [s]."""

    type: str = "ramp"
    eps0: float = 0.1  # [s] initial eps (small gain)
    t_ramp: float = 1.0  # [s]


class EstimateSaturation(NamedTuple):
    """The estimate leaving the observer is clipped to +-v_max [rad/s]."""

    type: str = "saturation"
    v_max: Any = 5.0  # [rad/s], per joint or one for all


@dataclass(frozen=True)
class HGOParams:
    """The HGO's gains (scalars or one per joint) and options."""

    alpha1: Any = 9.0  # [-]
    alpha2: Any = 6.0  # [-]
    eps: Any = 0.01  # [s] final eps
    model_term: Any = False  # add M0^-1 (tau - tau_e - C0 v^ - G0)
    anti_peaking: Any = None
    q_hat0: Any = None  # [rad] one per DOF (a continuous joint's angle); default: the measured q(0)
    v_hat0: Any = None  # [rad/s]; default: zero


class HighGainObserver(Observer):
    """State: q^ (nq,), v^ [rad/s] and the period count (for the gain ramp)."""

    name = "hgo"
    state_fields = (("q_hat", "q"), ("v_hat", "v"))
    _state_attrs = ("q_hat", "v_hat", "k", "_v_out")

    def __init__(self, cfg: HGOParams, ctx: ObserverContext):
        n = ctx.nominal.n
        self.robot = robot = ctx.nominal
        self.cfg = cfg
        self.dt = ctx.dt
        self.alpha1 = as_vector(cfg.alpha1, n, "observer.alpha1")
        self.alpha2 = as_vector(cfg.alpha2, n, "observer.alpha2")
        if not (np.all(self.alpha1 > 0) and np.all(self.alpha2 > 0)):
            raise ConfigError(f"observer.alpha1, alpha2: must be > 0 for s^2 + alpha1 s + alpha2 to be Hurwitz, "
                              f"got {self.alpha1.tolist()}, {self.alpha2.tolist()}")
        r = self.dt / cfg.eps  # as a numpy float: a huge ratio gives inf, never an OverflowError
        h1 = np.float64(r) * self.alpha1
        with np.errstate(over="ignore"):
            h2 = np.float64(r) ** 2 * self.alpha2
        if not (np.all(np.isfinite(h2))) or np.any(h1 >= 2.0) or np.any(h2 >= 4.0 - 2.0 * h1):
            raise ConfigError(f"observer.eps: {cfg.eps:g} s is too small for dt = {self.dt:g} s with alpha1 = "
                              f"{self.alpha1.tolist()}, alpha2 = {self.alpha2.tolist()}: the discretised observer "
                              f"is unstable (need dt alpha1/eps < 2 and (dt/eps)^2 alpha2 < 4 - 2 dt alpha1/eps)")
        ap = cfg.anti_peaking
        self.v_max = None
        if ap is not None and ap.type == "saturation":
            self.v_max = as_vector(ap.v_max, n, "observer.anti_peaking.v_max")
            if not np.all(self.v_max > 0):
                raise ConfigError(f"observer.anti_peaking.v_max: must be > 0, got {self.v_max.tolist()}")
        self.q_hat0 = (np.array(ctx.q0, dtype=float) if cfg.q_hat0 is None
                       else robot.from_chart(as_vector(cfg.q_hat0, n, "observer.q_hat0")))
        self.v_hat0 = as_vector(0.0 if cfg.v_hat0 is None else cfg.v_hat0, n, "observer.v_hat0")
        self.reset()

    def reset(self) -> None:
        self.q_hat = self.q_hat0.copy()
        self.v_hat = self.v_hat0.copy()
        self.k = 0
        self._v_out = self._output()

    def eps(self, t: float) -> float:
        """eps [s] at time t [s] (constant unless the gain ramps)."""
        ap = self.cfg.anti_peaking
        if ap is None or ap.type != "ramp" or t >= ap.t_ramp:
            return self.cfg.eps
        R0, R1 = 1.0 / ap.eps0, 1.0 / self.cfg.eps
        return 1.0 / (R0 + (R1 - R0) * t / ap.t_ramp)

    def _output(self) -> np.ndarray:
        if self.v_max is None:
            return self.v_hat
        return np.clip(self.v_hat, -self.v_max, self.v_max)

    def estimate(self, q):
        return self.q_hat, self._output()

    def update(self, q):
        self._v_out = self._output()
        return self.q_hat, self._v_out

    def predict(self, q, tau, tau_e, terms: ModelTerms) -> None:
        dt = self.dt
        eps = self.eps(self.k * dt)
        e = self.robot.difference(self.q_hat, q)  # q (-) q^ [rad]
        dv = (self.alpha2 / (eps * eps)) * e
        if self.cfg.model_term:
            # C0 and the model term are evaluated at the estimate the controller saw
            dv = dv + np.linalg.solve(terms.M, tau - tau_e - terms.C @ self._v_out - terms.G)
        self.v_hat = self.v_hat + dt * dv
        self.q_hat = self.robot.integrate(self.q_hat, dt * (self.v_hat + (self.alpha1 / eps) * e))
        self.k += 1
