"""The observer interface: joint velocity estimates from measured joint positions.

Configurations q, q^ (nq,) live on the joint manifold: an observer advances its q^ by
``nominal.integrate`` and takes its innovation by ``nominal.difference``; velocities
have n = nv values.
"""

from __future__ import annotations

import copy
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
    """One period: ``update(q)`` corrects with the new measurement and gives the estimate at
    t_k; ``predict`` propagates over the period with the applied torque.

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
    def update(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q_hat (nq,), v_hat [rad/s] (n,)) at t_k, corrected with the measurement q_k (nq,)."""

    def predict(self, q: np.ndarray, tau: np.ndarray, tau_e: np.ndarray, terms: ModelTerms) -> None:
        """Propagate over one period from q (nq,) with torque tau and contact torque tau_e [N m] held."""

    #: attributes that make up the whole state (for ``state`` and ``restore``)
    _state_attrs: tuple[str, ...] = ()

    def state(self) -> dict:
        """A copy of the whole state (estimates, weights, anything pending)."""
        return {a: copy.deepcopy(getattr(self, a)) for a in self._state_attrs}

    def restore(self, state: dict) -> None:
        """Return to a state from :meth:`state`."""
        for a, v in state.items():
            setattr(self, a, copy.deepcopy(v))

    @abstractmethod
    def estimate(self, q) -> tuple[np.ndarray, np.ndarray]:
        """The current (q_hat [rad], v_hat [rad/s]) at the latest measurement q [rad], without advancing."""

    def clear_pending(self) -> None:
        """Drop any update deferred to the next ``update`` (after the state is set by hand)."""
