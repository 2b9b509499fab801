"""The oracle observer: the plant's true velocity, to separate controller from observer error."""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .base import Observer, ObserverContext

__all__ = ["OracleObserver"]


class OracleObserver(Observer):
    """Returns the measured q and the plant's true v (no estimation)."""

    name = "oracle"

    def __init__(self, cfg, ctx: ObserverContext):
        if ctx.true_velocity is None:
            raise ConfigError("observer.type: 'oracle' needs the plant's true velocity, which is not available")
        self._v = ctx.true_velocity

    def reset(self) -> None:
        pass

    def update(self, q):
        return q, np.array(self._v())

    def estimate(self, q):
        return self.update(q)
