"""The robust switching term: sgn(x) as printed, or a boundary layer sat(x / phi)."""

from __future__ import annotations

from typing import Annotated, Literal, Union

import numpy as np
from pydantic import Field

from .schema import Num, Strict

__all__ = ["RobustConfig", "switch"]


class RobustConfig(Strict):
    """``sign``: sgn(x) (the paper); ``sat``: sat(x/phi) with boundary layer phi (ERRATA 16)."""

    type: Literal["sign", "sat"] = "sign"
    phi: Union[Literal["auto"], Annotated[Num, Field(gt=0)]] = 1e-2  # boundary-layer width, in the switched signal's unit


def switch(x: np.ndarray, cfg: RobustConfig) -> np.ndarray:
    """sgn(x) or sat(x / phi), elementwise."""
    if cfg.type == "sign":
        return np.sign(x)
    return np.clip(x / cfg.phi, -1.0, 1.0)
