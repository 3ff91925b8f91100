"""The placement order read from a plan: which ply goes down when, by whom.

The rank of a ply (0 = placed first) colours it the same way in every figure.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

from pipeline.artifacts import Action, PlanArtifact


@dataclass(frozen=True)
class Placement:
    """A ply's ``place`` action: its rank in the order and its time slot (plan time units)."""

    ply: str
    rank: int
    start: float
    end: float
    robots: tuple[str, ...]
    option: Optional[str]


def placements(plan: PlanArtifact) -> list[Placement]:
    """Every placed ply in the order it is placed (by start, then end, then action id)."""
    places = sorted(
        (a for a in plan.actions if a.kind == "place" and a.ply is not None),
        key=lambda a: (a.start, a.end, a.id),
    )
    return [
        Placement(a.ply, rank, a.start, a.end, tuple(a.robots), a.option) for rank, a in enumerate(places)
    ]


def robot_lanes(plan: PlanArtifact, known: Sequence[str] = ()) -> list[str]:
    """Robots in lane order: those of the cell (``known``) first, in their order, then any others the plan names."""
    lanes = list(dict.fromkeys(known))
    for action in plan.actions:
        for robot in action.robots:
            if robot not in lanes:
                lanes.append(robot)
    return lanes


def active_at(plan: PlanArtifact, time: float) -> list[Action]:
    """Actions running at plan time ``time`` (start ≤ time < end)."""
    return [a for a in plan.actions if a.start <= time < a.end]

