"""The contact surface of the MuJoCo plant: a compliant plate or a rigid surface, touched by one small tool geom.

Only the tool touches the world: the arm has no geoms (:mod:`.mujoco_model`) but a sphere of radius r
[m] (``tool_radius``) centred at the tool site. The environment is a plane of
:class:`~hpf_pin.environment.ContactEnvironment` (point P, pushing normal n, stiffness k [N/m], damping
c [N s/m], unilateral). In MuJoCo it is

- a plate: a body on a slide joint along n, with the joint's spring k and damper c about its rest
  position, gravity compensated (its rest does not sag), and a lower limit at the rest position (like
  the native spring it never pulls the tool, and it does not rebound through its rest). Its mass m
  [kg] (``plate_mass``) adds m d^2x/dt^2 to the measured force, so by default it is the lightest that
  RK4 integrates well at the physics step h, sqrt(k / m) h = PLATE_OMEGA_H with c h / m <= 1
  (:func:`auto_plate_mass`: 1.1 g at 1e4 N/m and h = 0.5 ms; 10 g would add 10 % to ur5_table's
  RMS force error through the controller's fast ripple);
- its face: a thin box whose face lies at P + r n at rest, so that the sphere touches it when the tool
  site crosses the native plant's plane, n . (X - P) = 0;
- the touch: a frictionless MuJoCo contact (``condim`` 1) made near-rigid, ``solref`` (2 h, 1) (the
  shortest time constant MuJoCo allows at the physics step h) and ``solimp`` 0.9999 (MuJoCo's largest
  impedance). MuJoCo's contact stiffness scales with the mass it moves (here the plate's): pressing 30 N
  on ur5_table's 1e4 N/m, the tool goes 0.9 um deeper than the native plant's 3 mm.

A rigid surface (``plant.contact: rigid``) is the same face fixed in the world, touched through MuJoCo's
contact with its default solver parameters and Coulomb friction mu (``condim`` 3): the environment's
stiffness and damping play no part in it, and the measured force has the friction's tangential part.

The measured force F_e [N] is the solver's contact force of the tool geom on the plate, in world axes,
reported in the task coordinates of the native plant (the task's position rows; a pose task's rotation
rows are 0: the sphere's contact force passes through its centre, the tool frame's origin).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..environment import ContactEnvironment
from ..errors import ConfigError
from ..robot import RobotModel
from .mujoco_model import TOOL_SITE

__all__ = ["PLATE", "TOOL_GEOM", "PLATE_OMEGA_H", "Plane", "plane_of", "auto_plate_mass", "add_compliant_surface",
           "add_rigid_surface", "SurfaceContact"]

PLATE = "hpf_pin_plate"  # the plate's body, joint and geom
TOOL_GEOM = "hpf_pin_tool_geom"
_HALF_SIZE = 5.0  # [m] the plate's half extent across the normal
_HALF_THICKNESS = 0.05  # [m]
_SOLIMP = [0.9999, 0.9999, 0.001, 0.5, 2.0]  # near-rigid: MuJoCo's largest impedance, from the first contact
PLATE_OMEGA_H = 1.5  # [-] the plate's natural frequency times the physics step (RK4 is stable below 2.8)
FOLLOW_PENETRATION = 1e-9  # [m] the tool's depth in the plate's face when the state is set by hand
_PLATE_INERTIA = 1e-6  # [kg m^2] the plate does not rotate; MuJoCo needs its inertia positive


@dataclass(frozen=True)
class Plane:
    """The environment's plane in 3-D world coordinates: point [m], unit pushing normal, k [N/m], c [N s/m]."""

    point: np.ndarray
    normal: np.ndarray
    stiffness: float
    damping: float


def plane_of(env: ContactEnvironment, robot: RobotModel, q0: np.ndarray, field: str = "environment") -> Plane:
    """The 3-D plane of a unilateral plane environment (ConfigError naming ``field`` for another kind). The
    world axes the task leaves out (a planar arm's z) take the tool's coordinates at q0."""
    rows = robot._rows  # the task's position rows in world axes
    if not env.unilateral:
        raise ConfigError(f"{field}.unilateral: false: a MuJoCo contact only pushes; the MuJoCo plant needs a "
                          "unilateral surface")
    n_task = env.U_s[:len(rows), 0] if env.s == 1 else None
    k = float(n_task @ env.K_e[:len(rows), :len(rows)] @ n_task) if n_task is not None else 0.0
    if (n_task is None or not np.allclose(env.K_e[:len(rows), :len(rows)], k * np.outer(n_task, n_task))
            or np.any(env.K_e[len(rows):]) or np.any(env.K_e[:, len(rows):])):
        raise ConfigError(f"{field}: the MuJoCo plant needs a plane (environment.type: plane): a stiffness "
                          "matrix has no geometry to touch")
    point = np.array(robot.ee_placement(q0).translation, dtype=float)
    point[rows] = env.X_e[:len(rows)]
    normal = np.zeros(3)
    normal[rows] = n_task
    normal /= np.linalg.norm(normal)
    D = env.D_e
    c = 0.0 if D is None else float(n_task @ D[:len(rows), :len(rows)] @ n_task)
    return Plane(point, normal, k, c)


def auto_plate_mass(plane: Plane, h: float) -> float:
    """The lightest plate [kg] whose spring and damper RK4 integrates well at the physics step h [s]:
    sqrt(k / m) h = PLATE_OMEGA_H and c h / m <= 1 (its inertia adds m d^2x/dt^2 to the measured force)."""
    return max(plane.stiffness * (h / PLATE_OMEGA_H) ** 2, plane.damping * h)


def _quat_z_to(normal: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of the rotation taking the z axis to ``normal`` (unit)."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ normal)
    if c < -1.0 + 1e-12:
        return np.array([0.0, 1.0, 0.0, 0.0])  # half a turn about x
    axis = np.cross(z, normal)
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


def add_compliant_surface(spec, plane: Plane, tool_radius: float, plate_mass: float, timestep: float) -> None:
    """Add the tool sphere at the tool site and the spring-mounted plate (module docstring) to ``spec``."""
    mj = _mj()
    contact = dict(condim=1, solref=[2.0 * timestep, 1.0], solimp=_SOLIMP)
    _add_tool(spec, tool_radius, contact)
    body = spec.worldbody.add_body(name=PLATE, pos=plane.point + tool_radius * plane.normal,
                                   quat=_quat_z_to(plane.normal), gravcomp=1.0)
    body.explicitinertial = True
    body.mass = float(plate_mass)
    body.inertia = [_PLATE_INERTIA] * 3
    body.add_joint(name=PLATE, type=mj.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1], stiffness=[plane.stiffness, 0, 0],
                   damping=[plane.damping, 0, 0], limited=mj.mjtLimited.mjLIMITED_TRUE,
                   range=[0.0, 10.0 * _HALF_THICKNESS])
    _add_face(body, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], contact)


def add_rigid_surface(spec, plane: Plane, tool_radius: float, mu: float) -> None:
    """Add the tool sphere at the tool site and a fixed surface, its face at P + r n, touched through MuJoCo's
    contact with its default solver parameters and Coulomb friction ``mu`` [-] (``condim`` 3)."""
    contact = dict(condim=3, friction=[float(mu), 0.005, 0.0001])  # MuJoCo's torsional and rolling defaults
    _add_tool(spec, tool_radius, contact)
    _add_face(spec.worldbody, plane.point + tool_radius * plane.normal, _quat_z_to(plane.normal), contact)


def _add_tool(spec, tool_radius: float, contact: dict) -> None:
    """The tool sphere (TOOL_GEOM) of radius ``tool_radius`` [m] at the tool site, in the site's body."""
    site = spec.site(TOOL_SITE)
    site.parent.add_geom(name=TOOL_GEOM, type=_mj().mjtGeom.mjGEOM_SPHERE, size=[tool_radius, 0, 0],
                         pos=np.array(site.pos), rgba=[0.9, 0.3, 0.1, 1], **contact)


def _add_face(body, pos, quat, contact: dict) -> None:
    """The surface's box (PLATE) in ``body``, its face through ``pos`` [m] normal to the frame's z axis."""
    R = np.zeros(9)
    _mj().mju_quat2Mat(R, np.asarray(quat, dtype=float))
    centre = np.asarray(pos, dtype=float) + _HALF_THICKNESS * R.reshape(3, 3)[:, 2]
    body.add_geom(name=PLATE, type=_mj().mjtGeom.mjGEOM_BOX, size=[_HALF_SIZE, _HALF_SIZE, _HALF_THICKNESS],
                  pos=centre, quat=np.asarray(quat, dtype=float), rgba=[0.6, 0.6, 0.7, 0.5], **contact)


def _mj():
    from .engines import require_mujoco

    return require_mujoco()


class SurfaceContact:
    """Reads the contact force of the tool geom on the plate, and keeps the plate's state consistent."""

    def __init__(self, model, robot: RobotModel, plane: Plane, tool_radius: float):
        mj = _mj()
        self.plane, self.tool_radius = plane, float(tool_radius)
        self.tool = mj.mj_name2id(model, mj.mjtObj.mjOBJ_GEOM, TOOL_GEOM)
        self.plate = mj.mj_name2id(model, mj.mjtObj.mjOBJ_GEOM, PLATE)
        joint = mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, PLATE)  # -1: a rigid surface has none
        self.rigid = joint < 0
        self.qpos, self.dof = (None, None) if self.rigid else (int(model.jnt_qposadr[joint]),
                                                               int(model.jnt_dofadr[joint]))
        self.pose = robot.task == "pose"
        self.rows = robot._rows
        self._f6 = np.zeros(6)

    def set_step(self, model, h: float) -> None:
        """The compliant contact's time constant for the physics step h [s] (a rigid one keeps MuJoCo's)."""
        if not self.rigid:
            model.geom_solref[[self.tool, self.plate], 0] = 2.0 * h

    def world_force(self, model, data) -> np.ndarray:
        """The force [N] (3,) the tool geom applies to the plate, in world axes, of ``data`` after ``mj_forward``."""
        mj, f6, F = _mj(), self._f6, np.zeros(3)
        pair = {self.tool, self.plate}
        for i in range(data.ncon):
            c = data.contact[i]
            if {int(c.geom1), int(c.geom2)} != pair:
                continue
            mj.mj_contactForce(model, data, i, f6)
            on_geom2 = np.asarray(c.frame, dtype=float).reshape(3, 3).T @ f6[:3]  # the normal points from 1 to 2
            F += on_geom2 if int(c.geom2) == self.plate else -on_geom2
        return F

    def task_force(self, model, data) -> np.ndarray:
        """F_e [N] in the task coordinates of the native plant (module docstring)."""
        F = self.world_force(model, data)
        return np.concatenate([F, np.zeros(3)]) if self.pose else F[self.rows]

    def follow(self, data, X: np.ndarray, V: np.ndarray) -> None:
        """The plate where the tool sphere at X [m] (3,), moving at V [m/s] (3,), leaves it: pressed to the
        sphere's depth n . (X - P) less FOLLOW_PENETRATION if that is positive (moving with it), else at its
        rest position. The sphere then sits FOLLOW_PENETRATION inside the face, never on it: a contact on the
        boundary of MuJoCo's active set would switch on or off with round-off, and with it the force."""
        if self.rigid:
            return
        n = self.plane.normal
        depth = float(n @ (X - self.plane.point))
        data.qpos[self.qpos] = max(depth - FOLLOW_PENETRATION, 0.0)
        data.qvel[self.dof] = float(n @ V) if depth > 0.0 else 0.0
