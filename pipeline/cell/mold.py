"""Where the mold (the tool surface of the plybook) goes in the cell, and its shape there.

The plybook's tool surface (``PliesArtifact.tool_surface``, part frame P, mm) is
a plane or a circular cylinder. ``place_mold`` puts it into the cell frame C:

* ``placement: auto`` — a cylinder's axis (a plane's longest extent of the plies)
  along cell +x; the surface normal at the plies' centre (on the plies' side, so
  for a concave cylinder pointing at the axis above the surface) along cell +z;
  the centre of the plies' 3-D extent (bounding box in cell axes) at ``mold.center``.
* an explicit pose — X_CP as given.

The result, :class:`Mold`, describes the tool as the simulation builds it: the
surface in developable coordinates (s, t) — plane: in-plane lengths; cylinder:
arc length across and distance along the axis — over the plies' extent widened by
``margin_mm``, and a solid of ``thickness_mm`` behind it. All lengths mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np

from pipeline.artifacts import PliesArtifact
from pipeline.cell.model import MoldSpec
from pipeline.geometry.rectangle import min_area_rectangle
from pipeline.geometry.surface import Surface


def rpy_matrix(rpy_deg) -> np.ndarray:
    """Rotation (3, 3) of roll-pitch-yaw angles in degrees (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    roll, pitch, yaw = np.radians(rpy_deg)
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


@dataclass(frozen=True)
class Mold:
    """The tool surface in the cell frame (mm).

    ``point_C``: plane: a point of it; cylinder: a point of the axis. ``first_C``:
    plane: the s direction; cylinder: the radial direction (axis → surface) at s = 0.
    ``second_C``: the t direction (plane: ``normal × first``; cylinder: the axis).
    ``normal_C``: plane normal toward the plies (None for a cylinder; see :meth:`normals`).
    ``s_range``/``t_range``: the surface's extent (plies + margin) in developable mm.
    """

    kind: Literal["plane", "cylinder"]
    X_CP: np.ndarray
    point_C: np.ndarray
    first_C: np.ndarray
    second_C: np.ndarray
    normal_C: Optional[np.ndarray]
    radius_mm: Optional[float]
    concave: Optional[bool]
    s_range: tuple[float, float]
    t_range: tuple[float, float]
    thickness_mm: float

    @property
    def axis_C(self) -> Optional[np.ndarray]:
        return self.second_C if self.kind == "cylinder" else None

    def surface_points(self, st: np.ndarray) -> np.ndarray:
        """Points (k, 3) of the surface at developable coordinates ``st`` (k, 2)."""
        st = np.atleast_2d(np.asarray(st, dtype=float))
        s, t = st[:, :1], st[:, 1:]
        if self.kind == "plane":
            return self.point_C + s * self.first_C + t * self.second_C
        phi = s / self.radius_mm
        across = np.cross(self.second_C, self.first_C)
        return self.point_C + t * self.second_C + self.radius_mm * (np.cos(phi) * self.first_C + np.sin(phi) * across)

    def normals(self, points_C: np.ndarray) -> np.ndarray:
        """Unit normals (k, 3) of the surface nearest ``points_C`` (k, 3), pointing to the plies' side."""
        points_C = np.atleast_2d(np.asarray(points_C, dtype=float))
        if self.kind == "plane":
            return np.repeat(self.normal_C[None, :], len(points_C), axis=0)
        offset = points_C - self.point_C
        radial = offset - np.outer(offset @ self.second_C, self.second_C)
        radial /= np.linalg.norm(radial, axis=1)[:, None]
        return -radial if self.concave else radial

    def solid_mesh(self, max_edge_mm: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
        """A closed triangle mesh of the tool: ``(vertices (n, 3) mm, faces (m, 3) int)``, outward-facing.

        The top is the surface over ``s_range × t_range``; the solid reaches
        ``thickness_mm`` behind it (away from the plies).
        """
        s0, s1 = self.s_range
        t0, t1 = self.t_range
        ns = 2 if self.kind == "plane" else max(2, int(np.ceil((s1 - s0) / max_edge_mm)) + 1)
        nt = 2
        s, t = np.meshgrid(np.linspace(s0, s1, ns), np.linspace(t0, t1, nt), indexing="ij")
        top = self.surface_points(np.column_stack([s.ravel(), t.ravel()]))
        bottom = top - self.thickness_mm * self.normals(top)
        vertices = np.vstack([top, bottom])
        n = ns * nt

        def vid(i, j, layer):
            return layer * n + i * nt + j

        faces = []
        for i in range(ns - 1):
            for j in range(nt - 1):
                a, b, c, d = vid(i, j, 0), vid(i + 1, j, 0), vid(i + 1, j + 1, 0), vid(i, j + 1, 0)
                faces += [[a, b, c], [a, c, d]]
                a, b, c, d = (x + n for x in (a, b, c, d))
                faces += [[a, c, b], [a, d, c]]
        # side walls along the boundary loop of the (i, j) grid
        loop = [(i, 0) for i in range(ns)] + [(ns - 1, j) for j in range(1, nt)]
        loop += [(i, nt - 1) for i in range(ns - 2, -1, -1)] + [(0, j) for j in range(nt - 2, 0, -1)]
        for k in range(len(loop)):
            (i0, j0), (i1, j1) = loop[k], loop[(k + 1) % len(loop)]
            a, b = vid(i0, j0, 0), vid(i1, j1, 0)
            faces += [[a, b + n, b], [a, a + n, b + n]]
        faces = np.asarray(faces, dtype=int)
        # orient outward: the top faces must point along the plies' normal
        tri = vertices[faces[0]]
        if np.cross(tri[1] - tri[0], tri[2] - tri[0]) @ self.normals(tri[:1])[0] < 0:
            faces = faces[:, ::-1]
        return vertices, faces

    def info(self) -> dict:
        """The fields of ``artifacts.MoldInfo`` (cell frame, mm)."""
        vec = lambda v: None if v is None else [float(x) for x in v]  # noqa: E731
        return {
            "kind": self.kind,
            "point": vec(self.point_C),
            "first": vec(self.first_C),
            "second": vec(self.second_C),
            "normal": vec(self.normal_C),
            "radius_mm": self.radius_mm,
            "concave": self.concave,
            "s_range": list(self.s_range),
            "t_range": list(self.t_range),
            "thickness_mm": self.thickness_mm,
        }

    @classmethod
    def from_info(cls, info, X_CP: np.ndarray) -> "Mold":
        """Rebuild from an ``artifacts.MoldInfo`` and the artifact's ``part_pose`` (4×4, mm)."""
        arr = lambda v: None if v is None else np.asarray(v, dtype=float)  # noqa: E731
        return cls(
            kind=info.kind,
            X_CP=np.asarray(X_CP, dtype=float),
            point_C=arr(info.point),
            first_C=arr(info.first),
            second_C=arr(info.second),
            normal_C=arr(info.normal),
            radius_mm=info.radius_mm,
            concave=info.concave,
            s_range=tuple(info.s_range),
            t_range=tuple(info.t_range),
            thickness_mm=info.thickness_mm,
        )


def _all_nodes(plies: PliesArtifact) -> np.ndarray:
    return np.concatenate([np.asarray(p.mesh.nodes_3d, dtype=float) for p in plies.plies])


def _auto_rotation(tool, st: np.ndarray, first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """R_CP of the auto placement: x_C along the axis / longest extent, z_C along the plies' normal."""
    if tool.kind == "cylinder":
        s_mid = 0.5 * (st[:, 0].min() + st[:, 0].max())
        phi = s_mid / tool.radius_mm
        radial = np.cos(phi) * first + np.sin(phi) * np.cross(second, first)
        normal = -radial if tool.concave else radial
        along = second
    else:
        normal = np.asarray(tool.normal, dtype=float)
        rect = min_area_rectangle(st)
        angle = np.radians(rect.angle_deg)
        along = np.cos(angle) * first + np.sin(angle) * second
    along = along - (along @ normal) * normal
    along /= np.linalg.norm(along)
    B_P = np.column_stack([along, np.cross(normal, along), normal])
    return B_P.T


def place_mold(plies: PliesArtifact, spec: MoldSpec) -> Mold:
    """Place the plies' tool surface in the cell (see the module docstring)."""
    tool = plies.tool_surface
    nodes_P = _all_nodes(plies)
    surface_P = Surface.from_tool(tool)
    first_P, second_P = surface_P.first, surface_P.second
    st = surface_P.st(nodes_P)
    if spec.placement == "auto":
        R_CP = _auto_rotation(tool, st, first_P, second_P)
        extent = nodes_P @ R_CP.T
        middle = 0.5 * (extent.min(axis=0) + extent.max(axis=0))
        p_CP = np.asarray(spec.center, dtype=float) - middle
    else:
        R_CP = rpy_matrix(spec.placement.rpy_deg)
        p_CP = np.asarray(spec.placement.position, dtype=float)
    X_CP = np.eye(4)
    X_CP[:3, :3], X_CP[:3, 3] = R_CP, p_CP
    margin = spec.margin_mm
    s_range = (float(st[:, 0].min() - margin), float(st[:, 0].max() + margin))
    t_range = (float(st[:, 1].min() - margin), float(st[:, 1].max() + margin))
    normal_C = None if tool.normal is None or tool.kind != "plane" else R_CP @ np.asarray(tool.normal, dtype=float)
    return Mold(
        kind=tool.kind,
        X_CP=X_CP,
        point_C=R_CP @ np.asarray(tool.point, dtype=float) + p_CP,
        first_C=R_CP @ first_P,
        second_C=R_CP @ second_P,
        normal_C=normal_C,
        radius_mm=None if tool.kind == "plane" else float(tool.radius_mm),
        concave=None if tool.kind == "plane" else bool(tool.concave),
        s_range=s_range,
        t_range=t_range,
        thickness_mm=spec.thickness_mm,
    )
