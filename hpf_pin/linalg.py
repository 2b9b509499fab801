"""Small linear-algebra helpers used in the control period."""

from __future__ import annotations

import numpy as np

__all__ = ["damped_pinv"]


def damped_pinv(J: np.ndarray, damping: float = 0.0) -> np.ndarray:
    """J+ = J^T (J J^T + damping^2 I)^-1, shape (n, m); the plain right inverse at zero damping."""
    A = J @ J.T
    if damping:
        A = A + (damping * damping) * np.eye(A.shape[0])
    return np.linalg.solve(A, J).T
