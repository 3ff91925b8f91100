"""Which of the robots' motions come too close: the scheduling conflicts, measured with PyBullet.

Every option's motions are the ones the simulation plays (`pipeline.cell.motion.ActionMotions.cycle`:
pick, place, return from the parked pose), cut into the pieces of `pipeline.planning.conflicts`
(``pick``; ``carry`` = place + return; ``wait``, the pose the pick ends in) and sampled every
`SAMPLE_DT_S` over each action's slot (the motion, then held still to the slot's end). The robots are
loaded from the cell's URDFs (gripper links included) into a PyBullet DIRECT world of their own, a
held ply as a box fixed to its first robot's TCP (the flat ply's extent in the TCP frame, as deep as
it can hang below its grippers: `pipeline.cell.motion.hang_m`). Two samples conflict when
``getClosestPoints`` finds any of their bodies within the clearance plus half of how far the two
samples' links move to their neighbouring samples (so the gaps between samples cannot hide a
pass-through).

Obstacles: the same world holds the table and the mold (`pipeline.physics.scene.mold_solid_m`), and
an option whose robot puts a link other than its gripper tooling into either (at a sample, or
between two samples whose distances do not rule it out: there the joints are bisected), or below
the floor, is unsafe (`ConflictTimer.obstacle_fault`), as a team whose robots meet is.

Cost: link AABBs (PyBullet's ``getAABB``) rule out far pairs first — per piece (swept over all its
samples) and per sample pair — so that the exact query runs only where the boxes meet, once per pair
of distinct configurations (a robot held still is one configuration however long it holds).

Offsets: a plan in abstract steps starts every action at a whole step, so only offsets of whole
steps are measured (`ConflictTimer` with ``period_s`` = the cell's ``step_seconds``); a plan in
seconds may start anywhere, and every offset of the samples is measured, coarse to fine (every
`COARSE`-th sample with the margin of the samples it stands for, then every sample near a hit).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.artifacts import AssignmentArtifact, PliesArtifact
from pipeline.cell.model import Cell
from pipeline.cell.mold import Mold
from pipeline.cell.motion import ActionMotions, Motion, MotionError, grip_pose, hang_m, held_bars, obstacle_top_m
from pipeline.cell.robot import RobotKinematics
from pipeline.geometry.pose import apply
from pipeline.physics.bullet import pybullet
from pipeline.physics.scene import PENETRATION_M, Scene, mold_solid_m, second_bar_shapes
from pipeline.planning.conflicts import PIECES, Clash, Conflicts, WaitClash, WaitPair
from pipeline.planning.model import Instance, JobOption, Kind, spare_layouts

SAMPLE_DT_S = 0.05
"""Seconds between the samples of a motion."""
FAR = 1.0e6
"""An AABB coordinate no body reaches (a ply box that is not held)."""
BISECTIONS = 4
"""Between two samples that do not rule out a robot's contact with the mold or the table, the
motion is bisected this often (to 1/16 of `SAMPLE_DT_S`; `ConflictTimer.obstacle_fault`)."""


@dataclass
class Track:
    """One option's piece, sampled: the robots' configurations, whether the ply is held, the
    link AABBs (m, L, 2, 3) of the robots (and the ply box) and how far the links move (m,)."""

    robots: tuple[str, ...]
    times_s: np.ndarray
    q: dict[str, np.ndarray]
    held: np.ndarray
    key: np.ndarray
    box: Optional[int]
    aabb: np.ndarray = field(default=None)
    motion: np.ndarray = field(default=None)

    @property
    def swept(self) -> np.ndarray:
        """(L, 2, 3): every link's box over all samples."""
        return np.stack([self.aabb[:, :, 0].min(axis=0), self.aabb[:, :, 1].max(axis=0)], axis=1)


@dataclass
class ConflictReport:
    """What the measurement found and cost."""

    conflicts: Conflicts
    unsafe: dict[tuple[str, str], str]
    seconds: float
    pairs: int
    queries: int
    stretched: dict[tuple[str, str], dict[Kind, float]] = field(default_factory=dict)
    """(job, option) → the slots (plan units, by action kind) its motions need beyond the
    instance's (`ConflictTimer.slots_needed`); the conflicts are measured with them."""


def _quat(R: np.ndarray) -> list[float]:
    return Rotation.from_matrix(R).as_quat().tolist()


class ClearanceWorld:
    """The cell's robots, its table and (given) its mold in a PyBullet DIRECT world, and the held plies' boxes."""

    def __init__(self, cell: Cell, mold: Optional[Mold] = None):
        self.scene = Scene(cell, None if mold is None else mold_solid_m(mold))
        self.client = self.scene.client
        self.boxes: dict[int, np.ndarray] = {}  # box body -> X_TB (4, 4), m: the box in its robot's TCP frame
        self._posed: dict[tuple[str, ...], tuple[int, int]] = {}  # robots -> (track id, configuration key) set now

    def close(self) -> None:
        self.scene.close()

    def add_box(self, X_TB: np.ndarray, half_m: np.ndarray) -> int:
        c = self.client
        shape = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[float(v) for v in half_m],
                                              physicsClientId=c)
        body = pybullet.createMultiBody(0, shape, basePosition=[0, 0, -FAR], physicsClientId=c)
        self.boxes[body] = X_TB
        return body

    def pose(self, track: Track, i: int) -> None:
        posed = (id(track), int(track.key[i]))
        if self._posed.get(track.robots) == posed:  # already so (a robot held still, a team's own sample)
            return
        self._forget(track.robots)
        self._posed[track.robots] = posed
        for r in track.robots:
            self.scene.set_q(r, track.q[r][i])
        if track.box is not None:
            if track.held[i]:
                X_CB = self.scene.tcp_pose(track.robots[0]) @ self.boxes[track.box]
                pybullet.resetBasePositionAndOrientation(track.box, X_CB[:3, 3].tolist(), _quat(X_CB[:3, :3]),
                                                         physicsClientId=self.client)
            else:
                pybullet.resetBasePositionAndOrientation(track.box, [0, 0, -FAR], [0, 0, 0, 1],
                                                         physicsClientId=self.client)

    def _forget(self, robots: tuple[str, ...]) -> None:
        """Drop what `pose` remembers of any track that moves one of ``robots``."""
        for other in [k for k in self._posed if set(k) & set(robots)]:
            del self._posed[other]

    def bodies(self, track: Track, i: int) -> list[int]:
        out = [self.scene.robots[r].body for r in track.robots]
        if track.box is not None and track.held[i]:
            out.append(track.box)
        return out

    def measure(self, track: Track) -> None:
        """Fill ``track.aabb`` and ``track.motion``: pose every distinct configuration once."""
        c = self.client
        links = [(self.scene.robots[r].body, link) for r in track.robots for link in self.scene.robots[r].link_names]
        count = len(links) + (track.box is not None)
        aabb = np.empty((len(track.times_s), count, 2, 3))
        last_key = -1
        for i in range(len(track.times_s)):
            if track.key[i] == last_key:
                aabb[i] = aabb[i - 1]
                continue
            last_key = track.key[i]
            self.pose(track, i)
            for k, (body, link) in enumerate(links):
                aabb[i, k] = pybullet.getAABB(body, link, physicsClientId=c)
            if track.box is not None:
                aabb[i, -1] = pybullet.getAABB(track.box, -1, physicsClientId=c) if track.held[i] else FAR
        track.aabb = aabb
        moved = np.abs(np.diff(aabb, axis=0))
        moved[moved > FAR / 2] = 0.0  # a box appearing or vanishing is no motion
        track.motion = _to_neighbours(moved.max(axis=(1, 2, 3)), len(aabb))

    def team_distance(self, track: Track, i: int, cap_m: float) -> tuple[float, Optional[tuple[str, str]]]:
        """The least distance (m, at most ``cap_m``) between two robots of a team's sample ``i``
        (their links and grippers; the ply they share is not an obstacle) and which two they are."""
        self.pose(track, i)
        robots = track.robots
        best, pair = cap_m, None
        for x in range(len(robots)):
            for y in range(x + 1, len(robots)):
                a, b = self.scene.robots[robots[x]].body, self.scene.robots[robots[y]].body
                for point in pybullet.getClosestPoints(a, b, cap_m, physicsClientId=self.client):
                    if point[8] < best:
                        best, pair = point[8], (robots[x], robots[y])
        return best, pair

    def obstacle_distances(self, track: Track, i: int, cap_m: np.ndarray,
                           q: Optional[dict[str, np.ndarray]] = None) -> dict[int, tuple[float, str]]:
        """Per link of sample ``i``'s robots (its index in the robots' links, as in ``track.aabb``)
        that comes within its ``cap_m`` (per link, m) of the mold or the table: the least distance
        (m; negative when they interpenetrate) and which obstacle; with ``q``, of the robots at
        those configurations instead. The gripper tooling, which presses the ply onto both by
        design, is left out (as the simulation's `Scene.collisions` counts contacts)."""
        if q is None:
            self.pose(track, i)
        else:
            self._forget(track.robots)
            for r in track.robots:
                self.scene.set_q(r, q[r])
        scene, out, first = self.scene, {}, 0
        for r in track.robots:
            robot = scene.robots[r]
            index = {link: first + k for k, link in enumerate(robot.link_names)}
            first += len(robot.link_names)
            for obstacle in (scene.mold, scene.table):
                if obstacle is None:
                    continue
                far = float(cap_m[first - len(index):first].max())
                for point in pybullet.getClosestPoints(robot.body, obstacle, far, physicsClientId=self.client):
                    k = index[point[3]]
                    if point[3] in robot.gripper_links or point[8] > cap_m[k]:
                        continue
                    if k not in out or point[8] < out[k][0]:
                        out[k] = (point[8], scene.names[obstacle])
        return out

    def near(self, a: Track, i: int, b: Track, j: int, distance_m: float) -> bool:
        """Whether any body of sample ``i`` of ``a`` is within ``distance_m`` of one of sample ``j`` of ``b``."""
        self.pose(a, i)
        self.pose(b, j)
        for x in self.bodies(a, i):
            for y in self.bodies(b, j):
                if pybullet.getClosestPoints(x, y, distance_m, physicsClientId=self.client):
                    return True
        return False


def _keys(q: dict[str, np.ndarray], held: np.ndarray) -> np.ndarray:
    """One index per distinct configuration (consecutive samples that repeat share it)."""
    stacked = np.concatenate([q[r] for r in q] + [held[:, None].astype(float)], axis=1)
    change = np.ones(len(stacked), bool)
    change[1:] = np.abs(np.diff(stacked, axis=0)).max(axis=1) > 1e-9
    return np.cumsum(change) - 1


def _boxes_meet(a: np.ndarray, b: np.ndarray, margin: np.ndarray) -> np.ndarray:
    """(N,) whether any box of ``a`` (N, La, 2, 3) comes within ``margin`` (N,) of one of ``b`` (N, Lb, 2, 3)."""
    m = margin[:, None, None, None]
    lo_a, hi_a = a[:, :, None, 0], a[:, :, None, 1]
    lo_b, hi_b = b[:, None, :, 0], b[:, None, :, 1]
    apart = (lo_a > hi_b + m) | (lo_b > hi_a + m)
    return (~apart.any(axis=-1)).any(axis=(1, 2))


def _runs(values: np.ndarray, gap: float) -> list[tuple[float, float]]:
    """Sorted values grouped into (first, last) runs whose neighbours lie within ``gap``."""
    values = np.unique(np.round(values, 6))
    if len(values) == 0:
        return []
    breaks = np.flatnonzero(np.diff(values) > gap + 1e-9)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [len(values) - 1]])
    return [(float(values[s]), float(values[e])) for s, e in zip(starts, ends)]


class ConflictTimer:
    """Measures the conflicts of an instance's options in a cell (see the module docstring)."""

    def __init__(self, cell: Cell, assignment: AssignmentArtifact, plies: PliesArtifact, mold: Mold,
                 instance: Instance, unit_s: float, *, period_s: Optional[float], clearance_mm: float,
                 dt_s: float = SAMPLE_DT_S):
        self.cell, self.assignment, self.instance = cell, assignment, instance
        self.unit_s, self.period_s, self.dt = unit_s, period_s, dt_s
        self.clearance_m = clearance_mm / 1000.0
        kin = {r.name: RobotKinematics(cell, r.name) for r in cell.spec.robots}
        self.moves = ActionMotions(cell, kin, obstacle_top_m(cell, mold), mold)
        self.plies = {p.name: p for p in plies.plies}
        self.materials = {p.name: plies.material(p.material) for p in plies.plies}
        self.world = ClearanceWorld(cell, mold)
        self._obstacle_boxes = self._obstacle_aabbs()
        self.queries = 0
        self._cache: dict[tuple, bool] = {}

    def close(self) -> None:
        self.world.close()

    # ------------------------------------------------------------------ sampling

    def _times(self, slot_units: float) -> np.ndarray:
        end = slot_units * self.unit_s
        return np.arange(0.0, end + 1e-9, self.dt)

    def _box(self, job: str, grips: dict, robots: tuple[str, ...]) -> int:
        """The held ply's box, fixed to the first robot's TCP: the flat ply where it lies on the
        table in that TCP's frame, from 20 mm above the grip plane down by how far it can hang, and
        the robots' second bars out on their slides (`second_bar_shapes`; out while the ply is held),
        up by their stroke. A team's own second bar is not measured against its other robot: the assignment keeps
        it the slide's least reach from the other robot's bar (`pipeline.cell.candidates.with_second_bar`)."""
        ply = self.plies[job]
        assigned = self.assignment.ply(job)
        first = grips[robots[0]]
        X_CT = grip_pose(first, "pick")
        if assigned.table is not None:
            points_C = assigned.table.laid_mm(ply.contour_2d) / 1000.0
        else:  # no table placement recorded: the flat ply around the first grip point
            flat = np.asarray(ply.contour_2d, float) - np.asarray(first.grip_point_2d, float)
            points_C = apply(X_CT, np.column_stack([flat / 1000.0, np.zeros(len(flat))]))
        local = apply(np.linalg.inv(X_CT), points_C)
        hang = hang_m(np.asarray(ply.mesh.nodes_2d, float), held_bars([grips[r] for r in robots], self.cell))
        lo = local.min(axis=0) - np.array([0.0, 0.0, 0.02])
        seconds = [r for r in robots if grips[r].second_bar is not None]
        for r in seconds:   # a second bar out on its slide while the ply is held: the box holds it too
            bar = self.cell.gripper(grips[r].second_bar.gripper)
            X_CS = grip_pose(grips[r], "pick")
            for centre, half in second_bar_shapes(np.asarray(grips[r].second_bar.offset_tcp_mm) / 1000.0,
                                                  bar.length_mm / 1000.0, bar.width_mm / 1000.0):
                corners = centre + half * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
                local = np.vstack([local, apply(np.linalg.inv(X_CT) @ X_CS, corners)])
        if seconds:   # ... and as high as its stroke may lift it on the way to the form
            lo = np.minimum(lo, local.min(axis=0))
            lo[2] -= max(self.cell.robot(r).second_bar.stroke_mm for r in seconds) / 1000.0
        hi = local.max(axis=0)
        hi[2] = max(hi[2], lo[2]) + hang  # the TCP's z points into the ply: down at the pick
        X_TB = np.eye(4)
        X_TB[:3, 3] = 0.5 * (lo + hi)
        return self.world.add_box(X_TB, np.maximum(0.5 * (hi - lo), 0.005))

    def slots_needed(self, option: JobOption, motions: dict[Kind, Motion]) -> dict[Kind, float]:
        """The slots (plan units, by action kind) that ``option``'s ``motions`` need beyond its own:
        in a plan in steps a motion longer than its slot by more than the cell's ``overrun_s`` (the
        simulation's verdict fails such an overrun) takes the whole steps it needs (a team that
        must wait for its other robot on the swing to the table, `ActionMotions._team_swings`);
        in a plan in seconds every slot is its motion's own, and one that is not raises `MotionError`."""
        allowed = self.cell.spec.tolerances.overrun_s
        slots: dict[Kind, float] = {}
        for kind, motion in motions.items():
            slot_s = option.duration(kind) * self.unit_s
            if motion.duration_s <= slot_s + allowed:
                continue
            if self.period_s is None:
                raise MotionError(f"its {kind} takes {motion.duration_s:.1f} s, more than its {slot_s:g} s "
                                  f"slot and the {allowed:g} s the cell allows beyond it")
            slots[kind] = float(math.ceil(motion.duration_s / self.unit_s - 1e-9))
        return slots

    def tracks(self, job: str, option: JobOption) -> tuple[dict[Kind, float], dict[str, Track]]:
        """The slots the option's motions need beyond its own (`slots_needed`) and its ``pick``,
        ``carry`` and ``wait`` tracks over its slots with those (raises `MotionError`)."""
        assigned = self.assignment.ply(job).option(option.id)
        grips = {g.robot: g for g in assigned.grips}
        robots = tuple(option.robots)
        pick, place, back = self.moves.cycle(robots, grips, np.asarray(self.plies[job].mesh.nodes_2d, float),
                                             self.materials[job])
        slots = self.slots_needed(option, {"pick": pick, "place": place, "return": back})
        option = option.with_slots(slots)
        box = self._box(job, grips, robots)
        grasp_s, release_s = pick.offset_s("grip"), place.offset_s("press")

        def track(times, q, held) -> Track:
            t = Track(robots, times, q, held, _keys(q, held), box)
            self.world.measure(t)
            return t

        t_pick = self._times(option.pick)
        q_pick = pick.sample(t_pick)
        t_carry = self._times(option.place + option.ret)
        place_slot = option.place * self.unit_s
        q_place, q_back = place.sample(t_carry), back.sample(t_carry - place_slot)
        in_place = t_carry < place_slot
        q_carry = {r: np.where(in_place[:, None], q_place[r], q_back[r]) for r in robots}
        wait_q = {r: pick.q_end[r][None] for r in robots}
        return slots, {
            "pick": track(t_pick, q_pick, t_pick >= grasp_s),
            "carry": track(t_carry, q_carry, t_carry < release_s),
            "wait": track(np.zeros(1), wait_q, np.ones(1, bool)),
        }

    def team_fault(self, tracks: dict[str, Track]) -> Optional[str]:
        """Why a team's own robots come within the clearance of each other (None when they never
        do). The robots of a team move in step, so the distance between them changes slowly: each
        sample's distance must exceed the clearance by how much it changes to the next samples."""
        for piece in ("pick", "carry"):
            track = tracks[piece]
            if len(track.robots) < 2:
                return None
            cap = self.clearance_m + 0.3
            d = np.empty(len(track.times_s))
            pairs: list[Optional[tuple[str, str]]] = []
            for i in range(len(track.times_s)):
                if i and track.key[i] == track.key[i - 1]:  # held still: as the sample before
                    d[i] = d[i - 1]
                    pairs.append(pairs[-1])
                    continue
                self.queries += 1
                d[i], pair = self.world.team_distance(track, i, cap)
                pairs.append(pair)
            low = np.flatnonzero(d - _to_neighbours(np.abs(np.diff(d)), len(d)) < self.clearance_m)
            if len(low):
                i = int(low[np.argmin(d[low])])
                pair = pairs[i] or track.robots[:2]
                return (f"{pair[0]} and {pair[1]} come within {max(d[i], 0) * 1000:.0f} mm of each other (clearance"
                        f" {self.clearance_m * 1000:g} mm) {track.times_s[i]:.1f} s into its {piece}")
        return None

    def _obstacle_aabbs(self) -> np.ndarray:
        """(k, 2, 3) the AABBs of the mold and the table, m."""
        scene = self.world.scene
        bodies = [b for b in (scene.mold, scene.table) if b is not None]
        return np.array([pybullet.getAABB(b, -1, physicsClientId=self.world.client) for b in bodies])

    def obstacle_fault(self, tracks: dict[str, Track]) -> Optional[str]:
        """Where an option's robots hit the mold, the table or the floor (None when they never do):
        a link other than the gripper tooling in contact with the mold or the table at a sample, or
        able to reach it between two samples (its distances to it at the two add up to less than
        how far it moves from one to the other: the obstacles stand still), or a link's box below
        the floor (the rail and carriage stand on it). The simulation's verdict fails such a run
        with ``collision``."""
        scene = self.world.scene
        for piece in ("pick", "carry"):
            track = tracks[piece]
            links = [(r, link) for r in track.robots for link in scene.robots[r].link_names]
            checked = np.array([link not in scene.robots[r].gripper_links for r, link in links])
            boxes = track.aabb[:, :len(links)]
            step = np.abs(np.diff(boxes, axis=0)).max(axis=(2, 3))  # (n - 1, L): each link's move, m
            reach = _to_neighbours(step, len(boxes)) + 1e-4
            distance = reach.copy()  # a lower bound where no query was needed
            obstacle = np.full(distance.shape, None, object)  # which obstacle a queried link is nearest
            obstacles = np.broadcast_to(self._obstacle_boxes, (len(links), *self._obstacle_boxes.shape))
            for i in range(len(boxes)):
                if i and track.key[i] == track.key[i - 1]:  # held still: as the sample before
                    distance[i], obstacle[i] = np.minimum(distance[i], distance[i - 1]), obstacle[i - 1]
                    continue
                if not (_boxes_meet(boxes[i][:, None], obstacles, reach[i]) & checked).any():  # per link
                    continue
                self.queries += 1
                for k, (d, name) in self.world.obstacle_distances(track, i, reach[i]).items():
                    distance[i, k], obstacle[i, k] = d, name
            grounded = np.array([link not in scene.robots[r].mount_links for r, link in links])
            below = (boxes[:, :, 0, 2] < -PENETRATION_M) & grounded
            hit = ((distance < 0.0) & checked) | below
            for i in np.flatnonzero(((distance[:-1] + distance[1:] < step) & checked).any(axis=1)):
                if not hit[:i + 1].any():
                    found = self._between(track, int(i), distance, step, obstacle)
                    if found is not None:
                        hit[i, found[0]] = True
                        distance[i, found[0]] = found[1]
            if not hit.any():
                continue
            i = int(np.flatnonzero(hit.any(axis=1))[0])
            k = int(np.flatnonzero(hit[i])[0])
            r, link = links[k]
            what = f"{r}'s {scene.robots[r].link_names[link]}"
            when = f"{track.times_s[i]:.1f} s into its {piece}"
            if below[i, k]:
                return f"{what} goes below the floor {when}"
            return f"{what} enters the {obstacle[i, k]} {when}"
        return None

    def _between(self, track: Track, i: int, distance: np.ndarray, step: np.ndarray,
                 obstacle: np.ndarray, depth: int = BISECTIONS) -> Optional[tuple[int, float]]:
        """The link (its index) that meets the mold or the table between samples ``i`` and ``i + 1``
        whose distances (``distance``, (n, L)) do not rule it out, and its distance there (m, < 0;
        the obstacle goes to ``obstacle[i, link]``), or None: the robots' joints interpolated at
        the middle, bisected ``depth`` times where the halves still allow a contact."""
        def split(qa, qb, da, db, moved, level) -> Optional[tuple[int, float]]:
            qm = {r: 0.5 * (qa[r] + qb[r]) for r in track.robots}
            self.queries += 1
            dm, names = np.full_like(da, np.inf), {}
            for k, (d, name) in self.world.obstacle_distances(track, i, 0.5 * moved + 1e-4, qm).items():
                dm[k], names[k] = d, name
            if (dm < 0.0).any():
                k = int(np.argmin(dm))
                obstacle[i, k] = names[k]
                return k, float(dm[k])
            if level == 0:
                return None
            for qx, qy, dx, dy in ((qa, qm, da, dm), (qm, qb, dm, db)):
                if (dx + dy < 0.5 * moved).any():
                    found = split(qx, qy, dx, dy, 0.5 * moved, level - 1)
                    if found is not None:
                        return found
            return None

        qa = {r: track.q[r][i] for r in track.robots}
        qb = {r: track.q[r][i + 1] for r in track.robots}
        return split(qa, qb, distance[i], distance[i + 1], step[i], depth)

    def home_track(self, robot: str) -> Track:
        q = {robot: self.moves.home[robot][None]}
        t = Track((robot,), np.zeros(1), q, np.zeros(1, bool), np.zeros(1, int), None)
        self.world.measure(t)
        return t

    # ------------------------------------------------------------------ pairs

    def _clash_pairs(self, a: Track, b: Track, ia: np.ndarray, jb: np.ndarray, ida: int, idb: int,
                     reach: Optional[tuple[np.ndarray, np.ndarray]] = None, first: bool = False) -> np.ndarray:
        """(N,) whether samples ``ia`` of ``a`` and ``jb`` of ``b`` conflict: closer than the
        clearance plus half of how far each moves to its neighbours, or, with ``reach`` (per
        sample of ``a`` and of ``b``, m), plus the whole of those reaches (a coarse test that
        stands for every sample within them). With ``first``, it stops at the first conflict
        (the pairs after it are left False)."""
        if len(ia) == 0:
            return np.zeros(0, bool)
        if reach is None:
            margin = self.clearance_m + 0.5 * (a.motion[ia] + b.motion[jb])
            level = 0
        else:
            margin = self.clearance_m + reach[0][ia] + reach[1][jb]
            level = 1
        out = np.zeros(len(ia), bool)
        for start in range(0, len(ia), 4096):
            sl = slice(start, start + 4096)
            meet = _boxes_meet(a.aabb[ia[sl]], b.aabb[jb[sl]], margin[sl])
            for k in np.flatnonzero(meet):
                i, j = int(ia[sl][k]), int(jb[sl][k])
                key = (level, ida, int(a.key[i]) if level == 0 else i, idb, int(b.key[j]) if level == 0 else j)
                hit = self._cache.get(key)
                if hit is None:
                    self.queries += 1
                    hit = self.world.near(a, i, b, j, float(margin[sl][k]))
                    self._cache[key] = hit
                out[start + k] = hit
                if hit and first:
                    return out
        return out

    def offsets(self, a: Track, b: Track, ida: int, idb: int) -> list[tuple[float, float]]:
        """Forbidden open intervals of δ = start(b) − start(a), plan units."""
        if not _swept_meet(a, b, self.clearance_m):
            return []
        na, nb, dt = len(a.times_s), len(b.times_s), self.dt
        if self.period_s is not None:
            out = []
            len_a, len_b = a.times_s[-1], b.times_s[-1]
            k_lo = int(np.floor(-len_b / self.period_s)) + 1
            k_hi = int(np.ceil(len_a / self.period_s)) - 1
            for k in range(k_lo, k_hi + 1):
                shift = int(round(k * self.period_s / dt))  # j = i − shift
                ia = np.arange(max(0, shift), min(na, nb + shift))
                if self._clash_pairs(a, b, ia, ia - shift, ida, idb, first=True).any():
                    d = k * self.period_s / self.unit_s
                    period = self.period_s / self.unit_s
                    out.append((d - period, d + period))
            return _merge(out)
        # every offset: first every COARSE-th sample of each with the margin of its whole stretch,
        # then every sample pair within the stretches that came close
        h = COARSE // 2
        ca, cb = np.arange(0, na, COARSE), np.arange(0, nb, COARSE)
        ia, jb = np.meshgrid(ca, cb, indexing="ij")
        ia, jb = ia.ravel(), jb.ravel()
        near = self._clash_pairs(a, b, ia, jb, ida, idb, reach=(_stretch(a.motion, h), _stretch(b.motion, h)))
        if not near.any():
            return []
        pairs = set()
        for i0, j0 in zip(ia[near], jb[near]):
            for i in range(max(0, i0 - h), min(na, i0 + h + 1)):
                for j in range(max(0, j0 - h), min(nb, j0 + h + 1)):
                    pairs.add((i, j))
        fine = np.array(sorted(pairs), int)
        ia, jb = fine[:, 0], fine[:, 1]
        hit = self._clash_pairs(a, b, ia, jb, ida, idb)
        deltas = a.times_s[ia[hit]] - b.times_s[jb[hit]]
        return [((lo - dt) / self.unit_s, (hi + dt) / self.unit_s) for lo, hi in _runs(deltas, dt)]

    def windows(self, moving: Track, still: Track, idm: int, ids: int, first: bool = False) -> list[tuple[float, float]]:
        """Offsets (plan units) from the moving piece's start during which ``still`` (one sample) is
        too close; with ``first``, only the first such moment (whether there is one at all)."""
        if not _swept_meet(moving, still, self.clearance_m):
            return []
        ia = np.arange(len(moving.times_s))
        hit = self._clash_pairs(moving, still, ia, np.zeros(len(ia), int), idm, ids, first=first)
        dt = self.dt
        return [((lo - dt) / self.unit_s, (hi + dt) / self.unit_s) for lo, hi in _runs(moving.times_s[hit], dt)]

    # ------------------------------------------------------------------ the whole instance

    def run(self, progress=None) -> ConflictReport:
        """Every option's tracks; the unsafe options (a motion that cannot be made, a team whose
        robots meet, a pass by a parked robot); then every pair of options of different plies and
        robots: `Clash` of their fixed pieces, `WaitClash` of one's pieces with the other's wait,
        `WaitPair` of their waits. ``progress("robot clearance", done, total)`` over the pairs."""
        started = time.perf_counter()
        entries: list[tuple[str, JobOption, dict[str, Track]]] = []
        unsafe: dict[tuple[str, str], str] = {}
        stretched: dict[tuple[str, str], dict[Kind, float]] = {}
        for job in self.instance.jobs:
            for option in job.options:
                try:
                    slots, tracks = self.tracks(job.name, option)
                except MotionError as error:
                    unsafe[(job.name, option.id)] = f"its motion cannot be made: {error}"
                    continue
                if slots:
                    stretched[(job.name, option.id)] = slots
                    option = option.with_slots(slots)
                fault = self.team_fault(tracks) or self.obstacle_fault(tracks)
                if fault is not None:
                    unsafe[(job.name, option.id)] = fault
                else:
                    entries.append((job.name, option, tracks))
        ids: dict[int, int] = {}

        def tid(track: Track) -> int:
            return ids.setdefault(id(track), len(ids))

        homes = {r: self.home_track(r) for r in self.instance.robots}
        for job, option, tracks in entries:
            for robot, home in homes.items():
                if robot in option.robots:
                    continue
                for piece in ("pick", "carry", "wait"):
                    hit = self.windows(tracks[piece], home, tid(tracks[piece]), tid(home), first=True)
                    if hit:
                        when = f" {hit[0][0] * self.unit_s + self.dt:.1f} s into its {piece}" if piece != "wait" else \
                            " while it waits with the ply"
                        unsafe[(job, option.id)] = (f"{'+'.join(option.robots)} comes within "
                                                    f"{self.clearance_m * 1000:g} mm of {robot} parked at the table{when}")
                        break
                if (job, option.id) in unsafe:
                    break
        # the options the plan leaves out as long as an earlier one of the same robots is safe (a
        # team's later layouts, the spares: `spare_layouts`) meet nothing it plans: not measured
        left_out = spare_layouts(self.instance, unsafe)
        entries = [e for e in entries if (e[0], e[1].id) not in unsafe and (e[0], e[1].id) not in left_out]
        clashes, wait_clashes, wait_pairs = [], [], []
        pairs = 0
        total = len(entries) * (len(entries) - 1) // 2
        for x in range(len(entries)):
            ja, oa, ta = entries[x]
            for y in range(x + 1, len(entries)):
                jb, ob, tb = entries[y]
                if ja == jb or set(oa.robots) & set(ob.robots):
                    continue
                pairs += 1
                for pa, pb in (("pick", "carry"), ("carry", "pick"), ("carry", "carry")):
                    forbidden = self.offsets(ta[pa], tb[pb], tid(ta[pa]), tid(tb[pb]))
                    if forbidden:
                        clashes.append(Clash(ja, oa.id, pa, jb, ob.id, pb, tuple(forbidden)))
                for (jm, om, tm), (js, os_, ts) in (((ja, oa, ta), (jb, ob, tb)), ((jb, ob, tb), (ja, oa, ta))):
                    for piece in PIECES:
                        windows = self.windows(tm[piece], ts["wait"], tid(tm[piece]), tid(ts["wait"]))
                        if windows:
                            wait_clashes.append(WaitClash(jm, om.id, piece, js, os_.id, tuple(windows)))
                if self.windows(ta["wait"], tb["wait"], tid(ta["wait"]), tid(tb["wait"]), first=True):
                    wait_pairs.append(WaitPair(ja, oa.id, jb, ob.id))
            if progress is not None:
                progress("robot clearance", min(total, (x + 1) * len(entries) - (x + 1) * (x + 2) // 2), total)
        conflicts = Conflicts(self.clearance_m * 1000.0, tuple(clashes), tuple(wait_clashes), tuple(wait_pairs))
        return ConflictReport(conflicts, unsafe, time.perf_counter() - started, pairs, self.queries, stretched)


def _to_neighbours(steps: np.ndarray, count: int) -> np.ndarray:
    """(count, …) the larger of each sample's two steps (``steps``, (count − 1, …)) to its neighbours."""
    out = np.zeros((count, *np.shape(steps)[1:]))
    if count > 1:
        out[:-1] = steps
        out[1:] = np.maximum(out[1:], steps)
    return out


COARSE = 4
"""In a plan in seconds every offset is measured, first on every COARSE-th sample (see `ConflictTimer.offsets`)."""


def _stretch(motion: np.ndarray, h: int) -> np.ndarray:
    """(m,) the margin of a sample that stands for those within ``h`` either side: how far its
    links may move to them (``h`` times the largest step there, `ClearanceWorld.measure`) plus
    the half step a fine test adds, so that a coarse pair found clear has no fine pair that
    conflicts."""
    padded = np.concatenate([np.full(h, motion[0]), motion, np.full(h, motion[-1])])
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * h + 1)
    return (h + 0.5) * windows.max(axis=1)


def _swept_meet(a: Track, b: Track, clearance_m: float) -> bool:
    margin = clearance_m + 0.5 * (a.motion.max() + b.motion.max())
    return bool(_boxes_meet(a.swept[None], b.swept[None], np.array([margin]))[0])


def _merge(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[list[float]] = []
    for lo, hi in sorted(intervals):
        if out and lo <= out[-1][1]:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return [(a, b) for a, b in out]


def measure_conflicts(instance: Instance, assignment: AssignmentArtifact, plies: PliesArtifact, cell: Cell,
                      mold: Mold, *, unit_s: float, period_s: Optional[float], clearance_mm: float,
                      progress=None) -> ConflictReport:
    """The conflicts of ``instance``'s options (see `ConflictTimer`)."""
    timer = ConflictTimer(cell, assignment, plies, mold, instance, unit_s, period_s=period_s,
                          clearance_mm=clearance_mm)
    try:
        return timer.run(progress)
    finally:
        timer.close()
