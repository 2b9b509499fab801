"""The controller interface: a joint torque from q, a velocity estimate and the force."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..environment import ContactEnvironment
from ..robot import ModelTerms, RobotModel
from ..stateful import Stateful

__all__ = ["Controller", "ControllerContext", "Reference"]


class Reference(NamedTuple):
    """Desired values at one instant and their first and second time derivatives."""

    F_d: np.ndarray  # (s,) [N]
    dF_d: np.ndarray  # [N/s]
    ddF_d: np.ndarray  # [N/s^2]
    X_d: np.ndarray  # (m,) [m]
    dX_d: np.ndarray  # [m/s]
    ddX_d: np.ndarray  # [m/s^2]
    x_d: np.ndarray  # (n,) joint posture, one value per DOF (the chart: a continuous joint's angle) [rad]
    dx_d: np.ndarray  # [rad/s]
    ddx_d: np.ndarray  # [rad/s^2]


@dataclass(frozen=True)
class ControllerContext:
    """What a controller is built from: the nominal model, the contact split and the period."""

    nominal: RobotModel
    env: ContactEnvironment
    dt: float  # [s]


class Controller(Stateful, ABC):
    """One period: ``step`` returns tau [N m] and advances the controller's own state."""

    name = "controller"
    needs_jdot = True  # whether step() reads terms.dJ (else the loop passes None)

    @abstractmethod
    def reset(self) -> None:
        """Return to the initial state (weights, integrators)."""

    @abstractmethod
    def step(self, t: float, q: np.ndarray, v_hat: np.ndarray, F: np.ndarray, tau_e: np.ndarray,
             terms: ModelTerms, ref: Reference) -> np.ndarray:
        """Torque tau [N m] at time t [s] from the configuration q (nq,), v_hat [rad/s], F [N]
        and tau_e [N m]."""
