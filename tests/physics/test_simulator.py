"""Playing a plan: a single-robot strip and a team ply through pick, transport and drop."""

import numpy as np
import pytest
from factories.sims import plan_artifact, two_ply_case

from pipeline.artifacts import DependenciesArtifact, PlanArtifact
from pipeline.cell.model import load_cell
from pipeline.cell.motion import hang_m, held_bars, obstacle_top_m
from pipeline.cell.robot import RobotKinematics
from pipeline.errors import Infeasible
from pipeline.planning import solve
from pipeline.planning.build import build_instance, plan_actions
from pipeline.physics.choreography import Choreographer, selected_actions
from pipeline.artifacts import RobotDistance
from pipeline.physics.simulator import (
    CLEARANCE_CAP_M,
    COLLISION_DT_S,
    ActionError,
    SimulationDiverged,
    _Clearance,
    mold_solid_m,
    simulate,
)


@pytest.fixture(scope="module")
def case():
    cell = load_cell()
    plies, assignment, plan, mold = two_ply_case(cell)
    return cell, plies, assignment, plan, mold


@pytest.fixture(scope="module")
def result(case):
    """The whole two-ply simulation (80 s of process), shared by the tests marked slow below."""
    cell, plies, assignment, plan, mold = case
    return simulate(plan, assignment, plies, cell, mold, unit_s=cell.spec.step_seconds)


@pytest.mark.slow
def test_both_plies_land_where_the_plybook_puts_them(case, result):
    outcomes = {p.name: p for p in result.plies}
    assert list(outcomes) == ["S1", "T1"]
    for ply in outcomes.values():
        # particles sit thickness/2 = 0.15 mm above Mesh_3D when laid exactly
        assert ply.placement_error_mm.mean < 3.0, ply
        assert ply.placement_error_mm.max < 15.0, ply
        assert not ply.breakaway
        assert ply.max_strain < 0.03  # the material's tear-away strain
        assert ply.particles > 10
        assert not ply.lost and ply.folded_triangles == 0
        assert ply.slide_mm is not None and ply.slide_mm < 5.0
        assert ply.fibre_deviation_deg.max < 3.0
    # anyone can recompute the placement error from the settled Mesh_3D nodes (part frame)
    for ply, outcome in zip(case[1].plies, result.plies):
        error = np.linalg.norm(np.asarray(outcome.settled_nodes_3d) - np.asarray(ply.mesh.nodes_3d), axis=1)
        assert len(error) == len(ply.mesh.nodes_3d)
        assert error.mean() == pytest.approx(outcome.placement_error_mm.mean, abs=0.01)
        assert error.max() == pytest.approx(outcome.placement_error_mm.max, abs=0.01)


@pytest.mark.slow
def test_team_ply_sags_between_its_grippers_and_the_held_strip_does_not(result):
    outcomes = {p.name: p for p in result.plies}
    # the 1000 × 100 strip lies wholly under its 1800 × 120 bar: nothing hangs
    assert outcomes["S1"].max_sag_mm < 5.0
    # the 800 mm wide team ply hangs between bars 680 mm apart; it sags, but far less than its
    # free half-width, and the concave form between the drop points is 26 mm deep
    assert 5.0 < outcomes["T1"].max_sag_mm < 150.0
    assert outcomes["T1"].max_gripper_load_N > 0.5 * 9.81 * 0.3 * 0.96 / 2  # each bar carries about half the weight


@pytest.mark.slow
def test_plan_fits_its_slots_and_nothing_collides(result):
    assert result.overruns == []
    assert result.collisions == []
    assert result.process_seconds == pytest.approx(80.0)  # 8 steps of 10 s


@pytest.mark.slow
def test_robot_clearance_is_sampled_at_every_check_and_its_minimum_kept(result):
    series = result.robot_clearance
    times = np.array([s.time for s in series])
    values = np.array([s.value for s in series])
    assert len(series) == pytest.approx(result.process_seconds / COLLISION_DT_S, abs=2)
    assert np.all(np.diff(times) > 0) and np.all(values <= 1000.0 * CLEARANCE_CAP_M)
    closest = result.min_robot_distance
    assert closest.value == pytest.approx(values.min(), abs=0.1)
    assert closest.time == pytest.approx(times[values.argmin()], abs=1e-3)
    assert [b.split("/")[0] for b in closest.bodies] == ["rob1", "rob2"]
    # the robots come closest while both work on the team ply T1 (from 40 s on), never into each other
    assert 0.0 < closest.value < 1000.0 and closest.time > 40.0


def test_team_moves_in_step_and_keeps_its_spacing_on_the_carry(case):
    cell, plies, assignment, plan, mold = case
    kin = {r: RobotKinematics(cell, r) for r in ("rob1", "rob2")}
    top = float(mold_solid_m(mold)[0][:, 2].max())
    choreo = Choreographer(cell, assignment, plies, kin, cell.spec.step_seconds, top).build(selected_actions(plan, None))
    place = next(p for p in choreo.played if p.action.kind == "place" and p.action.ply == "T1")
    gaps = []
    for t in np.linspace(place.start_s, place.start_s + 6.0, 60):
        p1 = kin["rob1"].fk(choreo.timelines["rob1"].q("rob1", t))[:3, 3]
        p2 = kin["rob2"].fk(choreo.timelines["rob2"].q("rob2", t))[:3, 3]
        gaps.append(np.linalg.norm(p1 - p2))
    assert np.ptp(gaps) < 0.01  # flat 680 mm → 677 mm chord in the form
    # the carry passes high enough that the hanging ply clears the mold
    z_max = max(kin["rob1"].fk(choreo.timelines["rob1"].q("rob1", t))[2, 3]
                for t in np.linspace(place.start_s, place.end_s, 80))
    held = [g for g in assignment.ply("T1").options[0].grips]
    assert z_max > top + hang_m(np.asarray(plies.plies[1].mesh.nodes_2d), held_bars(held, cell))


def test_a_motion_that_does_not_fit_its_slot_is_reported_and_played_late(case):
    cell, plies, assignment, _, mold = case
    squeezed = plan_artifact(assignment, [("pick", "S1", 0, 0.2), ("place", "S1", 0.2, 0.5), ("return", "S1", 0.7, 0.3)])
    kin = {r: RobotKinematics(cell, r) for r in ("rob1", "rob2")}
    choreo = Choreographer(cell, assignment, plies, kin, cell.spec.step_seconds, 1.5).build(selected_actions(squeezed, None))
    assert [o.action for o in choreo.overruns] == ["a0", "a1", "a2"]
    for overrun in choreo.overruns:
        assert overrun.needed_s > overrun.slot_s
    starts = [p.start_s for p in choreo.played]
    assert starts[1] == pytest.approx(choreo.played[0].end_s)  # the place waits for the pick to finish
    assert starts[1] > 0.2 * cell.spec.step_seconds


def test_max_plies_keeps_the_first_picked_plies_and_their_returns(case):
    _, _, _, plan, _ = case
    kept = selected_actions(plan, 1)
    assert [(a.kind, a.ply) for a in kept] == [("pick", "S1"), ("place", "S1"), ("return", None)]


def test_kinematic_slots_cover_the_motions_the_robots_make(case):
    """Plan the two plies with kinematic durations; every motion the simulation then builds fits its
    slot, and by less than one centisecond (the slots are the motions' own times, rounded up)."""
    cell, plies, assignment, _, mold = case
    names = [p.name for p in plies.plies]
    none = np.zeros((len(names), len(names)), int).tolist()
    deps = DependenciesArtifact(producer={"stage": "test"}, inputs=[], plies=names, direct=none, closure=none, hasse=none)
    instance = build_instance(assignment, deps, names, "kinematic", cell, plies=plies)
    outcome = solve.plan(instance, "optimal", time_limit=10)
    actions = plan_actions(outcome.schedule, assignment, plies)
    plan = PlanArtifact(producer={"stage": "test"}, inputs=[], approach="optimal", planner="cpsat", status=outcome.status,
                        makespan=outcome.makespan, time_unit="s", solve_seconds=0.0, lower_bound=None,
                        durations="kinematic", actions=actions)
    kin = {r: RobotKinematics(cell, r) for r in ("rob1", "rob2")}
    choreo = Choreographer(cell, assignment, plies, kin, 1.0, obstacle_top_m(cell, mold), mold).build(selected_actions(plan, None))
    assert choreo.overruns == []
    for played in choreo.played:
        assert played.start_s == pytest.approx(played.action.start)  # nothing was held up
        motion = sum(p.trajectory.duration_s for p in choreo.timelines[played.action.robots[0]].pieces
                     if played.start_s - 1e-9 <= p.t0_s < played.end_s - 1e-9)
        assert played.action.duration - 0.01 < motion <= played.action.duration + 1e-9, played.action.id
    assert choreo.end_s == pytest.approx(outcome.makespan)


def test_clearance_samples_are_capped_and_the_minimum_is_the_first_smallest():
    clearance = _Clearance(cap_m=1.0)
    assert clearance.minimum() is None
    clearance.update(0.0, None)                              # nothing within the cap
    assert clearance.minimum() == RobotDistance(value=1000.0, time=0.0)   # the cap, said so by no bodies
    clearance.update(0.5, (0.4, "rob2/link_6", "rob1/gripper"))
    clearance.update(1.0, (0.25, "rob1/link_5", "rob2/link_5"))
    clearance.update(1.5, (0.25, "rob1/link_6", "rob2/link_5"))
    clearance.update(2.0, None)
    assert [(s.time, s.value) for s in clearance.samples] == [(0.0, 1000.0), (0.5, 400.0), (1.0, 250.0),
                                                               (1.5, 250.0), (2.0, 1000.0)]
    assert clearance.minimum() == RobotDistance(value=250.0, time=1.0, bodies=["rob1/link_5", "rob2/link_5"])


def test_a_robot_link_near_a_held_ply_is_a_contact_but_its_holders_grippers_are_not(case, monkeypatch):
    """With a margin of 6 m every robot link is "near" the strip rob1 carries: rob2's links and
    rob1's arm are reported as touching it, rob1's gripper tooling (the grip) never."""
    from pipeline.physics import simulator

    cell, plies, assignment, plan, mold = case
    monkeypatch.setattr(simulator, "PLY_MARGIN_M", 6.0)
    result = simulate(plan, assignment, plies, cell, mold, unit_s=cell.spec.step_seconds, max_plies=1)
    touching = [c for c in result.collisions if "ply:S1" in c.bodies]
    links = {b for c in touching for b in c.bodies if b != "ply:S1"}
    assert {b.split("/")[0] for b in links} == {"rob1", "rob2"}
    assert any(b.startswith("rob2/") and b != "rob2/gripper" for b in links)
    assert not links & {"rob1/gripper", "rob1/tool0", "rob1/tcp"}
    grasp = next(e for e in result.choreography.events if e.kind == "grasp")
    assert min(c.time for c in touching) == pytest.approx(grasp.time_s, abs=COLLISION_DT_S + 1e-6)


def test_simulation_failures_are_infeasible_with_one_line_naming_the_ply(case):
    _, _, _, plan, _ = case
    diverged = SimulationDiverged("T1", 12.345)
    assert isinstance(diverged, Infeasible) and diverged.exit_code == 3
    assert (diverged.ply, diverged.time_s) == ("T1", 12.345)
    assert diverged.line() == "ply 'T1': simulation diverged at t = 12.35 s"
    pick = plan.actions[0]
    failed = ActionError(pick, "no IK at the drop")
    assert isinstance(failed, Infeasible) and failed.exit_code == 3
    assert (failed.action, failed.ply, failed.fault) == (pick, "S1", "no IK at the drop")
    assert failed.line() == "ply 'S1': action a0: no IK at the drop"



@pytest.mark.slow
def test_an_l_held_by_a_team_and_a_second_bar_lands_where_the_plybook_puts_it(tmp_path):
    # an L of 1.6 × 1.6 m with an 0.8 × 0.8 m notch on the concave cylinder (R 2.2 m): two bars leave its
    # leg unheld (a flap of 7 bending lengths, which folds); one robot's second bar holds it
    from factories.cells import l_shape, make_plies
    from factories.sims import PRODUCER
    from pipeline.artifacts import AssignmentArtifact
    from pipeline.cell.assign import assign
    from pipeline.physics.grasps import rehearse_option

    cell = load_cell()
    plies = make_plies([l_shape(1600, 1600, 800, 800)])
    result = assign(plies, cell, rehearse=rehearse_option)
    (ply,) = result.plies
    assert any(g.second_bar is not None for g in ply.options[0].grips)
    X_CP = result.mold.X_CP
    assignment = AssignmentArtifact(
        schema="layup.assignment/1", producer=PRODUCER, inputs=[],
        cell={"name": cell.name, "sha256": cell.sha256, "path": str(cell.path)}, robots=result.robots,
        part_pose={"position": X_CP[:3, 3].tolist(), "rotation": X_CP[:3, :3].tolist()},
        mold=result.mold.info(), plies=result.plies)
    plan = plan_artifact(assignment, [("pick", "P1", 0, 1), ("place", "P1", 1, 2), ("return", "P1", 3, 1)])
    run = simulate(plan, assignment, plies, cell, result.mold, unit_s=cell.spec.step_seconds)
    (outcome,) = run.plies
    assert outcome.placement_error_mm.mean < 2.0 and outcome.placement_error_mm.max < 5.0, outcome
    assert outcome.folded_triangles == 0 and not outcome.breakaway
    assert outcome.fibre_deviation_deg.max < 3.0
    assert run.collisions == [] and run.overruns == []
    assert run.min_robot_distance.value > cell.spec.clearance_mm
