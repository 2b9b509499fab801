"""A first-order lag discretised exactly under a zero-order hold over the period."""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError

__all__ = ["FirstOrderLag"]


class FirstOrderLag:
    """``y' = 2 pi f (u - y)`` with ``u`` held over each period ``dt`` [s]; ``cutoff_hz`` f [Hz], None: pass-through.

    Exact ZOH discretisation: ``y[k+1] = a y[k] + (1 - a) u[k]``, ``a = exp(-2 pi f dt)``, ``y[0] = y0``.
    Call k (k = 0, 1, ...) of ``step(u[k])`` returns ``y[k+1]``: the filter's value at the end of period k,
    having been driven by ``u[k]`` over that period. From rest under a unit step, call k returns
    ``1 - exp(-2 pi f (k + 1) dt)``. As f grows this tends to the pass-through (no added period of delay).
    ``name`` is the config field errors name.
    """

    def __init__(self, cutoff_hz: float | None, dt: float, y0: np.ndarray, name: str = "cutoff"):
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt: {dt!r} is not a period > 0 [s]")
        if cutoff_hz is not None and not (math.isfinite(cutoff_hz) and cutoff_hz > 0):
            raise ConfigError(f"{name}: {cutoff_hz!r} is not a frequency > 0 [Hz] (or null for none)")
        self.cutoff_hz = cutoff_hz
        self.dt = float(dt)
        self.a = math.exp(-2.0 * math.pi * cutoff_hz * dt) if cutoff_hz is not None else 0.0
        self._y0 = np.array(y0, dtype=float)
        self._y = self._y0.copy()

    @property
    def active(self) -> bool:
        """False for the pass-through."""
        return self.cutoff_hz is not None

    @property
    def state(self) -> np.ndarray:
        """The filter's value y[k] (an array the compiled channels advance in place, as ``step`` does)."""
        return self._y

    @state.setter
    def state(self, y: np.ndarray) -> None:
        """Set y[k] (copied into the state array, which keeps its identity)."""
        self._y[...] = y

    def reset(self, y0: np.ndarray | None = None) -> None:
        """Set the state to ``y0`` (the constructor's when None)."""
        if y0 is not None:
            self._y0 = np.array(y0, dtype=float).reshape(self._y0.shape)
        self._y[...] = self._y0

    def step(self, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Advance one period under input ``u``; return ``y[k+1]`` (into ``out`` if given, which may be ``u``).

        Computed as ``a (y - u) + u``, so a constant input at steady state stays exactly constant.
        The pass-through returns ``u`` itself (or copies it into ``out``).
        """
        if self.cutoff_hz is None:
            if out is None or out is u:
                return u
            out[...] = u
            return out
        y = self._y
        y -= u
        y *= self.a
        y += u
        if out is None:
            return y.copy()
        out[...] = y
        return out
