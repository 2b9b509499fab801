"""The hybrid reference velocity and sliding variable (Eqs. 40, 43), and HPFTC's torque (Eqs. 51, 56, 57)."""

from __future__ import annotations

import numpy as np

from . import njit
from .common import rbf_features, robust_switch

__all__ = ["hybrid_reference", "hpftc_torque", "hpftc_step"]


@njit
def _mv(A, x):
    """A x for small arrays (a loop: BLAS calls cost more than the products here)."""
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[i, j] * x[j]
        out[i] = acc
    return out


@njit
def _mm(A, B):
    """A B for small arrays."""
    out = np.zeros((A.shape[0], B.shape[1]))
    for i in range(A.shape[0]):
        for k in range(A.shape[1]):
            a = A[i, k]
            for j in range(B.shape[1]):
                out[i, j] += a * B[k, j]
    return out


@njit
def hybrid_reference(J, dJ, X, v_hat, F, e_post, K, Kp, Km, K_pp, K_fp, K_np, damping, jdot,
                     F_d, dF_d, ddF_d, X_d, dX_d, ddX_d, dx_d, ddx_d):
    """(J+, J-, X^_2, e_F, e_X, e^_F2, e^_X2, dq_r, ddq_r, s^); see controllers/hybrid.py.

    ``e_post`` = q (-) x_d [rad] is used only where K_np > 0; ``dJ`` only with ``jdot``.
    """
    m, n = J.shape
    A = _mm(J, J.T)
    if damping != 0.0:
        for i in range(m):
            A[i, i] += damping * damping
    Jp = np.linalg.solve(A, J).T.copy()  # J+ = J^T (J J^T + d^2 I)^-1 (n, m)
    Jm = np.eye(n) - _mm(Jp, J)  # J- (n, n)
    X2 = _mv(J, v_hat)  # X^_2 [m/s]
    e_F = F - F_d
    e_X = X - X_d
    e_F2 = _mv(K, X2) - dF_d
    e_X2 = X2 - dX_d
    dx_r = dx_d.copy()
    ddx_r = ddx_d.copy()
    for i in range(n):
        if K_np[i] != 0.0:
            dx_r[i] = dx_d[i] - K_np[i] * e_post[i]
            ddx_r[i] = ddx_d[i] - K_np[i] * (v_hat[i] - dx_d[i])
    dq_r = _mv(Jp, _mv(Kp, dF_d - K_fp * e_F) + _mv(Km, dX_d - K_pp * e_X)) + _mv(Jm, dx_r)
    ddq_r = _mv(Jp, _mv(Kp, ddF_d - K_fp * e_F2) + _mv(Km, ddX_d - K_pp * e_X2)) + _mv(Jm, ddx_r)
    s_hat = v_hat - dq_r
    if jdot:
        ddq_r = ddq_r - _mv(Jp, _mv(dJ, v_hat))
    return Jp, Jm, X2, e_F, e_X, e_F2, e_X2, dq_r, ddq_r, s_hat


@njit
def hpftc_torque(M, C, G, dq_r, ddq_r, s_hat, tau_e, xin, centres, inv_w2, offset, scale, W, K_d, rho,
                 kind, phi, gamma, dt):
    """tau = M0 ddq_r + C0 dq_r + G0 - K_d s^ + tau_e + W^T xi + v_c [N m]; W^ -= dt gamma xi s^^T in place."""
    xi = rbf_features(xin, centres, inv_w2, offset, scale)
    v_c = -rho * robust_switch(s_hat, kind, phi)
    tau = (_mv(M, ddq_r) + _mv(C, dq_r) + G) - _mv(K_d, s_hat) + tau_e + _mv(W.T, xi) + v_c
    if gamma != 0.0:
        g = dt * gamma
        for i in range(xi.shape[0]):
            for j in range(s_hat.shape[0]):
                W[i, j] -= g * xi[i] * s_hat[j]
    return tau


@njit
def hpftc_step(J, dJ, X, M, C, G, v_hat, F, tau_e, e_post, K, Kp, Km, K_pp, K_fp, K_np, damping, jdot,
               F_d, dF_d, ddF_d, X_d, dX_d, ddX_d, dx_d, ddx_d, q_chart, xin, centres, inv_w2, offset, scale, W, K_d,
               rho, kind, phi, gamma, dt):
    """HPFTC's period: the hybrid reference, then the torque (tau [N m], s^ [rad/s]).

    The network input (chart(q), v^) is written into ``xin``.
    """
    n = v_hat.shape[0]
    for i in range(n):
        xin[i] = q_chart[i]
        xin[n + i] = v_hat[i]
    out = hybrid_reference(J, dJ, X, v_hat, F, e_post, K, Kp, Km, K_pp, K_fp, K_np, damping, jdot,
                           F_d, dF_d, ddF_d, X_d, dX_d, ddX_d, dx_d, ddx_d)
    dq_r, ddq_r, s_hat = out[7], out[8], out[9]
    tau = hpftc_torque(M, C, G, dq_r, ddq_r, s_hat, tau_e, xin, centres, inv_w2, offset, scale, W, K_d,
                       rho, kind, phi, gamma, dt)
    return tau, s_hat
