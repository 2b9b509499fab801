"""Velocity observers, one module each. Their configs and registry are in :mod:`hpf_pin.methods`."""

from __future__ import annotations

from .base import Observer, ObserverContext
from .fd import FDParams, FiniteDifferenceObserver
from .hgo import HGOParams, HighGainObserver
from .nno import NNObserver, NNOParams
from .oracle import OracleObserver

__all__ = ["Observer", "ObserverContext", "NNObserver", "NNOParams", "HighGainObserver", "HGOParams",
           "FiniteDifferenceObserver", "FDParams", "OracleObserver"]
