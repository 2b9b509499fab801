"""Small kernels around the model terms: the symmetric M from Pinocchio's upper triangle, manipulability."""

from __future__ import annotations

import numpy as np

from . import njit

__all__ = ["symmetric_from_upper", "manipulability"]


@njit
def symmetric_from_upper(M):
    """A symmetric copy of M from its upper triangle (CRBA fills only that) [kg m^2]."""
    n = M.shape[0]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            out[i, j] = M[i, j]
            out[j, i] = M[i, j]
    return out


@njit
def manipulability(J):
    """Yoshikawa's measure sqrt(det(J J^T)) of a task Jacobian [-]."""
    d = np.linalg.det(J @ J.T)
    return np.sqrt(d) if d > 0.0 else 0.0
