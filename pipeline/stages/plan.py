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

import hashlib
import json
from dataclasses import replace
from pathlib import Path
from typing import Optional

from pipeline.artifacts import (
    APPROACHES,
    ApproachResult,
    AssignmentArtifact,
    ClashRecord,
    ComparisonArtifact,
    ConflictsArtifact,
    DependenciesArtifact,
    HeldBackRecord,
    PlanArtifact,
    PliesArtifact,
    Producer,
    StretchedOption,
    UnsafeOption,
    Unconstrained,
    WaitClashRecord,
    WaitPairRecord,
)
from pipeline.cell.model import Cell
from pipeline.cell.motion import assigned_mold
from pipeline.errors import BadInput, Infeasible, LayupError
from pipeline.planning.conflicts import Clash, Conflicts, WaitClash, WaitPair, held_back
from pipeline.planning.model import Instance, spare_layouts, spares
from pipeline.planning import pddl
from pipeline.planning.build import build_instance, plan_actions
from pipeline.planning.engines import engine_for
from pipeline.planning.solve import PlanOutcome, plan
from pipeline.progress import ProgressFn, progress_or_silent
from pipeline.runfiles import dump_artifact, input_ref, load_artifact, recorded_path, staged_outputs, write_atomic
from pipeline.stages.assign import recorded_cell

PDDL_FILES = ["pddl/domain.pddl", "pddl/problem.pddl", "pddl/names.json"]
CONFLICTS = "conflicts.json"
UNCONSTRAINED_SECONDS = 30.0
"""At most this long for the unconstrained optimum that plan.json gives beside the plan."""


def params(approach: str = "parallel", planner: Optional[str] = None, time_limit: float = 60.0,
           durations: str = "abstract", compare: bool = False, clearance: Optional[float] = None) -> dict:
    """The options plan.json records (``layup run`` compares them to skip)."""
    return {"approach": approach, "planner": planner, "time_limit": time_limit, "durations": durations,
            "compare": compare, "clearance": clearance}


def run(
    run_dir: Path,
    approach: str = "parallel",
    planner: Optional[str] = None,
    time_limit: float = 60.0,
    durations: str = "abstract",
    compare: bool = False,
    clearance: Optional[float] = None,
    progress: Optional[ProgressFn] = None,
) -> PlanArtifact:
    """Plan the run in ``run_dir``; returns the plan of ``approach`` (also written as plan.json).

    Every approach plans under the conflicts between the robots' motions at ``clearance`` mm
    (None: the cell's ``clearance_mm``), measured once and kept in conflicts.json (`conflicts_of`);
    plan.json gives the makespan under them beside the unconstrained optimum. A ply left with
    no option that keeps the clearance is infeasible (exit 3, every such ply named)."""
    run_dir = Path(run_dir)
    progress = progress_or_silent(progress)
    if approach not in APPROACHES:
        raise BadInput(f"unknown approach {approach!r} (one of {', '.join(APPROACHES)})")
    if not time_limit > 0:
        raise BadInput(f"--time-limit must be positive, not {time_limit:g}")
    if clearance is not None and not clearance > 0:
        raise BadInput(f"--clearance must be positive, not {clearance:g}")
    engine_for(approach, planner)  # unknown / unsuitable / missing planner fails before any work

    free, assignment, plies, cell, inputs = load_instance(run_dir, durations, progress=progress)
    recorded = params(approach, planner, time_limit, durations, compare, clearance)
    step_seconds = cell.spec.step_seconds if durations == "abstract" else None
    clearance_mm = cell.spec.clearance_mm if clearance is None else float(clearance)
    found = conflicts_of(run_dir, free, assignment, plies, cell, durations, clearance_mm, progress)
    free = with_slots(free, found)
    instance = constrained(free, found, run_dir / "assignment.json")
    inputs = inputs + [input_ref(run_dir / CONFLICTS, run_dir)]
    progress("plan: unconstrained optimum", 0, 1)
    optimum = plan(free.with_conflicts(free.conflicts, spares(free)), "optimal", None,
                   min(time_limit, UNCONSTRAINED_SECONDS))
    unconstrained = Unconstrained(makespan=optimum.makespan, status=optimum.status, lower_bound=optimum.lower_bound)
    progress("plan: unconstrained optimum", 1, 1)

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
            clearance_mm=clearance_mm,
            conflicts=len(instance.conflicts),
            makespan_unconstrained=outcome.makespan_unconstrained,
            unconstrained_optimum=unconstrained,
            held_back=[HeldBackRecord(ply=h.job, kind=h.kind, robots=list(h.robots), earliest=h.earliest, start=h.start)
                       for h in held_back(instance, outcome.schedule)],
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
                            makespan_unconstrained=o.makespan_unconstrained,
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
                ComparisonArtifact(producer=Producer(stage="plan"), inputs=inputs, params=recorded, results=rows,
                                   clearance_mm=clearance_mm, unconstrained_optimum=unconstrained),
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


# --------------------------------------------------------------------------- conflicts.json


def conflicts_params(cell: Cell, durations: str, clearance_mm: float) -> dict:
    """What conflicts.json is made with: a change of any of these (or of an input) recomputes it,
    the code of the motions and of their measurement included (``motion_code``)."""
    import pipeline.cell.motion
    import pipeline.physics.clearance
    from pipeline.physics.clearance import SAMPLE_DT_S

    code = hashlib.sha256(b"".join(Path(m.__file__).read_bytes() for m in (pipeline.cell.motion,
                                                                             pipeline.physics.clearance)))
    return {"clearance_mm": clearance_mm, "durations": durations, "step_seconds": cell.spec.step_seconds,
            "sample_dt_s": SAMPLE_DT_S, "version": Producer(stage="plan").version, "motion_code": code.hexdigest()[:16]}


def conflicts_of(run_dir: Path, instance: Instance, assignment: AssignmentArtifact, plies: PliesArtifact, cell: Cell,
                 durations: str, clearance_mm: float, progress: ProgressFn) -> ConflictsArtifact:
    """The conflicts of the run's options at ``clearance_mm``: conflicts.json when it is current
    (same inputs, same parameters), else measured (`pipeline.physics.clearance`) and written.
    Pairs the simulation found before (``found_in_simulation``) are kept while it is current."""
    from pipeline.physics.clearance import SAMPLE_DT_S, measure_conflicts

    path = run_dir / CONFLICTS
    wanted = conflicts_params(cell, durations, clearance_mm)
    sources = [run_dir / "assignment.json", run_dir / "plies.json"] + cell.files()
    if path.exists():
        try:  # load_artifact refuses a file whose recorded inputs changed
            cached = load_artifact(path, ConflictsArtifact, stage_hint="layup plan")
        except LayupError:
            cached = None
        if cached is not None and cached.params == wanted \
                and sorted(i.path for i in cached.inputs) == sorted(recorded_path(p, run_dir) for p in sources):
            return cached
    inputs = [input_ref(p, run_dir) for p in sources]
    unit_s = cell.spec.step_seconds if durations == "abstract" else 1.0
    report = measure_conflicts(instance, assignment, plies, cell, assigned_mold(assignment, plies, cell), unit_s=unit_s,
                               period_s=unit_s if durations == "abstract" else None, clearance_mm=clearance_mm,
                               progress=progress)
    c = report.conflicts
    artifact = ConflictsArtifact(
        producer=Producer(stage="plan"), inputs=inputs, params=wanted, clearance_mm=clearance_mm,
        time_unit=instance.time_unit, sample_dt_s=SAMPLE_DT_S, seconds=round(report.seconds, 3),
        option_pairs=report.pairs, distance_queries=report.queries,
        unsafe=[UnsafeOption(ply=job, option=option, reason=why) for (job, option), why in report.unsafe.items()],
        stretched=[StretchedOption(ply=job, option=option, slots=slots) for (job, option), slots in report.stretched.items()],
        clashes=[ClashRecord(**vars(x)) for x in c.clashes],
        wait_clashes=[WaitClashRecord(**vars(x)) for x in c.wait_clashes],
        wait_pairs=[WaitPairRecord(**vars(x)) for x in c.wait_pairs],
    )
    write_atomic(path, dump_artifact(artifact))
    return artifact


def with_slots(instance: Instance, found: ConflictsArtifact) -> Instance:
    """``instance`` with the longer slots its options' motions need (``found.stretched``: in a plan
    in steps, a motion that overruns its kind's steps takes the whole steps it needs)."""
    slots = {(s.ply, s.option): s.slots for s in found.stretched}
    if not slots:
        return instance
    return replace(instance, jobs=tuple(
        replace(job, options=tuple(o.with_slots(slots.get((job.name, o.id), {})) for o in job.options))
        for job in instance.jobs))


def constrained(instance: Instance, found: ConflictsArtifact, assignment_file: Path) -> Instance:
    """``instance`` under the conflicts of ``found``, without its unsafe options and without the
    layouts a safe one of the same robots precedes (`spare_layouts`). A ply whose every
    option is unsafe (a team whose own robots meet, a robot passing a parked one, a robot's arm in
    the mold or the table) is infeasible:
    a plan that crashes the cell is no plan; every such ply is named with its reason."""
    unsafe = {(u.ply, u.option): u.reason for u in found.unsafe}
    stuck = {job.name: f"option {job.options[-1].id}: {unsafe[(job.name, job.options[-1].id)]}"
             for job in instance.jobs if job.options and all((job.name, o.id) in unsafe for o in job.options)}
    if stuck:
        listed = "; ".join(f"{name!r}: {why}" for name, why in stuck.items())
        raise Infeasible(f"{len(stuck)} of {len(instance.jobs)} plies have no option that keeps the robots"
                         f" {found.clearance_mm:g} mm apart and out of the mold, the table and the floor: {listed}",
                         file=str(assignment_file), plies=stuck)
    clashes = tuple(Clash(**{**r.model_dump(), "forbidden": tuple(map(tuple, r.forbidden))})
                    for r in found.clashes + found.found_in_simulation)
    conflicts = Conflicts(
        found.clearance_mm, clashes,
        tuple(WaitClash(**{**r.model_dump(), "windows": tuple(map(tuple, r.windows))})
              for r in found.wait_clashes + found.waits_found_in_simulation),
        tuple(WaitPair(**r.model_dump()) for r in found.wait_pairs),
    )
    return instance.with_conflicts(conflicts, set(unsafe) | spare_layouts(instance, unsafe))
