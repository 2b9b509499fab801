"""Small checks of the loop's hooks: the torque limits and the divergence guard."""

from __future__ import annotations

import numpy as np

from . import njit

__all__ = ["over_limit", "diverged"]


@njit
def over_limit(tau, limit):
    """Whether any |tau_i| exceeds limit_i [N m]."""
    for i in range(tau.shape[0]):
        if abs(tau[i]) > limit[i]:
            return True
    return False


@njit
def diverged(tau, v_hat, v, v_max):
    """0 if fine; 1 for a non-finite torque or |v^| above v_max; 2 for |v| above v_max (or NaN)."""
    for i in range(tau.shape[0]):
        if not np.isfinite(tau[i]):
            return 1
    for i in range(v_hat.shape[0]):
        if not abs(v_hat[i]) <= v_max:
            return 1
    for i in range(v.shape[0]):
        if not abs(v[i]) <= v_max:
            return 2
    return 0
