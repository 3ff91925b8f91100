"""The plan as the robots play it: timed robot motions and the ply events (grasp, release).

Owns the step from a plan to process time: `selected_actions` (the actions played, optionally
only the first plies'), and `Choreographer`, which turns every action into robot motions
(Cartesian waypoints → pinocchio IK → toppra, built by `pipeline.cell.motion.ActionMotions`, the
same motions the planner's kinematic durations time) laid out on `pipeline.physics.motion`
timelines, with the grasps and releases they cause. Hands on a `Choreography`; the process clock
(`pipeline.physics.simulator`) plays it. No pybullet here.

Times are process seconds (a plan in steps is scaled by ``unit_s``); poses are metres in the cell
frame C. A motion that does not fit its slot is reported (`SlotOverrun`) and played at its own
(time-optimal) speed from its start: it ends late, and every later action that shares a robot,
the table (picks) or the form (places) starts that much later too, so the plan's order is kept
and nothing overlaps that the plan kept apart.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from pipeline.artifacts import Action, AssignmentArtifact, PlanArtifact, PliesArtifact, SlotOverrun
from pipeline.cell.model import Cell
from pipeline.cell.mold import Mold
from pipeline.cell.motion import ActionMotions, Motion, MotionError, grip_pose
from pipeline.cell.robot import RobotKinematics
from pipeline.errors import Infeasible
from pipeline.geometry.pose import pose_m_from_mm
from pipeline.physics.motion import Piece, RobotTimeline


class ActionError(Infeasible):
    """An action the robots cannot perform (no IK on its path, no timing); ``fault`` says why."""

    def __init__(self, action: Action, fault: str):
        self.action = action
        super().__init__(fault, ply=action.ply)

    def line(self) -> str:
        """``[file: ][ply 'P': ]action a3: fault``: the base line with the action named before its fault."""
        base = super().line()
        return f"{base[: len(base) - len(self.fault)]}action {self.action.id}: {self.fault}"


@dataclass(frozen=True)
class Event:
    """Something that happens to a ply at a process time: ``grasp`` / ``release`` by ``robot``, in
    the plan's action ``action`` (its ``id``: the pick that grasps, the place that releases)."""

    time_s: float
    kind: str
    ply: str
    robot: str
    descend_s: float = 0.0  # release: how long the drop descent before it lasted (the gripper conforms)
    action: Optional[str] = None


@dataclass
class Played:
    """An action as played: its actual start and end (process s; the end is at least its slot's)."""

    action: Action
    start_s: float
    end_s: float


@dataclass
class Choreography:
    """Every robot's motion over the process and the ply events, from a plan."""

    timelines: dict[str, RobotTimeline]
    events: list[Event]
    played: list[Played]
    overruns: list[SlotOverrun]
    end_s: float

    def release_of(self, ply: str, robot: str) -> Optional[Event]:
        """The event in which ``robot`` lets go of ``ply`` (None if it never does)."""
        return next((e for e in self.events if e.kind == "release" and e.ply == ply and e.robot == robot), None)

    def doing(self, t_s: float) -> list[str]:
        """What is being done at process time ``t_s``: ``"rob1+rob2: place T1"`` per action under way."""
        lines = []
        for p in self.played:
            if p.start_s <= t_s < p.end_s:
                what = p.action.kind if p.action.ply is None else f"{p.action.kind} {p.action.ply}"
                lines.append(f"{'+'.join(p.action.robots)}: {what}")
        return lines


def selected_actions(plan: PlanArtifact, max_plies: Optional[int]) -> list[Action]:
    """The plan's actions in time order; with ``max_plies`` only those of the first N plies picked
    (their picks and places, and each robot's return that follows a kept place)."""
    actions = sorted(plan.actions, key=lambda a: (a.start, a.id))
    if max_plies is None:
        return actions
    picked = [a.ply for a in actions if a.kind == "pick"][: max(0, max_plies)]
    keep = set(picked)
    kept: list[Action] = []
    last: dict[str, Action] = {}
    for a in actions:
        if a.kind == "return":
            if all(r in last and last[r].kind == "place" and last[r].ply in keep for r in a.robots):
                kept.append(a)
        elif a.ply in keep:
            kept.append(a)
        for r in a.robots:
            last[r] = a
    return kept


class Choreographer:
    """Builds a `Choreography`: each action's motion from `pipeline.cell.motion.ActionMotions` (the
    same motions the planner times for kinematic durations), laid out on the plan's schedule.

    The robots start at their parked poses at the table (``home``); an action's motion starts where
    the robot's previous one ended. The TCP poses of a pick or place are the action's
    (``geometry.tcps``), else its option's grips'.
    """

    def __init__(self, cell: Cell, assignment: AssignmentArtifact, plies: PliesArtifact,
                 kinematics: dict[str, RobotKinematics], unit_s: float, obstacle_top_m: float,
                 mold: Optional[Mold] = None):
        """``obstacle_top_m``: the highest point of the mold and the table (the carry passes above
        it); ``mold``: where the assignment placed it (a team lays its ply down along it)."""
        self.cell = cell
        self.assignment = assignment
        self.flat = {p.name: np.asarray(p.mesh.nodes_2d, float) for p in plies.plies}
        self.material = {p.name: plies.material(p.material) for p in plies.plies}
        self.kin = kinematics
        self.unit_s = unit_s
        self.moves = ActionMotions(cell, kinematics, obstacle_top_m, mold)
        self.home = self.moves.home

    def _grips(self, action: Action):
        option = self.assignment.ply(action.ply).option(action.option)
        return {g.robot: g for g in option.grips}

    def _tcps(self, action: Action, grips, which: str) -> dict[str, np.ndarray]:
        """X_CT (4, 4), metres, of each robot's TCP at the action's ``pick`` or ``drop``."""
        X_CT = {}
        given = {t.robot: t for t in (action.geometry.tcps if action.geometry else [])}
        for r in action.robots:
            X_CT[r] = pose_m_from_mm(given[r].position, given[r].rotation) if r in given else grip_pose(grips[r], which)
        return X_CT

    def motions(self, action: Action, q_now: dict[str, np.ndarray]) -> tuple[Motion, list[tuple[float, str, str]]]:
        """The action's `Motion` and its ply events [(offset s, kind, robot)]: a pick grasps when
        its ``grip`` dwell begins, a place releases when its ``press`` dwell begins."""
        robots = list(action.robots)
        if action.kind == "return":
            return self.moves.ret(robots, q_now), []
        grips = self._grips(action)
        spacing = self.moves.carry_spacing_m(robots, grips, self.flat[action.ply], self.material[action.ply])
        if action.kind == "pick":
            drops = {r: grip_pose(grips[r], "drop") for r in robots}  # where the place that follows goes
            travel_z = self.moves.travel_z_m(robots, grips, drops, self.flat[action.ply])
            motion = self.moves.pick(robots, grips, self._tcps(action, grips, "pick"), q_now, spacing, travel_z)
            return motion, [(motion.offset_s("grip"), "grasp", r) for r in robots]
        motion = self.moves.place(robots, grips, self._tcps(action, grips, "drop"), self.flat[action.ply], q_now,
                                  spacing)
        return motion, [(motion.offset_s("press"), "release", r) for r in robots]

    def build(self, actions: list[Action]) -> Choreography:
        names = list(self.kin)
        timelines = {r: RobotTimeline(self.home[r].copy()) for r in names}
        q_now = {r: self.home[r].copy() for r in names}
        free_at = {r: 0.0 for r in names}
        ended: list[Played] = []
        events: list[Event] = []
        overruns: list[SlotOverrun] = []
        for action in actions:
            sched = action.start * self.unit_s
            slot = action.duration * self.unit_s
            start = max([sched] + [free_at[r] for r in action.robots])
            for p in ended:  # keep the plan's order on the table (picks) and on the form (places)
                if p.action.kind == action.kind and action.kind != "return" and p.action.end <= action.start + 1e-9:
                    start = max(start, p.end_s)
            try:
                motion, offsets = self.motions(action, q_now)
            except MotionError as error:
                raise ActionError(action, str(error)) from None
            t = start
            for segment in motion.segments:
                piece = Piece(t, segment.trajectory, tuple(action.robots), segment.columns)
                for r in action.robots:
                    timelines[r].add(piece)
                t = piece.t1_s
            needed = t - start
            if needed > slot + 1e-6:
                overruns.append(SlotOverrun(action=action.id, needed_s=round(needed, 3), slot_s=round(slot, 3)))
            end = max(t, start + slot)
            for r in action.robots:
                q_now[r] = motion.q_end[r]
                free_at[r] = end
            descend = motion.segment_s("drop")
            for off, kind, r in offsets:
                events.append(Event(start + off, kind, action.ply, r, descend, action.id))
            ended.append(Played(action, start, end))
        end_s = max([p.end_s for p in ended], default=0.0)
        events.sort(key=lambda e: e.time_s)
        return Choreography(timelines, events, ended, overruns, end_s)
