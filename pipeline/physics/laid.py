"""How a laid ply came to lie: the figures a process engineer checks, from the cloth's arrays.

Pure numpy, no pybullet. Inputs are a cloth's rest mesh (``uv_mm`` (p, 2), ``triangles``
(t, 3)), particle positions (p, 3) in metres (the goal, where the plybook puts each
particle, and the settled cloth), and the form as a ``geometry.surface.Surface`` in metres.
`PlyState.outcome` (``pipeline.physics.plies``) hands these figures on:

- :func:`nodes_at`: the settled position of every ``Mesh_2D``/``Mesh_3D`` node (the contract's
  ``settled_nodes_3d``), located in the cloth's rest mesh;
- :func:`folds`: triangles of real area that lie turned over against their goal;
- :func:`fibre_deviation_deg`: the angle, in the form's tangent plane, between where the
  plybook's map and the settled cloth carry the fibre direction;
- :func:`slide_mm`: how far the ply moved along the form after its last release;
- :func:`left_form`: whether the ply lies away from the form (fell off, lies on the floor);
- :func:`stack_below_mm`: how thick the plies laid before a ply lie under each of its nodes.
"""

from __future__ import annotations

import numpy as np
import shapely

from pipeline.geometry.mapping import locate
from pipeline.geometry.surface import Surface

REAL_AREA_SHARE = 0.05
"""A triangle counts for folds when its rest area is at least this share of the mean."""


def nodes_at(uv_mm: np.ndarray, triangles: np.ndarray, x: np.ndarray, nodes_2d_mm: np.ndarray) -> np.ndarray:
    """Positions (n, 3) of the flat-pattern nodes ``nodes_2d_mm`` (n, 2) on the cloth ``x`` (p, 3)."""
    tri, weights = locate(uv_mm, triangles, nodes_2d_mm, clamp_outside=True)
    return np.einsum("nc,ncd->nd", weights, np.asarray(x, float)[np.asarray(triangles)[tri]])


def _normals(x: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    a, b, c = (x[triangles[:, k]] for k in range(3))
    return np.cross(b - a, c - a)


def folds(uv_mm: np.ndarray, triangles: np.ndarray, x_goal: np.ndarray, x_settled: np.ndarray) -> int:
    """How many triangles of real rest area face the other way than at their goal (a fold)."""
    uv = np.asarray(uv_mm, float)
    e1, e2 = uv[triangles[:, 1]] - uv[triangles[:, 0]], uv[triangles[:, 2]] - uv[triangles[:, 0]]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    real = area >= REAL_AREA_SHARE * area.mean()
    turned = (_normals(x_goal, triangles) * _normals(x_settled, triangles)).sum(axis=1) < 0
    return int((turned & real).sum())


def _carried(uv_mm: np.ndarray, triangles: np.ndarray, x: np.ndarray, direction_F: np.ndarray) -> np.ndarray:
    """Per triangle, the 3-D image (t, 3) of the flat direction ``direction_F`` (2,) under the
    linear map of that triangle from the rest mesh to ``x``."""
    uv = np.asarray(uv_mm, float) / 1000.0
    du1, du2 = uv[triangles[:, 1]] - uv[triangles[:, 0]], uv[triangles[:, 2]] - uv[triangles[:, 0]]
    dx1, dx2 = x[triangles[:, 1]] - x[triangles[:, 0]], x[triangles[:, 2]] - x[triangles[:, 0]]
    det = du1[:, 0] * du2[:, 1] - du1[:, 1] * du2[:, 0]
    det = np.where(np.abs(det) < 1e-300, 1e-300, det)
    # coefficients (a, b) with a·du1 + b·du2 = direction_F, per triangle
    a = (direction_F[0] * du2[:, 1] - direction_F[1] * du2[:, 0]) / det
    b = (du1[:, 0] * direction_F[1] - du1[:, 1] * direction_F[0]) / det
    return a[:, None] * dx1 + b[:, None] * dx2


def fibre_deviation_deg(uv_mm: np.ndarray, triangles: np.ndarray, x_goal: np.ndarray, x_settled: np.ndarray,
                        direction_deg: float, form_m: Surface) -> tuple[float, float]:
    """(mean, max) angle in degrees between the fibre direction as the plybook lays it (the goal)
    and as the cloth lies, both in the form's tangent plane, over the triangles of real area.

    The fibre is taken at ``direction_deg`` from the flat frame's x axis; a rotation of the laid
    ply shows in full whatever that frame, a shear according to the direction."""
    uv = np.asarray(uv_mm, float)
    e1, e2 = uv[triangles[:, 1]] - uv[triangles[:, 0]], uv[triangles[:, 2]] - uv[triangles[:, 0]]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    real = area >= REAL_AREA_SHARE * area.mean()
    angle = np.radians(direction_deg)
    d_F = np.array([np.cos(angle), np.sin(angle)])
    centres = x_goal[triangles].mean(axis=1)
    n = form_m.normals(centres)
    goal, laid = (_carried(uv_mm, triangles, x, d_F) for x in (x_goal, x_settled))
    goal -= (goal * n).sum(axis=1)[:, None] * n
    laid -= (laid * n).sum(axis=1)[:, None] * n
    cosine = (goal * laid).sum(axis=1) / np.maximum(np.linalg.norm(goal, axis=1) * np.linalg.norm(laid, axis=1), 1e-300)
    deviation = np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))[real]
    if not len(deviation):
        return 0.0, 0.0
    return float(deviation.mean()), float(deviation.max())


def slide_mm(x_released: np.ndarray, x_settled: np.ndarray, form_m: Surface) -> float:
    """The median movement (mm) along the form of the particles between the last release and the
    settled state: a ply sliding down a wall moves as a whole, a flap falling onto the form does not
    count (its motion is along the normal)."""
    moved = np.asarray(x_settled, float) - np.asarray(x_released, float)
    n = form_m.normals(x_settled)
    tangential = moved - (moved * n).sum(axis=1)[:, None] * n
    return float(np.median(np.linalg.norm(tangential, axis=1)) * 1000.0)


def wrinkle_mm(settled_m: np.ndarray, goal_m: np.ndarray, form_m: Surface) -> float:
    """The largest bulge off the form (mm): how much higher above the form (along its normal,
    towards the plies) a settled ``Mesh_3D`` node lies than its place there, over the nodes (n, 3),
    m; 0 when none lies higher. A ply laid on others rises by their thickness, a wrinkle or a
    fold by far more."""
    rise = form_m.heights(settled_m) - form_m.heights(goal_m)
    return float(max(0.0, rise.max()) * 1000.0) if len(rise) else 0.0


def left_form(x: np.ndarray, form_m: Surface, lost_mm: float) -> bool:
    """True when most of the ply lies further than ``lost_mm`` from the form (fell off it)."""
    return bool(np.median(np.abs(form_m.heights(x))) * 1000.0 > lost_mm)


def stack_below_mm(nodes_st: np.ndarray, below) -> np.ndarray:
    """The laminate under each node (n,) mm: over the plies laid before (``below``: each its outline
    on the form in the developable coordinates (a shapely polygon, mm) and its thickness, mm), the
    thickness of those whose outline holds the node's ``nodes_st`` (n, 2)."""
    nodes_st = np.asarray(nodes_st, dtype=float)
    height = np.zeros(len(nodes_st))
    for outline, thickness_mm in below:
        height += thickness_mm * shapely.contains_xy(outline, nodes_st[:, 0], nodes_st[:, 1])
    return height
