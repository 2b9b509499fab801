"""A delay of whole periods: what a channel pushes at period k comes out at period k + d."""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError, DimensionError

__all__ = ["DelayLine"]


class DelayLine:
    """A ring buffer of ``periods`` values of the shape of ``x0``.

    ``push(x)`` returns the value pushed ``periods`` calls earlier (``x0`` until then) as an array the
    line no longer holds (the caller's to keep or change), and keeps a copy of ``x`` (``push(x, owned=True)``
    keeps ``x`` itself: for a caller that will not touch it again). With ``periods = 0`` it returns ``x``.
    ``values`` is the line's contents, next out first (what the stability check linearises).
    """

    def __init__(self, periods: int, x0: np.ndarray):
        if isinstance(periods, bool) or not isinstance(periods, (int, np.integer)) or periods < 0:
            raise ConfigError(f"delay: {periods!r} is not a whole number of periods >= 0")
        self.periods = int(periods)
        self._x0 = np.array(x0, dtype=float)
        self._ring: list[np.ndarray] = []
        self.reset()

    def reset(self, x0: np.ndarray | None = None) -> None:
        """Fill the line with ``x0`` (the constructor's when None); the next ``periods`` pushes return it."""
        if x0 is not None:
            self._x0 = np.array(x0, dtype=float).reshape(self._x0.shape)
        self._ring = [self._x0.copy() for _ in range(self.periods)]
        self._i = 0

    def push(self, x: np.ndarray, owned: bool = False) -> np.ndarray:
        """Store ``x`` (a copy unless ``owned``); return the value pushed ``periods`` calls earlier.

        With ``periods = 0``, ``x`` itself.
        """
        if self.periods == 0:
            return x
        i = self._i
        out = self._ring[i]
        self._ring[i] = x if owned else np.array(x, dtype=float)
        self._i = i + 1 if i + 1 < self.periods else 0
        return out

    @property
    def values(self) -> np.ndarray:
        """The values held, next out first: (periods, *shape) (a copy)."""
        rows = self._ring[self._i:] + self._ring[:self._i]
        return np.array(rows, dtype=float).reshape((self.periods,) + self._x0.shape)

    @values.setter
    def values(self, rows) -> None:
        """Hold ``rows`` (k, *shape), next out first: the line becomes k periods long."""
        rows = np.array(rows, dtype=float)
        if rows.ndim != self._x0.ndim + 1 or rows.shape[1:] != self._x0.shape:
            raise DimensionError(f"delay line: values of shape {rows.shape}, expected (periods, "
                                 f"{', '.join(map(str, self._x0.shape))})")
        self.periods = rows.shape[0]
        self._ring = [r.copy() for r in rows]
        self._i = 0
