"""The page's tables and the comparison chart: approaches, plies, collisions, overruns.

Each function returns an HTML fragment; every string from an artifact is escaped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Optional, Sequence

import numpy as np

from pipeline.artifacts import (
    APPROACHES,
    MaterialProps,
    worst_outcome,
    ApproachResult,
    AssignmentArtifact,
    Collision,
    Option,
    PlanArtifact,
    PliesArtifact,
    PlyOutcome,
    SimulationArtifact,
)
from pipeline.report.order import Placement, active_at
from pipeline.report.svg import clip_text, esc, fmt, ticks

REFERENCE = {
    "plies": 23,
    "sequential": 103,
    "parallel": 82,
    "planner_minutes": 30,
}
"""The published toolchain's figures (sequential vs parallel PDDL model, ENHSP) that our comparison is held against."""


def approach_key(name: str) -> tuple[int, str]:
    return (APPROACHES.index(name) if name in APPROACHES else len(APPROACHES), name)


def gap(makespan: Optional[float], bound: Optional[float]) -> Optional[float]:
    """Relative gap of a makespan above its lower bound (0.1 = 10 %); None when either is unknown."""
    if makespan is None or bound is None or bound <= 0:
        return None
    return (makespan - bound) / bound


def results_of(plan: Optional[PlanArtifact], results: Sequence[ApproachResult]) -> list[ApproachResult]:
    """The comparison's results in the contract's order (traditional, simple, parallel,
    temporal, optimal), or the single plan as one result."""
    if results:
        return sorted(results, key=lambda r: approach_key(r.approach))
    if plan is None:
        return []
    return [
        ApproachResult(
            approach=plan.approach,
            planner=plan.planner,
            status=plan.status,
            makespan=plan.makespan,
            makespan_as_planned=plan.makespan_as_planned,
            lower_bound=plan.lower_bound,
            solve_seconds=plan.solve_seconds,
            time_unit=plan.time_unit,
            makespan_unconstrained=plan.makespan_unconstrained,
        )
    ]


def _status(status: str) -> str:
    kind = {"optimal": "good", "solved": "ok", "timeout": "warn", "unsolvable": "bad"}.get(status, "warn")
    return f'<span class="badge {kind}">{esc(status)}</span>'


def _laid_figures(o) -> str:
    """The laid ply's other figures under its placement error: fibre deviation, wrinkle, slide."""
    parts = []
    if o.fibre_deviation_deg is not None:
        parts.append(f"fibre ≤ {o.fibre_deviation_deg.max:.1f}°")
    if o.wrinkle_mm is not None:
        parts.append(f"wrinkle {o.wrinkle_mm:.1f} mm")
    if o.slide_mm is not None:
        parts.append(f"slide {o.slide_mm:.1f} mm")
    return f'<br><span class="sub">{", ".join(parts)}</span>' if parts else ""


def comparison_table(results: Sequence[ApproachResult], chosen: Optional[str], per_unit: Optional[float]) -> str:
    """Makespan, solve time, status, lower bound and gap of each approach; ``chosen`` is plan.json's."""
    base = next((r.makespan for r in results if r.approach == "traditional" and r.makespan), None)
    best_bound = max((r.lower_bound for r in results if r.lower_bound is not None), default=None)
    rows = []
    for r in results:
        if base is None or r.makespan is None:
            vs = ""
        else:
            vs = "base" if r.approach == "traditional" else f"{(r.makespan - base) / base:+.0%}"
        seconds = (f' <span class="sub">= {fmt(r.makespan * per_unit)} s</span>'
                   if per_unit is not None and r.makespan is not None and r.time_unit == "step" else "")
        own_gap = gap(r.makespan, r.lower_bound)
        best_gap = gap(r.makespan, best_bound)
        gap_text = "—" if own_gap is None else f"{own_gap:.1%}"
        if best_gap is not None and best_bound != r.lower_bound:
            gap_text += f' <span class="sub">({best_gap:.1%} to the best bound {fmt(best_bound)})</span>'
        if best_gap is not None and best_gap < -1e-9:  # a schedule shorter than a proven bound: one of them is wrong
            gap_text += ' <span class="badge bad">below the bound: check</span>'
        planned = ("" if r.makespan_as_planned in (None, r.makespan)
                   else f' <span class="sub">(as planned {fmt(r.makespan_as_planned)})</span>')
        free = ("—" if r.makespan_unconstrained is None
                else f"{fmt(r.makespan_unconstrained)} {esc(r.time_unit)}")
        chosen_badge = '<span class="badge info" title="the plan in plan.json, the one simulated">chosen</span>'
        mark = f" {chosen_badge}" if r.approach == chosen else ""
        rows.append(
            f'<tr class="{"chosen" if r.approach == chosen else ""}"><th scope="row">{esc(r.approach)}{mark}</th>'
            f"<td>{esc(r.planner)}</td><td>{_status(r.status)}</td>"
            f'<td class="num">{fmt(r.makespan)} {esc(r.time_unit)}{seconds}{planned}</td>'
            f'<td class="num">{free}</td><td class="num">{vs}</td><td class="num">{fmt(r.lower_bound)}</td>'
            f'<td class="num">{gap_text}</td>'
            f'<td class="num">{r.solve_seconds:.2f} s</td><td>{esc(r.note or "")}</td></tr>'
        )
    return (
        '<table class="compare"><thead><tr><th>approach</th><th>planner</th><th>status</th><th>makespan</th>'
        '<th title="the same plan re-timed without the robots&#39; conflicts">without conflicts</th>'
        "<th>vs traditional</th><th>lower bound</th><th>gap to bound</th><th>solve time</th><th>note</th></tr></thead>"
        f"<tbody>{''.join(rows)}</tbody></table>"
    )


def comparison_chart(results: Sequence[ApproachResult]) -> str:
    """Horizontal bars of the makespans, with the best lower bound as a dashed line (SVG)."""
    solved = [r for r in results if r.makespan is not None]
    if not solved:
        return ""
    bound = max((r.lower_bound for r in results if r.lower_bound is not None), default=None)
    top = max(max(r.makespan for r in solved), bound or 0.0)
    label_w, chart_w, row_h = 110.0, 560.0, 24.0
    height = 16 + row_h * len(results) + 24
    x = lambda v: label_w + v / top * chart_w  # noqa: E731
    out = [f'<svg class="compare-chart" viewBox="0 0 {label_w + chart_w + 90:.0f} {height:.0f}" width="100%"'
           f' style="max-width:{label_w + chart_w + 90:.0f}px" role="img" aria-label="makespan of each approach">']
    for t in ticks(0, top, n=6):
        out.append(f'<line class="grid" x1="{x(t):.1f}" x2="{x(t):.1f}" y1="8" y2="{height - 22:.1f}"/>'
                   f'<text class="tick" x="{x(t):.1f}" y="{height - 8:.1f}" text-anchor="middle">{fmt(t)}</text>')
    for k, r in enumerate(results):
        y = 12 + k * row_h
        out.append(f'<text class="tick" x="{label_w - 8:.1f}" y="{y + 14:.1f}" text-anchor="end">{esc(r.approach)}</text>')
        if r.makespan is None:
            out.append(f'<text class="tick" x="{label_w + 4:.1f}" y="{y + 14:.1f}">{esc(r.status)}</text>')
            continue
        out.append(f'<rect class="cbar {esc(r.status)}" x="{label_w:.1f}" y="{y + 2:.1f}"'
                   f' width="{x(r.makespan) - label_w:.1f}"'
                   f' height="{row_h - 6:.1f}"><title>{esc(r.approach)}: {fmt(r.makespan)} {esc(r.time_unit)},'
                   f" {esc(r.status)}</title></rect>")
        out.append(f'<text class="tick" x="{x(r.makespan) + 5:.1f}" y="{y + 14:.1f}">{fmt(r.makespan)}</text>')
    if bound is not None:
        out.append(f'<line class="bound" x1="{x(bound):.1f}" x2="{x(bound):.1f}" y1="6" y2="{height - 22:.1f}"/>'
                   f'<text class="tick" x="{x(bound):.1f}" y="8" text-anchor="middle">lower bound {fmt(bound)}</text>')
    out.append("</svg>")
    return "".join(out)


def reference_sentence(results: Sequence[ApproachResult], n_plies: int) -> str:
    """The reference's sequential → parallel comparison next to ours (HTML sentence)."""
    ref = REFERENCE
    cut = (ref["sequential"] - ref["parallel"]) / ref["sequential"]
    text = [
        f"The published toolchain went from {ref['sequential']} time units (sequential) to {ref['parallel']}"
        f" (parallel, −{cut:.0%}) on its {ref['plies']}-ply part, its planner (ENHSP) running about"
        f" {ref['planner_minutes']} min."
    ]
    by = {r.approach: r for r in results if r.makespan is not None}
    seq = by.get("traditional") or by.get("simple")
    ours = [by[a] for a in ("parallel", "temporal", "optimal") if a in by]
    if seq and ours:
        best = min(ours, key=lambda r: (r.makespan, r.status != "optimal"))  # a proven optimum wins a tie
        slowest = max(results, key=lambda r: r.solve_seconds)
        ours_text = ", ".join(f"{esc(r.approach)} {fmt(r.makespan)}" for r in ours)
        text.append(
            f" Here, on {n_plies} plies: {esc(seq.approach)} {fmt(seq.makespan)} {esc(seq.time_unit)} → {ours_text}"
            f" (best −{(seq.makespan - best.makespan) / seq.makespan:.0%}, {esc(best.approach)});"
            f" the slowest planner call took {slowest.solve_seconds:.1f} s ({esc(slowest.approach)})."
        )
    elif results:
        text.append(f" Here, on {n_plies} plies, only {', '.join(esc(r.approach) for r in results)} was planned;"
                    " run the comparison for the same figures.")
    return "<p class=\"reference\">" + "".join(text) + "</p>"


# --------------------------------------------------------------------------- per-ply table


@dataclass(frozen=True)
class PlyRow:
    """What the per-ply table shows of one ply, gathered from every artifact present."""

    name: str
    layer: int
    placement: Optional[Placement]
    option: Optional[Option]
    option_id: Optional[str]
    robots: tuple[str, ...]
    infeasible: Optional[str]
    outcome: Optional[PlyOutcome]
    collisions: int
    strain_limit: Optional[float]


def spacing_mm(option: Option) -> Optional[float]:
    """Distance between a team's grip points in the flat ply (mm): the option's figure, else computed."""
    if option.spacing_mm is not None:
        return option.spacing_mm
    if len(option.grips) < 2:
        return None
    points = np.array([g.grip_point_2d for g in option.grips], dtype=float)
    return float(max(np.linalg.norm(a - b) for i, a in enumerate(points) for b in points[i + 1 :]))


def names_ply(body: str, ply: str) -> bool:
    """Does a collision body name the ply? Exact, or as one ``:``/``/``-separated part (``ply:P3``)."""
    return body == ply or ply in body.replace("/", ":").split(":")


def ply_rows(
    plies: PliesArtifact,
    placements: Mapping[str, Placement],
    assignment: Optional[AssignmentArtifact],
    simulation: Optional[SimulationArtifact],
) -> list[PlyRow]:
    outcomes = {o.name: o for o in simulation.plies} if simulation else {}
    rows = []
    for ply in plies.plies:
        placed = placements.get(ply.name)
        assigned = next((a for a in assignment.plies if a.name == ply.name), None) if assignment else None
        option = None
        if assigned and placed and placed.option:
            option = next((o for o in assigned.options if o.id == placed.option), None)
        robots = placed.robots if placed else (tuple(option.robots) if option else ())
        hits = sum(any(names_ply(b, ply.name) for b in c.bodies) for c in simulation.collisions) if simulation else 0
        rows.append(
            PlyRow(
                name=ply.name,
                layer=ply.index + 1,
                placement=placed,
                option=option,
                option_id=placed.option if placed else None,
                robots=robots,
                infeasible=assigned.infeasible_reason if assigned else None,
                outcome=outcomes.get(ply.name),
                collisions=hits,
                strain_limit=plies.material(ply.material).max_strain,
            )
        )
    return rows


def ply_table(rows: Sequence[PlyRow], plies: PliesArtifact, unit: str, simulated: bool) -> str:
    """The per-ply table, worst rows flagged: highest placement error, highest sag, breakaway, strain over the
    material's limit, collisions, infeasible."""
    measured = [r for r in rows if r.outcome]
    worst_error = worst_outcome([r.outcome for r in measured], "placement")
    worst_sag = worst_outcome([r.outcome for r in measured], "sag")
    info = {p.name: p for p in plies.plies}
    body = []
    for r in rows:
        ply = info[r.name]
        flags, level = [], ""
        o = r.outcome
        if r.infeasible:
            flags.append(("bad", "infeasible"))
        if o and o.breakaway:
            flags.append(("bad", "breakaway"))
        if o and r.strain_limit and o.max_strain > r.strain_limit:
            flags.append(("bad", "strain over limit"))
        if r.collisions:
            flags.append(("warn", f"{r.collisions} collision{'s' if r.collisions > 1 else ''}"))
        if o and worst_error is o and o.placed.max > 0:
            flags.append(("warn", "worst placement"))
        if o and worst_sag is o and o.max_sag_mm > 0:
            flags.append(("warn", "worst sag"))
        if any(kind == "bad" for kind, _ in flags):
            level = "bad"
        elif flags:
            level = "warn"
        placed = r.placement
        when = f"#{placed.rank + 1} <span class=\"sub\">t {fmt(placed.start)} {esc(unit)}</span>" if placed else "—"
        team = ' <span class="badge info">team</span>' if len(r.robots) > 1 else ""
        who = esc(" + ".join(r.robots)) + team if r.robots else ""
        if r.option:
            grippers = " / ".join(g.gripper for g in r.option.grips)
            option = f'<span title="option {esc(r.option.id)}">{who} <span class="sub">{esc(grippers)}</span></span>'
            spacing = fmt(spacing_mm(r.option), 4)
        else:
            option = who or esc(r.infeasible or "—")
            if r.option_id:
                option += f' <span class="sub">option {esc(r.option_id)}</span>'
            spacing = "—"
        material = plies.material(ply.material)
        mark = estimate_mark(material, MECHANICS)
        if o:
            strain = f"{o.max_strain:.2%}"
            if r.strain_limit:
                strain += f' <span class="sub">({o.max_strain / r.strain_limit:.0%})</span>'
            laid = _laid_figures(o)
            cells = (f'<td class="num">{o.max_sag_mm:.1f}{mark}</td><td class="num">{strain}{mark}</td>'
                     f'<td class="num">{o.placed.mean:.1f} / {o.placed.max:.1f}{mark}'
                     f'{laid}</td>'
                     f'<td>{"<b>yes</b>" if o.breakaway else "no"}{mark}</td>')
        else:
            cells = f'<td colspan="4" class="sub">{"not simulated" if simulated else "—"}</td>'
        badge = "".join(f' <span class="badge {kind}">{esc(text)}</span>' for kind, text in flags)
        body.append(
            f'<tr class="{level}" data-ply="{esc(r.name)}"><td class="num">{r.layer}</td>'
            f'<th scope="row" class="ply" title="{esc(r.name)}">{esc(clip_text(r.name, 160, 12))}{badge}</th>'
            f"<td>{when}</td><td>{esc(ply.material)}{estimate_mark(material, material.estimated)}"
            f" <span class=\"sub\">{fmt(ply.direction_deg)}°,"
            f" {esc(ply.curvature.class_)}</span></td><td class=\"num\">{fmt(ply.area_m2)}</td>"
            f"<td>{option}</td><td class=\"num\">{spacing}</td>{cells}"
            f'<td class="num">{r.collisions if o or r.collisions else "—"}</td></tr>'
        )
    return (
        '<table class="plies"><thead><tr><th>layer</th><th>ply</th><th>placed</th><th>material</th>'
        "<th>area m²</th><th>robots (grippers)</th><th>grip spacing mm</th><th>max sag mm</th>"
        "<th>max strain (of limit)</th><th>placement error on the plies below, mm mean / max</th><th>break&shy;away</th>"
        "<th>colli&shy;sions</th></tr></thead>"
        f"<tbody>{''.join(body)}</tbody></table>"
    )


# --------------------------------------------------------------------------- materials

MECHANICS = ("areal_weight_kg_m2", "thickness_mm", "bending_rigidity_Nm", "max_strain")
"""The properties the simulated figures (sag, strain, placement, breakaway) rest on."""
MATERIAL_COLUMNS = (("family", "handling"), ("architecture", "architecture"), ("areal_weight_kg_m2", "kg/m²"),
                    ("thickness_mm", "thickness mm"), ("air_permeable", "air-permeable"),
                    ("bending_rigidity_Nm", "bending rigidity N·m"), ("max_strain", "tear-away strain"))


def estimate_mark(material: MaterialProps, properties: Sequence[str]) -> str:
    """A mark (``est.``) naming which of ``properties`` of ``material`` are estimates; empty when none is."""
    estimated = [p for p in properties if p in material.estimated]
    if not estimated:
        return ""
    rules = "; ".join(f"{p}: {material.sources.get(p, 'estimate')}" for p in estimated)
    return f' <sup class="estimate" title="{esc(f"rests on estimates of {material.name}: {rules}")}">est.</sup>'


def materials_table(plies: PliesArtifact) -> str:
    """Every material with each property and where it came from; estimates marked."""
    head = "".join(f"<th>{esc(label)}</th>" for _, label in MATERIAL_COLUMNS)
    rows = []
    for m in plies.materials:
        cells = []
        for key, _ in MATERIAL_COLUMNS:
            value = getattr(m, key)
            shown = "unknown" if value is None else (fmt(value, 4) if isinstance(value, float) else str(value))
            source = m.sources.get(key, m.source)
            cells.append(f'<td title="{esc(source)}">{esc(shown)}{estimate_mark(m, [key])}</td>')
        rows.append(f'<tr><th scope="row">{esc(m.name)}</th>{"".join(cells)}</tr>')
    return (f'<table class="materials"><thead><tr><th>material</th>{head}</tr></thead>'
            f"<tbody>{''.join(rows)}</tbody></table>")


# --------------------------------------------------------------------------- simulation lists


def _what(action) -> str:
    ply = f" {action.ply}" if action.ply else ""
    return f"{action.kind}{ply} ({'+'.join(action.robots)})"


def collisions_table(collisions: Sequence[Collision], plan: Optional[PlanArtifact]) -> str:
    """Each collision with the actions running at that time (when the plan's seconds per unit are known)."""
    if not collisions:
        return '<p class="good-note">No collisions.</p>'
    per_unit = plan.seconds_per_unit() if plan else None
    rows = []
    for c in sorted(collisions, key=lambda c: c.time):
        running = ""
        if per_unit:
            running = ", ".join(_what(a) for a in active_at(plan, c.time / per_unit))
        rows.append(f'<tr><td class="num">{c.time:.2f}</td><td>{esc(" ↔ ".join(c.bodies))}</td>'
                    f"<td>{esc(running) or '—'}</td></tr>")
    return ('<table class="collisions"><thead><tr><th>time s</th><th>bodies</th><th>actions running</th></tr></thead>'
            f"<tbody>{''.join(rows)}</tbody></table>")


def overruns_table(simulation: SimulationArtifact, plan: Optional[PlanArtifact]) -> str:
    """Actions whose motion needed longer than the plan's slot."""
    if not simulation.overruns:
        return '<p class="good-note">No slot overruns: every motion fitted its planned slot.</p>'
    actions = {a.id: a for a in plan.actions} if plan else {}
    rows = []
    for o in sorted(simulation.overruns, key=lambda o: o.slot_s - o.needed_s):
        a = actions.get(o.action)
        what = _what(a) if a else ""
        rows.append(f'<tr><td>{esc(o.action)}</td><td>{esc(what)}</td><td class="num">{o.needed_s:.2f}</td>'
                    f'<td class="num">{o.slot_s:.2f}</td><td class="num">{o.needed_s - o.slot_s:+.2f}</td></tr>')
    return ('<table class="overruns"><thead><tr><th>action</th><th>what</th><th>needed s</th><th>slot s</th>'
            f"<th>over by s</th></tr></thead><tbody>{''.join(rows)}</tbody></table>")
