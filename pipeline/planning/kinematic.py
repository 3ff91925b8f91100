"""Kinematic durations: each option's pick, place and return timed from the robots' own motions.

An option's three actions are the motions the simulation plays (``pipeline.cell.motion.ActionMotions``:
the same Cartesian legs — swing in beside the table, approach, descent, grip dwell, lift, rise to
the carry height; carry along the axis with the wrist turning, pre-drop, drop, press dwell, retreat;
sideways retract, swing to the parked pose — the same IK and the same toppra timing under the
robots' joint and axis velocity/acceleration limits). The scheduling model starts every job with
its robots parked at the table, so an option's motions are timed from there, each from where the
previous one ends, and do not depend on the rest of the schedule. A team moves in one stacked
parameterisation, at its slowest robot's pace. Seconds, rounded up to whole centiseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from pipeline.artifacts import AssignmentArtifact, Option, PliesArtifact
from pipeline.cell.model import Cell
from pipeline.cell.motion import ActionMotions, MotionError, assigned_mold, obstacle_top_m
from pipeline.cell.robot import RobotKinematics

RESOLUTION = 100
"""Kinematic durations are whole centiseconds."""


def ceil_ticks(seconds: float, resolution: int = RESOLUTION) -> float:
    """``seconds`` rounded up to a whole tick (1/``resolution`` s), never below one tick."""
    return max(1, math.ceil(seconds * resolution - 1e-9)) / resolution


@dataclass(frozen=True)
class OptionTimes:
    """Seconds of an option's actions: as the motions take (``*_s``) and rounded up for the plan."""

    pick_s: float
    place_s: float
    return_s: float

    def slots(self, resolution: int = RESOLUTION) -> tuple[float, float, float]:
        return tuple(ceil_ticks(v, resolution) for v in (self.pick_s, self.place_s, self.return_s))


class KinematicTimer:
    """Times the options of an assignment made in ``cell`` (plies for the flat meshes, how far a
    held ply hangs below its grippers; the mold where the assignment put it, which the carry clears)."""

    def __init__(self, cell: Cell, assignment: AssignmentArtifact, plies: PliesArtifact):
        kinematics = {r.name: RobotKinematics(cell, r.name) for r in cell.spec.robots}
        mold = assigned_mold(assignment, plies, cell)
        self.moves = ActionMotions(cell, kinematics, obstacle_top_m(cell, mold), mold)
        self.flat = {p.name: np.asarray(p.mesh.nodes_2d, float) for p in plies.plies}
        self.material = {p.name: plies.material(p.material) for p in plies.plies}

    def times(self, ply: str, option: Option) -> OptionTimes:
        """The option's pick, place and return seconds; raises `MotionError` for a motion its robots cannot make."""
        grips = {g.robot: g for g in option.grips}
        pick, place, back = self.moves.cycle(option.robots, grips, self.flat[ply], self.material[ply])
        return OptionTimes(pick.duration_s, place.duration_s, back.duration_s)

    def try_times(self, ply: str, option: Option) -> tuple[Optional[OptionTimes], Optional[str]]:
        """(times, None), or (None, why) when the option's motion cannot be made."""
        try:
            return self.times(ply, option), None
        except MotionError as error:
            return None, str(error)
