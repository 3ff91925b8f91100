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
from typing import Callable, Optional

import numpy as np

from pipeline.artifacts import AssignmentArtifact, PlacementError, PliesArtifact, PlyOutcome, TablePlacement
from pipeline.cell.model import Cell
from pipeline.cell.mold import Mold
from pipeline.geometry.pose import apply, pose_m_from_mm
from pipeline.geometry.surface import Surface
from pipeline.physics import laid
from pipeline.physics.choreography import Event
from pipeline.physics.colliders import LaidStack
from pipeline.physics.fabric import Cloth, FabricMaterial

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

TcpPoses = Callable[[str, float], np.ndarray]
"""``X_CT(robot, t_s)``: the pose (4, 4), metres, of a robot's TCP at a process time."""


@dataclass
class PlyState:
    """One ply's cloth through its life: on the table, held, settling, laid (frozen)."""

    name: str
    index: int
    cloth: Cloth
    material: FabricMaterial
    grips: dict[str, tuple]  # robot → (Grip of the chosen option, GripperSpec)
    goal_C_m: np.ndarray  # (p, 3) where each particle belongs in the form, cell frame, m
    form_C_m: Surface  # the tool surface, cell frame, m
    nodes_2d_mm: np.ndarray  # (n, 2) the ply's Mesh_2D nodes, flat frame F
    X_PC_mm: np.ndarray  # (4, 4) the cell in the part frame, mm (settled nodes are reported in P)
    nodes_3d_P_mm: np.ndarray  # (n, 3) the ply's Mesh_3D nodes, part frame
    direction_deg: float
    lost_mm: float  # the cell's tolerance beyond which a ply has left the form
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

    def grasp(self, robot: str, X_CT: np.ndarray, release: Optional[Event], stack: LaidStack) -> None:
        """``robot``'s gripper (TCP at ``X_CT``) pins the particles under its footprint. ``release``:
        the event in which it will let go (its drop descent is when the grippers press the ply on;
        a deformable gripper bends its pins onto the form then)."""
        grip, gripper = self.grips[robot]
        axis = grip.grip_axis_2d or [1.0, 0.0]
        idx = self.cloth.grasp(robot, X_CT, grip.grip_point_2d, axis, gripper.length_mm, gripper.width_mm)
        self.pins_T[robot] = (self.cloth.x[idx] - X_CT[:3, 3]) @ X_CT[:3, :3]
        self.held_by.add(robot)
        self.phase = "held"
        if release is not None:
            self.pressing_from = min(self.pressing_from, release.time_s - release.descend_s)
        if release is not None and gripper.deformable:
            goal, _ = stack.project(self.goal_C_m[idx], self.material.thickness_m)
            self.conform[robot] = (release.time_s - release.descend_s, release.time_s, goal)

    def release(self, robot: str, time_s: float) -> None:
        """``robot`` lets go; once nobody holds the ply it settles."""
        if robot not in self.held_by:
            return
        self.cloth.release(robot)
        self.held_by.discard(robot)
        if not self.held_by:
            self.phase = "settling"
            self.released_at = time_s
            self.x_released = self.cloth.x.copy()

    def drive(self, t_s: float, X_CT: TcpPoses) -> None:
        """Move the pins to where the grippers are at ``t_s``: rigidly with the TCP, or for a
        deformable gripper during the drop descent, blended from the rigid bar to the bar bent
        onto the form, reaching it as the TCP arrives."""
        for robot in self.held_by:
            X_CT_now = X_CT(robot, t_s)
            conform = self.conform.get(robot)
            if conform is None or t_s <= conform[0]:
                self.cloth.drive(robot, X_CT_now)
                continue
            t0, t1, goal = conform
            s = min(1.0, (t_s - t0) / max(t1 - t0, 1e-9))
            rigid = apply(X_CT_now, self.pins_T[robot])
            rigid_end = apply(X_CT(robot, t1), self.pins_T[robot])
            self.cloth.drive_points(robot, rigid + s * (goal - rigid_end))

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
        share = max((loads[k] / self.grips[k][1].holding_force_N for k in loads), default=0.0)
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
        holding = {r: self.grips[r][1].holding_force_N for r in self.held_by}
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
        fibre_mean, fibre_max = laid.fibre_deviation_deg(cloth.uv_mm, cloth.triangles, self.goal_C_m, cloth.x,
                                                         self.direction_deg, self.form_C_m)
        return PlyOutcome(
            name=self.name,
            max_sag_mm=round(self.max_sag_mm, 2),
            max_strain=round(self.max_strain, 6),
            breakaway=self.broke_away,
            placement_error_mm=PlacementError(mean=round(float(error.mean()), 2), max=round(float(error.max()), 2)),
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


def make_ply_state(plies: PliesArtifact, assignment: AssignmentArtifact, cell: Cell, name: str,
                   mold: Mold, table_top_m: float, option_id: Optional[str]) -> PlyState:
    """The cloth of ply ``name`` laid flat on the table (its `TablePlacement`; without one, at the
    table's spot), with its goal in the form: ``Mesh_3D`` placed by the mold's ``X_CP``."""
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
        grips = {g.robot: (g, cell.gripper(g.gripper)) for g in option.grips}
    return PlyState(name, ply.index, cloth, material, grips, cloth.interpolate(goal_C_m),
                    form_C_m=mold.surface_C.scaled(0.001), nodes_2d_mm=np.asarray(ply.mesh.nodes_2d, float),
                    X_PC_mm=np.linalg.inv(X_CP_mm), nodes_3d_P_mm=np.asarray(ply.mesh.nodes_3d, float),
                    direction_deg=ply.direction_deg, lost_mm=cell.spec.tolerances.lost_mm)
