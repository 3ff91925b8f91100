"""Stage 2, assign: plies.json + a cell → assignment.json.

Place the mold in the cell, choose for every ply its gripper options (a single
robot or a two-robot team), compute the pick and drop poses and check that the
robots reach them (pinocchio IK). The work is in ``pipeline.cell.assign``.

A ply with no option makes the stage fail with exit 3 (``Infeasible``), naming
every such ply and its reason, and writing nothing: a failing stage leaves no
artifact. ``pipeline.cell.assign.assign`` returns the full result, reasons
included, for whoever wants to inspect it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from pipeline.artifacts import AssignmentArtifact, CellRef, MoldInfo, PliesArtifact, Pose, Producer
from pipeline.cell.assign import assign
from pipeline.cell.model import DEFAULT_CELL, load_cell
from pipeline.errors import Infeasible
from pipeline.runfiles import input_ref, load_artifact, staged_outputs
from pipeline.progress import ProgressFn


def run(run_dir: Path, cell: Optional[Path] = None, progress: Optional[ProgressFn] = None) -> AssignmentArtifact:
    """Assign grippers for the plies of ``run_dir`` in ``cell`` (default cells/default.yaml)."""
    run_dir = Path(run_dir)
    plies_path = run_dir / "plies.json"
    plies = load_artifact(plies_path, PliesArtifact, stage_hint="layup parse")
    cell_path = Path(cell or DEFAULT_CELL).resolve()
    loaded = load_cell(cell_path)
    with staged_outputs(run_dir, "assignment.json") as out:
        result = assign(plies, loaded, progress=progress)
        if result.infeasible:
            listing = "; ".join(f"{p.name!r}: {p.infeasible_reason}" for p in result.infeasible)
            raise Infeasible(f"{len(result.infeasible)} of {len(result.plies)} plies have no gripper option: {listing}", file=plies_path)
        X_CP = result.mold.X_CP
        artifact = AssignmentArtifact(
            producer=Producer(stage="assign"),
            inputs=[input_ref(plies_path, run_dir)] + [input_ref(path, run_dir) for path in loaded.files()],
            params={"cell": str(cell_path)},
            cell=CellRef(name=loaded.name, sha256=loaded.sha256, path=str(cell_path)),
            robots=result.robots,
            part_pose=Pose(position=X_CP[:3, 3].tolist(), rotation=X_CP[:3, :3].tolist()),
            mold=MoldInfo(**result.mold.info()),
            plies=result.plies,
        )
        out.write_artifact("assignment.json", artifact)
    return artifact
