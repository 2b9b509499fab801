"""Velocity observers, one module each, and their registry."""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field

from .base import Observer, ObserverContext
from .fd import FDConfig, FiniteDifferenceObserver
from .hgo import HGOConfig, HighGainObserver
from .nno import NNObserver, NNOConfig
from .oracle import OracleConfig, OracleObserver

__all__ = ["Observer", "ObserverContext", "ObserverConfig", "OBSERVERS", "build_observer"]

#: type name -> (config model, class). A new observer is a module plus one entry here.
OBSERVERS = {
    "nno": (NNOConfig, NNObserver),
    "oracle": (OracleConfig, OracleObserver),
    "hgo": (HGOConfig, HighGainObserver),
    "fd": (FDConfig, FiniteDifferenceObserver),
}

#: the config union, derived from the registry
ObserverConfig = Annotated[Union[tuple(c for c, _ in OBSERVERS.values())], Field(discriminator="type")]


def build_observer(cfg, ctx: ObserverContext) -> Observer:
    """The observer named by ``cfg.type``."""
    return OBSERVERS[cfg.type][1](cfg, ctx)
