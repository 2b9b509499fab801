"""The observer interface: joint velocity estimates from measured joint positions.

Configurations q, q^ (nq,) live on the joint manifold: an observer advances its q^ by
``nominal.integrate`` and takes its innovation by ``nominal.difference``; velocities
have n = nv values.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..robot import ModelTerms, RobotModel

__all__ = ["Observer", "ObserverContext"]


@dataclass(frozen=True)
class ObserverContext:
    """What an observer may use: the nominal model, the period, and (oracle only) the plant."""

    nominal: RobotModel
    dt: float  # [s] control period
    q0: np.ndarray  # (nq,) initial configuration (measured), on the joint manifold
    true_velocity: Optional[Callable[[], np.ndarray]] = None  # the oracle's privilege


class Observer(ABC):
    """One period: ``observe(q)`` gives the estimate at t_k; ``advance`` propagates to t_k+1.

    ``state_fields`` names the attributes that hold the observer's state between periods,
    each with its kind: ``"q"`` (a configuration, on the joint manifold) or ``"v"`` (a
    vector). ``robust_fields`` and ``learning_fields`` name the robust gains and the
    learning rates that the stability check sets to zero (:mod:`hpf_pin.stability`).
    """

    name = "observer"
    state_fields: tuple[tuple[str, str], ...] = ()
    robust_fields: tuple[str, ...] = ()
    learning_fields: tuple[str, ...] = ()

    @abstractmethod
    def reset(self) -> None:
        """Return to the initial estimate."""

    @abstractmethod
    def observe(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q_hat (nq,), v_hat [rad/s] (n,)) at the measured configuration q (nq,)."""

    def advance(self, q: np.ndarray, tau: np.ndarray, tau_e: np.ndarray, terms: ModelTerms) -> None:
        """Propagate over one period with torque tau and contact torque tau_e [N m] held."""

    @abstractmethod
    def estimate(self, q) -> tuple[np.ndarray, np.ndarray]:
        """The current (q_hat [rad], v_hat [rad/s]) at the latest measurement q [rad], without advancing."""

    def clear_pending(self) -> None:
        """Drop any update deferred to the next ``observe`` (after the state is set by hand)."""
