"""What the loop does besides its data flow: recording, limits, guards, progress, timing.

Each hook is a callable ``hook(period)`` that the loop calls after every control period
(:class:`~hpf_pin.simulation.Period`). :class:`TorqueLimits` also acts on the commanded
torque before it is applied.
"""

from __future__ import annotations

import time

import numpy as np

from .errors import DivergenceError
from .kernels.loop import diverged, over_limit

__all__ = ["Recorder", "TorqueLimits", "Singularity", "DivergenceGuard", "Progress", "Timer"]


class Recorder:
    """The run's log: preallocated arrays of LOG_KEYS, row k written after period k."""

    def __init__(self, sim, N: int):
        robot = sim.plant.robot
        n, m, s = robot.n, sim.env.m, sim.env.s
        shapes = {"t": (), "q": (n,), "v": (n,), "q_hat": (n,), "q_tilde": (n,), "v_hat": (n,), "tau": (n,),
                  "tau_e": (n,), "tau_cmd": (n,), "X": (m,), "X_d": (m,), "F": (s,), "F_d": (s,), "F_e": (m,),
                  "s_hat": (n,), "manipulability": ()}
        self.log = {k: np.full((N,) + sh, np.nan) for k, sh in shapes.items()}
        self.robot, self.plant, self.controller = robot, sim.plant, sim.controller
        self.warnings: list[str] = []

    def __call__(self, p) -> None:
        log, k, robot = self.log, p.k, self.robot
        log["t"][k] = p.t
        log["q"][k] = robot.chart(p.q)  # one chart per DOF
        log["v"][k] = p.v
        log["q_hat"][k] = robot.chart(p.q_hat)
        log["q_tilde"][k] = robot.difference(p.q_hat, p.q)  # q (-) q^ [rad]
        log["v_hat"][k] = p.v_hat
        log["tau"][k] = p.tau
        log["tau_cmd"][k] = p.tau_cmd
        log["tau_e"][k] = p.tau_e
        log["X"][k] = p.terms.X
        log["X_d"][k] = p.ref.X_d
        log["F"][k] = p.F
        log["F_d"][k] = p.ref.F_d
        log["F_e"][k] = p.F_e
        log["s_hat"][k] = getattr(self.controller, "s_hat", np.nan)

    def arrays(self, k: int) -> dict:
        """The first k rows of every array."""
        return {key: a[:k] for key, a in self.log.items()}


class TorqueLimits:
    """Reports (once) a commanded torque above the URDF effort limit, and clips it if asked."""

    def __init__(self, limit: np.ndarray, clip: bool, warnings: list):
        self.limit, self.clip, self.warnings = limit, clip, warnings
        self.warned = False

    def __call__(self, t: float, tau_cmd: np.ndarray) -> np.ndarray:
        lim = self.limit
        if not over_limit(tau_cmd, lim):
            return tau_cmd
        if not self.warned:
            self.warned = True
            j = int(np.argmax(np.abs(tau_cmd) / lim))
            self.warnings.append(f"torque limit hit at t = {t:.3f} s: joint {j + 1} asks {tau_cmd[j]:.1f} N m, "
                                 f"limit {lim[j]:g} N m" + (" (clipped)" if self.clip else " (not clipped)"))
        return np.clip(tau_cmd, -lim, lim) if self.clip else tau_cmd


class Singularity:
    """Logs the manipulability sqrt(det(J J^T)) and warns once below the threshold."""

    def __init__(self, kinematics, threshold: float, recorder: Recorder):
        self.kin, self.threshold, self.rec = kinematics, threshold, recorder
        self.warned = False

    def __call__(self, p) -> None:
        w = self.rec.log["manipulability"][p.k] = self.kin.manipulability(p.terms.J)
        if w < self.threshold and not self.warned:
            self.warned = True
            self.rec.warnings.append(f"near a singularity at t = {p.t:.3f} s: manipulability {w:.2e} "
                                     f"< {self.threshold:g}")


class DivergenceGuard:
    """Stops the run on a non-finite torque, or an estimated or true speed above v_max [rad/s]."""

    def __init__(self, plant, v_max: float, dt: float):
        self.plant, self.v_max, self.dt = plant, v_max, dt

    def __call__(self, p) -> None:
        vmax = self.v_max
        code = diverged(p.tau, p.v_hat, self.plant.v, vmax)
        if code == 1:  # also NaN
            raise DivergenceError(f"non-finite torque, or velocity estimate above {vmax:g} rad/s, "
                                  f"at t = {p.t:.3f} s", p.t, p.k)
        if code == 2:
            raise DivergenceError(f"the arm's velocity exceeded {vmax:g} rad/s (or became non-finite) at "
                                  f"t = {p.t + self.dt:.3f} s", p.t + self.dt, p.k + 1)


class Progress:
    """A tqdm bar over the periods, refreshed every 200."""

    def __init__(self, N: int, name: str):
        from tqdm import tqdm

        self.bar = tqdm(total=N, desc=name, unit="step", mininterval=0.5, leave=False)

    def __call__(self, p) -> None:
        if p.k % 200 == 199:
            self.bar.update(p.k + 1 - self.bar.n)

    def close(self, k: int) -> None:
        self.bar.update(k - self.bar.n)
        self.bar.close()


class _Timed:
    """Wraps one method of an object to add its run time to a counter."""

    def __init__(self, obj, name: str, bucket: dict, key: str):
        self.obj, self.name, self.orig = obj, name, getattr(obj, name)
        clock, orig = time.perf_counter, self.orig

        def timed(*a, **kw):
            c = clock()
            try:
                return orig(*a, **kw)
            finally:
                bucket[key] += clock() - c

        setattr(obj, name, timed)

    def undo(self) -> None:
        setattr(self.obj, self.name, self.orig)


class Timer:
    """Times the plant, the observer, the model terms and the controller per period [us]."""

    def __init__(self, sim):
        self.t = {"plant_us": 0.0, "observer_us": 0.0, "model_us": 0.0, "controller_us": 0.0}
        self.wraps = [_Timed(sim.plant, "measure", self.t, "plant_us"), _Timed(sim.plant, "step", self.t, "plant_us"),
                      _Timed(sim.observer, "update", self.t, "observer_us"),
                      _Timed(sim.observer, "predict", self.t, "observer_us"),
                      _Timed(sim, "model_terms", self.t, "model_us"),
                      _Timed(sim.controller, "step", self.t, "controller_us")]

    def close(self) -> None:
        for w in self.wraps:
            w.undo()

    def result(self, k: int, wall: float) -> dict:
        if not k:
            return {}
        out = {key: 1e6 * v / k for key, v in self.t.items()}
        out["step_us"] = 1e6 * wall / k
        return out
