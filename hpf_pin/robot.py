"""A serial arm loaded from a URDF through Pinocchio: M, C, G, X, J and dJ/dt.

Every model quantity comes from Pinocchio. The hot loop calls :meth:`RobotModel.terms`
once per control period; the single-quantity methods are for tests and tools.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np
import pinocchio as pin

from .errors import DimensionError, FrameNotFound, ModelError

__all__ = ["RobotModel", "ModelTerms", "TASK_AXES"]

TASK_AXES = ("x", "y", "z")


class ModelTerms(NamedTuple):
    """Model quantities at one (q, v), in SI units, world-aligned task coordinates."""

    M: np.ndarray  # (n, n) joint-space inertia [kg m^2]
    C: np.ndarray  # (n, n) Christoffel-consistent Coriolis matrix [kg m^2/s]
    G: np.ndarray  # (n,) generalised gravity [N m]
    X: np.ndarray  # (m,) task position of the end-effector frame [m]
    J: np.ndarray  # (m, n) task Jacobian, dX/dt = J dq/dt [m/rad]
    dJ: np.ndarray  # (m, n) its time derivative [m/(rad s)]


def _axis_rows(axes: Sequence[str]) -> np.ndarray:
    rows = []
    for a in axes:
        if a not in TASK_AXES:
            raise ModelError(f"task axis {a!r} is not one of {list(TASK_AXES)}")
        rows.append(TASK_AXES.index(a))
    if len(set(rows)) != len(rows) or not rows:
        raise ModelError(f"task axes {list(axes)} must be distinct and non-empty")
    return np.array(rows, dtype=int)


class RobotModel:
    """A fixed-base serial arm with one end-effector frame and a position task.

    ``task_axes`` picks the rows of the world-frame position that form the task
    (m = len(task_axes)); the paper's planar arm uses ("x", "y").
    """

    def __init__(
        self,
        model: pin.Model,
        ee_frame: str,
        task_axes: Sequence[str] = TASK_AXES,
        name: str = "robot",
    ):
        _check_serial_fixed_base(model)
        frames = [f.name for f in model.frames]
        if not model.existFrame(ee_frame):
            raise FrameNotFound(ee_frame, frames)
        self.model = model
        self.data = model.createData()
        self.name = name
        self.ee_frame = ee_frame
        self.ee_frame_id = model.getFrameId(ee_frame)
        self.task_axes = tuple(task_axes)
        self._rows = _axis_rows(self.task_axes)
        self.n = model.nv  # joints
        self.m = len(self._rows)  # task dimensions
        self.joint_names = [model.names[i] for i in range(1, model.njoints)]
        self._ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    # ------------------------------------------------------------------ loading
    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        ee_frame: str,
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        task_axes: Sequence[str] = TASK_AXES,
    ) -> "RobotModel":
        """Load a URDF file; ``gravity`` is the world gravity vector [m/s^2]."""
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"URDF file {str(path)!r} does not exist")
        return cls.from_urdf_string(path.read_text(), ee_frame, gravity, task_axes, name=path.stem)

    @classmethod
    def from_urdf_string(
        cls,
        xml: str,
        ee_frame: str,
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        task_axes: Sequence[str] = TASK_AXES,
        name: str = "robot",
    ) -> "RobotModel":
        """Build from URDF text; ``gravity`` is the world gravity vector [m/s^2]."""
        try:
            model = pin.buildModelFromXML(xml)
        except Exception as exc:  # Pinocchio raises ValueError or RuntimeError
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ModelError(f"URDF does not parse: {first}") from None
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ModelError(f"gravity must be 3 finite numbers [m/s^2], got {list(np.ravel(g))}")
        model.gravity.linear = g
        return cls(model, ee_frame, task_axes, name=name or model.name)

    # ------------------------------------------------------------ hot-loop call
    def terms(self, q: np.ndarray, v: np.ndarray) -> ModelTerms:
        """Everything the loop needs at (q [rad], v [rad/s]), from one pass of calls."""
        M, C, G = self.dynamics(q, v)
        X, J, dJ = self.kinematics(q, v)
        return ModelTerms(M, C, G, X, J, dJ)

    def dynamics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M [kg m^2], C [kg m^2/s], G [N m]) at (q, v)."""
        model, data = self.model, self.data
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, v).copy()
        G = pin.computeGeneralizedGravity(model, data, q).copy()
        return M, C, G

    def kinematics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(X [m], J, dJ/dt) of the task at (q, v)."""
        model, data, fid, rows = self.model, self.data, self.ee_frame_id, self._rows
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        X = pin.updateFramePlacement(model, data, fid).translation[rows]
        J = pin.getFrameJacobian(model, data, fid, self._ref)[rows]
        dJ = pin.getFrameJacobianTimeVariation(model, data, fid, self._ref)[rows]
        return X, J, dJ

    # ---------------------------------------------------- single quantities
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) [kg m^2], symmetric positive definite."""
        self._check_q(q)
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) [kg m^2/s] with dM/dt - 2C skew-symmetric."""
        self._check_q(q, v)
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) [N m]."""
        self._check_q(q)
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """Task position X = L(q) of the end-effector frame [m]."""
        self._check_q(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.ee_frame_id].translation[self._rows].copy()

    def ee_placement(self, q: np.ndarray) -> pin.SE3:
        """Full world placement of the end-effector frame."""
        self._check_q(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return pin.SE3(self.data.oMf[self.ee_frame_id])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian J(q), shape (m, n) [m/rad]."""
        self._check_q(q)
        J = pin.computeFrameJacobian(self.model, self.data, q, self.ee_frame_id, self._ref)
        return J[self._rows].copy()

    def jacobian_dot(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """dJ/dt at (q, v), shape (m, n) [m/(rad s)]."""
        self._check_q(q, v)
        return self.kinematics(q, v)[2].copy()

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics M a + C v + G [N m] (Pinocchio's RNEA)."""
        self._check_q(q, v, a)
        return pin.rnea(self.model, self.data, q, v, a).copy()

    # ------------------------------------------------------------- helpers
    def frame_names(self) -> list[str]:
        return [f.name for f in self.model.frames]

    def _check_q(self, *arrays: np.ndarray) -> None:
        for a in arrays:
            if np.shape(a) != (self.n,):
                raise DimensionError(f"expected a vector of {self.n} joint values, got shape {np.shape(a)}")


def _check_serial_fixed_base(model: pin.Model) -> None:
    if model.njoints <= 1 or model.nv == 0:
        raise ModelError("the URDF has no actuated joint (every joint is fixed)")
    for i in range(1, model.njoints):
        jm = model.joints[i]
        kind = jm.shortname()
        if kind == "JointModelFreeFlyer" or kind == "JointModelPlanar":
            raise ModelError(
                f"joint {model.names[i]!r} is a floating base ({kind}); only fixed-base arms are supported"
            )
        if jm.nq != jm.nv or jm.nv != 1:
            raise ModelError(
                f"joint {model.names[i]!r} ({kind}) has nq={jm.nq}, nv={jm.nv}; "
                "only single-DOF revolute or prismatic joints are supported"
            )
        if model.parents[i] != i - 1:
            raise ModelError(
                f"the model is not a serial chain: joint {model.names[i]!r} hangs from "
                f"{model.names[model.parents[i]]!r}, not from {model.names[i - 1]!r}"
            )
