"""Grip layouts of a ply before any pose: which robots hold it with which grippers, where, along what.

Owns: :class:`Candidate` (robots, grippers, grip centres and axes in the flat pattern) and the
rules that make or refuse one (the gripper rules themselves are in ``pipeline.cell.grippers``):

* Single robot (:func:`single_candidates`): per robot, the first mounted gripper that takes the
  ply alone, along the minimum rectangle's long side; with ``spare``, under the wider overhang of a
  team's spare (`SPARE_LAYOUT`, for a ply that only a team takes within the size rule).
* Team (:func:`team_candidates`), for every pair of robots: one gripper on each of the two
  rectangle sides nearest to parallel with the mold axis (the long sides when both are within
  ``NEAR_45_DEG`` of 45°, :func:`team_rims`), and as a second layout on the other two sides
  (``across``: the bars across the mold axis, bending along its arc; `TEAM_LAYOUTS`), each along
  the ply's own rim on that side
  (:func:`rim_line`: a trapezoid's slanted rim, not the rectangle's side, so no corner is left
  beyond the bar), its centre line ``rim_inset`` × span (at least half a gripper width, at most
  what leaves the overhang beyond it that the size rule allows) in from the rim; each robot takes
  the rim nearer its rail.
* Every grip on material (:func:`place_on_material`): the footprint's centre is moved over the
  flat pattern (shapely) to where it holds the most material, nearest the nominal position
  among equals; at least ``min_coverage`` of the footprint between the first and last point
  along it where it meets the ply must lie on the ply (snake segments beyond those points are
  switched off), else the candidate is refused (:func:`coverage_fault`).
* The longest flap the grips leave unheld (:func:`unheld_flap_mm`); where that flap is longer than
  the size rule allows (an L's leg), the same layout with a robot's second bar on it
  (:func:`with_second_bar`, the third grip), and one robot's two bars on a ply a team cannot
  take (:func:`second_bar_spares`); and whether a gripper of the library that the cell does not mount would take the ply
  (:func:`library_gripper_that_takes`).

Hands on: candidates (or the faults, one phrase each) to the assignment (``pipeline.cell.assign``),
which turns them into options with poses (``pipeline.cell.poses``). Flat lengths mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Optional

import numpy as np
import shapely

from pipeline.artifacts import MaterialProps
from pipeline.cell import grippers as rules
from pipeline.cell.form import PlyForm, footprint
from pipeline.cell.model import AssignSpec, Cell, GripperSpec, RobotSpec
from pipeline.cell.robot import RobotKinematics

ALONG_SAMPLES = 9
ACROSS_SAMPLES = 5
NEAR_45_DEG = 10.0
COVERAGE_TOLERANCE = 1e-6
RIM_BAND = 0.2
RIM_EDGE_DEG = 15.0
RIM_TILT_DEG = 20.0


TEAM_LAYOUTS = {False: "rims along the mold axis", True: "rims across the mold axis"}
"""A team's layouts, by ``across``: how `Option.layout` names them."""
ACROSS_TAG = "across"
"""An option of a team's rims across the mold axis has the id ``<robots>:across`` (`Candidate.tag`),
so that it can stand beside the same robots' rims along the axis."""
SINGLE_LAYOUT = "bar along the long side"
SPARE_LAYOUT = "one bar along the long side, the team's spare"
"""A single robot's bar on a ply that only a team takes within the size rule, under the spare's wider
overhang (`AssignSpec.spare_overhang_bending_lengths`); its option id is ``<robot>:spare``."""
SPARE_TAG = "spare"
SECOND_SPARE_LAYOUT = "one robot's bar and its second bar on the two long rims, the team's spare"
"""One robot's bar on a long rim and its second bar on the other (`second_bar_spares`); its option id
is ``<robot>:spare+second``."""
SECOND_BAR_TAG = "second"
"""A layout with a robot's second bar (`with_second_bar`) has the id of the layout it adds the bar to,
tagged ``second``: ``rob1+rob2:second``, ``rob1+rob2:across+second``, ``rob1:second``."""
SECOND_BAR_COARSE_MM, SECOND_BAR_STEP_MM = 100.0, 25.0
"""The second bar's distance from its robot's first bar is sought in steps of the first, then of the
second within one coarse step of the best."""
SECOND_BAR_PARTNER_MM = 300.0
"""A second bar's centre line at least this far from another robot's bar (flat): that robot's wrist sits
above its bar (the wrist housing about 150 mm in radius, half the second bar's width and the cell's
50 mm clearance beside it); the plan's conflict measurement does not measure a team's own second bar
against its other robot (`pipeline.physics.clearance.ConflictTimer._box`)."""


@dataclass(frozen=True)
class SecondGrip:
    """A robot's second bar in a layout: the index of the grip (the robot) whose tool carries it, the
    bar, and its centre (2,) in the flat frame, mm; its axis is that grip's."""

    holder: int
    gripper: GripperSpec
    centre: np.ndarray


@dataclass
class Candidate:
    """An option before poses: robots with their grippers, grip centres (2,) and unit axes (2,) (flat, mm),
    the layout's name (`TEAM_LAYOUTS`, `SINGLE_LAYOUT`) and a robot's second bar, if it uses one."""

    robots: list[str]
    grippers: list[GripperSpec]
    centres: list[np.ndarray]
    axes: list[np.ndarray]
    spacing_mm: Optional[float] = None
    layout: str = SINGLE_LAYOUT
    tag: str = ""
    second: Optional[SecondGrip] = None

    @property
    def id(self) -> str:
        """The option's id: its robots joined by ``+``, and ``:<tag>`` for a layout other than the first."""
        return "+".join(self.robots) + (f":{self.tag}" if self.tag else "")

    @property
    def spare(self) -> bool:
        """Whether it is a team's spare (`SPARE_LAYOUT`): for when every team layout is unsafe."""
        return self.tag.split("+")[0] == SPARE_TAG

    def footprints(self) -> list[tuple[np.ndarray, np.ndarray, GripperSpec]]:
        """(centre (2,), axis (2,), gripper) of every bar on the ply, the second bar last."""
        bars = list(zip(self.centres, self.axes, self.grippers))
        if self.second is not None:
            bars.append((self.second.centre, self.axes[self.second.holder], self.second.gripper))
        return bars


# --------------------------------------------------------------------------- grips on material


def place_on_material(
    form: PlyForm,
    nominal: np.ndarray,
    along: np.ndarray,
    gripper: GripperSpec,
    extent_along: float,
    across_offsets: np.ndarray,
    need: Optional[float] = None,
) -> tuple[np.ndarray, float]:
    """Best gripper centre (2,) near ``nominal`` (2,) and its coverage (see the module docstring).

    Candidates: ``ALONG_SAMPLES`` shifts over ±``extent_along``/2 along the unit ``along`` (2,)
    times ``across_offsets`` (k,). Held = footprint ∩ ply; coverage = held / the footprint's part
    between the first and the last point along it where it meets the ply (segments beyond those
    are off). The candidate holding the most material (to 1 %) wins; among those, the one
    nearest ``nominal``. With ``need`` (a coverage), the winner at the first of ``across_offsets``
    whose winner reaches it and holds at least half the material of the overall winner is taken,
    if any is (a team's bar stays at its rim unless it must move in: farther in, it holds more of
    a tapering ply but leaves a longer flap beyond it, which folds when laid; the half keeps a bar
    from being taken where it holds only a sliver of the ply, its footprint on the ply short).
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
    if need is not None:  # the first offset whose best candidate has the coverage and half the material, if any
        for offset in across_offsets:
            first = next(int(k) for k in order if np.isclose(dc[k], offset))
            if coverage[first] >= need - COVERAGE_TOLERANCE and held[first] >= 0.5 * held[best]:
                best = first
                break
    centre = nominal + da[best] * along + dc[best] * across
    return centre, float(coverage[best])


def coverage_fault(g: GripperSpec, coverage: float, cell: Cell) -> Optional[str]:
    """Why ``coverage`` (the share of ``g``'s footprint on the ply) is too little, or None."""
    need = cell.spec.assign.min_coverage
    if coverage < need - COVERAGE_TOLERANCE:
        return f"no place for {g.name} on material: at best {coverage:.0%} of its footprint on the ply (needs {need:.0%})"
    return None


def unheld_flap_mm(form: PlyForm, cand: Candidate) -> float:
    """The longest flap the grips leave unheld (mm, flat): the largest distance from the ply's
    outline (every 20 mm) to the convex hull of the grips' footprints on the ply. Fabric inside
    the hull hangs between grips (a team's hammock) or lies under one; outside it, it is a
    cantilever that ``grippers.size_fault``'s bending-length rule bounds for rectangles, but a
    ply's shape (an L's leg) may still leave a longer one."""
    return longest_flap_mm(flap_outline(form), held_on_ply(form, cand.footprints()))


def held_on_ply(form: PlyForm, bars) -> shapely.Geometry:
    """The part of the ply under ``bars`` ((centre (2,), axis (2,), gripper) each, flat mm)."""
    return shapely.union_all([footprint(c, a, g.length_mm, g.width_mm).intersection(form.polygon) for c, a, g in bars])


def flap_outline(form: PlyForm) -> np.ndarray:
    """The ply's outline as points every 20 mm, where `longest_flap_mm` measures."""
    return shapely.points(np.asarray(form.polygon.exterior.segmentize(20.0).coords))


def longest_flap_mm(outline: np.ndarray, held: shapely.Geometry) -> float:
    """The largest distance (mm) from the ``outline`` points to the convex hull of ``held`` (`unheld_flap_mm`)."""
    return float(shapely.distance(outline, held.convex_hull).max())


# --------------------------------------------------------------------------- one robot


def spare_rules(cell: Cell) -> AssignSpec:
    """The cell's assignment rules with the spare's overhang (`AssignSpec.spare_overhang_bending_lengths`)."""
    spec = cell.spec.assign
    return spec.model_copy(update={"overhang_bending_lengths": spec.spare_overhang_bending_lengths})


def single_fault(form: PlyForm, g: GripperSpec, material: MaterialProps, mass_kg: float, cell: Cell,
                 spec: Optional[AssignSpec] = None) -> Optional[str]:
    """Why ``g`` cannot take the ply alone (material, size, weight, curvature along the long side) under
    ``spec`` (None: the cell's rules), or None."""
    spec = spec or cell.spec.assign
    kappa = form.curvatures(form.rect_center, form.long_dir)
    return (
        rules.material_fault(g, material)
        or rules.size_fault(g, form.rect_long, form.rect_short, material, spec)
        or rules.weight_fault([g], mass_kg, spec)
        or rules.curvature_fault(g, *kappa, form.rect_long, spec)
    )


def single_candidate(form: PlyForm, robot: str, g: GripperSpec, cell: Cell) -> Candidate | str:
    """The gripper along the min rectangle's long side, moved across within the rectangle onto material."""
    slack = max(0.0, 0.5 * (form.rect_short - g.width_mm))
    across = np.linspace(-slack, slack, ACROSS_SAMPLES) if slack > 0 else np.zeros(1)
    centre, coverage = place_on_material(form, form.rect_center, form.long_dir, g, form.rect_long, across)
    return coverage_fault(g, coverage, cell) or Candidate([robot], [g], [centre], [form.long_dir.copy()])


def single_candidates(form: PlyForm, robots: list[RobotSpec], material: MaterialProps, mass_kg: float,
                      cell: Cell, spare: bool = False) -> tuple[list[Candidate], list[str]]:
    """(candidates, faults): for each of ``robots``, the candidate of its first mounted gripper
    that takes the ply alone; the faults of the grippers tried before it (or of all of them).
    With ``spare``: under the spare's overhang (`spare_rules`), as the team's spare (`SPARE_LAYOUT`)."""
    spec = spare_rules(cell) if spare else None
    candidates, faults = [], []
    for robot in robots:
        for name in robot.grippers:
            g = cell.gripper(name)
            found = single_fault(form, g, material, mass_kg, cell, spec) or single_candidate(form, robot.name, g, cell)
            if isinstance(found, Candidate):
                if spare:
                    found.layout, found.tag = SPARE_LAYOUT, SPARE_TAG
                candidates.append(found)
                break
            faults.append(found)
    return candidates, faults


# --------------------------------------------------------------------------- two robots


def team_rims(form: PlyForm, axis_2d: np.ndarray, across: bool = False) -> tuple[np.ndarray, float, float]:
    """(rim direction (2,), length along it, span across it) of the rectangle sides a team holds:
    those nearest to parallel with the mold axis, or with ``across`` the other two."""
    angle = np.degrees(np.arccos(min(1.0, abs(float(form.long_dir @ axis_2d)))))
    if (angle <= 45.0 + NEAR_45_DEG) != across:
        return form.long_dir, form.rect_long, form.rect_short
    return form.short_dir, form.rect_short, form.rect_long


def team_fault(form: PlyForm, g: GripperSpec, material: MaterialProps, cell: Cell, axis_2d: np.ndarray,
               across: bool = False) -> Optional[str]:
    """Why ``g`` cannot hold a rim of the ply in a team (material, size along the rim, curvature), or None."""
    spec = cell.spec.assign
    direction, length, _ = team_rims(form, axis_2d, across)
    kappa = form.curvatures(form.rect_center, direction)
    return (
        rules.material_fault(g, material)
        or rules.size_fault(g, length, None, material, spec)
        or rules.curvature_fault(g, *kappa, length, spec)
    )


def rail_distance_mm(kin: RobotKinematics, p_CQ: np.ndarray) -> float:
    """Distance (mm) of the point ``p_CQ`` (3,) mm from the robot's rail line (through its base, along its x)."""
    origin, direction = kin.X_CR[:3, 3] * 1000.0, kin.X_CR[:3, 0]
    offset = p_CQ - origin
    return float(np.linalg.norm(offset - (offset @ direction) * direction))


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


def team_candidate(
    form: PlyForm, pair: tuple[str, str], gs: tuple[GripperSpec, GripperSpec], material: MaterialProps, cell: Cell,
    axis_2d: np.ndarray, kins: dict[str, RobotKinematics], across: bool = False,
) -> Candidate | str:
    """One gripper per rim (`team_rims`), its centre line ``rim_inset`` × span in from the rim, but
    no further than leaves the ``material`` an overhang beyond the bar that the size rule allows
    beyond a gripper's ends (`rules.allowed_overhang_mm`: on a long span of a light fabric the
    inset alone leaves a flap that folds when laid), and never less than half the bar's width; on
    a non-convex ply a grip may move inward (up to one more inset, then, if still off material, up
    to 35 % of the span) until its footprint is on material."""
    inset = cell.spec.assign.rim_inset
    overhang = rules.allowed_overhang_mm(material, cell.spec.assign)
    direction, length, span = team_rims(form, axis_2d, across)
    sideways = np.array([-direction[1], direction[0]])
    centres, axes = [], []
    for sign, g in zip((-1.0, 1.0), gs):
        edge = rim_edge_mm(g, span, overhang, inset)
        along, nominal = rim_line(form, direction, sign, span, edge, g.length_mm)
        kappa = form.curvatures(nominal, along)
        if rules.curvature_fault(g, *kappa, length, cell.spec.assign):  # too curved along the rim: the side then
            along, nominal = direction, form.rect_center + sign * (0.5 * span - edge) * sideways
        centre = on_the_rim(form, nominal, along, g, length, span, sign, cell)
        if isinstance(centre, str):
            return centre
        centres.append(centre)
        axes.append(along.copy())
    form.prefetch(centres)
    p_C_drops = form.to_cell(np.array(centres))
    a, b = pair
    straight = rail_distance_mm(kins[a], p_C_drops[0]) + rail_distance_mm(kins[b], p_C_drops[1])
    swapped = rail_distance_mm(kins[a], p_C_drops[1]) + rail_distance_mm(kins[b], p_C_drops[0])
    if swapped < straight:
        centres, axes = centres[::-1], axes[::-1]
    staggered = stagger(form, centres, axes, list(gs), length, cell.spec.assign.min_team_spacing_mm)
    spacing = float(np.linalg.norm(centres[0] - centres[1]))  # between the grip lines, before the stagger
    form.prefetch(staggered)
    return Candidate([a, b], list(gs), staggered, axes, spacing, TEAM_LAYOUTS[across], ACROSS_TAG if across else "")


def rim_edge_mm(g: GripperSpec, span: float, overhang: float, inset: float) -> float:
    """How far in from its rim a bar's centre line lies: ``inset`` × ``span``, but no further than
    leaves ``overhang`` beyond the bar, and never less than half the bar's width (it stays within the rim)."""
    return float(np.clip(inset * span, 0.5 * g.width_mm, 0.5 * g.width_mm + overhang))


def on_the_rim(form: PlyForm, nominal: np.ndarray, along: np.ndarray, g: GripperSpec, length: float, span: float,
               sign: float, cell: Cell) -> np.ndarray | str:
    """A bar's centre (2,) on material near ``nominal`` on the rim on side ``sign`` of a span ``span``
    (`place_on_material` along ``along`` over ``length``): moved inward up to one ``rim_inset``, then,
    if still off material, up to 35 % of the span; or the coverage fault."""
    inset = cell.spec.assign.rim_inset
    for reach in (inset, 0.35 - inset):
        inward = np.linspace(0.0, -sign * reach * span, 3 if reach == inset else 8)
        centre, coverage = place_on_material(form, nominal, along, g, length, inward, cell.spec.assign.min_coverage)
        fault = coverage_fault(g, coverage, cell)
        if fault is None:
            return centre
    return fault


def stagger(form: PlyForm, centres: list[np.ndarray], axes: list[np.ndarray], gs: list[GripperSpec],
            rim_mm: float, least_mm: float) -> list[np.ndarray]:
    """A team's two grip centres moved along their rims in opposite directions towards lying
    ``least_mm`` apart, where the rims are closer: the robots' wrists sit above the grip centres,
    and two wrists reaching in from opposite rails meet when close. A bar longer than its rim
    still covers it when its centre moves by up to half the difference, and the centre stays within
    40 % of the rim from its middle: the move is as much as that allows, either way along the rims,
    with each moved centre on the ply or, failing that, each moved bar holding as much of it as
    before (to 1 %: a stepped rim, whose bar's centre lies beside the material wherever it moves).
    Whether the robots then keep the clearance is for the plan's conflict measurement to say."""
    gap = float(np.linalg.norm(centres[1] - centres[0]))
    if gap >= least_mm:
        return centres
    need = 0.5 * np.sqrt(least_mm ** 2 - gap ** 2)
    shift = min([need, 0.4 * rim_mm] + [0.5 * (g.length_mm - rim_mm) for g in gs])
    if shift <= 0.0:
        return centres
    ways = [[centres[0] + sign * shift * axes[0], centres[1] - sign * shift * axes[1]] for sign in (1.0, -1.0)]
    for moved in ways:
        if all(form.polygon.contains(shapely.Point(*c)) for c in moved):
            return moved
    held = [held_on_ply(form, [(c, a, g)]).area for c, a, g in zip(centres, axes, gs)]
    for moved in ways:
        if all(held_on_ply(form, [(c, a, g)]).area >= 0.99 * h for c, a, g, h in zip(moved, axes, gs, held)):
            return moved
    return centres


def _rim_gripper(form: PlyForm, robot: RobotSpec, material: MaterialProps, cell: Cell,
                 axis_2d: np.ndarray, across: bool = False) -> tuple[Optional[GripperSpec], list[str]]:
    """(the first gripper mounted on ``robot`` that may hold a rim of the ply, the faults of those before it)."""
    faults = []
    for name in robot.grippers:
        g = cell.gripper(name)
        fault = team_fault(form, g, material, cell, axis_2d, across)
        if fault is None:
            return g, faults
        faults.append(fault)
    return None, faults


def team_candidates(form: PlyForm, material: MaterialProps, mass_kg: float, cell: Cell, axis_2d: np.ndarray,
                    kins: dict[str, RobotKinematics], layouts=(False,)) -> tuple[list[Candidate], list[str]]:
    """(candidates, faults) of every pair of the cell's robots in each of ``layouts`` (``across``
    of `team_rims`: by default only the rims along the mold axis), each robot with its first
    mounted gripper that may hold a rim, the pair within the weight rule, both grips on material.
    A fault of a layout other than the first is prefixed with its name."""
    candidates, faults = [], []
    for across in layouts:
        prefix = "" if across == layouts[0] else f"{TEAM_LAYOUTS[across]}: "
        for a, b in combinations(cell.spec.robots, 2):
            g_a, faults_a = _rim_gripper(form, a, material, cell, axis_2d, across)
            g_b, faults_b = _rim_gripper(form, b, material, cell, axis_2d, across)
            faults += [prefix + f for f in faults_a + faults_b]
            if g_a is None or g_b is None:
                continue
            fault = rules.weight_fault([g_a, g_b], mass_kg, cell.spec.assign)
            if fault:
                faults.append(prefix + fault)
                continue
            found = team_candidate(form, (a.name, b.name), (g_a, g_b), material, cell, axis_2d, kins, across)
            if isinstance(found, Candidate):
                candidates.append(found)
            else:
                faults.append(prefix + found)
    return candidates, faults


# --------------------------------------------------------------------------- a second bar


def second_bar_fault(form: PlyForm, g: GripperSpec, centre: np.ndarray, axis: np.ndarray, length_mm: float,
                     material: MaterialProps, cell: Cell) -> Optional[str]:
    """Why the bar ``g`` cannot hold the ply as a second bar along ``axis`` at ``centre`` (material,
    curvature there over ``length_mm``), or None. No size rule: it holds a part of the ply, and what it
    leaves unheld is `unheld_flap_mm`'s to say."""
    return (
        rules.material_fault(g, material)
        or rules.curvature_fault(g, *form.curvatures(centre, axis), min(length_mm, g.length_mm), cell.spec.assign)
    )


def with_second_bar(form: PlyForm, cand: Candidate, material: MaterialProps, cell: Cell) -> Optional[Candidate]:
    """``cand`` with one of its robots' second bar (`pipeline.cell.model.SecondBarSpec`) where its grips
    leave a flap unheld longer than the size rule's overhang (`unheld_flap_mm` over
    `rules.allowed_overhang_mm`): an L's leg beyond a team's bars, a trapezoid's corner. None when they
    leave none, or when no second bar shortens it by a bending length.

    For each grip whose robot has a second bar, each side of it and each distance within the slide's
    ``reach_mm`` and the ply (every `SECOND_BAR_COARSE_MM`, then every `SECOND_BAR_STEP_MM` near the
    best): the bar parallel to the grip's, moved along it onto the most material
    (`place_on_material`), on material (`coverage_fault`), at least `SECOND_BAR_PARTNER_MM` from every
    other grip's line, within the bar rules (`second_bar_fault`, at the grip: the form is
    single-curved). Of those, the one that leaves the shortest flap (to 5 mm), the nearest its first
    bar among equals. Whether the second bar settles onto the form within its stroke and swivel is
    for the poses (`pipeline.cell.poses`) to say."""
    flap = unheld_flap_mm(form, cand)
    if cand.second is not None or flap <= rules.allowed_overhang_mm(material, cell.spec.assign):
        return None
    held, outline = held_on_ply(form, cand.footprints()), flap_outline(form)
    coords = np.asarray(form.polygon.exterior.coords)
    best = None
    for k, robot in enumerate(cand.robots):
        spec = cell.robot(robot).second_bar
        if spec is None:
            continue
        g = cell.gripper(spec.gripper)
        axis = cand.axes[k]
        normal = np.array([-axis[1], axis[0]])
        others = [(c, a) for i, (c, a) in enumerate(zip(cand.centres, cand.axes)) if i != k]
        extent = float(np.ptp(coords @ axis))
        if second_bar_fault(form, g, cand.centres[k], axis, extent, material, cell):   # one curvature: a single-curved form
            continue
        across = (coords - cand.centres[k]) @ normal

        def trial(distance: float, side: float):
            """(key, candidate) of the second bar ``distance`` to ``side`` of grip k, or None."""
            centre, coverage = place_on_material(form, cand.centres[k] + side * distance * normal, axis, g, extent,
                                                 np.zeros(1))
            if coverage_fault(g, coverage, cell) or any(
                    abs(float((centre - c) @ np.array([-a[1], a[0]]))) < SECOND_BAR_PARTNER_MM for c, a in others):
                return None
            left = longest_flap_mm(outline, shapely.union(held, held_on_ply(form, [(centre, axis, g)])))
            return (round(left / 5.0), distance), Candidate(cand.robots, cand.grippers, cand.centres, cand.axes,
                                                            cand.spacing_mm, cand.layout, cand.tag, SecondGrip(k, g, centre))

        for side in (1.0, -1.0):
            reach = min(spec.reach_mm[1], float((side * across).max()))   # beyond the ply it holds nothing
            coarse = [t for d in np.arange(spec.reach_mm[0], reach + 1e-9, SECOND_BAR_COARSE_MM)
                      if (t := trial(float(d), side)) is not None]
            if not coarse:
                continue
            near = min(coarse, key=lambda t: t[0])[0][1]       # then every SECOND_BAR_STEP_MM around the best
            fine = [t for d in np.arange(max(spec.reach_mm[0], near - SECOND_BAR_COARSE_MM),
                                         min(reach, near + SECOND_BAR_COARSE_MM) + 1e-9, SECOND_BAR_STEP_MM)
                    if (t := trial(float(d), side)) is not None]
            found = min(coarse + fine, key=lambda t: t[0])
            if best is None or found[0] < best[0]:
                best = found
    if best is None or 5.0 * best[0][0] > flap - rules.bending_length_mm(material):
        return None
    found = best[1]
    found.tag = f"{cand.tag}+{SECOND_BAR_TAG}" if cand.tag else SECOND_BAR_TAG
    found.layout = f"{cand.layout}, a second bar on {cand.robots[found.second.holder]}"
    return found


def second_bar_spares(form: PlyForm, robots: list[RobotSpec], material: MaterialProps, mass_kg: float,
                      cell: Cell) -> tuple[list[Candidate], list[str]]:
    """(candidates, faults): for each of ``robots`` with a second bar, the ply held by that robot alone
    with both its bars, one on each long rim of the minimum rectangle (`SECOND_SPARE_LAYOUT`, a
    team's spare, for a ply too wide for one bar whose team's wrists meet over it): its first mounted
    gripper that may hold a rim (material, size along it, curvature) with the second bar within the
    weight rule, along the rim (`rim_line`) where it leaves the overhang the size rule allows beyond
    it, and the second bar where `with_second_bar` puts it, if the two leave no longer flap than
    that overhang; the first rim where they do."""
    candidates, faults = [], []
    spec = cell.spec.assign
    overhang = rules.allowed_overhang_mm(material, spec)
    kappa = form.curvatures(form.rect_center, form.long_dir)
    for robot in robots:
        if robot.second_bar is None:
            continue
        second = cell.gripper(robot.second_bar.gripper)
        for name in robot.grippers:
            g = cell.gripper(name)
            fault = (rules.material_fault(g, material) or rules.size_fault(g, form.rect_long, None, material, spec)
                     or rules.weight_fault([g, second], mass_kg, spec)
                     or rules.curvature_fault(g, *kappa, form.rect_long, spec))
            if fault:
                faults.append(fault)
                continue
            edge = rim_edge_mm(g, form.rect_short, overhang, spec.rim_inset)
            found = None
            for sign in (-1.0, 1.0):
                along, nominal = rim_line(form, form.long_dir, sign, form.rect_short, edge, g.length_mm)
                centre = on_the_rim(form, nominal, along, g, form.rect_long, form.rect_short, sign, cell)
                if isinstance(centre, str):
                    continue
                held = with_second_bar(form, Candidate([robot.name], [g], [centre], [along.copy()], tag=SPARE_TAG),
                                       material, cell)
                if held is not None and unheld_flap_mm(form, held) <= overhang:
                    held.layout, found = SECOND_SPARE_LAYOUT, held
                    break
            if found is not None:
                candidates.append(found)
                break
            faults.append(f"{name} and its second bar {second.name}: no rim of the ply where both hold it")
    return candidates, faults


# --------------------------------------------------------------------------- the library


def library_gripper_that_takes(form: PlyForm, material: MaterialProps, mass_kg: float, cell: Cell,
                               axis_2d: np.ndarray, kins: dict[str, RobotKinematics]) -> Optional[GripperSpec]:
    """The first gripper of the library, not mounted in the cell, that would take the ply: alone (on the
    cell's first robot) or as a team of two such grippers (on its first two robots); None when none would."""
    mounted = {name for r in cell.spec.robots for name in r.grippers}
    spec = cell.spec.assign
    robots = [r.name for r in cell.spec.robots]
    for g in cell.library.grippers:
        if g.name in mounted:
            continue
        alone = single_fault(form, g, material, mass_kg, cell) or single_candidate(form, robots[0], g, cell)
        team = None
        if len(robots) >= 2:
            team = (
                team_fault(form, g, material, cell, axis_2d)
                or rules.weight_fault([g, g], mass_kg, spec)
                or team_candidate(form, (robots[0], robots[1]), (g, g), material, cell, axis_2d, kins)
            )
        if isinstance(alone, Candidate) or isinstance(team, Candidate):
            return g
    return None
