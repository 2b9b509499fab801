"""A contact-force sensor: an F/T sensor at the tool, or the estimate from joint-torque sensors."""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError, DimensionError
from ..kernels.sensors import DRIFT, LAG, SATURATION, force_reading
from .delay import DelayLine
from .grid import Grid, common_shape, per_component
from .lowpass import FirstOrderLag
from .noise import NormalBlock

__all__ = ["ForceSensor", "SOURCES"]

SOURCES = ("ft", "joint_torque")


class ForceSensor:
    """Measures the contact force ``F`` (m,) [N] in task coordinates.

    Per period: ``F + bias + w[k] + noise`` -> first-order low-pass (``lowpass_hz``, ZOH) -> rounding to
    ``resolution`` -> clipping to ``+-saturation`` -> ``delay`` periods. The drift ``w`` is a random walk,
    ``w[0] = 0``, ``w[k+1] = w[k] + drift sqrt(dt) N(0, 1)``: the reading of call k holds ``w[k]``, of
    variance ``drift^2 k dt``. The noise is ``N(0, noise_std^2)`` per component, plus, with
    ``source="joint_torque"``, ``JT_pinv @ N(0, diag(torque_noise_std^2))``: joint-torque-sensor noise
    mapped through the pseudo-inverse of J^T (as the estimated external wrench of a torque-sensed arm).
    Each of ``noise_std``, ``bias``, ``drift``, ``resolution`` and ``saturation`` is a number or (m,);
    ``m`` is needed only when all are numbers. ``torque_noise_std`` is (n,) [N m].
    When any of them is non-zero, every period draws all of drift, noise (and torque noise), so a change
    of one magnitude leaves the others' numbers as they were.
    """

    def __init__(self, noise_std, bias, drift, resolution, saturation, lowpass_hz: float | None, delay: int,
                 dt: float, rng: np.random.Generator | None, source: str = "ft", torque_noise_std=None,
                 m: int | None = None):
        if source not in SOURCES:
            raise ConfigError(f"force.source: {source!r} is not one of {', '.join(SOURCES)}")
        shape = common_shape("force", m, "m", noise_std=noise_std, bias=bias, drift=drift, resolution=resolution,
                             saturation=saturation)
        self.source = source
        self.noise_std = per_component("force.noise_std", noise_std, shape)
        self.bias = per_component("force.bias", bias, shape, low=-np.inf)
        self.drift = per_component("force.drift", drift, shape)
        self.grid = Grid(per_component("force.resolution", resolution, shape))
        sat = np.inf if saturation is None else saturation
        self.saturation = per_component("force.saturation", sat, shape, allow_inf=True)
        self._sat_on = bool(np.isfinite(self.saturation).any())
        self._neg_sat = -self.saturation
        tn = np.zeros(0) if torque_noise_std is None else np.atleast_1d(np.asarray(torque_noise_std, dtype=float))
        self.torque_noise_std = per_component("force.torque_noise_std", tn, tn.shape)
        self._jt = source == "joint_torque" and bool(self.torque_noise_std.any())
        self._drift_on = bool(self.drift.any())
        m = shape[0]
        self._noise = None
        if self._drift_on or self._jt or self.noise_std.any():  # row: [drift step (m), bias + noise (m), torque (n)]
            scale = [self.drift * math.sqrt(dt), self.noise_std] + ([self.torque_noise_std] if self._jt else [])
            offset = [np.zeros(m), self.bias] + ([np.zeros_like(self.torque_noise_std)] if self._jt else [])
            self._noise = NormalBlock(rng, np.concatenate(scale), np.concatenate(offset))
        self._m = m
        self._no_jt = np.zeros((m, 1))  # the kernel's matrix argument when there is no torque noise
        self._w = np.zeros(shape)
        self.lag = FirstOrderLag(lowpass_hz, dt, np.zeros(shape), "force.lowpass")
        self._line = DelayLine(delay, np.zeros(shape))
        self._par = np.array([self.grid.step, self.saturation])  # the kernel's (steps, saturations)
        self._flags = DRIFT * self._drift_on + LAG * self.lag.active + SATURATION * self._sat_on
        self._plain = not (self._flags or self._jt or self.grid.active)  # F + bias + noise: no kernel needed

    @property
    def m(self) -> int:
        """The number of force components."""
        return self._m

    @property
    def exact(self) -> bool:
        """True when every reading is the true force of the same period (no noise of either source, bias,
        drift, filter, resolution, saturation or delay)."""
        return self._plain and self._noise is None and not self.bias.any() and not self._line.periods

    @property
    def needs_jacobian(self) -> bool:
        """True when ``measure`` needs ``JT_pinv`` or ``J`` (the joint_torque source with torque noise)."""
        return self._jt

    def deterministic(self) -> "ForceSensor":
        """A fresh sensor of the same source, bias, saturation, low-pass and delay, without noise, drift and
        quantisation."""
        return ForceSensor(0.0, self.bias, 0.0, 0.0, self.saturation, self.lag.cutoff_hz, self._line.periods,
                           self.lag.dt, None, self.source, None, m=self._m)

    def carried_state(self) -> list[tuple[object, str]]:
        """(owner, attribute) of each value carried from one period to the next: the low-pass state and the
        delay line's (the drift's random walk aside)."""
        out = [(self.lag, "state")] if self.lag.active else []
        return out + ([(self._line, "values")] if self._line.periods else [])

    def reset(self, F0: np.ndarray | None = None) -> None:
        """Zero the drift; set the filter and the delay to the noiseless reading of ``F0`` (zeros when None)."""
        f = self.bias + (0.0 if F0 is None else np.asarray(F0, dtype=float))
        self._w[...] = 0.0
        if self._noise is not None:
            self._noise.rewind()
        self.lag.reset(f)
        self._line.reset(self._clip(self.grid.apply(f.copy())))

    def _clip(self, y: np.ndarray) -> np.ndarray:
        if self._sat_on:
            np.minimum(y, self.saturation, out=y)
            np.maximum(y, self._neg_sat, out=y)
        return y

    def measure(self, F: np.ndarray, JT_pinv: np.ndarray | None = None, J: np.ndarray | None = None) -> np.ndarray:
        """The reading of this period (m,) [N], a fresh array. When ``needs_jacobian``: ``JT_pinv`` (m, n), or
        the task Jacobian ``J`` (m, n, full row rank) of which ``pinv(J^T) = (J J^T)^-1 J`` is computed."""
        m, lag = self._m, self.lag
        row, o, M, jt = self.bias, 0, self._no_jt, 0  # row[o:o + m]: bias and noise
        if self._noise is not None:
            row, o = self._noise.next(), m
            if self._jt:
                if JT_pinv is None and J is None:
                    raise DimensionError("force.source joint_torque: measure() needs JT_pinv (m, n), got None")
                M, jt = (JT_pinv, 1) if JT_pinv is not None else (J, 2)
        if self._plain:
            y = F + row[o:o + m]
        else:
            y = force_reading(np.asarray(F, dtype=float), row, o, self._w, M, jt, lag.state, lag.a, self._par,
                              self._flags)
        return self._line.push(y, owned=True) if self._line.periods else y
