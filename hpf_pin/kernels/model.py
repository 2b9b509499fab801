"""A small kernel around the model terms: the symmetric M from Pinocchio's upper triangle."""

from __future__ import annotations

import numpy as np

from . import njit

__all__ = ["symmetric_from_upper"]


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
