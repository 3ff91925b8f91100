"""``layup run``: every stage in order, skipping those whose inputs and options are unchanged.

A stage is current when each artifact it writes exists, loads through its
model, was made with the same ``params`` (each stage's own ``params()`` builds
them, for its artifact and for this comparison alike) and every input it
recorded still has the recorded hash. A stage that reruns with identical output leaves the
later stages current, since their recorded hashes still match.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

from pydantic import BaseModel, ValidationError

from pipeline.artifacts import (
    AssignmentArtifact,
    ComparisonArtifact,
    DependenciesArtifact,
    PlanArtifact,
    PliesArtifact,
    SimulationArtifact,
    TrajectoriesArtifact,
)
from pipeline.errors import LayupError
from pipeline.progress import ProgressFn, progress_or_silent
from pipeline.runfiles import inputs_current


@dataclass(frozen=True)
class Step:
    name: str
    artifacts: tuple[tuple[str, type[BaseModel]], ...]
    params: dict
    call: Callable[[], object]


def is_current(run_dir: Path, step: Step) -> bool:
    """True when the step's artifacts exist, load, carry ``step.params`` and rest on unchanged inputs."""
    for name, model in step.artifacts:
        path = run_dir / name
        if not path.is_file():
            return False
        try:
            artifact = model.model_validate_json(path.read_bytes())
        except ValidationError:
            return False
        if artifact.params != step.params or not inputs_current(artifact.inputs, run_dir):
            return False
    return True


def steps(
    plybook: Path,
    run_dir: Path,
    *,
    cell: Optional[Path] = None,
    materials: Optional[Path] = None,
    side: Optional[str] = None,
    approach: str = "parallel",
    planner: Optional[str] = None,
    time_limit: float = 60.0,
    durations: str = "abstract",
    compare: bool = True,
    clearance: Optional[float] = None,
    video: bool = True,
    camera: str = "overview",
    time_lapse: Optional[float] = None,
    max_plies: Optional[int] = None,
    progress: Optional[ProgressFn] = None,
) -> list[Step]:
    """The stages of :func:`run` in order (parse, assign, plan, simulate), with the options each records."""
    from pipeline.stages import assign, parse, plan, simulate

    progress = progress_or_silent(progress)
    run_dir = Path(run_dir)
    plybook = Path(plybook)
    return [
        Step("parse", (("plies.json", PliesArtifact), ("dependencies.json", DependenciesArtifact)),
             parse.params(plybook, materials, side),
             lambda: parse.run(plybook, run_dir, progress=progress, materials=materials, side=side)),
        Step("assign", (("assignment.json", AssignmentArtifact),),
             assign.params(cell),
             lambda: assign.run(run_dir, cell=cell, progress=progress)),
        Step("plan", (("plan.json", PlanArtifact),),
             plan.params(approach, planner, time_limit, durations, compare, clearance),
             lambda: plan.run(run_dir, approach=approach, planner=planner, time_limit=time_limit,
                              durations=durations, compare=compare, clearance=clearance, progress=progress)),
        Step("simulate", (("simulation.json", SimulationArtifact), ("trajectories.json", TrajectoriesArtifact)),
             simulate.params(video, camera, time_lapse, max_plies),
             lambda: simulate.run(run_dir, video=video, camera=camera, time_lapse=time_lapse,
                                  max_plies=max_plies, progress=progress)),
    ]


def run(
    plybook: Path,
    run_dir: Path,
    *,
    cell: Optional[Path] = None,
    materials: Optional[Path] = None,
    side: Optional[str] = None,
    approach: str = "parallel",
    planner: Optional[str] = None,
    time_limit: float = 60.0,
    durations: str = "abstract",
    compare: bool = True,
    clearance: Optional[float] = None,
    video: bool = True,
    camera: str = "overview",
    time_lapse: Optional[float] = None,
    max_plies: Optional[int] = None,
    force: bool = False,
    until: Optional[str] = None,
    after: Optional[str] = None,
    progress: Optional[ProgressFn] = None,
    say: Callable[[str], None] = lambda line: None,
) -> list[str]:
    """Run parse → assign → plan → simulate → report into ``run_dir``; return the summary lines.

    A run in two parts (as `layup sweep` runs a point): ``until`` a stage stops after it (no
    re-plan, no report; returns no lines); ``after`` that stage goes on from there, the stages up
    to it skipped when current (``force`` then applies only to the later ones)."""
    from pipeline.stages import learn, report

    run_dir = Path(run_dir)
    stages = steps(plybook, run_dir, cell=cell, materials=materials, side=side, approach=approach, planner=planner,
                   time_limit=time_limit, durations=durations, compare=compare, clearance=clearance, video=video,
                   camera=camera, time_lapse=time_lapse, max_plies=max_plies, progress=progress)
    names = [step.name for step in stages]
    for name in (until, after):
        if name is not None and name not in names:
            raise ValueError(f"no stage {name!r}: the stages are {', '.join(names)}")
    kept = names.index(after) + 1 if after is not None else 0
    for number, step in enumerate(stages):
        if (number < kept or not force) and is_current(run_dir, step):
            say(f"{step.name}: unchanged, skipped")
        else:
            say(f"{step.name}: running")
            _call(run_dir, step, say)
        if step.name == until:
            return []
    for round_ in range(1, learn.ROUNDS + 1):  # the simulation judges the plan's conflicts
        found = _found_in_simulation(run_dir, say)
        if not found:
            break
        say(f"re-plan {round_} of at most {learn.ROUNDS}: {found} conflict{'s' if found > 1 else ''} the simulation"
            " found added to conflicts.json")
        for step in stages[2:]:
            say(f"{step.name}: running")
            _call(run_dir, step, say)
    page = report.run(run_dir)
    say("report: written")
    return summarize(run_dir, page)


def is_done(plybook: Path, run_dir: Path, **options) -> bool:
    """True when :func:`run` with these ``options`` (its keywords but ``force``, ``progress`` and
    ``say``) would change nothing in ``run_dir``: every stage is current, the simulation found no
    conflict that conflicts.json lacks (no re-plan is due), and report.html was written after
    every artifact it shows. Reads only; a run that stopped early is never done."""
    from pipeline.stages import learn
    from pipeline.stages.report import PAGE

    run_dir = Path(run_dir)
    stages = steps(plybook, run_dir, **options)
    if not all(is_current(run_dir, step) for step in stages):
        return False
    page = run_dir / PAGE
    shown = [run_dir / name for step in stages for name, _ in step.artifacts]
    shown += [path for path in (run_dir / "conflicts.json", run_dir / "comparison.json") if path.is_file()]
    if not page.is_file() or page.stat().st_mtime_ns < max(path.stat().st_mtime_ns for path in shown):
        return False
    try:
        return learn.pending(run_dir) == 0
    except LayupError:
        return False


def _call(run_dir: Path, step: Step, say: Callable[[str], None]) -> None:
    try:
        step.call()
    except LayupError as error:
        _report_stop(run_dir, step.name, error, say)
        raise


def _found_in_simulation(run_dir: Path, say: Callable[[str], None]) -> int:
    """Conflicts the simulation shows the plan missed, added to conflicts.json (`pipeline.stages.learn`);
    how many are new. What no schedule can change is said, not added."""
    from pipeline.runfiles import load_artifact
    from pipeline.stages import learn

    plan = load_artifact(run_dir / "plan.json", PlanArtifact, stage_hint="layup plan")
    sim = load_artifact(run_dir / "simulation.json", SimulationArtifact, stage_hint="layup simulate")
    if plan.clearance_mm is None:
        return 0
    clashes, waits, notes = learn.learned(plan, sim)
    for note in dict.fromkeys(notes):
        say(f"robots too close, not a scheduling conflict: {note}")
    return learn.add_to_conflicts(run_dir, clashes, waits) if clashes or waits else 0


def _report_stop(run_dir: Path, stage: str, error: LayupError, say: Callable[[str], None]) -> None:
    """The review page of a run that stopped at ``stage``: what it has, and why it stopped. The
    stage's own error is what the user gets; a page that cannot be written is only mentioned."""
    from pipeline.report.page import Stop
    from pipeline.stages import report

    stop = Stop(stage, error.exit_code, error.line(), getattr(error, "plies", {}))
    try:
        say(f"report: {report.run(run_dir, stopped=stop)} (stopped at {stage})")
    except LayupError as report_error:
        say(f"report: not written ({report_error.line()})")


def summarize(run_dir: Path, page: Path) -> list[str]:
    """The closing lines of ``layup run``, read back from the artifacts just written."""
    from pipeline.runfiles import load_artifact

    plies = load_artifact(run_dir / "plies.json", PliesArtifact, stage_hint="layup parse")
    plan = load_artifact(run_dir / "plan.json", PlanArtifact, stage_hint="layup plan")
    sim = load_artifact(run_dir / "simulation.json", SimulationArtifact, stage_hint="layup simulate")
    lines = [f"plies: {len(plies.plies)} ({plies.part})"]
    comparison = run_dir / "comparison.json"
    results = (
        load_artifact(comparison, ComparisonArtifact, stage_hint="layup plan --compare").results
        if comparison.is_file()
        else []
    )
    for result in results:
        makespan = "—" if result.makespan is None else f"{result.makespan:g}"
        lines.append(
            f"  {result.approach:12s} makespan {makespan:>6s} {result.time_unit}"
            f"  {result.status:10s} {result.solve_seconds:6.2f} s  ({result.planner})"
        )
    bound = "unknown" if plan.lower_bound is None else f"{plan.lower_bound:g}"
    lines.append(
        f"simulated plan: {plan.approach}, makespan {plan.makespan:g} {plan.time_unit}, lower bound {bound}"
    )
    if sim.plies:
        worst_sag, worst_place = sim.worst("sag"), sim.worst("placement")
        lines.append(f"worst sag: {worst_sag.max_sag_mm:.1f} mm ({worst_sag.name})")
        lines.append(f"worst placement error: {worst_place.placed.max:.1f} mm ({worst_place.name}; "
                     f"{worst_place.placement_error_mm.max:.1f} mm against Mesh_3D on the tool, the plies under it included)")
    if plan.clearance_mm is not None and plan.unconstrained_optimum is not None:
        closest = sim.min_robot_distance_mm
        near = "" if closest is None else f"; closest {closest.value:g} mm at {closest.time:g} s"
        lines.append(f"robots kept {plan.clearance_mm:g} mm apart ({plan.conflicts} conflicts): makespan"
                     f" {plan.makespan:g}, unconstrained optimum {plan.unconstrained_optimum.makespan:g}{near}")
    breakaways = [p.name for p in sim.plies if p.breakaway]
    lines.append(f"collisions: {len(sim.collisions)}; breakaways: {', '.join(breakaways) or 'none'}")
    assignment = load_artifact(run_dir / "assignment.json", AssignmentArtifact, stage_hint="layup assign")
    lines.extend(f"warning: {warning}" for warning in assignment.warnings)
    lines.append(f"report: {page}")
    lines.append(sim.verdict.line() if sim.verdict else "verdict: none (simulation.json predates verdicts)")
    return lines
