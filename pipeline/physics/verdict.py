"""The simulation's verdict: whether the simulated lay-up is one a cell could run.

Pure data in, data out (no pybullet): the per-ply outcomes, the collisions, the
slot overruns and the smallest robot–robot distance of a simulation, judged
against the cell's tolerances (``cell.spec.tolerances``,
``pipeline.cell.model.ToleranceSpec`` with its defaults) and its clearance
(``cell.spec.clearance_mm``). Every
fault is a reason of the contract's kinds; the verdict is ``ok`` only when
there is none. ``pipeline.physics.simulator`` hands its result here; the
simulate stage writes the verdict into simulation.json and states it in its
last line.
"""

from __future__ import annotations

from typing import Iterable, Optional, Sequence

from pipeline.artifacts import Collision, PlyOutcome, RobotDistance, SlotOverrun, Verdict, VerdictReason
from pipeline.cell.model import DEFAULT_CLEARANCE_MM, ToleranceSpec

PLY_BODY = "ply:"
"""How a collision names a held ply it touched: ``ply:<name>`` (``pipeline.physics.simulator``)."""


OBSTACLES = ("mold", "table", "floor")
"""The rigid bodies of the cell a robot's link may hit (`pipeline.physics.scene.Scene.collisions`)."""


def robot_robot(collision: Collision, robots: Iterable[str]) -> bool:
    """True when ``collision`` is between two different robots (bodies are named ``robot/link``)."""
    owners = {body.split("/")[0] for body in collision.bodies}
    return len(owners) >= 2 and owners <= set(robots)


def touched_ply(collision: Collision, robots: Iterable[str]) -> Optional[str]:
    """The held ply a robot touched in ``collision`` (a body ``ply:<name>`` and a robot's link), or None."""
    plies = [body[len(PLY_BODY):] for body in collision.bodies if body.startswith(PLY_BODY)]
    owners = {body.split("/")[0] for body in collision.bodies if not body.startswith(PLY_BODY)}
    return plies[0] if plies and owners & set(robots) else None


def judge(outcomes: Sequence[PlyOutcome], collisions: Iterable[Collision], overruns: Iterable[SlotOverrun],
          robots: Iterable[str], tolerances: ToleranceSpec = ToleranceSpec(), *,
          min_robot_distance: Optional[RobotDistance] = None, clearance_mm: float = DEFAULT_CLEARANCE_MM) -> Verdict:
    """The verdict of a simulation of a cell with ``robots``.

    Per ply: torn away (before anything else: its cause), lost (nothing more is judged of it),
    slid, placed out of tolerance, fibres off, folded.

    Collisions: robot–robot contacts (one reason), a robot link touching a held ply other than its
    holders' grippers (one reason per ply), and the robots coming closer than ``clearance_mm`` to
    each other (``min_robot_distance``, one reason), a robot's link in the mold, the table or the
    floor (one reason each; the simulation leaves out the grippers' own contacts with the mold and
    the table, which press the ply there on purpose)."""
    robots = set(robots)
    collisions = list(collisions)
    reasons: list[VerdictReason] = []

    def fault(kind: str, ply, detail: str) -> None:
        reasons.append(VerdictReason(kind=kind, ply=ply, detail=detail))

    for o in outcomes:
        error = o.placement_error_mm
        if o.breakaway:   # the cause first: a ply torn off its grippers on the carry is then often lost
            fault("breakaway", o.name, f"tore away from its grippers (strain {o.max_strain:.1%})")
        if o.lost or error.mean > tolerances.lost_mm:
            fault("lost", o.name, f"left the form (placement error {error.mean:.0f} mm mean)")
            continue
        if o.slide_mm is not None and o.slide_mm > tolerances.slide_mm:
            fault("slid", o.name, f"moved {o.slide_mm:.0f} mm after its release (tolerance {tolerances.slide_mm:g} mm)")
        placed = o.placement_error_on_stack_mm or error   # on the plies laid under it, where known
        if placed.mean > tolerances.placement_mean_mm or placed.max > tolerances.placement_max_mm:
            where = " on the plies under it" if o.placement_error_on_stack_mm is not None else ""
            fault("placement", o.name, f"placement error{where} {placed.mean:.1f} mm mean, {placed.max:.1f} mm max "
                                       f"(tolerance {tolerances.placement_mean_mm:g} / {tolerances.placement_max_mm:g} mm)")
        if o.fibre_deviation_deg is not None and o.fibre_deviation_deg.max > tolerances.fibre_deg:
            fault("fibre", o.name, f"fibre direction off by up to {o.fibre_deviation_deg.max:.1f}° "
                                   f"(tolerance {tolerances.fibre_deg:g}°)")
        if o.folded_triangles:
            fault("fold", o.name, f"{o.folded_triangles} triangles of the laid ply turned over")
    robot_hits = [c for c in collisions if robot_robot(c, robots)]
    if robot_hits:
        first = robot_hits[0]
        fault("collision", None, f"{len(robot_hits)} robot–robot contacts, the first at t = {first.time:.1f} s "
                                 f"({' / '.join(first.bodies)})")
    if min_robot_distance is not None and min_robot_distance.value < clearance_mm:
        closest = min_robot_distance
        between = f" ({' / '.join(closest.bodies)})" if closest.bodies else ""
        how = (f"came within {closest.value:.0f} mm of each other" if closest.value > 0
               else f"interpenetrated by {-closest.value:.0f} mm")
        fault("collision", None, f"the robots {how} at t = {closest.time:.1f} s{between}, closer than the cell's "
                                 f"clearance of {clearance_mm:g} mm")
    ply_hits: dict[str, list[Collision]] = {}
    for c in collisions:
        ply = touched_ply(c, robots)
        if ply is not None:
            ply_hits.setdefault(ply, []).append(c)
    for ply, hits in ply_hits.items():
        links = [body for body in hits[0].bodies if not body.startswith(PLY_BODY)]
        fault("collision", ply, f"{len(hits)} robot contacts with it while held, the first at t = {hits[0].time:.1f} s "
                                f"({' / '.join(links)})")
    for obstacle in OBSTACLES:
        hits = [c for c in collisions if obstacle in c.bodies and any("/" in b for b in c.bodies)]
        if hits:
            links = [b for b in hits[0].bodies if b != obstacle]
            fault("collision", None, f"{len(hits)} robot contacts with the {obstacle}, the first at t = "
                                     f"{hits[0].time:.1f} s ({' / '.join(links)})")
    late = [o for o in overruns if o.needed_s - o.slot_s > tolerances.overrun_s]
    if late:
        worst = max(late, key=lambda o: o.needed_s - o.slot_s)
        fault("overrun", None, f"{len(late)} motions overrun their slot, worst {worst.action} by "
                               f"{worst.needed_s - worst.slot_s:.1f} s")
    return Verdict(status="failed" if reasons else "ok", reasons=reasons)
