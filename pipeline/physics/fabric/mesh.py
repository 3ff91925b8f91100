"""The cloth's particle mesh: the ply's flat pattern remeshed to a regular grid, and its topology.

Owns the flat side of a `Cloth` (all in the ply's 2-D frame F): `remesh` (a grid of the
requested resolution clipped to the outline, plus points sampled along the outline, Delaunay
triangulated), the winding (`orient_ccw`), the stretch edges and bending stencils
(`edges_and_stencils`) and which edges run along the yarns (`structural_edges`). Hands these
arrays to `pipeline.physics.fabric.cloth` and `pipeline.physics.fabric.bending`. numpy, scipy
and shapely only.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import shapely
from scipy.spatial import Delaunay, cKDTree

from pipeline.geometry.pose import rotation_2d

YARN_ANGLE_DEG = 20.0
"""An edge (or a bending hinge) within this angle of a grid axis runs along the yarns."""


def _outline(nodes_2d: np.ndarray, triangles: np.ndarray):
    polys = shapely.polygons(nodes_2d[triangles])
    polys = polys[shapely.area(polys) > 0]
    if polys.size == 0:
        raise ValueError("the flat mesh has no triangle of positive area")
    return shapely.union_all(polys).buffer(0)


def _rings(geom):
    parts = getattr(geom, "geoms", [geom])
    for part in parts:
        yield part.exterior
        yield from part.interiors


def signed_areas(uv: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Signed areas (t,) of triangles ``tris`` (t, 3) over flat points ``uv`` (p, 2), in uv's unit²:
    positive where a triangle runs counter-clockwise."""
    p = uv[tris]
    return 0.5 * ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                  - (p[:, 2, 0] - p[:, 0, 0]) * (p[:, 1, 1] - p[:, 0, 1]))


def triangle_areas(uv: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Unsigned areas (t,) of triangles ``tris`` (t, 3) over flat points ``uv`` (p, 2), in uv's unit²."""
    return np.abs(signed_areas(uv, tris))


def remesh(nodes_2d_mm: np.ndarray, triangles: np.ndarray, resolution_mm: float,
           grid_angle_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Remesh a flat mesh to ~``resolution_mm``: ``(uv (p, 2) mm, triangles (t, 3))``.

    A grid of spacing h (axes at ``grid_angle_deg``, centred on the outline's extent)
    inside the outline shrunk by 0.35 h, plus the outline's corners (turning by more
    than 20°) and even points at most h apart between them, Delaunay-triangulated;
    triangles whose centroid falls outside the outline, and slivers, are dropped; a corner left on
    one triangle is mended (`_without_ears`). The last few meshes are kept (the assignment
    rehearses each ply's layouts on the same cloth); each call gets arrays of its own.
    """
    nodes = np.ascontiguousarray(np.asarray(nodes_2d_mm, dtype=float)[:, :2])
    tris = np.ascontiguousarray(np.asarray(triangles, dtype=np.int64))
    h = float(resolution_mm)
    if not h > 0:
        raise ValueError("resolution_mm must be positive")
    uv, tri = _remeshed(nodes.tobytes(), len(nodes), tris.tobytes(), h, float(grid_angle_deg))
    return uv.copy(), tri.copy()


def clear_remesh_cache() -> None:
    """Forget the meshes `remesh` keeps (a benchmark's repeats start as a new process does)."""
    _remeshed.cache_clear()


@functools.lru_cache(maxsize=32)
def _remeshed(nodes: bytes, n_nodes: int, tris: bytes, h: float,
              grid_angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """`remesh` of the flat mesh given by its arrays' bytes (cached)."""
    nodes = np.frombuffer(nodes, dtype=float).reshape(n_nodes, 2)
    tris = np.frombuffer(tris, dtype=np.int64).reshape(-1, 3)
    outline = _outline(nodes, tris)
    R = rotation_2d(math.radians(grid_angle_deg))
    # grid in the rotated frame, covering the outline
    local = nodes @ R
    lo, hi = local.min(axis=0), local.max(axis=0)
    gu, gv = (lo[k] + 0.5 * ((hi[k] - lo[k]) % h) + h * np.arange(int((hi[k] - lo[k]) // h) + 1) for k in (0, 1))
    GU, GV = np.meshgrid(gu, gv, indexing="ij")
    grid = np.column_stack([GU.ravel(), GV.ravel()]) @ R.T
    inner = outline.buffer(-0.35 * h)
    grid = grid[shapely.contains_xy(inner, grid[:, 0], grid[:, 1])] if not inner.is_empty else grid[:0]
    boundary = [_sample_ring(np.asarray(ring.coords)[:-1], h, R, (gu, gv)) for ring in _rings(outline)]
    pts = np.vstack([grid] + boundary)
    # merge near-duplicates, keeping outline points over grid points
    keep = np.ones(len(pts), bool)
    for i, j in sorted(cKDTree(pts).query_pairs(0.25 * h)):   # i < j; grid points come first
        if keep[i] and keep[j]:
            keep[i if i < len(grid) else j] = False
    pts = pts[keep]
    tri = Delaunay(pts).simplices
    cent = pts[tri].mean(axis=1)
    inside = shapely.contains_xy(outline.buffer(1e-6 * h), cent[:, 0], cent[:, 1])
    tri = tri[inside]
    tri = tri[triangle_areas(pts, tri) > 0.02 * h * h]
    pts, tri = _without_ears(pts, tri, 0.02 * h * h)
    used = np.unique(tri)
    index = -np.ones(len(pts), np.int64)
    index[used] = np.arange(used.size)
    return pts[used], index[tri]


def _without_ears(pts: np.ndarray, tri: np.ndarray, least_area: float) -> tuple[np.ndarray, np.ndarray]:
    """(points, triangles): ``pts`` (p, 2) and ``tri`` (t, 3) with no ear left that can be mended.

    An ear, an outline corner on one triangle, hangs on the rest of the cloth by that triangle's
    far side alone: it turns about that side as a rigid flap, which one bending stencil resists,
    and a right-angle corner beyond a gripper turned over onto the ply's underside as its ply was
    laid (80 mm off its place, on 4 of 8 plies that failed on generated parts). Mended, the corner
    lies on two triangles and on a vertex off that side, and bends as the rest of the cloth does:
    the far side flipped to the diagonal from the corner to the vertex beyond it, or, where that
    quadrilateral is not convex or the corner's sides run on along the outline (an acute corner),
    the two triangles replaced by a fan of four round a point added at their vertices' mean. A
    mend that would leave a triangle under ``least_area`` or turned over is not made."""
    pts, tri = np.asarray(pts, float), tri.copy()
    for _ in range(len(tri)):
        counts = np.bincount(tri.ravel(), minlength=len(pts))
        for t in np.flatnonzero(np.isin(tri, np.flatnonzero(counts == 1)).any(axis=1)):
            c = next(v for v in tri[t] if counts[v] == 1)
            a, b = (v for v in tri[t] if v != c)
            across = np.flatnonzero((tri == a).any(axis=1) & (tri == b).any(axis=1) & (np.arange(len(tri)) != t))
            if len(across) != 1:
                continue
            u = across[0]
            d = next(v for v in tri[u] if v not in (a, b))
            flipped = np.array([[c, a, d], [c, d, b]])
            convex = shapely.crosses(shapely.LineString(pts[[c, d]]), shapely.LineString(pts[[a, b]]))
            if convex and (triangle_areas(pts, flipped) > least_area).all():
                tri[t], tri[u] = flipped
                break
            e = len(pts)
            centre = pts[[c, a, d, b]].mean(axis=0)
            fan = np.array([[e, c, a], [e, a, d], [e, d, b], [e, b, c]])
            grown = np.vstack([pts, centre])
            areas = signed_areas(grown, fan)
            if abs(np.sign(areas).sum()) == 4 and (np.abs(areas) > least_area).all():
                pts = grown
                tri[t], tri[u] = fan[:2]
                tri = np.vstack([tri, fan[2:]])
                break
        else:
            return pts, tri
    return pts, tri


def _sample_ring(coords: np.ndarray, h: float, R: np.ndarray, grid_lines) -> np.ndarray:
    """Points along a closed ring (k, 2): its corners (turning > 20°) and, between them, even
    steps of at most h; a straight side along a grid axis is cut where the grid lines
    (``grid_lines`` = (u values, v values) in the grid frame, rotation ``R``) cross it, so the
    triangles along it stay regular."""
    prev, nxt = np.roll(coords, 1, axis=0), np.roll(coords, -1, axis=0)
    a, b = coords - prev, nxt - coords
    cosang = np.einsum("ij,ij->i", a, b) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-12)
    corners = np.flatnonzero(cosang < math.cos(math.radians(20)))
    if corners.size == 0:
        corners = np.array([0])
    out = []
    for k, start in enumerate(corners):
        stop = corners[(k + 1) % len(corners)]
        idx = np.arange(start, stop + (len(coords) if stop <= start else 0) + 1) % len(coords)
        piece = coords[idx]
        local = piece @ R                                    # grid frame
        chord = local[-1] - local[0]
        length = float(np.linalg.norm(chord))
        samples = None
        if length > 0:
            rel = local - local[0]
            off_line = np.abs(chord[0] * rel[:, 1] - chord[1] * rel[:, 0]) / length
            for axis in (0, 1):
                if off_line.max() < 1e-3 * h and abs(chord[1 - axis]) < math.sin(math.radians(1)) * length:
                    lo_, hi_ = sorted((local[0, axis], local[-1, axis]))
                    cuts = grid_lines[axis][(grid_lines[axis] > lo_ + 0.3 * h) & (grid_lines[axis] < hi_ - 0.3 * h)]
                    frac = np.sort((cuts - local[0, axis]) / chord[axis])
                    gaps = np.diff(np.concatenate([[0.0], frac, [1.0]])) * length
                    if gaps.size and gaps.max() <= 1.5 * h:
                        samples = np.vstack([piece[0], piece[0] + frac[:, None] * (piece[-1] - piece[0])])
        if samples is None:
            line = shapely.LineString(piece)
            n = max(1, int(math.ceil(line.length / h - 1e-9)))
            samples = np.array([line.interpolate(d).coords[0] for d in np.linspace(0, line.length, n, endpoint=False)])
        out.append(samples)
    return np.vstack(out)


def orient_ccw(uv: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """``tris`` (t, 3) with every triangle counter-clockwise over ``uv`` (p, 2) (a copy)."""
    tris = tris.copy()
    flip = signed_areas(uv, tris) < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    return tris


def edges_and_stencils(tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique edges (e, 2) and bending stencils (b, 4) = (x0, x1, x2, x3) over interior edges
    (x0, x1) with x2, x3 the vertices opposite it."""
    half = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    opp = np.concatenate([tris[:, 2], tris[:, 0], tris[:, 1]])
    key = np.sort(half, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, opp = key[order], opp[order]
    first = np.ones(len(key), bool)
    first[1:] = np.any(key[1:] != key[:-1], axis=1)
    edges = key[first]
    # interior edges: two consecutive equal keys
    same = np.flatnonzero(~first)
    stencils = np.column_stack([key[same, 0], key[same, 1], opp[same - 1], opp[same]])
    return edges, stencils


def structural_edges(uv_m: np.ndarray, edges: np.ndarray, rest_m: np.ndarray, grid_angle_rad: float) -> np.ndarray:
    """(e,) bool: the edges within `YARN_ANGLE_DEG` of either grid axis (the yarns); the others
    are shear edges. ``uv_m`` (p, 2), ``edges`` (e, 2), ``rest_m`` (e,) their lengths."""
    d = uv_m[edges[:, 1]] - uv_m[edges[:, 0]]
    axis_u = np.array([math.cos(grid_angle_rad), math.sin(grid_angle_rad)])
    cos_u = np.abs(d @ axis_u) / rest_m
    cos_v = np.abs(d @ np.array([-axis_u[1], axis_u[0]])) / rest_m
    return np.maximum(cos_u, cos_v) > math.cos(math.radians(YARN_ANGLE_DEG))
