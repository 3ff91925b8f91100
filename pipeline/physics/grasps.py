"""A grip layout rehearsed on a coarse cloth: pick, hang, lay down, settle, in about a tenth of a second.

The assignment (`pipeline.cell.assign`) compares the grip layouts it could give a ply by how a
simplified model of the ply fares under each (the idea of goal-conditioned model simplification:
a coarse mass-spring model to choose grasps fast, the full model as the check, paper 000 of
``shared/papers``). The model is the project's own particle cloth (`pipeline.physics.fabric`) on a
coarse mesh with coarse substeps (`COARSE`); the motion is the process reduced to
its mechanics, without robots:

1. the flat ply on the table (its `TablePlacement`), the bars' footprints pinned;
2. lift straight up until nothing of it can touch the table (its farthest material from a bar,
   `pipeline.cell.motion.hang_m`, plus `LIFT_CLEARANCE_M`, as the carry height of the robots),
   a team closing to its carry spacing on the way; hang `HANG_S`
   (sag, strain and each bar's load measured, as the simulation measures them in transport);
3. the hanging ply moved rigidly (the best fit of the pinned particles onto where the bars carry
   them) to `APPROACH_M` plus its sag above its place, along the form's mean normal under the
   bars (so nothing of it is in the form yet), and left to swing in `SWING_S`; each bar holds its
   pins straight, as on the table, turned with its TCP from the pick rotation to the rotation the
   robots carry it at above the drop (a team's bars at the angle they picked at, each at its drop
   roll, `pipeline.cell.motion.bars_as_carried`; its carry spacing between the bars' inner edges,
   `pipeline.cell.motion.at_carry_spacing`); a team's second bar on the line between the two bars,
   as the simulation holds it, with the strip beside its bar where that is narrower than this
   cloth's particle spacing (`pipeline.physics.plies.second_bar_footprint`);
4. lowered at `LOWER_M_S` to `APPROACH_M` above where the drop begins (the carry coming down to
   the drop approach pose), then in `DESCENT_S` one bar straight onto its place (a deformable bar
   bending onto the form on the way, as in the simulation) and so a team, or, in a cell with
   ``laydown`` on, a team down to where its ply first touches the form and in `LAYDOWN_S` each
   bar outward along it to its place (its lay-down, `pipeline.cell.laydown`, as the robots do);
   pressed, released; the ply settles `SETTLE_S` on the mold's surface (no plies below) with its
   friction and tack;
5. the predicted placement error (the particles against their places), folds (triangles turned
   over) and the figures of step 2 (strain and loads as held over two frames in a row, `_sustained`):
   a `Rehearsal`.

The figures are predictions on a coarse model, not the simulation's millimetres: its sag, strain
and loads follow the full cloth's, its folds only roughly (a coarse mesh flips a corner where the
fine one does not, and misses some folds). bench/bench_rehearse.py measures its time per ply and
checks its verdicts and choices against the full cloth; the README gives the figures. No pybullet
here; positions in metres in the cell frame C, flat pattern in mm.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional, Sequence

import numpy as np

from pipeline.artifacts import MaterialProps, Option, Rehearsal, TablePlacement
from pipeline.cell.form import PlyForm
from pipeline.cell.laydown import laydown
from pipeline.cell.model import Cell, TableSpec
from pipeline.cell.mold import Mold
from pipeline.cell.motion import at_carry_spacing, bars_as_carried, carry_spacing_mm, hang_m, spacing_shift
from pipeline.geometry.pose import apply, pose, pose_m_from_mm
from pipeline.physics import laid
from pipeline.physics.colliders import PlaneBox, mold_collider
from pipeline.physics.fabric import Cloth, FabricMaterial, under_footprint
from pipeline.physics.plies import on_the_line, second_bar_footprint


@dataclass(frozen=True)
class ClothModel:
    """The cloth's discretisation: particle spacing (mm), substeps while held and while free (s),
    air damping (1/s)."""

    resolution_mm: float
    substep_s: float
    free_substep_s: float
    damping_per_s: float


COARSE = ClothModel(100.0, 1.0 / 1200.0, 1.0 / 300.0, 2.0)
"""The rehearsal's cloth: coarser than the simulation's in space and time, and more damped, so
that each phase reaches its equilibrium in the short time it is given."""
FULL = ClothModel(60.0, 1.0 / 2400.0, 1.0 / 600.0, 0.5)
"""The simulation's cloth (`pipeline.physics.plies.RESOLUTION_MM`, `Cloth`'s defaults): what
bench/bench_rehearse.py checks the coarse model's choices against."""
STEP_S = 0.05
"""The rehearsal's frame: pins are driven and figures measured every STEP_S."""
LIFT_CLEARANCE_M, LIFT_S, HANG_S = 0.15, 1.0, 0.5
APPROACH_M, SWING_S, LOWER_M_S, DESCENT_S, LAYDOWN_S, PRESS_S, SETTLE_S = 0.1, 0.4, 1.0, 0.4, 1.0, 0.2, 1.0


@dataclass(frozen=True)
class HeldBar:
    """One gripper of a layout: its footprint on the flat ply (centre (2,) mm and unit axis (2,) in
    the flat frame, named as an assignment's `Grip` names them; ``length_mm`` along it,
    ``width_mm`` across), where its centre lands in the cell (``drop_C_mm``, the drop TCP's
    position) and whether it bends onto the form (a snake bar) or lays its footprint down as a
    rigid body; ``pick_R_C`` and ``drop_R_C``: the pick and drop TCPs' rotations (3 rows of 3; x
    along the bar, z into the material): the bar carries its pins, straight, from the one to the
    other until its drop descent bends them onto the form, as the robots carry them (None: the
    pins come to their places on the form already bent, and a team's lay-down runs straight from
    grip to grip); ``second``: the robot's second bar on the same tool, parallel (its centre (2,)
    mm, length, width), whose pins are held with the bar's."""

    grip_point_2d: tuple[float, float]
    grip_axis_2d: tuple[float, float]
    length_mm: float
    width_mm: float
    drop_C_mm: tuple[float, float, float]
    deformable: bool = True
    pick_R_C: Optional[tuple[tuple[float, float, float], ...]] = None
    drop_R_C: Optional[tuple[tuple[float, float, float], ...]] = None
    second: Optional[tuple[tuple[float, float], float, float]] = None

    @property
    def footprints(self) -> list[tuple]:
        """(centre (2,), length mm, width mm) of each of its bars: its own and ``second`` (a second bar
        on the same tool, parallel, whose pins it carries with its own)."""
        return [(self.grip_point_2d, self.length_mm, self.width_mm)] + ([self.second] if self.second else [])

    @property
    def drop_axis_C(self) -> Optional[np.ndarray]:
        """The bar's direction at the drop (the drop TCP's x), or None."""
        return None if self.drop_R_C is None else np.asarray(self.drop_R_C, float)[:, 0]


def _fit(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R (3, 3), t (3,)) of the rigid motion that best moves the points ``a`` (k, 3) onto ``b`` (Kabsch)."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    R = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return R, cb - R @ ca


def _at_spacing(groups: list[np.ndarray], centres: np.ndarray, spacing_m: Optional[float]) -> list[np.ndarray]:
    """Two pin groups moved as their bars' ``centres`` (2, 3) are to lie ``spacing_m`` apart: each
    along the line between the centres by half the difference (`pipeline.cell.motion.at_spacing`);
    unchanged for one group or None."""
    if spacing_m is None or len(groups) != 2:
        return groups
    shift = spacing_shift(centres[0], centres[1], spacing_m)
    return [groups[0] + shift, groups[1] - shift]


def _sustained(values: list[float]) -> float:
    """The largest value held over two frames in a row (`STEP_S` apart): a coarse cloth snaps for a
    frame where a ply peels off the table or a flap swings through, which tears nothing."""
    v = np.asarray(values, float)
    if len(v) < 2:
        return float(v.max(initial=0.0))
    return float(np.minimum(v[:-1], v[1:]).max())


def _second_bars_on_the_line(groups: list[np.ndarray], bars: Sequence[HeldBar], pins: list[np.ndarray],
                             uv_mm: np.ndarray) -> None:
    """In a team's pin groups (``groups``, one (k, 3) per bar, changed in place), each second bar's
    pins moved onto the line between the two bars at their drop rotations (`plies.on_the_line`), as
    the simulation holds it; one robot's two bars are one rigid tool, and without rotations nothing moves."""
    if len(bars) != 2:
        return
    for k, bar in enumerate(bars):
        other = bars[1 - k]
        if bar.second is None or bar.drop_R_C is None or other.drop_R_C is None:
            continue
        on_second = under_footprint(uv_mm[pins[k]], bar.second[0], bar.grip_axis_2d, *bar.second[1:])
        flat = [uv_mm[pins[k][~on_second]].mean(axis=0), uv_mm[pins[k][on_second]].mean(axis=0),
                uv_mm[pins[1 - k]].mean(axis=0)]
        groups[k][on_second] = on_the_line(groups[k][on_second], groups[k][~on_second].mean(axis=0),
                                           groups[1 - k].mean(axis=0), np.asarray(bar.drop_R_C, float),
                                           np.asarray(other.drop_R_C, float), flat, bar.grip_axis_2d,
                                           [bar.width_mm, bar.second[2], other.width_mm])


def _as_carried(bars: Sequence[HeldBar], picked: np.ndarray, dropped: np.ndarray,
                spacing_m: Optional[float]) -> tuple[list[HeldBar], Optional[float], Optional[float]]:
    """(bars, lift spacing, carry spacing; m, between the TCPs): a team's bars turned to the
    rotations its robots carry them at above the drop (`pipeline.cell.motion.bars_as_carried`: at the
    angle they picked at, each at its drop roll), and the TCP spacings the robots take for the carry
    spacing ``spacing_m`` over the table and above the drop (`pipeline.cell.motion.at_carry_spacing`:
    it holds between the bars' inner edges); one bar, or bars without rotations, as they are."""
    if len(bars) != 2 or any(b.pick_R_C is None or b.drop_R_C is None for b in bars):
        return list(bars), spacing_m, spacing_m
    X_pick = {k: pose(picked[k], np.asarray(b.pick_R_C, float)) for k, b in enumerate(bars)}
    X_drop = bars_as_carried({k: pose(dropped[k], np.asarray(b.drop_R_C, float)) for k, b in enumerate(bars)},
                             X_pick)
    carried = [replace(b, drop_R_C=tuple(map(tuple, X_drop[k][:3, :3]))) for k, b in enumerate(bars)]
    if spacing_m is None:
        return carried, None, None
    widths = {k: b.width_mm / 1000.0 for k, b in enumerate(bars)}

    def apart(X_CT: dict) -> float:
        A, B = at_carry_spacing(X_CT, spacing_m, widths).values()
        return float(np.linalg.norm(B[:3, 3] - A[:3, 3]))

    return carried, apart(X_pick), apart(X_drop)


def _carried(bar: HeldBar, flat: np.ndarray, picked: np.ndarray, thickness_m: float) -> Optional[np.ndarray]:
    """The pins (k, 3) m of ``bar`` as its TCP carries them to the drop: the pins ``flat`` (k, 3) on
    the table, held rigidly in the pick TCP's frame (`HeldBar.pick_R_C`, on the fabric's top face
    over ``picked`` (3,), the grip point at the fabric's mid-thickness), moved with the TCP to the
    drop pose (`HeldBar.drop_R_C` at ``drop_C_mm``); None without the rotations."""
    if bar.pick_R_C is None or bar.drop_R_C is None:
        return None
    p_CT_pick = picked + np.array([0.0, 0.0, 0.5 * thickness_m])
    p_T = (flat - p_CT_pick) @ np.asarray(bar.pick_R_C, float)
    return np.asarray(bar.drop_C_mm, float) / 1000.0 + p_T @ np.asarray(bar.drop_R_C, float).T


def rehearse(nodes_2d_mm: np.ndarray, triangles: np.ndarray, goal_C_mm: np.ndarray, mold: Mold,
             material: FabricMaterial, bars: Sequence[HeldBar], X_CF_mm: np.ndarray, table: TableSpec,
             carry_spacing_mm: Optional[float] = None, model: ClothModel = COARSE,
             lay_down: bool = False) -> Rehearsal:
    """Rehearse one layout (see the module docstring): the ply's flat mesh (``nodes_2d_mm`` (n, 2),
    ``triangles``), its place in the cell (``goal_C_mm`` (n, 3): ``Mesh_3D`` through the mold's
    X_CP), the placed ``mold``, the ``bars`` of the layout, the flat pattern's pose on the table
    (``X_CF_mm``, `TablePlacement.X_CF_mm`) on the cell's ``table``, and a team's carry spacing (mm,
    between the bars' centre lines; None: the grip spacing): a `Rehearsal` on the cloth ``model``;
    ``lay_down``: a team lays the ply down along the form (the cell's ``laydown``).
    ValueError when a bar's footprint covers no particle of the cloth or the cloth diverges."""
    cloth = Cloth(nodes_2d_mm, triangles, material, model.resolution_mm, substep_s=model.substep_s,
                  free_substep_s=model.free_substep_s, damping_per_s=model.damping_per_s)
    X_CF = pose_m_from_mm(X_CF_mm[:3, 3], X_CF_mm[:3, :3])
    p_CF = X_CF[:3, 3].copy()
    p_CF[2] = table.top_z / 1000.0 + 0.5 * material.thickness_m
    cloth.lay_flat(X_CF[:3, :3], p_CF)
    goal = cloth.interpolate(np.asarray(goal_C_mm, float) / 1000.0)
    collider = mold_collider(mold)
    table_top = PlaneBox(np.asarray(table.center, float) / 1000.0, np.asarray(table.size, float) / 1000.0,
                         table.top_z / 1000.0)
    # the model has no plies below: its ply's place is on the mold itself, at mid-thickness
    surface = collider.surface
    goal = surface.points(surface.st(goal), 0.5 * material.thickness_m)
    keys = [f"bar{k}" for k in range(len(bars))]
    # a second bar carries the strip beside its bar where this cloth has no room to bend it, as in the simulation
    held = [bar if bar.second is None else replace(bar, second=second_bar_footprint(
        bar.grip_point_2d, bar.grip_axis_2d, bar.width_mm, bar.second, cloth.resolution_mm)) for bar in bars]
    pins = [cloth.grasp(key, np.eye(4), bar.grip_point_2d, bar.grip_axis_2d, bar.length_mm, bar.width_mm,
                        bar.footprints[1:]) for key, bar in zip(keys, held)]
    spacing_m = None if carry_spacing_mm is None else carry_spacing_mm / 1000.0
    sag, strains, loads = 0.0, [], []

    def move(targets_from: list[np.ndarray], targets_to: list[np.ndarray], seconds: float, measure: str = "",
             via: Sequence[list[np.ndarray]] = ()):
        """Drive the pins from ``targets_from`` through the stages ``via`` to ``targets_to`` in
        ``seconds`` (at rest at both ends, at an even pace between the stages); measure the strain
        (``measure`` "strain"), and the sag and loads too ("transport"), as the simulation does."""
        nonlocal sag
        stages = [targets_from, *via, targets_to]
        frames = max(1, int(round(seconds / STEP_S)))
        for f in range(1, frames + 1):
            s = f / frames
            s = (s * s * (3.0 - 2.0 * s)) * (len(stages) - 1)
            k = min(int(s), len(stages) - 2)
            for i, key in enumerate(keys):
                a, b = stages[k][i], stages[k + 1][i]
                cloth.drive_points(key, a + (s - k) * (b - a))
            cloth.step(seconds / frames, [table_top, collider])
            if measure:
                strains.append(cloth.max_strain())
            if measure == "transport":
                sag = max(sag, cloth.sag_mm())
                loads.append(max(cloth.gripper_loads_N().values()))

    on_table = [cloth.x[idx].copy() for idx in pins]
    segments = [(c, bar.grip_axis_2d, length) for bar in bars for c, length, _ in bar.footprints]
    up = np.array([0.0, 0.0, LIFT_CLEARANCE_M + hang_m(nodes_2d_mm, segments)])
    # the grip points on the table, m, at the fabric's mid-thickness (as the cloth was laid)
    picked = np.array([X_CF[:3, :3] @ np.array([*bar.grip_point_2d, 0.0]) / 1000.0 + p_CF for bar in bars])
    dropped = np.array([bar.drop_C_mm for bar in bars], float) / 1000.0
    carried_bars, lift_m, carry_m = _as_carried(held, picked, dropped, spacing_m)
    lifted = _at_spacing([p + up for p in on_table], picked, lift_m)
    move(on_table, lifted, LIFT_S, "transport")
    move(lifted, lifted, HANG_S, "transport")

    places = []
    for idx, flat, bar in zip(pins, on_table, bars):
        if bar.deformable:      # bent onto the form
            places.append(goal[idx])
        else:                   # a rigid footprint, fitted onto its place
            R, t = _fit(flat, goal[idx])
            places.append(flat @ R.T + t)
    # with ``lay_down`` a team lays its ply down along the form, as the robots then do: each bar from
    # where the ply first touches out to its place (`pipeline.cell.laydown`); else straight down
    if lay_down and len(bars) == 2:
        path = laydown(mold.surface_C, 1000.0 * dropped[0], 1000.0 * dropped[1],
                       bar_axis=bars[0].drop_axis_C) / 1000.0
        stages = [[p + (c - d) for p, c, d in zip(places, row, dropped)] for row in path]
    else:
        stages = [places]
    # until the descent each bar holds its pins straight, as its TCP carries them (a team's at the
    # angle they picked at, each at its drop roll, `_as_carried`); the descent bends a snake's onto
    # the form, as the simulation does (`pipeline.physics.plies.PlyState.drive`)
    carried = [_carried(bar, flat, p, material.thickness_m) for bar, flat, p in zip(carried_bars, on_table, picked)]
    start = [p if c is None else c + (s - p) for c, s, p in zip(carried, stages[0], places)]
    normal = mold.normals(1000.0 * np.concatenate(places).mean(axis=0, keepdims=True))[0]
    high = _at_spacing([p + (APPROACH_M + sag / 1000.0) * normal for p in start], dropped, carry_m)
    above = _at_spacing([p + APPROACH_M * normal for p in start], dropped, carry_m)
    for stage in (high, above):   # a team's second bar keeps to the line between the two bars, as the robots carry it
        _second_bars_on_the_line(stage, carried_bars, pins, cloth.uv_mm)
    R, t = _fit(np.concatenate(lifted), np.concatenate(high))    # the hanging ply clear of the form
    cloth.move_rigidly(R, t)
    moved = [p @ R.T + t for p in lifted]
    move(moved, high, SWING_S, "transport")
    move(high, above, max(STEP_S, sag / 1000.0 / LOWER_M_S), "strain")
    move(above, stages[0], DESCENT_S, "strain")
    if len(stages) > 1:
        move(stages[0], stages[-1], LAYDOWN_S, "strain", via=stages[1:-1])
    move(places, places, PRESS_S)
    for key in keys:
        cloth.release(key)
    settle = max(1, int(round(SETTLE_S / STEP_S)))
    for _ in range(settle):
        cloth.step(SETTLE_S / settle, [collider])
    if cloth.diverged():
        raise ValueError("the coarse cloth diverged")
    error = np.linalg.norm(cloth.x - goal, axis=1) * 1000.0
    return Rehearsal(sag_mm=round(sag, 1), max_strain=round(_sustained(strains), 5),
                     max_load_N=round(_sustained(loads), 1),
                     placement_mean_mm=round(float(error.mean()), 2), placement_max_mm=round(float(error.max()), 1),
                     folded_triangles=laid.folds(cloth.uv_mm, cloth.triangles, goal, cloth.x),
                     particles=cloth.n_particles)


def rehearse_option(form: PlyForm, option: Option, material: MaterialProps, table: TablePlacement,
                    cell: Cell, model: ClothModel = COARSE) -> Rehearsal:
    """`rehearse` the grip layout of an assignment's ``option`` for the ply of ``form`` (its mesh,
    its place through the placed mold), of ``material``, laid on the table at ``table`` in ``cell``;
    a team carried at its `pipeline.cell.motion.carry_spacing_mm`, as the robots carry it."""
    grippers = [cell.gripper(g.gripper) for g in option.grips]

    def second(grip) -> Optional[tuple]:
        if grip.second_bar is None:
            return None
        bar = cell.gripper(grip.second_bar.gripper)
        return tuple(grip.second_bar.grip_point_2d), bar.length_mm, bar.width_mm

    bars = [HeldBar(tuple(g.grip_point_2d), tuple(g.grip_axis_2d or (1.0, 0.0)), spec.length_mm, spec.width_mm,
                    tuple(g.drop_tcp.position), spec.deformable, tuple(map(tuple, np.asarray(g.pick_tcp.rotation))),
                    tuple(map(tuple, np.asarray(g.drop_tcp.rotation))), second(g))
            for g, spec in zip(option.grips, grippers)]
    spacing = carry_spacing_mm(option.grips, grippers, form.nodes_2d, material)
    goal_C_mm = apply(form.mold.X_CP, form.nodes_3d)
    return rehearse(form.nodes_2d, form.triangles, goal_C_mm, form.mold, FabricMaterial.from_props(material), bars,
                    table.X_CF_mm(), cell.spec.table, spacing, model, cell.spec.laydown)
