"""A joint-position encoder: bias, white noise, quantisation and a delay, in the chart (one value per DOF)."""

from __future__ import annotations

import numpy as np

from ..kernels.sensors import encoder_reading
from .delay import DelayLine
from .grid import Grid, common_shape, per_component
from .noise import NormalBlock

__all__ = ["Encoder"]


class Encoder:
    """Measures the chart coordinates ``theta`` (n,) [rad or m] of the arm, as a joint encoder does.

    ``measure(theta)`` = ``round((theta + bias + noise) / step) * step`` (step 0: no quantisation), noise
    ``N(0, noise_std^2)`` per joint, delayed by ``delay`` whole periods. The caller converts to and from the
    Pinocchio configuration. ``rng`` may be None when ``noise_std`` is zero. Each parameter is a number or
    (n,); ``n`` is needed only when all are numbers.
    """

    def __init__(self, step: np.ndarray, noise_std: np.ndarray, bias: np.ndarray, delay: int,
                 rng: np.random.Generator | None, n: int | None = None):
        shape = common_shape("joint_position", n, "n", step=step, noise_std=noise_std, bias=bias)
        self.grid = Grid(per_component("joint_position.step", step, shape))
        self.noise_std = per_component("joint_position.noise_std", noise_std, shape)
        self.bias = per_component("joint_position.bias", bias, shape, low=-np.inf)
        self._noise = NormalBlock(rng, self.noise_std, self.bias) if self.noise_std.any() else None
        self._line = DelayLine(delay, np.zeros(shape))

    @property
    def n(self) -> int:
        """The number of joints (DOF of the chart)."""
        return self.bias.shape[0]

    @property
    def exact(self) -> bool:
        """True when every reading is the true value of the same period (no step, noise, bias or delay)."""
        return not (self.grid.active or self._noise is not None or self.bias.any() or self._line.periods)

    def deterministic(self) -> "Encoder":
        """A fresh encoder of the same bias and delay, without noise and quantisation."""
        zero = np.zeros(self.n)
        return Encoder(zero, zero, self.bias, self._line.periods, None, n=self.n)

    def carried_state(self) -> list[tuple[object, str]]:
        """(owner, attribute) of each value carried from one period to the next: the delay line's."""
        return [(self._line, "values")] if self._line.periods else []

    def reset(self, theta0: np.ndarray) -> None:
        """Fill the delay with the noiseless reading of ``theta0`` (as if the arm had rested there)."""
        self._line.reset(self.grid.apply(np.asarray(theta0, dtype=float) + self.bias))
        if self._noise is not None:
            self._noise.rewind()

    def measure(self, theta: np.ndarray) -> np.ndarray:
        """The reading of this period (n,) [rad or m]: a fresh array."""
        offset = self._noise.next() if self._noise is not None else self.bias
        y = encoder_reading(theta, offset, self.grid.step) if self.grid.active else theta + offset
        return self._line.push(y, owned=True) if self._line.periods else y
