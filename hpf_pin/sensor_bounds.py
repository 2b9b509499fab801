"""What a sensor layer leaves of a loop: its delays, lags and noise figures, and the bounds the ``auto`` gains
take from them (docs/gains.md, "Gains for real sensors").

:class:`SensorFigures` reads a ``sensors:`` section (:class:`hpf_pin.config.SensorsConfig`) into the few numbers
a loop design needs: the delays [periods], the force low-pass and the actuator lag [Hz], the noise of an encoder
reading [rad or m] and of the force reading along each force direction [N], and the torque rate limit [N m/s].
The functions below turn them into bounds:

- :func:`observer_bandwidth_bound`, :func:`fd_cutoff_bound`: the encoder's noise (and, through the NNO's model
  term, the force noise) in the velocity estimate may not exceed the estimate's lag error for the acceleration
  the observer is designed to miss (its robust gain rho_o);
- :func:`loop_crossover`: the phase the delays and lags take at the loop's crossover, with the observer's lag
  and one period of delay margin, stays within a budget;
- :func:`force_mode_bound`: the force mode may not outrun the force reading's delay and low-pass;
- :func:`rate_scale`: the torque change per period that noise asks, through the linear gains, stays within a
  share of what the rate limit allows.

Each is infinite (or 1, for the scale) when the sensors add nothing it depends on, so exact sensors leave every
``auto`` gain as it is without a ``sensors:`` section.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from .arrays import as_vector

__all__ = ["SensorFigures", "PHASE_LOOP", "PHASE_FORCE", "MARGIN_PERIODS", "N_SIGMA", "RATE_SHARE", "loop_crossover",
           "force_mode_bound", "observer_bandwidth_bound", "fd_cutoff_bound", "nno_noise", "fd_noise",
           "rate_scale", "lowpass_step_noise"]

PHASE_LOOP = 1.45  # [rad] phase the damping and force loops may lose at their crossover (see docs/gains.md)
PHASE_FORCE = 1.2  # [rad] phase the force mode may lose to the force reading
MARGIN_PERIODS = 1  # periods of delay margin a design under delays keeps
N_SIGMA = 3.0  # noise figures against a boundary layer are counted at this many standard deviations
RATE_SHARE = 1.0  # the rms torque change per period noise asks may reach this share of rate_limit dt


@dataclass(frozen=True)
class SensorFigures:
    """The sensor layer's figures at the control period ``dt`` [s], as the auto gains read them."""

    dt: float
    encoder_delay: int  # [periods]
    force_delay: int  # [periods]
    actuator_delay: int  # [periods]
    force_lowpass: Optional[float]  # [Hz]; None: none
    actuator_bandwidth: Optional[float]  # [Hz] the drive's first-order lag; None: none
    encoder_noise: np.ndarray  # (n,) std of a reading's error: sqrt(step^2 / 12 + noise_std^2) [rad or m]
    force_noise: np.ndarray  # (s,) std of the white error of the force reading before its low-pass [N]
    force_step_noise: np.ndarray  # (s,) std of its rounding to the resolution, step / sqrt(12) [N]
    rate_limit: np.ndarray  # (n,) [N m/s]; inf: none

    @classmethod
    def of(cls, sensors, robot, J: np.ndarray, U: np.ndarray, dt: float) -> Optional["SensorFigures"]:
        """The figures of a validated ``sensors`` section (None: no section) for ``robot`` (n joints), the task
        Jacobian J (m, n) and the force directions U (m, s) at q0, at the period dt [s]."""
        if sensors is None:
            return None
        from .sensors.layer import encoder_steps

        n, m = robot.n, J.shape[0]
        jp, fc, ac = sensors.joint_position, sensors.force, sensors.actuator
        enc = np.sqrt(encoder_steps(jp, robot) ** 2 / 12.0 + as_vector(jp.noise_std, n, "noise_std") ** 2)
        cov = np.diag(as_vector(fc.noise_std, m, "noise_std") ** 2)
        if fc.source == "joint_torque":
            P = np.linalg.pinv(J.T)  # (m, n): joint-torque noise seen as a force
            cov = cov + P @ np.diag(as_vector(fc.torque_noise_std, n, "torque_noise_std") ** 2) @ P.T
        step = np.diag(as_vector(fc.resolution, m, "resolution") ** 2 / 12.0)
        along = lambda C: np.sqrt(np.maximum(np.einsum("is,ij,js->s", U, C, U), 0.0))  # noqa: E731
        rate = np.inf if ac.rate_limit is None else ac.rate_limit
        return cls(float(dt), int(jp.delay), int(fc.delay), int(ac.delay), fc.lowpass, ac.bandwidth, enc,
                   along(cov), along(step), as_vector(rate, n, "rate_limit"))

    @property
    def loop_delay(self) -> int:
        """Periods between a joint's motion and the torque that answers it: encoder plus actuator [periods]."""
        return self.encoder_delay + self.actuator_delay

    @property
    def delays_or_lags(self) -> bool:
        """Whether the layer delays or lags the loop: a delay line, the drive's lag, or a delayed or filtered force
        reading (in contact the force feedback closes the loop through it; without the bound a delayed F/T reading
        alone, as ati_ft's with no drive delay, leaves the UR5's auto loop unstable, radius 1.015)."""
        return (self.loop_delay > 0 or self.actuator_bandwidth is not None or self.force_delay > 0
                or self.force_lowpass is not None)

    @property
    def rate_limited(self) -> bool:
        return bool(np.isfinite(self.rate_limit).any())


# ------------------------------------------------------------------ phase
def _largest(ok: Callable[[float], bool], hi: float, lo_share: float = 1e-4, iterations: int = 60) -> float:
    """The largest w in (lo_share hi, hi] with ok(w), for an ok that holds below some w and fails above
    (bisection on log w); hi itself when ok(hi); lo_share hi when ok fails there too."""
    if ok(hi):
        return hi
    lo = hi * lo_share
    if not ok(lo):
        return lo
    for _ in range(iterations):
        mid = math.sqrt(lo * hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def phase_loss(w: float, delay: float, lags: Sequence[float]) -> float:
    """Phase [rad] a delay [s] and first-order lags of corners ``lags`` [rad/s] take at w [rad/s]."""
    return w * delay + sum(math.atan(w / c) for c in lags)


def loop_crossover(fig: SensorFigures, observer_lag: float, budget: float = PHASE_LOOP) -> float:
    """The largest crossover [rad/s] of the damping and force loops under ``fig``: the phase lost at it to the
    encoder and actuator delays plus MARGIN_PERIODS, the observer's velocity lag [s] and the drive's lag stays
    within ``budget`` [rad]; inf when the layer neither delays nor lags the loop."""
    if not fig.delays_or_lags:
        return math.inf
    delay = (fig.loop_delay + MARGIN_PERIODS) * fig.dt + observer_lag
    lags = [] if fig.actuator_bandwidth is None else [2.0 * math.pi * fig.actuator_bandwidth]
    return _largest(lambda w: phase_loss(w, delay, lags) <= budget, hi=budget / delay)


def force_mode_bound(fig: SensorFigures, budget: float = PHASE_FORCE) -> float:
    """The largest rate [rad/s] of the force mode, w_d K_fp / (w_d + K_fp), whose phase lost to the force reading
    (its delay, the loop's, MARGIN_PERIODS and its low-pass) stays within ``budget`` [rad]; inf when the force
    reading is neither delayed nor filtered."""
    if fig.force_delay == 0 and fig.force_lowpass is None:
        return math.inf
    delay = (fig.force_delay + fig.loop_delay + MARGIN_PERIODS) * fig.dt
    lags = [] if fig.force_lowpass is None else [2.0 * math.pi * fig.force_lowpass]
    return _largest(lambda w: phase_loss(w, delay, lags) <= budget, hi=budget / delay)


# ------------------------------------------------------------------ noise through an observer
def _noise_gains(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: float) -> tuple[float, float]:
    """(std of y, std of its change per period) of x' = A x + B u, y = C x + D u (A stable) under unit white u,
    from the discrete Lyapunov equation of the system and of the one that also holds the previous y."""
    n = len(A)
    A2 = np.zeros((n + 1, n + 1))
    A2[:n, :n], A2[n, :n] = A, C
    B2, C2 = np.append(B, D), np.append(C, -1.0)  # the held y_prev; the change y - y_prev
    m = n + 1  # P = A2 P A2^T + B2 B2^T, as (I - A2 (x) A2) vec(P) = vec(B2 B2^T)
    P = np.linalg.solve(np.eye(m * m) - np.kron(A2, A2), np.outer(B2, B2).ravel()).reshape(m, m)
    var = float(C @ P[:n, :n] @ C) + D * D
    dvar = float(C2 @ P @ C2) + D * D
    return math.sqrt(max(var, 0.0)), math.sqrt(max(dvar, 0.0))


def nno_noise(w: float, dt: float, zeta: float, source: str = "q") -> tuple[float, float]:
    """(std of v^, std of its change per period) [rad/s per unit std] of the NNO (K2 = w^2, K1 = 2 zeta w,
    semi-implicit Euler, innovation from the current measurement) under unit white noise on the measured q
    (``source`` "q", per rad) or on its model acceleration (``source`` "a", per rad/s^2)."""
    K1, K2 = 2.0 * zeta * w, w * w
    A = np.array([[1.0 - dt * dt * K2, dt * (1.0 - dt * K1)], [-dt * K2, 1.0 - dt * K1]])
    B = np.array([dt * dt * K2, dt * K2]) if source == "q" else np.array([dt * dt, dt])
    C = np.array([0.0, 1.0])
    return _noise_gains(A, B, C @ A, float(C @ B))  # v^ after the update of period k


def fd_noise(w: float, dt: float) -> tuple[float, float]:
    """(std of v^, std of its change per period) [rad/s per rad] of the filtered finite difference with cut-off
    w [rad/s] under unit white noise on q."""
    a = 1.0 - math.exp(-w * dt)
    A = np.array([[0.0, 0.0], [-a / dt, 1.0 - a]])  # state (q[k-1], v^[k-1])
    B = np.array([1.0, a / dt])
    C = np.array([-a / dt, 1.0 - a])
    return _noise_gains(A, B, C, a / dt)


def nno_lag(w: float, zeta: float) -> float:
    """The NNO's velocity lag behind a steadily accelerating joint, K1 / K2 [s]."""
    return 2.0 * zeta / w


def fd_lag(w: float, dt: float) -> float:
    """The filtered finite difference's lag behind a steadily accelerating joint [s]: half a period for the
    difference, (1 - a) / a periods for the filter."""
    a = 1.0 - math.exp(-w * dt)
    return dt * (0.5 + (1.0 - a) / a)


def observer_bandwidth_bound(fig: SensorFigures, w_max: float, zeta: float, accel: np.ndarray,
                             accel_noise: np.ndarray) -> float:
    """The largest NNO bandwidth w <= w_max [rad/s] at which, on every joint, the velocity estimate's noise (of the
    encoder, ``fig.encoder_noise``, and of the model acceleration, ``accel_noise`` (n,) [rad/s^2], the force noise
    through M0^-1 J^T) stays within its lag error ``accel`` x K1/K2 for the acceleration ``accel`` (n,) [rad/s^2]
    it is designed to miss; w_max when the noise is zero."""
    sq, sa = fig.encoder_noise, np.asarray(accel_noise, dtype=float)
    if not (sq.any() or sa.any()):
        return w_max

    def ok(w: float) -> bool:
        gq, ga = nno_noise(w, fig.dt, zeta, "q")[0], nno_noise(w, fig.dt, zeta, "a")[0]
        noise = np.sqrt((sq * gq) ** 2 + (sa * ga) ** 2)
        return bool(np.all(noise <= accel * nno_lag(w, zeta)))

    return _largest(ok, w_max, iterations=40)


def fd_cutoff_bound(fig: SensorFigures, w_max: float, accel: np.ndarray) -> float:
    """The largest cut-off w <= w_max [rad/s] of the filtered finite difference at which, on every joint, the
    encoder noise in the estimate stays within its lag error for the acceleration ``accel`` (n,) [rad/s^2]."""
    sq = fig.encoder_noise
    if not sq.any():
        return w_max
    return _largest(lambda w: bool(np.all(sq * fd_noise(w, fig.dt)[0] <= accel * fd_lag(w, fig.dt))), w_max,
                    iterations=40)


# ------------------------------------------------------------------ the rate limit
def lowpass_step_noise(fig: SensorFigures) -> np.ndarray:
    """(s,) std of the force reading's change per period [N]: its white error through the low-pass
    (2 (1 - a)^2 / (1 + a) of the variance, a = exp(-2 pi f dt)) and its rounding (twice the variance)."""
    a = 0.0 if fig.force_lowpass is None else math.exp(-2.0 * math.pi * fig.force_lowpass * fig.dt)
    return np.sqrt(fig.force_noise ** 2 * 2.0 * (1.0 - a) ** 2 / (1.0 + a) + 2.0 * fig.force_step_noise ** 2)


def rate_scale(fig: SensorFigures, torque_noise: Callable[[float], np.ndarray]) -> float:
    """The largest scale lam in (0, 1] of the loop gains at which the rms torque change per period that noise asks,
    ``torque_noise(lam)`` (n,) [N m], stays within RATE_SHARE rate_limit dt on every joint; 1 without a rate
    limit."""
    if not fig.rate_limited:
        return 1.0
    cap = RATE_SHARE * fig.rate_limit * fig.dt
    return _largest(lambda lam: bool(np.all(torque_noise(lam) <= cap)), 1.0, lo_share=1e-3, iterations=40)
