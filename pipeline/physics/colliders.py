"""Static colliders for the particle fabric (`pipeline.physics.fabric.Cloth`).

Owns the contact side of the cloth: a patch of a tool surface and the plies already laid on it.
The geometry — developable coordinates (s, t), normals, heights — is the project's one
`pipeline.geometry.surface.Surface` (here in metres, world frame W); a collider adds the patch
(``s_range_m × t_range_m``), how deep behind the surface it still acts (``depth_m``) and the
packed parameters its numba projection (`project_point`) reads. Pure numpy and numba, no
pybullet.

Every collider answers one question, `project(x, thickness_m)`: given particle
positions ``x`` (p, 3) of a sheet of thickness ``thickness_m`` whose particles
sit on its mid-surface, push every particle that lies on the solid side of the
surface (or closer to it than ``thickness_m / 2``) back to ``thickness_m / 2``
in front of it, and return ``(x_corrected (p, 3), n (p, 3))`` with ``n`` the
unit outward surface normal for the particles corrected, zero elsewhere.
So a ply resting on a collider has its particles ``thickness/2`` above the
surface. A particle deeper than ``depth_m`` (default 0.02 m) behind the surface
(it came from the other side or went around an edge) is left alone. Friction is
not a collider's business: the cloth applies Coulomb friction from the
correction and normal. The cloth does the same projection inside its numba loop
from `kernel_args()`, and skips a collider whose `aabb()` it cannot reach in a step;
`distance(x)` measures.

Colliders (`Collider`):
- `SurfaceCollider`: a patch of a plane or a cylinder (concave: the plies lie inside;
  convex: outside), any orientation.
- `PlaneBox`: a horizontal box top (the pick table), a `SurfaceCollider` on a plane.
- `LaidStack`: the plies already laid on a base `SurfaceCollider`; it raises the base by
  the local sum of laid thicknesses, so it *replaces* the base in the list of
  colliders passed to `Cloth.step`.
"""

from __future__ import annotations

import math
from typing import Sequence, Union

import numba
import numpy as np
import shapely

from pipeline.geometry.surface import Surface

__all__ = ["Collider", "SurfaceCollider", "PlaneBox", "LaidStack", "collider_list"]

PLANE, CYLINDER = 0, 1
_NO_RASTER = np.zeros((1, 1))


@numba.njit(cache=True, inline="always")
def project_point(x0, x1, x2, kind, P, raster, r_s0, r_t0, r_cell, offset):
    """One point: (correction distance along n (0 if no contact), nx, ny, nz).

    kind PLANE: P = origin(3) normal(3) first(3) second(3) s0 s1 t0 t1 depth hmax;
    kind CYLINDER: P = axis point(3) axis(3) first(3) across(3) R concave s0 s1 t0 t1 depth hmax
    (the `Surface` conventions: s = R φ about the axis from ``first`` toward ``across`` =
    axis × first, t along the axis); ``hmax`` is the raster's largest height. ``raster``
    (ns, nt): extra height over the surface per cell of the developable coordinates
    (origin r_s0, r_t0, cell r_cell; r_cell = 0: none); ``offset``: distance to keep in
    front of the surface.
    """
    dx = x0 - P[0]; dy = x1 - P[1]; dz = x2 - P[2]
    if kind == PLANE:
        nx = P[3]; ny = P[4]; nz = P[5]
        phi = dx * nx + dy * ny + dz * nz
        depth = P[16]
        if phi >= offset + P[17] or phi <= -depth:
            return 0.0, 0.0, 0.0, 0.0
        s = dx * P[6] + dy * P[7] + dz * P[8]
        t = dx * P[9] + dy * P[10] + dz * P[11]
        if s < P[12] or s > P[13] or t < P[14] or t > P[15]:
            return 0.0, 0.0, 0.0, 0.0
    else:
        t = dx * P[3] + dy * P[4] + dz * P[5]
        rx = dx - t * P[3]; ry = dy - t * P[4]; rz = dz - t * P[5]
        r = math.sqrt(rx * rx + ry * ry + rz * rz)
        R = P[12]
        phi = R - r if P[13] > 0.5 else r - R
        depth = P[18]
        if phi >= offset + P[19] or phi <= -depth or r < 1e-9 or t < P[16] or t > P[17]:
            return 0.0, 0.0, 0.0, 0.0
        sign = -1.0 if P[13] > 0.5 else 1.0
        nx = sign * rx / r; ny = sign * ry / r; nz = sign * rz / r
        s = R * math.atan2(rx * P[9] + ry * P[10] + rz * P[11], rx * P[6] + ry * P[7] + rz * P[8])
        if s < P[14] or s > P[15]:
            return 0.0, 0.0, 0.0, 0.0
    off = offset
    if r_cell > 0.0:
        i_s = int(math.floor((s - r_s0) / r_cell))
        i_t = int(math.floor((t - r_t0) / r_cell))
        if i_s >= 0 and i_s < raster.shape[0] and i_t >= 0 and i_t < raster.shape[1]:
            off += raster[i_s, i_t]
    if phi < off:
        return off - phi, nx, ny, nz
    return 0.0, 0.0, 0.0, 0.0


@numba.njit(cache=True)
def project_kernel(x, kind, P, raster, r_s0, r_t0, r_cell, offset, out_x, out_n):
    """`project_point` over (p, 3) ``x`` with per-point ``offset`` (p,) into ``out_x``, ``out_n``."""
    for i in range(x.shape[0]):
        corr, nx, ny, nz = project_point(x[i, 0], x[i, 1], x[i, 2], kind, P, raster, r_s0, r_t0, r_cell, offset[i])
        out_x[i, 0] = x[i, 0] + corr * nx
        out_x[i, 1] = x[i, 1] + corr * ny
        out_x[i, 2] = x[i, 2] + corr * nz
        out_n[i, 0] = nx; out_n[i, 1] = ny; out_n[i, 2] = nz


def _with_hmax(params: np.ndarray, raster: np.ndarray) -> np.ndarray:
    out = params.copy()
    out[-1] = float(raster.max())
    return out


def _packed(surface: Surface, s_range, t_range, depth_m: float) -> np.ndarray:
    """`project_point`'s parameter vector of a patch of ``surface`` (hmax 0)."""
    if surface.kind == "plane":
        frame = [surface.origin, surface.normal, surface.first, surface.second]
        shape = []
    else:
        frame = [surface.origin, surface.second, surface.first, surface.across]
        shape = [surface.radius, 1.0 if surface.concave else 0.0]
    return np.concatenate(frame + [shape, s_range, t_range, [depth_m, 0.0]]).astype(float)


class SurfaceCollider:
    """The patch ``s_range_m × t_range_m`` (developable coordinates, metres) of ``surface_m`` (a
    `Surface` in metres, world frame): the fabric rests on its plies' side, up to ``depth_m``
    behind it."""

    def __init__(self, surface_m: Surface, s_range_m, t_range_m, depth_m: float = 0.02):
        self.surface = surface_m
        self.s_range_m = (float(s_range_m[0]), float(s_range_m[1]))
        self.t_range_m = (float(t_range_m[0]), float(t_range_m[1]))
        self.depth_m = float(depth_m)
        self.kind = PLANE if surface_m.kind == "plane" else CYLINDER
        self.params = _packed(surface_m, self.s_range_m, self.t_range_m, self.depth_m)
        self._aabb = None

    def project_offset(self, x: np.ndarray, offset_m, raster=None) -> tuple[np.ndarray, np.ndarray]:
        """Keep each particle ``offset_m`` (scalar or (p,)) in front of the surface (plus the
        raster height (array, s0, t0, cell) where given)."""
        x = np.ascontiguousarray(x, dtype=float)
        offset = np.ascontiguousarray(np.broadcast_to(np.asarray(offset_m, dtype=float), (len(x),)))
        out, normals = np.empty_like(x), np.empty_like(x)
        grid, s0, t0, cell = raster if raster is not None else (_NO_RASTER, 0.0, 0.0, 0.0)
        project_kernel(x, self.kind, _with_hmax(self.params, grid), grid, s0, t0, cell, offset, out, normals)
        return out, normals

    def project(self, x: np.ndarray, thickness_m: float) -> tuple[np.ndarray, np.ndarray]:
        return self.project_offset(x, 0.5 * thickness_m)

    def kernel_args(self):
        """(kind, params, raster, s0, t0, cell) for `project_point` (the cloth's numba contact)."""
        return self.kind, self.params, _NO_RASTER, 0.0, 0.0, 0.0

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo (3,), hi (3,)) world box around every point this collider can act on (the
        surface patch, ``depth_m`` behind it and 0.1 m in front)."""
        if self._aabb is None:
            (s0, s1), (t0, t1) = self.s_range_m, self.t_range_m
            arcs = 32 if self.kind == CYLINDER else 1             # straight lines: their ends bound them
            S, T = np.meshgrid(np.linspace(s0, s1, arcs + 1), [t0, t1], indexing="ij")
            st = np.column_stack([S.ravel(), T.ravel()])
            pts = np.concatenate([self.surface.points(st, h) for h in (-self.depth_m, 0.1)])
            R = self.surface.radius
            sag = 0.0 if self.kind == PLANE else R * (1 - math.cos(0.5 * (s1 - s0) / arcs / R))
            self._aabb = (pts.min(axis=0) - sag - 1e-6, pts.max(axis=0) + sag + 1e-6)
        return self._aabb

    def centre(self) -> np.ndarray:
        """(3,) the surface point at the middle of the patch."""
        (s0, s1), (t0, t1) = self.s_range_m, self.t_range_m
        return self.surface.points([[0.5 * (s0 + s1), 0.5 * (t0 + t1)]])[0]

    def distance(self, x: np.ndarray) -> np.ndarray:
        """(p,) signed distance of each point in front of the (unbounded) surface, metres."""
        return self.surface.heights(x)


def mold_collider(mold) -> SurfaceCollider:
    """The fabric collider of a placed mold's surface (a `pipeline.cell.mold.Mold`; metres), over the
    same (s, t) extent as its solid."""
    return SurfaceCollider(mold.surface_C.scaled(0.001), np.asarray(mold.s_range, float) / 1000.0,
                           np.asarray(mold.t_range, float) / 1000.0)


class PlaneBox(SurfaceCollider):
    """The top of a horizontal box (the pick table): z ≥ ``top_z_m`` over the x/y extents
    (s along x, t along y from the centre)."""

    def __init__(self, center_xy_m, size_xy_m, top_z_m: float, depth_m: float = 0.02):
        cx, cy = (float(c) for c in center_xy_m)
        sx, sy = (float(s) for s in size_xy_m)
        top = Surface.plane((cx, cy, float(top_z_m)), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0))
        super().__init__(top, (-sx / 2, sx / 2), (-sy / 2, sy / 2), depth_m)


class LaidStack:
    """The plies already laid on ``base``: the surface raised by the local sum of their thicknesses.

    Coverage is kept on a raster in the base's developable coordinates (s, t), cells of
    ``cell_m``; `add_ply` rasterises a laid ply's triangles (shapely) and adds its
    thickness where they cover. Pass the stack *instead of* its base to
    `Cloth.step`. ``thickness_m``: default thickness of a laid ply.
    """

    def __init__(self, base: SurfaceCollider, thickness_m: float, cell_m: float = 0.01):
        self.base = base
        self.thickness_m = float(thickness_m)
        self.cell_m = float(cell_m)
        (s0, s1), (t0, t1) = base.s_range_m, base.t_range_m
        self._origin = np.array([s0, t0])
        self._shape = (max(1, int(np.ceil((s1 - s0) / self.cell_m))), max(1, int(np.ceil((t1 - t0) / self.cell_m))))
        self.height_m = np.zeros(self._shape)          # (ns, nt) laid thickness per cell
        self.plies = 0

    def _cells(self, s, t):
        i_s = np.floor((s - self._origin[0]) / self.cell_m).astype(np.int64)
        i_t = np.floor((t - self._origin[1]) / self.cell_m).astype(np.int64)
        ok = (i_s >= 0) & (i_s < self._shape[0]) & (i_t >= 0) & (i_t < self._shape[1])
        return i_s, i_t, ok

    def add_ply(self, x_final: np.ndarray, triangles: np.ndarray, thickness_m: float | None = None) -> None:
        """Freeze a settled ply: ``x_final`` (p, 3) particle positions, ``triangles`` (t, 3)."""
        st = self.base.surface.st(x_final)
        tris = shapely.polygons(st[np.asarray(triangles)])
        cover = shapely.union_all(tris[shapely.area(tris) > 0]).buffer(0)
        if cover.is_empty:
            return
        smin, tmin, smax, tmax = cover.bounds
        is0, it0, _ = self._cells(np.array([smin]), np.array([tmin]))
        is1, it1, _ = self._cells(np.array([smax]), np.array([tmax]))
        i_s = np.arange(max(is0[0], 0), min(is1[0], self._shape[0] - 1) + 1)
        i_t = np.arange(max(it0[0], 0), min(it1[0], self._shape[1] - 1) + 1)
        if i_s.size == 0 or i_t.size == 0:
            return
        gs, gt = np.meshgrid(self._origin[0] + (i_s + 0.5) * self.cell_m,
                             self._origin[1] + (i_t + 0.5) * self.cell_m, indexing="ij")
        inside = shapely.contains_xy(cover, gs, gt)
        self.height_m[np.ix_(i_s, i_t)] += inside * (self.thickness_m if thickness_m is None else float(thickness_m))
        self.plies += 1

    def laid_height_m(self, x: np.ndarray) -> np.ndarray:
        """(p,) thickness already laid under each point (0 off the raster)."""
        st = self.base.surface.st(x)
        i_s, i_t, ok = self._cells(st[:, 0], st[:, 1])
        h = np.zeros(len(st))
        h[ok] = self.height_m[i_s[ok], i_t[ok]]
        return h

    def project(self, x: np.ndarray, thickness_m: float) -> tuple[np.ndarray, np.ndarray]:
        return self.base.project_offset(x, 0.5 * thickness_m, self._raster())

    def _raster(self):
        return self.height_m, float(self._origin[0]), float(self._origin[1]), self.cell_m

    def kernel_args(self):
        return (self.base.kind, _with_hmax(self.base.params, self.height_m)) + self._raster()

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.base.aabb()
        grow = float(self.height_m.max())
        return lo - grow, hi + grow

    def distance(self, x: np.ndarray) -> np.ndarray:
        """(p,) signed distance in front of the stack's top."""
        return self.base.distance(x) - self.laid_height_m(x)


Collider = Union[SurfaceCollider, LaidStack]
"""What `Cloth.step` collides with: the built-in colliders above (its numba loop projects onto them)."""


def collider_list(colliders: Sequence[Collider] | Collider | None) -> list[Collider]:
    """``colliders`` as a list; anything but a `SurfaceCollider` or a `LaidStack` is a TypeError."""
    if colliders is None:
        return []
    found = [colliders] if isinstance(colliders, (SurfaceCollider, LaidStack)) else list(colliders)
    for collider in found:
        if not isinstance(collider, (SurfaceCollider, LaidStack)):
            raise TypeError(f"{type(collider).__name__} is not a collider of pipeline.physics.colliders "
                            "(SurfaceCollider, PlaneBox, LaidStack): the cloth projects only onto those")
    return found
