"""The closed loop of one control period, logging and divergence detection.

    plant --q, F_e--> observer --q, v^--> controller --tau--> plant (held for dt)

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
from typing import Callable, Optional

import numpy as np

from .controllers import Controller, Reference
from .environment import ContactEnvironment
from .errors import DivergenceError
from .observers import Observer
from .plant import Plant
from .robot import ModelTerms, RobotModel
from .trajectories import VectorTrajectory

__all__ = ["References", "Simulation", "SimulationResult", "LOG_KEYS"]

#: Arrays of a run's log, with their units.
LOG_KEYS = {
    "t": "s", "q": "rad", "v": "rad/s", "q_hat": "rad", "q_tilde": "rad", "v_hat": "rad/s", "tau": "N m",
    "tau_e": "N m", "tau_cmd": "N m", "X": "m", "X_d": "m", "F": "N", "F_d": "N", "F_e": "N",
    "s_hat": "rad/s", "manipulability": "-",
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

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def save_npz(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, K_minus=self.K_minus, **self.arrays)
        return path

    def save_csv(self, path: str | Path) -> Path:
        """One row per period; vector arrays become columns name_0, name_1, ..."""
        cols, names = [], []
        for k, a in self.arrays.items():
            a2 = a.reshape(len(a), -1)
            cols.append(a2)
            names += [k] if a.ndim == 1 else [f"{k}_{i}" for i in range(a2.shape[1])]
        path = Path(path)
        np.savetxt(path, np.hstack(cols), delimiter=",", header=",".join(names), comments="")
        return path


class Simulation:
    """Runs plant, observer and controller for ``duration`` seconds at period ``dt``."""

    def __init__(self, plant: Plant, observer: Observer, controller: Controller, nominal: RobotModel,
                 kinematics: RobotModel, env: ContactEnvironment, refs: References, dt: float,
                 duration: float, settle_time: float = 2.0, max_velocity: float = 1e3, name: str = "run",
                 settle_from: str = "start", clip_torque: bool = False, singularity_threshold: float = 1e-3):
        self.plant, self.observer, self.controller = plant, observer, controller
        self.nominal, self.kinematics, self.env, self.refs = nominal, kinematics, env, refs
        self.dt, self.duration, self.settle_time = dt, duration, settle_time
        self.max_velocity = max_velocity
        self.name = name
        self.settle_from = settle_from
        self.clip_torque = clip_torque
        self.singularity_threshold = singularity_threshold
        self.effort_limit = plant.robot.effort_limit  # [N m]

    def reset(self) -> None:
        self.plant.reset()
        self.observer.reset()
        self.controller.reset()

    def run(self, duration: Optional[float] = None, progress: bool = False, timing: bool = False,
            on_step: Optional[Callable[[int, dict], None]] = None) -> SimulationResult:
        """Run from the initial state. A divergence ends the run early; the log up to it is kept.

        ``on_step(k, log)``, if given, is called after period k is logged (``log`` holds the
        preallocated arrays of LOG_KEYS; row k is the newest). It must be cheap: the
        viewer uses it, throttled to its own frame rate.
        """
        self.reset()
        duration = self.duration if duration is None else duration
        N = int(round(duration / self.dt))
        n, m, s = self.plant.robot.n, self.env.m, self.env.s
        shapes = {"t": (), "q": (n,), "v": (n,), "q_hat": (n,), "q_tilde": (n,), "v_hat": (n,), "tau": (n,),
                  "tau_e": (n,), "tau_cmd": (n,), "X": (m,), "X_d": (m,), "F": (s,), "F_d": (s,), "F_e": (m,),
                  "s_hat": (n,), "manipulability": ()}
        lim, clip = self.effort_limit, self.clip_torque
        with_dJ = bool(getattr(self.controller, "needs_jdot", True))  # dJ only for those that use it
        warned_singular = warned_limit = False
        warnings_: list[str] = []
        log = {k: np.full((N,) + sh, np.nan) for k, sh in shapes.items()}
        plant, obs, ctrl, env, refs = self.plant, self.observer, self.controller, self.env, self.refs
        nominal, kin = self.nominal, self.kinematics
        chart, difference = plant.robot.chart, plant.robot.difference
        dt, vmax = self.dt, self.max_velocity
        clock = time.perf_counter
        t_plant = t_obs = t_ctrl = t_model = 0.0
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=N, desc=self.name, unit="step", mininterval=0.5, leave=False)
        diverged = None
        interrupted = False
        k = 0
        start = clock()
        try:
            for k in range(N):
                t = k * dt
                c0 = clock()
                q, F_e = plant.measure()
                c1 = clock()
                q_hat, v_hat = obs.observe(q)
                c1b = clock()
                M, C, G = nominal.dynamics(q, v_hat)
                X, J, dJ = kin.kinematics(q, v_hat, with_dJ)
                terms = ModelTerms(M, C, G, X, J, dJ)
                F = env.force(F_e)
                tau_e = J.T @ F_e
                ref = refs(t)
                c2 = clock()
                tau_cmd = ctrl.step(t, q, v_hat, F, tau_e, terms, ref)
                over = np.abs(tau_cmd) > lim
                hit = over.any()
                tau = np.clip(tau_cmd, -lim, lim) if (clip and hit) else tau_cmd
                c3 = clock()
                log["t"][k] = t
                log["q"][k] = chart(q)
                log["v"][k] = plant.v
                log["q_hat"][k] = chart(q_hat)
                log["q_tilde"][k] = difference(q_hat, q)  # q (-) q^
                log["v_hat"][k] = v_hat
                log["tau"][k] = tau
                log["tau_cmd"][k] = tau_cmd
                log["tau_e"][k] = tau_e
                log["X"][k] = X
                log["X_d"][k] = ref.X_d
                log["F"][k] = F
                log["F_d"][k] = ref.F_d
                log["F_e"][k] = F_e
                log["s_hat"][k] = getattr(ctrl, "s_hat", np.nan)
                w = log["manipulability"][k] = kin.manipulability(J)
                if w < self.singularity_threshold and not warned_singular:
                    warned_singular = True
                    warnings_.append(f"near a singularity at t = {t:.3f} s: manipulability {w:.2e} "
                                     f"< {self.singularity_threshold:g}")
                if hit and not warned_limit:
                    warned_limit = True
                    j = int(np.argmax(np.abs(tau_cmd) / lim))
                    warnings_.append(f"torque limit hit at t = {t:.3f} s: joint {j + 1} asks "
                                     f"{tau_cmd[j]:.1f} N m, limit {lim[j]:g} N m"
                                     + (" (clipped)" if clip else " (not clipped)"))
                if not (np.isfinite(tau).all() and np.abs(v_hat).max() <= vmax):  # also catches NaN
                    raise DivergenceError(f"non-finite torque, or velocity estimate above {vmax:g} rad/s, "
                                          f"at t = {t:.3f} s", t, k)
                c4 = clock()
                obs.advance(q, tau, tau_e, terms)
                c5 = clock()
                plant.step(tau, dt)
                c6 = clock()
                if not np.abs(plant.v).max() <= vmax:  # also catches NaN
                    raise DivergenceError(
                        f"the arm's velocity exceeded {vmax:g} rad/s (or became non-finite) at t = {t + dt:.3f} s",
                        t + dt, k + 1)
                if timing:
                    t_plant += (c1 - c0) + (c6 - c5)
                    t_obs += (c1b - c1) + (c5 - c4)
                    t_model += c2 - c1b
                    t_ctrl += c3 - c2
                if on_step is not None:
                    on_step(k, log)
                if bar is not None and k % 200 == 199:
                    bar.update(k + 1 - bar.n)
            k = N
        except DivergenceError as exc:
            diverged = str(exc)
            k = min(exc.step, N)  # rows before the failure are complete
        except (np.linalg.LinAlgError, FloatingPointError) as exc:
            diverged = f"numerical failure at t = {k * dt:.3f} s: {exc}"  # rows before step k are complete
        except KeyboardInterrupt:
            interrupted = True  # rows before step k are complete
        finally:
            if bar is not None:
                bar.update(k - bar.n)
                bar.close()
        wall = clock() - start
        arrays = {key: a[:k] for key, a in log.items()}
        tm = {}
        if timing and k:
            tm = {"plant_us": 1e6 * t_plant / k, "model_us": 1e6 * t_model / k,
                  "observer_us": 1e6 * t_obs / k, "controller_us": 1e6 * t_ctrl / k,
                  "step_us": 1e6 * wall / k}
        for msg in warnings_:
            warnings.warn(msg, RuntimeWarning, stacklevel=2)
        return SimulationResult(self.name, arrays, env.K_minus, self.settle_time, dt, k, wall, diverged, tm,
                                interrupted, self.settle_from, lim.copy(), warnings_)
