"""Playing a plan: the process clock that runs the choreography with a particle cloth per ply.

Owns `simulate`: the `Choreography` (`pipeline.physics.choreography`: the plan as timed robot
motions and grasp/release events) is played tick by tick, each tick in named steps —
`Process.spawn_plies` (a ply appears on the table when its pick starts), `Process.apply_events`
(grasps and releases), `Process.step_cloths` (each held or settling ply's cloth driven by the
grippers' forward kinematics and stepped against the table and the `LaidStack` on the mold),
`Process.freeze_if_settled` (a settled ply frozen into the stack) and `Process.sample_collisions`
(robots set kinematically in the PyBullet `Scene`: their contacts with each other, the mold, the
table and the floor, a robot link near a held ply's cloth, and the clearance between the robots);
frames go to `pipeline.physics.video.Recorder`. The mold's solid is
`pipeline.physics.scene.mold_solid_m`, its fabric collider `pipeline.physics.colliders.mold_collider`. Hands on
a `SimulationResult` (outcomes in mm like the artifacts, the robots' smallest distance and its time series, and the `Choreography` played with
the robots' joint names, from which `pipeline.physics.program` samples the robot program). A cloth
that blows up raises
`SimulationDiverged`, an action the robots cannot make `ActionError` (both
`pipeline.errors.Infeasible`: one line and exit 3 at the CLI).

Times are process seconds; positions inside are metres in the cell frame C (the W of
`pipeline.physics.fabric` and `pipeline.physics.colliders`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from pipeline.artifacts import (
    AssignmentArtifact,
    ClearanceSample,
    Collision,
    PlanArtifact,
    PliesArtifact,
    PlyOutcome,
    RobotDistance,
    SlotOverrun,
)
from pipeline.cell.model import Cell
from pipeline.cell.mold import Mold
from pipeline.cell.motion import obstacle_top_m
from pipeline.cell.robot import RobotKinematics
from pipeline.errors import Infeasible, InternalFault
from pipeline.physics.choreography import ActionError, Choreographer, Choreography, selected_actions
from pipeline.physics.colliders import LaidStack, PlaneBox, mold_collider
from pipeline.physics.plies import SETTLE_MAX_S, PlyState, make_ply_state, outline_on_form
from pipeline.physics.scene import Scene, mold_solid_m
from pipeline.physics.video import Recorder
from pipeline.progress import ProgressFn, no_progress

__all__ = ["simulate", "SimulationResult", "SimulationDiverged", "ActionError", "mold_solid_m"]

FRAME_DT_S = 1.0 / 60.0
"""Process-clock tick: cloth steps (which substep internally, see fabric) and gripper drive."""
COLLISION_DT_S = 1.0 / 30.0
"""Robots are set in PyBullet and checked for collisions this often (the axis moves ≤ 50 mm per check)."""
CLEARANCE_CAP_M = 1.0
"""The robot–robot distance is looked for this far (``getClosestPoints``' ``distance``): robots
farther apart are recorded at the cap (a clearance sample of 1000 mm means "at least 1000 mm")."""
PLY_MARGIN_M = 0.010
"""A robot link (other than its holders' gripper tooling) this close to a held ply's cloth touches it."""


class SimulationDiverged(Infeasible):
    """The cloth of ``ply`` blew up at process time ``time_s``."""

    def __init__(self, ply: str, time_s: float):
        self.time_s = time_s
        super().__init__(f"simulation diverged at t = {time_s:.2f} s", ply=ply)


# --------------------------------------------------------------------------- the process


FLOOR_SIZE_M = 200.0
"""The floor under the cell: a square this wide around the table, at z = 0."""

@dataclass
class SimulationResult:
    """What a simulation hands on: the artifact's figures (mm, process s) and what was played.

    ``min_robot_distance`` and ``robot_clearance``: see `_Clearance` (None and empty for a cell
    of one robot). ``choreography``: the robots' motions and the ply events as played (only the
    actions simulated, e.g. of the first plies with ``max_plies``); ``joint_names``: per robot,
    the URDF names of the joints of its ``q``, as the scene drives them."""

    plies: list[PlyOutcome]
    collisions: list[Collision]
    overruns: list[SlotOverrun]
    process_seconds: float
    wall_seconds: float
    time_lapse: Optional[float]
    min_robot_distance: Optional[RobotDistance] = None
    robot_clearance: list[ClearanceSample] = field(default_factory=list)
    choreography: Optional[Choreography] = None
    joint_names: dict[str, list[str]] = field(default_factory=dict)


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


class _Clearance:
    """The clearance between the robots at every collision check: the smallest distance between
    any two robots' links (`Scene.robot_distance`, looked for up to ``cap_m``).

    ``samples``: one per check, mm, capped at ``cap_m`` (a sample at the cap means "at least that
    far"); ``minimum``: the smallest distance found, with its time and the two links (the first
    time it was reached). If the robots never came within ``cap_m`` of each other, ``minimum`` is
    the cap itself (``cap_m`` in mm) at the first check's time, with no links named. A negative
    distance is a depth of interpenetration."""

    def __init__(self, cap_m: float = CLEARANCE_CAP_M):
        self.cap_m = cap_m
        self.samples: list[ClearanceSample] = []
        self._best: Optional[tuple[float, float, list[str]]] = None  # (distance m, time s, links)

    def update(self, time_s: float, found: Optional[tuple[float, str, str]]) -> None:
        distance_m = self.cap_m if found is None else min(found[0], self.cap_m)
        self.samples.append(ClearanceSample(time=round(time_s, 3), value=round(1000.0 * distance_m, 1)))
        if found is not None and (self._best is None or found[0] < self._best[0]):
            self._best = (found[0], time_s, sorted(found[1:]))

    def minimum(self) -> Optional[RobotDistance]:
        if not self.samples:
            return None
        if self._best is None:
            return RobotDistance(value=round(1000.0 * self.cap_m, 1), time=self.samples[0].time)
        distance_m, time_s, links = self._best
        return RobotDistance(value=round(1000.0 * distance_m, 1), time=round(time_s, 3), bodies=links)


class Process:
    """The state the process clock advances: the plies' cloths, the colliders, the robots in the
    scene, the events still to come and the collision episodes found."""

    def __init__(self, plies: PliesArtifact, assignment: AssignmentArtifact, cell: Cell, mold: Mold,
                 choreo: Choreography, kin: dict[str, RobotKinematics], scene: Scene):
        self.plies, self.assignment, self.cell, self.mold = plies, assignment, cell, mold
        self.choreo, self.kin, self.scene = choreo, kin, scene
        table = cell.spec.table
        self.table_top_m = table.top_z / 1000.0
        table_collider = PlaneBox(np.array(table.center) / 1000.0, np.array(table.size) / 1000.0, self.table_top_m)
        thickness_m = max((m.thickness_mm for m in plies.materials), default=0.3) / 1000.0
        self.stack = LaidStack(mold_collider(mold), thickness_m)
        # the cell's floor (z = 0): a ply that falls off the form lies there and is lost, not gone
        floor = PlaneBox(np.array(table.center) / 1000.0, (FLOOR_SIZE_M, FLOOR_SIZE_M), 0.0, depth_m=1.0)
        self.colliders = [table_collider, self.stack, floor]
        picks = [p for p in choreo.played if p.action.kind == "pick"]
        self.order = [p.action.ply for p in picks]                   # the plies in the order they are picked
        self._appear = {p.action.ply: (p.start_s, p.action.option) for p in picks}
        self._outlines = {n: (outline_on_form(plies.ply(n), mold), plies.material(plies.ply(n).material).thickness_mm)
                          for n in self.order}    # the plies picked before one lie under it where they meet
        self.states: dict[str, PlyState] = {}
        self._next_event = 0
        self.collisions = _Collisions()
        self.clearance = _Clearance() if len(scene.robots) >= 2 else None

    def X_CT(self, robot: str, t_s: float) -> np.ndarray:
        """The pose (4, 4), metres, of ``robot``'s TCP at process time ``t_s``."""
        return self.kin[robot].fk(self.choreo.timelines[robot].q(robot, t_s))

    def spawn_plies(self, t_s: float) -> None:
        """A ply appears on the table when its pick starts."""
        for name in self.order:
            start_s, option = self._appear[name]
            if name not in self.states and start_s <= t_s:
                below = [self._outlines[n] for n in self.order[:self.order.index(name)]]
                self.states[name] = make_ply_state(self.plies, self.assignment, self.cell, name, self.mold,
                                                   self.table_top_m, option, below)

    def apply_events(self, t_s: float) -> None:
        """The grasps and releases due by ``t_s``, in time order."""
        events = self.choreo.events
        while self._next_event < len(events) and events[self._next_event].time_s <= t_s + 1e-9:
            event = events[self._next_event]
            state = self.states[event.ply]
            if event.kind == "grasp":
                release = self.choreo.release_of(event.ply, event.robot)
                state.grasp(event.robot, self.X_CT(event.robot, event.time_s), release, self.stack)
                held = state.grips[event.robot]
                if held.second is not None:     # out on its slide from the grasp to the release
                    self.scene.show_second_bar(event.robot, np.asarray(held.grip.second_bar.offset_tcp_mm) / 1000.0,
                                               held.second.length_mm / 1000.0, held.second.width_mm / 1000.0)
            elif event.kind == "release":
                state.release(event.robot, event.time_s)
                self.scene.park_second_bar(event.robot)
            self._next_event += 1

    def step_cloths(self, t_s: float, dt_s: float) -> None:
        """Every held or settling ply from ``t_s`` to ``t_s + dt_s``: pins driven, cloth stepped,
        checked, measured, and frozen if settled (before the next ply steps against the stack)."""
        t_end = t_s + dt_s
        for state in [s for s in self.states.values() if s.phase in ("held", "settling")]:
            state.drive(t_end, self.X_CT)
            state.cloth.step(dt_s, self.colliders)
            if state.cloth.diverged():
                raise SimulationDiverged(state.name, t_end)
            state.measure(t_end)
            self.freeze_if_settled(state, t_end)

    def freeze_if_settled(self, state: PlyState, t_s: float) -> None:
        """A ply settled at ``t_s`` is laid: frozen into the `LaidStack`, stepped no more."""
        if state.settled(t_s):
            state.phase = "laid"
            self.stack.add_ply(state.cloth.x, state.cloth.triangles, state.material.thickness_m)

    def pose_robots(self, t_s: float) -> None:
        """Every robot where the choreography has it at ``t_s``, in the scene (and its second bar)."""
        for robot in self.kin:
            self.scene.set_q(robot, self.choreo.timelines[robot].q(robot, t_s))
        for state in self.states.values():   # a second bar out on its slide, where its stroke has it now
            for robot in state.second_pins:
                self.scene.shift_second_bar(robot, state.second_bar_shift(robot))

    def sample_collisions(self, t_s: float) -> None:
        """Record, for the scene as posed (`pose_robots`) at ``t_s``: its contacts
        (`Scene.collisions`), every robot link within `PLY_MARGIN_M` of a held ply's cloth (as a
        contact with ``"ply:<name>"``; the gripper tooling of the robots that hold the ply is the
        grip itself and not counted; see `Scene.links_near`: an AABB test confirmed by a point
        query) and the clearance between the robots."""
        pairs = self.scene.collisions()
        for state in self.states.values():
            if state.phase != "held":
                continue
            holders = {r: self.scene.robots[r].gripper_links for r in state.held_by}
            for link in self.scene.links_near(state.cloth.x, PLY_MARGIN_M, holders):
                pairs.add((link, f"ply:{state.name}"))
        self.collisions.update(t_s, pairs)
        if self.clearance is not None:
            self.clearance.update(t_s, self.scene.robot_distance(self.clearance.cap_m))

    def drawn_plies(self) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """(stacking index, x (p, 3), triangles (t, 3)) of every ply on show, in drawing order: the
        laid plies first, each group by stacking index (so a stack shows its top ply)."""
        shown = sorted(self.states.values(), key=lambda s: (s.phase != "laid", s.index))
        return [(s.index, s.cloth.x, s.cloth.triangles) for s in shown]

    def done(self, t_s: float) -> bool:
        """Every action played and every ply laid."""
        return t_s >= self.choreo.end_s and all(s.phase == "laid" for s in self.states.values())

    def outcomes(self) -> list[PlyOutcome]:
        """Each ply's outcome in picking order (a ply still held or settling is measured where it is)."""
        return [self.states[name].outcome() for name in self.order if name in self.states]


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

    ``mold``: the tool as placed in the cell (`pipeline.cell.mold.Mold`, from the assignment; its
    X_CP places the plies' ``Mesh_3D``); ``unit_s``: process seconds per plan time unit.
    Raises `SimulationDiverged` when a cloth blows up, `ActionError` for a motion the robots cannot
    make (both `pipeline.errors.Infeasible`).
    """
    wall0 = time.perf_counter()
    kin = {r.name: RobotKinematics(cell, r.name) for r in cell.spec.robots}
    choreo = Choreographer(cell, assignment, plies, kin, unit_s, obstacle_top_m(cell, mold), mold).build(
        selected_actions(plan, max_plies))
    process_end = choreo.end_s + SETTLE_MAX_S
    scene = Scene(cell, mold_solid_m(mold))
    joint_names = {name: list(body.joint_names) for name, body in scene.robots.items()}
    recorder = None
    t = 0.0
    try:
        for name, names in joint_names.items():
            if names != kin[name].joint_names:  # the q of pinocchio drives PyBullet's joints in order
                raise InternalFault(f"robot {name}: PyBullet's joints {names} are not pinocchio's {kin[name].joint_names}")
        process = Process(plies, assignment, cell, mold, choreo, kin, scene)
        if video_path is not None:
            recorder = Recorder(video_path, cell, camera, process.stack.base.centre(), process_end, time_lapse)
        next_check = 0.0
        ticks = int(np.ceil(process_end / FRAME_DT_S))
        for tick in range(ticks + 1):
            t = tick * FRAME_DT_S
            process.spawn_plies(t)
            process.apply_events(t)
            process.step_cloths(t, FRAME_DT_S)
            check = t >= next_check - 1e-9
            capture = recorder is not None and recorder.due(t)
            if check or capture:
                process.pose_robots(t)
            if check:
                process.sample_collisions(t)
                next_check += COLLISION_DT_S
            if capture:
                recorder.capture(scene, t, process.drawn_plies(), choreo.doing(t))
                progress("video frames", recorder.frames, recorder.total_frames)
            if tick % 60 == 0:
                progress("simulated time", t, process_end)
            if process.done(t):
                break
        progress("simulated time", process_end, process_end)
    finally:
        if recorder is not None:
            recorder.close()
        scene.close()
    clearance = process.clearance
    return SimulationResult(
        plies=process.outcomes(),
        collisions=process.collisions.found,
        overruns=choreo.overruns,
        process_seconds=round(max(choreo.end_s, t), 3),
        wall_seconds=round(time.perf_counter() - wall0, 3),
        time_lapse=None if recorder is None else recorder.time_lapse,
        min_robot_distance=None if clearance is None else clearance.minimum(),
        robot_clearance=[] if clearance is None else clearance.samples,
        choreography=choreo,
        joint_names=joint_names,
    )
