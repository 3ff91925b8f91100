"""One point of a study: `layup run` into its folder, what it ended with, the figures it is compared by.

No Ray here: the engine hands :func:`run_point` to Ray as a task (it runs in a worker process),
and the sweep stage reads a current point's :func:`figures` without running it.

API::

    outcome = run_point("/abs/part.xml", "/abs/study/part/default-optimal", {"approach": "optimal", ...})
    outcome["exit_status"], outcome["reason"], outcome["wall_seconds"], outcome["makespan"], ...
    figures(run_dir)      # the SweepPoint fields a finished run folder gives (verdict, makespan, ...)
    load(run_dir / "plan.json", PlanArtifact)   # an artifact, or None when absent or unreadable
"""

from __future__ import annotations

import time
import traceback
from pathlib import Path
from typing import Optional

from pydantic import BaseModel, ValidationError

from pipeline.artifacts import AssignmentArtifact, PlanArtifact, PliesArtifact, SimulationArtifact
from pipeline.errors import LayupError
from pipeline.runfiles import write_atomic

FAULT_FILE = "traceback.txt"
"""Where a point that ended in a fault of layup (exit 1) keeps its traceback, in its run folder."""


def run_point(plybook: str, run_dir: str, kwargs: dict) -> dict:
    """Run the point (``pipeline.stages.whole.run(plybook, run_dir, **kwargs)``) and return its
    outcome: ``exit_status`` and ``reason`` as `layup run` would end, ``wall_seconds`` and, when it
    went through, its :func:`figures`. Layup's own errors are the point's outcome; any other
    exception is a fault of layup, recorded with exit 1 and its traceback kept in the run folder,
    so that the study goes on."""
    from pipeline.stages import whole

    started = time.perf_counter()
    run_path = Path(run_dir)
    exit_status, reason = 0, None
    (run_path / FAULT_FILE).unlink(missing_ok=True)  # an earlier fault's, if any
    try:
        whole.run(Path(plybook), run_path, **kwargs)
    except LayupError as error:
        exit_status, reason = error.exit_code, error.line()
    except Exception as error:  # noqa: BLE001 — the study's boundary, as the CLI's user_errors is a command's
        write_atomic(run_path / FAULT_FILE, traceback.format_exc())
        first = (str(error).strip().splitlines() or [""])[0][:300]
        exit_status, reason = 1, f"fault in layup: {type(error).__name__}: {first} (traceback in {FAULT_FILE})"
    outcome = {"exit_status": exit_status, "reason": reason, "wall_seconds": round(time.perf_counter() - started, 3)}
    if exit_status == 0:
        outcome.update(figures(run_path))
    return outcome


def load(path: Path, model: type[BaseModel]) -> Optional[BaseModel]:
    """The artifact at ``path``, or None when it is absent or does not load through ``model``."""
    if not path.is_file():
        return None
    try:
        return model.model_validate_json(path.read_bytes())
    except ValidationError:
        return None


def figures(run_dir: Path) -> dict:
    """The figures a run folder that went through gives, as ``SweepPoint`` fields (JSON values):
    the verdict, the plan's makespan, bound, status and unconstrained optimum, the plies and robots,
    the worst ply's mean and max placement error, the robot–robot collision episodes and the
    closest approach. A figure whose artifact is absent is None."""
    run_dir = Path(run_dir)
    plies = load(run_dir / "plies.json", PliesArtifact)
    assignment = load(run_dir / "assignment.json", AssignmentArtifact)
    plan = load(run_dir / "plan.json", PlanArtifact)
    sim = load(run_dir / "simulation.json", SimulationArtifact)
    robots = set(assignment.robots) if assignment else set()
    out = {
        "plies": len(plies.plies) if plies else None,
        "robots": len(robots) if assignment else None,
        "makespan": plan.makespan if plan else None,
        "lower_bound": plan.lower_bound if plan else None,
        "time_unit": plan.time_unit if plan else None,
        "plan_status": plan.status if plan else None,
        "unconstrained_optimum": plan.unconstrained_optimum.makespan if plan and plan.unconstrained_optimum else None,
        "verdict": None, "placement_error_mm": None, "collisions": None, "min_robot_distance_mm": None,
    }
    if sim is not None:
        out["verdict"] = sim.verdict.model_dump() if sim.verdict else None
        if sim.plies:
            out["placement_error_mm"] = {"mean": max(p.placed.mean for p in sim.plies),
                                         "max": max(p.placed.max for p in sim.plies)}
        out["collisions"] = sum(robot_pair(c.bodies, robots) for c in sim.collisions)
        out["min_robot_distance_mm"] = sim.min_robot_distance_mm.value if sim.min_robot_distance_mm else None
    return out


def robot_pair(bodies: list[str], robots: set[str]) -> bool:
    """True when a collision episode's ``bodies`` (``robot/link`` names) are links of two robots."""
    return len({b.split("/")[0] for b in bodies if "/" in b and b.split("/")[0] in robots}) == 2
