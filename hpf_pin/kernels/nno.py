"""The NNO's step, Eqs. (14), (27) and (28) (ERRATA 1, 3, 9, 15): model part and correction."""

from __future__ import annotations

import numpy as np

from . import njit
from .common import rbf_features, robust_switch

__all__ = ["nno_model_part", "nno_correct"]


@njit
def nno_model_part(M, u, C, G, nominal_term, q_chart, x2, xin, centres, inv_w2, offset, scale, W, rho, psi_M):
    """(a = M0^-1 u [rad/s^2], xi, xi W [rad/s^2], robust gain [rad/s^2], lambda_min(M0^-1)).

    u = tau - tau_e [- C0 x^2 - G0 with ``nominal_term``]; the network input is
    (chart(q), x^2) (written into ``xin``). The gain is rho_o + psi_M ||a|| /
    (lambda_min(M0^-1) - psi_M) (Eq. 28); with psi_M = 0 the eigenvalue is not computed (inf).
    """
    if nominal_term:
        u = u - C @ x2 - G
    a = np.linalg.solve(M, u)
    n = x2.shape[0]
    for i in range(n):
        xin[i] = q_chart[i]
        xin[n + i] = x2[i]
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
def nno_correct(x1t, x1, x2, a, xi, xiW, gain, K1, K2, W, gamma, dt, kind, phi, semi_implicit):
    """(x^1 + dt x^2 step [rad], new x^2 [rad/s]) with the innovation x~1 [rad]; W^ += dt gamma xi x~1^T.

    The first is the step dq to integrate x^1 by (q (+) dq on the joint manifold).
    """
    v_o = gain * robust_switch(x1t, kind, phi)
    dx2 = -K1 * x2 + K2 * x1t + a + xiW + v_o
    if gamma != 0.0:
        g = dt * gamma
        for i in range(xi.shape[0]):
            for j in range(x1t.shape[0]):
                W[i, j] += g * xi[i] * x1t[j]
    if semi_implicit:
        x2n = x2 + dt * dx2
        return dt * x2n, x2n
    return dt * x2, x2 + dt * dx2
