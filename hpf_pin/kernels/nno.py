"""The NNO's step, Eqs. (14), (27) and (28) (ERRATA 1, 3, 9, 15): model part and correction."""

from __future__ import annotations

import numpy as np

from . import njit
from .common import rbf_features, robust_switch

__all__ = ["nno_model_part", "nno_correct"]


@njit
def nno_model_part(M, u, xin, centres, inv_w2, offset, scale, W, rho, psi_M):
    """(a = M0^-1 u [rad/s^2], xi, xi W [rad/s^2], robust gain [rad/s^2], lambda_min(M0^-1)).

    The gain is rho_o + psi_M ||a|| / (lambda_min(M0^-1) - psi_M) (Eq. 28); with psi_M = 0
    the eigenvalue is not computed (returned as inf).
    """
    a = np.linalg.solve(M, u)
    xi = rbf_features(xin, centres, inv_w2, offset, scale)
    xiW = xi @ W
    lam = np.inf
    gain = rho.copy()
    if psi_M > 0.0:
        lam = 1.0 / np.linalg.eigvalsh(M)[-1]
        if lam > psi_M:
            gain = gain + psi_M * np.sqrt(np.sum(a * a)) / (lam - psi_M)
    return a, xi, xiW, gain, lam


@njit
def nno_correct(x1t, x2, a, xi, xiW, gain, K1, K2, W, gamma, dt, kind, phi):
    """(dx^2/dt [rad/s^2]) with the innovation x~1 [rad]; W^ += dt gamma xi x~1^T in place (Eq. 27)."""
    v_o = gain * robust_switch(x1t, kind, phi)
    dx2 = -K1 * x2 + K2 * x1t + a + xiW + v_o
    if gamma != 0.0:
        g = dt * gamma
        for i in range(xi.shape[0]):
            for j in range(x1t.shape[0]):
                W[i, j] += g * xi[i] * x1t[j]
    return dx2
