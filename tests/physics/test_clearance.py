"""The conflicts between the robots' motions, measured with PyBullet's closest points."""

import pytest
from factories.sims import assignment_artifact, grip, plies_artifact

from pipeline.cell.model import load_cell
from pipeline.cell.mold import place_mold
from pipeline.physics.clearance import measure_conflicts
from pipeline.planning.conflicts import ConflictIndex
from pipeline.planning.model import Instance, Job, JobOption


def _two_strips_on_one_line():
    """(cell, plies, assignment, mold): S1 by rob1 and S2 by rob2, dropped on the same line of the form."""
    cell = load_cell()
    plies = plies_artifact({"S1": (1000.0, 100.0), "S2": (1000.0, 100.0)})
    mold = place_mold(plies, cell.spec.mold)
    assignment = assignment_artifact(cell, mold, {
        "S1": [grip(cell, mold, "rob1", "SV-1800", 0.0, 0.0)],
        "S2": [grip(cell, mold, "rob2", "SV-1800", 0.0, 0.0)],
    })
    return cell, plies, assignment, mold


@pytest.fixture(scope="module")
def same_spot():
    """The two strips in steps: placing them at once puts both grippers in one place."""
    cell, plies, assignment, mold = _two_strips_on_one_line()
    instance = Instance(("rob1", "rob2"), (Job("S1", (JobOption("S1-a", ("rob1",), 1, 2, 1),)),
                                           Job("S2", (JobOption("S2-a", ("rob2",), 1, 2, 1),))))
    report = measure_conflicts(instance, assignment, plies, cell, mold, unit_s=cell.spec.step_seconds,
                               period_s=cell.spec.step_seconds, clearance_mm=cell.spec.clearance_mm)
    return instance, report


def test_two_robots_at_one_spot_may_not_place_at_once(same_spot):
    instance, report = same_spot
    carries = [c for c in report.conflicts.clashes if (c.a_piece, c.b_piece) == ("carry", "carry")]
    assert carries, "both grippers on one line of the form at once must be a conflict"
    assert any(lo < 0.0 < hi for c in carries for lo, hi in c.forbidden)
    assert report.pairs == 1 and report.queries > 0 and report.seconds > 0
    # a plan in steps is measured at whole-step offsets only: forbidden intervals end at whole steps
    assert all(float(lo).is_integer() and float(hi).is_integer() for c in report.conflicts.clashes
               for lo, hi in c.forbidden)


def test_the_conflicts_hold_the_second_place_back(same_spot):
    instance, report = same_spot
    constrained = instance.with_conflicts(report.conflicts, report.unsafe)
    from pipeline.planning import cpsat

    free = cpsat.solve(instance, 10).schedule
    kept = cpsat.solve(constrained, 10).schedule
    assert ConflictIndex(constrained.conflicts).violations(free)
    assert not ConflictIndex(constrained.conflicts).violations(kept)
    assert kept.makespan > free.makespan


def test_a_team_whose_robots_meet_is_unsafe():
    """A team ply narrower than two wrists: its grips 200 mm apart, each robot from its rail."""
    cell = load_cell()
    plies = plies_artifact({"T1": (1200.0, 300.0)})
    mold = place_mold(plies, cell.spec.mold)
    assignment = assignment_artifact(cell, mold, {
        "T1": [grip(cell, mold, "rob1", "SV-1800", 0.0, -100.0), grip(cell, mold, "rob2", "SV-1800", 0.0, 100.0)],
    })
    instance = Instance(("rob1", "rob2"), (Job("T1", (JobOption("T1-a", ("rob1", "rob2"), 1, 2, 1),)),))
    report = measure_conflicts(instance, assignment, plies, cell, mold, unit_s=cell.spec.step_seconds,
                               period_s=cell.spec.step_seconds, clearance_mm=cell.spec.clearance_mm)
    assert ("T1", "T1-a") in report.unsafe
    assert "rob1 and rob2 come within" in report.unsafe[("T1", "T1-a")]


def test_a_plan_in_seconds_is_measured_at_every_offset_coarse_to_fine(same_spot):
    from pipeline.physics.clearance import ConflictTimer

    instance, stepwise = same_spot
    cell, plies, assignment, mold = _two_strips_on_one_line()
    seconds = Instance(instance.robots, tuple(
        Job(j.name, tuple(JobOption(o.id, o.robots, 10.0, 20.0, 10.0) for o in j.options)) for j in instance.jobs),
        time_unit="s", resolution=100)
    timer = ConflictTimer(cell, assignment, plies, mold, seconds, 1.0, period_s=None, clearance_mm=50.0)
    try:
        report = timer.run()
    finally:
        timer.close()
    carries = [c for c in report.conflicts.clashes if (c.a_piece, c.b_piece) == ("carry", "carry")]
    assert any(lo < 0.0 < hi for c in carries for lo, hi in c.forbidden)
    # the same pair at a whole step of 10 s is forbidden in seconds too, where the steps say so
    step_forbidden = {c.b_piece + c.a_piece: c.forbidden for c in stepwise.conflicts.clashes}
    for c in carries:
        for lo, hi in step_forbidden.get("carrycarry", []):
            for k in range(int(lo) + 1, int(hi)):
                assert any(a - 1e-9 <= 10.0 * k <= b + 1e-9 for a, b in c.forbidden), k


def test_a_robot_that_drives_into_the_mold_is_unsafe(same_spot):
    """The same strips on a mold 3.1 m wide (its margin 1.5 m): the robots' arms, whose turrets
    swing to 1.33 m from the cell's centre line, run into it on the way to the form; on the mold
    the plies need (margin 300 mm) the same motions keep clear of it."""
    _, clear = same_spot
    assert not clear.unsafe
    cell, plies, assignment, _ = _two_strips_on_one_line()
    wide = place_mold(plies, cell.spec.mold.model_copy(update={"margin_mm": 1500.0}))
    instance = Instance(("rob1", "rob2"), (Job("S1", (JobOption("S1-a", ("rob1",), 1, 2, 1),)),
                                           Job("S2", (JobOption("S2-a", ("rob2",), 1, 2, 1),))))
    report = measure_conflicts(instance, assignment, plies, cell, wide, unit_s=cell.spec.step_seconds,
                               period_s=cell.spec.step_seconds, clearance_mm=cell.spec.clearance_mm)
    assert set(report.unsafe) == {("S1", "S1-a"), ("S2", "S2-a")}
    for (ply, _), why in report.unsafe.items():
        robot = "rob1" if ply == "S1" else "rob2"
        assert why.startswith(f"{robot}'s link_") and "enters the mold" in why and "into its carry" in why, why


def test_a_motion_longer_than_its_slot_gets_the_steps_it_needs():
    """The strips with a pick slot of 0.3 steps (3 s), shorter than any pick: in a plan in steps the
    option takes the whole steps its pick needs (the simulation's verdict fails a motion more than
    the cell's ``overrun_s`` over its slot), and its conflicts are measured over them; in a plan in
    seconds, whose slots are the motions' own, such an option is unsafe."""
    cell, plies, assignment, mold = _two_strips_on_one_line()
    instance = Instance(("rob1", "rob2"), (Job("S1", (JobOption("S1-a", ("rob1",), 0.3, 2, 1),)),
                                           Job("S2", (JobOption("S2-a", ("rob2",), 1, 2, 1),))))
    report = measure_conflicts(instance, assignment, plies, cell, mold, unit_s=cell.spec.step_seconds,
                               period_s=cell.spec.step_seconds, clearance_mm=cell.spec.clearance_mm)
    assert not report.unsafe
    assert report.stretched == {("S1", "S1-a"): {"pick": 1.0}}
    in_seconds = measure_conflicts(instance, assignment, plies, cell, mold, unit_s=10.0, period_s=None,
                                   clearance_mm=cell.spec.clearance_mm)
    assert set(in_seconds.unsafe) == {("S1", "S1-a")}
    why = in_seconds.unsafe[("S1", "S1-a")]
    assert "its pick takes" in why and "more than its 3 s slot" in why, why


def test_the_plan_gives_an_option_the_slots_its_motions_need():
    from pipeline.artifacts import ConflictsArtifact, StretchedOption
    from pipeline.planning import cpsat
    from pipeline.planning.validate import validate_schedule
    from pipeline.stages.plan import with_slots

    instance = Instance(("rob1", "rob2"), (Job("S1", (JobOption("S1-a", ("rob1",), 1, 2, 1),)),
                                           Job("S2", (JobOption("S2-a", ("rob2",), 1, 2, 1),))))
    found = ConflictsArtifact(producer={"stage": "plan"}, inputs=[], params={}, clearance_mm=50.0, time_unit="step",
                              sample_dt_s=0.05, seconds=0.0, option_pairs=0, distance_queries=0,
                              stretched=[StretchedOption(ply="S1", option="S1-a", slots={"pick": 2.0, "return": 2.0})])
    fitted = with_slots(instance, found)
    option = fitted.jobs[0].options[0]
    assert (option.pick, option.place, option.ret) == (2.0, 2.0, 2.0)
    assert fitted.jobs[1] == instance.jobs[1]
    schedule = cpsat.solve(fitted, 10).schedule
    validate_schedule(fitted, schedule)
    picks = {s.job: s.duration for s in schedule.steps if s.kind == "pick"}
    assert picks == {"S1": 2.0, "S2": 1.0}
