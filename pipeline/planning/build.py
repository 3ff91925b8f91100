"""From the artifacts of stages 1–2 to the scheduling model, and from a schedule to the plan's actions.

Durations (per ply, option and action):

- ``abstract``: pick 1, place 2, return 1 step (the reference's model).
- ``kinematic``: seconds, the time the option's robots take for the motions the simulation plays
  (`pipeline.planning.kinematic`: every Cartesian leg — approach, descent, lift, carry at the
  ply's carry height, drop, retreat, the swings to and from the parked pose — by IK and toppra
  under the robots' joint and axis limits, plus the gripper's pick/place dwells), rounded up to
  0.01 s so that the exact scheduler works in whole centiseconds. An option whose motion the
  robots cannot make is left out; a ply left with none is infeasible.
"""

from __future__ import annotations

from typing import Callable, Optional

from pipeline.artifacts import (
    Action,
    ActionGeometry,
    AssignmentArtifact,
    DependenciesArtifact,
    PliesArtifact,
    TcpAt,
)
from pipeline.cell.model import NotInCell
from pipeline.cell.mold import part_pose_mm
from pipeline.errors import BadInput, Infeasible
from pipeline.geometry.pose import apply
from pipeline.planning import kinematic
from pipeline.planning.model import Instance, Job, JobOption, Schedule

ABSTRACT = {"pick": 1.0, "place": 2.0, "return": 1.0}
KINEMATIC_RESOLUTION = kinematic.RESOLUTION
"""Kinematic durations are whole centiseconds."""


def build_instance(
    assignment: AssignmentArtifact,
    dependencies: DependenciesArtifact,
    order: list[str],
    durations: str = "abstract",
    cell=None,
    assignment_file: Optional[str] = None,
    plies: Optional[PliesArtifact] = None,
    progress: Optional[Callable[[str, float, float], None]] = None,
) -> Instance:
    """The scheduling instance of the assigned plies, jobs in ``order`` (the stacking order).

    ``cell`` (a loaded :class:`pipeline.cell.model.Cell`) and ``plies`` (the flat meshes, and the
    tool surface when the assignment records no mold) are needed for kinematic durations; timing
    the options' motions is reported as ``progress("kinematic durations", done, total)``. A ply
    without options raises Infeasible naming it.
    """
    if durations not in ("abstract", "kinematic"):
        raise BadInput(f"unknown durations model {durations!r} (abstract or kinematic)")
    if durations == "kinematic" and (cell is None or plies is None):
        raise BadInput("kinematic durations need the cell the assignment was made in and the plies", file=assignment_file)
    by_name = {p.name: p for p in assignment.plies}
    missing = [name for name in order if name not in by_name]
    if missing:
        raise BadInput(f"has no entry for ply {missing[0]!r} of the plybook; rerun `layup assign`", file=assignment_file)
    for name in order:
        if not by_name[name].options:
            raise Infeasible(f"no gripper option: {by_name[name].infeasible_reason}", file=assignment_file, ply=name)
    dep_index = {name: i for i, name in enumerate(dependencies.plies)}
    unknown = [name for name in order if name not in dep_index]
    if unknown:
        raise BadInput(f"ply {unknown[0]!r} is not in dependencies.json; rerun `layup parse`", file=assignment_file)

    robots: list[str] = list(assignment.robots)
    timer = kinematic.KinematicTimer(cell, assignment, plies) if durations == "kinematic" else None
    total = sum(len(by_name[name].options) for name in order)
    timed = 0
    jobs = []
    for name in order:
        ply = by_name[name]
        options, faults = [], []
        for option in ply.options:
            for robot in option.robots:
                if robot not in robots:
                    robots.append(robot)
            if timer is None:
                options.append(JobOption(option.id, tuple(option.robots), ABSTRACT["pick"], ABSTRACT["place"],
                                         ABSTRACT["return"], option.spare))
                continue
            for grip in option.grips:
                try:
                    cell.robot(grip.robot), cell.gripper(grip.gripper)
                except NotInCell as error:
                    raise BadInput(f"option {option.id}: {error.line()}", file=assignment_file, ply=name) from None
            times, fault = timer.try_times(name, option)
            timed += 1
            if progress is not None:
                progress("kinematic durations", timed, total)
            if times is None:
                faults.append(f"option {option.id}: {fault}")
                continue
            options.append(JobOption(option.id, tuple(option.robots), *times.slots(KINEMATIC_RESOLUTION), option.spare))
        if not options:
            raise Infeasible(f"no option's motion can be made ({'; '.join(faults)})", file=assignment_file, ply=name)
        j = dep_index[name]
        predecessors = tuple(
            other for other in order if dependencies.direct[dep_index[other]][j]
        )
        jobs.append(Job(name, tuple(options), predecessors))
    return Instance(
        tuple(robots),
        tuple(jobs),
        time_unit="s" if timer is not None else "step",
        resolution=KINEMATIC_RESOLUTION if timer is not None else 1,
    )


def plan_actions(schedule: Schedule, assignment: AssignmentArtifact, plies: PliesArtifact) -> list[Action]:
    """The schedule as plan.json actions in start order, with the geometry the simulation needs."""
    X_CP = None if assignment.part_pose is None else part_pose_mm(assignment.part_pose)
    ply_by_name = {p.name: p for p in plies.plies}
    out = []
    for k, step in enumerate(schedule.sorted()):
        assigned = assignment.ply(step.job)
        option = assigned.option(step.option)
        ply = ply_by_name[step.job]
        geometry = None
        if step.kind == "pick" and assigned.table is not None:
            vertices = assigned.table.laid_mm(ply.contour_2d)
            tcps = [TcpAt(robot=g.robot, position=g.pick_tcp.position, rotation=g.pick_tcp.rotation) for g in option.grips]
            geometry = ActionGeometry(vertices=vertices.tolist(), tcps=tcps)
        elif step.kind == "place" and X_CP is not None:
            vertices = apply(X_CP, ply.contour_3d)
            tcps = [TcpAt(robot=g.robot, position=g.drop_tcp.position, rotation=g.drop_tcp.rotation) for g in option.grips]
            geometry = ActionGeometry(vertices=vertices.tolist(), tcps=tcps)
        out.append(
            Action(
                id=f"a{k:03d}-{step.kind}-{step.job}",
                kind=step.kind,
                ply=None if step.kind == "return" else step.job,
                robots=list(step.robots),
                option=step.option,
                start=round(step.start, 9),
                duration=step.duration,
                geometry=geometry,
            )
        )
    return out
