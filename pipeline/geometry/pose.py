"""Rigid poses: the project's one way to build, convert and apply them.

Drake's monogram notation throughout: ``X_AB`` is the pose of frame B in frame A
(a 4×4 homogeneous matrix), ``R_AB`` its rotation (3, 3), ``p_AB`` its
translation (3,), ``p_AQ`` a point Q measured in A. Frames used in the project:

- ``C`` the cell (world of the simulation, ``W`` in the physics package is the same frame),
- ``P`` the part (the plybook's frame, where ``Mesh_3D`` lies),
- ``F`` a ply's flat pattern (``Mesh_2D``, z = 0), ``T`` a robot's TCP, ``R`` a robot's rail
  (its URDF root), ``G`` a gripper's pin frame on the fabric.

Units are in the name: ``X_CP_mm`` has its translation in millimetres, ``X_CT_m`` in
metres (artifacts store mm, the robots' kinematics and the physics work in m). A bare
``X_..`` documents its unit in the docstring.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "pose", "pose_m_from_mm", "apply", "rotation_z", "rpy_matrix", "translated",
    "backed_off", "unit", "rotation_2d",
]


def pose(p_AB, R_AB=None) -> np.ndarray:
    """X_AB (4, 4) from a translation (3,) and a rotation (3, 3) (identity when omitted); the
    translation keeps its unit."""
    X = np.eye(4)
    if R_AB is not None:
        X[:3, :3] = np.asarray(R_AB, dtype=float)
    X[:3, 3] = np.asarray(p_AB, dtype=float)
    return X


def pose_m_from_mm(p_AB_mm, R_AB=None) -> np.ndarray:
    """X_AB (4, 4) in metres from a translation in mm (an artifact's ``position``) and a rotation."""
    return pose(np.asarray(p_AB_mm, dtype=float) / 1000.0, R_AB)


def apply(X_AB: np.ndarray, p_BQ: np.ndarray) -> np.ndarray:
    """Points Q (n, 3) measured in B → measured in A (n, 3): p_AQ = R_AB p_BQ + p_AB (same unit as X_AB)."""
    X_AB = np.asarray(X_AB, dtype=float)
    return np.asarray(p_BQ, dtype=float) @ X_AB[:3, :3].T + X_AB[:3, 3]


def rotation_z(angle_deg: float) -> np.ndarray:
    """R (3, 3) about +z by ``angle_deg``."""
    a = np.radians(angle_deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_2d(angle_rad: float) -> np.ndarray:
    """R (2, 2) by ``angle_rad`` in the plane."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


def rpy_matrix(rpy_deg) -> np.ndarray:
    """R (3, 3) of roll-pitch-yaw angles in degrees, as URDF and the cell files write them:
    R = Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = np.radians(np.asarray(rpy_deg, dtype=float))
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def translated(X_AB: np.ndarray, direction_A: np.ndarray, distance: float) -> np.ndarray:
    """X_AB moved by ``distance`` (the pose's unit) along the unit ``direction_A`` (3,) of frame A."""
    out = np.array(X_AB, dtype=float)
    out[:3, 3] += distance * np.asarray(direction_A, dtype=float)
    return out


def backed_off(X_AT: np.ndarray, distance: float) -> np.ndarray:
    """The pose ``distance`` back from X_AT along its own −z (a TCP's z points into the material)."""
    return translated(X_AT, -np.asarray(X_AT, dtype=float)[:3, 2], distance)


def unit(v) -> np.ndarray:
    """``v`` (…, k) scaled to unit length along its last axis; a zero or non-finite vector is a ValueError."""
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if not np.all(np.isfinite(n)) or np.any(n == 0.0):
        raise ValueError(f"direction {v.tolist()} has no length")
    return v / n
