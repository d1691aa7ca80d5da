"""Rigid-body pose algebra on (7,) arrays: position (3,) then quaternion (x, y, z, w)."""

from __future__ import annotations

import math

import numpy as np

from lovmm import geometry

IDENTITY_QUAT = np.array([0.0, 0.0, 0.0, 1.0])


def make_pose(position: np.ndarray | list[float], quat: np.ndarray | list[float] | None = None) -> np.ndarray:
    """A (7,) pose from a position and an optional quaternion (identity when omitted)."""
    q = IDENTITY_QUAT if quat is None else np.asarray(quat, dtype=np.float64)
    return np.concatenate([np.asarray(position, dtype=np.float64), normalize_quat(q)])


def normalize_quat(q: np.ndarray) -> np.ndarray:
    """Unit quaternion with a non-negative w (a canonical sign, so equal rotations give equal bytes)."""
    q = np.asarray(q, dtype=np.float64)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError(f"quaternion {q.tolist()} is not a rotation (norm {n}); expected 4 finite numbers x, y, z, w")
    q = q / n
    return -q if q[3] < 0 else q


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vector ``v`` by quaternion ``q``."""
    return geometry.quat_to_matrix(q) @ np.asarray(v, dtype=np.float64)


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Compose poses: ``a * b`` (b expressed in a's frame)."""
    pos = a[:3] + rotate(a[3:], b[:3])
    return np.concatenate([pos, normalize_quat(geometry.quat_multiply(a[3:], b[3:]))])


def invert(a: np.ndarray) -> np.ndarray:
    """Inverse of a pose."""
    qi = geometry.quat_inverse(a[3:])
    return np.concatenate([-rotate(qi, a[:3]), normalize_quat(qi)])


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion of a rotation about +z."""
    return normalize_quat(np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]))


def check_pose(pose: np.ndarray, what: str) -> np.ndarray:
    """A validated (7,) float pose; anything else raises one clear ValueError."""
    arr = np.asarray(pose, dtype=np.float64).reshape(-1)
    if arr.shape != (7,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be 7 finite numbers (x, y, z, qx, qy, qz, qw); got {np.asarray(pose).tolist()}")
    return np.concatenate([arr[:3], normalize_quat(arr[3:])])


def yaw_error(q_a: np.ndarray, q_b: np.ndarray, symmetry: float) -> float:
    """Absolute yaw difference of two rotations modulo a rotational ``symmetry`` (0 = any yaw)."""
    if symmetry <= 0:
        return 0.0
    ya = geometry.euler_from_quat(q_a)[2]
    yb = geometry.euler_from_quat(q_b)[2]
    d = (ya - yb) % symmetry
    return float(min(d, symmetry - d))
