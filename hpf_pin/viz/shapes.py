"""Rotations, transforms and tube meshes of the viewer's scene (world coordinates, [m])."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pinocchio as pin

__all__ = ["rotation_from_z", "up_rotation", "homogeneous", "xyzw", "tube"]


def rotation_from_z(d: np.ndarray) -> np.ndarray:
    """A rotation that turns +z into the unit vector d."""
    return pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), d).toRotationMatrix()


def up_rotation(gravity: Sequence[float]) -> np.ndarray:
    """Rotation that turns -gravity into +z (identity without gravity)."""
    g = np.asarray(gravity, dtype=float)
    norm = np.linalg.norm(g)
    if norm == 0.0:
        return np.eye(3)
    return pin.Quaternion.FromTwoVectors(-g / norm, np.array([0.0, 0.0, 1.0])).toRotationMatrix()


def homogeneous(R: np.ndarray, p: np.ndarray, scale=(1.0, 1.0, 1.0)) -> np.ndarray:
    """The 4 x 4 transform of rotation R, translation p [m] and axis scales (applied first)."""
    T = np.eye(4)
    T[:3, :3] = R @ np.diag(scale)
    T[:3, 3] = p
    return T


def xyzw(R: np.ndarray) -> list[float]:
    """The quaternion of rotation R as [x, y, z, w] (three.js's order)."""
    c = pin.Quaternion(R).coeffs()  # x, y, z, w
    return [float(x) for x in c]


def tube(points: np.ndarray, radius: float, sides: int = 6):
    """(vertices, faces) of a tube of ``radius`` [m] along a polyline (k, 3) [m], or None."""
    P = np.asarray(points, dtype=float)
    if len(P) >= 2:
        keep = np.r_[True, np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-9]
        P = P[keep]
    if len(P) < 2:
        return None
    seg = np.diff(P, axis=0)
    seg /= np.linalg.norm(seg, axis=1)[:, None]
    T = np.vstack([seg[:1], seg[:-1] + seg[1:], seg[-1:]])  # tangents at the points
    T /= np.maximum(np.linalg.norm(T, axis=1), 1e-12)[:, None]
    ref = np.array([0.0, 0.0, 1.0]) if abs(T[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    N = np.empty_like(P)
    n = ref - T[0] * float(T[0] @ ref)
    for i in range(len(P)):  # parallel transport of the normal, so the tube does not twist
        n = n - T[i] * float(T[i] @ n)
        if np.linalg.norm(n) < 1e-9:
            n = np.cross(T[i], ref if abs(T[i] @ ref) < 0.9 else np.array([0.0, 1.0, 0.0]))
        n /= np.linalg.norm(n)
        N[i] = n
    B = np.cross(T, N)
    a = 2.0 * np.pi * np.arange(sides) / sides
    V = P[:, None, :] + radius * (np.cos(a)[None, :, None] * N[:, None, :] + np.sin(a)[None, :, None] * B[:, None, :])
    i = np.arange(len(P) - 1)[:, None] * sides
    j = np.arange(sides)[None, :]
    j1 = (j + 1) % sides
    a0, a1, b0, b1 = i + j, i + j1, i + sides + j, i + sides + j1
    F = np.concatenate([np.stack([a0, b0, a1], -1), np.stack([a1, b0, b1], -1)], axis=1).reshape(-1, 3)
    return V.reshape(-1, 3), F
