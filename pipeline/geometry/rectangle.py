"""Exact minimum-area enclosing rectangle of a planar point set (rotating calipers)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull


@dataclass(frozen=True)
class Rectangle:
    center: np.ndarray   # (2,) mm
    size: np.ndarray     # (2,) [long, short] mm
    angle_deg: float     # direction of the long side, in [0, 180)
    corners: np.ndarray  # (4, 2) mm, counter-clockwise


def min_area_rectangle(points: np.ndarray) -> Rectangle:
    """Minimum-area rectangle enclosing ``points`` (n, 2).

    One side of the optimum lies along an edge of the convex hull, so every hull
    edge direction is tried (vectorised) and the smallest bounding box kept.
    """
    points = np.asarray(points, dtype=float)
    hull = points[ConvexHull(points).vertices]
    edges = np.roll(hull, -1, axis=0) - hull
    angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
    c, s = np.cos(angles), np.sin(angles)
    # coordinates of every hull point in every candidate frame: u along the edge, v across
    u = hull[:, 0][None, :] * c[:, None] + hull[:, 1][None, :] * s[:, None]
    v = -hull[:, 0][None, :] * s[:, None] + hull[:, 1][None, :] * c[:, None]
    extent_u = u.max(axis=1) - u.min(axis=1)
    extent_v = v.max(axis=1) - v.min(axis=1)
    best = int(np.argmin(extent_u * extent_v))
    mid_u = 0.5 * (u[best].max() + u[best].min())
    mid_v = 0.5 * (v[best].max() + v[best].min())
    center = np.array([mid_u * c[best] - mid_v * s[best], mid_u * s[best] + mid_v * c[best]])
    du, dv = extent_u[best], extent_v[best]
    axis_u = np.array([c[best], s[best]])
    axis_v = np.array([-s[best], c[best]])
    corners = np.array([center + (su * du / 2) * axis_u + (sv * dv / 2) * axis_v
                        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    if du >= dv:
        long_dir, size = axis_u, np.array([du, dv])
    else:
        long_dir, size = axis_v, np.array([dv, du])
    angle = float(np.degrees(np.arctan2(long_dir[1], long_dir[0])) % 180.0)
    if angle >= 180.0 - 1e-12:   # -0.0 % 180 and its kin
        angle = 0.0
    return Rectangle(center=center, size=size, angle_deg=angle, corners=corners)
