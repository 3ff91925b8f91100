"""Which gripper can hold which ply: material, size, weight and curvature rules.

Each rule returns ``None`` when the gripper may take the ply or a short reason
(a phrase naming the figure that fails). The rules, with their parameters in
``cell.spec.assign`` (``AssignSpec``):

* material: the ply's family is one the gripper may touch (case-insensitive); an air-permeable
  fabric needs a gripper that holds air-permeable fabrics (volume flow, needles),
  never a vacuum one.
* size ("fits"): an unheld flap of fabric is a cantilever under its own weight; its
  droop is set by the material's bending length c = (G/(m_A g))^(1/3) (Peirce; G the
  per-width bending rigidity, m_A the areal weight): an overhang of 2c droops 41.5°
  (the ASTM D1388 test condition), a longer one hangs nearly vertical and folds when it
  is laid. So along the gripper's long axis the ply may reach ``overhang_bending_lengths``
  × c beyond each end of it, and a single gripper may leave as much on each long side.
  Snake segments beyond the ply's ends are switched off.
* weight: the ply's mass within the load capacity, and the holding force at
  least ``holding_safety`` times the gripper's share of the ply's weight.
* curvature: a deformable (snake) gripper follows the form along its long axis
  down to its ``min_bend_radius_mm``; a rigid one, and every gripper across its
  width, may leave a gap of at most ``gap_mm`` (the sagitta w²κ/8).
"""

from __future__ import annotations

from pipeline.artifacts import MaterialProps
from pipeline.cell.model import AssignSpec, GripperSpec
from pipeline.units import GRAVITY_M_S2


def describe(gripper: GripperSpec) -> str:
    """A reader's name for the gripper: 'volume-flow snake VF-1800'."""
    method = {"vacuum": "vacuum", "volume_flow": "volume-flow", "needles": "", "electrostatic": "electrostatic"}[gripper.method]
    kind = {"snake": "snake", "needle": "needle gripper", "electroadhesive": "electroadhesive gripper", "bernoulli": "Bernoulli gripper"}[
        gripper.kind
    ]
    return " ".join(part for part in (method, kind, gripper.name) if part)


def material_fault(gripper: GripperSpec, material: MaterialProps) -> str | None:
    if material.family is not None and material.family.casefold() not in {f.casefold() for f in gripper.families}:
        return f"{material.family} {material.name}: {gripper.name} may not touch it (it takes {', '.join(gripper.families)})"
    if material.air_permeable and not gripper.air_permeable_ok:
        return f"air-permeable {material.name}: {gripper.name} holds by {gripper.method.replace('_', ' ')}"
    return None


def bending_length_mm(material: MaterialProps) -> float:
    """Peirce's bending length c (mm) of the fabric: c = (G / (m_A g))^(1/3)."""
    return 1000.0 * (material.bending_rigidity_Nm / (material.areal_weight_kg_m2 * GRAVITY_M_S2)) ** (1.0 / 3.0)


def allowed_overhang_mm(material: MaterialProps, rules: AssignSpec) -> float:
    """How far (mm) the fabric may reach beyond a gripper's footprint: ``overhang_bending_lengths`` × c."""
    return rules.overhang_bending_lengths * bending_length_mm(material)


def folding_flap_mm(material: MaterialProps, rules: AssignSpec) -> float:
    """The shortest flap (mm) left unheld beyond a layout's grips that folds the ply when it is laid:
    ``fold_flap_bending_lengths`` × c; it hangs nearly straight down and folds under
    (`AssignSpec.fold_flap_bending_lengths`)."""
    return rules.fold_flap_bending_lengths * bending_length_mm(material)


def size_fault(gripper: GripperSpec, along_mm: float, across_mm: float | None, material: MaterialProps,
               rules: AssignSpec) -> str | None:
    """``along_mm``: the ply's length along the gripper; ``across_mm``: its width (None for a team rim)."""
    overhang = allowed_overhang_mm(material, rules)
    why = f"{rules.overhang_bending_lengths:g} × its bending length {bending_length_mm(material):.0f} mm"
    reach = gripper.length_mm + 2 * overhang
    if along_mm > reach:
        return (
            f"too large: {along_mm:.0f} mm along {gripper.name}, more than its {gripper.length_mm:.0f} mm "
            f"+ 2 × {overhang:.0f} mm overhang ({material.name}: {why})"
        )
    if across_mm is not None:
        wide = gripper.width_mm + 2 * overhang
        if across_mm > wide:
            return (
                f"too large: {across_mm:.0f} mm across {gripper.name}, more than its {gripper.width_mm:.0f} mm "
                f"+ 2 × {overhang:.0f} mm overhang ({material.name}: {why})"
            )
    return None


def weight_fault(grippers: list[GripperSpec], mass_kg: float, rules: AssignSpec) -> str | None:
    """The ply's weight shared equally by ``grippers`` (one, or a team's)."""
    capacity = sum(g.load_capacity_kg for g in grippers)
    names = " + ".join(g.name for g in grippers)
    if mass_kg > capacity:
        return f"too heavy: {mass_kg:.1f} kg, more than the {capacity:.0f} kg load capacity of {names}"
    share_N = mass_kg * GRAVITY_M_S2 / len(grippers)
    for g in grippers:
        if rules.holding_safety * share_N > g.holding_force_N:
            return (
                f"too heavy: {mass_kg:.1f} kg: {g.name} holds {g.holding_force_N:.0f} N, less than "
                f"{rules.holding_safety:g} × its {share_N:.0f} N share"
            )
    return None


def curvature_fault(gripper: GripperSpec, kappa_along: float, kappa_across: float, length_mm: float, rules: AssignSpec) -> str | None:
    """``kappa_*`` (1/mm): normal curvature of the form along and across the gripper; ``length_mm`` held."""
    if gripper.deformable:
        if gripper.min_bend_radius_mm is not None and kappa_along * gripper.min_bend_radius_mm > 1.0 + 1e-9:
            return (
                f"too curved: the form bends at R {1 / kappa_along:.0f} mm along {gripper.name}, tighter than its "
                f"{gripper.min_bend_radius_mm:.0f} mm"
            )
    else:
        span = min(length_mm, gripper.length_mm)
        gap = span**2 * kappa_along / 8
        if gap > rules.gap_mm:
            return f"too curved: rigid {gripper.name} leaves a {gap:.0f} mm gap over the curved ply (allowed {rules.gap_mm:g} mm)"
    gap = gripper.width_mm**2 * kappa_across / 8
    if gap > rules.gap_mm:
        return f"too curved: {gripper.name} is too wide for the curvature across it ({gap:.1f} mm gap)"
    return None
