"""Stage 5, ``layup report RUN``: the review page (report.html) from every artifact present.

Each artifact is read through its model with its recorded inputs checked (a
stale one is refused, exit 2); only plies.json must exist, unless the run
stopped (``stopped``: ``layup run`` writes the page of a run that ended early,
with where and why). The page lists the files and hashes it was made from.
"""

from __future__ import annotations

from datetime import datetime, timezone
from pathlib import Path
from typing import Optional

from pydantic import BaseModel

from pipeline.artifacts import (
    AssignmentArtifact,
    ComparisonArtifact,
    DependenciesArtifact,
    PlanArtifact,
    PliesArtifact,
    SimulationArtifact,
)
from pipeline.errors import BadInput
from pipeline.report.page import RunArtifacts, Source, Stop, render_page
from pipeline.runfiles import load_artifact, recorded_path, sha256_file, staged_outputs

PAGE = "report.html"
HASSE_SVG = "hasse.svg"


def run(run_dir: Path, stopped: Optional[Stop] = None) -> Path:
    """Write ``run_dir/report.html`` atomically from every artifact present; return its path.

    Raises BadInput when plies.json is missing or an artifact breaks its model, StaleInput when an
    artifact's recorded inputs have changed since it was made (then no report.html is left behind).
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise BadInput("no such run folder; run `layup parse PLYBOOK -o RUN` first", file=run_dir)
    # Staged: a refused input also removes an older report.html, so no page outlives its artifacts.
    with staged_outputs(run_dir, PAGE) as outputs:
        made = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        outputs.write(PAGE, render_page(collect(run_dir, stopped), generated=made))
    return run_dir / PAGE


def collect(run_dir: Path, stopped: Optional[Stop] = None) -> RunArtifacts:
    """Every artifact present in ``run_dir``, loaded through its model with its inputs checked."""
    sources: list[Source] = []

    def load(name: str, model: type[BaseModel], hint: str, required: bool = False) -> Optional[BaseModel]:
        path = run_dir / name
        if not required and not path.is_file():
            return None
        # Inputs are recorded relative to the run folder, also by files in its subfolders (plans/).
        artifact = load_artifact(path, model, stage_hint=hint, run_dir=run_dir)
        sources.append(Source(name, sha256_file(path), artifact.schema_,
                              f"{artifact.producer.stage} {artifact.producer.version}"))
        return artifact

    plies = load("plies.json", PliesArtifact, "layup parse PLYBOOK", required=stopped is None)
    dependencies = load("dependencies.json", DependenciesArtifact, "layup parse PLYBOOK")
    if (run_dir / HASSE_SVG).is_file():
        sources.append(Source(HASSE_SVG, sha256_file(run_dir / HASSE_SVG)))
    assignment = load("assignment.json", AssignmentArtifact, "layup assign RUN")
    plan = load("plan.json", PlanArtifact, "layup plan RUN")
    comparison = load("comparison.json", ComparisonArtifact, "layup plan RUN --compare")
    plans = {}
    for path in sorted((run_dir / "plans").glob("*.json")):
        plans[path.stem] = load(path.relative_to(run_dir).as_posix(), PlanArtifact, "layup plan RUN --compare")
    simulation = load("simulation.json", SimulationArtifact, "layup simulate RUN")
    video = None
    if simulation is not None and simulation.video and (run_dir / simulation.video).is_file():
        video = simulation.video
        sources.append(Source(video, sha256_file(run_dir / video)))

    return RunArtifacts(
        run=recorded_path(run_dir, Path.cwd()),
        plies=plies,
        dependencies=dependencies,
        assignment=assignment,
        plan=plan,
        comparison=comparison,
        plans=plans,
        simulation=simulation,
        video=video,
        sources=sources,
        stopped=stopped,
    )
