"""The actual arm integrated by MuJoCo, behind the native plant's interface (:class:`hpf_pin.plant.Plant`).

Eq. (1) in MuJoCo's terms (:mod:`.mujoco_model` builds the arm):

- the torque tau [N m] is an applied generalised force (``qfrc_applied``), held over the control period,
  no actuator; the disturbance tau_d(t) is subtracted from it, once per physics step: with RK4 as its
  Simpson average over the step, (tau_d(t) + 4 tau_d(t + h/2) + tau_d(t + h)) / 6, what RK4 integrates of
  a force that depends on time alone; with the other integrators at the step's start (as the native plant's
  semi-implicit Euler);
- viscous friction is the joints' damping (MuJoCo evaluates it at every RK4 stage, as the native plant);
  Coulomb friction is MuJoCo's friction loss, a soft constraint: while a joint moves it brakes with the
  same level, at rest it holds the joint up to that level where the native sign(v) law switches sides;
- the physics step is h = dt / substeps, with MuJoCo's RK4 (``integrator: rk4``, the default) or its
  Euler integrator (``semi_implicit``: MuJoCo's Euler updates the velocity first, like the native one,
  and integrates the damping implicitly), or MuJoCo's ``implicit`` (Euler with the velocity derivative of
  every force, damping and Coriolis included) and ``implicitfast`` (the same without the Coriolis part);
  the disturbance of a non-RK4 step is its value at the step's start;
- MuJoCo's automatic reset on a non-finite acceleration is off: a diverging run stays non-finite and the
  loop's divergence guard reports it, as with the native plant.

With a surface (:mod:`.mujoco_contact`) ``measure`` computes MuJoCo's forward dynamics at the current
state and reports the solver's contact force; in free space (no surface, or an environment without one
assigned, as the stability check does) F_e = 0. The plate's state follows the tool whenever q or v is set
by hand (:meth:`.SurfaceContact.follow`), so that the plant's state is (q, v) alone for whoever sets it.
The task coordinates X, J of :meth:`MujocoPlant.measured_kinematics` come from the actual arm's Pinocchio
model at the measured q, as the native plant's do (MuJoCo's tool site agrees with them to round-off).
"""

from __future__ import annotations

from typing import Literal, Optional

import numpy as np
import pinocchio as pin

from .. import joint_limits as jl
from ..environment import ContactEnvironment
from ..errors import ConfigError, DimensionError
from ..robot import RobotModel
from ..text import plural
from ..trajectories import VectorTrajectory
from .engines import require_mujoco
from .mujoco_contact import SurfaceContact, add_compliant_surface, add_rigid_surface, auto_plate_mass, plane_of
from .mujoco_model import MujocoArm, arm_spec, compile_spec

__all__ = ["MujocoPlant", "INTEGRATORS", "build_mujoco_plant"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

# the native plant's names for MuJoCo's RK4 and Euler, then MuJoCo's implicit integrators
INTEGRATORS = {"rk4": "mjINT_RK4", "semi_implicit": "mjINT_EULER", "implicit": "mjINT_IMPLICIT",
               "implicitfast": "mjINT_IMPLICITFAST"}
Integrator = Literal["rk4", "semi_implicit", "implicit", "implicitfast"]


class MujocoPlant:
    """State (q (nq,), v [rad/s] (n,)) of the actual arm in MuJoCo, with :class:`~hpf_pin.plant.Plant`'s
    interface: ``reset``, ``step(tau, dt)``, ``measure``, ``measured_kinematics``, ``forget_measurement``,
    ``true_velocity``; ``q``, ``v`` and ``t`` may be set, and ``viscous``, ``coulomb``, ``disturbance``,
    ``substeps``, ``integrator``, ``joint_limits`` and ``env`` reassigned at any time.

    ``arm`` is the compiled model of ``robot``'s arm (:func:`~hpf_pin.plants.mujoco_model.build_arm`, or
    :func:`build_mujoco_plant` with a surface); the plant owns it from here on (it writes the damping,
    friction loss, limits and options into it). ``contact`` reads the surface of ``env`` built into the
    model (None: free space).
    """

    def __init__(self, robot: RobotModel, arm: MujocoArm, env, q0: np.ndarray, v0: np.ndarray,
                 viscous: Optional[np.ndarray] = None, coulomb: Optional[np.ndarray] = None,
                 disturbance: Optional[VectorTrajectory] = None, substeps: int = 2,
                 integrator: Integrator = "rk4", joint_limits: bool = True,
                 contact: Optional[SurfaceContact] = None):
        self._mj = mujoco = require_mujoco()
        self.robot, self.arm, self.contact = robot, arm, contact
        self._surface = env if contact is not None else None  # the environment built into the model
        self._model = arm.model
        self._data = mujoco.MjData(self._model)
        self._pdata = robot.model.createData()  # the plant's own Pinocchio data, for X and J
        self._dofs = arm.dofs
        self._model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
        self._measured = None
        self.env = env
        self.viscous = np.zeros(robot.n) if viscous is None else viscous
        self.coulomb = np.zeros(robot.n) if coulomb is None else coulomb
        self.disturbance = disturbance
        self.substeps = substeps
        self.integrator = integrator
        self.joint_limits = joint_limits
        self.q0 = np.asarray(q0, float).copy()
        self.v0 = np.asarray(v0, float).copy()
        self.reset()

    def reset(self) -> None:
        self._mj.mj_resetData(self._model, self._data)
        self.q, self.v = self.q0, self.v0
        self.t = 0.0

    def __getstate__(self):
        state = self.__dict__.copy()
        del state["_mj"]  # the module: imported again by the copy
        return state

    def __setstate__(self, state) -> None:
        self.__dict__.update(state)
        self._mj = require_mujoco()

    # ----------------------------------------------------------- the state
    @property
    def q(self) -> np.ndarray:
        """The configuration (nq,) (a fresh array; assign to set it)."""
        return self.arm.configuration(self._data)

    @q.setter
    def q(self, value) -> None:
        value = np.asarray(value, dtype=float)
        if value.shape != (self.robot.nq,):
            raise DimensionError(f"plant.q: expected {plural(self.robot.nq, 'coordinate')}, got shape {value.shape}")
        self._data.qpos[self.arm.qpos] = self.robot.chart(value)
        self._moved()

    @property
    def v(self) -> np.ndarray:
        """The joint velocities (n,) [rad/s or m/s] (a fresh array; assign to set them)."""
        return self.arm.velocity(self._data)

    @v.setter
    def v(self, value) -> None:
        value = np.asarray(value, dtype=float)
        if value.shape != (self.robot.n,):
            raise DimensionError(f"plant.v: expected {plural(self.robot.n, 'joint velocity', 'joint velocities')}, "
                                 f"got shape {value.shape}")
        self._data.qvel[self._dofs] = value
        self._moved()

    @property
    def t(self) -> float:
        """The plant's time [s]."""
        return float(self._data.time)

    @t.setter
    def t(self, value: float) -> None:
        self._data.time = float(value)

    def _moved(self) -> None:
        """The state was set by hand: no measurement, no warm start from another state's solution, and the
        plate where the tool leaves it."""
        self._measured = None
        data = self._data
        data.qacc_warmstart[:] = 0.0
        if self.contact is not None:
            q = self.arm.configuration(data)
            pin.computeJointJacobians(self.robot.model, self._pdata, q)
            X = pin.updateFramePlacement(self.robot.model, self._pdata, self.robot.ee_frame_id).translation
            J = pin.getFrameJacobian(self.robot.model, self._pdata, self.robot.ee_frame_id, _LWA)
            self.contact.follow(data, X, J[:3].reshape(3, -1) @ self.arm.velocity(data))

    # ---------------------------------------------------- the plant's data
    @property
    def viscous(self) -> np.ndarray:
        """Viscous friction coefficients (n,) [N m s/rad]: the joints' damping."""
        return self._model.dof_damping[self._dofs].copy()

    @viscous.setter
    def viscous(self, value) -> None:
        self._model.dof_damping[self._dofs] = np.broadcast_to(np.asarray(value, float), (self.robot.n,))

    @property
    def coulomb(self) -> np.ndarray:
        """Coulomb friction levels (n,) [N m]: the joints' friction loss."""
        return self._model.dof_frictionloss[self._dofs].copy()

    @coulomb.setter
    def coulomb(self, value) -> None:
        self._model.dof_frictionloss[self._dofs] = np.broadcast_to(np.asarray(value, float), (self.robot.n,))

    @property
    def disturbance(self) -> Optional[VectorTrajectory]:
        """tau_d(t) [N m] (n,), or None."""
        return self._disturbance

    @disturbance.setter
    def disturbance(self, value: Optional[VectorTrajectory]) -> None:
        self._disturbance = value

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return self._substeps

    @substeps.setter
    def substeps(self, value: int) -> None:
        self._substeps = int(value)
        self._h = None  # the physics step is set by the next step, from its dt

    @property
    def integrator(self) -> str:
        """"rk4" (MuJoCo's RK4), "semi_implicit" (MuJoCo's Euler), "implicit" or "implicitfast" (MuJoCo's)."""
        return self._integrator

    @integrator.setter
    def integrator(self, value: str) -> None:
        if value not in INTEGRATORS:
            raise ConfigError(f"plant.integrator: {value!r} is not one of {list(INTEGRATORS)}")
        self._integrator = value
        self._model.opt.integrator = getattr(self._mj.mjtIntegrator, INTEGRATORS[value])

    @property
    def joint_limits(self) -> bool:
        """Whether the URDF's position limits stop the arm (MuJoCo's limit constraint; :mod:`.mujoco_model`)."""
        return self._limits_on

    @joint_limits.setter
    def joint_limits(self, value: bool) -> None:
        self._limits_on = bool(value)
        joints = self._model.dof_jntid[self._dofs]
        self._model.jnt_limited[joints] = self.robot.position_limited & self._limits_on

    @property
    def env(self):
        """The contact environment: with a surface, the one built into the model (it touches the tool) or any
        other without a stiffness (free space: MuJoCo's contacts are off); without one, any (free space)."""
        return self._env

    @env.setter
    def env(self, value) -> None:
        if self.contact is not None and isinstance(value, ContactEnvironment) and not _same_surface(value,
                                                                                                  self._surface):
            raise ConfigError("environment: the MuJoCo plant's surface is part of its model; build a new plant "
                              "for another one")
        self._env = value
        self._touching = self.contact is not None and value is not None and _same_surface(value, self._surface)
        flag = self._mj.mjtDisableBit.mjDSBL_CONTACT
        if self._touching:
            self._model.opt.disableflags &= ~int(flag)
        else:
            self._model.opt.disableflags |= int(flag)
        self._zero_force = np.zeros(int(getattr(value, "m", self.robot.m)))
        self._measured = None

    # ------------------------------------------------------------ physics
    def _set_step(self, h: float) -> None:
        """The physics step h [s], and the joint limits' time constant that follows it."""
        self._model.opt.timestep = h
        joints = self._model.dof_jntid[self._dofs]
        self._model.jnt_solref[joints, 0] = h / jl.OMEGA_H
        if self.contact is not None:
            self.contact.set_step(self._model, h)
        self._h = h

    def tau_d(self, t: float) -> np.ndarray:
        """External disturbance tau_d(t) [N m] (0.0 without one)."""
        return 0.0 if self._disturbance is None else self._disturbance.value(t)

    def step(self, tau: np.ndarray, dt: float) -> None:
        """Hold tau [N m] for dt [s]: ``substeps`` physics steps of h = dt / substeps."""
        S = self._substeps
        h = dt / S
        if h != self._h:
            self._set_step(h)
        tau = np.broadcast_to(np.asarray(tau, dtype=float), (self.robot.n,))
        model, data, dofs, mj_step = self._model, self._data, self._dofs, self._mj.mj_step
        self._measured = None
        if self._disturbance is None:
            data.qfrc_applied[dofs] = tau
            mj_step(model, data, nstep=S)
            return
        f, rk4 = self._disturbance.value, self._integrator == "rk4"
        for _ in range(S):
            t = data.time
            data.qfrc_applied[dofs] = tau - ((f(t) + 4.0 * f(t + 0.5 * h) + f(t + h)) / 6.0 if rk4 else f(t))
            mj_step(model, data)

    # -------------------------------------------------------- measurements
    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """What leaves the plant: (q (nq,), F_e [N] (m,)), fresh arrays the caller may keep."""
        q = self.q
        self._measured = q
        if not self._touching:
            return q.copy(), self._zero_force.copy()
        self._mj.mj_forward(self._model, self._data)
        return q.copy(), self.contact.task_force(self._model, self._data)

    def measured_kinematics(self) -> tuple[np.ndarray, np.ndarray]:
        """(X [m], J (m, n)) of the actual arm at the q of the latest ``measure`` (fresh arrays; call it before
        ``step``): the true task coordinates, for the log and the sensors."""
        q = self.q if self._measured is None else self._measured
        pin.computeJointJacobians(self.robot.model, self._pdata, q)
        X, J = self.robot.task_from(self._pdata)
        return np.array(X, dtype=float), np.array(J, dtype=float)

    def forget_measurement(self) -> None:
        """Drop what ``measure`` kept (after q or v was set by hand)."""
        self._measured = None

    def true_velocity(self) -> np.ndarray:
        return self.v


def _same_surface(env, surface) -> bool:
    """Whether two environments are the same spring (stiffness, rest position, damping, side)."""
    if not isinstance(env, ContactEnvironment) or not isinstance(surface, ContactEnvironment):
        return False
    if env is surface:
        return True
    D1, D2 = env.D_e, surface.D_e
    return (env.unilateral == surface.unilateral and np.array_equal(env.K_e, surface.K_e)
            and np.array_equal(env.X_e, surface.X_e) and (D1 is None) == (D2 is None)
            and (D1 is None or np.array_equal(D1, D2)))


def build_mujoco_plant(xml: str, robot: RobotModel, env: ContactEnvironment, q0: np.ndarray, v0: np.ndarray,
                       locked: Optional[dict] = None, *, source: str = "URDF", contact: str = "compliant",
                       tool_radius: float = 0.005, plate_mass: Optional[float] = None, dt: float = 1e-3,
                       substeps: int = 2, joint_limits: bool = True, mu: float = 1.0, **kw) -> MujocoPlant:
    """The MuJoCo plant of ``robot`` (built from the URDF text ``xml``) touching the plane ``env`` through a
    tool sphere of ``tool_radius`` [m]. ``contact``: "compliant" (the plate of ``plate_mass`` [kg], by default
    :func:`~.mujoco_contact.auto_plate_mass`, on the environment's spring), "rigid" (a fixed surface with
    MuJoCo's default contact and friction coefficient ``mu``) or "none" (free space). ``kw`` go to
    :class:`MujocoPlant` (friction, disturbance, integrator)."""
    h = float(dt) / int(substeps)
    spec = arm_spec(xml, robot, locked, source=source, joint_limits=joint_limits, timestep=h)
    plane = None
    if contact == "compliant":
        plane = plane_of(env, robot, q0)
        mass = auto_plate_mass(plane, h) if plate_mass is None else float(plate_mass)
        add_compliant_surface(spec, plane, tool_radius, mass, h)
    elif contact == "rigid":
        plane = plane_of(env, robot, q0)
        add_rigid_surface(spec, plane, tool_radius, mu)
    elif contact != "none":
        raise ConfigError(f"plant.contact: {contact!r} is not one of ['compliant', 'rigid', 'none']")
    model = compile_spec(spec, source)
    arm = MujocoArm.of(model, robot, source, extra_dofs=1 if contact == "compliant" else 0)
    surface = None if plane is None else SurfaceContact(model, robot, plane, tool_radius)
    return MujocoPlant(robot, arm, env, q0, v0, substeps=substeps, joint_limits=joint_limits, contact=surface, **kw)
