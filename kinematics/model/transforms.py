"""Small NumPy helpers for homogeneous transforms (float64, shapes in docstrings)."""

from __future__ import annotations

import math

import numpy as np


def wrap_angle(angle) -> np.ndarray:
    """Angles (rad, any shape) into ``[-pi, pi)``: the same joint position, the same forward kinematics."""
    return (np.asarray(angle, dtype=np.float64) + math.pi) % (2 * math.pi) - math.pi


def rot_x(angle: float) -> np.ndarray:
    """``[3, 3]`` rotation about x."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_to_matrix(rpy) -> np.ndarray:
    """URDF convention (fixed axes x, y, z): ``R = Rz(yaw) Ry(pitch) Rx(roll)``; ``[3, 3]``."""
    roll, pitch, yaw = (float(v) for v in rpy)
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def make_transform(rotation=None, translation=None) -> np.ndarray:
    """``[4, 4]`` from a ``[3, 3]`` rotation and a ``[3]`` translation (identity / zero if omitted)."""
    out = np.eye(4)
    if rotation is not None:
        out[:3, :3] = rotation
    if translation is not None:
        out[:3, 3] = translation
    return out


def pose(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    """``[4, 4]`` from a URDF-style origin."""
    return make_transform(rpy_to_matrix(rpy), np.asarray(xyz, dtype=float))


def invert(transform: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms ``[..., 4, 4]``."""
    rot = transform[..., :3, :3]
    rot_t = np.swapaxes(rot, -1, -2)
    out = np.zeros_like(transform)
    out[..., :3, :3] = rot_t
    out[..., :3, 3] = -(rot_t @ transform[..., :3, 3:4])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def rotation_angle(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Angle (rad) of ``r1^T r2`` for ``[..., 3, 3]`` rotations.

    Computed from the chordal distance ``d = ||r1 - r2||_F = 2 sqrt(2) sin(angle / 2)``, which,
    unlike ``arccos((trace - 1) / 2)``, stays accurate for small angles.
    """
    chord = np.linalg.norm(r1 - r2, axis=(-2, -1))
    return 2.0 * np.arcsin(np.clip(chord / (2.0 * np.sqrt(2.0)), 0.0, 1.0))


def pose_errors(t1: np.ndarray, t2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position error (m) and rotation error (rad) between ``[..., 4, 4]`` poses."""
    pos = np.linalg.norm(t1[..., :3, 3] - t2[..., :3, 3], axis=-1)
    return pos, rotation_angle(t1[..., :3, :3], t2[..., :3, :3])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of two float64 ``[3]`` vectors: the same products and differences as ``np.cross``
    (so the same bits), without its axis handling, which costs ~10x the arithmetic for one pair (the
    global actions' targets are built from a few hundred of them on every ``jaxpne plan``)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def frame_from_z_and_x(z_axis, x_hint, origin) -> np.ndarray:
    """``[4, 4]`` frame with the given z axis, x as close to ``x_hint`` as orthogonality allows."""
    z = np.asarray(z_axis, dtype=float)
    z = z / np.linalg.norm(z)
    x = np.asarray(x_hint, dtype=float)
    x = x - z * (x @ z)
    norm = np.linalg.norm(x)
    if norm < 1e-9:
        raise ValueError(f"x hint {x_hint} is parallel to z axis {z_axis}")
    x = x / norm
    y = cross3(z, x)
    return make_transform(np.stack([x, y, z], axis=1), np.asarray(origin, dtype=float))
