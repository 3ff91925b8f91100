"""Motion: straight Cartesian legs, IK paths, toppra timing within the joint limits, and the
actions' motions (the ones the simulation plays and the planner times)."""

import numpy as np
import pytest

from pipeline.artifacts import Grip, MaterialProps, Pose
from pipeline.cell.model import Cell, load_cell
from pipeline.cell.motion import (
    TEAM_SWING_MARGIN_M,
    TEAM_TRAVEL_SHARES,
    HELD_ACCELERATION_SCALE,
    RETRACT_KEEP_M,
    STEADY_S,
    TRAVEL_CLEARANCE_M,
    ActionMotions,
    MotionError,
    at_spacing,
    bars_as_carried,
    grip_pose,
    interpolate_poses,
    pose,
    roll_widening_m,
    solve_path,
    time_parameterise,
)
from pipeline.cell.laydown import first_contact, laydown
from pipeline.cell.mold import Mold
from pipeline.cell.poses import tcp_rotation
from pipeline.cell.robot import RobotKinematics
from pipeline.cell.spacing import team_spacing_limits
from pipeline.errors import Infeasible
from pipeline.geometry.surface import Surface


def test_time_parameterisation_respects_velocity_and_acceleration_limits():
    rng = np.random.default_rng(0)
    waypoints = rng.uniform(-1, 1, (6, 7))
    velocity = np.array([1.5, 2.0, 1.9, 1.9, 3.1, 3.0, 3.8])
    acceleration = np.array([1.5, 2.0, 1.3, 2.6, 7.0, 1.8, 1.9])
    trajectory = time_parameterise(waypoints, velocity, acceleration)
    t = np.linspace(0, trajectory.duration_s, 4001)
    q = trajectory.sample(t)
    assert np.allclose(q[0], waypoints[0], atol=1e-9) and np.allclose(q[-1], waypoints[-1], atol=1e-9)
    dq = np.gradient(q, t, axis=0)
    ddq = np.gradient(dq, t, axis=0)
    assert np.all(np.abs(dq).max(axis=0) <= velocity * 1.02)
    assert np.all(np.abs(ddq[5:-5]).max(axis=0) <= acceleration * 1.1)
    # time-optimal: at least one joint runs at (nearly) its limit
    assert np.max(np.abs(dq).max(axis=0) / velocity) > 0.9 or np.max(np.abs(ddq).max(axis=0) / acceleration) > 0.9


# a team's lift closing its bars by 1 mm (both arms mirrored), as the kinematic timer once made it
MIRRORED_LIFT = np.array([
    [1.783615053123648, -1.6816222012252213, -1.1975019257187314, 2.024351934068059, -1.8331464158799298e-09, 0.7439463200904025, 1.4599704543140735, 1.4163845626211744, 1.4599702223312905, -1.1975018963748856, 2.0243518912124845, -1.8330947667449284e-09, 0.7439463336021283, -1.6816224293090534],
    [1.7787300955655527, -1.6786649546801966, -1.2278400208389897, 2.013955203097535, 1.2280686123554898e-08, 0.7846810629166167, 1.4629276845872168, 1.4212695302836098, 1.462927474846608, -1.227839992140418, 2.0139551626352556, 1.2280741354579204e-08, 0.7846810746803138, -1.6786651930656173],
    [1.7736927579014343, -1.6756163171801044, -1.2566028242718885, 2.0017183998689196, 1.0931173796015808e-08, 0.8256806730873587, 1.465976323526334, 1.426306878378891, 1.4659761185166114, -1.2566027963827258, 2.001718361810277, 1.09312249910592e-08, 0.8256806832568281, -1.6756165479565874],
])


def test_a_mirrored_team_path_is_timed_like_one_arm():
    """toppra's seidel solver fails on this path's nearly duplicate constraint rows; the
    retry with limits tightened by parts per million times it as one arm alone."""
    velocity = np.tile([1.5, 2.0384, 1.9451, 1.9548, 3.1241, 3.002, 3.8397], 2)
    acceleration = np.tile([1.5, 1.98271, 1.26288, 2.56508, 7.03857, 1.76397, 1.87268], 2)
    team = time_parameterise(MIRRORED_LIFT, velocity, acceleration)
    one_arm = time_parameterise(MIRRORED_LIFT[:, :7], velocity[:7], acceleration[:7])
    assert team.duration_s == pytest.approx(one_arm.duration_s, rel=1e-4)


def test_a_straight_axis_move_takes_the_trapezoid_time():
    velocity = np.full(7, 10.0)
    velocity[0] = 1.5
    acceleration = np.full(7, 10.0)
    acceleration[0] = 1.5
    start, end = np.zeros(7), np.zeros(7)
    end[0] = 3.6
    trajectory = time_parameterise(np.stack([start, end]), velocity, acceleration)
    expected = 3.6 / 1.5 + 1.5 / 1.5  # cruise + (accelerate + decelerate) for a 3.6 m trapezoid
    assert trajectory.duration_s == pytest.approx(expected, rel=0.03)


def test_no_motion_gives_a_zero_length_hold():
    q = np.arange(7.0)
    trajectory = time_parameterise(np.stack([q, q, q]), np.ones(7), np.ones(7))
    assert trajectory.duration_s == 0.0
    assert np.array_equal(trajectory(5.0), q)


def test_interpolated_poses_stay_on_the_line_and_keep_orthonormal_rotations():
    a = pose([0, 0, 1], np.eye(3))
    R = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    b = pose([1, 2, 1], R)
    poses = interpolate_poses(a, b)
    assert len(poses) >= 23  # 2.24 m at 0.1 m a step
    for X in poses:
        p = X[:3, 3]
        assert np.linalg.norm(np.cross(p - a[:3, 3], b[:3, 3] - a[:3, 3])) < 1e-9
        assert np.allclose(X[:3, :3].T @ X[:3, :3], np.eye(3), atol=1e-9)
    assert np.allclose(poses[-1], b)


def test_ik_path_follows_a_straight_lift_and_fails_out_of_reach():
    cell = load_cell()
    kin = RobotKinematics(cell, "rob1")
    q0 = kin.home(1.6)
    X0 = kin.fk(q0)
    X1 = X0.copy()
    X1[2, 3] -= 0.3
    path = solve_path(lambda X, q: kin.ik(X, q), interpolate_poses(X0, X1), q0)
    for q, X in zip(path, interpolate_poses(X0, X1)):
        assert np.linalg.norm(kin.fk(q)[:3, 3] - X[:3, 3]) < 1e-3
    far = X0.copy()
    far[1, 3] += 5.0
    with pytest.raises(MotionError):
        solve_path(lambda X, q: kin.ik(X, q), [far], q0)




DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])  # TCP x along cell x, z down into the ply


def _grip(robot: str, pick_mm, drop_mm) -> Grip:
    return Grip(robot=robot, gripper="SV-1800", grip_point_2d=[0.0, 0.0], grip_axis_2d=[1.0, 0.0],
                drop_point_3d=[0.0, 0.0, 0.0], pick_tcp=Pose(position=pick_mm, rotation=DOWN.tolist()),
                drop_tcp=Pose(position=drop_mm, rotation=DOWN.tolist()))


@pytest.fixture(scope="module")
def moves():
    cell = load_cell()
    kin = {r.name: RobotKinematics(cell, r.name) for r in cell.spec.robots}
    return ActionMotions(cell, kin, obstacle_top_m=1.2)


def test_a_job_cycle_runs_every_leg_and_ends_where_the_next_begins(moves):
    cell = moves.cell
    grip = _grip("rob1", [1600.0, -200.0, 851.0], [5200.0, -200.0, 1001.0])
    nodes = np.array([[-500.0, -50.0], [500.0, -50.0], [500.0, 50.0], [-500.0, 50.0]])  # under the bar: no hang
    pick, place, back = moves.cycle(["rob1"], {"rob1": grip}, nodes)
    assert [s.name for s in pick.segments] == ["to pick", "approach", "descend", "grip", "lift", "rise"]
    assert [s.name for s in place.segments] == ["carry", "steady", "drop", "press", "retreat"]
    assert [s.name for s in back.segments][-1] == "return"
    assert pick.segment_s("grip") == cell.gripper("SV-1800").pick_seconds
    assert place.segment_s("press") == cell.gripper("SV-1800").place_seconds
    kin = moves.kin["rob1"]
    approach = cell.spec.approach_mm / 1000.0
    # the lift ends approach_mm above the pick and the rise at the carry height above it (the table
    # is clear for the next pick), the retreat approach_mm above the drop, the return parked
    lift_end = pick.segments[4].trajectory(pick.segment_s("lift"))
    assert np.allclose(kin.fk(lift_end)[:3, 3], [1.6, -0.2, 0.851 + approach], atol=1e-3)
    travel_z = moves.travel_z_m(["rob1"], {"rob1": grip}, {"rob1": grip_pose(grip, "drop")}, nodes)
    assert travel_z >= moves.obstacle_top_m + TRAVEL_CLEARANCE_M > 0.851 + approach
    # the pick ends at the carry height, aside towards the robot's own rail (y = -1.8 m) where it
    # waits with the ply: RETRACT_KEEP_M from the rail line, out of the table's middle
    assert np.allclose(kin.fk(pick.q_end["rob1"])[:3, 3], [1.6, -1.8 + RETRACT_KEEP_M, travel_z], atol=1e-3)
    assert np.allclose(kin.fk(place.q_end["rob1"])[:3, 3], [5.2, -0.2, 1.001 + approach], atol=1e-3)
    assert np.array_equal(back.q_end["rob1"], moves.home["rob1"])
    # the carry takes at least the rest-to-rest time of its linear-axis travel at the axis limits
    # (the arm's reach covers the rest of the 3.6 m from the table to the mold)
    axis = cell.robot("rob1").axis
    v, a = axis.velocity_mm_s / 1000.0, axis.acceleration_mm_s2 / 1000.0
    carry = place.segments[0].trajectory
    rail = abs(carry(carry.duration_s)[0] - carry(0.0)[0])
    assert 2.0 < rail < 3.6
    drive = rail / v + v / a if rail > v * v / a else 2.0 * np.sqrt(rail / a)  # trapezoid (or triangle)
    assert place.segment_s("carry") > drive
    assert place.duration_s > drive + place.segment_s("press") + place.segment_s("drop") + place.segment_s("retreat")
    assert pick.segment_s("descend") > 0.0 and pick.segment_s("lift") > 0.0
    assert pick.offset_s("grip") == pytest.approx(sum(pick.segment_s(n) for n in ("to pick", "approach", "descend")))


def test_a_held_ply_is_carried_gently_and_steadied_before_it_is_laid(moves):
    grip = _grip("rob1", [1600.0, -200.0, 851.0], [5200.0, -200.0, 1001.0])
    nodes = np.array([[-500.0, -300.0], [500.0, -300.0], [500.0, 300.0], [-500.0, 300.0]])
    pick, place, _ = moves.cycle(["rob1"], {"rob1": grip}, nodes)
    limits = moves.limits["rob1"].acceleration

    def peak_acceleration(trajectory):
        t = np.linspace(0.0, trajectory.duration_s, 2001)
        ddq = np.gradient(np.gradient(trajectory.sample(t), t, axis=0), t, axis=0)
        return np.abs(ddq[10:-10]).max(axis=0) / limits

    carry, drop = (next(s.trajectory for s in place.segments if s.name == n) for n in ("carry", "drop"))
    for trajectory in (carry, drop):
        assert peak_acceleration(trajectory).max() <= HELD_ACCELERATION_SCALE * 1.1
    assert peak_acceleration(carry).max() > 0.8 * HELD_ACCELERATION_SCALE       # time-optimal under the scaled limits
    steady = next(s for s in place.segments if s.name == "steady")
    assert steady.trajectory.duration_s == STEADY_S
    assert np.allclose(steady.trajectory(0.0), carry(carry.duration_s))
    assert place.offset_s("drop") == pytest.approx(place.segment_s("carry") + STEADY_S)


def test_the_same_inputs_give_the_same_motion(moves):
    grip = _grip("rob2", [1600.0, 200.0, 851.0], [5200.0, 200.0, 1001.0])
    nodes = np.array([[-500.0, -300.0], [500.0, -300.0], [500.0, 300.0], [-500.0, 300.0]])
    first = [m.duration_s for m in moves.cycle(["rob2"], {"rob2": grip}, nodes)]
    again = [m.duration_s for m in moves.cycle(["rob2"], {"rob2": grip}, nodes)]
    assert first == again


def test_an_unreachable_drop_is_a_motion_error(moves):
    grip = _grip("rob1", [1600.0, -200.0, 851.0], [5200.0, 6000.0, 1001.0])
    with pytest.raises(MotionError) as error:
        moves.cycle(["rob1"], {"rob1": grip}, np.zeros((1, 2)))
    # one error hierarchy: a motion the robots cannot make is infeasible (exit 3), its line names the TCP
    assert isinstance(error.value, Infeasible) and error.value.exit_code == 3
    assert "TCP" in error.value.line() and "mm" in error.value.line()


def test_a_team_carries_its_ply_inside_the_admissible_spacing_band(moves):
    """A 1000 × 1700 mm ply gripped at its long rims (bar centre lines 1580 mm apart, flat), laid
    with the drop points 1200 mm apart (a chord): the team closes to the recommended carry spacing
    on the lift, carries at it to above the drop, and goes to the chord only on the final descent."""
    material = MaterialProps(name="NCF", areal_weight_kg_m2=0.3, thickness_mm=0.3, air_permeable=True,
                             bending_rigidity_Nm=2.682e-4, max_strain=0.03, friction=0.4, tack_Pa=10.0,
                             source="test")
    half = 790.0
    grips = {
        "rob1": _grip("rob1", [1600.0, -half, 851.0], [5200.0, -600.0, 1001.0]),
        "rob2": _grip("rob2", [1600.0, half, 851.0], [5200.0, 600.0, 1001.0]),
    }
    grips = {r: grips[r].model_copy(update={"grip_point_2d": [0.0, y]}) for r, y in (("rob1", -half), ("rob2", half))}
    nodes = np.array([[-500.0, -850.0], [500.0, -850.0], [500.0, 850.0], [-500.0, 850.0]])
    spacing = moves.carry_spacing_m(["rob1", "rob2"], grips, nodes, material)
    gripper = moves.cell.gripper("SV-1800")
    span = 2 * half + gripper.width_mm  # rim to rim: the bars' centre lines are half a width inside
    lo, hi = team_spacing_limits(span, material, 1000.0, gripper.holding_force_N,
                                 grip_inset_mm=0.5 * gripper.width_mm, bar_length_mm=gripper.length_mm)
    assert lo * span < spacing * 1000 < hi * span
    assert 1.0 < 2 * half - spacing * 1000 < 30.0  # a few mm closer than the flat grip spacing
    assert moves.carry_spacing_m(["rob1", "rob2"], grips, nodes, None) is None

    pick, place, _ = moves.cycle(["rob1", "rob2"], grips, nodes, material)
    kin = moves.kin

    def gap(q):
        p = [kin[r].fk(q[r])[:3, 3] for r in ("rob1", "rob2")]
        return float(np.linalg.norm((p[1] - p[0])[:2])), float(p[0][0])

    assert gap(pick.q_end)[0] == pytest.approx(spacing, abs=1e-3)  # closed on the lift
    carry = place.segments[0]
    samples = [carry.trajectory(t) for t in np.linspace(0, carry.trajectory.duration_s, 200)]
    gaps = [gap({r: q[carry.columns[r]] for r in ("rob1", "rob2")}) for q in samples]
    travelling = [g for g, x in gaps if 1.9 < x < 4.9]  # the straight drive from the table to the mold
    assert len(travelling) > 50
    assert np.max(np.abs(np.array(travelling) - spacing)) < 2e-3  # carried at the recommended spacing
    assert gaps[-1][0] == pytest.approx(spacing, abs=1e-3)  # still at it above the drop
    drop = place.segments[2]
    assert drop.name == "drop"
    q_drop = drop.trajectory(drop.trajectory.duration_s)
    assert gap({r: q_drop[drop.columns[r]] for r in ("rob1", "rob2")})[0] == pytest.approx(1.2, abs=1e-3)  # the chord


def test_a_team_keeps_its_bars_apart_to_a_fraction_of_a_mm_on_the_carry(moves):
    """Two bars yawed 22° off the rails, staggered 0.53 m along them, carried 3.6 m from the table
    to a flat form: between the waypoints each arm's timed joint spline strays its own way, which
    at a waypoint every 0.1 m moved one TCP against the other by 1.4 mm here (3.9 mm on the corpus
    part this came from), pulling taut a ply carried a few mm slack (`TEAM_POSE_STEP_M`)."""
    c, s = np.cos(np.radians(-22.2)), np.sin(np.radians(-22.2))
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ DOWN
    grips = {}
    for r, pick, drop in (("rob1", [1301.5, -30.3, 850.3], [4929.5, -192.2, 1000.3]),
                          ("rob2", [1898.5, 30.3, 850.3], [5526.4, -131.6, 1000.3])):
        grips[r] = _grip(r, pick, drop).model_copy(update={
            "pick_tcp": Pose(position=pick, rotation=R.tolist()), "drop_tcp": Pose(position=drop, rotation=R.tolist())})
    nodes = np.array([[-700.0, -100.0], [700.0, -100.0], [700.0, 100.0], [-700.0, 100.0]])
    _, place, _ = moves.cycle(["rob1", "rob2"], grips, nodes)
    carry = place.segments[0]
    relative = []
    for t in np.linspace(0.0, carry.trajectory.duration_s, 400):
        q = carry.trajectory(t)
        A, B = (moves.kin[r].fk(q[carry.columns[r]]) for r in ("rob1", "rob2"))
        relative.append((np.linalg.inv(A) @ B)[:3, 3])
    assert np.ptp(np.array(relative), axis=0).max() < 1e-3   # 1.4 mm at a waypoint every 0.1 m, 0.6 mm at 0.05 m


def test_a_leg_under_a_mm_does_not_swing_the_team_apart(moves):
    """A team closing by half a mm (a carry spacing a hair from where the lift left it) and then
    carrying 0.6 m: the spline through that short leg and the long one after it swung the TCPs 12 mm
    apart and back; the short leg is left out."""
    start = {"rob1": pose([2.0, -0.3, 1.35], DOWN), "rob2": pose([2.1, 0.3, 1.35], DOWN)}
    closer = at_spacing(start, np.linalg.norm(start["rob2"][:3, 3] - start["rob1"][:3, 3]) - 5e-4)
    far = {r: X @ pose([0.6, 0.0, 0.0], np.eye(3)) for r, X in closer.items()}
    q0 = {r: moves.kin[r].ik(start[r], moves.home[r]).q for r in start}
    paths = moves._cartesian({r: [start[r], closer[r], far[r]] for r in start}, q0)
    carry = moves._timed("carry", list(start), paths, held=True)
    apart = []
    for t in np.linspace(0.0, carry.trajectory.duration_s, 300):
        q = carry.trajectory(t)
        A, B = (moves.kin[r].fk(q[carry.columns[r]]) for r in ("rob1", "rob2"))
        apart.append(np.linalg.norm(B[:3, 3] - A[:3, 3]))
    assert np.ptp(apart) < 1e-3


def test_a_team_joint_carry_that_swings_its_tcps_apart_is_a_motion_error(moves):
    # where a team's straight carry leaves the workspace its carry is a joint move between the ends:
    # one robot turning its first arm joint swings its TCP on an arc away from the other's, further
    # apart than straight lines by more than TEAM_JOINT_CARRY_TOLERANCE_M; turned the other way the
    # arc comes closer (the ply hangs deeper, let through), and a rail travel keeps to the lines
    q1, q2 = moves.home["rob1"], moves.home["rob2"]
    away, towards, travelled = q1.copy(), q1.copy(), q1.copy()
    away[1] += 0.8
    towards[1] -= 0.8
    travelled[0] += 0.8
    still = np.stack([q2, q2])
    with pytest.raises(MotionError, match="draws the team's TCPs [0-9]+ mm further apart than straight lines"):
        moves._team_spacing_kept(["rob1", "rob2"], {"rob1": np.stack([q1, away]), "rob2": still})
    for q in (towards, travelled):
        moves._team_spacing_kept(["rob1", "rob2"], {"rob1": np.stack([q1, q]), "rob2": still})
    moves._team_spacing_kept(["rob1"], {"rob1": np.stack([q1, away])})   # one robot: nothing to keep


def test_at_spacing_moves_two_poses_along_the_line_between_them():
    """Above a curved form a team's approach poses differ in height: the spacing is the distance
    between the TCPs, not its horizontal part (else the ply is stretched on the way down)."""
    X = {"rob1": pose([5.8, -0.571, 1.092], np.eye(3)), "rob2": pose([5.8, -0.272, 1.034], np.eye(3))}
    moved = at_spacing(X, 0.290)
    a, b = moved["rob1"][:3, 3], moved["rob2"][:3, 3]
    assert np.linalg.norm(b - a) == pytest.approx(0.290)
    assert (a + b) / 2 == pytest.approx((X["rob1"][:3, 3] + X["rob2"][:3, 3]) / 2)  # both move alike
    assert np.cross(b - a, X["rob2"][:3, 3] - X["rob1"][:3, 3]) == pytest.approx(np.zeros(3))  # on the line
    assert np.array_equal(moved["rob1"][:3, :3], X["rob1"][:3, :3])
    assert np.array_equal(at_spacing({"rob1": X["rob1"]}, 0.290)["rob1"], X["rob1"])  # one robot: kept
    assert all(np.array_equal(at_spacing(X, None)[r], X[r]) for r in X)


FACING = np.diag([-1.0, -1.0, 1.0, 1.0])
"""A TCP pose turned half round its z (``X @ FACING``): its bar the same, its x the other way."""


def _rolled(angle_deg: float) -> np.ndarray:
    """`DOWN` rolled about the bar (the TCP's x) by ``angle_deg``: a bar lying on a curved form's slope."""
    c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    return DOWN @ np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_bars_rolled_onto_a_curved_form_part_their_inner_edges():
    """Two 120 mm bars 0.6 m apart rolled ±20° about their own axes (a convex crown between them)
    draw their inner edges in towards their TCPs: 2 × 60 mm × (1 − cos 20°) farther apart."""
    widths = {"rob1": 0.12, "rob2": 0.12}
    level = {"rob1": pose([5.2, -0.3, 1.0], DOWN), "rob2": pose([5.2, 0.3, 1.0], DOWN)}
    assert roll_widening_m(level, widths) == pytest.approx(0.0, abs=1e-12)
    crown = {"rob1": pose([5.2, -0.3, 1.0], _rolled(20.0)), "rob2": pose([5.2, 0.3, 1.0], _rolled(-20.0))}
    inner_up = [crown[r][:3, 3] + 0.06 * sign * crown[r][:3, 1] for r, sign in (("rob1", -1), ("rob2", 1))]
    assert inner_up[0][2] == pytest.approx(inner_up[1][2])  # the crown: both inner edges rise alike
    assert roll_widening_m(crown, widths) == pytest.approx(0.12 * (1 - np.cos(np.radians(20.0))))
    assert roll_widening_m({"rob1": crown["rob1"]}, widths) == 0.0
    facing = dict(crown, rob2=crown["rob2"] @ FACING)  # the robots facing each other: the same bars
    assert roll_widening_m(facing, widths) == pytest.approx(roll_widening_m(crown, widths))


def test_a_team_carries_its_bars_at_the_angle_they_picked_at():
    """Drop poses pitched apart along their bars (bars yawed ±6° off a convex form's axis, each on
    the form's slope at its grip, rolled onto it) are turned, each the least way, back to the 12°
    between the bars as picked, in one plane; a bar keeps its roll about its own axis."""
    def yawed(R, deg):
        c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ R

    def pitched(R, deg):  # about the TCP's y: the bar's far end up
        c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        return R @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])

    picked = {"rob1": pose([1.6, -0.3, 1.2], yawed(DOWN, 6.0)), "rob2": pose([1.6, 0.3, 1.2], yawed(DOWN, -6.0))}
    drop = {"rob1": pose([5.2, -0.3, 1.0], pitched(yawed(_rolled(12.0), 6.0), 3.5)),
            "rob2": pose([5.3, 0.3, 1.0], pitched(yawed(_rolled(-12.0), -6.0), -1.0))}
    turned = bars_as_carried(drop, picked)
    x = {r: turned[r][:3, 0] for r in turned}
    assert np.degrees(np.arccos(x["rob1"] @ x["rob2"])) == pytest.approx(12.0, abs=1e-6)
    for r in drop:
        R = turned[r][:3, :3]
        assert R.T @ R == pytest.approx(np.eye(3), abs=1e-9) and np.linalg.det(R) == pytest.approx(1.0)
        assert np.array_equal(turned[r][:3, 3], drop[r][:3, 3])
        assert np.degrees(np.arccos(np.clip(x[r] @ drop[r][:3, 0], -1, 1))) < 3.5  # the least turn
        # the roll: the bar's y stays as far out of the plane of the two bars as it was rolled
        normal = np.cross(x["rob1"], x["rob2"]) / np.linalg.norm(np.cross(x["rob1"], x["rob2"]))
        assert abs(turned[r][:3, 1] @ normal) == pytest.approx(np.sin(np.radians(12.0)), abs=0.02)
    parallel = {"rob1": pose([1.6, -0.3, 1.2], DOWN), "rob2": pose([1.6, 0.3, 1.2], DOWN)}
    assert np.allclose(bars_as_carried(drop, parallel)["rob1"][:3, 0], bars_as_carried(drop, parallel)["rob2"][:3, 0])
    assert np.array_equal(bars_as_carried({"rob1": drop["rob1"]}, picked)["rob1"], drop["rob1"])
    facing = bars_as_carried(dict(drop, rob2=drop["rob2"] @ FACING), dict(picked, rob2=picked["rob2"] @ FACING))
    assert facing["rob2"] == pytest.approx(turned["rob2"] @ FACING)  # robots facing each other: the same
    assert facing["rob1"] == pytest.approx(turned["rob1"])


def test_a_team_carries_bars_rolled_for_a_crown_closer_by_what_the_roll_parts(moves):
    """Drop poses rolled ±20° about the bars (a convex crown between the grips): the team arrives
    above them with its bars' inner edges as far apart as level bars' at the carry spacing, its TCPs
    closer by `roll_widening_m`; the drop then goes to the drop poses."""
    material = MaterialProps(name="NCF", areal_weight_kg_m2=0.3, thickness_mm=0.3, air_permeable=False,
                             bending_rigidity_Nm=2.682e-4, max_strain=0.03, friction=0.4, tack_Pa=10.0,
                             source="test")
    half = 300.0
    grips = {r: _grip(r, [1600.0, y, 851.0], [5200.0, y, 1001.0]).model_copy(update={"grip_point_2d": [0.0, y]})
             for r, y in (("rob1", -half), ("rob2", half))}
    for r, roll in (("rob1", 20.0), ("rob2", -20.0)):
        grips[r] = grips[r].model_copy(update={"drop_tcp": Pose(position=grips[r].drop_tcp.position,
                                                                 rotation=_rolled(roll).tolist())})
    nodes = np.array([[-500.0, -360.0], [500.0, -360.0], [500.0, 360.0], [-500.0, 360.0]])
    spacing = moves.carry_spacing_m(["rob1", "rob2"], grips, nodes, material)
    width = moves.cell.gripper("SV-1800").width_mm / 1000.0
    _, place, _ = moves.cycle(["rob1", "rob2"], grips, nodes, material)
    kin = moves.kin

    def tcps(segment, t):
        q = segment.trajectory(t)
        return {r: kin[r].fk(q[segment.columns[r]]) for r in ("rob1", "rob2")}

    carry = place.segments[0]
    arrived = tcps(carry, carry.trajectory.duration_s)
    inner = [arrived[r][:3, 3] + 0.5 * width * sign * arrived[r][:3, 1] for r, sign in (("rob1", -1), ("rob2", 1))]
    assert np.linalg.norm((inner[1] - inner[0])[1:]) == pytest.approx(spacing - width, abs=5e-4)
    apart = np.linalg.norm(arrived["rob2"][:3, 3] - arrived["rob1"][:3, 3])
    assert spacing - apart == pytest.approx(width * (1 - np.cos(np.radians(20.0))), abs=5e-4)
    drop = place.segments[2]
    laid = tcps(drop, drop.trajectory.duration_s)
    for r in grips:
        assert laid[r][:3, 3] == pytest.approx(np.array(grips[r].drop_tcp.position) / 1000.0, abs=1e-3)


def test_a_team_lays_its_ply_down_along_a_trough_from_its_bottom(moves):
    """In a cell with ``laydown`` on, on a concave form (radius 2 m, axis along the cell's x, bottom
    at z = 1 m), a team with its grips 1200 mm of arc apart across the trough first lowers the ply
    onto the bottom, then moves its grippers outward and down the arc to their drop poses: never as
    far apart as the fabric between them, and its drop takes longer than the straight descent that
    the same team makes in the default cell."""
    surface = Surface.cylinder([0.0, 0.0, 3000.0], [1.0, 0.0, 0.0], 2000.0, True, [0.0, 0.0, -1.0])
    mold = Mold(surface, np.eye(4), (-1500.0, 1500.0), (3000.0, 7000.0), 50.0)
    drops = surface.points(np.array([[-600.0, 5200.0], [600.0, 5200.0]]), 0.3)
    grips = {}
    for robot, drop, y in (("rob1", drops[0], -600.0), ("rob2", drops[1], 600.0)):
        R = tcp_rotation(np.array([1.0, 0.0, 0.0]), surface.normals(drop[None])[0])
        grips[robot] = _grip(robot, [1600.0, y, 851.0], drop.tolist()).model_copy(
            update={"grip_point_2d": [0.0, y], "drop_tcp": Pose(position=drop.tolist(), rotation=R.tolist())})
    nodes = np.array([[-400.0, -650.0], [400.0, -650.0], [400.0, 650.0], [-400.0, 650.0]])
    cell = moves.cell
    laying_cell = Cell(cell.path, cell.spec.model_copy(update={"laydown": True}), cell.library)
    laying = ActionMotions(laying_cell, moves.kin, moves.obstacle_top_m, mold)
    _, place, _ = laying.cycle(["rob1", "rob2"], grips, nodes)
    # the cell's default (laydown off): the straight descent, with or without the mold given
    _, straight, _ = ActionMotions(cell, moves.kin, moves.obstacle_top_m, mold).cycle(["rob1", "rob2"], grips, nodes)
    _, unmolded, _ = moves.cycle(["rob1", "rob2"], grips, nodes)
    assert [s.trajectory.duration_s for s in straight.segments] == [s.trajectory.duration_s for s in unmolded.segments]
    drop = next(s for s in place.segments if s.name == "drop")
    tcps = []
    for t in np.linspace(0.0, drop.trajectory.duration_s, 300):
        q = drop.trajectory(t)
        tcps.append([1000.0 * moves.kin[r].fk(q[drop.columns[r]])[:3, 3] for r in ("rob1", "rob2")])
    tcps = np.array(tcps)
    path = laydown(surface, drops[0], drops[1], bar_axis=[1.0, 0.0, 0.0])
    assert path[0, 0, 2] > drops[0, 2] + 30.0  # the first contact holds the grips above their drops
    assert np.min(np.linalg.norm(tcps - path[0][None], axis=2).max(axis=1)) < 3.0  # it passes there
    np.testing.assert_allclose(tcps[-1], drops, atol=1.0)
    assert np.linalg.norm(tcps[:, 1] - tcps[:, 0], axis=1).max() < 1200.0
    # the lowest point between the grips, the trough's bottom, is where the fabric goes first
    assert first_contact(surface, drops[0], drops[1]) == pytest.approx(0.5)
    straight_drop = next(s for s in straight.segments if s.name == "drop")
    assert drop.trajectory.duration_s > straight_drop.trajectory.duration_s


# two teams' grips with their bars across the rails (TCP x along the cell's y), as the assignment's IK
# left them on generated parts (x of each grip mm, its pick joints as the IK seed): both robots
# start parked side by side at the table and head for grips either side of it
SWINGS_THAT_MEET = {
    # both arms reach back along the rails, the grips 2.1 m apart: on a straight joint swing the robot
    # bound for the far grip passes the other with its bar across; travelling the rails first mends it
    "travel": {"rob1": (2650.0, [3.2508, -1.8922, -1.0335, 1.7734, 0.0, 0.8309, 2.8202]),
               "rob2": (550.0, [1.1478, 1.8922, -1.0335, 1.7734, 0.0, 0.8309, -2.8202])},
    # one grip behind its carriage, the other ahead of its own (s8047's Ply.7): the first arm turns
    # back along its rail through the table's middle, past the second; no rail travel mends it, the
    # second robot waits while the first swings on ahead
    "wait": {"rob1": (670.5, [1.2698, -1.8922, -1.0336, 1.7733, 0.0, 0.8311, 2.8202]),
             "rob2": (2529.5, [1.9302, 1.2494, -1.0336, 1.7733, 0.0, 0.8311, -0.3214])},
}


@pytest.mark.parametrize("case", sorted(SWINGS_THAT_MEET))
def test_a_team_whose_bars_would_meet_on_the_swing_goes_round_it(moves, case):
    across = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    grips = {robot: Grip(robot=robot, gripper="SV-2400", grip_point_2d=[0.0, 0.0], grip_axis_2d=[0.0, 1.0],
                         drop_point_3d=[0.0, 0.0, 0.0], pick_tcp=Pose(position=[x_mm, 0.0, 851.0], rotation=across.tolist()),
                         drop_tcp=Pose(position=[x_mm + 3600.0, 0.0, 1001.0], rotation=across.tolist()))
             for robot, (x_mm, _) in SWINGS_THAT_MEET[case].items()}
    robots = ["rob1", "rob2"]
    above = moves._backed_off({r: grip_pose(grips[r], "pick") for r in robots})
    q_above = {r: moves._ik(r, moves._retracted(r, above[r]), np.array(SWINGS_THAT_MEET[case][r][1])) for r in robots}
    least = moves.cell.spec.clearance_mm / 1000.0 + TEAM_SWING_MARGIN_M

    def sampled(segment):
        path = segment.trajectory.sample(np.linspace(0.0, segment.trajectory.duration_s, 80))
        return {r: path[:, segment.columns[r]] for r in robots}

    straight = moves._timed("to pick", robots, next(moves._team_swings(robots, moves.home, q_above)))
    assert moves._bars_apart_m(robots, sampled(straight)) < least      # the straight swing: the bars meet
    taken = moves._swings("to pick", robots, moves.home, q_above)
    paths = sampled(taken)
    assert moves._bars_apart_m(robots, paths) >= least                 # the swing taken keeps them apart
    assert taken.trajectory.duration_s > straight.trajectory.duration_s
    for r in robots:                                                    # from the parked pose to the same end
        assert np.allclose(paths[r][0], moves.home[r], atol=1e-6)
        assert np.allclose(paths[r][-1], q_above[r], atol=1e-6)
    # how: travelling the rails first, or else one robot waiting while the other swings on
    candidates = list(moves._team_swings(robots, moves.home, q_above))[1:]
    apart = [moves._bars_apart_m(robots, c) >= least for c in candidates]
    travels = len(TEAM_TRAVEL_SHARES)
    assert any(apart[:travels]) == (case == "travel")
    assert any(apart[travels:])
    # one robot alone swings straight: the plan times it around the other robot
    alone = moves._swings("to pick", ["rob1"], moves.home, q_above)
    assert alone.trajectory.duration_s < taken.trajectory.duration_s
