"""A joint drive: delay, first-order lag, rate limit, resolution and torque ripple between command and joint."""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ..kernels.sensors import LAG, RATE, drive_torque
from .delay import DelayLine
from .grid import Grid, common_shape, per_component
from .lowpass import FirstOrderLag

__all__ = ["Actuator"]


class Actuator:
    """Turns the commanded torque ``tau_cmd`` (n,) [N m] into the torque the joints receive.

    Per period: ``delay`` periods (0: the command of period k acts in period k) -> first-order lag of
    ``bandwidth_hz`` (ZOH over the period; the torque of period k is the lag's value at its end, see
    :class:`FirstOrderLag`) -> rate limit ``|tau[k] - tau[k-1]| <= rate_limit dt`` (on the limiter's own
    previous output, before rounding) -> rounding to ``resolution`` -> ripple
    ``tau (1 + ripple sin(ripple_periods theta))``, ``theta`` the joint's chart coordinate [rad].
    ``resolution`` (0: none), ``rate_limit`` (inf or None: none) and ``ripple`` (0: none) are each a number
    or (n,); ``n`` is needed only when all are numbers. ``dt`` [s] is required.
    """

    def __init__(self, delay: int, bandwidth_hz: float | None, resolution, rate_limit, ripple,
                 ripple_periods: int = 6, dt: float | None = None, n: int | None = None, adds_gravity: bool = False):
        if dt is None:
            raise ConfigError("actuator: dt (the control period [s]) is required")
        if isinstance(ripple_periods, bool) or not isinstance(ripple_periods, (int, np.integer)) \
                or ripple_periods < 1:
            raise ConfigError(f"actuator.ripple_per_rev: {ripple_periods!r} is not an integer >= 1")
        rl = np.inf if rate_limit is None else rate_limit
        shape = common_shape("actuator", n, "n", resolution=resolution, rate_limit=rate_limit, ripple=ripple)
        self.grid = Grid(per_component("actuator.resolution", resolution, shape))
        self.rate_limit = per_component("actuator.rate_limit", rl, shape, allow_inf=True)
        self.ripple = per_component("actuator.ripple", ripple, shape, low=-np.inf)
        if (np.abs(self.ripple) >= 1).any():
            raise ConfigError(f"actuator.ripple: {self.ripple.tolist()} must lie within (-1, 1) (a fraction)")
        self.ripple_periods = int(ripple_periods)
        self.adds_gravity = bool(adds_gravity)  # the arm adds its own G(q) after the chain (see SensorLayer.actuate)
        self._rate_on = bool(np.isfinite(self.rate_limit).any())
        self._hi = self.rate_limit * float(dt)
        self._ripple_on = bool(self.ripple.any())
        self._prev = np.zeros(shape)
        self._tmp = np.zeros(shape)
        self.lag = FirstOrderLag(bandwidth_hz, dt, np.zeros(shape), "actuator.bandwidth")
        self._line = DelayLine(delay, np.zeros(shape))
        self._par = np.array([self._hi, self.grid.step])  # the kernel's (rate bounds [N m], steps)
        self._flags = LAG * self.lag.active + RATE * self._rate_on

    @property
    def exact(self) -> bool:
        """True when the joints receive the command of the same period as it is (no delay, lag, rate limit,
        resolution or ripple, and no gravity of the arm's own in place of the controller's)."""
        return not (self._line.periods or self._flags or self.grid.active or self._ripple_on or self.adds_gravity)

    @property
    def delay(self) -> int:
        """The delay [periods]."""
        return self._line.periods

    @property
    def delay_line(self) -> DelayLine:
        """The command's delay line (its ``values``: the commands waiting, next out first)."""
        return self._line

    @property
    def rate_memory(self) -> np.ndarray:
        """The rate limiter's previous output [N m] (a copy)."""
        return self._prev.copy()

    @rate_memory.setter
    def rate_memory(self, tau: np.ndarray) -> None:
        self._prev[...] = tau

    def deterministic(self) -> "Actuator":
        """A fresh drive of the same delay, lag, rate limit and ripple, without the rounding to a resolution."""
        return Actuator(self.delay, self.lag.cutoff_hz, 0.0, self.rate_limit, self.ripple, self.ripple_periods,
                        self.lag.dt, n=self.ripple.shape[0], adds_gravity=self.adds_gravity)

    def add_delay(self, extra: int, fill: np.ndarray) -> None:
        """Lengthen the delay by ``extra`` periods; the new slots hold ``fill`` [N m] and come out first."""
        rows = np.broadcast_to(np.asarray(fill, dtype=float), (int(extra),) + self._prev.shape)
        self._line.values = np.concatenate([rows, self._line.values])

    def carried_state(self) -> list[tuple[object, str]]:
        """(owner, attribute) of each value carried from one period to the next: the delay line's, the lag's
        state and the rate limiter's memory (those that are on)."""
        out = [(self._line, "values")] if self._line.periods else []
        out += [(self.lag, "state")] if self.lag.active else []
        return out + ([(self, "rate_memory")] if self._rate_on else [])

    def reset(self, tau0: np.ndarray | None = None) -> None:
        """Start from a drive at rest at ``tau0`` [N m] (zeros when None): delay, lag and rate limiter."""
        t = np.zeros(self._prev.shape) if tau0 is None else np.asarray(tau0, dtype=float)
        self._line.reset(t)
        self.lag.reset(t)
        self._prev[...] = t

    def apply(self, tau_cmd: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """The torque [N m] the joints receive this period (a fresh array), from the command and the angles."""
        u = np.array(tau_cmd, dtype=float)
        if self._line.periods:
            u = self._line.push(u, owned=True)
        if self._flags or self.grid.active:  # lag, rate limit (prev +- rate dt: a slower change passes), rounding
            drive_torque(u, self.lag.state, self._prev, self.lag.a, self._par, self._flags)
        if self._ripple_on:
            r = self._tmp
            np.multiply(theta, self.ripple_periods, out=r)
            np.sin(r, out=r)
            r *= self.ripple
            r += 1.0
            u *= r
        return u
