"""One ply's cloth through the process: laid on the table, grasped, carried, pressed on, settled, laid.

Owns `PlyState` (a `pipeline.physics.fabric.Cloth` with its grips, phase and running peaks) and
`make_ply_state` (the cloth laid flat where the assignment's `TablePlacement` puts it, with its
goal: ``Mesh_3D`` mapped into the cell by the mold's X_CP). The process clock
(`pipeline.physics.simulator`) calls `grasp`, `release`, `drive`, `measure` and `settled` on it
and freezes a settled ply into the `LaidStack`; `outcome` hands the figures on as the artifact's
`PlyOutcome` (mm). Positions are metres in the cell frame C (the fabric's W).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Callable, NamedTuple, Optional

import numpy as np
import shapely
from scipy.spatial.transform import Rotation

from pipeline.artifacts import AssignmentArtifact, Grip, PlacementError, PliesArtifact, PlyOutcome, TablePlacement
from pipeline.cell.model import Cell, GripperSpec
from pipeline.cell.mold import Mold
from pipeline.geometry.pose import apply, pose_m_from_mm
from pipeline.geometry.surface import Surface
from pipeline.physics import laid
from pipeline.physics.choreography import Event
from pipeline.physics.colliders import LaidStack
from pipeline.physics.fabric import Cloth, FabricMaterial, under_footprint

RESOLUTION_MM = 60.0
"""Cloth particle spacing (D1's recommendation: bench/bench_fabric.py)."""
SETTLE_MIN_S, SETTLE_MAX_S = 1.0, 4.0
"""After its last release a ply settles at least/at most this long before it is frozen into the stack."""
SETTLE_SPEED_M_S = 0.005
"""…and it is frozen early once no particle moves faster than this."""
HELD_S = 0.05
"""Strain and gripper loads count as held for this long (their least over the last HELD_S): a
tear-away is a pull the grip cannot hold, not the one frame in which the particle model snaps
where a flap meets the form (measured on issue 12's corpus: 6.2 % for 16 ms, 0.1 % on either
side). The coarse rehearsal counts them alike (`pipeline.physics.grasps._sustained`)."""


def second_bar_footprint(main_centre, axis, main_width_mm: float, second: tuple, resolution_mm: float) -> tuple:
    """The footprint (centre (2,), length mm, width mm; flat) whose particles a robot's second bar
    (``second``: its own footprint) carries: its own, widened across the strip of fabric between it
    and its robot's bar (centre ``main_centre``, ``main_width_mm`` wide, both along ``axis``) where
    that strip is narrower than the cloth's particle spacing ``resolution_mm``. The cloth has at most
    one row of particles in so narrow a strip, held by a bar on either side, and no room to bend it:
    where a team's bars roll to their drop roll while the second bar keeps to the line between them
    (`on_the_line`), that row was stretched to 3 % on one edge over a carry and tore a heavy NCF
    away (s10027's Ply.1 on a convex tool: 30 mm between the bars, 60 mm particles), where the
    fabric, whose bending length is longer than the strip, would bridge it. Carried by the second
    bar, the strip turns at its bar's edge, where the edges across the turn join pins on both sides
    and shorten rather than stretch (0.28 % over the same carry)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    n = np.array([-a[1], a[0]])
    centre, length, width = np.asarray(second[0], float), float(second[1]), float(second[2])
    d = float((centre - np.asarray(main_centre, float)) @ n)
    gap = abs(d) - 0.5 * (main_width_mm + width) - 1e-3    # the bar's own edge particles stay with it
    if gap <= 0.0 or gap >= resolution_mm:
        return tuple(second)
    return tuple(centre - np.sign(d) * 0.5 * gap * n), length, width + gap


def on_the_line(held: np.ndarray, main: np.ndarray, other: np.ndarray, R_main: np.ndarray, R_other: np.ndarray,
                flat: list[np.ndarray], axis_2d, widths_mm: list[float]) -> np.ndarray:
    """A team's second bar's pins ``held`` (k, 3) m moved onto the straight line between the inner
    edges of its robot's bar (pins' centre ``main`` (3,), TCP rotation ``R_main``) and the other
    robot's (``other``, ``R_other``), each edge half its width from the centre along its TCP's y (its
    tilt), the second bar's width along the line, as far along it as the flat ply has it, the slack
    of the two hammocks beside it shared in proportion to their flat lengths; along its own axis (the
    TCP's x) as carried. ``flat``: the flat centres (2,) mm of the robot's bar's pins, the second
    bar's and the other bar's; ``axis_2d``: the bars' flat axis; ``widths_mm``: the three bars' widths
    (the second bar's as it holds the cloth, `second_bar_footprint`). The gaps between the edges are
    taken from the pins' centres, and may come out below 0 (the pins of a bar and of a second bar
    beside it lie closer than half their widths): the line keeps the pins as far apart as they lay,
    where a gap clipped at 0 pushed them apart (25 % strain on a heavy NCF rolled 16°).
    (`pipeline.physics.plies.PlyState._second_bar_targets`; the rehearsal carries it so too.)"""
    axis = np.asarray(axis_2d, float)
    across = np.array([-axis[1], axis[0]]) / np.linalg.norm(axis)
    position = [float(np.asarray(f, float) @ across) for f in flat]
    sign = 1.0 if position[2] >= position[0] else -1.0
    half = [0.5 * w for w in widths_mm]
    # the flat gaps between the bars' edges, from their pins' centres (a gap under a particle spacing
    # can come out below 0: the pins lie closer than their footprints; the line keeps them as they lay)
    gaps = [(sign * (position[1] - position[0]) - half[0] - half[1]) / 1000.0,
            (sign * (position[2] - position[1]) - half[1] - half[2]) / 1000.0]
    shares = [max(g, 0.0) for g in gaps]
    bar = R_main[:, 0]
    across_bar = np.eye(3) - np.outer(bar, bar)     # the plane across the bar: where the hammocks hang
    towards = other - main
    edges = []
    for centre, R, half_mm, direction in ((main, R_main, half[0], towards), (other, R_other, half[2], -towards)):
        y = R[:, 1] - (R[:, 1] @ R[:, 0]) * R[:, 0]
        y = y if y @ direction >= 0 else -y
        edges.append(across_bar @ (centre - main + half_mm / 1000.0 * y / max(float(np.linalg.norm(y)), 1e-12)))
    line = edges[1] - edges[0]
    length = float(np.linalg.norm(line))
    w = line / max(length, 1e-12)
    slack = sum(gaps) + 2.0 * half[1] / 1000.0 - length
    first = gaps[0] - slack * shares[0] / max(sum(shares), 1e-12)
    now = held.mean(axis=0)
    centre = main + edges[0] + (first + half[1] / 1000.0) * w + ((now - main) @ bar) * bar
    # its width along the line: turned about its own axis (the TCP's x) from the TCP's y
    y = R_main[:, 1]
    angle = float(np.arctan2(np.cross(y, w) @ bar, y @ w))
    if abs(angle) > 0.5 * np.pi:                  # the bar is symmetric across its width
        angle -= np.sign(angle) * np.pi
    return (held - now) @ Rotation.from_rotvec(angle * bar).as_matrix().T + centre


class Held(NamedTuple):
    """How a robot holds a ply: its `Grip` in the chosen option, the gripper, the second bar's
    gripper (None without one) and what the two hold together (`Cell.holding_force_N`)."""

    grip: Grip
    gripper: GripperSpec
    second: Optional[GripperSpec]
    holding_N: float


TcpPoses = Callable[[str, float], np.ndarray]
"""``X_CT(robot, t_s)``: the pose (4, 4), metres, of a robot's TCP at a process time."""


@dataclass
class PlyState:
    """One ply's cloth through its life: on the table, held, settling, laid (frozen)."""

    name: str
    index: int
    cloth: Cloth
    material: FabricMaterial
    grips: dict[str, Held]  # robot → how it holds the ply in the chosen option
    goal_C_m: np.ndarray  # (p, 3) where each particle belongs in the form, cell frame, m
    form_C_m: Surface  # the tool surface, cell frame, m
    nodes_2d_mm: np.ndarray  # (n, 2) the ply's Mesh_2D nodes, flat frame F
    X_PC_mm: np.ndarray  # (4, 4) the cell in the part frame, mm (settled nodes are reported in P)
    nodes_3d_P_mm: np.ndarray  # (n, 3) the ply's Mesh_3D nodes, part frame
    direction_deg: float
    lost_mm: float  # the cell's tolerance beyond which a ply has left the form
    stack_below_mm: np.ndarray = None  # (n,) the laminate laid before it under each Mesh_3D node (`laid.stack_below_mm`)
    x_released: Optional[np.ndarray] = None  # (p, 3) the cloth at its last release, m
    phase: str = "table"  # table → held → settling → laid
    released_at: Optional[float] = None
    held_by: set[str] = field(default_factory=set)
    max_sag_mm: float = 0.0
    max_strain: float = 0.0
    max_load_N: float = 0.0
    broke_away: bool = False
    recent: deque = field(default_factory=deque)  # (t_s, strain, heaviest load N, its share of its grip's hold)
    pins_T: dict[str, np.ndarray] = field(default_factory=dict)  # robot → its pinned particles in its TCP frame T
    pressing_from: float = np.inf  # when the drop descent starts: from then the grippers press the ply on
    conform: dict[str, tuple] = field(default_factory=dict)  # robot → (t0, t1, goal of its pins)
    second_pins: dict[str, np.ndarray] = field(default_factory=dict)  # robot → which of its pins its second bar holds
    second_goals: dict[str, np.ndarray] = field(default_factory=dict)  # robot → their places on the form (k, 3) m
    _second_shift: dict[str, np.ndarray] = field(default_factory=dict)  # robot → `second_bar_shift`
    _second_width_mm: dict[str, float] = field(default_factory=dict)  # robot → its `second_bar_footprint`'s width
    _drop_pose: dict[str, np.ndarray] = field(default_factory=dict)  # robot → its TCP (4, 4) at the release

    def grasp(self, robot: str, X_CT: np.ndarray, release: Optional[Event], stack: LaidStack) -> None:
        """``robot``'s gripper (TCP at ``X_CT``) pins the particles under its footprint, and under its
        second bar's (`_second_bar_targets`). ``release``: the event in which it will let go (its drop
        descent is when the grippers press the ply on; a deformable gripper bends its pins onto the
        form then)."""
        grip, gripper, second, _ = self.grips[robot]
        axis = grip.grip_axis_2d or [1.0, 0.0]
        more = () if second is None else [second_bar_footprint(
            grip.grip_point_2d, axis, gripper.width_mm, (grip.second_bar.grip_point_2d, second.length_mm,
                                                         second.width_mm), self.cloth.resolution_mm)]
        idx = self.cloth.grasp(robot, X_CT, grip.grip_point_2d, axis, gripper.length_mm, gripper.width_mm, more)
        self.pins_T[robot] = (self.cloth.x[idx] - X_CT[:3, 3]) @ X_CT[:3, :3]
        self.held_by.add(robot)
        self.phase = "held"
        if release is not None:
            self.pressing_from = min(self.pressing_from, release.time_s - release.descend_s)
        if release is not None and gripper.deformable:
            goal, _ = stack.project(self.goal_C_m[idx], self.material.thickness_m)
            self.conform[robot] = (release.time_s - release.descend_s, release.time_s, goal)
        if second is not None:
            centre, length, width = more[0]
            on_second = under_footprint(self.cloth.uv_mm[idx], centre, axis, length, width)
            self.second_pins[robot] = on_second
            self._second_width_mm[robot] = width
            if release is not None:
                self.second_goals[robot], _ = stack.project(self.goal_C_m[idx[on_second]], self.material.thickness_m)

    def second_bar_shift(self, robot: str) -> Optional[np.ndarray]:
        """How far (3,) m, in ``robot``'s TCP frame, its second bar has moved on its stroke and swivel
        from where the slide gripped the flat ply, as last driven (`drive`); None without one."""
        return self._second_shift.get(robot)

    def _second_bar_targets(self, robot: str, rigid: np.ndarray, targets: dict[str, np.ndarray],
                            X_CT: dict[str, np.ndarray], pressing: float) -> np.ndarray:
        """Where ``robot``'s second bar holds its pins (in ``rigid``, its pins carried rigidly by its
        TCP ``X_CT[robot]``: changed in place). In a team it keeps the fabric between the two robots'
        bars straight, as the hammocks on either side of it need: it lies on the line from its
        robot's bar's inner edge to the other robot's (``targets``; each edge where its TCP's tilt
        puts it), its width along that line, the slack of the team's carry spacing shared by the two
        hammocks in proportion to their flat lengths. Held rigidly beside its TCP as that tilts for
        the form, it would swing off the line and pull the fabric apart (3 % strain on a concave tool
        of R 2.2 m, 0.55 m from its bar; on a convex one of R 1.3 m, 0.3 m from it). During the drop
        descent (``pressing`` from 0 to 1) it goes from there onto its place on the form, in its TCP's frame
        (its place relative to the TCP at the drop pose), as the first bar bends onto it. One robot's
        second bar (no other robot) is carried rigidly: its two bars are one rigid tool."""
        on_second = self.second_pins[robot]
        others = [r for r in targets if r != robot]
        held = rigid[on_second]
        if others:
            held = self._on_the_line(robot, others[0], held, rigid[~on_second].mean(axis=0),
                                     targets[others[0]].mean(axis=0), X_CT)
        if pressing > 0.0:   # in the TCP's frame, from where it holds itself to its place at the drop pose
            X, X_end = X_CT[robot], self._drop_pose[robot]
            now_T = (held - X[:3, 3]) @ X[:3, :3]
            goal_T = (self.second_goals[robot] - X_end[:3, 3]) @ X_end[:3, :3]
            held = apply(X, now_T + pressing * (goal_T - now_T))
        self._second_shift[robot] = (held - rigid[on_second]).mean(axis=0) @ X_CT[robot][:3, :3]
        rigid[on_second] = held
        return rigid

    def _on_the_line(self, robot: str, partner: str, held: np.ndarray, main: np.ndarray, other: np.ndarray,
                     X_CT: dict[str, np.ndarray]) -> np.ndarray:
        """``robot``'s second bar's pins ``held`` (k, 3) moved onto the line between the inner edges of
        its robot's bar (centre ``main``) and ``partner``'s (centre ``other``); see `_second_bar_targets`."""
        grips, uv = self.cloth.grips, self.cloth.uv_mm
        on_second = self.second_pins[robot]
        flat = [uv[grips[robot][~on_second]].mean(axis=0), uv[grips[robot][on_second]].mean(axis=0),
                uv[grips[partner]].mean(axis=0)]
        widths = [self.grips[robot].gripper.width_mm, self._second_width_mm[robot],
                  self.grips[partner].gripper.width_mm]
        return on_the_line(held, main, other, X_CT[robot][:3, :3], X_CT[partner][:3, :3], flat,
                           self.grips[robot].grip.grip_axis_2d or (1.0, 0.0), widths)

    def release(self, robot: str, time_s: float) -> None:
        """``robot`` lets go; once nobody holds the ply it settles."""
        if robot not in self.held_by:
            return
        self.cloth.release(robot)
        self.held_by.discard(robot)
        self.second_pins.pop(robot, None)
        self._second_shift.pop(robot, None)
        self._second_width_mm.pop(robot, None)
        if not self.held_by:   # free, its flaps keep off the layer they lie on (no pins for it to fight)
            self.cloth.contact_itself(True)
            self.phase = "settling"
            self.released_at = time_s
            self.x_released = self.cloth.x.copy()

    def drive(self, t_s: float, X_CT: TcpPoses) -> None:
        """Move the pins to where the grippers are at ``t_s``: rigidly with the TCP, or for a
        deformable gripper during the drop descent, blended from the rigid bar to the bar bent onto
        the form, reaching it as the TCP arrives; a second bar where it holds itself
        (`_second_bar_targets`)."""
        targets, poses, pressing = {}, {}, {}
        for robot in self.held_by:
            X_CT_now = poses[robot] = X_CT(robot, t_s)
            conform = self.conform.get(robot)
            if (conform is None or t_s <= conform[0]) and not self.second_pins:
                self.cloth.drive(robot, X_CT_now)
                continue
            rigid = apply(X_CT_now, self.pins_T[robot])
            pressing[robot] = 0.0
            if conform is None or t_s <= conform[0]:
                targets[robot] = rigid
                continue
            t0, t1, goal = conform
            s = pressing[robot] = min(1.0, (t_s - t0) / max(t1 - t0, 1e-9))
            X_end = self._drop_pose[robot] = X_CT(robot, t1)
            rigid_end = apply(X_end, self.pins_T[robot])
            targets[robot] = rigid + s * (goal - rigid_end)
        for robot in [r for r in targets if r in self.second_pins]:
            on_second = self.second_pins[robot]
            targets[robot][on_second] = apply(poses[robot], self.pins_T[robot][on_second])   # as carried
            targets[robot] = self._second_bar_targets(robot, targets[robot], targets, poses, pressing[robot])
        for robot, points in targets.items():
            self.cloth.drive_points(robot, points)

    def measure(self, t_s: float) -> None:
        """Strain while held; sag and gripper loads during the transport, i.e. until the drop descent
        begins: from then the ply lies into the form below the grippers (no sag) and the grippers press
        it on (a push, no pull on the grip). Strain and loads as held for `HELD_S`; the ply tears away
        when either is beyond its limit (the material's ``max_strain``, a grip's ``holding_force_N``),
        off the grippers that pulled it apart (`tear_off`)."""
        if self.phase != "held":
            return
        cloth = self.cloth
        transport = t_s < self.pressing_from
        if transport:
            self.max_sag_mm = max(self.max_sag_mm, cloth.sag_mm())
        loads = cloth.gripper_loads_N() if transport else {}
        heaviest = max(loads.values(), default=0.0)
        share = max((loads[k] / self.grips[k].holding_N for k in loads), default=0.0)
        self.recent.append((t_s, cloth.max_strain(), heaviest, share))
        while len(self.recent) > 1 and t_s - self.recent[1][0] >= HELD_S - 1e-9:
            self.recent.popleft()
        if t_s - self.recent[0][0] < HELD_S - 1e-9:
            return                       # not yet held for HELD_S
        strain, load, share = (min(column) for column in list(zip(*self.recent))[1:])
        self.max_strain = max(self.max_strain, strain)
        self.max_load_N = max(self.max_load_N, load)
        if strain > self.material.max_strain or share > 1.0:
            self.broke_away = True
            self.tear_off(t_s, loads)

    def tear_off(self, t_s: float, loads: dict[str, float]) -> None:
        """The torn fabric leaves the grippers that pulled it apart: every gripper whose load is
        beyond its holding force lets go of it, or, where the stretch tore it, every gripper but
        the least loaded (a single gripper's ply stays on it, a team's hangs from one bar). The
        robots then carry on with what they still hold; a ply nobody holds settles where it falls."""
        holding = {r: self.grips[r].holding_N for r in self.held_by}
        over = {r for r in self.held_by if loads.get(r, 0.0) > holding[r]}
        if not over and len(self.held_by) > 1:
            keep = min(sorted(self.held_by), key=lambda r: loads.get(r, 0.0) / holding[r])
            over = self.held_by - {keep}
        for robot in sorted(over):
            self.release(robot, t_s)

    def settled(self, t_s: float) -> bool:
        """A settling ply is done at ``t_s``: `SETTLE_MAX_S` after its release, or from
        `SETTLE_MIN_S` on once no particle moves faster than `SETTLE_SPEED_M_S`."""
        if self.phase != "settling":
            return False
        since = t_s - self.released_at
        speed = float(np.max(np.linalg.norm(self.cloth.v, axis=1)))
        return since >= SETTLE_MAX_S or (since >= SETTLE_MIN_S and speed < SETTLE_SPEED_M_S)

    def outcome(self) -> PlyOutcome:
        """The ply's figures where it lies now: the placement error of its ``Mesh_3D`` nodes (the
        contract's ``settled_nodes_3d``, part frame), folds, fibre deviation, the largest wrinkle,
        slide, lost."""
        cloth = self.cloth
        settled_C_m = laid.nodes_at(cloth.uv_mm, cloth.triangles, cloth.x, self.nodes_2d_mm)
        settled_P_mm = apply(self.X_PC_mm, 1000.0 * settled_C_m)
        goal_C_m = apply(np.linalg.inv(self.X_PC_mm), self.nodes_3d_P_mm) / 1000.0
        error = np.linalg.norm(settled_P_mm - self.nodes_3d_P_mm, axis=1)
        # where each node belongs on the plies under it: raised by them and half its own thickness
        normals_P = self.form_C_m.normals(goal_C_m) @ self.X_PC_mm[:3, :3].T
        below = np.zeros(len(self.nodes_3d_P_mm)) if self.stack_below_mm is None else self.stack_below_mm
        rise = below + 500.0 * self.material.thickness_m
        on_stack = np.linalg.norm(settled_P_mm - (self.nodes_3d_P_mm + rise[:, None] * normals_P), axis=1)
        fibre_mean, fibre_max = laid.fibre_deviation_deg(cloth.uv_mm, cloth.triangles, self.goal_C_m, cloth.x,
                                                         self.direction_deg, self.form_C_m)
        return PlyOutcome(
            name=self.name,
            max_sag_mm=round(self.max_sag_mm, 2),
            max_strain=round(self.max_strain, 6),
            breakaway=self.broke_away,
            placement_error_mm=PlacementError(mean=round(float(error.mean()), 2), max=round(float(error.max()), 2)),
            placement_error_on_stack_mm=PlacementError(mean=round(float(on_stack.mean()), 2),
                                                       max=round(float(on_stack.max()), 2)),
            stack_below_mm=np.round(below, 3).tolist(),
            max_gripper_load_N=round(self.max_load_N, 2),
            particles=cloth.n_particles,
            fibre_deviation_deg=PlacementError(mean=round(fibre_mean, 2), max=round(fibre_max, 2)),
            slide_mm=None if self.x_released is None else round(laid.slide_mm(self.x_released, cloth.x,
                                                                              self.form_C_m), 2),
            lost=laid.left_form(cloth.x, self.form_C_m, self.lost_mm),
            folded_triangles=laid.folds(cloth.uv_mm, cloth.triangles, self.goal_C_m, cloth.x),
            wrinkle_mm=round(laid.wrinkle_mm(settled_C_m, goal_C_m, self.form_C_m), 2),
            settled_nodes_3d=np.round(settled_P_mm, 3).tolist(),
        )


def outline_on_form(ply, mold: Mold) -> shapely.Polygon:
    """The ply's ``Contour_3D`` on the placed mold, in its developable coordinates (mm)."""
    return shapely.Polygon(mold.surface_C.st(apply(mold.X_CP, np.asarray(ply.contour_3d, float)))).buffer(0)


def make_ply_state(plies: PliesArtifact, assignment: AssignmentArtifact, cell: Cell, name: str,
                   mold: Mold, table_top_m: float, option_id: Optional[str], below=()) -> PlyState:
    """The cloth of ply ``name`` laid flat on the table (its `TablePlacement`; without one, at the
    table's spot), with its goal in the form: ``Mesh_3D`` placed by the mold's ``X_CP``; ``below``:
    the plies laid before it (each `outline_on_form` and thickness, mm: `laid.stack_below_mm`)."""
    X_CP_mm = mold.X_CP
    ply = plies.ply(name)
    material = FabricMaterial.from_props(plies.material(ply.material))
    cloth = Cloth(np.asarray(ply.mesh.nodes_2d, float), np.asarray(ply.mesh.triangles), material, RESOLUTION_MM)
    table = cell.spec.table
    placement = assignment.ply(name).table or TablePlacement(offset=[*table.spot, table.top_z], angle_deg=0.0)
    X_CF_mm = placement.X_CF_mm()
    X_CF = pose_m_from_mm(X_CF_mm[:3, 3], X_CF_mm[:3, :3])
    p_CF = X_CF[:3, 3].copy()
    p_CF[2] = max(p_CF[2], table_top_m) + 0.5 * material.thickness_m   # the mid-surface on the table top
    cloth.lay_flat(X_CF[:3, :3], p_CF)
    goal_C_m = apply(X_CP_mm, np.asarray(ply.mesh.nodes_3d, float)) / 1000.0
    grips = {}
    if option_id is not None:
        option = assignment.ply(name).option(option_id)
        grips = {g.robot: Held(g, cell.gripper(g.gripper), None if g.second_bar is None else
                               cell.gripper(g.second_bar.gripper), cell.holding_force_N(g)) for g in option.grips}
    return PlyState(name, ply.index, cloth, material, grips, cloth.interpolate(goal_C_m),
                    form_C_m=mold.surface_C.scaled(0.001), nodes_2d_mm=np.asarray(ply.mesh.nodes_2d, float),
                    X_PC_mm=np.linalg.inv(X_CP_mm), nodes_3d_P_mm=np.asarray(ply.mesh.nodes_3d, float),
                    direction_deg=ply.direction_deg, lost_mm=cell.spec.tolerances.lost_mm,
                    stack_below_mm=laid.stack_below_mm(mold.surface_C.st(goal_C_m * 1000.0), below))
