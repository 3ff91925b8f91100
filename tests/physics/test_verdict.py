"""The verdict names every fault of a simulation, and is ok only when there is none."""

import pytest

from pipeline.artifacts import Collision, PlacementError, PlyOutcome, SlotOverrun
from pipeline.cell.model import ToleranceSpec
from pipeline.physics.verdict import judge

ROBOTS = ["rob1", "rob2"]


def _ply(name, mean=0.8, worst=1.9, **more):
    return PlyOutcome(name=name, max_sag_mm=20.0, max_strain=0.004, breakaway=more.pop("breakaway", False),
                      placement_error_mm=PlacementError(mean=mean, max=worst), **more)


def test_a_clean_run_is_ok():
    verdict = judge([_ply("A"), _ply("B", slide_mm=1.0, fibre_deviation_deg=PlacementError(mean=0.5, max=1.0))],
                    [Collision(time=3.0, bodies=["rob1/gripper", "mold"])], [], ROBOTS)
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


def test_folds_robot_collisions_and_overruns():
    collisions = [Collision(time=12.5, bodies=["rob1/link_6", "rob2/gripper"]),
                  Collision(time=14.0, bodies=["rob2/gripper", "table"])]
    overruns = [SlotOverrun(action="a4", needed_s=26.5, slot_s=24.0), SlotOverrun(action="a5", needed_s=10.2, slot_s=10.0)]
    verdict = judge([_ply("A", folded_triangles=3)], collisions, overruns, ROBOTS)
    kinds = [r.kind for r in verdict.reasons]
    assert kinds == ["fold", "collision", "overrun"]
    assert "1 robot–robot contacts, the first at t = 12.5 s" in verdict.reasons[1].detail
    assert "1 motions overrun" in verdict.reasons[2].detail          # 0.2 s is within the default 0.5 s


def test_tolerances_are_parameters():
    loose = ToleranceSpec(placement_mean_mm=3.0, placement_max_mm=8.0)
    assert judge([_ply("A", mean=2.5, worst=7.0)], [], [], ROBOTS, loose).status == "ok"
