"""The simulation's verdict: whether the simulated lay-up is one a cell could run.

Pure data in, data out (no pybullet): the per-ply outcomes, the collisions and
the slot overruns of a simulation, judged against the cell's tolerances
(``cell.spec.tolerances``, ``pipeline.cell.model.ToleranceSpec`` with its defaults). Every
fault is a reason of the contract's kinds; the verdict is ``ok`` only when
there is none. ``pipeline.physics.simulator`` hands its result here; the
simulate stage writes the verdict into simulation.json and states it in its
last line.
"""

from __future__ import annotations

from typing import Iterable, Sequence

from pipeline.artifacts import Collision, PlyOutcome, SlotOverrun, Verdict, VerdictReason
from pipeline.cell.model import ToleranceSpec


def robot_robot(collision: Collision, robots: Iterable[str]) -> bool:
    """True when ``collision`` is between two different robots (bodies are named ``robot/link``)."""
    owners = {body.split("/")[0] for body in collision.bodies}
    return len(owners) >= 2 and owners <= set(robots)


def judge(outcomes: Sequence[PlyOutcome], collisions: Iterable[Collision], overruns: Iterable[SlotOverrun],
          robots: Iterable[str], tolerances: ToleranceSpec = ToleranceSpec()) -> Verdict:
    """The verdict of a simulation of a cell with ``robots``. Contacts of a robot with the mold or the table are reported by the simulation, not judged here
    (a gripper presses the ply onto the form on purpose)."""
    robots = set(robots)
    reasons: list[VerdictReason] = []

    def fault(kind: str, ply, detail: str) -> None:
        reasons.append(VerdictReason(kind=kind, ply=ply, detail=detail))

    for o in outcomes:
        error = o.placement_error_mm
        if o.lost or error.mean > tolerances.lost_mm:
            fault("lost", o.name, f"left the form (placement error {error.mean:.0f} mm mean)")
            continue
        if o.breakaway:
            fault("breakaway", o.name, f"tore away from its grippers (strain {o.max_strain:.1%})")
        if o.slide_mm is not None and o.slide_mm > tolerances.slide_mm:
            fault("slid", o.name, f"moved {o.slide_mm:.0f} mm after its release (tolerance {tolerances.slide_mm:g} mm)")
        if error.mean > tolerances.placement_mean_mm or error.max > tolerances.placement_max_mm:
            fault("placement", o.name, f"placement error {error.mean:.1f} mm mean, {error.max:.1f} mm max (tolerance "
                                       f"{tolerances.placement_mean_mm:g} / {tolerances.placement_max_mm:g} mm)")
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
    late = [o for o in overruns if o.needed_s - o.slot_s > tolerances.overrun_s]
    if late:
        worst = max(late, key=lambda o: o.needed_s - o.slot_s)
        fault("overrun", None, f"{len(late)} motions overrun their slot, worst {worst.action} by "
                               f"{worst.needed_s - worst.slot_s:.1f} s")
    return Verdict(status="failed" if reasons else "ok", reasons=reasons)
