"""Gripper options for every ply: single robots and two-robot teams, their poses and reachability.

For each ply (``assign``):

1. Refuse what no gripper can do: a doubly curved ply; a flat pattern that is
   mirrored with respect to the form (laid on the table by a rotation, its tool
   side would face the gripper); a pattern larger than the table.
2. Lay it on the table: the flat direction that becomes the mold axis (cell +x in
   the form, mapped through the mesh Jacobian) along cell +x, the minimum
   rectangle's centre on ``table.spot`` — so a ply travels from table to mold by
   the carriages' translation, without turning, and a team's rims stay on their
   robots' sides.
3. Options (rules in ``grippers.py``). Single robot: one option per robot with a
   mounted gripper that takes the ply, the gripper along the minimum rectangle's
   long side — offered first only to the robots whose rail is on the ply's side of the
   mold's centre line (``robots_by_side``), to the others only when none of those takes
   or reaches it (a robot laying a ply on the far side reaches into the other's
   workspace). Team: only when no single robot takes it (or none that does reaches
   it), for every pair of robots: one gripper on each of the two rectangle sides
   nearest to parallel with the mold axis (the long sides when both are within 10°
   of 45°), each along the ply's own rim on that side (``rim_line``: a trapezoid's
   slanted rim, not the rectangle's side, so no corner is left beyond the bar), its
   centre line ``rim_inset`` × span (at least half a gripper width) in from the rim;
   each robot takes the rim nearer its rail.
4. Every grip on material: the footprint's centre is moved over the flat pattern
   (shapely) to where it holds the most material, nearest the nominal position
   among equals; at least ``min_coverage`` of the footprint between the first and
   last point along it where it meets the ply must lie on the ply (snake segments
   beyond those points are switched off), else the option is refused.
5. Poses: ``pick_tcp`` on the table, ``drop_tcp`` in the form through the
   Mesh_2D → Mesh_3D map (``geometry.mapping``), both on the fabric's top face; TCP z
   into the material (against the surface normal), x along the gripper (the drop
   axis = the flat axis through the map's Jacobian). Each must be reached, together
   with its approach pose ``approach_mm`` back along the normal, by
   ``RobotKinematics.ik``; an option that does not reach is dropped with the reason
   (the bar is symmetric, so the grip turned by 180° about z is tried too).

A ply left with no option gets ``infeasible_reason``; when a gripper of the
library that the cell does not mount could take it, the reason says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Optional

import numpy as np
import shapely
from shapely.geometry import Polygon

from pipeline.artifacts import Grip, MaterialProps, Option, PliesArtifact, Ply, PlyAssignment, Pose, TablePlacement
from pipeline.cell import grippers as rules
from pipeline.cell.model import Cell, GripperSpec
from pipeline.cell.mold import Mold, place_mold
from pipeline.cell.robot import RobotKinematics
from pipeline.geometry.mapping import map_flat_to_form
from pipeline.progress import ProgressFn, progress_or_silent

JACOBIAN_STEP_MM = 10.0
ALONG_SAMPLES = 9
ACROSS_SAMPLES = 5
NEAR_45_DEG = 10.0


@dataclass
class Assignment:
    """The outcome for a whole plybook: the placed mold and one PlyAssignment per ply."""

    mold: Mold
    robots: list[str]
    plies: list[PlyAssignment]

    @property
    def infeasible(self) -> list[PlyAssignment]:
        return [p for p in self.plies if p.infeasible_reason is not None]


def rot2(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def tcp_rotation(x_axis: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """R_CT (3, 3): z against ``normal`` (into the material), x along ``x_axis`` made orthogonal to it."""
    z = -unit(normal)
    x = unit(x_axis - (x_axis @ z) * z)
    return np.column_stack([x, np.cross(z, x), z])


def pose_m(position_mm: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """4×4 pose in metres for RobotKinematics."""
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = rotation, np.asarray(position_mm) / 1000.0
    return X


class PlyForm:
    """One ply's flat pattern and its map into the cell (through the placed mold)."""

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
        """Flat points (k, 2) → form points (k, 3), part frame, mm (memoised; misses mapped in one call)."""
        points_2d = np.atleast_2d(np.asarray(points_2d, dtype=float))
        keys = [tuple(p) for p in points_2d]
        missing = list(dict.fromkeys(k for k in keys if k not in self._mapped))
        if missing:
            mapped = map_flat_to_form(self.nodes_2d, self.nodes_3d, self.triangles, np.array(missing))
            self._mapped.update(zip(missing, mapped))
        return np.array([self._mapped[k] for k in keys])

    def to_cell(self, points_2d: np.ndarray) -> np.ndarray:
        """Flat points (k, 2) → form points (k, 3), cell frame, mm."""
        X = self.mold.X_CP
        return self.to_part(points_2d) @ X[:3, :3].T + X[:3, 3]

    @staticmethod
    def _probes(point_2d: np.ndarray) -> np.ndarray:
        h = JACOBIAN_STEP_MM
        return np.asarray(point_2d, dtype=float) + np.array([[h, 0], [-h, 0], [0, h], [0, -h]])

    def prefetch(self, points_2d) -> None:
        """Map ``points_2d`` (k, 2) and the probes of their Jacobians in one call."""
        points_2d = np.atleast_2d(np.asarray(points_2d, dtype=float))
        self.to_part(np.vstack([points_2d] + [self._probes(p) for p in points_2d]))

    def jacobian_C(self, point_2d: np.ndarray) -> np.ndarray:
        """(3, 2) derivative of the flat → cell map at ``point_2d`` (central differences)."""
        p = self.to_cell(self._probes(point_2d))
        h = JACOBIAN_STEP_MM
        return np.column_stack([(p[0] - p[1]) / (2 * h), (p[2] - p[3]) / (2 * h)])

    def mold_axis_2d(self) -> np.ndarray:
        """Unit flat direction (2,) that the form maps onto the mold axis (cylinder) / cell x (plane)."""
        J = self.jacobian_C(self.rect_center)
        target = self.mold.axis_C if self.mold.kind == "cylinder" else np.array([1.0, 0.0, 0.0])
        u, *_ = np.linalg.lstsq(J, target, rcond=None)
        return unit(u)

    def curvatures(self, point_2d: np.ndarray, direction_2d: np.ndarray) -> tuple[float, float]:
        """Normal curvature (1/mm) of the form along and across a flat direction at a point."""
        if self.mold.kind == "plane":
            return 0.0, 0.0
        d = unit(self.jacobian_C(point_2d) @ direction_2d)
        cos2 = float(d @ self.mold.axis_C) ** 2
        return (1 - cos2) / self.mold.radius_mm, cos2 / self.mold.radius_mm

    def orientation_kept(self) -> bool:
        """True when the flat pattern seen from above maps onto the form seen from the plies' side."""
        J = self.jacobian_C(self.rect_center)
        normal = self.mold.normals(self.to_cell(self.rect_center[None, :]))[0]
        return float(np.cross(J[:, 0], J[:, 1]) @ normal) > 0


# --------------------------------------------------------------------------- grips on material


def footprint_corners(centres: np.ndarray, along: np.ndarray, length: float, width: float) -> np.ndarray:
    """Corners (k, 4, 2), counter-clockwise, of gripper footprints centred at ``centres`` (k, 2)."""
    across = np.array([-along[1], along[0]])
    signs = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)], dtype=float)
    offsets = signs[:, :1] * (0.5 * length) * along + signs[:, 1:] * (0.5 * width) * across  # (4, 2)
    return np.atleast_2d(centres)[:, None, :] + offsets[None, :, :]


def footprint(center: np.ndarray, along: np.ndarray, length: float, width: float) -> Polygon:
    """The gripper's footprint rectangle on the flat pattern."""
    return Polygon(footprint_corners(center, along, length, width)[0])


def place_on_material(
    form: PlyForm,
    nominal: np.ndarray,
    along: np.ndarray,
    gripper: GripperSpec,
    extent_along: float,
    across_offsets: np.ndarray,
) -> tuple[np.ndarray, float]:
    """Best gripper centre (2,) near ``nominal`` and its coverage (see the module docstring, step 4).

    Candidates: ``ALONG_SAMPLES`` shifts over ±``extent_along``/2 times ``across_offsets``.
    Held = footprint ∩ ply; coverage = held / the footprint's part between the first and the
    last point along it where it meets the ply (segments beyond those are off). The candidate
    holding the most material (to 1 %) wins; among those, the one nearest ``nominal``.
    """
    across = np.array([-along[1], along[0]])
    M = np.vstack([along, across])  # flat → (a, c): along, across the gripper
    da, dc = np.meshgrid(np.linspace(-0.5 * extent_along, 0.5 * extent_along, ALONG_SAMPLES), across_offsets, indexing="ij")
    da, dc = da.ravel(), dc.ravel()
    a0, c0 = M @ nominal
    a, c = a0 + da, c0 + dc
    polygon = shapely.transform(form.polygon, lambda xy: xy @ M.T)
    hl, hw = 0.5 * gripper.length_mm, 0.5 * gripper.width_mm
    on_ply = shapely.intersection(shapely.box(a - hl, c - hw, a + hl, c + hw), polygon)
    held = shapely.area(on_ply)
    bounds = shapely.bounds(on_ply)  # NaN when the footprint misses the ply
    active = 2 * hw * np.nan_to_num(bounds[:, 2] - bounds[:, 0])
    coverage = np.where(active > 0, held / np.maximum(active, 1e-12), 0.0)
    step = 0.01 * max(float(held.max()), 1e-12)
    order = np.lexsort((np.abs(da), np.abs(dc), -np.round(held / step)))
    best = order[0]
    centre = nominal + da[best] * along + dc[best] * across
    return centre, float(coverage[best])


# --------------------------------------------------------------------------- candidates


@dataclass
class Candidate:
    """An option before poses: robots with their grippers, grip centres and axes (flat)."""

    robots: list[str]
    grippers: list[GripperSpec]
    centres: list[np.ndarray]
    axes: list[np.ndarray]
    spacing_mm: Optional[float] = None


def _single_fault(form: PlyForm, g: GripperSpec, material: MaterialProps, mass_kg: float, cell: Cell) -> Optional[str]:
    spec = cell.spec.assign
    kappa = form.curvatures(form.rect_center, form.long_dir)
    return (
        rules.material_fault(g, material)
        or rules.size_fault(g, form.rect_long, form.rect_short, material, spec)
        or rules.weight_fault([g], mass_kg, spec)
        or rules.curvature_fault(g, *kappa, form.rect_long, spec)
    )


def team_rims(form: PlyForm, axis_2d: np.ndarray) -> tuple[np.ndarray, float, float]:
    """(rim direction (2,), length along it, span across it) of the rectangle sides a team holds."""
    angle = np.degrees(np.arccos(min(1.0, abs(float(form.long_dir @ axis_2d)))))
    if angle <= 45.0 + NEAR_45_DEG:
        return form.long_dir, form.rect_long, form.rect_short
    return form.short_dir, form.rect_short, form.rect_long


def _team_fault(form: PlyForm, g: GripperSpec, material: MaterialProps, cell: Cell, axis_2d: np.ndarray) -> Optional[str]:
    spec = cell.spec.assign
    direction, length, _ = team_rims(form, axis_2d)
    kappa = form.curvatures(form.rect_center, direction)
    return (
        rules.material_fault(g, material)
        or rules.size_fault(g, length, None, material, spec)
        or rules.curvature_fault(g, *kappa, length, spec)
    )


COVERAGE_TOLERANCE = 1e-6


def _coverage_fault(g: GripperSpec, coverage: float, cell: Cell) -> Optional[str]:
    need = cell.spec.assign.min_coverage
    if coverage < need - COVERAGE_TOLERANCE:
        return f"no place for {g.name} on material: at best {coverage:.0%} of its footprint on the ply (needs {need:.0%})"
    return None


def _single_candidate(form: PlyForm, robot: str, g: GripperSpec, cell: Cell) -> Candidate | str:
    """The gripper along the min rectangle's long side, moved across within the rectangle onto material."""
    slack = max(0.0, 0.5 * (form.rect_short - g.width_mm))
    across = np.linspace(-slack, slack, ACROSS_SAMPLES) if slack > 0 else np.zeros(1)
    centre, coverage = place_on_material(form, form.rect_center, form.long_dir, g, form.rect_long, across)
    return _coverage_fault(g, coverage, cell) or Candidate([robot], [g], [centre], [form.long_dir.copy()])


def _rail_distance(kin: RobotKinematics, p_C: np.ndarray) -> float:
    origin, direction = kin.X_CR[:3, 3] * 1000.0, kin.X_CR[:3, 0]
    offset = p_C - origin
    return float(np.linalg.norm(offset - (offset @ direction) * direction))


RIM_BAND = 0.2
RIM_EDGE_DEG = 15.0
RIM_TILT_DEG = 20.0


def rim_line(form: PlyForm, direction: np.ndarray, sign: float, span: float, edge: float,
             bar_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """(bar direction (2,), nominal bar centre (2,)) for the rim on side ``sign`` of the min rectangle.

    A ply whose rim is not parallel to its rectangle's side (a trapezoid, a kite) would leave its
    corners beyond a bar laid along the side: unheld flaps longer than the fabric carries (see
    ``grippers.size_fault``). So the bar follows the ply's own rim: the straight line fitted
    (principal axis) to the contour within ``RIM_BAND`` × span of the side, counting only contour
    pieces within ``RIM_EDGE_DEG`` of the side's direction; used when it leans at most
    ``RIM_TILT_DEG`` from the side and a bar of ``bar_mm`` along it stays within the rim band
    (its ends lean off the side by at most ``RIM_BAND`` × span, so two bars never cross over a
    narrow ply), else the side itself. The centre lies ``edge`` inside that line, level with the
    rectangle's centre along it.
    """
    across = np.array([-direction[1], direction[0]])
    side = form.rect_center + sign * (0.5 * span - edge) * across
    ring = np.asarray(shapely.LinearRing(form.ply.contour_2d).segmentize(20.0).coords)
    points, pieces = ring[:-1], np.diff(ring, axis=0)
    lengths = np.linalg.norm(pieces, axis=1)
    ok = lengths > 1e-9
    points, pieces, lengths = points[ok], pieces[ok], lengths[ok]
    parallel = np.abs(pieces @ direction) / lengths >= np.cos(np.radians(RIM_EDGE_DEG))
    outward = sign * ((points - form.rect_center) @ across) >= (0.5 - RIM_BAND) * span
    chosen = points[parallel & outward]
    if len(chosen) < 2:
        return direction, side
    centre = chosen.mean(axis=0)
    _, _, vt = np.linalg.svd(chosen - centre, full_matrices=False)
    along = vt[0] if vt[0] @ direction >= 0 else -vt[0]
    lean = np.sqrt(max(0.0, 1.0 - float(along @ direction) ** 2))
    if along @ direction < np.cos(np.radians(RIM_TILT_DEG)) or 0.5 * bar_mm * lean > RIM_BAND * span:
        return direction, side
    on_line = centre + ((form.rect_center - centre) @ along) * along
    inward = form.rect_center - on_line
    inward -= (inward @ along) * along
    norm = np.linalg.norm(inward)
    if norm < 1e-9:
        return direction, side
    return along, on_line + edge * inward / norm


def _team_candidate(
    form: PlyForm, pair: tuple[str, str], gs: tuple[GripperSpec, GripperSpec], cell: Cell, axis_2d: np.ndarray, kins
) -> Candidate | str:
    """One gripper per rim; on a non-convex ply a grip may move inward (up to one more inset,
    then, if still off material, up to 35 % of the span) until its footprint is on material."""
    inset = cell.spec.assign.rim_inset
    direction, length, span = team_rims(form, axis_2d)
    across = np.array([-direction[1], direction[0]])
    centres, axes = [], []
    for sign, g in zip((-1.0, 1.0), gs):
        edge = max(inset * span, 0.5 * g.width_mm)  # the bar stays within the rim
        along, nominal = rim_line(form, direction, sign, span, edge, g.length_mm)
        kappa = form.curvatures(nominal, along)
        if rules.curvature_fault(g, *kappa, length, cell.spec.assign):  # too curved along the rim: the side then
            along, nominal = direction, form.rect_center + sign * (0.5 * span - edge) * across
        for reach in (inset, 0.35 - inset):
            inward = np.linspace(0.0, -sign * reach * span, 3 if reach == inset else 8)
            centre, coverage = place_on_material(form, nominal, along, g, length, inward)
            fault = _coverage_fault(g, coverage, cell)
            if fault is None:
                break
        if fault:
            return fault
        centres.append(centre)
        axes.append(along.copy())
    form.prefetch(centres)
    drops = form.to_cell(np.array(centres))
    a, b = pair
    straight = _rail_distance(kins[a], drops[0]) + _rail_distance(kins[b], drops[1])
    swapped = _rail_distance(kins[a], drops[1]) + _rail_distance(kins[b], drops[0])
    if swapped < straight:
        centres, axes = centres[::-1], axes[::-1]
    spacing = float(np.linalg.norm(centres[0] - centres[1]))
    return Candidate([a, b], list(gs), centres, axes, spacing)


# --------------------------------------------------------------------------- poses and reach


def _grip_poses(form: PlyForm, table: TablePlacement, centre: np.ndarray, axis_2d: np.ndarray, thickness: float):
    """(pick R, pick p, drop R, drop p, drop point in the part frame), mm."""
    R = rot2(np.radians(table.angle_deg))
    offset = np.asarray(table.offset)
    pick_p = np.append(R @ centre, 0.0) + offset + np.array([0.0, 0.0, thickness])
    pick_R = tcp_rotation(np.append(R @ axis_2d, 0.0), np.array([0.0, 0.0, 1.0]))
    drop_P = form.to_part(centre[None, :])[0]
    X = form.mold.X_CP
    drop_C = X[:3, :3] @ drop_P + X[:3, 3]
    normal = form.mold.normals(drop_C[None, :])[0]
    drop_p = drop_C + thickness * normal
    drop_R = tcp_rotation(form.jacobian_C(centre) @ axis_2d, normal)
    return pick_R, pick_p, drop_R, drop_p, drop_P


def _reach(kin: RobotKinematics, pick: np.ndarray, drop: np.ndarray, approach_m: float):
    """IK of the approach pose and then the pose itself, for the pick and for the drop (4×4, m).

    Returns ``((q_pick, q_drop), None)``, or ``(None, (what, "approach " or "", X, err))`` for the first miss.
    """
    solved = []
    for what, X in (("pick", pick), ("drop", drop)):
        above = kin.ik(X, approach_m=approach_m)
        if not above.ok:
            return None, (what, "approach ", X, above.err)
        at = kin.ik(X, above.q)
        if not at.ok:
            return None, (what, "", X, at.err)
        solved.append(at.q)
    return tuple(solved), None


def _unreachable(robot: str, failure) -> str:
    what, approach, X, err = failure
    p = X[:3, 3] * 1000.0
    return (
        f"{robot} cannot reach the {what} {approach}pose at ({p[0]:.0f}, {p[1]:.0f}, {p[2]:.0f}) mm "
        f"(IK {err.position_mm:.0f} mm, {err.rotation_deg:.1f}° off)"
    )


def _option(form: PlyForm, cand: Candidate, table: TablePlacement, thickness: float, kins, approach_m: float):
    """The Option with poses and joints, or (None, reason) when a robot does not reach."""
    grips = []
    form.prefetch(cand.centres)
    for robot, g, centre, axis in zip(cand.robots, cand.grippers, cand.centres, cand.axes):
        kin = kins[robot]
        failure = None
        # the bar is symmetric: the grip turned by 180° about z is the same grip; try first the
        # one whose x on the table agrees with the robot's x at rest (wrist near its home angle)
        x_pick = rot2(np.radians(table.angle_deg)) @ axis
        first = axis if x_pick @ kin.home_x_C()[:2] >= 0 else -axis
        for variant in (first, -first):
            pick_R, pick_p, drop_R, drop_p, drop_P = _grip_poses(form, table, centre, variant, thickness)
            joints, failure_v = _reach(kin, pose_m(pick_p, pick_R), pose_m(drop_p, drop_R), approach_m)
            if joints is not None:
                break
            failure = failure or failure_v
        if joints is None:
            return None, _unreachable(robot, failure)
        grips.append(
            Grip(
                robot=robot,
                gripper=g.name,
                grip_point_2d=[float(v) for v in centre],
                grip_axis_2d=[float(v) for v in variant],
                drop_point_3d=[float(v) for v in drop_P],
                pick_tcp=Pose(position=pick_p.tolist(), rotation=pick_R.tolist()),
                drop_tcp=Pose(position=drop_p.tolist(), rotation=drop_R.tolist()),
                pick_joints=joints[0].tolist(),
                drop_joints=joints[1].tolist(),
            )
        )
    option = Option(id="+".join(cand.robots), robots=cand.robots, grips=grips, spacing_mm=cand.spacing_mm,
                    unheld_flap_mm=round(unheld_flap_mm(form, cand), 1))
    return option, None


def unheld_flap_mm(form: PlyForm, cand: Candidate) -> float:
    """The longest flap the grips leave unheld (mm, flat): the largest distance from the ply's
    outline (every 20 mm) to the convex hull of the grips' footprints on the ply. Fabric inside
    the hull hangs between grips (a team's hammock) or lies under one; outside it, it is a
    cantilever that ``grippers.size_fault``'s bending-length rule bounds for rectangles, but a
    ply's shape (an L's leg) may still leave a longer one."""
    held = shapely.union_all([
        footprint(c, a, g.length_mm, g.width_mm).intersection(form.polygon)
        for c, a, g in zip(cand.centres, cand.axes, cand.grippers)
    ]).convex_hull
    outline = shapely.points(np.asarray(form.polygon.exterior.segmentize(20.0).coords))
    return float(shapely.distance(outline, held).max())


# --------------------------------------------------------------------------- one ply


def table_placement(form: PlyForm, cell: Cell, axis_2d: np.ndarray) -> TablePlacement:
    """The flat pattern on the table: ``axis_2d`` along cell +x, the min rectangle's centre on ``table.spot``."""
    table = cell.spec.table
    angle = -np.arctan2(axis_2d[1], axis_2d[0])
    R = rot2(angle)
    xy = np.asarray(table.spot, dtype=float) - R @ form.rect_center
    return TablePlacement(offset=[float(xy[0]), float(xy[1]), float(table.top_z)], angle_deg=float(np.degrees(angle)))


def _table_fault(form: PlyForm, cell: Cell, placement: TablePlacement) -> Optional[str]:
    table = cell.spec.table
    R = rot2(np.radians(placement.angle_deg))
    laid = np.asarray(form.ply.contour_2d) @ R.T + np.asarray(placement.offset[:2])
    lo = np.asarray(table.center) - 0.5 * np.asarray(table.size)
    hi = np.asarray(table.center) + 0.5 * np.asarray(table.size)
    if (laid.min(axis=0) < lo - 1e-6).any() or (laid.max(axis=0) > hi + 1e-6).any():
        size = laid.max(axis=0) - laid.min(axis=0)
        return (
            f"its flat pattern, laid with the mold axis along x, takes {size[0]:.0f} × {size[1]:.0f} mm: "
            f"more than the {table.size[0]:.0f} × {table.size[1]:.0f} mm table"
        )
    return None


def _unique(faults: list[str]) -> list[str]:
    return list(dict.fromkeys(f for f in faults if f))


def _library_hint(form: PlyForm, material: MaterialProps, mass_kg: float, cell: Cell, axis_2d: np.ndarray, kins) -> str:
    """'; the library's … could; mount it in the cell' when an unmounted gripper would take the ply."""
    mounted = {name for r in cell.spec.robots for name in r.grippers}
    spec = cell.spec.assign
    robots = [r.name for r in cell.spec.robots]
    for g in cell.library.grippers:
        if g.name in mounted:
            continue
        alone = _single_fault(form, g, material, mass_kg, cell) or _single_candidate(form, robots[0], g, cell)
        team = None
        if len(robots) >= 2:
            team = (
                _team_fault(form, g, material, cell, axis_2d)
                or rules.weight_fault([g, g], mass_kg, spec)
                or _team_candidate(form, (robots[0], robots[1]), (g, g), cell, axis_2d, kins)
            )
        if isinstance(alone, Candidate) or isinstance(team, Candidate):
            return f"; the library's {rules.describe(g)} could; mount it in the cell"
    return ""


def robots_by_side(form: PlyForm, cell: Cell, mold: Mold, kins: dict[str, RobotKinematics]):
    """(near, far): the cell's robots split by the side of the mold's centre line their rail is on.

    The centre line runs along cell x (the rails' and the mold axis' direction) through the
    middle of the mold surface. A robot is *far* from a ply when the ply's drop centre (its
    minimum rectangle's centre in the form) and the robot's rail lie on opposite sides of that
    line, each by more than ``assign.single_side_band_mm``; such a robot laying the ply alone
    reaches over the centre line into the workspace of the robot on the ply's side, which may be
    laying a ply of its own at the same time. Robots on the line (an overhead track) are near.
    """
    band = cell.spec.assign.single_side_band_mm
    s_mid, t_mid = np.mean(mold.s_range), np.mean(mold.t_range)
    centre_y = float(mold.surface_points(np.array([[s_mid, t_mid]]))[0, 1])
    ply_y = float(form.to_cell(form.rect_center[None, :])[0, 1]) - centre_y
    near, far = [], []
    for robot in cell.spec.robots:
        rail_y = float(kins[robot.name].X_CR[1, 3]) * 1000.0 - centre_y
        opposite = abs(ply_y) > band and abs(rail_y) > band and np.sign(rail_y) != np.sign(ply_y)
        (far if opposite else near).append(robot)
    return near, far


def assign_ply(ply: Ply, plies: PliesArtifact, cell: Cell, mold: Mold, kins: dict[str, RobotKinematics]) -> PlyAssignment:
    """Options for one ply (see the module docstring)."""

    def infeasible(reason: str, table: Optional[TablePlacement] = None, dropped=()) -> PlyAssignment:
        return PlyAssignment(name=ply.name, options=[], infeasible_reason=reason, dropped=list(dropped), table=table)

    if ply.curvature.class_ == "double":
        return infeasible("doubly curved: every gripper of the cell and the library follows one curvature at most")
    material = plies.material(ply.material)
    mass_kg = ply.area_m2 * material.areal_weight_kg_m2
    form = PlyForm(ply, mold)
    if not form.orientation_kept():
        return infeasible("its flat pattern is mirrored with respect to the form: laid on the table, its tool side would face the gripper")
    axis_2d = form.mold_axis_2d()
    table = table_placement(form, cell, axis_2d)
    fault = _table_fault(form, cell, table)
    if fault:
        return infeasible(fault)
    spec = cell.spec.assign

    approach_m = cell.spec.approach_mm / 1000.0
    options, dropped = [], []

    def try_options(candidates: list[Candidate]) -> None:
        for cand in candidates:
            option, why = _option(form, cand, table, material.thickness_mm, kins, approach_m)
            if option is None:
                dropped.append(f"{'+'.join(cand.robots)}: {why}")
            else:
                options.append(option)

    singles: list[Candidate] = []
    single_faults: list[str] = []

    def try_singles(robots) -> None:
        found_here = []
        for robot in robots:
            for name in robot.grippers:
                g = cell.gripper(name)
                found = _single_fault(form, g, material, mass_kg, cell) or _single_candidate(form, robot.name, g, cell)
                if isinstance(found, Candidate):
                    found_here.append(found)
                    break
                single_faults.append(found)
        singles.extend(found_here)
        try_options(found_here)

    near, far = robots_by_side(form, cell, mold, kins)
    try_singles(near)
    if options:
        dropped.extend(
            f"{robot.name}: not offered alone: its rail is on the far side of the mold's centre line from the ply "
            f"(its arm would reach across the other robots' side)"
            for robot in far
        )
    else:
        try_singles(far)
    # a team when no single robot takes the ply, or none of those that do reaches it
    teams: list[Candidate] = []
    team_faults: list[str] = []
    if not options:
        for a, b in combinations([r.name for r in cell.spec.robots], 2):
            chosen = []
            for robot in (a, b):
                for name in cell.robot(robot).grippers:
                    g = cell.gripper(name)
                    fault = _team_fault(form, g, material, cell, axis_2d)
                    if fault is None:
                        chosen.append(g)
                        break
                    team_faults.append(fault)
            if len(chosen) < 2:
                continue
            fault = rules.weight_fault(chosen, mass_kg, spec)
            if fault:
                team_faults.append(fault)
                continue
            found = _team_candidate(form, (a, b), tuple(chosen), cell, axis_2d, kins)
            if isinstance(found, Candidate):
                teams.append(found)
            else:
                team_faults.append(found)
        try_options(teams)
    if not singles and not teams:
        parts = [f"alone: {'; '.join(_unique(single_faults))}"]
        if len(cell.spec.robots) >= 2:
            parts.append(f"as a team: {'; '.join(_unique(team_faults))}")
        reason = "no gripper of the cell takes it (" + "; ".join(parts) + ")"
        return infeasible(reason + _library_hint(form, material, mass_kg, cell, axis_2d, kins), table)
    if not options:
        return infeasible("no reachable option: " + "; ".join(dropped), table, dropped)
    return PlyAssignment(name=ply.name, options=options, dropped=dropped, table=table)


def assign(
    plies: PliesArtifact,
    cell: Cell,
    *,
    kinematics: Optional[dict[str, RobotKinematics]] = None,
    progress: Optional[ProgressFn] = None,
) -> Assignment:
    """Place the mold and find every ply's options; infeasible plies carry their reason."""
    progress = progress_or_silent(progress)
    kins = kinematics or {r.name: RobotKinematics(cell, r.name) for r in cell.spec.robots}
    mold = place_mold(plies, cell.spec.mold)
    result = []
    for k, ply in enumerate(plies.plies):
        progress("assign plies", k, len(plies.plies))
        result.append(assign_ply(ply, plies, cell, mold, kins))
    progress("assign plies", len(plies.plies), len(plies.plies))
    return Assignment(mold=mold, robots=[r.name for r in cell.spec.robots], plies=result)
