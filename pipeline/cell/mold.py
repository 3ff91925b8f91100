"""Where the mold (the tool surface of the plybook) goes in the cell, and its shape there.

Owns: :func:`place_mold` (the part pose X_CP of a cell's placement rule), :class:`Mold` (the
placed tool: its :class:`~pipeline.geometry.surface.Surface` in the cell frame, its extent and
its solid) and :func:`part_pose_mm` (X_CP from an assignment's ``part_pose``). Hands on: the
Mold to the assignment (``pipeline.cell.assign``), the motions (``pipeline.cell.motion``) and
the simulation; ``Mold.info()`` is the assignment's ``mold`` (``artifacts.MoldInfo``),
``Mold.from_info`` rebuilds it.

The plybook's tool surface (``PliesArtifact.tool_surface``, part frame P, mm) is
a plane or a circular cylinder. ``place_mold`` puts it into the cell frame C:

* ``placement: auto`` — a cylinder's axis (a plane's longest extent of the plies)
  along cell +x; the surface normal at the plies' centre (on the plies' side, so
  for a concave cylinder pointing at the axis above the surface) along cell +z;
  the centre of the plies' 3-D extent (bounding box in cell axes) at ``mold.center``.
* an explicit pose — X_CP as given.

The result, :class:`Mold`, describes the tool as the simulation builds it: the
surface in developable coordinates (s, t) — plane: in-plane lengths; cylinder:
arc length across and distance along the axis (``Surface``'s conventions) — over
the plies' extent widened by ``margin_mm``, and a solid of ``thickness_mm`` behind
it. All lengths mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from pipeline.artifacts import MoldInfo, PliesArtifact, Pose
from pipeline.cell.model import MoldSpec
from pipeline.geometry.pose import apply, pose, rpy_matrix
from pipeline.geometry.rectangle import min_area_rectangle
from pipeline.geometry.surface import Surface


def part_pose_mm(part_pose: Pose) -> np.ndarray:
    """X_CP (4, 4), mm: the part frame P in the cell C as an assignment records it (``part_pose``)."""
    return pose(part_pose.position, part_pose.rotation)


@dataclass(frozen=True)
class Mold:
    """The tool placed in the cell (mm).

    ``surface_C``: the tool surface in the cell frame (mm), ``Surface.from_tool(tool)``
    moved by ``X_CP`` (4, 4, mm: the part frame in the cell). ``s_range``/``t_range``:
    the surface's extent (plies + margin) in developable mm; ``thickness_mm``: the solid
    behind it. The read-only ``kind``, ``point_C``, ``first_C``, ``second_C``,
    ``normal_C``, ``axis_C``, ``radius_mm`` and ``concave`` are ``surface_C``'s fields
    under the names of the artifact's ``MoldInfo``.
    """

    surface_C: Surface
    X_CP: np.ndarray
    s_range: tuple[float, float]
    t_range: tuple[float, float]
    thickness_mm: float

    # ------------------------------------------------------------------ geometry

    def surface_points(self, st: np.ndarray) -> np.ndarray:
        """Points (k, 3) of the surface at developable coordinates ``st`` (k, 2): ``surface_C.points``."""
        return self.surface_C.points(st)

    def normals(self, points_C: np.ndarray) -> np.ndarray:
        """Unit normals (k, 3) of the surface nearest ``points_C`` (k, 3), toward the plies: ``surface_C.normals``."""
        return self.surface_C.normals(points_C)

    def solid_mesh(self, max_edge_mm: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
        """A closed triangle mesh of the tool: ``(vertices (n, 3) mm, faces (m, 3) int)``, outward-facing.

        The top is the surface over ``s_range × t_range``; the solid reaches
        ``thickness_mm`` behind it (away from the plies).
        """
        s0, s1 = self.s_range
        t0, t1 = self.t_range
        ns = 2 if self.surface_C.kind == "plane" else max(2, int(np.ceil((s1 - s0) / max_edge_mm)) + 1)
        nt = 2
        s, t = np.meshgrid(np.linspace(s0, s1, ns), np.linspace(t0, t1, nt), indexing="ij")
        st = np.column_stack([s.ravel(), t.ravel()])
        top = self.surface_C.points(st)
        bottom = self.surface_C.points(st, height=-self.thickness_mm)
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

    # ------------------------------------------------------------------ the artifact

    def info(self) -> dict:
        """The fields of ``artifacts.MoldInfo`` (cell frame, mm)."""
        vec = lambda v: None if v is None else [float(x) for x in v]  # noqa: E731
        surface = self.surface_C
        return {
            "kind": surface.kind,
            "point": vec(surface.origin),
            "first": vec(surface.first),
            "second": vec(surface.second),
            "normal": vec(surface.normal),
            "radius_mm": surface.radius,
            "concave": surface.concave,
            "s_range": list(self.s_range),
            "t_range": list(self.t_range),
            "thickness_mm": self.thickness_mm,
        }

    @classmethod
    def from_info(cls, info: MoldInfo, part_pose: Optional[Pose]) -> "Mold":
        """Rebuild from an assignment's ``mold`` and ``part_pose`` (X_CP; the identity when it has none)."""
        arr = lambda v: None if v is None else np.asarray(v, dtype=float)  # noqa: E731
        surface_C = Surface(info.kind, arr(info.point), arr(info.first), arr(info.second), arr(info.normal),
                            info.radius_mm, info.concave)
        X_CP = np.eye(4) if part_pose is None else part_pose_mm(part_pose)
        return cls(surface_C, X_CP, tuple(info.s_range), tuple(info.t_range), info.thickness_mm)


def _all_nodes(plies: PliesArtifact) -> np.ndarray:
    return np.concatenate([np.asarray(p.mesh.nodes_3d, dtype=float) for p in plies.plies])


def _auto_rotation(surface_P: Surface, st: np.ndarray) -> np.ndarray:
    """R_CP of the auto placement: x_C along the axis / longest extent, z_C along the plies' normal
    at the middle of their extent ``st`` (n, 2) on ``surface_P`` (part frame)."""
    if surface_P.kind == "cylinder":
        s_mid = 0.5 * (st[:, 0].min() + st[:, 0].max())
        normal = surface_P.normals_at(np.array([[s_mid, 0.0]]))[0]
        along = surface_P.axis
    else:
        normal = surface_P.normal
        angle = np.radians(min_area_rectangle(st).angle_deg)
        along = np.cos(angle) * surface_P.first + np.sin(angle) * surface_P.second
    along = along - (along @ normal) * normal
    along /= np.linalg.norm(along)
    B_P = np.column_stack([along, np.cross(normal, along), normal])
    return B_P.T


def place_mold(plies: PliesArtifact, spec: MoldSpec) -> Mold:
    """Place the plies' tool surface in the cell (see the module docstring)."""
    nodes_P = _all_nodes(plies)
    surface_P = Surface.from_tool(plies.tool_surface)
    st = surface_P.st(nodes_P)
    if spec.placement == "auto":
        R_CP = _auto_rotation(surface_P, st)
        extent = nodes_P @ R_CP.T
        middle = 0.5 * (extent.min(axis=0) + extent.max(axis=0))
        X_CP = pose(np.asarray(spec.center, dtype=float) - middle, R_CP)
    else:
        X_CP = pose(spec.placement.position, rpy_matrix(spec.placement.rpy_deg))
    surface_C = surface_P.transformed(X_CP)
    if surface_C.kind == "plane":  # the mold's edges along the cell's axes: no wider across the tracks than the plies
        surface_C = Surface.plane(surface_C.origin, surface_C.normal, first_hint=np.array([1.0, 0.0, 0.0]))
        st = surface_C.st(apply(X_CP, nodes_P))
    margin = spec.margin_mm
    s_range = (float(st[:, 0].min() - margin), float(st[:, 0].max() + margin))
    t_range = (float(st[:, 1].min() - margin), float(st[:, 1].max() + margin))
    return Mold(surface_C, X_CP, s_range, t_range, spec.thickness_mm)
