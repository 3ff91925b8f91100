"""Playing a plan: robot motions on the plan's schedule, particle cloth in the grippers, metrics, video.

The pieces: `Choreography` turns every plan action into timed robot motions (Cartesian
waypoints → pinocchio IK from `pipeline.cell.robot.RobotKinematics` → toppra, built by
`pipeline.cell.motion.ActionMotions`, which the planner's kinematic durations time too) laid
out on `pipeline.physics.motion` timelines, and cloth events (grasp, release); `simulate` then runs the
process clock: robots set kinematically in the PyBullet `Scene` for collision checks and
frames, each active ply a `fabric.Cloth` driven by the grippers' forward kinematics and
stepped against the table and the `LaidStack` on the mold, then frozen into the stack.

Times are process seconds (a plan in steps is scaled by the cell's ``step_seconds``);
positions inside are metres in the cell frame C; the outcomes are in mm like the artifacts.

A motion that does not fit its slot is reported (`SlotOverrun`) and played at its own
(time-optimal) speed from its start: it ends late, and every later action that shares a robot,
the table (picks) or the form (places) starts that much later too, so the plan's order is kept
and nothing overlaps that the plan kept apart.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from pipeline.artifacts import (
    Action,
    AssignmentArtifact,
    Collision,
    PlacementError,
    PlanArtifact,
    PliesArtifact,
    PlyOutcome,
    SlotOverrun,
)
from pipeline.cell.model import Cell
from pipeline.cell.robot import RobotKinematics
from pipeline.physics import video as vid
from pipeline.cell.mold import Mold
from pipeline.geometry.surface import Surface
from pipeline.physics.colliders import LaidStack, PlaneBox, SurfaceCollider
from pipeline.physics.fabric import Cloth, FabricMaterial
from pipeline.cell.motion import MOLD_MESH_EDGE_MM, ActionMotions, Motion, MotionError, grip_pose, obstacle_top_m, pose
from pipeline.physics.motion import Piece, RobotTimeline
from pipeline.physics.scene import Scene
from pipeline.progress import ProgressFn, no_progress

FRAME_DT_S = 1.0 / 60.0
"""Process-clock tick: cloth steps (which substep internally, see fabric) and gripper drive."""
COLLISION_DT_S = 1.0 / 30.0
"""Robots are set in PyBullet and checked for collisions this often (the axis moves ≤ 50 mm per check)."""
SETTLE_MIN_S, SETTLE_MAX_S = 1.0, 4.0
"""After its last release a ply settles at least/at most this long before it is frozen into the stack."""
SETTLE_SPEED_M_S = 0.005
"""…and it is frozen early once no particle moves faster than this."""
RESOLUTION_MM = 60.0
"""Cloth particle spacing (D1's recommendation: bench/bench_fabric.py)."""


class SimulationDiverged(Exception):
    """The cloth of ``ply`` blew up at process time ``time_s``."""

    def __init__(self, ply: str, time_s: float):
        self.ply, self.time_s = ply, time_s
        super().__init__(f"ply {ply!r}: simulation diverged at t = {time_s:.2f} s")


class ActionError(Exception):
    """An action the robots cannot perform (no IK on its path, no timing)."""

    def __init__(self, action: Action, fault: str):
        self.action, self.ply, self.fault = action, action.ply, fault
        super().__init__(f"action {action.id}: {fault}")


# --------------------------------------------------------------------------- the plan, as motions


@dataclass(frozen=True)
class Event:
    """Something that happens to a ply at a process time: ``grasp`` / ``release`` by ``robot``."""

    time_s: float
    kind: str
    ply: str
    robot: str
    descend_s: float = 0.0  # release: how long the drop descent before it lasted (the gripper conforms)


@dataclass
class Played:
    """An action as played: its actual start and end (process s; the end is at least its slot's)."""

    action: Action
    start_s: float
    end_s: float


@dataclass
class Choreography:
    """Every robot's motion over the process and the ply events, from a plan."""

    timelines: dict[str, RobotTimeline]
    events: list[Event]
    played: list[Played]
    overruns: list[SlotOverrun]
    end_s: float


def _X(position_mm, rotation) -> np.ndarray:
    return pose(np.asarray(position_mm, float) / 1000.0, np.asarray(rotation, float))


def selected_actions(plan: PlanArtifact, max_plies: Optional[int]) -> list[Action]:
    """The plan's actions in time order; with ``max_plies`` only those of the first N plies picked
    (their picks and places, and each robot's return that follows a kept place)."""
    actions = sorted(plan.actions, key=lambda a: (a.start, a.id))
    if max_plies is None:
        return actions
    picked = [a.ply for a in actions if a.kind == "pick"][: max(0, max_plies)]
    keep = set(picked)
    kept: list[Action] = []
    last: dict[str, Action] = {}
    for a in actions:
        if a.kind == "return":
            if all(r in last and last[r].kind == "place" and last[r].ply in keep for r in a.robots):
                kept.append(a)
        elif a.ply in keep:
            kept.append(a)
        for r in a.robots:
            last[r] = a
    return kept


class Choreographer:
    """Builds a `Choreography`: each action's motion from `pipeline.cell.motion.ActionMotions` (the
    same motions the planner times for kinematic durations), laid out on the plan's schedule.

    The robots start at their parked poses at the table (``home``); an action's motion starts where
    the robot's previous one ended. The TCP poses of a pick or place are the action's
    (``geometry.tcps``), else its option's grips'.
    """

    def __init__(self, cell: Cell, assignment: AssignmentArtifact, plies: PliesArtifact,
                 kinematics: dict[str, RobotKinematics], unit_s: float, obstacle_top_m: float):
        """``obstacle_top_m``: the highest point of the mold and the table (the carry passes above it)."""
        self.cell = cell
        self.assignment = assignment
        self.flat = {p.name: np.asarray(p.mesh.nodes_2d, float) for p in plies.plies}
        self.material = {p.name: plies.material(p.material) for p in plies.plies}
        self.kin = kinematics
        self.unit_s = unit_s
        self.moves = ActionMotions(cell, kinematics, obstacle_top_m)
        self.home = self.moves.home

    def _grips(self, action: Action):
        option = next(o for o in self.assignment.ply(action.ply).options if o.id == action.option)
        return {g.robot: g for g in option.grips}

    def _tcps(self, action: Action, grips, which: str) -> dict[str, np.ndarray]:
        out = {}
        given = {t.robot: t for t in (action.geometry.tcps if action.geometry else [])}
        for r in action.robots:
            out[r] = _X(given[r].position, given[r].rotation) if r in given else grip_pose(grips[r], which)
        return out

    def motions(self, action: Action, q_now: dict[str, np.ndarray]) -> tuple[Motion, list[tuple[float, str, str]]]:
        """The action's `Motion` and its ply events [(offset s, kind, robot)]: a pick grasps when
        its ``grip`` dwell begins, a place releases when its ``press`` dwell begins."""
        robots = list(action.robots)
        if action.kind == "return":
            return self.moves.ret(robots, q_now), []
        grips = self._grips(action)
        spacing = self.moves.carry_spacing_m(robots, grips, self.flat[action.ply], self.material[action.ply])
        if action.kind == "pick":
            drops = {r: grip_pose(grips[r], "drop") for r in robots}  # where the place that follows goes
            travel_z = self.moves.travel_z_m(robots, grips, drops, self.flat[action.ply])
            motion = self.moves.pick(robots, grips, self._tcps(action, grips, "pick"), q_now, spacing, travel_z)
            return motion, [(motion.offset_s("grip"), "grasp", r) for r in robots]
        motion = self.moves.place(robots, grips, self._tcps(action, grips, "drop"), self.flat[action.ply], q_now,
                                  spacing)
        return motion, [(motion.offset_s("press"), "release", r) for r in robots]

    def build(self, actions: list[Action]) -> Choreography:
        names = list(self.kin)
        timelines = {r: RobotTimeline(self.home[r].copy()) for r in names}
        q_now = {r: self.home[r].copy() for r in names}
        free_at = {r: 0.0 for r in names}
        ended: list[Played] = []
        events: list[Event] = []
        overruns: list[SlotOverrun] = []
        for action in actions:
            sched = action.start * self.unit_s
            slot = action.duration * self.unit_s
            start = max([sched] + [free_at[r] for r in action.robots])
            for p in ended:  # keep the plan's order on the table (picks) and on the form (places)
                if p.action.kind == action.kind and action.kind != "return" and p.action.end <= action.start + 1e-9:
                    start = max(start, p.end_s)
            try:
                motion, offsets = self.motions(action, q_now)
            except MotionError as error:
                raise ActionError(action, str(error)) from None
            t = start
            for segment in motion.segments:
                piece = Piece(t, segment.trajectory, tuple(action.robots), segment.columns)
                for r in action.robots:
                    timelines[r].add(piece)
                t = piece.t1_s
            needed = t - start
            if needed > slot + 1e-6:
                overruns.append(SlotOverrun(action=action.id, needed_s=round(needed, 3), slot_s=round(slot, 3)))
            end = max(t, start + slot)
            for r in action.robots:
                q_now[r] = motion.q_end[r]
                free_at[r] = end
            descend = motion.segment_s("drop")
            for off, kind, r in offsets:
                events.append(Event(start + off, kind, action.ply, r, descend))
            ended.append(Played(action, start, end))
        end_s = max([p.end_s for p in ended], default=0.0)
        events.sort(key=lambda e: e.time_s)
        return Choreography(timelines, events, ended, overruns, end_s)


# --------------------------------------------------------------------------- the ply cloths


@dataclass
class PlyState:
    """One ply's cloth through its life: on the table, held, settling, laid (frozen)."""

    name: str
    index: int
    cloth: Cloth
    material: FabricMaterial
    grips: dict[str, tuple]  # robot → (Grip of the chosen option, GripperSpec)
    goal_m: np.ndarray  # (p, 3) where each particle belongs in the form, cell frame
    phase: str = "table"  # table → held → settling → laid
    released_at: Optional[float] = None
    held_by: set[str] = field(default_factory=set)
    max_sag_mm: float = 0.0
    max_strain: float = 0.0
    max_load_N: float = 0.0
    broke_away: bool = False
    pins_G: dict[str, np.ndarray] = field(default_factory=dict)  # robot → pinned particles in its TCP frame
    pressing_from: float = np.inf  # when the drop descent starts: from then the grippers press the ply on
    conform: dict[str, tuple] = field(default_factory=dict)  # robot → (t0, t1, goal of its pins)

    def outcome(self) -> PlyOutcome:
        error = np.linalg.norm(self.cloth.x - self.goal_m, axis=1) * 1000.0
        return PlyOutcome(
            name=self.name,
            max_sag_mm=round(self.max_sag_mm, 2),
            max_strain=round(self.max_strain, 6),
            breakaway=self.broke_away,
            placement_error_mm=PlacementError(mean=round(float(error.mean()), 2), max=round(float(error.max()), 2)),
            max_gripper_load_N=round(self.max_load_N, 2),
            particles=self.cloth.n_particles,
        )


def _rotation_z(angle_deg: float) -> np.ndarray:
    a = np.radians(angle_deg)
    return np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])


def make_ply_state(plies: PliesArtifact, assignment: AssignmentArtifact, cell: Cell, name: str,
                   X_CP: np.ndarray, table_top_m: float, option_id: Optional[str]) -> PlyState:
    """The cloth of ply ``name`` laid flat on the table (its `TablePlacement`), with its goal in the form."""
    ply = next(p for p in plies.plies if p.name == name)
    material = FabricMaterial.from_props(plies.material(ply.material))
    cloth = Cloth(np.asarray(ply.mesh.nodes_2d, float), np.asarray(ply.mesh.triangles), material, RESOLUTION_MM)
    placement = assignment.ply(name).table
    R = _rotation_z(placement.angle_deg if placement else 0.0)
    p = np.asarray(placement.offset if placement else [*cell.spec.table.spot, cell.spec.table.top_z], float) / 1000.0
    p = p.copy()
    p[2] = max(p[2], table_top_m) + 0.5 * material.thickness_m
    cloth.lay_flat(R, p)
    nodes_C = np.asarray(ply.mesh.nodes_3d, float) / 1000.0 @ X_CP[:3, :3].T + X_CP[:3, 3]
    grips = {}
    if option_id is not None:
        option = next(o for o in assignment.ply(name).options if o.id == option_id)
        grips = {g.robot: (g, cell.gripper(g.gripper)) for g in option.grips}
    return PlyState(name, ply.index, cloth, material, grips, cloth.interpolate(nodes_C))


# --------------------------------------------------------------------------- the run


def mold_surface_C_mm(mold: Mold) -> Surface:
    """The mold's tool surface, cell frame C, mm, built from the `Mold`'s fields (whose (s, t) are
    the `Surface` conventions); once `Mold` holds its `Surface` this is ``mold.surface``."""
    return Surface(mold.kind, origin=np.asarray(mold.point_C, float), first=np.asarray(mold.first_C, float),
                   second=np.asarray(mold.second_C, float),
                   normal=None if mold.normal_C is None else np.asarray(mold.normal_C, float),
                   radius=mold.radius_mm, concave=None if mold.concave is None else bool(mold.concave))


def mold_collider(mold: Mold) -> SurfaceCollider:
    """The fabric collider of the mold's surface (metres), over the same (s, t) extent as its solid."""
    return SurfaceCollider(mold_surface_C_mm(mold).scaled(0.001), np.asarray(mold.s_range, float) / 1000.0,
                           np.asarray(mold.t_range, float) / 1000.0)


def mold_solid_m(mold: Mold) -> tuple[np.ndarray, np.ndarray]:
    """The mold's closed mesh (vertices (n, 3) m, faces (m, 3)) from `Mold.solid_mesh`."""
    vertices, faces = mold.solid_mesh(max_edge_mm=MOLD_MESH_EDGE_MM)
    return vertices / 1000.0, faces


@dataclass
class SimulationResult:
    plies: list[PlyOutcome]
    collisions: list[Collision]
    overruns: list[SlotOverrun]
    process_seconds: float
    wall_seconds: float
    time_lapse: Optional[float]


class _Collisions:
    """Contacts deduplicated into episodes per pair of bodies (robot–robot, robot–mold, …): an
    episode is reported at its first time with the links in contact then, and lasts until the pair
    has been apart for ``gap_s`` (so a grazing contact that flickers is one episode)."""

    def __init__(self, gap_s: float = 0.5):
        self.gap_s = gap_s
        self.last_seen: dict[tuple[str, str], float] = {}
        self.found: list[Collision] = []

    def update(self, time_s: float, pairs: set[tuple[str, str]]) -> None:
        by_bodies: dict[tuple[str, str], set[str]] = {}
        for a, b in pairs:
            key = tuple(sorted((a.split("/")[0], b.split("/")[0])))
            by_bodies.setdefault(key, set()).update((a, b))
        for key, names in by_bodies.items():
            last = self.last_seen.get(key)
            if last is None or time_s - last > self.gap_s:
                self.found.append(Collision(time=round(time_s, 3), bodies=sorted(names)))
            self.last_seen[key] = time_s


def simulate(
    plan: PlanArtifact,
    assignment: AssignmentArtifact,
    plies: PliesArtifact,
    cell: Cell,
    mold: Mold,
    *,
    unit_s: float,
    max_plies: Optional[int] = None,
    video_path: Optional[Path] = None,
    camera: str = "overview",
    time_lapse: Optional[float] = None,
    progress: ProgressFn = no_progress,
) -> SimulationResult:
    """Play ``plan`` in the cell and return what happened (see the module docstring).

    ``mold``: the tool as placed in the cell (`pipeline.cell.mold.Mold`, from the assignment);
    ``unit_s``: process seconds per plan time unit.
    Raises `SimulationDiverged` when a cloth blows up, `ActionError` for a motion the robots cannot make.
    """
    wall0 = time.perf_counter()
    kin = {r.name: RobotKinematics(cell, r.name) for r in cell.spec.robots}
    actions = selected_actions(plan, max_plies)
    solid = mold_solid_m(mold)
    choreo = Choreographer(cell, assignment, plies, kin, unit_s, obstacle_top_m(cell, mold)).build(actions)
    X_CP = np.eye(4)
    if assignment.part_pose is not None:
        X_CP = _X(assignment.part_pose.position, assignment.part_pose.rotation)
    table = cell.spec.table
    table_top_m = table.top_z / 1000.0
    table_collider = PlaneBox(np.array(table.center) / 1000.0, np.array(table.size) / 1000.0, table_top_m)
    thickness = max((m.thickness_mm for m in plies.materials), default=0.3) / 1000.0
    mold_surface = mold_collider(mold)
    stack = LaidStack(mold_surface, thickness)
    colliders = [table_collider, stack]

    picks = [p for p in choreo.played if p.action.kind == "pick"]
    appear = {p.action.ply: (p.start_s, p.action.option) for p in picks}
    process_end = choreo.end_s + SETTLE_MAX_S
    states: dict[str, PlyState] = {}
    order = [p.action.ply for p in picks]
    events = list(choreo.events)

    scene = Scene(cell, solid)
    collisions = _Collisions()
    writer = None
    frames = 0
    lapse = None
    try:
        cam = None
        if video_path is not None:
            lapse = float(time_lapse) if time_lapse else vid.default_time_lapse(process_end)
            frame_dt = lapse / vid.FPS
            total_frames = int(process_end / frame_dt) + 1
            cam = vid.camera(cell, camera, mold_surface.centre())
            backdrop = vid.backdrop(cam)
            writer = vid.VideoWriter(video_path)
        next_frame = 0.0
        next_check = 0.0
        t = 0.0
        k_event = 0
        ticks = int(np.ceil(process_end / FRAME_DT_S))
        for tick in range(ticks + 1):
            t = tick * FRAME_DT_S
            # plies appear on the table when their pick starts
            for name in order:
                if name not in states and appear[name][0] <= t:
                    state = make_ply_state(plies, assignment, cell, name, X_CP, table_top_m, appear[name][1])
                    states[name] = state
            while k_event < len(events) and events[k_event].time_s <= t + 1e-9:
                _apply(events[k_event], states[events[k_event].ply], choreo, kin, stack)
                k_event += 1
            active = [s for s in states.values() if s.phase in ("held", "settling")]
            for state in active:
                _drive(state, choreo, kin, t + FRAME_DT_S, stack)
                state.cloth.step(FRAME_DT_S, colliders)
                if state.cloth.diverged():
                    raise SimulationDiverged(state.name, t + FRAME_DT_S)
                _measure(state, t + FRAME_DT_S)
                if state.phase == "settling":
                    since = t + FRAME_DT_S - state.released_at
                    speed = float(np.max(np.linalg.norm(state.cloth.v, axis=1)))
                    if since >= SETTLE_MAX_S or (since >= SETTLE_MIN_S and speed < SETTLE_SPEED_M_S):
                        state.phase = "laid"
                        stack.add_ply(state.cloth.x, state.cloth.triangles, state.material.thickness_m)
            if t >= next_check - 1e-9:
                for r in kin:
                    scene.set_q(r, choreo.timelines[r].q(r, t))
                collisions.update(t, scene.collisions())
                next_check += COLLISION_DT_S
            if writer is not None and t >= next_frame - 1e-9:
                for r in kin:
                    scene.set_q(r, choreo.timelines[r].q(r, t))
                image, depth = scene.render(cam.view, cam.projection, vid.WIDTH, vid.HEIGHT, cam.near_m, cam.far_m)
                image = vid.compose(image, depth, backdrop)
                cloth_depth = np.full(depth.shape, np.inf)
                for s in sorted(states.values(), key=lambda s: (s.phase != "laid", s.index)):
                    vid.draw_cloth(image, depth, cloth_depth, cam, s.cloth.x, s.cloth.triangles, vid.ply_rgba(s.index))
                writer.add(vid.caption(image, _caption_lines(t, lapse, choreo)))
                frames += 1
                next_frame += frame_dt
                progress("video frames", frames, total_frames)
            if tick % 60 == 0:
                progress("simulated time", t, process_end)
            if t >= choreo.end_s and all(s.phase == "laid" for s in states.values()):
                break
        progress("simulated time", process_end, process_end)
    finally:
        if writer is not None:
            writer.close()
        scene.close()
    # a ply still held or settling when the time is up is measured where it is
    outcomes = [states[name].outcome() for name in order if name in states]
    return SimulationResult(
        plies=outcomes,
        collisions=collisions.found,
        overruns=choreo.overruns,
        process_seconds=round(max(choreo.end_s, t), 3),
        wall_seconds=round(time.perf_counter() - wall0, 3),
        time_lapse=lapse,
    )


def _apply(event: Event, state: PlyState, choreo: Choreography, kin, stack: LaidStack) -> None:
    """A grasp pins the particles under the gripper's footprint; a release frees them."""
    robot = event.robot
    if event.kind == "grasp":
        X_WG = kin[robot].fk(choreo.timelines[robot].q(robot, event.time_s))
        grip, gripper = state.grips[robot]
        axis = grip.grip_axis_2d or [1.0, 0.0]
        idx = state.cloth.grasp(robot, X_WG, grip.grip_point_2d, axis, gripper.length_mm, gripper.width_mm)
        state.pins_G[robot] = (state.cloth.x[idx] - X_WG[:3, 3]) @ X_WG[:3, :3]
        state.held_by.add(robot)
        state.phase = "held"
        # a snake gripper bends to the form during the drop descent: its pins end on their goal
        release = next((e for e in choreo.events if e.kind == "release" and e.ply == state.name and e.robot == robot), None)
        if release is not None:
            state.pressing_from = min(state.pressing_from, release.time_s - release.descend_s)
        if release is not None and gripper.deformable:
            goal, _ = stack.project(state.goal_m[idx], state.material.thickness_m)
            state.conform[robot] = (release.time_s - release.descend_s, release.time_s, goal)
    elif event.kind == "release" and robot in state.held_by:
        state.cloth.release(robot)
        state.held_by.discard(robot)
        if not state.held_by:
            state.phase = "settling"
            state.released_at = event.time_s


def _drive(state: PlyState, choreo: Choreography, kin, t: float, stack: LaidStack) -> None:
    for robot in state.held_by:
        X_WG = kin[robot].fk(choreo.timelines[robot].q(robot, t))
        conform = state.conform.get(robot)
        if conform is None or t <= conform[0]:
            state.cloth.drive(robot, X_WG)
            continue
        t0, t1, goal = conform
        s = min(1.0, (t - t0) / max(t1 - t0, 1e-9))
        p_G = state.pins_G[robot]
        rigid = p_G @ X_WG[:3, :3].T + X_WG[:3, 3]
        # blend from the rigid bar to the bar bent onto the form, reaching it as the TCP arrives
        X_end = kin[robot].fk(choreo.timelines[robot].q(robot, t1))
        rigid_end = p_G @ X_end[:3, :3].T + X_end[:3, 3]
        state.cloth.drive_points(robot, rigid + s * (goal - rigid_end))


def _measure(state: PlyState, t: float) -> None:
    """Strain while held; sag and gripper loads during the transport, i.e. until the drop descent
    begins: from then the ply lies into the form below the grippers (no sag) and the grippers press
    it on (a push, no pull on the grip)."""
    if state.phase != "held":
        return
    cloth = state.cloth
    transport = t < state.pressing_from
    if transport:
        state.max_sag_mm = max(state.max_sag_mm, cloth.sag_mm())
    strain = cloth.max_strain()
    state.max_strain = max(state.max_strain, strain)
    loads = cloth.gripper_loads_N() if transport else {}
    if loads:
        state.max_load_N = max(state.max_load_N, max(loads.values()))
    if strain > state.material.max_strain or any(loads[k] > state.grips[k][1].holding_force_N for k in loads):
        state.broke_away = True


def _caption_lines(t: float, lapse: float, choreo: Choreography) -> list[str]:
    doing = []
    for p in choreo.played:
        if p.start_s <= t < p.end_s:
            what = p.action.kind if p.action.ply is None else f"{p.action.kind} {p.action.ply}"
            doing.append(f"{'+'.join(p.action.robots)}: {what}")
    return [f"t = {t:7.1f} s   (time-lapse x{lapse:.0f})", "   ".join(doing) or "idle"]
