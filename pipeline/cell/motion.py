"""Robot motion of the plan's actions: Cartesian waypoints → joint waypoints (IK) → toppra timing.

Shared by the simulation (``pipeline.physics.simulator`` plays these motions) and the planner
(``pipeline.planning.kinematic`` times them for ``--durations kinematic``), so a slot the planner
gives is exactly the time the simulated robots take. No pybullet here: the IK and the joint limits
come from ``pipeline.cell.robot.RobotKinematics`` (pinocchio), the timing from toppra.

Owns: Cartesian interpolation and IK paths (`interpolate_poses`, `solve_path`), toppra timing
(`time_parameterise` → `JointTrajectory`), the actions' motions (`ActionMotions` → a `Motion`
of `Segment` legs), the mold where an assignment put it (`assigned_mold`) and `MotionError`. Hands on:
the motions, as data, to the planner's timer and the simulation.

Conventions: poses are 4×4 homogeneous matrices in the cell frame C with positions in METRES
(``X_CT``: the TCP T of a robot in C; built with `pipeline.geometry.pose`). A robot's configuration
``q`` is ``[axis (m), 6 joints (rad)]``; a team's stacked configuration is the robots' ``q``
concatenated in the order of ``robots``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
from scipy.spatial.transform import Rotation, Slerp

from pipeline.artifacts import AssignmentArtifact, Grip, PliesArtifact
from pipeline.cell.laydown import laydown
from pipeline.cell.model import Cell
from pipeline.cell.mold import Mold, place_mold
from pipeline.cell.robot import RobotKinematics
from pipeline.cell.spacing import team_spacing_limits
from pipeline.errors import Infeasible
from pipeline.geometry.pose import apply, pose, pose_m_from_mm, translated

IkFn = Callable[[np.ndarray, np.ndarray], tuple]
"""``ik(X_CT (4, 4) m, q0 (n,)) -> (q (n,), ok, error)`` (as `RobotKinematics.ik`)."""

TRAVEL_CLEARANCE_M = 0.15
"""The lowest point the held ply can hang to clears the mold and the table by this much on the carry."""
RETRACT_M, RETRACT_KEEP_M = 0.7, 0.9
"""Sideways retreat of a gripper before it swings to or from its parked pose (see `ActionMotions`)."""
TURN_COST_M_PER_RAD = 0.4
"""A swing turns the bar at the parked pose only where that keeps it this much less far across its
rail (`ActionMotions._reach`) per radian turned (turning the wrist costs time)."""
SWING_SAMPLES = 6
"""Waypoints per leg of a swing to or from the parked pose (`ActionMotions._swings`)."""
TEAM_SWING_MARGIN_M, BAR_SAMPLE_M = 0.3, 0.1
"""A team goes round a meeting of its bars on the swing (`ActionMotions._swings`) where they, sampled
every `BAR_SAMPLE_M` along them, would come closer than the cell's clearance and this margin (the
arms and the bars' widths) on the straight swing."""
BAR_CHECK_SAMPLES = 60
"""Points along a team's swing at which `ActionMotions._bars_apart_m` measures its bars, and along
its joint carry at which `ActionMotions._team_spacing_kept` measures its TCPs' distance."""
TEAM_TRAVEL_SHARES = (0.25, 0.5, 0.75, 1.0)
"""The shares of its rail travel a team's carriages make before the arms swing, tried in turn
(`ActionMotions._team_swings`): the least that keeps the bars apart (travelling costs time: the
arm no longer swings while the carriage travels)."""
TEAM_WAIT_SHARES = (0.25, 0.5, 0.75, 1.0)
"""The shares of its swing one robot of a team makes while the other waits, tried in turn where no
rail travel keeps their bars apart (`ActionMotions._team_swings`)."""
MOLD_MESH_EDGE_MM = 60.0
"""Edge length of the mold's solid mesh: the simulation's mold body, whose top the carry clears."""
HELD_ACCELERATION_SCALE = 0.35
"""On the carry and the drop the joints accelerate at this share of their limits: a carry that
starts and stops at full acceleration swings the hanging ply's free flaps out and whips them down
over the mold, where they fold as the ply is laid (the lift and the rise, straight up over the
table, keep the full limits)."""
POSE_STEP_M = 0.1
"""One robot's straight legs get a waypoint this often (`pose_count`)."""
TEAM_POSE_STEP_M = 0.05
"""A team's straight legs get a waypoint this often (one robot's every `POSE_STEP_M`): between
waypoints the timed joint spline strays from the straight line, each robot its own way, and a ply
between two bars carried a few mm slack is pulled taut by the difference (measured on a flat part's
carry of 3.6 m: the TCPs' relative position varied by 3.9 mm at 0.1 m, 0.3 mm at 0.05 m)."""
STEADY_S = 1.0
"""The dwell at the drop approach pose before the descent, in which the hanging ply stops swinging."""
TEAM_JOINT_CARRY_TOLERANCE_M = 0.01
"""Where a team's straight carry leaves a robot's workspace, its carry is a joint move between its
ends; the two TCPs then follow curves of their own, and their distance strays from the straight
lines'. A joint carry that draws them further apart than that by more than this is no carry for a
ply held between them (`ActionMotions._team_spacing_kept`: `ActionMotions.place` raises
`MotionError`, and the plan takes another layout): on a generated flat part (seed 14009) a team's
joint carry drew its TCPs 35 mm apart over a second and tore a woven ply away at 4 % strain."""


class MotionError(Infeasible):
    """A path the robot cannot follow (IK fails on a waypoint, toppra finds no parameterisation):
    exit 3 when it reaches the CLI."""


# --------------------------------------------------------------------------- poses


def pose_count(X_a: np.ndarray, X_b: np.ndarray, step_m: float = POSE_STEP_M, step_rad: float = 0.15) -> int:
    """How many poses `interpolate_poses` needs from ``X_a`` to ``X_b``: the longer of the
    translation (``step_m`` per step) and the rotation (``step_rad`` per step) decides; at least 2."""
    distance = np.linalg.norm(X_b[:3, 3] - X_a[:3, 3])
    rotations = Rotation.from_matrix(np.stack([X_a[:3, :3], X_b[:3, :3]]))
    angle = (rotations[0].inv() * rotations[1]).magnitude()
    return max(2, int(np.ceil(max(distance / step_m, angle / step_rad))) + 1)


def _near(X_a: np.ndarray, X_b: np.ndarray, distance_m: float = 1e-3, angle_rad: float = 1e-3) -> bool:
    """The poses ``X_a`` and ``X_b`` (4×4) within ``distance_m`` and ``angle_rad`` of each other."""
    turn = Rotation.from_matrix(X_a[:3, :3].T @ X_b[:3, :3]).magnitude()
    return bool(np.linalg.norm(X_b[:3, 3] - X_a[:3, 3]) < distance_m and turn < angle_rad)


def interpolate_poses(X_a: np.ndarray, X_b: np.ndarray, count: Optional[int] = None) -> list[np.ndarray]:
    """``count`` poses (default `pose_count`) on the straight line from ``X_a`` to ``X_b``
    (rotation by slerp), both ends included."""
    count = pose_count(X_a, X_b) if count is None else max(2, int(count))
    rotations = Rotation.from_matrix(np.stack([X_a[:3, :3], X_b[:3, :3]]))
    s = np.linspace(0.0, 1.0, count)
    rot = Slerp([0.0, 1.0], rotations)(s).as_matrix()
    pos = X_a[:3, 3][None] + s[:, None] * (X_b[:3, 3] - X_a[:3, 3])[None]
    return [pose(p, r) for p, r in zip(pos, rot)]


def solve_path(ik: IkFn, poses: Sequence[np.ndarray], q0: np.ndarray) -> np.ndarray:
    """Joint waypoints (k, n) along ``poses``, each IK warm-started from the previous solution."""
    q = np.asarray(q0, float)
    out = []
    for X_CT in poses:
        q, ok, err = ik(X_CT, q)
        if not ok:
            raise MotionError(f"no IK solution at TCP {np.round(X_CT[:3, 3] * 1000, 1).tolist()} mm (residual {err})")
        out.append(np.asarray(q, float))
    return np.stack(out)


# --------------------------------------------------------------------------- timing


@dataclass
class JointTrajectory:
    """A time-parameterised joint path: ``q(t)`` for ``0 ≤ t ≤ duration_s``, held at the ends."""

    duration_s: float
    _path: Optional[object]
    _q_fixed: Optional[np.ndarray] = None

    def __call__(self, t: float) -> np.ndarray:
        if self._path is None:
            return self._q_fixed.copy()
        return np.asarray(self._path(float(np.clip(t, 0.0, self.duration_s))), float)

    def sample(self, times_s: np.ndarray) -> np.ndarray:
        """(m, n) configurations at ``times_s`` (m,)."""
        if self._path is None:
            return np.repeat(self._q_fixed[None], len(times_s), axis=0)
        return np.asarray(self._path(np.clip(times_s, 0.0, self.duration_s)), float)

    @classmethod
    def hold(cls, q: np.ndarray, duration_s: float) -> "JointTrajectory":
        return cls(float(duration_s), None, np.asarray(q, float).copy())


@functools.lru_cache(maxsize=64)
def _constraints(velocity: bytes, acceleration: bytes) -> tuple:
    """toppra's joint velocity and acceleration constraints of these limits (float64 bytes), made
    once: they are stateless, and making one formats its limits for a debug log every time."""
    v, a = np.frombuffer(velocity), np.frombuffer(acceleration)
    return (
        toppra.constraint.JointVelocityConstraint(np.stack([-v, v], axis=1)),
        toppra.constraint.JointAccelerationConstraint(np.stack([-a, a], axis=1)),
    )


def time_parameterise(
    waypoints: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray, grid: int = 100
) -> JointTrajectory:
    """Time-optimal timing of the joint path through ``waypoints`` (k, n) under per-joint limits.

    toppra: cubic spline through the waypoints on a chord-length path parameter
    (``SplineInterpolator``), ``JointVelocityConstraint`` ± ``velocity`` (n,),
    ``JointAccelerationConstraint`` ± ``acceleration`` (n,), ``ParametrizeConstAccel`` output;
    at rest at both ends. Waypoints that repeat the previous one are dropped; a path without
    motion gives a zero-length trajectory.
    """
    waypoints = np.asarray(waypoints, float)
    keep = [0]
    for i in range(1, len(waypoints)):
        if np.max(np.abs(waypoints[i] - waypoints[keep[-1]])) > 1e-9:
            keep.append(i)
    waypoints = waypoints[keep]
    if len(waypoints) < 2:
        return JointTrajectory.hold(waypoints[0], 0.0)
    # chord length scaled by the per-joint speed so that every joint's share of the path is fair
    chord = np.linalg.norm(np.diff(waypoints, axis=0) / velocity[None], axis=1)
    ss = np.concatenate([[0.0], np.cumsum(chord)])
    ss /= ss[-1]
    if len(waypoints) == 2:
        # a straight joint line: a not-a-knot spline stays on it through ≥ 3 evenly spaced points;
        # 4, as scipy's CubicSpline solves 3 points by a general solve that is ~10× slower
        ss = np.linspace(0.0, 1.0, 4)
        waypoints = waypoints[0][None] + ss[:, None] * (waypoints[1] - waypoints[0])[None]
    path = toppra.SplineInterpolator(ss, waypoints)
    gridpoints = np.linspace(0.0, 1.0, max(grid, 4 * len(waypoints)))
    velocity, acceleration = np.asarray(velocity, float), np.asarray(acceleration, float)
    # A team's two mirrored arms give pairs of (nearly) identical constraint rows, on which
    # toppra's seidel LP solver can fail (toppra issue #14: numerical stability of seidel);
    # the retry tightens each joint's limits by a different few parts per million, which
    # separates the rows and changes the timing by as little.
    for tighten in (0.0, 2e-6):
        scale = 1.0 - tighten * np.arange(1, len(velocity) + 1)
        constraints = list(_constraints((velocity * scale).tobytes(), (acceleration * scale).tobytes()))
        instance = toppra.algorithm.TOPPRA(constraints, path, gridpoints=gridpoints,
                                           parametrizer="ParametrizeConstAccel")
        trajectory = instance.compute_trajectory(0.0, 0.0)
        if trajectory is not None:
            return JointTrajectory(float(trajectory.duration), trajectory)
    raise MotionError("toppra found no time parameterisation of the path")


# --------------------------------------------------------------------------- the actions' motions


@dataclass
class Segment:
    """One leg of an action (``name``: to pick, approach, descend, grip, lift; carry, drop, press,
    retreat; retract, return): the stacked trajectory of the action's robots and each robot's
    columns in it."""

    name: str
    trajectory: JointTrajectory
    columns: dict[str, slice]


@dataclass
class Motion:
    """An action's motion: its segments in order and where each robot ends (``q_end``, (7,))."""

    segments: list[Segment]
    q_end: dict[str, np.ndarray]

    @property
    def duration_s(self) -> float:
        return float(sum(s.trajectory.duration_s for s in self.segments))

    def offset_s(self, name: str) -> float:
        """Seconds from the action's start to the start of its segment ``name``."""
        index = [s.name for s in self.segments].index(name)
        return float(sum(s.trajectory.duration_s for s in self.segments[:index]))

    def segment_s(self, name: str) -> float:
        """How long segment ``name`` lasts (0 when the action has none)."""
        return next((s.trajectory.duration_s for s in self.segments if s.name == name), 0.0)

    def sample(self, times_s: np.ndarray) -> dict[str, np.ndarray]:
        """Each robot's configurations (m, 7) at ``times_s`` (m,) from the motion's start, held at
        its end after the last segment (and at its start before 0)."""
        times_s = np.asarray(times_s, float)
        robots = list(self.q_end)
        out = {r: np.repeat(self.q_end[r][None], len(times_s), axis=0) for r in robots}
        t0 = 0.0
        for k, segment in enumerate(self.segments):
            t1 = t0 + segment.trajectory.duration_s
            last = k == len(self.segments) - 1
            inside = (times_s >= t0) & ((times_s < t1) | (last & (times_s <= t1))) if k else \
                (times_s < t1) | (last & (times_s <= t1))
            if np.any(inside):
                q = segment.trajectory.sample(times_s[inside] - t0)
                for r in robots:
                    out[r][inside] = q[:, segment.columns[r]]
            t0 = t1
        return out


def grip_pose(grip: Grip, which: str) -> np.ndarray:
    """X_CT (4×4, m) of a grip's ``pick`` or ``drop`` TCP (the artifacts' mm → m)."""
    tcp = grip.pick_tcp if which == "pick" else grip.drop_tcp
    return pose_m_from_mm(tcp.position, tcp.rotation)


def assigned_mold(assignment: AssignmentArtifact, plies: PliesArtifact, cell: Cell) -> Mold:
    """The mold where the assignment put it (its ``mold`` at its ``part_pose``, `Mold.from_info`);
    an assignment without one: placed afresh from the plies by the cell's rule."""
    if assignment.mold is None:
        return place_mold(plies, cell.spec.mold)
    return Mold.from_info(assignment.mold, assignment.part_pose)


def obstacle_top_m(cell: Cell, mold: Mold) -> float:
    """The highest point of the mold's solid (meshed as the simulation builds its body) and of the
    table top, m: the carry passes above it."""
    vertices, _ = mold.solid_mesh(max_edge_mm=MOLD_MESH_EDGE_MM)
    return max(float(np.asarray(vertices)[:, 2].max()) / 1000.0, cell.spec.table.top_z / 1000.0)


def parked(kin: RobotKinematics, axis_m: float, towards_x: float = 1.0) -> np.ndarray:
    """Where a robot waits at the table: the cell's home arm, turned about A1 so the arm lies over
    its own rail (least lateral reach), and about A6 so the gripper bar (the TCP's x) lies along the
    rail, out of the table's middle where the other robots pick. Of equal poses, the one whose arm
    and bar (TCP x) point along the rail towards ``towards_x`` (its sign: the form's side of the
    table, the way the grips along a mold's axis face), so that robots on parallel rails park
    alike, their swings to the table mirror each other and the bar seldom has to turn round.""" 
    home = kin.home(axis_m)
    lim = kin.limits()
    lateral = kin.X_CR[:3, 1]
    best, best_cost = home, np.inf
    for a1 in np.linspace(-np.pi, np.pi, 24, endpoint=False):
        for a6 in home[6] + np.pi / 2 * np.arange(-2, 3):
            q = home.copy()
            q[1] = np.clip(a1, lim.lower[1], lim.upper[1])
            q[6] = np.clip(a6, lim.lower[6], lim.upper[6])
            X_CT = kin.fk(q)
            p_RT = apply(kin.X_RC, X_CT[:3, 3])
            reach_x = np.sign(towards_x) * (X_CT[0, 3] - kin.fk(home)[0, 3])
            heading = np.sign(towards_x) * X_CT[0, 0]
            cost = (abs(p_RT[1]) + 0.5 * abs(X_CT[:3, 0] @ lateral) + 0.05 * abs(q[1] - home[1])
                    + 0.02 * abs(q[6] - home[6]) - 1e-3 * reach_x - 0.1 * heading)
            if cost < best_cost:
                best, best_cost = q, cost
    return best


def held_bars(grips, cell: Cell) -> list[tuple]:
    """(centre (2,), axis (2,), length mm) in the flat frame of every bar of ``grips`` (artifacts'
    `Grip`): each grip's gripper, and its second bar where it has one."""
    bars = []
    for grip in grips:
        axis = grip.grip_axis_2d or [1.0, 0.0]
        bars.append((grip.grip_point_2d, axis, cell.gripper(grip.gripper).length_mm))
        if grip.second_bar is not None:
            bars.append((grip.second_bar.grip_point_2d, axis, cell.gripper(grip.second_bar.gripper).length_mm))
    return bars


def hang_m(nodes_2d_mm: np.ndarray, bars) -> float:
    """How far below its grippers a held ply can hang at most (m): the largest flat distance from
    any node (n, 2) mm to the nearest of the ``bars`` (each (centre (2,), axis (2,), length mm) in the
    flat frame, `held_bars`: a segment of its length along its axis)."""
    nearest = np.full(len(nodes_2d_mm), np.inf)
    for centre, axis, length in bars:
        c = np.asarray(centre, float)
        a = np.asarray(axis, float)
        a = a / np.linalg.norm(a)
        d = nodes_2d_mm - c
        along = np.clip(d @ a, -0.5 * length, 0.5 * length)
        nearest = np.minimum(nearest, np.linalg.norm(d - along[:, None] * a, axis=1))
    return float(nearest.max()) / 1000.0


def carry_spacing_mm(grips, grippers, nodes_2d_mm: np.ndarray, material) -> Optional[float]:
    """The spacing (mm, between the two TCPs, level) at which a two-robot team carries its ply:
    the middle of `team_spacing_limits` (sag ≤ 5 % of the rim span, each bar's load ≤ the weaker
    gripper's ``holding_force_N``), a few mm closer than the flat grip spacing. ``grips``: the
    team's two `Grip`; ``grippers``: their `GripperSpec`; ``nodes_2d_mm`` (n, 2): the flat ply;
    ``material``: anything with ``areal_weight_kg_m2`` (`MaterialProps`).

    The bars lie along the ply's rims, so the rim span is the grip spacing plus a bar width
    (``grip_inset_mm`` = half the width: the bars' centre lines, the function's definition of the
    span); the width along the bars is the ply's extent along the first grip's axis. Grips staggered
    along their rims keep their stagger: the TCPs lie the hypotenuse apart. None (carry at the grip
    spacing) for one robot, or when no spacing keeps both limits.
    """
    if len(grips) != 2:
        return None
    c = [np.asarray(g.grip_point_2d, float) for g in grips]
    axis = np.asarray(grips[0].grip_axis_2d or [1.0, 0.0], float)
    axis /= np.linalg.norm(axis)
    offset = c[1] - c[0]
    staggered = float(offset @ axis)  # grips staggered along their rims (`pipeline.cell.candidates.stagger`)
    grip_spacing = float(np.linalg.norm(offset - staggered * axis))  # between the grip lines
    along = np.asarray(nodes_2d_mm, float) @ axis
    width = float(along.max() - along.min())
    inset = 0.5 * min(g.width_mm for g in grippers)
    span = grip_spacing + 2.0 * inset
    try:
        lo, hi = team_spacing_limits(span, material, width, min(g.holding_force_N for g in grippers),
                                     grip_inset_mm=inset, bar_length_mm=min(g.length_mm for g in grippers))
    except ValueError:
        return None
    return float(np.hypot(0.5 * (lo + hi) * span, staggered))


def at_spacing(X_CT: dict[str, np.ndarray], spacing_m: Optional[float]) -> dict[str, np.ndarray]:
    """Two TCP poses ``X_CT`` (4×4, m) moved along the line between them, each by half the
    difference, so that they are ``spacing_m`` apart (rotations kept; poses at different heights,
    as above a curved form, keep their height difference in proportion); unchanged for
    ``spacing_m`` None or a single robot."""
    if spacing_m is None or len(X_CT) != 2:
        return dict(X_CT)
    (ra, X_CT_a), (rb, X_CT_b) = X_CT.items()
    shift = spacing_shift(X_CT_a[:3, 3], X_CT_b[:3, 3], spacing_m)
    return {ra: translated(X_CT_a, shift, 1.0), rb: translated(X_CT_b, shift, -1.0)}


def spacing_shift(a: np.ndarray, b: np.ndarray, spacing_m: float) -> np.ndarray:
    """The shift (3,) that, added to point ``a`` and taken from point ``b``, leaves them ``spacing_m``
    apart: half the difference, along the line between them (zero for two points that coincide)."""
    d = np.asarray(b, float) - np.asarray(a, float)
    distance = float(np.linalg.norm(d))
    if distance < 1e-9:
        return np.zeros(3)
    return 0.5 * (distance - spacing_m) * (d / distance)


def _bars_axis(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, float]:
    """(unit axis (3,), way) of a team's two bars at the TCP poses ``A`` and ``B``: the mean of their
    directions (each TCP's x) and ``way`` 1.0 where they point the same way, −1.0 where opposite
    (two robots facing each other across a ply: ``way`` × B's x is A's way)."""
    way = 1.0 if A[:3, 0] @ B[:3, 0] >= 0.0 else -1.0
    axis = A[:3, 0] + way * B[:3, 0]
    return axis / np.linalg.norm(axis), way


def roll_widening_m(X_CT: dict[str, np.ndarray], widths_m: dict[str, float]) -> float:
    """How much farther apart (m), across the bars, a team's inner bar edges are at the TCP poses
    ``X_CT`` (4×4; each bar along its TCP's x, ``widths_m`` wide along its y) than level bars' at
    the same TCPs. A bar rolled about its own axis to lie on a curved form draws its inner edge
    towards its TCP by half its width × (1 − cos roll): at 20° a 120 mm bar's 3.6 mm, more than
    the few mm of slack a team carries its ply with (`carry_spacing_mm`); carried at the TCPs'
    spacing, a ply on a convex tool of R 1.3 m reached 0.8 % strain, 0.13 % at the inner edges'.
    0 for one robot."""
    if len(X_CT) != 2:
        return 0.0
    (ra, A), (rb, B) = X_CT.items()
    axis, _ = _bars_axis(A, B)

    def across(v):
        return v - (v @ axis) * axis

    d = across(B[:3, 3] - A[:3, 3])
    apart = float(np.linalg.norm(d))
    if apart < 1e-9:
        return 0.0
    n = d / apart
    edges = []
    for X, r, towards in ((A, ra, n), (B, rb, -n)):
        y = X[:3, 1]
        edges.append(X[:3, 3] + 0.5 * widths_m[r] * np.sign(y @ towards) * y)
    level = apart - 0.5 * (widths_m[ra] + widths_m[rb])
    return float(np.linalg.norm(across(edges[1] - edges[0]))) - level


def at_carry_spacing(X_CT: dict[str, np.ndarray], spacing_m: Optional[float],
                     widths_m: dict[str, float]) -> dict[str, np.ndarray]:
    """`at_spacing`, the spacing measured as between level bars: a team's TCPs ``X_CT`` moved
    closer by what rolling their bars (``widths_m`` wide) draws their inner edges apart
    (`roll_widening_m`), so the fabric between them keeps its slack. The same for level bars."""
    at = at_spacing(X_CT, spacing_m)
    if spacing_m is None or len(X_CT) != 2:
        return at
    A, B = at.values()
    d = B[:3, 3] - A[:3, 3]
    across = float(np.linalg.norm(np.cross(d, A[:3, 0])) / np.linalg.norm(d))  # the share of d across the bars
    return at_spacing(X_CT, spacing_m - roll_widening_m(at, widths_m) / max(across, 0.1))


def bars_as_carried(X_CT: dict[str, np.ndarray], X_CT_from: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A team's TCP poses ``X_CT`` (4×4) each turned the least way that puts its bar (along its TCP's
    x) at the angle to the other's that the bars make at ``X_CT_from`` (as they picked the flat
    ply), both in one plane: the ply between them is carried as it lay, each bar keeping its roll
    about its own axis. Bars yawed off a curved form's axis get drop poses pitched apart along them
    (each follows the form's slope at its grip); carried rigidly into those, a 2.4 m bar's ends
    part from the other bar's by tens of mm and tear the ply between them (3.5 % strain on a convex
    tool of R 1.3 m, drop poses 6° apart), so the team carries them as picked and the drop turns each
    onto its own pose as its bar bends onto the form. Unchanged for one robot."""
    if len(X_CT) != 2:
        return dict(X_CT)
    (ra, A), (rb, B) = X_CT.items()
    x_from = [X_CT_from[r][:3, 0] for r in (ra, rb)]
    angle = float(np.arccos(np.clip(abs(x_from[0] @ x_from[1]), -1.0, 1.0)))
    mean, flip = _bars_axis(A, B)
    normal = A[:3, 2] + B[:3, 2]
    normal -= (normal @ mean) * mean
    normal /= np.linalg.norm(normal)
    side = 1.0 if np.cross(mean, A[:3, 0]) @ normal >= 0 else -1.0
    turned = {}
    for r, X, sign, way in ((ra, A, side, 1.0), (rb, B, -side, flip)):
        target = way * Rotation.from_rotvec(sign * 0.5 * angle * normal).apply(mean)
        turn, _ = Rotation.align_vectors([target], [X[:3, 0]])
        turned[r] = X.copy()
        turned[r][:3, :3] = turn.as_matrix() @ X[:3, :3]
    return turned


def _resample(path: np.ndarray, count: int) -> np.ndarray:
    """(k, n) waypoints → (count, n), linear in the waypoint index (to pair a team's paths)."""
    s_old = np.linspace(0.0, 1.0, len(path))
    s_new = np.linspace(0.0, 1.0, count)
    return np.stack([np.interp(s_new, s_old, path[:, j]) for j in range(path.shape[1])], axis=1)


class ActionMotions:
    """The motion of each action kind for a group of robots: Cartesian paths, IK, toppra.

    Pick: joint move to the approach pose above the pick TCP (``approach_mm`` back along the TCP's
    −z), straight descent, grasp, gripper's ``pick_seconds`` dwell, straight lift, straight up to
    the carry height (so the pick, which holds the table, ends with the table clear for the next
    pick: the robots picking there need not swing in under a ply still being lifted), and for a
    single robot sideways towards its own rail, the pose where it waits with the ply. Place:
    straight carry to above the drop approach pose (rotation by slerp), down to it, a
    `STEADY_S` dwell there (the hanging ply stops swinging), the drop, release,
    ``place_seconds`` dwell, straight retreat; the carry and the drop accelerate at
    `HELD_ACCELERATION_SCALE` of the joints' limits. One robot's drop is a straight descent (its bar
    lays its own grip line first), and so is a team's unless the cell has ``laydown`` on; then,
    given the placed ``mold``, it is the lay-down along the form (`pipeline.cell.laydown`): down to
    where its ply first touches, then each gripper outward along the surface to its drop pose, so
    the free fabric follows the arc still to be laid rather than spanning its chord. A team given a
    ``carry_spacing_m`` (`carry_spacing_mm` of its ply) closes to it on the lift (each TCP half the
    difference towards the other), carries at it down to above the drop (measured between the
    bars' inner edges, which a bar rolled onto a curved form draws in; its bars at the angle they
    picked at until the drop turns each onto its own pose), and goes to the lay-down's
    spacing only on the drop: a ply carried at its flat grip spacing is taut and
    loads the grippers; at the mold's chord spacing it hangs deep. The carry
    height keeps the lowest point the ply can hang to (its farthest material from a gripper bar,
    `hang_m`) `TRAVEL_CLEARANCE_M` above the mold and the table. Return: straight sideways
    towards the robot's own rail, then a joint move to its `parked` pose at the table (where every
    robot also starts); a pick begins with the reverse (joint move to beside the table, straight
    in), so the long gripper bars turn only away from where the other robots work; a team whose bars
    would meet on that joint move (two robots parked side by side, bound for grips far apart along
    the rails) first travels its rails with the arms parked, as far as keeps them apart
    (`TEAM_TRAVEL_SHARES`), or else one robot waits while the other swings on ahead
    (`TEAM_WAIT_SHARES`). A team's robots
    share one toppra parameterisation of their stacked joint paths (same path parameter at the same
    waypoints), so they move in step at the slower one's pace.

    ``kinematics``: a `RobotKinematics` per robot name; ``obstacle_top_m``: the highest point of
    the mold and the table (`obstacle_top_m`); ``mold``: the placed mold, which a team's lay-down
    follows (`CellFile.laydown`; None: every drop is a straight descent). Deterministic: the same
    inputs give the same motion, which is what lets the planner's slots match the simulation's
    motions exactly.
    """

    def __init__(self, cell: Cell, kinematics: dict[str, RobotKinematics], obstacle_top_m: float,
                 mold: Optional[Mold] = None):
        self.cell = cell
        self.kin = kinematics
        self.obstacle_top_m = obstacle_top_m
        self.mold = mold
        self.approach_m = cell.spec.approach_mm / 1000.0
        table_x_m = cell.spec.table.spot[0] / 1000.0
        self.home = {}
        for name, kin in kinematics.items():
            p_RQ = apply(kin.X_RC, [table_x_m, 0.0, 0.0])  # Q: the table's x on the cell's x axis
            self.home[name] = parked(kin, p_RQ[0], cell.spec.mold.center[0] - cell.spec.table.spot[0])
        self.limits = {name: kin.limits() for name, kin in kinematics.items()}
        self.bar_m = {name: max((cell.gripper(g).length_mm for g in cell.robot(name).grippers), default=0.0) / 1000.0
                      for name in kinematics}  # the longest gripper mounted

    # ------------------------------------------------------------------ pieces

    def _stack(self, robots, paths: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, slice], np.ndarray, np.ndarray]:
        columns, blocks, vel, acc = {}, [], [], []
        start = 0
        for r in robots:
            n = paths[r].shape[1]
            columns[r] = slice(start, start + n)
            start += n
            blocks.append(paths[r])
            vel.append(self.limits[r].velocity)
            acc.append(self.limits[r].acceleration)
        count = max(len(b) for b in blocks)
        blocks = [b if len(b) == count else _resample(b, count) for b in blocks]
        return np.concatenate(blocks, axis=1), columns, np.concatenate(vel), np.concatenate(acc)

    def _timed(self, name: str, robots, paths, held: bool = False) -> Segment:
        """Segment ``name`` along the robots' joint ``paths``, time-optimal under their limits (the
        accelerations scaled by `HELD_ACCELERATION_SCALE` where a ply is ``held``)."""
        stacked, columns, vel, acc = self._stack(robots, paths)
        return Segment(name, time_parameterise(stacked, vel, acc * (HELD_ACCELERATION_SCALE if held else 1.0)),
                       columns)

    def _cartesian(self, poses: dict[str, list[np.ndarray]], q0: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Joint paths along each robot's straight Cartesian legs through ``poses`` (same count per
        robot). The robots of a team get the same number of waypoints on each leg, so at every
        waypoint each is the same fraction along its leg and the ply between them keeps its shape, and
        waypoints every `TEAM_POSE_STEP_M`, so that it keeps it between them too. A pose within a mm
        of the one before it is left out (the last kept instead of the one before): the timed spline
        through a leg that short and the long ones beside it swung a team's TCPs 12 mm apart and
        back on the first 0.6 s of a carry."""
        robots = list(poses)
        step_m = TEAM_POSE_STEP_M if len(robots) > 1 else POSE_STEP_M
        corners = [0]   # a leg of under a mm is no leg: the spline through it swings by several mm
        for k in range(1, len(poses[robots[0]])):
            if all(_near(poses[r][corners[-1]], poses[r][k]) for r in robots):
                if k == len(poses[robots[0]]) - 1 and len(corners) > 1:
                    corners[-1] = k
                continue
            corners.append(k)
        dense = {r: [poses[r][0]] for r in robots}
        for a, b in zip(corners, corners[1:]):
            count = max(pose_count(poses[r][a], poses[r][b], step_m) for r in robots)
            for r in robots:
                dense[r] += interpolate_poses(poses[r][a], poses[r][b], count)[1:]
        return {r: solve_path(lambda X_CT, q, r=r: self.kin[r].ik(X_CT, q), dense[r], q0[r]) for r in robots}

    def _backed_off(self, X_CT: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Approach poses ``approach_mm`` back from the TCPs ``X_CT``: along each TCP's −z for one robot;
        for a team along their mean −z, so the grippers keep their spacing (on a curved form their
        own normals converge, and backing off along them would slacken the ply)."""
        back = -np.mean([X_CT_r[:3, 2] for X_CT_r in X_CT.values()], axis=0)
        back /= np.linalg.norm(back)
        return {r: translated(X_CT_r, back, self.approach_m) for r, X_CT_r in X_CT.items()}

    def _laid_down(self, X_CT: dict[str, np.ndarray]) -> list[dict[str, np.ndarray]]:
        """The TCP poses over the drop: for a team on a placed mold in a cell with ``laydown`` on
        (`CellFile.laydown`), its lay-down along the form
        (`pipeline.cell.laydown.laydown`: from where the ply first touches to the drop poses
        ``X_CT``, across the bars, which lie along the TCPs' x; each TCP keeps its drop rotation);
        otherwise the drop poses alone."""
        if not self.cell.spec.laydown or self.mold is None or len(X_CT) != 2:
            return [dict(X_CT)]
        (ra, X_a), (rb, X_b) = X_CT.items()
        points = laydown(self.mold.surface_C, 1000.0 * X_a[:3, 3], 1000.0 * X_b[:3, 3],
                         bar_axis=X_a[:3, 0]) / 1000.0
        return [{ra: pose(p[0], X_a[:3, :3]), rb: pose(p[1], X_b[:3, :3])} for p in points]

    def _bar_widths_m(self, grips: dict[str, Grip]) -> dict[str, float]:
        """Each robot's gripper width (m) in ``grips``: its bar's, across it."""
        return {r: self.cell.gripper(grip.gripper).width_mm / 1000.0 for r, grip in grips.items()}

    def _arrival(self, X_CT: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Where the drop begins: the approach poses above the first poses of `_laid_down`."""
        return self._backed_off(self._laid_down(X_CT)[0])

    def _retracted(self, robot: str, X_CT: np.ndarray) -> np.ndarray:
        """``X_CT`` moved sideways towards the robot's own rail by up to `RETRACT_M` (keeping
        `RETRACT_KEEP_M` from the rail line), where its gripper bar can turn without sweeping
        over the table's middle or the mold where the other robots work."""
        kin = self.kin[robot]
        p_RT = apply(kin.X_RC, X_CT[:3, 3])
        lateral = -p_RT[1]  # towards the rail line (its y = 0 in the rail frame)
        shift = np.sign(lateral) * min(RETRACT_M, max(0.0, abs(lateral) - RETRACT_KEEP_M))
        return translated(X_CT, kin.X_CR[:3, 1], shift)

    def _swings(self, name: str, robots, q_from: dict[str, np.ndarray], q_to: dict[str, np.ndarray]) -> Segment:
        """The robots' swings (`_swing`) from ``q_from`` to ``q_to`` as one segment ``name``: each
        leg a straight joint line, densely sampled so that the timing's spline keeps to it (through
        the three waypoints alone it would overshoot the turn) without stopping at the corner. A
        team whose gripper bars would come within `TEAM_SWING_MARGIN_M` beyond the cell's clearance
        of each other (`_bars_apart_m`) on those lines takes the first of `_team_swings` that keeps
        them apart, or else the straight one (which the plan's conflict measurement then refuses)."""
        candidates = self._team_swings(robots, q_from, q_to)
        paths = next(candidates)
        if len(robots) > 1:
            least = self.cell.spec.clearance_mm / 1000.0 + TEAM_SWING_MARGIN_M
            if self._bars_apart_m(robots, paths) < least:
                paths = next((c for c in candidates if self._bars_apart_m(robots, c) >= least), paths)
        return self._timed(name, robots, paths)

    def _team_swings(self, robots, q_from: dict[str, np.ndarray], q_to: dict[str, np.ndarray]):
        """The robots' joint paths of a swing, the straight one (`_swing`) first, then for a team the
        ways round a meeting of its bars, the quicker first: the carriages travelling a share of
        the way first (`TEAM_TRAVEL_SHARES`: two robots parked side by side at the table that head
        for grips far apart along the rails pass each other, and an arm swinging in while its
        carriage travels sweeps its bar past the other's), then one robot waiting at its start
        while the other swings that share of the way (`TEAM_WAIT_SHARES`: one robot's grip ahead of
        its carriage, the other's behind it, whose arm turns back along its rail through the
        table's middle, past the first)."""
        def dense(legs: np.ndarray) -> np.ndarray:
            out = [legs[0][None]]
            for p, q in zip(legs[:-1], legs[1:]):
                if np.max(np.abs(q - p)) > 1e-9:
                    out.append(p[None] + np.linspace(0.0, 1.0, SWING_SAMPLES)[1:, None] * (q - p)[None])
            return np.concatenate(out)

        straight = {r: dense(self._swing(r, q_from[r], q_to[r])) for r in robots}
        yield straight
        if len(robots) < 2:
            return
        for travel in TEAM_TRAVEL_SHARES:
            yield {r: dense(self._swing(r, q_from[r], q_to[r], travel)) for r in robots}
        count = max(len(path) for path in straight.values())
        even = {r: path if len(path) == count else _resample(path, count) for r, path in straight.items()}
        for share in TEAM_WAIT_SHARES:
            hold = max(1, int(round(share * (count - 1))))
            for waiting in robots:
                yield {r: np.vstack([np.repeat(even[r][:1], hold, axis=0), even[r]]) if r == waiting
                       else np.vstack([even[r], np.repeat(even[r][-1:], hold, axis=0)]) for r in robots}

    def _team_spacing_kept(self, robots, paths: dict[str, np.ndarray]) -> None:
        """Raise `MotionError` where a team's joint move (``paths``: each robot's two ends, moved along
        the joint line in step) draws its TCPs further apart than straight lines between their ends
        would, by more than `TEAM_JOINT_CARRY_TOLERANCE_M`; nothing for one robot. Closer is let
        through: the ply hangs deeper for a while (on issue 12's corpora a joint carry 32 mm closer
        laid s9070's Ply_P001 within tolerance)."""
        if len(robots) != 2:
            return
        s = np.linspace(0.0, 1.0, BAR_CHECK_SAMPLES)
        a, b = (np.array([self.kin[r].fk(q)[:3, 3] for q in _resample(paths[r], BAR_CHECK_SAMPLES)]) for r in robots)
        straight = (a[0] - b[0])[None] + s[:, None] * ((a[-1] - b[-1]) - (a[0] - b[0]))[None]
        apart = float((np.linalg.norm(a - b, axis=1) - np.linalg.norm(straight, axis=1)).max())
        if apart > TEAM_JOINT_CARRY_TOLERANCE_M:
            raise MotionError(f"its straight carry leaves the workspace, and the joint move between its ends "
                              f"draws the team's TCPs {1000.0 * apart:.0f} mm further apart than straight lines would "
                              f"(more than {1000.0 * TEAM_JOINT_CARRY_TOLERANCE_M:.0f} mm: the ply between them "
                              f"would tear)")

    def _bars_apart_m(self, robots, paths: dict[str, np.ndarray]) -> float:
        """The least distance (m) between the robots' gripper bars (each its longest mounted
        gripper's length along its TCP's x, sampled every `BAR_SAMPLE_M`) along their joint ``paths``
        (at `BAR_CHECK_SAMPLES` points at least, linear between the waypoints), paired as `_stack` pairs them."""
        count = max([len(paths[r]) for r in robots] + [BAR_CHECK_SAMPLES])
        bars = {}
        for r in robots:
            path = paths[r] if len(paths[r]) == count else _resample(paths[r], count)
            s = np.linspace(-0.5, 0.5, max(2, int(np.ceil(self.bar_m[r] / BAR_SAMPLE_M)) + 1)) * self.bar_m[r]
            X = [self.kin[r].fk(q) for q in path]
            bars[r] = np.stack([X_CT[:3, 3][None] + s[:, None] * X_CT[:3, 0][None] for X_CT in X])  # (count, k, 3)
        best = np.inf
        for i, a in enumerate(robots):
            for b in robots[i + 1:]:
                gap = np.linalg.norm(bars[a][:, :, None, :] - bars[b][:, None, :, :], axis=-1)
                best = min(best, float(gap.min()))
        return best

    def _swing(self, robot: str, q_from: np.ndarray, q_to: np.ndarray, travel: float = 0.0) -> np.ndarray:
        """Joint waypoints (3, 7) of a swing from or to the parked pose: where one end is parked,
        the gripper bar turns there first (A6 alone, over the robot's own rail), to the A6 from
        which the straight joint move to the other end keeps the bar most nearly along the rail
        (`_reach`: a long bar swung across sweeps over the table's middle, where the other robots
        work; two robots of a team swing mirrored and would meet there), against the turn
        (`TURN_COST_M_PER_RAD`); with ``travel`` (a share), the carriage travels that share of the
        way to the other end's axis position as the bar turns, the arm still parked, before the
        joint move. Neither end parked: a straight move (the middle waypoint repeats an end)."""
        home = self.home[robot]
        if np.allclose(q_from, home):
            other, reverse = q_to, False
        elif np.allclose(q_to, home):
            other, reverse = q_from, True
        else:
            return np.stack([q_from, q_from, q_to])
        lim = self.limits[robot]
        s = np.linspace(0.0, 1.0, 9)[1:-1]
        best, best_cost = None, np.inf
        for a6 in np.linspace(lim.lower[6], lim.upper[6], 73):
            turned = home.copy()
            turned[6] = a6
            start = turned.copy()
            start[0] += travel * (other[0] - home[0])
            sweep = max(self._reach(robot, start + f * (other - start)) for f in s)
            cost = sweep + TURN_COST_M_PER_RAD * abs(a6 - home[6])
            if cost < best_cost:
                best, best_cost = turned, cost
        if travel > 0.0:   # the bar turns as the carriage travels: both over the robot's own rail
            best[0] += travel * (other[0] - home[0])
        path = [home, best, other]
        return np.stack(path[::-1] if reverse else path)

    def _reach(self, robot: str, q: np.ndarray) -> float:
        """How far (m) the gripper bar reaches across its rail at ``q`` beyond its TCP: half its
        length times the share of it that lies across (the TCP's x against the rail's lateral)."""
        kin = self.kin[robot]
        return 0.5 * self.bar_m[robot] * abs(kin.fk(q)[:3, 0] @ kin.X_CR[:3, 1])

    def _ik(self, robot: str, X_CT: np.ndarray, q0) -> np.ndarray:
        q, ok, err = self.kin[robot].ik(X_CT, q0)
        if not ok:
            raise MotionError(f"{robot}: TCP {np.round(X_CT[:3, 3] * 1000).tolist()} mm out of reach "
                              f"({err.position_mm:.1f} mm, {err.rotation_deg:.1f}°)")
        return q

    @staticmethod
    def _ends(segments: list[Segment], robots, paths_or_q: dict[str, np.ndarray]) -> Motion:
        return Motion(segments, {r: np.asarray(paths_or_q[r], float).copy() for r in robots})

    # ------------------------------------------------------------------ actions

    def carry_spacing_m(self, robots, grips: dict[str, Grip], nodes_2d_mm: np.ndarray, material) -> Optional[float]:
        """`carry_spacing_mm` (in m) of ``robots`` holding a ply (flat nodes (n, 2) mm, ``material``:
        its `MaterialProps`) with ``grips``; None for one robot or without a material."""
        if material is None:
            return None
        robots = list(robots)
        spacing = carry_spacing_mm([grips[r] for r in robots], [self.cell.gripper(grips[r].gripper) for r in robots],
                                   nodes_2d_mm, material)
        return None if spacing is None else spacing / 1000.0

    def travel_z_m(self, robots, grips: dict[str, Grip], X_CT_drop: dict[str, np.ndarray],
                   nodes_2d_mm: np.ndarray, arrival: Optional[dict[str, np.ndarray]] = None) -> float:
        """The carry height (m, TCP z) of ``robots`` holding a ply (flat mesh nodes (n, 2) mm) with
        ``grips`` towards the drop TCPs ``X_CT_drop``: the ply's lowest possible point (`hang_m`)
        `TRAVEL_CLEARANCE_M` above the mold and the table, and no lower than the drop approach poses
        (``arrival``, when the caller has them: `_arrival`) or the lifted poses above the table."""
        robots = list(robots)
        pre = self._arrival(X_CT_drop) if arrival is None else arrival
        lifted = self._backed_off({r: grip_pose(grips[r], "pick") for r in robots})
        hang = hang_m(np.asarray(nodes_2d_mm, float), held_bars([grips[r] for r in robots], self.cell))
        return max([pre[r][2, 3] for r in robots] + [lifted[r][2, 3] for r in robots]
                   + [self.obstacle_top_m + hang + TRAVEL_CLEARANCE_M])

    def pick(self, robots, grips: dict[str, Grip], X_CT: dict[str, np.ndarray], q_now: dict[str, np.ndarray],
             carry_spacing_m: Optional[float], travel_z_m: float) -> Motion:
        """Take a ply from the table: ``grips`` and pick TCP poses ``X_CT`` (4×4, m) per robot, from ``q_now``.
        Its segments: to pick, [approach], descend, grip (the ``pick_seconds`` dwell: the grasp), lift
        (a team: to ``carry_spacing_m`` apart, see `at_spacing`; None for one robot), rise:
        straight up to the carry height ``travel_z_m`` (`travel_z_m`), so that the table is left
        clear before the next pick may begin there (no rise where the lift already reaches it)."""
        robots = list(robots)
        segments = []
        above = self._backed_off(X_CT)
        q_above = {r: self._ik(r, above[r], grips[r].pick_joints or q_now[r]) for r in robots}
        try:  # swing in beside the table, then straight in over the ply (the reverse of `ret`)
            side = {r: self._retracted(r, above[r]) for r in robots}
            inward = self._cartesian({r: [side[r], above[r]] for r in robots},
                                     {r: self._ik(r, side[r], q_above[r]) for r in robots})
            segments.append(self._swings("to pick", robots, q_now, {r: inward[r][0] for r in robots}))
            segments.append(self._timed("approach", robots, inward))
            q_above = {r: inward[r][-1] for r in robots}
        except MotionError:
            segments.append(self._swings("to pick", robots, q_now, q_above))
        down = self._cartesian({r: [above[r], X_CT[r]] for r in robots}, q_above)
        descend = self._timed("descend", robots, down)
        segments.append(descend)
        dwell = max(self.cell.gripper(grips[r].gripper).pick_seconds for r in robots)
        q_grip = {r: down[r][-1] for r in robots}
        hold = JointTrajectory.hold(np.concatenate([q_grip[r] for r in robots]), dwell)
        segments.append(Segment("grip", hold, descend.columns))
        lifted = at_carry_spacing({r: above[r] for r in robots}, carry_spacing_m, self._bar_widths_m(grips))
        up = self._cartesian({r: [X_CT[r], lifted[r]] for r in robots}, q_grip)
        segments.append(self._timed("lift", robots, up))
        q_end = {r: up[r][-1] for r in robots}
        high = {r: lifted[r].copy() for r in robots}
        for r in robots:
            high[r][2, 3] = max(travel_z_m, lifted[r][2, 3])
        if len(robots) == 1:  # straight up and aside at once, to the pose where it waits with the ply
            high = {r: self._retracted(r, high[r]) for r in robots}
        if any(np.linalg.norm(high[r][:3, 3] - lifted[r][:3, 3]) > 1e-6 for r in robots):
            try:
                rise = self._cartesian({r: [lifted[r], high[r]] for r in robots}, q_end)
            except MotionError:  # no room aside: straight up only
                for r in robots:
                    high[r] = lifted[r].copy()
                    high[r][2, 3] = max(travel_z_m, lifted[r][2, 3])
                rise = self._cartesian({r: [lifted[r], high[r]] for r in robots}, q_end)
            segments.append(self._timed("rise", robots, rise))
            q_end = {r: rise[r][-1] for r in robots}
        return self._ends(segments, robots, q_end)

    def place(self, robots, grips: dict[str, Grip], X_CT: dict[str, np.ndarray], nodes_2d_mm: np.ndarray,
              q_now: dict[str, np.ndarray], carry_spacing_m: Optional[float] = None) -> Motion:
        """Lay the held ply (flat mesh nodes (n, 2) mm, for how far it hangs): drop TCP poses ``X_CT``
        (4×4, m) per robot, from ``q_now`` (where the pick ended). Its segments: carry (a team at
        ``carry_spacing_m`` between its bars' inner edges, `roll_widening_m`, its bars at the angle
        they picked at, `bars_as_carried`, to the approach poses where the drop begins), steady
        (`STEADY_S` there), drop (the straight descent; where the cell has ``laydown`` on, a
        team's down to where its ply first touches the form and then along the form to the drop
        poses, `_laid_down`), press (the ``place_seconds`` dwell: the release), retreat (to the
        drop approach poses)."""
        robots = list(robots)
        segments = []
        start = {r: self.kin[r].fk(q_now[r]) for r in robots}
        stages = self._laid_down(X_CT)
        approach = self._backed_off(stages[0])    # `_arrival`
        pre, arrival = self._backed_off(X_CT), bars_as_carried(approach, start)
        travel_z = max([start[r][2, 3] for r in robots] + [self.travel_z_m(robots, grips, X_CT, nodes_2d_mm, approach)])
        high_a, high_b = {}, {}
        for r in robots:
            high_a[r] = start[r].copy()
            high_a[r][2, 3] = travel_z
            high_b[r] = arrival[r].copy()
            high_b[r][2, 3] = travel_z
        widths = self._bar_widths_m(grips)
        high_a, high_b = (at_carry_spacing(X, carry_spacing_m, widths) for X in (high_a, high_b))
        arrive = at_carry_spacing(arrival, carry_spacing_m, widths)  # where the drop begins
        legs = {r: [start[r], high_a[r], high_b[r], arrive[r]] for r in robots}
        try:
            carry = self._cartesian(legs, q_now)
        except MotionError:  # the straight carry leaves the workspace: a joint move between its ends
            carry = {r: np.stack([q_now[r], self._ik(r, arrive[r], grips[r].drop_joints or q_now[r])]) for r in robots}
            self._team_spacing_kept(robots, carry)
        carried = self._timed("carry", robots, carry, held=True)
        segments.append(carried)
        steady = JointTrajectory.hold(np.concatenate([carry[r][-1] for r in robots]), STEADY_S)
        segments.append(Segment("steady", steady, carried.columns))
        down = self._cartesian({r: [arrive[r]] + [stage[r] for stage in stages] for r in robots},
                               {r: carry[r][-1] for r in robots})
        drop = self._timed("drop", robots, down, held=True)
        segments.append(drop)
        dwell = max(self.cell.gripper(grips[r].gripper).place_seconds for r in robots)
        q_drop = {r: down[r][-1] for r in robots}
        hold = JointTrajectory.hold(np.concatenate([q_drop[r] for r in robots]), dwell)
        segments.append(Segment("press", hold, drop.columns))
        back = self._cartesian({r: [X_CT[r], pre[r]] for r in robots}, q_drop)
        segments.append(self._timed("retreat", robots, back))
        return self._ends(segments, robots, {r: back[r][-1] for r in robots})

    def ret(self, robots, q_now: dict[str, np.ndarray]) -> Motion:
        """Back to the table from ``q_now``: straight sideways towards the own rail (retract; left
        out when there is no room), then a joint move to the parked pose (return)."""
        robots = list(robots)
        segments = []
        try:
            start = {r: self.kin[r].fk(q_now[r]) for r in robots}
            out = self._cartesian({r: [start[r], self._retracted(r, start[r])] for r in robots}, q_now)
            segments.append(self._timed("retract", robots, out))
            q_now = {r: out[r][-1] for r in robots}
        except MotionError:  # no room to back out sideways: swing home directly
            pass
        segments.append(self._swings("return", robots, q_now, self.home))
        return self._ends(segments, robots, self.home)

    def cycle(self, robots, grips: dict[str, Grip], nodes_2d_mm: np.ndarray,
              material=None) -> tuple[Motion, Motion, Motion]:
        """Pick, place and return of one job by ``robots`` with ``grips`` (their pick and drop TCPs),
        starting at the parked poses where every job starts (the scheduling model's rule that a
        robot is at the table before each pick); a team carries a ply of ``material``
        (`MaterialProps`) at its `carry_spacing_m`. Raises `MotionError` for a motion the robots
        cannot make."""
        robots = list(robots)
        q = {r: self.home[r].copy() for r in robots}
        spacing = self.carry_spacing_m(robots, grips, nodes_2d_mm, material)
        X_CT_drop = {r: grip_pose(grips[r], "drop") for r in robots}
        pick = self.pick(robots, grips, {r: grip_pose(grips[r], "pick") for r in robots}, q, spacing,
                         self.travel_z_m(robots, grips, X_CT_drop, nodes_2d_mm))
        place = self.place(robots, grips, X_CT_drop, nodes_2d_mm, pick.q_end, spacing)
        back = self.ret(robots, place.q_end)
        return pick, place, back
