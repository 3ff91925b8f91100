"""Stage 3 end to end on a tiny run folder built in code: artifacts, PDDL files, compare, errors."""

import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.artifacts import (
    AssignmentArtifact,
    CellRef,
    ComparisonArtifact,
    Curvature,
    DependenciesArtifact,
    Grip,
    MaterialProps,
    Mesh,
    MinRect,
    Option,
    PlanArtifact,
    Ply,
    PlyAssignment,
    PliesArtifact,
    Pose,
    Producer,
    TablePlacement,
    ToolSurface,
    transitive_closure,
)
from pipeline.errors import BadInput, Infeasible, MissingTool
from pipeline.planning import engines
from pipeline.cell.model import load_cell
from pipeline.planning.kinematic import KinematicTimer
from pipeline.runfiles import dump_artifact, input_ref, load_artifact, sha256_file
from pipeline.stages import plan

CELL = Path(__file__).resolve().parents[2] / "cells" / "default.yaml"
EYE = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
DOWN = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]  # TCP z down into the ply, x along cell x
NAMES = ["P1", "P2", "P3"]  # P1, P2 single (either robot); P3 a team ply on top of P1


def square(x0: float) -> list[list[float]]:
    return [[x0, 0.0], [x0 + 400.0, 0.0], [x0 + 400.0, 300.0], [x0, 300.0]]


def make_run(run_dir: Path, *, infeasible: str = None, team_half_gap_mm: float = 450.0) -> Path:
    """A run folder up to assign: P1, P2 for either robot, P3 a team ply whose two TCPs lie
    ``2 × team_half_gap_mm`` apart (300 mm apart, the two wrists meet)."""
    material = MaterialProps(
        name="GF", areal_weight_kg_m2=0.3, thickness_mm=0.25, air_permeable=True,
        bending_rigidity_Nm=1e-4, max_strain=0.02, friction=0.4, tack_Pa=0.0, source="test",
    )
    plies = []
    for index, name in enumerate(NAMES):
        flat = square(500.0 * index)
        nodes_3d = [[x, y, 0.0] for x, y in flat]
        plies.append(Ply(
            name=name, index=index, sequence=f"S{index}", material="GF", direction_deg=0.0, area_m2=0.12,
            perimeter_mm=1400.0, contour_2d=flat, contour_3d=nodes_3d,
            mesh=Mesh(nodes_2d=flat, nodes_3d=nodes_3d, triangles=[[0, 1, 2], [0, 2, 3]]),
            curvature=Curvature(**{"class": "flat"}), min_rect_2d=MinRect(center=[0, 0], size=[400, 300], angle_deg=0),
        ))
    tool = ToolSurface(kind="plane", point=[0, 0, 0], normal=[0, 0, 1], bounds_min=[0, 0, 0], bounds_max=[1400, 300, 0])
    plies_artifact = PliesArtifact(
        producer=Producer(stage="parse"), inputs=[], part="test", plybook="test.xml",
        materials=[material], tool_surface=tool, plies=plies,
    )
    direct = np.zeros((3, 3), int)
    direct[0, 2] = 1  # P3 lies on P1
    deps = DependenciesArtifact(
        producer=Producer(stage="parse"), inputs=[], plies=NAMES, direct=direct.tolist(),
        closure=transitive_closure(direct).tolist(), hasse=direct.tolist(),
    )
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "plies.json").write_text(dump_artifact(plies_artifact))
    (run_dir / "dependencies.json").write_text(dump_artifact(deps))

    def grip(robot, pick_x, drop_x, y=0.0):
        return Grip(
            robot=robot, gripper="SV-1800", grip_point_2d=[200, 150 + y], grip_axis_2d=[1, 0], drop_point_3d=[200, 150 + y, 0],
            pick_tcp=Pose(position=[pick_x, y, 851], rotation=DOWN), drop_tcp=Pose(position=[drop_x, y, 1001], rotation=DOWN),
        )

    assigned = []
    for name in NAMES:
        if name == infeasible:
            assigned.append(PlyAssignment(name=name, options=[], infeasible_reason="too big for any gripper"))
            continue
        if name == "P3":
            half = team_half_gap_mm
            options = [Option(id="team", robots=["rob1", "rob2"],
                              grips=[grip("rob1", 1600, 5200, -half), grip("rob2", 1600, 5200, half)])]
        else:
            options = [Option(id=f"solo-{r}", robots=[r], grips=[grip(r, 1600, 5200)]) for r in ("rob1", "rob2")]
        assigned.append(PlyAssignment(name=name, options=options, table=TablePlacement(offset=[1000, -150, 850], angle_deg=90)))
    assignment = AssignmentArtifact(
        producer=Producer(stage="assign"),
        inputs=[input_ref(run_dir / "plies.json", run_dir)],
        cell=CellRef(name="two-robot track cell", sha256=sha256_file(CELL), path=str(CELL)),
        robots=["rob1", "rob2"],
        part_pose=Pose(position=[4500, -150, 1000], rotation=EYE),
        plies=assigned,
    )
    (run_dir / "assignment.json").write_text(dump_artifact(assignment))
    return run_dir


@pytest.fixture
def run_dir(tmp_path):
    return make_run(tmp_path / "run")


def test_optimal_plan_artifact(run_dir):
    result = plan.run(run_dir, approach="optimal")
    again = load_artifact(run_dir / "plan.json", PlanArtifact, stage_hint="layup plan")
    assert again == result
    # the robots' conflicts cost time here: proven optimal under them, beside the unconstrained optimum
    assert result.status == "optimal" and result.makespan == result.lower_bound
    assert result.unconstrained_optimum.makespan == 9 and result.unconstrained_optimum.status == "optimal"
    assert result.makespan >= 9 and result.clearance_mm == 50.0 and result.conflicts > 0
    assert (run_dir / "conflicts.json").is_file() and any(i.path == "conflicts.json" for i in result.inputs)
    assert result.time_unit == "step" and result.step_seconds == 10.0
    assert result.params == {"approach": "optimal", "planner": None, "time_limit": 60.0, "durations": "abstract",
                             "compare": False, "clearance": None}
    assert len(result.actions) == 9
    pick = next(a for a in result.actions if a.kind == "pick" and a.ply == "P1")
    # the flat square turned 90° about z and moved by the table offset
    assert np.allclose(pick.geometry.vertices[1], [1000, 250, 850])
    place = next(a for a in result.actions if a.kind == "place" and a.ply == "P3")
    assert np.allclose(place.geometry.vertices[0], [5500, -150, 1000])
    assert sorted(t.robot for t in place.geometry.tcps) == ["rob1", "rob2"]
    assert all(a.ply is None for a in result.actions if a.kind == "return")
    # P3 (on P1) is placed after P1
    p1 = next(a for a in result.actions if a.kind == "place" and a.ply == "P1")
    assert place.start >= p1.start + p1.duration
    assert "(:durative-action" in (run_dir / "pddl" / "domain.pddl").read_text()
    assert set(json.loads((run_dir / "pddl" / "names.json").read_text()).values()) == {*NAMES, "rob1", "rob2"}


def test_a_ply_whose_only_option_crashes_the_cell_is_infeasible(tmp_path):
    run_dir = make_run(tmp_path / "run", team_half_gap_mm=150.0)
    with pytest.raises(Infeasible) as caught:
        plan.run(run_dir, approach="optimal")
    assert caught.value.plies and set(caught.value.plies) == {"P3"}
    assert "keeps the robots 50 mm apart" in caught.value.line() and "rob1 and rob2 come within" in caught.value.line()
    assert not (run_dir / "plan.json").exists() and (run_dir / "conflicts.json").is_file()


def test_compare_writes_every_approach(run_dir):
    seen = []
    result = plan.run(run_dir, approach="temporal", time_limit=10, compare=True, progress=lambda *a: seen.append(a))
    names = [name for name, *_ in seen]
    assert ("plan: temporal", 1, 1) in seen and names.index("plan: optimal") < names.index("plan: temporal")
    assert names[0] == "robot clearance"  # the conflicts are measured before any plan
    assert result.approach == "temporal" and result.planner == "kairos"
    comparison = load_artifact(run_dir / "comparison.json", ComparisonArtifact, stage_hint="layup plan")
    rows = {r.approach: r for r in comparison.results}
    assert set(rows) == {"traditional", "simple", "parallel", "temporal", "optimal"}
    assert rows["traditional"].makespan == 12 and rows["optimal"].makespan >= comparison.unconstrained_optimum.makespan == 9
    for row in rows.values():
        if row.makespan is not None:
            assert row.makespan >= rows["optimal"].makespan
            assert (run_dir / "plans" / f"{row.approach}.json").is_file()
    assert "(:durative-action" in (run_dir / "pddl" / "domain.pddl").read_text()


def test_kinematic_durations_are_the_motions_times(run_dir):
    result = plan.run(run_dir, approach="traditional", durations="kinematic")
    assert result.time_unit == "s" and result.step_seconds is None
    assert any(ref.path.endswith("default.yaml") for ref in result.inputs)
    cell = load_cell(CELL)
    assignment = load_artifact(run_dir / "assignment.json", AssignmentArtifact, stage_hint="layup assign")
    plies = load_artifact(run_dir / "plies.json", PliesArtifact, stage_hint="layup parse")
    timer = KinematicTimer(cell, assignment, plies)
    gripper = cell.gripper("SV-1800")
    axis = cell.robot("rob1").axis
    v, a = axis.velocity_mm_s, axis.acceleration_mm_s2
    drive = 3600 / v + v / a  # the 3.6 m from table to mold, rest to rest at the axis limits: 2.4 + 1.0 s
    busy = 0.0
    for pick in (a for a in result.actions if a.kind == "pick"):
        option = next(o for o in assignment.ply(pick.ply).options if o.id == pick.option)
        times = timer.times(pick.ply, option)
        slots = times.slots()
        place = next(a for a in result.actions if a.kind == "place" and a.ply == pick.ply)
        ret = next(a for a in result.actions if a.kind == "return" and a.start >= place.start + place.duration - 1e-9
                   and a.robots == place.robots)
        assert (pick.duration, place.duration, ret.duration) == pytest.approx(slots)
        for slot, need in zip(slots, (times.pick_s, times.place_s, times.return_s)):
            assert need <= slot < need + 0.01
        # more than the old model's rail-and-dwell count: the approach, descent, lift and swings take time too
        assert pick.duration > gripper.pick_seconds + 1.0
        assert place.duration > drive + gripper.place_seconds + 0.5
        assert ret.duration > drive
        busy += sum(slots)
    assert result.makespan == pytest.approx(busy)  # traditional: one ply after the other


def test_infeasible_ply_is_named_and_nothing_written(tmp_path):
    run_dir = make_run(tmp_path / "bad", infeasible="P2")
    with pytest.raises(Infeasible, match="P2.*too big"):
        plan.run(run_dir, approach="optimal")
    assert not (run_dir / "plan.json").exists()


def test_bad_planner_and_missing_java(run_dir, monkeypatch):
    with pytest.raises(BadInput, match="does not serve"):
        plan.run(run_dir, approach="temporal", planner="enhsp")
    monkeypatch.setattr(engines, "java_version", lambda: None)
    with pytest.raises(MissingTool, match="Java"):
        plan.run(run_dir, approach="simple", planner="enhsp")
    assert not (run_dir / "plan.json").exists()


def test_stale_assignment_is_refused(run_dir):
    (run_dir / "plies.json").write_text((run_dir / "plies.json").read_text() + " ")
    with pytest.raises(BadInput, match="changed"):
        plan.run(run_dir, approach="traditional")


def test_the_recorded_cell_is_required_and_never_replaced(run_dir):
    assignment = json.loads((run_dir / "assignment.json").read_text())
    assignment["cell"]["path"] = str(run_dir / "nowhere.yaml")
    (run_dir / "assignment.json").write_text(json.dumps(assignment))
    # kinematic durations need its motions, abstract ones its step_seconds: no default cell stands in
    for durations in ("kinematic", "abstract"):
        with pytest.raises(BadInput, match="nowhere.yaml not found"):
            plan.run(run_dir, approach="traditional", durations=durations)
    assert not (run_dir / "plan.json").exists()


def test_a_team_s_second_layout_is_planned_only_when_its_first_is_unsafe():
    from pipeline.planning.model import Instance, Job, JobOption

    def job(name, *ids):
        return Job(name, tuple(JobOption(i, ("rob1", "rob2") if "+" in i else (i,), 1, 2, 1) for i in ids), ())

    instance = Instance(("rob1", "rob2"), (job("A", "rob1+rob2", "rob1+rob2:across"), job("B", "rob1+rob2", "rob1+rob2:across"),
                                           job("C", "rob1", "rob2")))
    unsafe = {("B", "rob1+rob2"): "its robots come within 30 mm"}
    # A keeps its rims along the axis; B, whose first layout is unsafe, its second; C both robots
    assert plan.spare_layouts(instance, unsafe) == {("A", "rob1+rob2:across")}


def test_one_robot_s_spare_is_planned_only_when_every_team_layout_is_unsafe():
    from pipeline.planning.model import Instance, Job, JobOption

    def job(name):
        team = [JobOption(i, ("rob1", "rob2"), 1, 2, 1) for i in ("rob1+rob2", "rob1+rob2:across")]
        return Job(name, tuple(team + [JobOption(f"{r}:spare", (r,), 1, 2, 1, spare=True) for r in ("rob1", "rob2")]), ())

    instance = Instance(("rob1", "rob2"), (job("A"), job("B"), job("C")))
    unsafe = {("B", "rob1+rob2"): "its robots meet", ("C", "rob1+rob2"): "its robots meet",
              ("C", "rob1+rob2:across"): "its robots meet", ("C", "rob1:spare"): "rob1 hits the mold"}
    left_out = plan.spare_layouts(instance, unsafe)
    # A: its first layout, no spare; B: its second layout, no spare; C: the spare that is safe
    assert left_out == {("A", "rob1+rob2:across"), ("A", "rob1:spare"), ("A", "rob2:spare"),
                        ("B", "rob1:spare"), ("B", "rob2:spare")}
    planned = instance.with_conflicts(None, set(unsafe) | left_out)
    assert [[o.id for o in j.options] for j in planned.jobs] == [["rob1+rob2"], ["rob1+rob2:across"], ["rob2:spare"]]


def test_a_team_layout_behind_a_spare_is_planned_only_when_that_spare_is_unsafe_too():
    from pipeline.planning.model import Instance, Job, JobOption

    def job(name):   # rims along the axis, one robot's two bars, then the layout across that folds (a spare)
        return Job(name, (JobOption("rob1+rob2", ("rob1", "rob2"), 1, 2, 1),
                          JobOption("rob2:spare+second", ("rob2",), 1, 2, 1, spare=True),
                          JobOption("rob1+rob2:across", ("rob1", "rob2"), 1, 2, 1, spare=True)), ())

    instance = Instance(("rob1", "rob2"), (job("A"), job("B")))
    unsafe = {("A", "rob1+rob2"): "its robots meet", ("B", "rob1+rob2"): "its robots meet",
              ("B", "rob2:spare+second"): "rob2 hits the mold"}
    planned = instance.with_conflicts(None, set(unsafe) | plan.spare_layouts(instance, unsafe))
    assert [[o.id for o in j.options] for j in planned.jobs] == [["rob2:spare+second"], ["rob1+rob2:across"]]
