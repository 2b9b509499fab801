"""The robust switching term: sgn(x) as printed, or a boundary layer sat(x / phi)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .kernels.common import SAT, SIGN, robust_switch

__all__ = ["Robust", "switch", "robust_kind"]


class Robust(NamedTuple):
    """``sign``: sgn(x) (the paper); ``sat``: sat(x/phi) with boundary layer phi (ERRATA 16)."""

    type: str = "sign"
    phi: float = 1e-2  # boundary-layer width, in the unit of the switched signal


def robust_kind(cfg) -> tuple[int, float]:
    """(kind, phi) for the kernels: SIGN or SAT, and the boundary layer (1 for sgn)."""
    return (SIGN, 1.0) if cfg.type == "sign" else (SAT, float(cfg.phi))


def switch(x: np.ndarray, cfg) -> np.ndarray:
    """sgn(x) or sat(x / phi), elementwise."""
    return robust_switch(np.asarray(x, dtype=float), *robust_kind(cfg))
