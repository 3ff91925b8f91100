"""Stage 3, plan: assignment.json + dependencies.json (+ plies.json for geometry) → plan.json, pddl/.

Schedule the lay-up for the robot team by one approach (``pipeline.planning``):
``traditional`` (plybook order, no planner), ``simple`` / ``parallel`` (the
reference's sequential PDDL, ENHSP or Kairos), ``temporal`` (PDDL 2.1, Kairos)
or ``optimal`` (CP-SAT, proven minimum). ``pddl/domain.pddl`` and
``pddl/problem.pddl`` are what unified-planning's writer makes of the solved
problem, ``pddl/names.json`` maps their object names to plies and robots; for
``traditional`` and ``optimal``, which solve no PDDL, they hold the temporal
model of the same instance. With ``compare`` every other approach runs too
(its default planner): ``plans/<approach>.json`` and ``comparison.json``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

from pipeline.artifacts import (
    APPROACHES,
    ApproachResult,
    AssignmentArtifact,
    ComparisonArtifact,
    DependenciesArtifact,
    PlanArtifact,
    PliesArtifact,
    Producer,
)
from pipeline.errors import BadInput, LayupError
from pipeline.planning import pddl
from pipeline.planning.build import build_instance, plan_actions
from pipeline.planning.engines import engine_for
from pipeline.planning.solve import PlanOutcome, plan
from pipeline.progress import ProgressFn, progress_or_silent
from pipeline.runfiles import input_ref, load_artifact, staged_outputs
from pipeline.stages.assign import recorded_cell

PDDL_FILES = ["pddl/domain.pddl", "pddl/problem.pddl", "pddl/names.json"]


def params(approach: str = "parallel", planner: Optional[str] = None, time_limit: float = 60.0,
           durations: str = "abstract", compare: bool = False) -> dict:
    """The options plan.json records (``layup run`` compares them to skip)."""
    return {"approach": approach, "planner": planner, "time_limit": time_limit, "durations": durations,
            "compare": compare}


def run(
    run_dir: Path,
    approach: str = "parallel",
    planner: Optional[str] = None,
    time_limit: float = 60.0,
    durations: str = "abstract",
    compare: bool = False,
    progress: Optional[ProgressFn] = None,
) -> PlanArtifact:
    """Plan the run in ``run_dir``; returns the plan of ``approach`` (also written as plan.json)."""
    run_dir = Path(run_dir)
    progress = progress_or_silent(progress)
    if approach not in APPROACHES:
        raise BadInput(f"unknown approach {approach!r} (one of {', '.join(APPROACHES)})")
    if not time_limit > 0:
        raise BadInput(f"--time-limit must be positive, not {time_limit:g}")
    engine_for(approach, planner)  # unknown / unsuitable / missing planner fails before any work

    instance, assignment, plies, cell, inputs = load_instance(run_dir, durations, progress=progress)
    recorded = params(approach, planner, time_limit, durations, compare)
    step_seconds = cell.spec.step_seconds if durations == "abstract" else None

    # With compare, the exact scheduler runs first: its proven optimum is then every other plan's lower bound
    order = [approach]
    if compare:
        others = [a for a in APPROACHES if a != approach]
        order = (["optimal"] if approach != "optimal" else []) + [approach] + [a for a in others if a != "optimal"]
    outcomes: dict[str, PlanOutcome] = {}
    failures: dict[str, str] = {}
    for name in order:
        progress(f"plan: {name}", 0, 1)
        if name == approach:
            outcomes[name] = plan(instance, approach, planner, time_limit)
        else:
            try:
                outcomes[name] = plan(instance, name, None, time_limit)
            except LayupError as error:
                failures[name] = error.line()
        progress(f"plan: {name}", 1, 1)
    main = outcomes[approach]

    def artifact(outcome: PlanOutcome) -> PlanArtifact:
        return PlanArtifact(
            producer=Producer(stage="plan"),
            inputs=inputs,
            params=recorded if outcome is main else {**recorded, "approach": outcome.approach, "planner": None},
            approach=outcome.approach,
            planner=outcome.planner,
            status=outcome.status,
            makespan=outcome.makespan,
            time_unit=instance.time_unit,
            solve_seconds=round(outcome.solve_seconds, 4),
            lower_bound=outcome.lower_bound,
            durations=durations,
            step_seconds=step_seconds,
            makespan_as_planned=outcome.makespan_as_planned,
            note=outcome.note,
            actions=plan_actions(outcome.schedule, assignment, plies),
        )

    also = PDDL_FILES + (["comparison.json"] + [f"plans/{a}.json" for a in APPROACHES] if compare else [])
    with staged_outputs(run_dir, "plan.json", also=also) as out:
        task = main.task or pddl.build_task(instance, "temporal")
        domain, problem, names = pddl.pddl_texts(task)
        out.write("pddl/domain.pddl", domain)
        out.write("pddl/problem.pddl", problem)
        out.write("pddl/names.json", json.dumps(names, indent=1))
        result = artifact(main)
        out.write_artifact("plan.json", result)
        if compare:
            for name, outcome in outcomes.items():
                out.write_artifact(f"plans/{name}.json", artifact(outcome))
            rows = []
            for name in APPROACHES:
                if name in outcomes:
                    o = outcomes[name]
                    rows.append(
                        ApproachResult(
                            approach=name,
                            planner=o.planner,
                            status=o.status,
                            makespan=o.makespan,
                            makespan_as_planned=o.makespan_as_planned,
                            lower_bound=o.lower_bound,
                            solve_seconds=round(o.solve_seconds, 4),
                            time_unit=instance.time_unit,
                            note=o.note,
                        )
                    )
                else:
                    rows.append(
                        ApproachResult(
                            approach=name, planner="-", status="unsolvable", makespan=None, lower_bound=None,
                            solve_seconds=0.0, time_unit=instance.time_unit, note=failures[name],
                        )
                    )
            out.write_artifact(
                "comparison.json",
                ComparisonArtifact(producer=Producer(stage="plan"), inputs=inputs, params=recorded, results=rows),
            )
    return result


def load_instance(run_dir: Path, durations: str = "abstract", progress: Optional[ProgressFn] = None):
    """(instance, assignment, plies, cell, inputs) of a run folder: the scheduling model and what made it."""
    run_dir = Path(run_dir)
    assignment_path = run_dir / "assignment.json"
    dependencies_path = run_dir / "dependencies.json"
    plies_path = run_dir / "plies.json"
    assignment = load_artifact(assignment_path, AssignmentArtifact, stage_hint="layup assign")
    dependencies = load_artifact(dependencies_path, DependenciesArtifact, stage_hint="layup parse")
    plies = load_artifact(plies_path, PliesArtifact, stage_hint="layup parse")
    inputs = [input_ref(p, run_dir) for p in (assignment_path, dependencies_path, plies_path)]
    cell = recorded_cell(assignment, assignment_path)
    if durations == "kinematic":
        inputs += [input_ref(path, run_dir) for path in cell.files()]  # the motions' limits: URDFs, grippers
    instance = build_instance(
        assignment, dependencies, [p.name for p in plies.plies], durations, cell,
        assignment_file=str(assignment_path), plies=plies, progress=progress,
    )
    return instance, assignment, plies, cell, inputs
