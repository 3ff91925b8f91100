"""Pydantic models of every JSON artifact a run folder holds.

Field names, meaning and units follow shared/docs/pipeline-contract.md:
lengths mm, areas m², angles degrees, times in the plan's ``time_unit``.
Stages read artifacts only through these models (``runfiles.load_artifact``),
so a wrong or stale file fails at the border with the field's name. An
artifact may carry more fields than the contract lists; those are optional
here so that older files still load.
"""

from __future__ import annotations

from typing import Any, Literal, Optional, get_args

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from pipeline import __version__
from pipeline.errors import BadInput, NotFound
from pipeline.geometry.measure import upward
from pipeline.geometry.pose import apply, pose, rotation_z

ApproachName = Literal["traditional", "simple", "parallel", "temporal", "optimal"]
"""The planning approaches of the contract, in the order the comparison lists them."""
APPROACHES: tuple[str, ...] = get_args(ApproachName)

Vec2 = list[float]
Vec3 = list[float]
Mat3 = list[list[float]]


class Strict(BaseModel):
    model_config = ConfigDict(populate_by_name=True, extra="forbid")


class Producer(Strict):
    stage: str
    version: str = __version__


class InputRef(Strict):
    path: str
    sha256: str


class Artifact(Strict):
    """Fields every artifact has. ``params`` are the options it was made with (for resumable runs)."""

    schema_: str = Field(alias="schema")
    producer: Producer
    inputs: list[InputRef]
    params: dict = Field(default_factory=dict)


# --------------------------------------------------------------------------- plies.json


class MaterialProps(Strict):
    """A fabric as resolved from the plybook, the material libraries and the estimation rules
    (``pipeline.plybook.materials``). A property none of them gives is None; the stage that
    needs it refuses through :meth:`require`."""

    name: str
    family: Optional[str] = Field(None, description="handling class: DRY_FABRIC or PREPREG")
    architecture: Optional[str] = Field(None, description="fibre architecture: UD, NCF or woven (None: unknown)")
    areal_weight_kg_m2: Optional[float] = Field(None, gt=0)
    thickness_mm: Optional[float] = Field(None, gt=0)
    air_permeable: Optional[bool] = None
    bending_rigidity_Nm: Optional[float] = Field(None, gt=0, description="per-width bending rigidity G (N·m²/m = N·m)")
    max_strain: Optional[float] = Field(None, gt=0, description="strain beyond which a held ply tears away from its grippers")
    friction: Optional[float] = Field(None, ge=0, description="static Coulomb coefficient on the form or the ply below")
    tack_Pa: Optional[float] = Field(None, ge=0, description="shear stress (Pa) a pressed, released ply's bond holds "
                                                             "beyond friction (binder, tackifier)")
    source: str = Field(description="where the figures come from: plybook, library, estimate, joined by +")
    estimated: list[str] = Field(default_factory=list, description="the properties that are estimates")
    sources: dict[str, str] = Field(default_factory=dict, description="property → plybook | library FILE | estimate: rule")

    def require(self, *properties: str, stage: str, file=None) -> "MaterialProps":
        """This material, after checking it knows ``properties``; BadInput naming the material and
        the first unknown one otherwise (what ``stage`` needs cannot be read or estimated)."""
        for name in properties:
            if getattr(self, name) is None:
                raise BadInput(f"material {self.name!r} gives no {name.replace('_', ' ')} and none can be "
                               f"estimated from what it gives; {stage} needs it (add it to the plybook or a "
                               f"--materials library)", file=file)
        return self


class Mesh(Strict):
    nodes_2d: list[Vec2]
    nodes_3d: list[Vec3]
    triangles: list[list[int]] = Field(description="0-based node indices; the triangles of Mesh_3D")

    @model_validator(mode="after")
    def _consistent(self):
        if len(self.nodes_2d) != len(self.nodes_3d):
            raise ValueError("nodes_2d and nodes_3d differ in length")
        n = len(self.nodes_3d)
        for tri in self.triangles:
            if len(tri) != 3 or min(tri) < 0 or max(tri) >= n:
                raise ValueError(f"triangle {tri} names a node outside 0..{n - 1}")
        return self


class Curvature(Strict):
    class_: Literal["flat", "single", "double"] = Field(alias="class")
    radius_mm: Optional[float] = None
    axis: Optional[Vec3] = Field(None, description="unit cylinder axis (single), part frame")
    axis_point: Optional[Vec3] = Field(None, description="a point on the cylinder axis (single), part frame")
    normal: Optional[Vec3] = Field(None, description="plane normal (flat), part frame")
    rms_error_mm: Optional[float] = None


class MinRect(Strict):
    center: Vec2
    size: Vec2 = Field(description="[long, short] side, mm")
    angle_deg: float = Field(description="direction of the long side in the flat frame")


class Ply(Strict):
    name: str
    index: int = Field(ge=0, description="0 = lowest, on the tool")
    sequence: str
    group: Optional[str] = None
    material: str
    direction_deg: float
    area_m2: float = Field(gt=0)
    perimeter_mm: float = Field(gt=0)
    contour_2d: list[Vec2]
    contour_3d: list[Vec3]
    mesh: Mesh
    curvature: Curvature
    min_rect_2d: MinRect
    cg_mm: Optional[Vec3] = None
    area_attribute_m2: Optional[float] = None


SideName = Literal["inside", "outside", "up", "down"]
SIDES: dict[str, tuple[str, str]] = {"cylinder": ("inside", "outside"), "plane": ("up", "down")}
"""The names of the plies' side per tool kind: a cylinder's inside (concave) or outside; a
plane's up (its normal toward part +Z; see ``geometry.measure.upward``) or down."""
SideSource = Literal["flat_pattern", "mesh_3d_winding", "draping_dir"]


class SideEvidence(Strict):
    """What one source of a plybook says about the plies' side (``pipeline.plybook.side``)."""

    says: Optional[SideName] = Field(None, description="flat_pattern, draping_dir: the side most plies' evidence "
                                     "puts the plies on; mesh_3d_winding: the side most plies' Mesh_3D normals "
                                     "point to; None: no ply gives this source")
    plies: int = Field(0, ge=0, description="how many plies give this source")
    odd_plies: list[str] = Field(default_factory=list, description="plies whose evidence says the other side")
    detail: str = ""


class ToolSurface(Strict):
    """The tool (mold) surface fitted through all plies' 3-D meshes, part frame."""

    kind: Literal["plane", "cylinder"]
    point: Vec3 = Field(description="plane: a point on it; cylinder: a point on the axis")
    normal: Optional[Vec3] = Field(None, description="plane normal, pointing to the side the plies lie on")
    axis: Optional[Vec3] = Field(None, description="cylinder axis (unit)")
    radius_mm: Optional[float] = None
    concave: Optional[bool] = Field(None, description="cylinder: plies lie on the inside (True) or outside")
    bounds_min: Vec3
    bounds_max: Vec3
    side: Optional[SideName] = Field(None, description="the plies' side: cylinder inside | outside, plane up | down "
                                     "(None in files made before it was recorded)")
    side_stated: bool = Field(False, description="the side was stated (parse's side option), not decided")
    side_sources: list[SideSource] = Field(default_factory=list, description="the sources the side was decided "
                                           "from, all of them agreeing; empty when stated")
    side_evidence: dict[SideSource, SideEvidence] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _side_consistent(self):
        if self.side is None:
            return self
        if self.side not in SIDES[self.kind]:
            raise ValueError(f"side {self.side!r} is not a side of a {self.kind}: {' or '.join(SIDES[self.kind])}")
        if self.kind == "cylinder" and self.concave != (self.side == "inside"):
            raise ValueError(f"side {self.side!r} contradicts concave={self.concave}")
        if self.kind == "plane" and self.normal is not None:
            if (float(np.dot(upward(self.normal), self.normal)) > 0) != (self.side == "up"):
                raise ValueError(f"side {self.side!r} contradicts the normal {self.normal}")
        if not self.side_stated and not self.side_sources:
            raise ValueError("a side that was not stated names the sources it was decided from")
        return self


class PliesArtifact(Artifact):
    schema_: Literal["layup.plies/1"] = Field("layup.plies/1", alias="schema")
    part: str
    plybook: str
    materials: list[MaterialProps]
    tool_surface: ToolSurface
    plies: list[Ply]
    warnings: list[str] = Field(default_factory=list)

    @model_validator(mode="after")
    def _plies_ordered(self):
        names = [p.name for p in self.plies]
        if len(set(names)) != len(names):
            raise ValueError("ply names are not unique")
        if [p.index for p in self.plies] != list(range(len(self.plies))):
            raise ValueError("ply indices are not 0..n-1 in stacking order")
        known = {m.name for m in self.materials}
        for ply in self.plies:
            if ply.material not in known:
                raise ValueError(f"ply {ply.name!r} names material {ply.material!r}, not in materials")
        return self

    def material(self, name: str) -> MaterialProps:
        """The resolved material ``name``; NotFound when the artifact has none of that name."""
        found = next((m for m in self.materials if m.name == name), None)
        if found is None:
            raise NotFound("material", name, "plies.json")
        return found

    def ply(self, name: str) -> Ply:
        """The ply ``name``; NotFound when there is none."""
        found = next((p for p in self.plies if p.name == name), None)
        if found is None:
            raise NotFound("ply", name, "plies.json")
        return found


# --------------------------------------------------------------------------- dependencies.json


def _square(matrix: list[list[int]], n: int, what: str) -> np.ndarray:
    array = np.asarray(matrix, dtype=int)
    if array.shape != (n, n) or not np.isin(array, (0, 1)).all():
        raise ValueError(f"{what} is not an {n}×{n} 0/1 matrix")
    return array


def transitive_closure(adjacency: np.ndarray) -> np.ndarray:
    """Boolean transitive closure of a 0/1 adjacency matrix (Warshall), (n, n) int."""
    reach = adjacency.astype(bool).copy()
    for k in range(len(reach)):
        reach |= reach[:, [k]] & reach[[k], :]
    return reach.astype(int)


class DependenciesArtifact(Artifact):
    schema_: Literal["layup.dependencies/1"] = Field("layup.dependencies/1", alias="schema")
    plies: list[str]
    direct: list[list[int]]
    closure: list[list[int]]
    hasse: list[list[int]]
    overlap_m2: Optional[list[list[float]]] = None

    @model_validator(mode="after")
    def _order_invariants(self):
        n = len(self.plies)
        direct = _square(self.direct, n, "direct")
        closure = _square(self.closure, n, "closure")
        hasse = _square(self.hasse, n, "hasse")
        if np.trace(closure) != 0:
            raise ValueError("the dependency graph has a cycle")
        if not np.array_equal(transitive_closure(direct), closure):
            raise ValueError("closure is not the transitive closure of direct")
        if (hasse & ~direct.astype(bool)).any():
            raise ValueError("hasse has an edge that direct lacks")
        if not np.array_equal(transitive_closure(hasse), closure):
            raise ValueError("hasse is not a transitive reduction: its closure differs")
        redundant = (hasse @ closure).astype(bool) & hasse.astype(bool)
        if redundant.any():
            raise ValueError("hasse keeps an edge implied by a longer path")
        return self

    def predecessors(self, name: str) -> list[str]:
        """Plies that must be placed before ``name`` (direct dependencies)."""
        j = self.plies.index(name)
        return [self.plies[i] for i in range(len(self.plies)) if self.direct[i][j]]


# --------------------------------------------------------------------------- assignment.json


class Pose(Strict):
    position: Vec3 = Field(description="mm, cell frame")
    rotation: Mat3 = Field(description="3×3 rotation matrix, columns are the TCP's x, y, z axes in the cell frame")

    @field_validator("rotation")
    @classmethod
    def _rotation(cls, value):
        rot = np.asarray(value, dtype=float)
        if rot.shape != (3, 3):
            raise ValueError("rotation is not 3×3")
        if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6) or not np.isclose(np.linalg.det(rot), 1.0, atol=1e-6):
            raise ValueError("rotation is not orthonormal with determinant 1")
        return value


class SecondBar(Strict):
    """A grip's second bar (`pipeline.cell.model.SecondBarSpec`), parallel to its gripper: where it holds
    the ply and where that lands; ``offset_tcp_mm`` its centre in the grip's TCP frame as it holds the
    flat ply on the table (the slide's setting: carried so; on the form it settles within its stroke)."""

    gripper: str
    grip_point_2d: Vec2 = Field(description="its centre in the ply's flat frame, mm (its axis: the grip's)")
    drop_point_3d: Vec3 = Field(description="the same material point in the form, part frame, mm")
    offset_tcp_mm: Vec3 = Field(description="its centre in the TCP frame at the pick, mm")


class Grip(Strict):
    robot: str
    gripper: str
    grip_point_2d: Vec2 = Field(description="gripper centre in the ply's flat frame, mm")
    grip_axis_2d: Optional[Vec2] = Field(None, description="unit direction of the gripper's long axis, flat frame")
    drop_point_3d: Vec3 = Field(description="the same material point in the form, part frame, mm")
    pick_tcp: Pose
    drop_tcp: Pose
    pick_joints: Optional[list[float]] = Field(None, description="IK solution at the pick pose: axis (m) then joints (rad)")
    drop_joints: Optional[list[float]] = None
    second_bar: Optional[SecondBar] = Field(None, description="the robot's second bar, when the layout uses it")


class Rehearsal(Strict):
    """How a coarse model of the ply fared under an option's grip layout (`pipeline.physics.grasps`):
    lifted from the table, hung, laid down on the form, settled. Predictions, not the simulation's figures."""

    sag_mm: float = Field(description="lowest free particle below the grippers' plane while carried")
    max_strain: float = Field(description="largest yarn stretch while held (fraction)")
    max_load_N: float = Field(description="largest load on one gripper while carried")
    placement_mean_mm: float = Field(description="settled particles against their places in the form: mean")
    placement_max_mm: float = Field(description="…and worst")
    folded_triangles: int = Field(description="triangles of the laid coarse ply turned over")
    particles: int

    @property
    def cost(self) -> float:
        """How a layout ranks (lower is better): 1 mm of mean placement error weighs as 10 mm of
        the worst node's, 100 mm of sag and 1 % of strain."""
        return (self.placement_mean_mm + 0.1 * self.placement_max_mm + 0.01 * self.sag_mm
                + 100.0 * self.max_strain)


class Option(Strict):
    id: str
    robots: list[str]
    grips: list[Grip]
    spacing_mm: Optional[float] = Field(None, description="distance between the grip points of a team (flat)")
    layout: Optional[str] = Field(None, description="the grip layout's name (`pipeline.cell.candidates`)")
    rehearsal: Optional[Rehearsal] = Field(None, description="the coarse model's figures of this layout")
    unheld_flap_mm: Optional[float] = Field(
        None,
        description="largest flat distance from the ply's material to what the grips hold (the convex hull of "
        "their footprints' parts on the ply): the longest unheld flap, a guide to folds (a flap longer than "
        "assign.fold_flap_bending_lengths × the fabric's bending length hangs nearly straight down and folds when "
        "laid: the assignment ranks such a layout after the others and warns of a ply that has no other)",
    )

    spare: bool = Field(
        False,
        description="a layout offered only for when every other option of the ply is unsafe: the plan leaves it "
        "out while one of them keeps the clearance (one bar with assign.spare_overhang_bending_lengths for a ply "
        "that only a team takes within assign.overhang_bending_lengths; one robot's two bars; a team's layout that "
        "its rehearsal lays off its place beyond the mean tolerance where a spare does not, after that spare)",
    )

    @model_validator(mode="after")
    def _one_grip_per_robot(self):
        if sorted(g.robot for g in self.grips) != sorted(self.robots) or len(set(self.robots)) != len(self.robots):
            raise ValueError(f"option {self.id}: grips must be one per robot")
        return self


class TablePlacement(Strict):
    """Where the ply's flat pattern lies on the table: p_C = R(angle) · p_flat + offset (mm, deg)."""

    offset: Vec3
    angle_deg: float

    def X_CF_mm(self) -> np.ndarray:
        """The pose (4, 4), mm, of the ply's flat frame F (``Mesh_2D``, z = 0) on the table, in the cell."""
        return pose(self.offset, rotation_z(self.angle_deg))

    def laid_mm(self, points_2d) -> np.ndarray:
        """Flat-pattern points (n, 2) mm → where they lie on the table (n, 3) mm, cell frame."""
        flat = np.asarray(points_2d, dtype=float).reshape(-1, 2)
        return apply(self.X_CF_mm(), np.column_stack([flat, np.zeros(len(flat))]))


class PlyAssignment(Strict):
    name: str
    options: list[Option]
    infeasible_reason: Optional[str] = None
    dropped: list[str] = Field(default_factory=list, description="options rejected after reachability, with why")
    table: Optional[TablePlacement] = None

    def option(self, option_id: str) -> Option:
        """The option ``option_id`` of this ply; NotFound when there is none."""
        found = next((o for o in self.options if o.id == option_id), None)
        if found is None:
            raise NotFound("option", option_id, f"the assignment of ply {self.name!r}")
        return found

    @model_validator(mode="after")
    def _reason_iff_no_options(self):
        if bool(self.options) == (self.infeasible_reason is not None):
            raise ValueError(f"ply {self.name}: infeasible_reason must be null exactly when there are options")
        return self


class CellRef(Strict):
    name: str
    sha256: str
    path: Optional[str] = None


class MoldInfo(Strict):
    """The tool surface as placed in the cell (cell frame, mm); ``pipeline.cell.mold.Mold.from_info`` rebuilds it."""

    kind: Literal["plane", "cylinder"]
    point: Vec3 = Field(description="plane: a point of it; cylinder: a point of the axis")
    first: Vec3 = Field(description="plane: the s direction; cylinder: the radial direction at s = 0")
    second: Vec3 = Field(description="the t direction; cylinder: the axis")
    normal: Optional[Vec3] = Field(None, description="plane: unit normal toward the plies")
    radius_mm: Optional[float] = None
    concave: Optional[bool] = None
    s_range: Vec2 = Field(description="developable extent across (arc length for a cylinder), plies + margin")
    t_range: Vec2 = Field(description="developable extent along t (the axis for a cylinder), plies + margin")
    thickness_mm: float


class AssignmentArtifact(Artifact):
    schema_: Literal["layup.assignment/1"] = Field("layup.assignment/1", alias="schema")
    cell: CellRef
    robots: list[str] = Field(default_factory=list)
    part_pose: Optional[Pose] = Field(None, description="X_CP: the part frame in the cell frame (position mm)")
    mold: Optional[MoldInfo] = None
    plies: list[PlyAssignment]
    warnings: list[str] = Field(default_factory=list, description="e.g. a ply on a slope steeper than its "
                                                                   "friction and tack hold")

    def ply(self, name: str) -> PlyAssignment:
        """The assignment of ply ``name``; NotFound when the assignment has none."""
        found = next((p for p in self.plies if p.name == name), None)
        if found is None:
            raise NotFound("ply", name, "assignment.json")
        return found


# --------------------------------------------------------------------------- plan.json


class TcpAt(Strict):
    robot: str
    position: Vec3
    rotation: Mat3


class ActionGeometry(Strict):
    vertices: list[Vec3] = Field(description="pick: the ply's contour on the table; place: in the form (cell frame, mm)")
    tcps: list[TcpAt]


class Action(Strict):
    id: str
    kind: Literal["pick", "place", "return"]
    ply: Optional[str]
    robots: list[str]
    option: Optional[str]
    start: float = Field(ge=0)
    duration: float = Field(gt=0)
    geometry: Optional[ActionGeometry] = None

    @property
    def end(self) -> float:
        return self.start + self.duration


class ClashRecord(Strict):
    """Fixed pieces (``pick``; ``carry``: place + return) of two options that must not start at an
    offset δ = start(b) − start(a) inside any ``forbidden`` open interval (plan units)."""

    a: str
    a_option: str
    a_piece: Literal["pick", "carry"]
    b: str
    b_option: str
    b_piece: Literal["pick", "carry"]
    forbidden: list[tuple[float, float]]


class WaitClashRecord(Strict):
    """While piece ``a_piece`` of ply ``a`` is within a window (offsets from its start, plan
    units), the robots of option ``b_option`` of ply ``b`` may not wait there with their ply."""

    a: str
    a_option: str
    a_piece: Literal["pick", "carry"]
    b: str
    b_option: str
    windows: list[tuple[float, float]]


class WaitPairRecord(Strict):
    a: str
    a_option: str
    b: str
    b_option: str


class UnsafeOption(Strict):
    ply: str
    option: str
    reason: str


class StretchedOption(Strict):
    """An option whose motions need more of a plan in steps than its kinds' steps (`slots`: the
    whole steps by action kind, those that differ only; `pipeline.physics.clearance.ConflictTimer.slots_needed`)."""

    ply: str
    option: str
    slots: dict[Literal["pick", "place", "return"], float]


class ConflictsArtifact(Artifact):
    """``conflicts.json``: which motions of different robots come within the clearance
    (`pipeline.physics.clearance`), cached for the plan stage (recomputed when an input or a
    parameter changes); ``found_in_simulation`` and ``waits_found_in_simulation``: conflicts the
    simulation found and `layup run` added (`pipeline.stages.learn`); ``stretched``: the options
    whose motions need longer slots than their kinds' steps, and which the plan gives them."""

    schema_: Literal["layup.conflicts/1"] = Field("layup.conflicts/1", alias="schema")
    clearance_mm: float
    time_unit: Literal["step", "s"]
    sample_dt_s: float
    seconds: float = Field(description="wall time of the measurement")
    option_pairs: int
    distance_queries: int
    unsafe: list[UnsafeOption] = Field(default_factory=list)
    stretched: list[StretchedOption] = Field(default_factory=list)
    clashes: list[ClashRecord] = Field(default_factory=list)
    wait_clashes: list[WaitClashRecord] = Field(default_factory=list)
    wait_pairs: list[WaitPairRecord] = Field(default_factory=list)
    found_in_simulation: list[ClashRecord] = Field(default_factory=list)
    waits_found_in_simulation: list[WaitClashRecord] = Field(default_factory=list)


class HeldBackRecord(Strict):
    """A start the conflicts delayed: the ``kind`` of ``ply`` could have started at ``earliest``
    (its robots, the table and its dependencies allowed it) and starts at ``start``."""

    ply: str
    kind: Literal["pick", "place"]
    robots: list[str]
    earliest: float
    start: float


class Unconstrained(Strict):
    """The same instance without the robots' conflicts: its proven optimum (or best known)."""

    makespan: float
    status: str
    lower_bound: Optional[float] = None


class PlanArtifact(Artifact):
    schema_: Literal["layup.plan/1"] = Field("layup.plan/1", alias="schema")
    approach: ApproachName
    planner: str
    status: Literal["solved", "optimal", "timeout", "unsolvable"]
    makespan: Optional[float]
    time_unit: Literal["step", "s"]
    solve_seconds: float
    lower_bound: Optional[float]
    durations: Literal["abstract", "kinematic"] = "abstract"
    step_seconds: Optional[float] = Field(None, description="seconds per step, from the cell, when time_unit is step")
    makespan_as_planned: Optional[float] = Field(None, description="before the left-shift post-pass")
    note: Optional[str] = Field(None, description="what the status means here, e.g. optimal for a PDDL model's metric only")
    clearance_mm: Optional[float] = Field(None, description="the robots are kept this far apart (None: no conflicts were applied)")
    conflicts: int = Field(0, description="rules between the robots' motions the plan keeps (conflicts.json)")
    makespan_unconstrained: Optional[float] = Field(None, description="the same plan re-timed without the conflicts")
    unconstrained_optimum: Optional[Unconstrained] = None
    held_back: list[HeldBackRecord] = Field(default_factory=list)
    actions: list[Action]

    def seconds_per_unit(self, cell_step_seconds: Optional[float] = None) -> Optional[float]:
        """Seconds in one plan time unit: 1 for a plan in seconds; for steps the plan's own
        ``step_seconds``, else ``cell_step_seconds`` (None when neither is known)."""
        return 1.0 if self.time_unit == "s" else (self.step_seconds or cell_step_seconds)


class ApproachResult(Strict):
    approach: str
    planner: str
    status: str
    makespan: Optional[float]
    makespan_as_planned: Optional[float] = None
    lower_bound: Optional[float]
    solve_seconds: float
    time_unit: str
    note: Optional[str] = None
    makespan_unconstrained: Optional[float] = None


class ComparisonArtifact(Artifact):
    schema_: Literal["layup.comparison/1"] = Field("layup.comparison/1", alias="schema")
    results: list[ApproachResult]
    clearance_mm: Optional[float] = None
    unconstrained_optimum: Optional[Unconstrained] = None


# --------------------------------------------------------------------------- simulation.json


class PlacementError(Strict):
    mean: float
    max: float


class PlyOutcome(Strict):
    name: str
    max_sag_mm: float
    max_strain: float
    breakaway: bool
    placement_error_mm: PlacementError
    placement_error_on_stack_mm: Optional[PlacementError] = Field(
        None, description="the same against where each node belongs on the plies laid under it: its Mesh_3D "
        "node raised along the form's normal by stack_below_mm and half the ply's thickness (Mesh_3D lies on the "
        "tool surface); what the verdict judges")
    stack_below_mm: Optional[list[float]] = Field(
        None, description="per Mesh_3D node, plies.json's order: the thickness of the plies laid before it whose "
        "outline on the form holds the node (mm)")
    max_gripper_load_N: Optional[float] = None
    particles: Optional[int] = None
    fibre_deviation_deg: Optional[PlacementError] = Field(
        None, description="mean and max angle of the laid ply's fibre direction against its DIRECTION on the form")
    slide_mm: Optional[float] = Field(None, description="how far the ply moved after its last release")
    lost: bool = Field(False, description="the ply left the form")
    folded_triangles: Optional[int] = Field(None, description="triangles of real area lying turned over (a fold)")
    wrinkle_mm: Optional[float] = Field(None, description="the largest bulge off the form: how much higher above it "
                                        "a settled Mesh_3D node lies than its place (the plies below included)")
    settled_nodes_3d: Optional[list[Vec3]] = Field(
        None, description="settled position of every Mesh_3D node, part frame, mm, in plies.json's order")

    @property
    def placed(self) -> PlacementError:
        """The placement error the verdict judges: on the plies laid under it where known, else against Mesh_3D."""
        return self.placement_error_on_stack_mm or self.placement_error_mm


VerdictKind = Literal["lost", "breakaway", "slid", "placement", "fibre", "fold", "collision", "overrun"]


class VerdictReason(Strict):
    kind: VerdictKind
    ply: Optional[str] = None
    detail: str = Field(description="one line")


class Verdict(Strict):
    """Whether the simulated lay-up is one a cell could run: ``ok`` only when every check held."""

    status: Literal["ok", "failed"]
    reasons: list[VerdictReason] = Field(default_factory=list)

    @model_validator(mode="after")
    def _failed_iff_reasons(self):
        if (self.status == "failed") != bool(self.reasons):
            raise ValueError("a verdict is failed exactly when it gives reasons")
        return self

    def line(self) -> str:
        """One line for the terminal: ``verdict: ok`` or ``verdict: failed (3 reasons: …)``."""
        if self.status == "ok":
            return "verdict: ok"
        shown = "; ".join(f"{r.kind}{f' {r.ply}' if r.ply else ''}: {r.detail}" for r in self.reasons[:3])
        more = f"; and {len(self.reasons) - 3} more" if len(self.reasons) > 3 else ""
        return f"verdict: FAILED ({len(self.reasons)} reason{'s' if len(self.reasons) > 1 else ''}: {shown}{more})"


class RobotDistance(Strict):
    """The smallest distance between two robots over a simulation. It is looked for only up to a
    cap (``pipeline.physics.simulator.CLEARANCE_CAP_M``): robots that never came that close are
    recorded at the cap, at the first check's time, with no ``bodies``."""

    value: float = Field(description="mm; negative: links interpenetrated by that much")
    time: float = Field(description="simulated process time, s")
    bodies: Optional[list[str]] = Field(None, description="the two closest links, e.g. rob1/link_6, rob2/gripper")


class ClearanceSample(Strict):
    """The smallest robot–robot distance at one collision check (capped, see `RobotDistance`)."""

    time: float = Field(description="simulated process time, s")
    value: float = Field(description="mm, at most the cap")


class Collision(Strict):
    time: float = Field(description="simulated process time, s")
    bodies: list[str]


class SlotOverrun(Strict):
    action: str
    needed_s: float
    slot_s: float


class SimulationArtifact(Artifact):
    schema_: Literal["layup.simulation/1"] = Field("layup.simulation/1", alias="schema")
    plies: list[PlyOutcome]
    collisions: list[Collision]
    overruns: list[SlotOverrun] = Field(default_factory=list)
    process_seconds: float
    wall_seconds: float
    video: Optional[str]
    time_lapse: Optional[float] = None
    min_robot_distance_mm: Optional[RobotDistance] = None
    robot_clearance: list[ClearanceSample] = Field(
        default_factory=list, description="the smallest robot–robot distance at every collision check, capped")
    verdict: Optional[Verdict] = Field(None, description="None only in files made before verdicts existed")

    def worst(self, metric: Literal["sag", "placement"]) -> Optional[PlyOutcome]:
        """The ply with the largest sag or placement error (see :func:`worst_outcome`)."""
        return worst_outcome(self.plies, metric)


# --------------------------------------------------------------------------- trajectories.json


class ProgramEvent(Strict):
    time_s: float = Field(ge=0, description="process time, s")
    kind: Literal["grip", "release"]
    ply: str
    action: str = Field(description="the plan action's id: the pick that grips, the place that releases")


class RobotProgram(Strict):
    """One robot's program: where it stands, its joints, their positions at every sample, its events."""

    name: str
    urdf: str = Field(description="path of the copy of the robot's URDF, relative to the run folder")
    base_pose: Pose = Field(description="the URDF root in the cell frame (position mm)")
    joint_names: list[str] = Field(min_length=1, description="the linear axis first, then the arm's joints")
    positions: list[list[float]] = Field(description="one row per sample from t = 0: m (prismatic), rad (revolute)")
    events: list[ProgramEvent] = Field(default_factory=list)

    @model_validator(mode="after")
    def _rows(self):
        n = len(self.joint_names)
        bad = next((i for i, row in enumerate(self.positions) if len(row) != n), None)
        if bad is not None:
            raise ValueError(f"robot {self.name}: positions row {bad} has {len(self.positions[bad])} values "
                             f"for {n} joints")
        if any(b.time_s < a.time_s for a, b in zip(self.events, self.events[1:])):
            raise ValueError(f"robot {self.name}: events are not in time order")
        return self


class TrajectoriesArtifact(Artifact):
    """The robot program of a simulation (contract: ``trajectories.json``): replaying ``positions``
    at ``rate_hz`` in any URDF-reading simulator reproduces the robots' motion."""

    schema_: Literal["layup.trajectories/1"] = Field("layup.trajectories/1", alias="schema")
    rate_hz: float = Field(25.0, ge=25, description="samples per second")
    duration_s: float = Field(ge=0, description="the last sample's time, s: sample k is at k / rate_hz")
    robots: list[RobotProgram]

    @model_validator(mode="after")
    def _samples(self):
        names = [r.name for r in self.robots]
        if len(set(names)) != len(names):
            raise ValueError("robot names are not unique")
        expected = int(round(self.duration_s * self.rate_hz)) + 1
        for robot in self.robots:
            if len(robot.positions) != expected:
                raise ValueError(f"robot {robot.name}: {len(robot.positions)} samples, but {self.duration_s:g} s "
                                 f"at {self.rate_hz:g} Hz make {expected}")
        return self

    def robot(self, name: str) -> RobotProgram:
        """The program of robot ``name``; NotFound when there is none."""
        found = next((r for r in self.robots if r.name == name), None)
        if found is None:
            raise NotFound("robot", name, "trajectories.json")
        return found


# --------------------------------------------------------------------------- sweep.json


class SweepEngine(Strict):
    """What ran a study's points."""

    address: Optional[str] = Field(None, description="the Ray cluster joined (--address); None: a local instance "
                                   "the command started for itself")
    cpus: Optional[float] = Field(None, description="the CPUs Ray saw; None when no point needed Ray")
    workers: Optional[int] = Field(None, description="points run at once at most; None when no point needed Ray")
    start_seconds: Optional[float] = Field(None, description="wall time of starting or joining Ray (ray.init)")
    ray_version: Optional[str] = None


class SweepPoint(Strict):
    """One point of a study: an ordinary run folder, what it ended with and the figures it is compared by."""

    plybook: str = Field(description="as the study's plybooks list gives it (relative to the study file)")
    cell: str = Field(description="as the study's cells list gives it; bundled:cells/default.yaml when none")
    approach: ApproachName
    options: dict[str, Any] = Field(default_factory=dict, description="every run option the study sets, as written")
    run: str = Field(description="the point's run folder, relative to the study folder")
    exit_status: int = Field(description="as `layup run` would exit: 0 done, 2 bad input, 3 infeasible, 4 a missing "
                             "tool, 5 the worker died twice, 1 a fault in layup")
    reason: Optional[str] = Field(None, description="one line; None exactly when exit_status is 0")
    verdict: Optional[Verdict] = Field(None, description="simulation.json's, or None when not simulated")
    makespan: Optional[float] = Field(None, description="plan.json's, in time_unit")
    lower_bound: Optional[float] = None
    time_unit: Optional[Literal["step", "s"]] = None
    plan_status: Optional[str] = None
    unconstrained_optimum: Optional[float] = Field(None, description="the makespan without the robots' conflicts")
    plies: Optional[int] = None
    robots: Optional[int] = Field(None, description="robots in the cell")
    placement_error_mm: Optional[PlacementError] = Field(
        None, description="the worst ply's mean and the worst ply's max over the simulated plies")
    collisions: Optional[int] = Field(None, description="robot–robot collision episodes in the simulation")
    min_robot_distance_mm: Optional[float] = None
    wall_seconds: float = Field(ge=0, description="the point's wall time in this sweep")
    skipped: bool = Field(False, description="found current (every stage and the report): no task was run")
    inputs: list[InputRef] = Field(default_factory=list, description="the plybook, cell and materials it was made from")

    @model_validator(mode="after")
    def _reason_iff_failed(self):
        if (self.exit_status == 0) != (self.reason is None):
            raise ValueError("a point has a reason exactly when its exit status is not 0")
        return self


class SweepArtifact(Artifact):
    """``sweep.json``: a study's points (`layup sweep`), written again after every finished point."""

    schema_: Literal["layup.sweep/1"] = Field("layup.sweep/1", alias="schema")
    study: str = Field(description="the study file")
    status: Literal["running", "done", "interrupted"]
    planned: int = Field(ge=0, description="points in the study")
    engine: SweepEngine = Field(default_factory=SweepEngine)
    wall_seconds: float = Field(ge=0)
    points: list[SweepPoint] = Field(description="the finished points, in the study's order")

    @model_validator(mode="after")
    def _points(self):
        runs = [p.run for p in self.points]
        if len(set(runs)) != len(runs):
            raise ValueError("two points share a run folder")
        if len(self.points) > self.planned:
            raise ValueError(f"{len(self.points)} points finished of {self.planned} planned")
        if self.status == "done" and len(self.points) != self.planned:
            raise ValueError(f"status done with {len(self.points)} of {self.planned} points")
        return self


def worst_outcome(outcomes, metric: Literal["sag", "placement"]) -> Optional[PlyOutcome]:
    """Of ``outcomes`` (PlyOutcome), the one with the largest ``max_sag_mm`` (``"sag"``) or
    placement error's max (``"placement"``, `PlyOutcome.placed`); None when there are none."""
    key = (lambda o: o.max_sag_mm) if metric == "sag" else (lambda o: o.placed.max)
    return max(outcomes, key=key, default=None)
