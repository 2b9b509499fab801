"""The closed loop of one control period, logging and divergence detection.

    plant --q, F_e--> observer --q, v^--> controller --tau--> plant (held for dt)

Observer, model terms and controller are the :class:`~hpf_pin.runtime.ControllerRuntime` (``runtime``): the
code a robot's control loop runs, here between the plant's measurement and its step.

Per period the nominal model is evaluated once at (q, v^), and the controller's
kinematics (X, J, dJ) once. The loop passes configurations q (nq,) on the joint manifold;
the log holds one value per DOF: ``q`` and ``q_hat`` in the chart (a continuous joint's
angle, :meth:`RobotModel.chart`), and ``q_tilde`` = q (-) q^, the manifold difference.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, NamedTuple, Optional, Sequence

import numpy as np

from .controllers import Controller, Reference
from .environment import ContactEnvironment
from .errors import DivergenceError, HpfPinWarning
from .joint_limits import bounds, excursion_warning
from .observers import Observer
from .plant import Plant
from .robot import ModelTerms, RobotModel
from .runtime import ControllerRuntime
from .sensors.layer import SensorLayer
from .trajectories import SmoothStart, VectorTrajectory

__all__ = ["References", "Simulation", "SimulationResult", "RunOptions", "Period", "LOG_KEYS", "is_interrupt"]

# q, F_e, X, F and q_tilde are the true state (the plant's, the actual arm's kinematics); q_m and F_m what the
# sensors read (q and F_e themselves without a ``sensors`` section), F_ctrl = U_s^T F_m the controlled force
# the controller saw; tau_cmd the controller's command, tau the torque the actuator applied.
#: Arrays of a run's log, with their units.
LOG_KEYS = {
    "t": "s", "q": "rad", "v": "rad/s", "q_hat": "rad", "q_tilde": "rad", "v_hat": "rad/s", "tau": "N m",
    "tau_e": "N m", "tau_cmd": "N m", "X": "m", "X_d": "m", "F": "N", "F_d": "N", "F_e": "N",
    "s_hat": "rad/s", "manipulability": "-", "q_m": "rad", "F_m": "N",
    "F_ctrl": "N",
}


@dataclass
class References:
    force: VectorTrajectory  # F_d(t), s components [N]
    position: VectorTrajectory  # X_d(t), m components [m]
    posture: VectorTrajectory  # x_d(t), n components (one per DOF, in the chart) [rad]

    def __call__(self, t: float) -> Reference:
        F, dF, ddF = self.force(t)
        X, dX, ddX = self.position(t)
        x, dx, ddx = self.posture(t)
        return Reference(F, dF, ddF, X, dX, ddX, x, dx, ddx)

    def table(self, t: np.ndarray) -> list[np.ndarray]:
        """The nine arrays of :class:`Reference` at the times t [s], each (len(t), dim)."""
        return [a for tr in (self.force, self.position, self.posture) for a in tr.table(t)]

    def started_at_rest(self, T: float) -> "References":
        """The same references on a clock that starts at rest and reaches full rate at T [s]
        (:class:`~hpf_pin.trajectories.SmoothStart`): every rate and acceleration is 0 at t = 0."""
        warp = lambda tr: VectorTrajectory([SmoothStart(c, T) for c in tr.components])  # noqa: E731
        return References(warp(self.force), warp(self.position), warp(self.posture))


@dataclass
class SimulationResult:
    """Named arrays of one run (see LOG_KEYS) and how it ended."""

    name: str
    arrays: dict[str, np.ndarray]
    K_minus: np.ndarray  # position-subspace projector of the environment
    settle_time: float  # [s]
    dt: float  # [s]
    steps: int
    wall_time_s: float
    diverged: Optional[str] = None  # the divergence message, if the run stopped early
    timing: dict = field(default_factory=dict)
    interrupted: bool = False  # stopped by Ctrl-C
    settle_from: str = "start"  # "contact": the metrics window opens settle_time after contact
    effort_limit: Optional[np.ndarray] = None  # [N m] per joint
    warnings: list = field(default_factory=list)  # messages raised once during the run
    joint_names: list = field(default_factory=list)  # the actuated joints, in the order of q's columns
    position_limits: Optional[np.ndarray] = None  # (2, n) lower, upper [rad or m]; -inf, inf where none
    velocity_limit: Optional[np.ndarray] = None  # [rad/s or m/s] per joint; inf where none

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def save_npz(self, path: str | Path) -> Path:
        """The arrays and K_minus as .npz, written atomically."""
        from .runfolder import _save_npz

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        _save_npz(path, self.arrays, self.K_minus)
        return path

    def save_csv(self, path: str | Path) -> Path:
        """One row per period; vector arrays become columns name_0, name_1, ... (written atomically)."""
        from .runfolder import _save_csv

        _save_csv(Path(path), self.arrays)
        return Path(path)


@dataclass(frozen=True)
class RunOptions:
    """How a run is measured and guarded (the config's ``simulation`` section)."""

    duration: float = 10.0  # [s]
    settle_time: float = 2.0  # [s] start of the metrics window
    max_velocity: float = 1e3  # [rad/s] divergence threshold
    name: str = "run"
    settle_from: str = "start"  # "contact": the window opens settle_time after contact
    clip_torque: bool = False  # clip tau to the URDF effort limits
    singularity_threshold: float = 1e-3  # warn once below this manipulability


class Period(NamedTuple):
    """Everything one control period produced: what the hooks see."""

    k: int
    t: float  # [s]
    q: np.ndarray  # the plant's configuration (nq,): what the controller saw when ``q_m`` is None
    v: np.ndarray  # the plant's true velocity at t (logged; never seen by the controller) [rad/s]
    F_e: np.ndarray  # the true contact force (m,) [N]: what the controller saw when ``F_m`` is None
    q_hat: np.ndarray  # (nq,)
    v_hat: np.ndarray  # [rad/s]
    terms: ModelTerms
    F: np.ndarray  # controlled force coordinates (s,) [N]
    tau_e: np.ndarray  # J^T F_e [N m]
    ref: Reference
    tau_cmd: np.ndarray  # commanded [N m]
    tau: np.ndarray  # applied [N m]
    q_m: Optional[np.ndarray] = None  # measured configuration (nq,) through the sensors; None: q itself
    F_m: Optional[np.ndarray] = None  # measured contact force (m,) [N]; None: F_e itself
    X: Optional[np.ndarray] = None  # the actual arm's task coordinates at q [m]; None: terms.X (at q)


def is_interrupt(exc: BaseException) -> bool:
    """KeyboardInterrupt, or the SystemError a compiled (numba) call turns one into when the
    signal arrives during the call."""
    while exc is not None:
        if isinstance(exc, KeyboardInterrupt):
            return True
        if not isinstance(exc, SystemError):
            return False
        exc = exc.__cause__ or exc.__context__
    return False


class Simulation:
    """Runs plant, observer and controller for ``duration`` seconds at period ``dt``."""

    def __init__(self, plant: Plant, observer: Observer, controller: Controller, nominal: RobotModel,
                 kinematics: RobotModel, env: ContactEnvironment, refs: References, dt: float,
                 options: RunOptions = RunOptions(), sensors: Optional[SensorLayer] = None):
        self.plant, self.observer, self.controller = plant, observer, controller
        self.sensors = SensorLayer() if sensors is None else sensors  # ideal: the loop never calls it
        self.nominal, self.kinematics, self.env, self.refs = nominal, kinematics, env, refs
        self.dt, self.options = dt, options
        self.duration, self.settle_time, self.name = options.duration, options.settle_time, options.name
        self.max_velocity, self.settle_from = options.max_velocity, options.settle_from
        self.clip_torque, self.singularity_threshold = options.clip_torque, options.singularity_threshold
        self.effort_limit = plant.robot.effort_limit  # [N m]
        self.runtime = ControllerRuntime(observer, controller, nominal, kinematics, env.U_s, refs, dt,
                                         self.effort_limit, self.clip_torque)  # the controller side
        self._U_s = self.runtime.U_s

    def reset(self, warnings: Optional[list] = None) -> None:
        """Plant and runtime to their initial state (the runtime's torque limit reports into ``warnings``)."""
        self.plant.reset()
        self.runtime.reset(0.0, warnings)

    @staticmethod
    def _period(k: int, s, q, v, F_e) -> Period:
        return Period(k, s.t, q, v, F_e, s.q_hat, s.v_hat, s.terms, s.F, s.tau_e, s.ref, s.tau_cmd, s.tau)

    def control(self, k: int, t: float, q, F_e, q_hat, v_hat, ref: Reference, limit=None, v=None) -> Period:
        """Model terms and the controller's torque at a measurement and an estimate (no observer step)."""
        return self._period(k, self.runtime.control(t, q, F_e, q_hat, v_hat, ref, limit), q, v, F_e)

    def period(self, k: int, limit=None) -> Period:
        """One control period: the data flow of the loop (the runtime between the plant's measurement and step)."""
        if not self.sensors.ideal:
            return self.sensed_period(k, limit)
        q, F_e = self.plant.measure()
        v = self.plant.v.copy()
        s = self.runtime.advance(k, k * self.dt, q, F_e, limit)
        self.plant.step(s.tau, self.dt)
        return self._period(k, s, q, v, F_e)

    def sensed_period(self, k: int, limit=None) -> Period:
        """One control period through the sensor layer: the observer and the controller get the measured
        q_m and F_m and their own command; the actuator turns the (limited) command into the applied tau.

        The true X [m] comes from the actual arm at the true q (the plant's own kinematics of the
        measurement); the joint-torque force estimate maps its noise through pinv(J^T) of the actual arm at
        the true q (the arm's own estimate would use J at q_m: they differ by O(|q_m - q|) in a noise term).
        """
        plant = self.plant
        q, F_e = plant.measure()
        v = plant.v.copy()
        theta, X, q_m, F_m = self.sense(k, q, F_e)
        s = self.runtime.advance(k, k * self.dt, q_m, F_m, limit)  # predicts with the command, never the applied tau
        tau = self.actuate(s.tau, s.terms.G, theta)
        return self._period(k, s, q, v, F_e)._replace(tau=tau, q_m=q_m, F_m=F_m, X=X)

    def actuate(self, tau_cmd: np.ndarray, G0: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """The actuator's torque [N m] for the command at the true joint values theta, applied to the plant for
        one period."""
        if self.sensors.adds_gravity:  # the arm's own gravity compensation, at its true q
            tau = self.sensors.actuate(tau_cmd, theta, G0, self.plant.robot.gravity(self.plant.q))
        else:
            tau = self.sensors.actuate(tau_cmd, theta)
        self.plant.step(tau, self.dt)
        return tau

    def sense(self, k: int, q: np.ndarray, F_e: np.ndarray):
        """(theta (n,) the true chart, X [m] true, q_m (nq,), F_m [N]) of the plant's measurement (q, F_e) at
        period k; the layer starts (is reset) at period 0 from the first true reading."""
        robot, layer = self.plant.robot, self.sensors
        flat = robot.nq == robot.n  # the chart is q itself
        X, J = self.plant.measured_kinematics()
        theta = q if flat else robot.chart(q)
        if k == 0:
            layer.reset(theta, F_e)
        theta_m, F_m = layer.measure(theta, F_e, J=J)  # pinv(J^T) if needed; J is full rank off singularities
        return theta, X, theta_m if flat else robot.from_chart(theta_m), F_m

    def run(self, duration: Optional[float] = None, progress: bool = False, timing: bool = False,
            on_step: Optional[Callable[[int, dict], None]] = None, hooks: Sequence = ()) -> SimulationResult:
        """Run from the initial state. A divergence ends the run early; the log up to it is kept.

        ``on_step(k, log)``, if given, is called after period k is logged (``log`` holds the
        preallocated arrays of LOG_KEYS; row k is the newest). ``hooks`` are further
        callables ``hook(period)``. With ``timing`` the components are timed (it costs a
        little); ``result.timing`` has the microseconds per period.
        """
        from . import hooks as hk
        from .guards import check_run_size

        N = int(round((self.duration if duration is None else duration) / self.dt))
        check_run_size([(N, self.plant.robot.n, self.env.m, self.env.s)], "duration")  # before allocating the log
        rec = hk.Recorder(self, N, self.singularity_threshold)
        self.reset(rec.warnings)
        limits = self.runtime.limit  # the runtime's own torque limit, reporting into the run's warnings
        chain = [rec, hk.DivergenceGuard(self.plant, self.max_velocity, self.dt)]
        if on_step is not None:
            chain.append(lambda p: on_step(p.k, rec.log))
        chain += list(hooks)
        timer = hk.Timer(self) if timing else None
        bar = hk.Progress(N, self.name) if progress else None
        if bar is not None:
            chain.append(bar)
        k, diverged, interrupted = 0, None, False
        start = time.perf_counter()
        try:
            for k in range(N):
                p = self.period(k, limits)
                for hook in chain:
                    hook(p)
            k = N
        except DivergenceError as exc:
            diverged, k = str(exc), min(exc.step, N)  # rows before the failure are complete
        except (np.linalg.LinAlgError, FloatingPointError) as exc:
            diverged = f"numerical failure at t = {k * self.dt:.3f} s: {exc}"  # rows before step k are complete
        except KeyboardInterrupt:
            interrupted = True  # rows before step k are complete
        except SystemError as exc:  # Ctrl-C inside a compiled kernel's call comes out wrapped
            if not is_interrupt(exc):
                raise
            interrupted = True
        finally:
            rec.flush()
            if bar is not None:
                bar.close(k)
            if timer is not None:
                timer.close()
        wall = time.perf_counter() - start
        tm = timer.result(k, wall) if timer is not None else {}
        arrays, robot, lim = rec.arrays(k), self.plant.robot, bounds(self.plant.robot)
        beyond = excursion_warning(arrays["t"], arrays["q"], lim, robot, self.plant.joint_limits)
        if beyond is not None:
            rec.warnings.append(beyond)
        for msg in rec.warnings:
            warnings.warn(msg, HpfPinWarning, stacklevel=2)
        return SimulationResult(self.name, arrays, self.env.K_minus, self.settle_time, self.dt, k, wall,
                                diverged, tm, interrupted, self.settle_from, self.effort_limit.copy(),
                                list(rec.warnings), list(robot.joint_names), lim, robot.velocity_limit)
