"""Stage 2, assign: plies.json + a cell → assignment.json.

Place the mold in the cell, choose for every ply its gripper options (a single
robot or a two-robot team), compute the pick and drop poses and check that the
robots reach them (pinocchio IK), and rehearse each team layout on a coarse cloth
(``pipeline.physics.grasps``): those that tear the ply away are dropped, the others
ranked. The work is in ``pipeline.cell.assign``.

A ply with no option makes the stage fail with exit 3 (``Infeasible``), naming
every such ply and its reason, and writing nothing: a failing stage leaves no
artifact. ``pipeline.cell.assign.assign`` returns the full result, reasons
included, for whoever wants to inspect it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from pipeline import resources
from pipeline.artifacts import AssignmentArtifact, CellRef, MoldInfo, PliesArtifact, Pose, Producer
from pipeline.cell.assign import assign
from pipeline.cell.model import load_cell
from pipeline.cell.model import Cell
from pipeline.errors import BadInput, Infeasible
from pipeline.physics.grasps import rehearse_option
from pipeline.progress import ProgressFn
from pipeline.runfiles import input_ref, load_artifact, sha256_file, staged_outputs


def cell_name(cell: Optional[Path]) -> str:
    """How the assignment names its cell: ``bundled:cells/…`` for a shipped one, else its absolute path
    (``resources.resolve_name`` reads it back)."""
    path = Path(cell) if cell is not None else resources.default_cell()
    return resources.bundled_name(path) or str(path.resolve())


def params(cell: Optional[Path]) -> dict:
    """The options assignment.json records (``layup run`` compares them to skip)."""
    return {"cell": cell_name(cell)}


def recorded_cell(assignment: AssignmentArtifact, assignment_path: Path) -> Cell:
    """The cell ``assignment`` was made in, as it recorded it; BadInput when the file is gone or
    has changed since (no other cell is ever taken in its place)."""
    if not assignment.cell.path:
        raise BadInput("records no cell file; rerun `layup assign`", file=assignment_path)
    path = resources.resolve_name(assignment.cell.path)
    if not path.is_file():
        raise BadInput(f"cell file {assignment.cell.path} not found; rerun `layup assign`", file=assignment_path)
    if sha256_file(path) != assignment.cell.sha256:
        raise BadInput(f"cell file {assignment.cell.path} changed since the assignment; rerun `layup assign`",
                       file=assignment_path)
    return load_cell(path)


def run(run_dir: Path, cell: Optional[Path] = None, progress: Optional[ProgressFn] = None) -> AssignmentArtifact:
    """Assign grippers for the plies of ``run_dir`` in ``cell`` (default: the bundled default cell)."""
    run_dir = Path(run_dir)
    plies_path = run_dir / "plies.json"
    plies = load_artifact(plies_path, PliesArtifact, stage_hint="layup parse")
    for material in plies.materials:   # what the assignment's rules and every later stage work with
        material.require("areal_weight_kg_m2", "thickness_mm", "air_permeable", "bending_rigidity_Nm", "max_strain",
                         "friction", "tack_Pa", stage="assign", file=plies_path)
    recorded = params(cell)
    loaded = load_cell(resources.resolve_name(recorded["cell"]))
    with staged_outputs(run_dir, "assignment.json") as out:
        result = assign(plies, loaded, progress=progress, rehearse=rehearse_option)
        if result.infeasible:
            listing = "; ".join(f"{p.name!r}: {p.infeasible_reason}" for p in result.infeasible)
            raise Infeasible(f"{len(result.infeasible)} of {len(result.plies)} plies have no gripper option: {listing}",
                             file=plies_path, plies={p.name: p.infeasible_reason for p in result.infeasible})
        X_CP = result.mold.X_CP
        artifact = AssignmentArtifact(
            producer=Producer(stage="assign"),
            inputs=[input_ref(plies_path, run_dir)] + [input_ref(path, run_dir) for path in loaded.files()],
            params=recorded,
            cell=CellRef(name=loaded.name, sha256=loaded.sha256, path=recorded["cell"]),
            robots=result.robots,
            part_pose=Pose(position=X_CP[:3, 3].tolist(), rotation=X_CP[:3, :3].tolist()),
            mold=MoldInfo(**result.mold.info()),
            plies=result.plies,
            warnings=result.warnings,
        )
        out.write_artifact("assignment.json", artifact)
    return artifact
