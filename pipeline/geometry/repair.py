"""Repair what is only numerical in a ply's meshes as exporters write them.

An exporter (CATIA among them) rounds coordinates to a few decimals and densifies
straight edges with nearly collinear points. That gives triangles of next to no area
whose orientation the written digits no longer decide, and sometimes two node IDs at
one point. Neither is a property of the ply: :func:`repair_mesh` removes them and
hands on consistent arrays (``MeshRepair``): nodes_2d (n, 2) and nodes_3d (n, 3) of
the same length and order, triangles (m, 3) 0-based into them, and what it did.

What it repairs, in this order:
1. duplicate nodes: two nodes at the same point of the flat pattern *and* of the form,
   within the rounding step of each (:func:`rounding_step`), are merged into the first
   of them and the triangles renumbered (nodes at one 3-D point but apart in 2-D are a
   seam of the flattening and stay);
2. triangles that name a node twice (after merging) or the same three nodes as an
   earlier triangle;
3. slivers (:func:`sliver_mask`): triangles that are, in Mesh_2D or in Mesh_3D, thinner
   than the coordinates can resolve;
4. nodes no remaining triangle uses (dropped from both node arrays).

Every tolerance is relative to the mesh itself (its triangles, its edges, the step its
coordinates were rounded to), never a fixed length: a plybook in metres, a part ten
times the size or a finer mesh is repaired alike, and a real triangle is never taken
for a sliver because the part is small. A triangle of real area that is turned over
(a fold of the flat pattern) is no sliver and stays: callers report it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from pipeline.geometry.measure import longest_edges, triangle_areas

SLIVER_AREA_SHARE = 1e-6
"""A triangle with less area than this share of the mesh's median triangle is a sliver."""
SLIVER_ASPECT = 1e-3
"""... as is one whose height (over its longest edge) is below this share of that edge ..."""
SLIVER_STEPS = 2.0
"""... or below this many rounding steps: rounding every coordinate to a step q moves a
corner's distance to the opposite edge by up to √2·q, so a triangle of zero height can
come out of the rounding with any orientation up to that height."""
MERGE_EDGE_SHARE = 1e-2
"""Nodes are merged only within the rounding step and never further apart than this
share of the mesh's median edge (a coarse rounding cannot merge real neighbours)."""
FLOOR_SHARE = 1e-9
"""Unrounded coordinates (no decimal step found): tolerances of this share of the mesh's extent."""
MAX_DECIMALS = 9


def rounding_step(values: np.ndarray) -> float:
    """The decimal step ``values`` (any shape) were rounded to: the largest 10^-d (d = 0 … 9)
    of which every value is a multiple, or 0.0 when none is (written at full precision)."""
    values = np.asarray(values, dtype=float).ravel()
    if values.size == 0:
        return 0.0
    for d in range(MAX_DECIMALS + 1):
        scaled = values * 10.0 ** d
        if np.all(np.abs(scaled - np.round(scaled)) <= 1e-3 * np.maximum(1.0, 1e-12 * np.abs(scaled))):
            return 10.0 ** -d
    return 0.0


def _resolution(nodes: np.ndarray) -> float:
    """The smallest length the coordinates of ``nodes`` (n, d) resolve: their rounding step,
    or a tiny share of their extent when they are unrounded."""
    extent = float(np.linalg.norm(np.ptp(nodes, axis=0))) if len(nodes) else 0.0
    return max(rounding_step(nodes), FLOOR_SHARE * extent)


def sliver_mask(nodes: np.ndarray, triangles: np.ndarray, step: float | None = None) -> np.ndarray:
    """Which triangles (m,) bool over ``nodes`` (n, 2) or (n, 3) are slivers.

    A sliver has (a) area below ``SLIVER_AREA_SHARE`` of the median triangle's, or (b) a
    height over its longest edge below ``SLIVER_ASPECT`` of that edge, or (c) below
    ``SLIVER_STEPS`` × ``step`` (the coordinates' resolution; default :func:`rounding_step`).
    """
    triangles = np.asarray(triangles, dtype=int)
    if len(triangles) == 0:
        return np.zeros(0, dtype=bool)
    step = _resolution(nodes) if step is None else step
    area = triangle_areas(nodes, triangles)
    longest = longest_edges(nodes, triangles)
    height = 2.0 * area / np.maximum(longest, 1e-300)
    tiny = area < SLIVER_AREA_SHARE * float(np.median(area))
    return tiny | (height < SLIVER_ASPECT * longest) | (height < SLIVER_STEPS * step) | (longest == 0)


@dataclass(frozen=True)
class MeshRepair:
    """A repaired mesh and what was done to it (counts of the original's items)."""

    nodes_2d: np.ndarray          # (n, 2)
    nodes_3d: np.ndarray          # (n, 3)
    triangles: np.ndarray         # (m, 3) int, 0-based
    slivers: int                  # sliver and degenerate triangles dropped
    duplicate_triangles: int      # triangles naming the same nodes as an earlier one, dropped
    merged_nodes: int             # nodes merged into a duplicate
    unused_nodes: int             # nodes no remaining triangle used, dropped

    @property
    def changed(self) -> bool:
        return bool(self.slivers or self.duplicate_triangles or self.merged_nodes or self.unused_nodes)

    def summary(self) -> str:
        """What was done, e.g. ``16 sliver triangles dropped, 2 duplicate nodes merged``."""
        parts = []
        for count, what in ((self.slivers, "sliver triangle{s} dropped"),
                            (self.duplicate_triangles, "duplicate triangle{s} dropped"),
                            (self.merged_nodes, "duplicate node{s} merged"),
                            (self.unused_nodes, "unused node{s} dropped")):
            if count:
                parts.append(f"{count} " + what.format(s="" if count == 1 else "s"))
        return ", ".join(parts) or "nothing to repair"


def _merge_groups(nodes_2d: np.ndarray, nodes_3d: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """For each node (n,), the first node at the same 2-D and 3-D point (itself when none)."""
    n = len(nodes_2d)
    if n < 2:
        return np.arange(n)
    scaled = []
    for nodes in (nodes_2d, nodes_3d):
        edges = np.linalg.norm(nodes[triangles] - np.roll(nodes[triangles], 1, axis=1), axis=2).ravel()
        median_edge = float(np.median(edges)) if edges.size else 0.0
        tolerance = _resolution(nodes)
        if median_edge > 0:
            tolerance = min(tolerance, MERGE_EDGE_SHARE * median_edge)
        if not tolerance > 0:           # every node at one point: nothing to tell apart
            return np.arange(n)
        scaled.append(nodes / tolerance)
    pairs = cKDTree(np.hstack(scaled)).query_pairs(r=1.0 + 1e-6, p=np.inf, output_type="ndarray")
    if len(pairs) == 0:
        return np.arange(n)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    first = np.full(label.max() + 1, n)
    np.minimum.at(first, label, np.arange(n))
    return first[label]


def repair_mesh(nodes_2d: np.ndarray, nodes_3d: np.ndarray, triangles: np.ndarray) -> MeshRepair:
    """Repair a ply's Mesh_2D/Mesh_3D pair (see the module docstring).

    ``nodes_2d`` (n, 2) and ``nodes_3d`` (n, 3) share their order (the node IDs);
    ``triangles`` (m, 3) are 0-based. The result may hold no triangle at all (every one a
    sliver): the caller decides what that means.
    """
    nodes_2d = np.asarray(nodes_2d, dtype=float)
    nodes_3d = np.asarray(nodes_3d, dtype=float)
    triangles = np.asarray(triangles, dtype=int).reshape(-1, 3)
    n = len(nodes_2d)

    target = _merge_groups(nodes_2d, nodes_3d, triangles)
    merged = int((target != np.arange(n)).sum())
    triangles = target[triangles]

    repeated = (triangles[:, 0] == triangles[:, 1]) | (triangles[:, 1] == triangles[:, 2]) \
        | (triangles[:, 0] == triangles[:, 2])
    keep = ~repeated
    _, first = np.unique(np.sort(triangles, axis=1), axis=0, return_index=True)
    unique = np.zeros(len(triangles), dtype=bool)
    unique[first] = True
    duplicates = int((keep & ~unique).sum())
    keep &= unique

    thin = np.zeros(len(triangles), dtype=bool)
    if keep.any():
        kept = triangles[keep]
        thin[keep] = sliver_mask(nodes_2d, kept) | sliver_mask(nodes_3d, kept)
    slivers = int(repeated.sum() + thin.sum())
    triangles = triangles[keep & ~thin]

    used = np.zeros(n, dtype=bool)
    used[triangles.ravel()] = True
    survivors = target == np.arange(n)
    unused = int((survivors & ~used).sum())
    index = np.full(n, -1)
    index[used] = np.arange(int(used.sum()))
    return MeshRepair(nodes_2d[used], nodes_3d[used], index[triangles], slivers, duplicates, merged, unused)


__all__ = ["MeshRepair", "repair_mesh", "rounding_step", "sliver_mask"]
