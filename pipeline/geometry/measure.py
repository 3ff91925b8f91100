"""Areas, lengths and normals of meshes and polylines (mm in; units named in each function)."""

from __future__ import annotations

import numpy as np


def triangle_vectors(nodes_3d: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Unnormalised normals (m, 3), (b - a) × (c - a), of triangles (m, 3) over nodes (n, 3); |·| = 2·area."""
    a, b, c = (nodes_3d[triangles[:, k]] for k in range(3))
    return np.cross(b - a, c - a)


def mesh_area_mm2(nodes_3d: np.ndarray, triangles: np.ndarray) -> float:
    """Surface area of a triangle mesh, mm². nodes (n, 3) mm, triangles (m, 3) int."""
    return 0.5 * float(np.linalg.norm(triangle_vectors(nodes_3d, triangles), axis=1).sum())


def signed_areas_2d(nodes_2d: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Signed areas (m,) mm² of 2-D triangles; positive when counter-clockwise."""
    a, b, c = (nodes_2d[triangles[:, k]] for k in range(3))
    e1, e2 = b - a, c - a
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def triangle_areas(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Unsigned areas (m,) of triangles (m, 3) over nodes (n, 2) or (n, 3), in the nodes' unit squared."""
    if nodes.shape[1] == 2:
        return np.abs(signed_areas_2d(nodes, triangles))
    return 0.5 * np.linalg.norm(triangle_vectors(nodes, triangles), axis=1)


def longest_edges(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Length (m,) of each triangle's longest edge; triangles (m, 3) over nodes (n, d)."""
    corners = nodes[triangles]                                              # (m, 3, d)
    return np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)


def upward(normal: np.ndarray) -> np.ndarray:
    """The unit normal (3,) of a plane that points "up": toward +Z of its frame; for a plane
    that (nearly, |n_z| < 1e-3) contains the Z direction toward +Y, then +X. The plane's side
    names ``up`` and ``down`` refer to it."""
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    for k in (2, 1, 0):
        if abs(normal[k]) >= 1e-3:
            return normal if normal[k] > 0 else -normal
    return normal


def mesh_centroid(nodes_3d: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted centroid (3,) mm of a triangle mesh."""
    weights = np.linalg.norm(triangle_vectors(nodes_3d, triangles), axis=1)
    centres = nodes_3d[triangles].mean(axis=1)
    return (weights[:, None] * centres).sum(axis=0) / weights.sum()


def top_normals(nodes_2d: np.ndarray, nodes_3d: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Unit normals (m, 3) of the 3-D triangles on the ply's top side.

    The flat pattern lies on the table seen from above, so the side facing up on the
    table (a triangle counter-clockwise in 2-D) is the side facing away from the tool
    once the ply is placed without being turned over. Degenerate triangles give 0.
    """
    vectors = triangle_vectors(nodes_3d, triangles)
    sign = np.sign(signed_areas_2d(nodes_2d, triangles))
    length = np.linalg.norm(vectors, axis=1)
    length[length == 0] = 1.0
    return vectors * (sign / length)[:, None]


def polyline_length_mm(points: np.ndarray, closed: bool = True) -> float:
    """Length of a polyline (n, d) in its units; closed adds the segment back to the first point."""
    path = np.vstack([points, points[:1]]) if closed else points
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def area_attribute_m2(value: float, area_m2: float) -> float:
    """An AREA attribute read as m² or mm², whichever is closer to the computed ``area_m2``."""
    candidates = np.array([value, value / 1e6])
    return float(candidates[np.argmin(np.abs(np.log(np.abs(candidates) + 1e-300) - np.log(area_m2)))])
