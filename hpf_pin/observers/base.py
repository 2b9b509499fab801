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
from ..stateful import Stateful

__all__ = ["Observer", "ObserverContext"]


@dataclass(frozen=True)
class ObserverContext:
    """What an observer may use: the nominal model, the period, and (oracle only) the plant."""

    nominal: RobotModel
    dt: float  # [s] control period
    q0: np.ndarray  # (nq,) initial configuration (measured), on the joint manifold
    true_velocity: Optional[Callable[[], np.ndarray]] = None  # the oracle's privilege


class Observer(Stateful, ABC):
    """One period: ``update(q)`` corrects with the new measurement and gives the estimate at
    t_k; ``predict`` propagates over the period with the applied torque.

    The declared state (``state_fields``, ``state()``, ``restore()``) is :class:`Stateful`'s.
    """

    name = "observer"

    @abstractmethod
    def reset(self) -> None:
        """Return to the initial estimate."""

    @abstractmethod
    def update(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q_hat (nq,), v_hat [rad/s] (n,)) at t_k, corrected with the measurement q_k (nq,)."""

    def predict(self, q: np.ndarray, tau: np.ndarray, tau_e: np.ndarray, terms: ModelTerms) -> None:
        """Propagate over one period from q (nq,) with torque tau and contact torque tau_e [N m] held."""

    @abstractmethod
    def estimate(self, q) -> tuple[np.ndarray, np.ndarray]:
        """The current (q_hat [rad], v_hat [rad/s]) at the latest measurement q [rad], without advancing."""

    def clear_pending(self) -> None:
        """Drop any update deferred to the next ``update`` (after the state is set by hand)."""
