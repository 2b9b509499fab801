"""Error measures of a run over a time window.

Each measure is computed over t >= settle_time and, with the suffix ``_full``, over the
whole run. Vector errors are reduced with the Euclidean norm at each instant; the
position error is taken in the position-controlled subspace, K- (X - X_d).
"""

from __future__ import annotations

import numpy as np

__all__ = ["compute_metrics", "METRIC_UNITS"]

METRIC_UNITS = {
    "rms_force_error": "N",
    "max_force_error": "N",
    "rms_position_error": "m",
    "max_position_error": "m",
    "rms_velocity_estimation_error": "rad/s",
    "rms_position_estimation_error": "rad",
}


def _norms(a: np.ndarray) -> np.ndarray:
    return np.linalg.norm(a.reshape(len(a), -1), axis=1)


def _rms(x: np.ndarray):
    """RMS, or None for an empty window (JSON null)."""
    return float(np.sqrt(np.mean(x * x))) if x.size else None


def _max(x: np.ndarray):
    return float(np.max(x)) if x.size else None


def error_signals(arrays: dict, K_minus: np.ndarray) -> dict[str, np.ndarray]:
    """Per-instant error norms: force [N], position [m], velocity and position estimation."""
    return {
        "force": _norms(arrays["F"] - arrays["F_d"]),
        "position": _norms((arrays["X"] - arrays["X_d"]) @ K_minus.T),
        "velocity_estimation": _norms(arrays["v"] - arrays["v_hat"]),
        "position_estimation": _norms(arrays["q"] - arrays["q_hat"]),
    }


def compute_metrics(result) -> dict:
    """The metrics.json mapping of a SimulationResult."""
    e = error_signals(result.arrays, result.K_minus)
    t = result.arrays["t"]
    out: dict = {}
    for suffix, mask in (("", t >= result.settle_time - 1e-12), ("_full", np.ones_like(t, dtype=bool))):
        out["rms_force_error" + suffix] = _rms(e["force"][mask])
        out["max_force_error" + suffix] = _max(e["force"][mask])
        out["rms_position_error" + suffix] = _rms(e["position"][mask])
        out["max_position_error" + suffix] = _max(e["position"][mask])
        out["rms_velocity_estimation_error" + suffix] = _rms(e["velocity_estimation"][mask])
        out["rms_position_estimation_error" + suffix] = _rms(e["position_estimation"][mask])
    out["settle_time"] = result.settle_time
    out["steps"] = int(result.steps)
    out["wall_time_s"] = float(result.wall_time_s)
    out["diverged"] = result.diverged
    return out
