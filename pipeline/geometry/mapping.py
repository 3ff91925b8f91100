"""Point location in a ply's flat mesh, and the table-to-form map built on it.

``Mesh_2D`` and ``Mesh_3D`` share nodes; a flat point inside a 2-D triangle maps
to the 3-D point with the same barycentric coordinates. :func:`locate` is the
project's one point-location routine: robust on meshes as exporters write them
(near-zero-area slivers whose orientation is numerically arbitrary, triangles of
either winding), so no stage depends on a triangulation library's validity checks.
"""

from __future__ import annotations

import numpy as np
import shapely

SLIVER_RELATIVE_AREA = 1e-9
"""A triangle whose area is below this share of the mesh's mean triangle area gives no
barycentric coordinates of its own (a point on it takes its better-shaped neighbour)."""


def barycentric(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Barycentric coordinates (k, 3) of points (k, 2) in triangles (k, 3, 2), one triangle per point."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    v0, v1, v2 = b - a, c - a, points - a
    d00 = (v0 * v0).sum(1)
    d01 = (v0 * v1).sum(1)
    d11 = (v1 * v1).sum(1)
    d20 = (v2 * v0).sum(1)
    d21 = (v2 * v1).sum(1)
    denom = d00 * d11 - d01 * d01
    denom = np.where(np.abs(denom) < 1e-300, 1e-300, denom)
    beta = (d11 * d20 - d01 * d21) / denom
    gamma = (d00 * d21 - d01 * d20) / denom
    return np.column_stack([1.0 - beta - gamma, beta, gamma])


def locate(nodes_2d: np.ndarray, triangles: np.ndarray, points_2d: np.ndarray,
           clamp_outside: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The triangle (k,) int and barycentric coordinates (k, 3) of each point (k, 2).

    ``nodes_2d`` (n, 2), ``triangles`` (m, 3) 0-based, any winding. A point inside
    several triangles (on a shared edge, or where slivers overlap) takes the one in
    which it lies deepest (largest smallest weight); slivers (area below
    ``SLIVER_RELATIVE_AREA`` of the mean) are used only when nothing else holds the
    point. A point outside the mesh takes its nearest triangle, extended linearly
    (``clamp_outside``: its weights clamped to that triangle, so it lands on the
    mesh's rim). One STRtree query for all points.
    """
    nodes_2d = np.asarray(nodes_2d, dtype=float)
    triangles = np.asarray(triangles, dtype=int)
    points_2d = np.atleast_2d(np.asarray(points_2d, dtype=float))
    if len(points_2d) == 0:
        return np.zeros(0, dtype=int), np.zeros((0, 3))
    corners = nodes_2d[triangles]                                     # (m, 3, 2)
    edge1, edge2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    area = 0.5 * np.abs(edge1[:, 0] * edge2[:, 1] - edge1[:, 1] * edge2[:, 0])
    usable = area > SLIVER_RELATIVE_AREA * max(float(area.mean()), 1e-300)
    candidates = np.flatnonzero(usable) if usable.any() else np.arange(len(triangles))
    polygons = shapely.polygons(np.concatenate([corners[candidates], corners[candidates, :1]], axis=1))
    tree = shapely.STRtree(polygons)
    points = shapely.points(points_2d)
    hit_point, hit_tri = tree.query(points, predicate="intersects")
    chosen = np.full(len(points_2d), -1)
    if len(hit_point):
        tri = candidates[hit_tri]
        depth = barycentric(points_2d[hit_point], corners[tri]).min(axis=1)
        order = np.lexsort((depth, hit_point))                          # deepest last within each point
        last = np.r_[hit_point[order][1:] != hit_point[order][:-1], True]
        chosen[hit_point[order][last]] = tri[order][last]
    missing = np.flatnonzero(chosen < 0)
    if len(missing):
        near_point, near_tri = tree.query_nearest(points[missing], return_distance=False, all_matches=False)
        chosen[missing[near_point]] = candidates[near_tri]
    weights = barycentric(points_2d, corners[chosen])
    if len(missing) and clamp_outside:
        clamped = np.clip(weights[missing], 0.0, None)
        weights[missing] = clamped / np.maximum(clamped.sum(axis=1, keepdims=True), 1e-300)
    return chosen, weights


def map_flat_to_form(nodes_2d: np.ndarray, nodes_3d: np.ndarray, triangles: np.ndarray,
                     points_2d: np.ndarray) -> np.ndarray:
    """Points of the flat pattern (k, 2) mm → their positions in the form (k, 3) mm.

    ``nodes_2d`` (n, 2), ``nodes_3d`` (n, 3), ``triangles`` (m, 3) 0-based; each point
    takes the barycentric coordinates of the triangle :func:`locate` gives it (a point
    just outside the mesh uses its nearest triangle, extended linearly).
    """
    triangles = np.asarray(triangles, dtype=int)
    chosen, weights = locate(nodes_2d, triangles, points_2d)
    if len(chosen) == 0:
        return np.zeros((0, 3))
    return np.einsum("kc,kcd->kd", weights, np.asarray(nodes_3d, dtype=float)[triangles[chosen]])
