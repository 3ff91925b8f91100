"""The schedule validator: accepts a correct schedule, catches each injected violation."""

from dataclasses import replace

import pytest

from pipeline.planning.model import Schedule, Step
from pipeline.planning.validate import ScheduleViolation, validate_schedule
from factories.instances import two_singles_and_a_team

INSTANCE = two_singles_and_a_team()


def good() -> list[Step]:
    """The hand-made optimum of two_singles_and_a_team (makespan 9)."""
    return [
        Step("pick", "s1", "solo-A", ("A",), 0, 1),
        Step("place", "s1", "solo-A", ("A",), 1, 2),
        Step("return", "s1", "solo-A", ("A",), 3, 1),
        Step("pick", "s2", "solo-B", ("B",), 1, 1),
        Step("place", "s2", "solo-B", ("B",), 2, 2),
        Step("return", "s2", "solo-B", ("B",), 4, 1),
        Step("pick", "t", "team", ("A", "B"), 5, 1),
        Step("place", "t", "team", ("A", "B"), 6, 2),
        Step("return", "t", "team", ("A", "B"), 8, 1),
    ]


def edited(index, **changes) -> Schedule:
    steps = good()
    steps[index] = replace(steps[index], **changes)
    return Schedule(steps)


def test_good_schedule_passes():
    schedule = Schedule(good())
    validate_schedule(INSTANCE, schedule)
    assert schedule.makespan == 9


def test_overlap_on_a_robot():
    steps = [replace(s, option="solo-A", robots=("A",)) if s.job == "s2" else s for s in good()]
    with pytest.raises(ScheduleViolation, match="robot A"):
        validate_schedule(INSTANCE, Schedule(steps))


def test_broken_precedence():
    steps = good()
    # t placed before s1: everything of t moves to the front, s1 and s2 after it
    shifted = [replace(s, start=s.start + 4) if s.job != "t" else replace(s, start=s.start - 5) for s in steps]
    with pytest.raises(ScheduleViolation, match="depends on"):
        validate_schedule(INSTANCE, Schedule(shifted))


def test_team_ply_with_one_robot():
    steps = [replace(s, robots=("A",)) if s.job == "t" else s for s in good()]
    with pytest.raises(ScheduleViolation, match="needs"):
        validate_schedule(INSTANCE, Schedule(steps))


def test_two_plies_on_the_table():
    with pytest.raises(ScheduleViolation, match="table"):
        validate_schedule(INSTANCE, edited(3, start=0.5))


def test_return_before_place_and_holding_two_plies():
    steps = good()
    steps[2] = replace(steps[2], start=2.5)  # s1 returns while placing
    with pytest.raises(ScheduleViolation, match="return"):
        validate_schedule(INSTANCE, Schedule(steps))
    # A picks s2 while still holding s1 (its place comes after the pick of s2)
    steps = [
        Step("pick", "s1", "solo-A", ("A",), 0, 1),
        Step("pick", "s2", "solo-A", ("A",), 1, 1),
        Step("place", "s1", "solo-A", ("A",), 2, 2),
        Step("return", "s1", "solo-A", ("A",), 4, 1),
        Step("place", "s2", "solo-A", ("A",), 5, 2),
        Step("return", "s2", "solo-A", ("A",), 7, 1),
    ] + good()[6:]
    steps = [replace(s, start=s.start + 4) if s.job == "t" else s for s in steps]
    with pytest.raises(ScheduleViolation, match="order"):
        validate_schedule(INSTANCE, Schedule(steps))


def test_missing_action_and_wrong_duration():
    with pytest.raises(ScheduleViolation, match="not one of each"):
        validate_schedule(INSTANCE, Schedule(good()[:-1]))
    with pytest.raises(ScheduleViolation, match="duration"):
        validate_schedule(INSTANCE, edited(1, duration=1))
