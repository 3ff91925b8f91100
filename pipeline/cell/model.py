"""The cell file (YAML or JSON) and the gripper library, as pydantic models.

Owns: the cell file's specs (``CellFile`` and its parts), the gripper library, the loaded
:class:`Cell` (its lookups by name raise :class:`NotInCell`, naming what was missed) and
:func:`load_cell` (``DEFAULT_CELL``: the bundled default, through ``pipeline.resources``).
Hands on: the specs every other module of the package reads; the cell's ``sha256`` and
``files()`` for the stages' input records.

Frames: the cell frame C has x along the robots' linear axes (and the mold
axis), y across, z up; lengths are mm, angles degrees. The pick table sits at
low x, the mold at high x. Paths in a cell file are relative to the file.

A cell is loaded once and never changed by the algorithms (pinocchio's
model/data split): everything that varies lives apart.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Literal, Optional, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from pipeline.errors import BadInput, validation_fault
from pipeline.resources import default_cell

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class NotInCell(BadInput):
    """A robot or gripper name that the cell (or its gripper library) does not have (exit 2)."""


class Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PoseSpec(Spec):
    position: Vec3 = Field(description="mm, cell frame")
    rpy_deg: Vec3 = (0.0, 0.0, 0.0)


class GripperSpec(Spec):
    """One gripper of the library. Sources for the figures go in ``source``."""

    name: str
    kind: Literal["snake", "needle", "electroadhesive", "bernoulli"]
    method: Literal["vacuum", "volume_flow", "needles", "electrostatic"]
    length_mm: float = Field(gt=0, description="footprint along the gripper's long axis")
    width_mm: float = Field(gt=0)
    deformable: bool = Field(description="follows a single curvature along its long axis")
    min_bend_radius_mm: Optional[float] = Field(None, gt=0, description="smallest radius a deformable gripper can take")
    weight_kg: float = Field(gt=0)
    load_capacity_kg: float = Field(gt=0)
    holding_force_N: float = Field(gt=0, description="peel/shear force the grip holds on fabric before it lets go")
    air_permeable_ok: bool = Field(description="can it hold an air-permeable fabric? (vacuum: no; volume flow, needles: yes)")
    families: list[str] = Field(description="handling classes it may touch: DRY_FABRIC, PREPREG")
    pick_seconds: float = Field(gt=0)
    place_seconds: float = Field(gt=0)
    source: str


class GripperLibrary(Spec):
    schema_: Literal["layup.grippers/1"] = Field(alias="schema")
    grippers: list[GripperSpec]

    @model_validator(mode="after")
    def _unique(self):
        names = [g.name for g in self.grippers]
        if len(set(names)) != len(names):
            raise ValueError("gripper names are not unique")
        return self

    def get(self, name: str, *, file: Optional[Path] = None) -> GripperSpec:
        """The gripper ``name``; NotInCell naming it (and the library's ``file``) when there is none."""
        for gripper in self.grippers:
            if gripper.name == name:
                return gripper
        raise NotInCell(f"no gripper {name!r} in the gripper library", file=file)


class TableSpec(Spec):
    center: Vec2 = Field(description="table top centre, cell frame, mm")
    top_z: float = Field(description="height of the table top, mm")
    size: Vec2 = Field(description="[along x, along y], mm")
    spot: Vec2 = Field(description="where each ply's minimum-rectangle centre is laid, cell frame, mm (a ply "
                      "that would reach over the table's edge there but fits on it is moved in just far enough)")


class MoldSpec(Spec):
    """Where the tool surface fitted from the plybook is put, and how it is extended."""

    placement: Union[Literal["auto"], PoseSpec] = Field(
        "auto",
        description="auto: tool axis along cell x, surface normal at the plies' centre up, that centre at `center`; "
        "or an explicit X_CP (the part frame in the cell)",
    )
    center: Vec3 = Field(description="auto placement: where the centre of the plies' 3-D extent goes, mm")
    margin_mm: float = Field(300.0, ge=0, description="tool surface extended beyond the plies by this much")
    thickness_mm: float = Field(40.0, gt=0)


class AxisSpec(Spec):
    """The linear axis a robot rides on (a prismatic joint in its URDF)."""

    joint: str = Field(description="name of the prismatic joint in the URDF")
    travel_mm: Vec2 = Field(description="[min, max] carriage position along the rail")
    velocity_mm_s: float = Field(gt=0)
    acceleration_mm_s2: float = Field(gt=0)


class SecondBarSpec(Spec):
    """A second gripper on a robot's tool: a bar of the library parallel to its first one, on a cross
    slide (a third grip for a ply whose shape two bars do not hold, an L's leg: `pipeline.cell.candidates`).
    It slides out over the ply when the pick's descent begins and back in above the first bar when the ply
    is released; a guided stroke along the TCP's z and a swivel about its own axis let it settle onto a
    curved form beside the first bar."""

    gripper: str = Field(description="the second bar (a name in the library)")
    reach_mm: Vec2 = Field((150.0, 1100.0), description="[min, max] distance of its centre line from the first bar's, flat")
    stroke_mm: float = Field(150.0, ge=0, description="how far it gives along the TCP's z either way, from the first bar's plane")
    swivel_deg: float = Field(30.0, ge=0, description="how far it tilts about its own axis from the first bar")
    weight_kg: float = Field(25.0, ge=0, description="the slide, its stroke and swivel, without the bar")

    @model_validator(mode="after")
    def _reach(self):
        if not 0 < self.reach_mm[0] <= self.reach_mm[1]:
            raise ValueError("reach_mm must be a least and a largest distance, 0 < least <= largest")
        return self


class RobotSpec(Spec):
    name: str
    urdf: str = Field(description="path to the URDF, relative to the cell file")
    base: PoseSpec = Field(description="the rail's origin in the cell frame; the rail runs along this frame's x")
    axis: AxisSpec
    tcp_link: str = Field(description="URDF link at the gripper flange / tool centre point")
    grippers: list[str] = Field(min_length=1, description="grippers mounted on this robot (names in the library)")
    home_joints: Optional[list[float]] = Field(None, description="arm joints (rad) at rest, for IK warm starts")
    second_bar: Optional[SecondBarSpec] = Field(None, description="a second bar on the robot's tool (SecondBarSpec)")


class AssignSpec(Spec):
    """Rules of the gripper assignment (stage 2); each can be changed per cell."""

    overhang_bending_lengths: float = Field(
        2.0, ge=0,
        description="a ply may reach this many of its material's bending lengths c (Peirce: c = (G/(m_A g))^(1/3)) "
        "beyond each end of a gripper along its long axis, and (single gripper) beyond each long side: an unheld "
        "flap is a cantilever of the fabric, and one of length 2c already droops 41.5° (the ASTM D1388 test "
        "condition). It also bounds the flap beyond a team's bar (how far in from its rim the bar sits). 3 "
        "lets one bar take wider plies and more parts through, but on issue 12's corpora one bar's side flaps of "
        "113-165 mm folded on a concave tool where two bars had laid the plies (README, \"One bar for wider "
        "plies\")",
    )
    spare_overhang_bending_lengths: float = Field(
        3.0, ge=0,
        description="a ply that only a team takes (too wide for one bar by overhang_bending_lengths) is also "
        "offered to one robot alone when it fits with this overhang (by Peirce 3c droops about 70°, short of the 77° "
        "of a flap that folds, fold_flap_bending_lengths): that option is the team's spare, which the plan takes "
        "only when every team layout of the ply is unsafe (on a narrow ply the two wrists meet). Made the size rule "
        "for every ply, 3 put one bar where two had laid plies well on a concave tool, and they folded (README, "
        "\"One bar for wider plies\"); as a spare it lays plies that a team cannot lay at all. No more than "
        "overhang_bending_lengths: no spare",
    )
    fold_flap_bending_lengths: float = Field(
        3.5, gt=0,
        description="a grip layout that leaves a flap of the ply unheld (beyond the grips' hull) longer than this many "
        "bending lengths c is expected to fold when laid: such a cantilever droops about 77° (Peirce), hanging "
        "nearly straight down, so its tip meets the form under its root and the flap folds under. Simulated on "
        "issue 12's corpus (seeds 7000-7015, 71 plies laid before this rule), the 5 plies laid with a flap over 3.5c "
        "folded and none under 3.4c; on parts it had not seen (seeds 8000-8015, 47 plies laid with it), all 6 over "
        "3.5c folded and 3 of the 41 under it. The assignment puts a team's other layout first when it keeps "
        "within this (when none does, the shortest flap), and warns of a ply whose every layout leaves such a flap",
    )
    single_side_band_mm: float = Field(
        100.0, ge=0,
        description="a robot whose rail lies on the other side of the mold's centre line than a ply's drop "
        "centre (by more than this) is offered the ply alone only when no robot on the ply's side can take it "
        "(its arm would reach across into the other robot's side); 100 mm: less than the radius of the "
        "wrist housing, so within the band neither robot really crosses",
    )
    rim_inset: float = Field(
        0.075, ge=0, lt=0.5,
        description="team option: each gripper's centre line this fraction of the span in from its rim",
    )
    min_coverage: float = Field(0.6, gt=0, le=1, description="fraction of a gripper's footprint that must lie on the ply")
    min_team_spacing_mm: float = Field(
        600.0, ge=0,
        description="a team's two grip centres at least this far apart (flat): the wrists sit above them, and two "
        "robots reaching in from opposite rails meet wrist to wrist when closer (measured in the bundled cell: grips "
        "305 mm apart put the wrists 70 mm into each other at the drop, 480 mm apart left 57 mm); closer rims get "
        "their bars staggered along them as far as the bars' length allows (`pipeline.cell.candidates.stagger`). "
        "The plan's conflict measurement checks every team's own clearance",
    )
    holding_safety: float = Field(
        2.0, ge=1, description="a gripper's holding force must be this many times its share of the ply's weight"
    )
    gap_mm: float = Field(
        3.0, gt=0, description="largest gap between a straight gripper edge (rigid gripper, or any across its width) and a curved ply"
    )


class ToleranceSpec(Spec):
    """What a laid ply and a run may deviate by before the simulation's verdict fails (mm, degrees, s).

    Defaults: the ±2 mm / ±3° that industrial preforming asks of a draped ply (mean placement
    error against Mesh_3D and fibre deviation), 5 mm for its worst node; a ply that moves more
    than ``slide_mm`` after its last release has slid; one whose mean error exceeds ``lost_mm``
    (or that left the form) is lost; a motion may overrun its slot by ``overrun_s``."""

    placement_mean_mm: float = Field(2.0, gt=0)
    placement_max_mm: float = Field(5.0, gt=0)
    fibre_deg: float = Field(3.0, gt=0)
    slide_mm: float = Field(5.0, gt=0)
    lost_mm: float = Field(100.0, gt=0)
    overrun_s: float = Field(0.5, ge=0)


DEFAULT_CLEARANCE_MM = 50.0
"""The default of `CellFile.clearance_mm`."""


class CellFile(Spec):
    schema_: Literal["layup.cell/1"] = Field(alias="schema")
    name: str
    step_seconds: float = Field(gt=0, description="one abstract plan step, in seconds, when a plan in steps is played")
    clearance_mm: float = Field(
        DEFAULT_CLEARANCE_MM, gt=0,
        description="the smallest distance two robots (every link, grippers included, and the plies they hold) "
                    "may come to each other: the plan keeps it, the simulation's verdict fails a run whose robots "
                    "come closer",
    )
    gripper_library: str = Field(description="path to the gripper library, relative to the cell file")
    approach_mm: float = Field(100.0, ge=0, description="approach offset above pick and drop poses")
    laydown: bool = Field(
        False,
        description="a two-robot team lays its ply down along the form (first contact, then each gripper outward "
                    "along the surface: pipeline/cell/laydown.py) instead of lowering it straight onto its drop "
                    "poses; the plan's durations, the rehearsal and the simulation all follow it",
    )
    table: TableSpec
    mold: MoldSpec
    robots: list[RobotSpec] = Field(min_length=1)
    assign: AssignSpec = Field(default_factory=AssignSpec)
    tolerances: ToleranceSpec = Field(default_factory=ToleranceSpec)

    @model_validator(mode="after")
    def _unique_robots(self):
        names = [r.name for r in self.robots]
        if len(set(names)) != len(names):
            raise ValueError("robot names are not unique")
        return self


class Cell:
    """A loaded cell: the file's content, its folder, the resolved gripper library."""

    def __init__(self, path: Path, spec: CellFile, library: GripperLibrary):
        self.path = path
        self.spec = spec
        self.library = library

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def sha256(self) -> str:
        """Hex sha256 of the cell file's bytes (what an assignment records of its cell)."""
        with open(self.path, "rb") as handle:
            return hashlib.file_digest(handle, "sha256").hexdigest()

    def resolve(self, relative: str) -> Path:
        return (self.path.parent / relative).resolve()

    def robot(self, name: str) -> RobotSpec:
        """The robot ``name``; NotInCell naming it and the cell file when the cell has none."""
        for robot in self.spec.robots:
            if robot.name == name:
                return robot
        raise NotInCell(f"no robot {name!r} in the cell", file=self.path)

    def gripper(self, name: str) -> GripperSpec:
        """The gripper ``name`` of the library; NotInCell naming it and the library file when absent."""
        return self.library.get(name, file=self.resolve(self.spec.gripper_library))

    def holding_force_N(self, grip) -> float:
        """What a grip (an artifact's `Grip`) holds before it lets go: its gripper's ``holding_force_N``,
        and its second bar's when it has one."""
        held = self.gripper(grip.gripper).holding_force_N
        if grip.second_bar is not None:
            held += self.gripper(grip.second_bar.gripper).holding_force_N
        return held

    def files(self) -> list[Path]:
        """Every file the cell is made of (for input hashes)."""
        paths = [self.path, self.resolve(self.spec.gripper_library)]
        paths += sorted({self.resolve(r.urdf) for r in self.spec.robots})
        return paths


DEFAULT_CELL = default_cell()
"""The bundled default cell file (``pipeline.resources.default_cell``)."""


def _read_mapping(path: Path) -> dict:
    if not path.is_file():
        raise BadInput("not found", file=path)
    try:
        text = path.read_text()
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, yaml.YAMLError) as error:
        raise BadInput(f"cannot be read: {str(error).splitlines()[0]}", file=path) from None
    if not isinstance(data, dict):
        raise BadInput("is not a mapping of fields", file=path)
    return data


def _validate(model, data: dict, path: Path):
    try:
        return model.model_validate(data)
    except ValidationError as error:
        raise BadInput(validation_fault(error), file=path) from None


def load_cell(path: Optional[Path] = None) -> Cell:
    """Load and check a cell file and its gripper library; errors name the file and the field."""
    path = Path(path or DEFAULT_CELL).resolve()
    spec = _validate(CellFile, _read_mapping(path), path)
    library_path = (path.parent / spec.gripper_library).resolve()
    library = _validate(GripperLibrary, _read_mapping(library_path), library_path)
    known = {g.name for g in library.grippers}
    for index, robot in enumerate(spec.robots):
        for gripper in robot.grippers:
            if gripper not in known:
                raise BadInput(f"field robots.{index}.grippers: {gripper!r} is not in {spec.gripper_library}", file=path)
        if robot.second_bar is not None and robot.second_bar.gripper not in known:
            raise BadInput(f"field robots.{index}.second_bar.gripper: {robot.second_bar.gripper!r} is not in "
                           f"{spec.gripper_library}", file=path)
        if not (path.parent / robot.urdf).is_file():
            raise BadInput(f"field robots.{index}.urdf: {robot.urdf} not found", file=path)
    return Cell(path, spec, library)
