"""Kernels shared by the observer and the controllers: RBF features, the robust switch."""

from __future__ import annotations

import numpy as np

from . import njit

__all__ = ["rbf_features", "robust_switch", "SIGN", "SAT"]

SIGN, SAT = 0, 1  # robust term kinds: sgn(x), sat(x / phi)


@njit
def rbf_features(x, centres, inv_w2, offset, scale):
    """xi_j = exp(-||S (x - o) - c_j||^2 / delta_j^2), shape (N,); empty offset/scale: none."""
    d = x.shape[0]
    z = np.empty(d)
    for i in range(d):
        zi = x[i]
        if offset.shape[0]:
            zi = zi - offset[i]
        if scale.shape[0]:
            zi = zi * scale[i]
        z[i] = zi
    N = centres.shape[0]
    out = np.empty(N)
    for j in range(N):
        acc = 0.0
        for i in range(d):
            e = centres[j, i] - z[i]
            acc += e * e
        out[j] = np.exp(-acc * inv_w2[j])
    return out


@njit
def robust_switch(x, kind, phi):
    """sgn(x) (kind SIGN) or sat(x / phi) (kind SAT), elementwise."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        if kind == SIGN:
            out[i] = np.sign(x[i])
        else:
            out[i] = min(max(x[i] / phi, -1.0), 1.0)
    return out
