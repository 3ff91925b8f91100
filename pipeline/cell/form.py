"""One ply's flat pattern and where it goes: on the table and, through the mesh, on the placed mold.

Owns: :class:`PlyForm` (the flat pattern F of a ply — ``Mesh_2D``, its contour and minimum
rectangle — and its map into the part frame P and the cell frame C through the ``Mesh_2D`` →
``Mesh_3D`` map, with the map's Jacobian, the form's curvatures and the mold axis seen in the
flat pattern), a gripper's footprint on the flat pattern (:func:`footprint`) and the table
placement (:func:`table_placement`, :func:`table_fault`).
Hands on: flat and cell points (mm) to the grip candidates (``pipeline.cell.candidates``) and
the poses (``pipeline.cell.poses``); the ``TablePlacement`` to the assignment artifact.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
import shapely
from shapely.geometry import Polygon

from pipeline.artifacts import Ply, TablePlacement
from pipeline.cell.model import TableSpec
from pipeline.cell.mold import Mold
from pipeline.geometry.mapping import map_flat_to_form
from pipeline.geometry.pose import apply, rotation_2d, unit

JACOBIAN_STEP_MM = 10.0
"""Step (mm, flat) of the central differences of the flat → cell map."""


class PlyForm:
    """One ply's flat pattern and its map into the cell (through the placed mold).

    ``nodes_2d`` (n, 2), ``nodes_3d`` (n, 3, part frame), ``triangles`` (m, 3): the ply's mesh;
    ``polygon``: its flat contour (shapely, made valid); ``rect_center`` (2,), ``rect_long``,
    ``rect_short`` (mm) and the unit ``long_dir``/``short_dir`` (2,): its minimum rectangle.
    """

    def __init__(self, ply: Ply, mold: Mold):
        self.ply = ply
        self.mold = mold
        self.nodes_2d = np.asarray(ply.mesh.nodes_2d, dtype=float)
        self.nodes_3d = np.asarray(ply.mesh.nodes_3d, dtype=float)
        self.triangles = np.asarray(ply.mesh.triangles, dtype=int)
        polygon = Polygon(ply.contour_2d)
        self.polygon = polygon if polygon.is_valid else shapely.make_valid(polygon)
        shapely.prepare(self.polygon)
        rect = ply.min_rect_2d
        self.rect_center = np.asarray(rect.center, dtype=float)
        self.rect_long, self.rect_short = rect.size
        a = np.radians(rect.angle_deg)
        self.long_dir = np.array([np.cos(a), np.sin(a)])
        self.short_dir = np.array([-np.sin(a), np.cos(a)])
        self._mapped: dict[tuple, np.ndarray] = {}
        self.prefetch(self.rect_center)

    def to_part(self, points_2d: np.ndarray) -> np.ndarray:
        """Flat points (k, 2) → form points p_PQ (k, 3), part frame, mm (memoised; misses mapped in one call)."""
        points_2d = np.atleast_2d(np.asarray(points_2d, dtype=float))
        keys = [tuple(p) for p in points_2d]
        missing = list(dict.fromkeys(k for k in keys if k not in self._mapped))
        if missing:
            mapped = map_flat_to_form(self.nodes_2d, self.nodes_3d, self.triangles, np.array(missing))
            self._mapped.update(zip(missing, mapped))
        return np.array([self._mapped[k] for k in keys])

    def to_cell(self, points_2d: np.ndarray) -> np.ndarray:
        """Flat points (k, 2) → form points p_CQ (k, 3), cell frame, mm."""
        return apply(self.mold.X_CP, self.to_part(points_2d))

    @staticmethod
    def _probes(point_2d: np.ndarray) -> np.ndarray:
        h = JACOBIAN_STEP_MM
        return np.asarray(point_2d, dtype=float) + np.array([[h, 0], [-h, 0], [0, h], [0, -h]])

    def prefetch(self, points_2d) -> None:
        """Map ``points_2d`` (k, 2) and the probes of their Jacobians in one call."""
        points_2d = np.atleast_2d(np.asarray(points_2d, dtype=float))
        self.to_part(np.vstack([points_2d] + [self._probes(p) for p in points_2d]))

    def jacobian_C(self, point_2d: np.ndarray) -> np.ndarray:
        """(3, 2) derivative of the flat → cell map at ``point_2d`` (2,) (central differences)."""
        p_C = self.to_cell(self._probes(point_2d))
        h = JACOBIAN_STEP_MM
        return np.column_stack([(p_C[0] - p_C[1]) / (2 * h), (p_C[2] - p_C[3]) / (2 * h)])

    def mold_axis_2d(self) -> np.ndarray:
        """Unit flat direction (2,) that the form maps onto the mold axis (cylinder) / cell x (plane)."""
        J = self.jacobian_C(self.rect_center)
        axis_C = self.mold.surface_C.axis
        target = axis_C if axis_C is not None else np.array([1.0, 0.0, 0.0])
        u, *_ = np.linalg.lstsq(J, target, rcond=None)
        return unit(u)

    def curvatures(self, point_2d: np.ndarray, direction_2d: np.ndarray) -> tuple[float, float]:
        """Normal curvature (1/mm) of the form along and across a flat direction (2,) at a point (2,)."""
        surface_C = self.mold.surface_C
        if surface_C.kind == "plane":
            return 0.0, 0.0
        d_C = unit(self.jacobian_C(point_2d) @ direction_2d)
        cos2 = float(d_C @ surface_C.axis) ** 2
        return (1 - cos2) / surface_C.radius, cos2 / surface_C.radius

    def orientation_kept(self) -> bool:
        """True when the flat pattern seen from above maps onto the form seen from the plies' side."""
        J = self.jacobian_C(self.rect_center)
        normal_C = self.mold.normals(self.to_cell(self.rect_center[None, :]))[0]
        return float(np.cross(J[:, 0], J[:, 1]) @ normal_C) > 0


# --------------------------------------------------------------------------- footprints


def footprint(center: np.ndarray, along: np.ndarray, length: float, width: float) -> Polygon:
    """The gripper's footprint rectangle on the flat pattern: centred at ``center`` (2,), ``length``
    mm along the unit ``along`` (2,), ``width`` mm across; corners counter-clockwise."""
    across = np.array([-along[1], along[0]])
    signs = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)], dtype=float)
    offsets = signs[:, :1] * (0.5 * length) * along + signs[:, 1:] * (0.5 * width) * across  # (4, 2)
    return Polygon(np.asarray(center, dtype=float) + offsets)


# --------------------------------------------------------------------------- the table


def _table_box(table: TableSpec) -> tuple[np.ndarray, np.ndarray]:
    """The table top's lower and upper corners (2,) each, cell frame, mm."""
    return (np.asarray(table.center, dtype=float) - 0.5 * np.asarray(table.size, dtype=float),
            np.asarray(table.center, dtype=float) + 0.5 * np.asarray(table.size, dtype=float))


def table_placement(form: PlyForm, table: TableSpec, axis_2d: np.ndarray) -> TablePlacement:
    """The flat pattern on the table: ``axis_2d`` (2,) along cell +x, the min rectangle's centre on
    ``table.spot``; a pattern that would reach over the table's edge there but fits on the table is
    moved in, along x and y, just far enough to lie on it (a large ply on a spot off the table's
    centre). One that does not fit stays on the spot: `table_fault` says how large it is."""
    angle = -np.arctan2(axis_2d[1], axis_2d[0])
    xy = np.asarray(table.spot, dtype=float) - rotation_2d(angle) @ form.rect_center
    at_spot = TablePlacement(offset=[float(xy[0]), float(xy[1]), float(table.top_z)], angle_deg=float(np.degrees(angle)))
    laid = at_spot.laid_mm(form.ply.contour_2d)[:, :2]
    (lo, hi), low, high = _table_box(table), laid.min(axis=0), laid.max(axis=0)
    shift = np.where(high - low <= hi - lo, np.maximum(lo - low, 0.0) + np.minimum(hi - high, 0.0), 0.0)
    if not shift.any():
        return at_spot
    return TablePlacement(offset=[float(xy[0] + shift[0]), float(xy[1] + shift[1]), float(table.top_z)],
                          angle_deg=at_spot.angle_deg)


def table_fault(form: PlyForm, table: TableSpec, placement: TablePlacement) -> Optional[str]:
    """Why the flat pattern laid at ``placement`` does not fit on the table, or None."""
    laid = placement.laid_mm(form.ply.contour_2d)[:, :2]
    lo, hi = _table_box(table)
    if (laid.min(axis=0) < lo - 1e-6).any() or (laid.max(axis=0) > hi + 1e-6).any():
        size = laid.max(axis=0) - laid.min(axis=0)
        return (
            f"its flat pattern, laid with the mold axis along x, takes {size[0]:.0f} × {size[1]:.0f} mm: "
            f"more than the {table.size[0]:.0f} × {table.size[1]:.0f} mm table"
        )
    return None
