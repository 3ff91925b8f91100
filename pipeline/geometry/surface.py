"""The tool surface: one developable surface type for every stage.

:class:`Surface` is a plane or a circular cylinder (concave: the plies lie inside;
convex: outside), with its axis in any direction, in one frame and one length
unit. It owns the developable coordinates (s, t) — plane: in-plane lengths along
``first`` and ``second``; cylinder: arc length across (s, about the axis from the
reference line ``first``) and distance along the axis (t) — the points at given
(s, t) and height, the normals toward the plies, heights above the surface and
the change of frame and unit. Parse fits it (:func:`fit_tool_surface`), the cell
places it (``pipeline.cell.mold``), the physics collides with it
(``pipeline.physics.colliders``), the report draws it (:func:`unroll`).

Conventions (every user keeps them):
- ``first``: plane: the s direction; cylinder: the unit radial direction from the
  axis to the surface at s = 0.
- ``second``: the t direction; plane: ``normal × first``; cylinder: the axis.
- cylinder: s grows toward ``second × first`` (φ = s / radius about the axis).
- height > 0 is on the plies' side (``normals`` point there).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal, Optional

import numpy as np

from pipeline.geometry.fit import FLAT_SAG, canonical, fit_cylinder, fit_plane
from pipeline.geometry.pose import unit

MAX_FIT_POINTS = 20_000


@dataclass(frozen=True)
class Surface:
    """A plane or a circular cylinder in one frame (see the module docstring).

    ``origin`` (3,): plane: the point at s = t = 0; cylinder: the axis point at t = 0.
    ``first``, ``second`` (3,) unit; ``normal`` (3,): a plane's normal toward the
    plies (None for a cylinder); ``radius`` and ``concave``: a cylinder's (None for
    a plane). Lengths in the frame's unit (mm unless :meth:`scaled`).
    """

    kind: Literal["plane", "cylinder"]
    origin: np.ndarray
    first: np.ndarray
    second: np.ndarray
    normal: Optional[np.ndarray] = None
    radius: Optional[float] = None
    concave: Optional[bool] = None

    # ------------------------------------------------------------------ building

    @classmethod
    def plane(cls, point, normal, first_hint=None) -> "Surface":
        """A plane through ``point`` with ``normal`` toward the plies; s along ``first_hint``
        made orthogonal to the normal (default: the coordinate axis least along the normal)."""
        normal = unit(normal)
        hint = np.eye(3)[np.argmin(np.abs(normal))] if first_hint is None else np.asarray(first_hint, float)
        first = hint - (hint @ normal) * normal
        if np.linalg.norm(first) < 1e-9:
            first = np.eye(3)[np.argmin(np.abs(normal))] - normal * normal[np.argmin(np.abs(normal))]
        first = unit(first)
        return cls("plane", np.asarray(point, float), first, np.cross(normal, first), normal, None, None)

    @classmethod
    def cylinder(cls, axis_point, axis, radius: float, concave: bool, reference) -> "Surface":
        """A cylinder about the line (``axis_point``, ``axis``); s = 0 on the radial direction
        nearest ``reference`` (a point or direction off the axis, see :meth:`from_tool`)."""
        axis = unit(axis)
        radial = np.asarray(reference, float)
        radial = radial - (radial @ axis) * axis
        if np.linalg.norm(radial) < 1e-9:
            radial = np.cross(axis, np.eye(3)[np.argmin(np.abs(axis))])
        if not radius > 0:
            raise ValueError("a cylinder's radius must be positive")
        return cls("cylinder", np.asarray(axis_point, float), unit(radial), axis, None, float(radius), bool(concave))

    @classmethod
    def from_tool(cls, tool) -> "Surface":
        """The surface of an ``artifacts.ToolSurface`` (or a :class:`ToolSurfaceFit`), part frame, mm.

        Plane: s along x unless the normal is nearly x (then the axis least along it).
        Cylinder: s = 0 on the radial line through the centre of the plies' bounds."""
        point = np.asarray(tool.point, dtype=float)
        if tool.kind == "plane":
            normal = unit(tool.normal)
            hint = np.eye(3)[np.argmin(np.abs(normal))] if abs(normal[0]) > 0.9 else np.eye(3)[0]
            return cls.plane(point, normal, hint)
        centre = 0.5 * (np.asarray(tool.bounds_min, float) + np.asarray(tool.bounds_max, float))
        return cls.cylinder(point, tool.axis, float(tool.radius_mm), bool(tool.concave), centre - point)

    # ------------------------------------------------------------------ frames and units

    def transformed(self, X_AB: np.ndarray) -> "Surface":
        """This surface (given in frame B) measured in frame A; ``X_AB`` in the surface's unit."""
        R, p = np.asarray(X_AB, float)[:3, :3], np.asarray(X_AB, float)[:3, 3]
        return replace(self, origin=R @ self.origin + p, first=R @ self.first, second=R @ self.second,
                       normal=None if self.normal is None else R @ self.normal)

    def scaled(self, factor: float) -> "Surface":
        """The same surface in another length unit (``factor`` = 0.001 from mm to m)."""
        return replace(self, origin=self.origin * factor,
                       radius=None if self.radius is None else self.radius * factor)

    @property
    def across(self) -> np.ndarray:
        """Cylinder: the direction s grows at s = 0 (``second × first``); plane: ``second``'s partner, ``first``."""
        return np.cross(self.second, self.first) if self.kind == "cylinder" else self.first

    @property
    def axis(self) -> Optional[np.ndarray]:
        return self.second if self.kind == "cylinder" else None

    # ------------------------------------------------------------------ geometry

    def st(self, points: np.ndarray) -> np.ndarray:
        """Developable coordinates (n, 2) of ``points`` (n, 3). Lengths and areas on the surface
        are kept (exactly for points on it)."""
        offset = np.atleast_2d(np.asarray(points, dtype=float)) - self.origin
        if self.kind == "plane":
            return np.column_stack([offset @ self.first, offset @ self.second])
        theta = np.arctan2(offset @ self.across, offset @ self.first)
        return np.column_stack([self.radius * theta, offset @ self.second])

    def points(self, st: np.ndarray, height=0.0) -> np.ndarray:
        """Points (n, 3) at developable coordinates ``st`` (n, 2), ``height`` (scalar or (n,))
        off the surface toward the plies."""
        st = np.atleast_2d(np.asarray(st, dtype=float))
        s, t = st[:, :1], st[:, 1:2]
        h = np.broadcast_to(np.asarray(height, dtype=float), (len(st),))[:, None]
        if self.kind == "plane":
            return self.origin + s * self.first + t * self.second + h * self.normal
        phi = s / self.radius
        r = self.radius - h if self.concave else self.radius + h
        radial = np.cos(phi) * self.first + np.sin(phi) * self.across
        return self.origin + t * self.second + r * radial

    def normals(self, points: np.ndarray) -> np.ndarray:
        """Unit normals (n, 3) of the surface nearest ``points`` (n, 3), toward the plies."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        if self.kind == "plane":
            return np.repeat(self.normal[None, :], len(points), axis=0)
        offset = points - self.origin
        radial = offset - np.outer(offset @ self.second, self.second)
        radial /= np.maximum(np.linalg.norm(radial, axis=1), 1e-12)[:, None]
        return -radial if self.concave else radial

    def normals_at(self, st: np.ndarray) -> np.ndarray:
        """Unit normals (n, 3) at developable coordinates ``st`` (n, 2), toward the plies."""
        return self.normals(self.points(st))

    def heights(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (n,) of ``points`` from the (unbounded) surface, > 0 on the plies' side."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        offset = points - self.origin
        if self.kind == "plane":
            return offset @ self.normal
        radial = offset - np.outer(offset @ self.second, self.second)
        r = np.linalg.norm(radial, axis=1)
        return self.radius - r if self.concave else r - self.radius

    def slope_deg(self, st: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
        """The surface's inclination (n,) against the plane normal to ``up``, degrees, at ``st`` (n, 2)."""
        cosine = np.clip(self.normals_at(st) @ unit(up), -1.0, 1.0)
        return np.degrees(np.arccos(cosine))


# ---------------------------------------------------------------------- fitting


@dataclass(frozen=True)
class ToolSurfaceFit:
    kind: Literal["plane", "cylinder"]
    point: np.ndarray                 # plane: a point on it; cylinder: a point on the axis (3,)
    normal: Optional[np.ndarray]      # plane: unit normal toward the plies' side (3,)
    axis: Optional[np.ndarray]        # cylinder: unit axis (3,)
    radius_mm: Optional[float]
    concave: Optional[bool]           # cylinder: True when the plies lie on the inside
    bounds_min: np.ndarray            # (3,) of every node
    bounds_max: np.ndarray
    rms_error_mm: float


def fit_tool_surface(points: np.ndarray, up: np.ndarray, seed: int = 0) -> ToolSurfaceFit:
    """Fit a plane or (if the nodes are not flat) a cylinder through ``points`` (n, 3).

    ``up`` (n, 3) are the top-side unit normals at the points (see
    ``measure.top_normals``): they give the fit's own guess of the plies' side. Parse
    records the side that ``plybook.side`` decides from all of the plybook's evidence. A doubly curved
    set still gets its best cylinder; assignment refuses doubly curved plies one by one.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    sample = np.arange(len(points))
    if len(points) > MAX_FIT_POINTS:
        sample = np.random.default_rng(seed).choice(len(points), MAX_FIT_POINTS, replace=False)
    pts, ups = points[sample], up[sample]
    diagonal = float(np.linalg.norm(hi - lo))
    plane = fit_plane(pts)
    cylinder = None
    if np.abs(plane.residuals).max() > FLAT_SAG * diagonal:
        cylinder = fit_cylinder(pts, plane)
    if cylinder is None:
        normal = plane.normal if (ups @ plane.normal).sum() >= 0 else -plane.normal
        rms = float(np.sqrt(np.mean(plane.residuals ** 2)))
        return ToolSurfaceFit("plane", plane.point, normal, None, None, None, lo, hi, rms)
    offset = pts - cylinder.axis_point
    outward = offset - np.outer(offset @ cylinder.axis, cylinder.axis)
    outward /= np.linalg.norm(outward, axis=1)[:, None]
    concave = bool((ups * outward).sum() < 0)  # top normals point toward the axis
    rms = float(np.sqrt(np.mean(cylinder.residuals ** 2)))
    return ToolSurfaceFit("cylinder", cylinder.axis_point, None, cylinder.axis, cylinder.radius, concave, lo, hi, rms)


def unroll(points: np.ndarray, tool) -> np.ndarray:
    """Developable coordinates (n, 2) mm of ``points`` (n, 3) on ``tool`` (a ToolSurface or
    ToolSurfaceFit, part frame): ``Surface.from_tool(tool).st(points)``."""
    return Surface.from_tool(tool).st(points)


__all__ = ["Surface", "ToolSurfaceFit", "fit_tool_surface", "unroll", "canonical"]
