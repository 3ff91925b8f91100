"""Gripper options for every ply: single robots and two-robot teams, their poses and reachability.

Owns: the order in which a ply's options are sought (:func:`assign_ply`) and the whole
plybook's result (:func:`assign` → :class:`Assignment`). The pieces: the ply's flat pattern,
its map into the form and its place on the table (``pipeline.cell.form``), grip layouts
(``pipeline.cell.candidates``), poses and reach (``pipeline.cell.poses``), the gripper rules
(``pipeline.cell.grippers``). Hands on: the placed mold and one ``PlyAssignment`` per ply to
the assign stage, which writes them as ``assignment.json``.

For each ply:

1. Refuse what no gripper can do: a doubly curved ply; a flat pattern that is
   mirrored with respect to the form (laid on the table by a rotation, its tool
   side would face the gripper); a pattern larger than the table.
2. Lay it on the table: the flat direction that becomes the mold axis (cell +x in
   the form, mapped through the mesh Jacobian) along cell +x, the minimum
   rectangle's centre on ``table.spot`` — so a ply travels from table to mold by
   the carriages' translation, without turning, and a team's rims stay on their
   robots' sides.
3. Single robot: one option per robot with a mounted gripper that takes the ply — offered
   first only to the robots whose rail is on the ply's side of the mold's centre line
   (:func:`robots_by_side`), to the others only when none of those takes or reaches it (a
   robot laying a ply on the far side reaches into the other's workspace). Team: only when
   no single robot takes it (or none that does reaches it), for every pair of robots; and
   when none takes it within the size rule, one robot's bar under the wider overhang of
   ``assign.spare_overhang_bending_lengths`` as the team's spare (``<robot>:spare``,
   `Option.spare`): the plan takes it only when every team layout is unsafe (over a narrow
   ply the two wrists meet). Every grip on material (``candidates``).
4. Poses and reach (``poses``): an option that a robot does not reach is dropped with the reason.
5. Rehearsal, when the assignment is given one (``rehearse``: the stage passes
   `pipeline.physics.grasps.rehearse_option`, a coarse cloth laid by the layout). Each team
   layout and spare left is rehearsed (a single robot's bar within the size rule is not: it has
   no other layout to be compared with, it carries only the ply's weight, a few newtons, and the
   size rule bounds its flaps). A
   layout that tears the ply away (strain over the material's limit, a load over the weaker
   gripper's holding force) is dropped with that reason; a ply that every layout tears away is
   infeasible. A team's layouts that do not tear (its rims along the mold axis, id
   ``rob1+rob2``, and across it, ``rob1+rob2:across``) are all kept, the one of least
   `Rehearsal.cost` first (the rims along the axis unless the other is better by
   `LAYOUT_MARGIN`, or one within that margin whose ply hangs less deep by more than the drop's
   approach distance, or whose unheld flap is shorter by more than a
   bending length; a layout that leaves a flap unheld which folds when laid, `folds`, only
   when every other one does too, and then the one of the shortest flap), so that the plan can
   take the one whose robots keep their clearance; a ply whose every option (but a spare) leaves
   such a flap is a warning (`fold_warnings`). A fold the coarse cloth predicts ranks a layout
   (through its cost) but drops nothing and warns of nothing: on bench_rehearse's plies the
   coarse model and the full cloth disagree on a fold for about one layout in five, and a wrongly
   dropped layout sends a ply to a team whose robots may not keep their clearance.

A ply left with no option gets ``infeasible_reason``; when a gripper of the
library that the cell does not mount could take it, the reason says so. A ply that
will slide down the form once released (``pipeline.cell.hold``) is a warning.
"""

from __future__ import annotations

import math
import os
import queue
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import partial
from typing import Callable, Optional

import numpy as np

from pipeline.artifacts import MaterialProps, Option, PliesArtifact, Ply, PlyAssignment, Rehearsal, TablePlacement
from pipeline.cell import grippers as rules
from pipeline.cell.candidates import (library_gripper_that_takes, second_bar_spares, single_candidates, team_candidates,
                                     with_second_bar)
from pipeline.cell.form import PlyForm, footprint, table_fault, table_placement
from pipeline.cell.hold import slide_warnings
from pipeline.cell.model import Cell, RobotSpec
from pipeline.cell.mold import Mold, place_mold
from pipeline.cell.poses import reachable_options
from pipeline.cell.robot import RobotKinematics
from pipeline.progress import ProgressFn, progress_or_silent

# footprint lives in pipeline.cell.form; it stays importable from here, where its callers import it
__all__ = ["Assignment", "assign", "assign_ply", "robots_by_side", "footprint", "Rehearse", "rehearsal_fault"]

Rehearse = Callable[[PlyForm, Option, MaterialProps, TablePlacement, Cell], Rehearsal]
"""How the assignment rehearses a layout: ``(form, option, material, table, cell) -> Rehearsal``
(`pipeline.physics.grasps.rehearse_option`; the cell package itself runs no physics)."""


@dataclass
class Assignment:
    """The outcome for a whole plybook: the placed mold and one PlyAssignment per ply."""

    mold: Mold
    robots: list[str]
    plies: list[PlyAssignment]
    warnings: list[str]

    @property
    def infeasible(self) -> list[PlyAssignment]:
        return [p for p in self.plies if p.infeasible_reason is not None]


def robots_by_side(form: PlyForm, cell: Cell, mold: Mold,
                   kins: dict[str, RobotKinematics]) -> tuple[list[RobotSpec], list[RobotSpec]]:
    """(near, far): the cell's robots split by the side of the mold's centre line their rail is on.

    The centre line runs along cell x (the rails' and the mold axis' direction) through the
    middle of the mold surface. A robot is *far* from a ply when the ply's drop centre (its
    minimum rectangle's centre in the form) and the robot's rail lie on opposite sides of that
    line, each by more than ``assign.single_side_band_mm``; such a robot laying the ply alone
    reaches over the centre line into the workspace of the robot on the ply's side, which may be
    laying a ply of its own at the same time. Robots on the line (an overhead track) are near.
    """
    band = cell.spec.assign.single_side_band_mm
    s_mid, t_mid = np.mean(mold.s_range), np.mean(mold.t_range)
    centre_y = float(mold.surface_C.points(np.array([[s_mid, t_mid]]))[0, 1])
    ply_y = float(form.to_cell(form.rect_center[None, :])[0, 1]) - centre_y
    near, far = [], []
    for robot in cell.spec.robots:
        rail_y = float(kins[robot.name].X_CR[1, 3]) * 1000.0 - centre_y
        opposite = abs(ply_y) > band and abs(rail_y) > band and np.sign(rail_y) != np.sign(ply_y)
        (far if opposite else near).append(robot)
    return near, far


def rehearsal_fault(rehearsal: Rehearsal, material: MaterialProps, holding_N: list[float]) -> Optional[str]:
    """Why a rehearsed layout does not carry the ply within limits (one phrase), or None: it tears
    away (strain over the material's ``max_strain``, a load over the weakest of its grips'
    ``holding_N``, `Cell.holding_force_N`)."""
    weakest = min(holding_N)
    if rehearsal.max_strain > material.max_strain:
        return f"it tears away (strain {rehearsal.max_strain:.2%}, the material holds {material.max_strain:.2%})"
    if rehearsal.max_load_N > weakest:
        return f"it tears away ({rehearsal.max_load_N:.0f} N on a gripper that holds {weakest:.0f} N)"
    return None


def _layout_key(option: Option) -> tuple:
    """What makes two options the same layout for the cloth: each grip's gripper, centre and axis
    (either way along it: the bar is symmetric) and its second bar's centre, whichever robot holds it."""
    return tuple(sorted((g.gripper, *np.round(g.grip_point_2d, 3),
                         *np.round(np.abs(g.grip_axis_2d or (1.0, 0.0)), 6),
                         *(() if g.second_bar is None else np.round(g.second_bar.grip_point_2d, 3)))
                        for g in option.grips))


LAYOUT_MARGIN = 20.0
"""A later layout of the same robots goes before an earlier one only when its `Rehearsal.cost` is lower
by more than this (20 mm of predicted mean placement error, or its worth: a fold 200 mm off at its
worst node, 2 m of sag, 20 % of strain): the layouts are listed in the order of preference (a team's
rims along the mold axis first, where the two wrists keep apart best), and the coarse model's
smaller differences (a corner of its mesh flicked up: 100 mm at one node) decide nothing."""


STRAIN_SHARE = 0.5
"""A layout whose rehearsal stretches its ply beyond this share of what the material holds goes
behind one that does not (`ranked`): the coarse cloth's strain runs below the full one's (s9037's
heavy UD, which holds 2 %: its rims along the axis rehearsed at 1.1 and 1.5 % and tore in the
simulation, its rims across at 0.3 and 0.4 % did not)."""


def has_second_bar(option: Option) -> bool:
    return any(g.second_bar is not None for g in option.grips)


def ranked(options: list[Option], folding: Callable[[Option], bool],
           overhanging: Callable[[Option], bool] = lambda option: False,
           straining: Callable[[Option], bool] = lambda option: False,
           shorter_flap_mm: float = math.inf, shallower_mm: float = math.inf) -> list[Option]:
    """The options grouped by their robots (in the order the groups first appear), each group's best
    layout first: of its layouts not ``folding`` (by its unheld flap, `folds`), the one of least
    `Rehearsal.cost`, an earlier one unless a later one is cheaper by `LAYOUT_MARGIN`; when every
    one folds, the one of the shortest unheld flap; where a robot's second bar keeps a layout's flap
    within the size rule's overhang, the layouts not ``overhanging`` it only (the second bar is there
    for the flap the others leave); of those, the ones not ``straining`` the ply (`strains`), where
    any is not; where layouts whose cost is within `LAYOUT_MARGIN` of that one's hang their ply
    less deep (`Rehearsal.sag_mm`) by more than ``shallower_mm`` (`rehearsed`: the drop's approach
    distance), the shallowest of those (the coarse cloth does not foresee the folds of a ply that
    hangs deep: more of it reaches the form before its bars begin their drop); and where layouts
    within that margin of the one so chosen, hanging no deeper than it by more than
    ``shallower_mm``, leave an unheld flap shorter than its by more than ``shorter_flap_mm``
    (`rehearsed`: a bending length), the one of those with the shortest flap (nor does it foresee a
    flap's fold: of two layouts it cannot tell apart, the one that leaves less unheld); then the best
    of the group's other layouts by the same rule, and so on (the plan takes a later layout where the
    earlier ones are unsafe)."""
    def cost(option: Option) -> float:   # one the cloth could not rehearse ranks last
        return option.rehearsal.cost if option.rehearsal is not None else math.inf

    def flap(option: Option) -> float:
        return option.unheld_flap_mm or 0.0

    def sag(option: Option) -> float:
        return option.rehearsal.sag_mm if option.rehearsal is not None else math.inf

    def best_of(group: list[Option]) -> Option:
        # every layout folds: the one of the shortest flap, which folds least (not the coarse cloth's
        # cost, whose folds flip with a small move of a bar)
        choice = [o for o in group if not folding(o)] or [min(group, key=flap)]
        within = [o for o in choice if not overhanging(o)]
        if any(has_second_bar(o) for o in within):
            choice = within
        choice = [o for o in choice if not straining(o)] or choice
        best = choice[0]
        for option in choice[1:]:
            if cost(option) < cost(best) - LAYOUT_MARGIN:
                best = option
        shallower = [o for o in choice if abs(cost(o) - cost(best)) <= LAYOUT_MARGIN
                     and sag(o) < sag(best) - shallower_mm]
        if shallower:
            best = min(shallower, key=sag)   # min keeps the earliest of equal sags
        shorter = [o for o in choice if abs(cost(o) - cost(best)) <= LAYOUT_MARGIN
                   and sag(o) <= sag(best) + shallower_mm and flap(o) < flap(best) - shorter_flap_mm]
        return min(shorter, key=flap) if shorter else best   # min keeps the earliest of equal flaps

    groups: dict[tuple, list[Option]] = {}
    for option in options:
        groups.setdefault(tuple(option.robots), []).append(option)
    out = []
    for group in groups.values():
        left = list(group)
        while left:   # the best, then the best of the rest: the plan falls back in this order
            best = best_of(left)
            out.append(best)
            left = [o for o in left if o is not best]
    return out


def strains(option: Option, material: MaterialProps) -> bool:
    """Whether ``option``'s rehearsal stretches its ply beyond `STRAIN_SHARE` of what ``material`` holds."""
    return option.rehearsal is not None and option.rehearsal.max_strain > STRAIN_SHARE * material.max_strain


def overhangs(option: Option, material: MaterialProps, cell: Cell) -> bool:
    """Whether ``option``'s layout leaves a flap unheld longer than the size rule's overhang (`rules.allowed_overhang_mm`)."""
    flap = option.unheld_flap_mm
    return flap is not None and flap > rules.allowed_overhang_mm(material, cell.spec.assign)


def folds(option: Option, material: MaterialProps, cell: Cell) -> bool:
    """Whether ``option``'s layout leaves a flap unheld that folds its ply when laid (`rules.folding_flap_mm`)."""
    flap = option.unheld_flap_mm
    return flap is not None and flap > rules.folding_flap_mm(material, cell.spec.assign)


def fold_warnings(plies: PliesArtifact, assigned: list[PlyAssignment], cell: Cell) -> list[str]:
    """One warning per ply whose every option leaves a flap unheld that folds when laid (`folds`): no
    layout of the cell's grippers holds it; a third grip would. A spare (`Option.spare`) counts only
    on a ply that has nothing else: the plan takes it only when the others are unsafe."""
    warnings = []
    for ply, assignment in zip(plies.plies, assigned):
        material = plies.material(ply.material)
        preferred = [o for o in assignment.options if not o.spare] or assignment.options  # the plan's first choices
        if preferred and all(folds(o, material, cell) for o in preferred):
            flaps = ", ".join(f"{o.id} {o.unheld_flap_mm:.0f} mm" for o in preferred)
            warnings.append(
                f"ply {ply.name!r} is expected to fold when laid: every grip layout of the cell leaves a flap of it "
                f"unheld ({flaps}) longer than {cell.spec.assign.fold_flap_bending_lengths:g} × the bending length "
                f"{rules.bending_length_mm(material):.0f} mm of {material.name!r}, which hangs nearly straight down "
                f"and folds under (a third grip, on the flap, would hold it)")
    return warnings


def rehearsed(options: list[Option], rehearse: Optional[Rehearse], form: PlyForm, material: MaterialProps,
              table: TablePlacement, cell: Cell) -> tuple[list[Option], list[str]]:
    """(options kept, dropped): each option rehearsed (its figures in ``rehearsal``; the same layout
    held by other robots only once; the layouts in threads, one per core); those
    whose layout fails (`rehearsal_fault`) dropped with the reason; the others kept, every layout of
    the same robots, the best first (`ranked`): the plan may need the one whose robots keep their
    clearance. A layout the cloth cannot rehearse (``rehearse`` raises ValueError) is kept without
    figures and ranks last. Without ``rehearse``: every option kept, ranked by their flaps alone."""
    def rank(options: list[Option]) -> list[Option]:
        return ranked(options, lambda option: folds(option, material, cell), lambda option: overhangs(option, material, cell),
                      lambda option: strains(option, material), rules.bending_length_mm(material),
                      cell.spec.approach_mm)

    if rehearse is None:
        return rank(options), []
    layouts: dict[tuple, Option] = {}
    for option in options:
        layouts.setdefault(_layout_key(option), option)

    def attempt(option: Option) -> Rehearsal | str:
        try:
            return rehearse(form, option, material, table, cell)
        except ValueError as error:     # a footprint on no particle, a cloth that diverged
            return str(error)

    # the layouts side by side, one per core (the cloth's substeps release the GIL)
    with ThreadPoolExecutor(max_workers=max(1, min(len(layouts), os.cpu_count() or 1))) as pool:
        results = dict(zip(layouts, pool.map(attempt, layouts.values())))
    kept, dropped = [], []
    for option in options:
        found = results[_layout_key(option)]
        if isinstance(found, str):      # kept as it is (no `rehearsal`): the cloth says nothing of it
            kept.append(option)
            continue
        option.rehearsal = found
        fault = rehearsal_fault(option.rehearsal, material, [cell.holding_force_N(g) for g in option.grips])
        if fault is None:
            kept.append(option)
        else:
            dropped.append(f"{option.id} ({option.layout}): {fault}")
    return rank(kept), dropped


def expected_out_of_tolerance(option: Option, cell: Cell) -> bool:
    """Whether ``option``'s rehearsal lays its ply further off than the cell's mean placement
    tolerance (a fold, mostly; the worst node alone decides nothing: the coarse mesh flicks a corner
    up). An option without a rehearsal (one robot's two bars, a rigid tool that leaves no flap over
    the size rule's overhang) is not."""
    return option.rehearsal is not None and option.rehearsal.placement_mean_mm > cell.spec.tolerances.placement_mean_mm


def behind_spares(options: list[Option], spares: list[Option], cell: Cell) -> list[Option]:
    """A team's ``options`` and then its ``spares``; but where a spare lays the ply within the mean
    tolerance in its rehearsal (`expected_out_of_tolerance`) and a team layout does not, that layout
    becomes a spare itself, after the others: the plan takes it only when they are unsafe too."""
    if not any(not expected_out_of_tolerance(o, cell) for o in spares):
        return options + spares
    kept, demoted = [], []
    for option in options:
        (demoted if expected_out_of_tolerance(option, cell) else kept).append(option)
    for option in demoted:
        option.spare = True
    return kept + spares + demoted


def _infeasible(ply: Ply, reason: str, table: Optional[TablePlacement] = None, dropped=()) -> PlyAssignment:
    return PlyAssignment(name=ply.name, options=[], infeasible_reason=reason, dropped=list(dropped), table=table)


def _unique(faults: list[str]) -> list[str]:
    return list(dict.fromkeys(f for f in faults if f))


def _far_not_offered(far: list[RobotSpec]) -> list[str]:
    return [
        f"{robot.name}: not offered alone: its rail is on the far side of the mold's centre line from the ply "
        f"(its arm would reach across the other robots' side)"
        for robot in far
    ]


def assign_ply(ply: Ply, plies: PliesArtifact, cell: Cell, mold: Mold, kins: dict[str, RobotKinematics],
               rehearse: Optional[Rehearse] = None) -> PlyAssignment:
    """Options for one ply (see the module docstring)."""
    if ply.curvature.class_ == "double":
        return _infeasible(ply, "doubly curved: every gripper of the cell and the library follows one curvature at most")
    material = plies.material(ply.material)
    mass_kg = ply.area_m2 * material.areal_weight_kg_m2
    form = PlyForm(ply, mold)
    if not form.orientation_kept():
        return _infeasible(ply, "its flat pattern is mirrored with respect to the form: laid on the table, its tool side "
                                "would face the gripper")
    axis_2d = form.mold_axis_2d()
    table = table_placement(form, cell.spec.table, axis_2d)
    fault = table_fault(form, cell.spec.table, table)
    if fault:
        return _infeasible(ply, fault)
    reachable = partial(reachable_options, form, table=table, thickness_mm=material.thickness_mm, kins=kins,
                        approach_m=cell.spec.approach_mm / 1000.0)

    rehearsal_dropped: set[str] = set()

    def offered(candidates, rehearsing=False):
        """The candidates' options, and the same layouts with a second bar where theirs leave a flap
        longer than the size rule allows (`with_second_bar`): rehearsed with ``rehearsing``, or when a
        team's second bar is among them (one robot's two bars are one rigid tool: they cannot pull its
        ply apart, and carry only its weight)."""
        seconds = [found for c in candidates if (found := with_second_bar(form, c, material, cell)) is not None]
        options, dropped = reachable(candidates + seconds)
        rehearsing = rehearsing or any(len(c.robots) > 1 for c in seconds)
        options, failed = rehearsed(options, rehearse if rehearsing else None, form, material, table, cell)
        rehearsal_dropped.update(failed)
        return options, dropped + failed

    near, far = robots_by_side(form, cell, mold, kins)

    def alone(spare: bool = False):
        """(candidates, their faults, options, dropped) of single robots: those on the ply's side
        first, the others only when none of those is left (the spare, `single_candidates`, rehearsed)."""
        singles, faults = single_candidates(form, near, material, mass_kg, cell, spare)
        options, dropped = offered(singles, rehearsing=spare)
        if options:
            dropped += _far_not_offered(far)
        else:
            far_singles, far_faults = single_candidates(form, far, material, mass_kg, cell, spare)
            singles, faults = singles + far_singles, faults + far_faults
            options, far_dropped = offered(far_singles, rehearsing=spare)
            dropped += far_dropped
        return singles, faults, options, dropped

    singles, single_faults, options, dropped = alone()
    # a team when no single robot takes the ply, or none of those that do reaches it; and one
    # robot under the spare's overhang, for when every team layout is unsafe
    teams, team_faults, spares = [], [], []
    if not options:
        layouts = (False, True) if rehearse is not None else (False,)
        teams, team_faults = team_candidates(form, material, mass_kg, cell, axis_2d, kins, layouts)
        options, team_dropped = offered(teams, rehearsing=True)
        dropped += team_dropped
        if not singles:   # a spare overhang no wider than the size rule's finds none
            spares, _, spare_options, spare_dropped = alone(spare=True)
            two_bars, _ = second_bar_spares(form, near + far, material, mass_kg, cell)
            two_bar_options, two_bar_dropped = offered(two_bars)
            spares += two_bars
            options = behind_spares(options, two_bar_options + spare_options, cell)  # both rims held before one bar with 3c
            dropped = _unique(dropped + spare_dropped + two_bar_dropped)
    if not singles and not teams and not spares:
        parts = [f"alone: {'; '.join(_unique(single_faults))}"]
        if len(cell.spec.robots) >= 2:
            parts.append(f"as a team: {'; '.join(_unique(team_faults))}")
        reason = "no gripper of the cell takes it (" + "; ".join(parts) + ")"
        spare = library_gripper_that_takes(form, material, mass_kg, cell, axis_2d, kins)
        if spare is not None:
            reason += f"; the library's {rules.describe(spare)} could; mount it in the cell"
        return _infeasible(ply, reason, table)
    if not options:
        failed = [d for d in dropped if d in rehearsal_dropped]
        what = "no grip layout carries it within limits" if failed and len(failed) == len(dropped) else \
            "no reachable option"
        return _infeasible(ply, f"{what}: " + "; ".join(dropped), table, dropped)
    return PlyAssignment(name=ply.name, options=options, dropped=dropped, table=table)


def robot_kinematics(cell: Cell) -> dict[str, RobotKinematics]:
    """Every robot of ``cell``'s kinematic model, by name."""
    return {r.name: RobotKinematics(cell, r.name) for r in cell.spec.robots}


def assign(
    plies: PliesArtifact,
    cell: Cell,
    *,
    kinematics: Optional[dict[str, RobotKinematics]] = None,
    progress: Optional[ProgressFn] = None,
    rehearse: Optional[Rehearse] = None,
    workers: Optional[int] = None,
) -> Assignment:
    """Place the mold and find every ply's options; infeasible plies carry their reason. With
    ``rehearse``, every team layout is rehearsed and ranked by it (step 5 of the module docstring).
    The plies are assigned ``workers`` at a time (None: one per core), with the same result."""
    progress = progress_or_silent(progress)
    kins = kinematics or robot_kinematics(cell)
    mold = place_mold(plies, cell.spec.mold)
    # the plies side by side, one per core: one ply's cloth rehearsals (which release the GIL) run
    # while another's geometry and IK do; each worker has robot models of its own (a pinocchio
    # model's data is not shared between threads), so the result is the same as one by one
    workers = max(1, min(len(plies.plies), workers or os.cpu_count() or 1))
    free: queue.SimpleQueue = queue.SimpleQueue()
    for k in range(workers):
        free.put(kins if k == 0 else robot_kinematics(cell))

    def one(ply: Ply) -> PlyAssignment:
        own = free.get()
        try:
            return assign_ply(ply, plies, cell, mold, own, rehearse)
        finally:
            free.put(own)

    result = []
    progress("assign plies", 0, len(plies.plies))
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for k, found in enumerate(pool.map(one, plies.plies), 1):
            result.append(found)
            progress("assign plies", k, len(plies.plies))
    return Assignment(mold=mold, robots=[r.name for r in cell.spec.robots], plies=result,
                      warnings=slide_warnings(plies, mold.X_CP[:3, :3]) + fold_warnings(plies, result, cell))
