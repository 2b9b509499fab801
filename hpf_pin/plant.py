"""The simulated arm: actual dynamics, friction, disturbance and contact, integrated.

    M(q) ddq + C(q, dq) dq + G(q) + F_n(dq) + tau_d(t) = tau - J^T(q) F_e(q)     (1)

The control torque is held over the control period, which the plant integrates in
``substeps`` steps of RK4 (default) or semi-implicit Euler. Accelerations come from
Pinocchio's ABA on the actual model. q lives on the joint manifold and advances by
q (+) dq (:meth:`RobotModel.integrate`); RK4's stages are q (+) h/2 v, and its step
q (+) h/6 (v + 2 v2 + 2 v3 + v4). Only q and the measured contact force F_e leave the
plant; the true velocity is kept for logging and for the oracle observer.
"""

from __future__ import annotations

from typing import Literal, Optional

import numpy as np
import pinocchio as pin

from .environment import ContactEnvironment
from .robot import RobotModel
from .trajectories import VectorTrajectory

__all__ = ["Plant"]


class Plant:
    """State (q (nq,), v [rad/s] (n,)) of the actual arm in contact with the environment.

    ``q0`` is a configuration (nq,) (see :meth:`RobotModel.from_chart`).
    """

    def __init__(
        self,
        robot: RobotModel,
        env: ContactEnvironment,
        q0: np.ndarray,
        v0: np.ndarray,
        viscous: Optional[np.ndarray] = None,
        coulomb: Optional[np.ndarray] = None,
        disturbance: Optional[VectorTrajectory] = None,
        substeps: int = 2,
        integrator: Literal["rk4", "semi_implicit"] = "rk4",
    ):
        self.robot = robot
        self.env = env
        n = robot.n
        self.viscous = np.zeros(n) if viscous is None else np.asarray(viscous, float)  # [N m s/rad]
        self.coulomb = np.zeros(n) if coulomb is None else np.asarray(coulomb, float)  # [N m]
        self._coulomb_on = bool(np.any(self.coulomb))
        self.disturbance = disturbance
        self.substeps = int(substeps)
        self.integrator = integrator
        self.q0 = np.asarray(q0, float).copy()
        self.v0 = np.asarray(v0, float).copy()
        self._model = robot.model
        self._data = robot.model.createData()  # the plant's own data
        self.reset()

    def reset(self) -> None:
        self.t = 0.0
        self.q = self.q0.copy()
        self.v = self.v0.copy()
        self._measured = None  # contact at the current state, valid until the state moves
        self._td_t, self._td = None, None

    # ------------------------------------------------------------ physics
    def contact(self, q: np.ndarray, v: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(X, J, F_e [N]) at (q, v) in the task coordinates of the robot model."""
        pin.computeJointJacobians(self._model, self._data, q)
        X, J = self.robot.task_from(self._data)
        dX = None if (v is None or self.env.D_e is None) else J @ v
        return X, J, self.env.wrench(X, dX)

    def tau_d(self, t: float) -> np.ndarray:
        """External disturbance tau_d(t) [N m] (RK4 asks twice for each midpoint: cached)."""
        if self.disturbance is None:
            return 0.0
        if t != self._td_t:
            self._td_t, self._td = t, self.disturbance.value(t)
        return self._td

    def friction(self, v: np.ndarray) -> np.ndarray:
        """F_n(v) [N m]: viscous plus Coulomb."""
        f = self.viscous * v
        if self._coulomb_on:
            f = f + self.coulomb * np.sign(v)
        return f

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, contact=None) -> np.ndarray:
        """ddq [rad/s^2] from Eq. (1); ``contact`` = (X, J, F_e) at (q, v) if already known."""
        _, J, F_e = self.contact(q, v) if contact is None else contact
        u = tau - J.T @ F_e - self.friction(v) - self.tau_d(t)
        return pin.aba(self._model, self._data, q, v, u).copy()

    def step(self, tau: np.ndarray, dt: float) -> None:
        """Hold tau [N m] for dt [s]."""
        h = dt / self.substeps
        q, v, t = self.q, self.v, self.t
        f, step = self.acceleration, self.robot.integrate  # q (+) dq
        known, self._measured = self._measured, None  # the contact at the current state, from measure()
        for _ in range(self.substeps):
            if self.integrator == "rk4":
                a1 = f(t, q, v, tau, known)
                q2, v2 = step(q, 0.5 * h * v), v + 0.5 * h * a1
                a2 = f(t + 0.5 * h, q2, v2, tau)
                q3, v3 = step(q, 0.5 * h * v2), v + 0.5 * h * a2
                a3 = f(t + 0.5 * h, q3, v3, tau)
                q4, v4 = step(q, h * v3), v + h * a3
                a4 = f(t + h, q4, v4, tau)
                q = step(q, (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4))
                v = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            else:
                v = v + h * f(t, q, v, tau, known)
                q = step(q, h * v)
            known = None
            t += h
        self.q, self.v, self.t = q, v, t

    # -------------------------------------------------------- measurements
    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """What leaves the plant: (q (nq,), F_e [N])."""
        self._measured = self.contact(self.q, self.v)
        return self.q.copy(), self._measured[2]

    def true_velocity(self) -> np.ndarray:
        return self.v.copy()
