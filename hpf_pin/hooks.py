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
from .robot import manipulability

__all__ = ["Recorder", "TorqueLimits", "DivergenceGuard", "Progress", "Timer"]


class Recorder:
    """The run's log: arrays of LOG_KEYS, row k for period k.

    Periods are kept as they come and written to the arrays a chunk at a time (the chart,
    q (-) q^ and the manipulability are computed per chunk, vectorised); reading ``log``
    writes what is pending first. The manipulability sqrt(det(J J^T)) warns once below
    ``threshold``.
    """

    CHUNK = 256  # periods per write

    def __init__(self, sim, N: int, threshold: float = 0.0):
        robot = sim.plant.robot
        n, m, s = robot.n, sim.env.m, sim.env.s
        shapes = {"t": (), "q": (n,), "v": (n,), "q_hat": (n,), "q_tilde": (n,), "v_hat": (n,), "tau": (n,),
                  "tau_e": (n,), "tau_cmd": (n,), "X": (m,), "X_d": (m,), "F": (s,), "F_d": (s,), "F_e": (m,),
                  "s_hat": (n,), "manipulability": (), "q_m": (n,), "F_m": (m,), "F_ctrl": (s,)}
        self._log = {k: np.full((N,) + sh, np.nan) for k, sh in shapes.items()}
        self.robot, self.controller, self.threshold = robot, sim.controller, threshold
        self.U_s = sim._U_s  # (m, s): the true controlled force U_s^T F_e of a sensed period
        self.warnings: list[str] = []
        self._pending: list = []
        self._k0 = 0  # first row of the pending periods
        self._warned = False

    def __call__(self, p) -> None:
        self._pending.append((p, getattr(self.controller, "s_hat", None)))  # measure() hands out copies
        if len(self._pending) >= self.CHUNK:
            self.flush()

    @property
    def log(self) -> dict:
        """The arrays, every period so far written."""
        self.flush()
        return self._log

    def flush(self) -> None:
        """Write the pending periods into the arrays."""
        rows = self._pending
        if not rows:
            return
        k0, k1 = self._k0, self._k0 + len(rows)
        log, robot, P = self._log, self.robot, [r[0] for r in rows]
        q, q_hat = np.array([p.q for p in P]), np.array([p.q_hat for p in P])
        cols = {"t": [p.t for p in P], "v": [p.v for p in P], "v_hat": [p.v_hat for p in P],
                "tau": [p.tau for p in P], "tau_cmd": [p.tau_cmd for p in P], "tau_e": [p.tau_e for p in P],
                "X": [p.terms.X for p in P], "X_d": [p.ref.X_d for p in P], "F": [p.F for p in P],
                "F_d": [p.ref.F_d for p in P], "F_e": [p.F_e for p in P]}
        for key, col in cols.items():
            log[key][k0:k1] = col
        if rows[0][1] is not None:
            log["s_hat"][k0:k1] = [r[1] for r in rows]
        log["q"][k0:k1] = robot.chart(q)  # one chart per DOF
        log["q_hat"][k0:k1] = robot.chart(q_hat)
        self._measured(P, k0, k1)
        if robot.nq == robot.n:
            log["q_tilde"][k0:k1] = q - q_hat  # q (-) q^ [rad]
        else:
            log["q_tilde"][k0:k1] = [robot.difference(b, a) for a, b in zip(q, q_hat)]
        w = manipulability(np.array([p.terms.J for p in P]))
        log["manipulability"][k0:k1] = w
        low = np.flatnonzero(w < self.threshold)
        if low.size and not self._warned:
            self._warned = True
            i = int(low[0])
            self.warnings.append(f"near a singularity at t = {P[i].t:.3f} s: manipulability {w[i]:.2e} "
                                 f"< {self.threshold:g}")
        self._pending, self._k0 = [], k1

    def _measured(self, P: list, k0: int, k1: int) -> None:
        """``q_m`` and ``F_m``: the sensors' readings, or the true q and F_e when there are none. A sensed period's
        controller saw F_m and q_m: its X and F are written again from the true state."""
        log = self._log
        if P[0].q_m is None:  # no sensors: the controller's terms are at the true q
            log["q_m"][k0:k1] = log["q"][k0:k1]
            log["F_m"][k0:k1] = log["F_e"][k0:k1]
            log["F_ctrl"][k0:k1] = log["F"][k0:k1]
            return
        log["F_ctrl"][k0:k1] = log["F"][k0:k1]  # the controller's U_s^T F_m
        log["q_m"][k0:k1] = self.robot.chart(np.array([p.q_m for p in P]))
        log["F_m"][k0:k1] = [p.F_m for p in P]
        log["X"][k0:k1] = [p.X for p in P]  # the actual arm at the true q
        log["F"][k0:k1] = log["F_e"][k0:k1] @ self.U_s  # U_s^T F_e [N]

    def arrays(self, k: int) -> dict:
        """The first k rows of every array."""
        self.flush()
        return {key: a[:k] for key, a in self._log.items()}


class TorqueLimits:
    """Reports (once) a commanded torque above the URDF effort limit, and clips it if asked."""

    def __init__(self, limit: np.ndarray, clip: bool, warnings: list):
        self.limit, self.clip, self.warnings = limit, clip, warnings
        self.warned = False

    def __call__(self, t: float, tau_cmd: np.ndarray, *_) -> np.ndarray:
        lim = self.limit
        if not over_limit(tau_cmd, lim):
            return tau_cmd
        if not self.warned:
            self.warned = True
            j = int(np.argmax(np.abs(tau_cmd) / lim))
            self.warnings.append(f"torque limit hit at t = {t:.3f} s: joint {j + 1} asks {tau_cmd[j]:.4g} N m, "
                                 f"limit {lim[j]:g} N m" + (" (clipped)" if self.clip else " (not clipped)"))
        return np.clip(tau_cmd, -lim, lim) if self.clip else tau_cmd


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


class StopCheck:
    """Ends the run as Ctrl-C does (KeyboardInterrupt: the log so far is kept) once ``should_stop()`` says so;
    asked at most every ``interval`` seconds of wall time."""

    def __init__(self, should_stop, interval: float = 0.25):
        self.should_stop = should_stop
        self.interval = interval  # [s]
        self.next = time.monotonic() + interval

    def __call__(self, p) -> None:
        if p.k % 128 == 0 and time.monotonic() >= self.next:
            self.next = time.monotonic() + self.interval
            if self.should_stop():
                raise KeyboardInterrupt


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
    """Times the plant, the observer, the model terms, the controller and the sensor layer per period [us]
    (``sensors_us``: 0 without a ``sensors`` section, the layer is not called)."""

    def __init__(self, sim):
        self.t = {"plant_us": 0.0, "observer_us": 0.0, "model_us": 0.0, "controller_us": 0.0, "sensors_us": 0.0}
        self.wraps = [_Timed(sim.plant, "measure", self.t, "plant_us"), _Timed(sim.plant, "step", self.t, "plant_us"),
                      _Timed(sim.observer, "update", self.t, "observer_us"),
                      _Timed(sim.observer, "predict", self.t, "observer_us"),
                      _Timed(sim.runtime, "model_terms", self.t, "model_us"),
                      _Timed(sim.controller, "step", self.t, "controller_us"),
                      _Timed(sim, "sense", self.t, "sensors_us"), _Timed(sim.sensors, "actuate", self.t, "sensors_us")]

    def close(self) -> None:
        for w in self.wraps:
            w.undo()

    def result(self, k: int, wall: float) -> dict:
        if not k:
            return {}
        out = {key: 1e6 * v / k for key, v in self.t.items()}
        out["step_us"] = 1e6 * wall / k
        return out
