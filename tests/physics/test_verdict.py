"""The verdict names every fault of a simulation, and is ok only when there is none."""

import pytest

from pipeline.artifacts import Collision, PlacementError, PlyOutcome, RobotDistance, SlotOverrun
from pipeline.cell.model import ToleranceSpec
from pipeline.physics.verdict import judge

ROBOTS = ["rob1", "rob2"]


def _ply(name, mean=0.8, worst=1.9, **more):
    return PlyOutcome(name=name, max_sag_mm=20.0, max_strain=more.pop("max_strain", 0.004),
                      breakaway=more.pop("breakaway", False),
                      placement_error_mm=PlacementError(mean=mean, max=worst), **more)


def test_a_clean_run_is_ok():
    verdict = judge([_ply("A"), _ply("B", slide_mm=1.0, fibre_deviation_deg=PlacementError(mean=0.5, max=1.0))],
                    [], [], ROBOTS)
    assert verdict.status == "ok" and verdict.reasons == [] and verdict.line() == "verdict: ok"


@pytest.mark.parametrize("outcome, kind", [
    (_ply("A", mean=180.0, worst=455.0), "lost"),
    (_ply("A", lost=True), "lost"),
    (_ply("A", breakaway=True), "breakaway"),
    (_ply("A", slide_mm=40.0), "slid"),
    (_ply("A", mean=2.5, worst=4.0), "placement"),
    (_ply("A", mean=1.0, worst=7.0), "placement"),
    (_ply("A", fibre_deviation_deg=PlacementError(mean=1.0, max=4.2)), "fibre"),
])
def test_each_fault_is_a_reason_naming_the_ply(outcome, kind):
    verdict = judge([outcome, _ply("B")], [], [], ROBOTS)
    assert verdict.status == "failed"
    assert [(r.kind, r.ply) for r in verdict.reasons] == [(kind, "A")]
    assert "FAILED" in verdict.line() and kind in verdict.line()


def test_a_ply_torn_away_and_lost_names_both_the_tear_first():
    verdict = judge([_ply("A", mean=275.0, worst=763.0, breakaway=True, max_strain=0.0305), _ply("B")], [], [], ROBOTS)
    assert [(r.kind, r.ply) for r in verdict.reasons] == [("breakaway", "A"), ("lost", "A")]
    assert "3.0%" in verdict.reasons[0].detail


def test_folds_robot_collisions_and_overruns():
    collisions = [Collision(time=12.5, bodies=["rob1/link_6", "rob2/gripper"]),
                  Collision(time=14.0, bodies=["rob2/gripper", "table"])]
    overruns = [SlotOverrun(action="a4", needed_s=26.5, slot_s=24.0), SlotOverrun(action="a5", needed_s=10.2, slot_s=10.0)]
    verdict = judge([_ply("A", folded_triangles=3)], collisions, overruns, ROBOTS)
    kinds = [r.kind for r in verdict.reasons]
    assert kinds == ["fold", "collision", "collision", "overrun"]
    assert "1 robot–robot contacts, the first at t = 12.5 s" in verdict.reasons[1].detail
    assert "1 robot contacts with the table, the first at t = 14.0 s (rob2/gripper)" in verdict.reasons[2].detail
    assert "1 motions overrun" in verdict.reasons[3].detail          # 0.2 s is within the default 0.5 s


def test_tolerances_are_parameters():
    loose = ToleranceSpec(placement_mean_mm=3.0, placement_max_mm=8.0)
    assert judge([_ply("A", mean=2.5, worst=7.0)], [], [], ROBOTS, loose).status == "ok"


def test_a_robot_touching_a_held_ply_is_a_collision_of_that_ply():
    collisions = [Collision(time=20.0, bodies=["ply:B", "rob2/link_4"]),
                  Collision(time=25.0, bodies=["ply:B", "rob1/link_5"]),
                  Collision(time=30.0, bodies=["mold", "rob1/link_2"])]   # robot–mold: a reason of its own
    verdict = judge([_ply("A"), _ply("B")], collisions, [], ROBOTS)
    assert [(r.kind, r.ply) for r in verdict.reasons] == [("collision", "B"), ("collision", None)]
    assert "2 robot contacts with it while held, the first at t = 20.0 s (rob2/link_4)" in verdict.reasons[0].detail


def test_robots_closer_than_the_clearance_are_one_collision_naming_distance_time_and_clearance():
    close = RobotDistance(value=31.4, time=112.25, bodies=["rob1/link_6", "rob2/gripper"])
    verdict = judge([_ply("A")], [], [], ROBOTS, min_robot_distance=close, clearance_mm=50.0)
    assert [(r.kind, r.ply) for r in verdict.reasons] == [("collision", None)]
    detail = verdict.reasons[0].detail
    assert "31 mm" in detail and "t = 112.2 s" in detail and "50 mm" in detail and "rob1/link_6" in detail
    # the same approach is fine in a cell that asks for less, and a far one in any
    assert judge([_ply("A")], [], [], ROBOTS, min_robot_distance=close, clearance_mm=30.0).status == "ok"
    far = RobotDistance(value=1000.0, time=0.0)   # never within the cap
    assert judge([_ply("A")], [], [], ROBOTS, min_robot_distance=far).status == "ok"
    # links inside each other: said so, not as a negative distance
    inside = RobotDistance(value=-142.5, time=352.0, bodies=["rob1/gripper", "rob2/link_5"])
    detail = judge([], [], [], ROBOTS, min_robot_distance=inside).reasons[0].detail
    assert "interpenetrated by 142 mm" in detail and "-" not in detail.split("(")[0]


def test_a_robot_link_in_the_mold_fails_the_verdict():
    from pipeline.artifacts import Collision
    from pipeline.physics.verdict import judge

    verdict = judge([], [Collision(time=11.7, bodies=["mold", "rob1/link_1"])], [], ["rob1", "rob2"])
    assert verdict.status == "failed"
    (reason,) = verdict.reasons
    assert reason.kind == "collision" and "with the mold" in reason.detail and "rob1/link_1" in reason.detail


def test_a_ply_laid_on_others_is_judged_where_it_belongs_on_them():
    # 2.4 mm off its Mesh_3D on the tool, which is the laminate under it: on the plies, 0.3 mm
    stacked = _ply("A", mean=2.4, worst=3.1, placement_error_on_stack_mm=PlacementError(mean=0.3, max=0.9))
    assert judge([stacked], [], [], ROBOTS).status == "ok"
    off = _ply("A", mean=0.3, worst=0.9, placement_error_on_stack_mm=PlacementError(mean=2.4, max=6.0))
    (reason,) = judge([off], [], [], ROBOTS).reasons
    assert reason.kind == "placement" and "on the plies under it 2.4 mm mean, 6.0 mm max" in reason.detail
