"""The actual arm in MuJoCo: the same URDF text the native plant reads, imported and edited with MjSpec.

:func:`arm_spec` reads the URDF through MuJoCo's importer and edits the spec so that it describes the
arm of the :class:`~hpf_pin.robot.RobotModel` Pinocchio built from that text, and nothing else:

- gravity is the robot's; the actuated joints are the robot's, mapped by name to Pinocchio's order
  (:class:`MujocoArm`); a continuous joint is an unlimited hinge whose angle [rad] is the project's
  chart (:meth:`RobotModel.chart`); every other joint is removed and its child body moved to the
  locked value (``robot.locked``, else the neutral 0), as Pinocchio's reduced model fixes it;
- the tool frame is the site ``TOOL_SITE``, placed from Pinocchio's frame placement relative to its
  parent joint (the body that joint moves);
- what MuJoCo imports that the native plant does not have is removed: every geom (visual and collision;
  the ``package://`` meshes MuJoCo cannot open go with them), mesh and texture asset, joint damping,
  friction loss, armature and stiffness (``<dynamics>``), equality constraints (``<mimic>``),
  tendons and actuators. Inertias come from the URDF's inertial blocks alone (no inertia from geoms);
- joint limits: each position-limited joint (:attr:`RobotModel.position_limited`) keeps its URDF range
  [rad or m] as MuJoCo's limit constraint, or none with ``joint_limits=False``. The native plant's stop
  is a one-sided spring-damper torque (:mod:`hpf_pin.joint_limits`); MuJoCo's is a soft constraint.
  Both are absent within the range. The constraint's ``solref`` is (``h / OMEGA_H``, ``ZETA``), the
  native stop's natural frequency and damping ratio per unit effective inertia at the substep h [s];
- ``compiler.boundinertia`` and ``compiler.boundmass`` are ``BOUND`` (1e-12 kg m^2, kg): MuJoCo refuses a
  moving body without mass or inertia (the paper's arm has point masses; many URDFs have massless links
  between joints); a body heavier than that is unchanged. On the two-link arm this bound moves the mass
  matrix by 7e-13 relative (1e-9 would move it by 7e-10).

:func:`compile_spec` compiles it; whatever MuJoCo refuses is a ModelError of one line with MuJoCo's own
message. The model integrates with RK4 by default (the native plant's integrator).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import joint_limits as jl
from ..errors import ModelError
from ..robot import RobotModel
from .engines import require_mujoco

__all__ = ["BOUND", "TOOL_SITE", "MujocoArm", "arm_spec", "compile_spec", "build_arm"]

BOUND = 1e-12  # [kg m^2 and kg] MuJoCo's lower bound on a moving body's inertia and mass
TOOL_SITE = "hpf_pin_tool"  # the site at the robot's tool frame


def _one_line(exc: Exception) -> str:
    """MuJoCo's message as one line (its lines joined by "; ")."""
    lines = [s.strip() for s in str(exc).strip().splitlines() if s.strip()]
    return "; ".join(lines) or type(exc).__name__


def _rotation(mujoco, quat) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    return R.reshape(3, 3)


def _lock(mujoco, joint, value: float, source: str) -> None:
    """Move the joint's child body to the joint's value [rad or m] (a ball or free joint: its neutral
    configuration, the body as placed), so that deleting the joint fixes the body there."""
    body, kind = joint.parent, joint.type
    if kind not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE) or value == 0.0:
        return
    axis = np.asarray(joint.axis, dtype=float)
    norm = np.linalg.norm(axis)
    if not norm > 0:
        raise ModelError(f"{source}: joint {joint.name!r} has a zero axis in MuJoCo's import")
    axis = axis / norm
    Rb = _rotation(mujoco, body.quat)
    if kind == mujoco.mjtJoint.mjJNT_SLIDE:
        body.pos = np.asarray(body.pos, dtype=float) + Rb @ (axis * value)
        return
    turn = np.zeros(4)
    mujoco.mju_axisAngle2Quat(turn, axis, value)
    p = np.asarray(joint.pos, dtype=float)  # the hinge's point in the body's frame
    body.pos = np.asarray(body.pos, dtype=float) + Rb @ (p - _rotation(mujoco, turn) @ p)
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, np.asarray(body.quat, dtype=float), turn)
    body.quat = quat


def _strip(mujoco, spec) -> None:
    """Remove what the native plant does not have: geoms, file assets, constraints, tendons, actuators."""
    for group in ("geoms", "meshes", "textures", "hfields", "equalities", "tendons", "actuators"):
        for element in list(getattr(spec, group)):
            spec.delete(element)
    c = spec.compiler
    c.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    c.boundinertia = BOUND
    c.boundmass = BOUND
    c.degree = False  # ranges in radians, as written here


def _joints(mujoco, spec, robot: RobotModel, locked: dict, joint_limits: bool, h: float, source: str) -> None:
    """The robot's joints as MuJoCo joints without passive terms, their limits set; the others locked."""
    actuated = {name: k for k, name in enumerate(robot.joint_names)}
    lo, hi = robot.position_limits()
    limited = robot.position_limited & bool(joint_limits)
    found = set()
    for joint in list(spec.joints):
        if joint.name not in actuated:
            _lock(mujoco, joint, float(locked.get(joint.name, 0.0)), source)
            spec.delete(joint)
            continue
        k = actuated[joint.name]
        found.add(joint.name)
        joint.damping = np.zeros_like(np.asarray(joint.damping, dtype=float))
        joint.stiffness = np.zeros_like(np.asarray(joint.stiffness, dtype=float))
        joint.frictionloss = 0.0
        joint.armature = 0.0
        joint.ref = 0.0
        joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE if limited[k] else mujoco.mjtLimited.mjLIMITED_FALSE
        if limited[k]:
            joint.range = [lo[k], hi[k]]
            joint.solref_limit = [h / jl.OMEGA_H, jl.ZETA]
    missing = [name for name in robot.joint_names if name not in found]
    if missing:
        raise ModelError(f"{source}: MuJoCo's import of the URDF has no joint {missing[0]!r} (the robot's joints: "
                         f"{robot.joint_names})")


def _tool_site(spec, robot: RobotModel) -> None:
    """The site TOOL_SITE at the tool frame, in the body of the frame's parent joint."""
    import pinocchio as pin

    frame = robot.model.frames[robot.ee_frame_id]
    parent = int(frame.parentJoint)
    body = spec.worldbody if parent == 0 else spec.joint(robot.model.names[parent]).parent
    x, y, z, w = pin.Quaternion(frame.placement.rotation).coeffs()
    body.add_site(name=TOOL_SITE, pos=np.array(frame.placement.translation), quat=[w, x, y, z])


def arm_spec(xml: str, robot: RobotModel, locked: Optional[dict] = None, *, source: str = "URDF",
             joint_limits: bool = True, timestep: float = 5e-4):
    """The edited MjSpec (not compiled) of the arm ``robot`` built from the URDF text ``xml`` (module
    docstring). ``locked``: the locked joints' values [rad or m] (``robot.locked``); ``timestep`` [s]: the
    physics step, dt / substeps, which also sets the joint limits' time constant."""
    mujoco = require_mujoco()
    try:
        spec = mujoco.MjSpec.from_string(xml)
    except Exception as exc:  # MuJoCo raises ValueError for what its URDF reader refuses
        raise ModelError(f"{source}: MuJoCo cannot read the URDF: {_one_line(exc)}") from None
    _strip(mujoco, spec)
    _joints(mujoco, spec, robot, dict(locked or {}), joint_limits, float(timestep), source)
    _tool_site(spec, robot)
    spec.option.gravity = np.array(robot.model.gravity.linear, dtype=float)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.timestep = float(timestep)
    return spec


def compile_spec(spec, source: str = "URDF"):
    """The MjModel of ``spec``; ModelError with MuJoCo's own message (one line) when it does not compile."""
    require_mujoco()
    try:
        return spec.compile()
    except Exception as exc:
        raise ModelError(f"{source}: MuJoCo cannot compile the model: {_one_line(exc)}") from None


@dataclass(frozen=True)
class MujocoArm:
    """A compiled MuJoCo model of ``robot``'s arm and the map between the two orders.

    ``dofs`` (n,): the MuJoCo DOF of each Pinocchio DOF; ``qpos`` (n,): its qpos address (a hinge's angle
    [rad], a slide's offset [m], the chart's value); ``site``: the tool site's id.
    """

    model: object  # mujoco.MjModel
    robot: RobotModel
    dofs: np.ndarray
    qpos: np.ndarray
    site: int

    @classmethod
    def of(cls, model, robot: RobotModel, source: str = "URDF", extra_dofs: int = 0) -> "MujocoArm":
        """The map of a compiled ``model`` (from :func:`arm_spec`, with ``extra_dofs`` DOFs of the environment
        added) to ``robot``'s joints."""
        mujoco = require_mujoco()
        if model.nv != robot.n + extra_dofs:
            raise ModelError(f"{source}: MuJoCo's model has {model.nv} DOFs, the robot {robot.n}"
                             + (f" and its environment {extra_dofs}" if extra_dofs else ""))
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in robot.joint_names]
        dofs = np.array([model.jnt_dofadr[i] for i in ids], dtype=int)
        qpos = np.array([model.jnt_qposadr[i] for i in ids], dtype=int)
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE)
        return cls(model, robot, dofs, qpos, int(site))

    def set_state(self, data, q: np.ndarray, v: np.ndarray) -> None:
        """Write the configuration q (nq,) and velocity v (n,) of the robot into MuJoCo's ``data``."""
        data.qpos[self.qpos] = self.robot.chart(q)
        data.qvel[self.dofs] = v

    def configuration(self, data) -> np.ndarray:
        """The robot's configuration (nq,) of MuJoCo's ``data`` (a fresh array)."""
        return np.array(self.robot.from_chart(data.qpos[self.qpos]), dtype=float)

    def velocity(self, data) -> np.ndarray:
        """The joint velocities (n,) [rad/s or m/s] in the robot's order (a fresh array)."""
        return data.qvel[self.dofs].copy()

    def mass_matrix(self, data) -> np.ndarray:
        """M(q) (n, n) [kg m^2] of ``data`` after ``mj_forward``, in the robot's order."""
        mujoco = require_mujoco()
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, data, full)
        return full[np.ix_(self.dofs, self.dofs)]

    def bias(self, data) -> np.ndarray:
        """C(q, v) v + G(q) (n,) [N m] of ``data`` after ``mj_forward`` (RNEA with zero acceleration)."""
        return data.qfrc_bias[self.dofs].copy()


def build_arm(xml: str, robot: RobotModel, locked: Optional[dict] = None, *, source: str = "URDF",
              joint_limits: bool = True, timestep: float = 5e-4) -> MujocoArm:
    """:func:`arm_spec` compiled: the MuJoCo model of ``robot``'s arm, free of any contact."""
    spec = arm_spec(xml, robot, locked, source=source, joint_limits=joint_limits, timestep=timestep)
    return MujocoArm.of(compile_spec(spec, source), robot, source)
