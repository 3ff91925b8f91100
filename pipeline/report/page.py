"""The review page: one self-contained HTML document built from a run's artifacts.

No network: inline CSS, inline SVG, a few lines of vanilla JS (hovering a
ply highlights it in every figure and table). The video is referenced by its
file name, beside the page. Sections whose artifacts are absent say which
command makes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from pipeline.artifacts import (
    AssignmentArtifact,
    ComparisonArtifact,
    DependenciesArtifact,
    PlanArtifact,
    PliesArtifact,
    SimulationArtifact,
)
from pipeline.cell.model import ToleranceSpec
from pipeline.report.clearance import clearance_svg
from pipeline.report.gantt import gantt_legend, gantt_svg
from pipeline.report.hasse import hasse_svg
from pipeline.report.moldmap import error_map_svg, mold_map_svg, mold_steps_svg
from pipeline.report.order import Placement, placements
from pipeline.report.svg import esc, fmt, ink_on, order_colour, order_scale
from pipeline.report.tables import (
    approach_key,
    collisions_table,
    materials_table,
    comparison_chart,
    comparison_table,
    gap,
    overruns_table,
    ply_rows,
    ply_table,
    reference_sentence,
    results_of,
)


@dataclass(frozen=True)
class Source:
    """A file the page was made from, as the page lists it."""

    name: str  # relative to the run folder
    sha256: str
    schema: Optional[str] = None
    producer: Optional[str] = None  # "stage version"


@dataclass
class Stop:
    """Where and why a run stopped early: the stage, its exit status, its one line, and each ply
    that caused it with its reason (an infeasible assignment's plies)."""

    stage: str
    exit_code: int
    line: str
    plies: dict[str, str] = field(default_factory=dict)


@dataclass
class RunArtifacts:
    """Everything present in a run folder, loaded and checked; ``plies`` is None only when the run
    stopped at parse."""

    run: str  # how the run folder is named in commands on the page
    plies: Optional[PliesArtifact]
    dependencies: Optional[DependenciesArtifact] = None
    assignment: Optional[AssignmentArtifact] = None
    plan: Optional[PlanArtifact] = None
    comparison: Optional[ComparisonArtifact] = None
    plans: dict[str, PlanArtifact] = field(default_factory=dict)  # plans/<stem>.json by stem
    simulation: Optional[SimulationArtifact] = None
    video: Optional[str] = None  # the video's file name, when the file is beside the page
    sources: list[Source] = field(default_factory=list)
    stopped: Optional[Stop] = None


def _missing(what: str, command: str) -> str:
    return f'<p class="missing">{esc(what)}: run <code>{esc(command)}</code></p>'


def _banner(run: RunArtifacts) -> str:
    """The page's first lines: where the run stopped, or the simulation's verdict."""
    if run.stopped is not None:
        stop = run.stopped
        listing = "".join(f"<li><b>{esc(name)}</b>: {esc(reason)}</li>" for name, reason in stop.plies.items())
        return (f'<section id="verdict" class="verdict bad"><h2>Stopped at {esc(stop.stage)} (exit {stop.exit_code})'
                f"</h2><p>{esc(stop.line)}</p>{f'<ul>{listing}</ul>' if listing else ''}"
                "<p>The page shows what the run has so far.</p></section>")
    verdict = run.simulation.verdict if run.simulation else None
    if verdict is None:
        return ""
    if verdict.status == "ok":
        return ('<section id="verdict" class="verdict good"><h2>Verdict: ok</h2><p>Every ply landed within the'
                " cell's tolerances; no collision, breakaway or overrun.</p></section>")
    reasons = "".join(f"<li><b>{esc(r.kind)}</b>{f' {esc(r.ply)}' if r.ply else ''}: {esc(r.detail)}</li>"
                      for r in verdict.reasons)
    return (f'<section id="verdict" class="verdict bad"><h2>Verdict: failed ({len(verdict.reasons)} reasons)</h2>'
            f"<ul>{reasons}</ul></section>")


def _stopped_at_parse(run: RunArtifacts, generated: str) -> str:
    return PAGE.format(title=esc("layup review — plybook refused"), css=CSS, js=JS, part="plybook refused",
                       plybook="—", run=esc(run.run), generated=esc(generated), nav="",
                       body=_banner(run) + _sources(run))


def render_page(run: RunArtifacts, generated: str) -> str:
    """The whole page as a string; ``generated`` is the time stamp shown in the header."""
    plies = run.plies
    if plies is None:
        return _stopped_at_parse(run, generated)
    plan = run.plan
    placed = placements(plan) if plan else []
    if placed:
        rank = {p.ply: p.rank for p in placed}
        rank_caption = "placed"
    else:  # no schedule yet: colour by layer so the figures still read
        rank = {p.name: p.index for p in plies.plies}
        rank_caption = "layer"
    robots = run.assignment.robots if run.assignment else []

    sections = [
        _banner(run),
        _summary(run, placed),
        _schedule(run, rank, robots, placed),
        _comparison(run),
        _order(run, rank, placed),
        _mold(run, rank, rank_caption, placed),
        _ply_section(run, placed),
        _simulation(run),
        _sources(run),
    ]
    nav = "".join(f'<a href="#{anchor}">{title}</a>' for anchor, title in NAV)
    return PAGE.format(
        title=esc(f"layup review — {plies.part}"),
        css=CSS,
        js=JS,
        part=esc(plies.part),
        plybook=esc(plies.plybook),
        run=esc(run.run),
        generated=esc(generated),
        nav=nav,
        body="\n".join(sections),
    )


NAV = [
    ("summary", "Summary"),
    ("schedule", "Gantt"),
    ("comparison", "Approaches"),
    ("order", "Order"),
    ("mold", "Mold map"),
    ("plies", "Plies"),
    ("simulation", "Simulation"),
    ("sources", "Sources"),
]


# --------------------------------------------------------------------------- sections


def _card(label: str, value: str, sub: str = "", level: str = "") -> str:
    return (f'<div class="card {level}"><div class="label">{label}</div><div class="value">{value}</div>'
            f'<div class="sub">{sub}</div></div>')


def _summary(run: RunArtifacts, placed: list[Placement]) -> str:
    plies, plan, sim = run.plies, run.plan, run.simulation
    cards = []
    infeasible = [p.name for p in run.assignment.plies if p.infeasible_reason] if run.assignment else []
    area = sum(p.area_m2 for p in plies.plies)
    cards.append(_card("plies", str(len(plies.plies)), f"{fmt(area)} m² in total" +
                       (f"; {len(infeasible)} infeasible" if infeasible else ""), "bad" if infeasible else ""))
    if plan:
        per_unit = plan.seconds_per_unit()
        seconds = f" = {fmt(plan.makespan * per_unit)} s" if per_unit and plan.makespan and plan.time_unit == "step" else ""
        cards.append(_card("makespan", f"{fmt(plan.makespan)} {esc(plan.time_unit)}",
                           f"{esc(plan.approach)} ({esc(plan.planner)}){seconds}"))
        plan_gap = gap(plan.makespan, plan.lower_bound)
        cards.append(_card("gap to lower bound", "—" if plan_gap is None else f"{plan_gap:.1%}",
                           f"bound {fmt(plan.lower_bound)}; {esc(plan.status)}",
                           "good" if plan_gap == 0 else ""))
        cards.append(_card("solve time", f"{plan.solve_seconds:.2f} s", f"{len(placed)} plies placed"))
    else:
        cards.append(_card("schedule", "—", "not planned yet"))
    if sim:
        worst, sag = sim.worst("placement"), sim.worst("sag")
        breakaways = [o.name for o in sim.plies if o.breakaway]
        cards.append(_card("process simulated", f"{fmt(sim.process_seconds)} s",
                           f"{len(sim.plies)} of {len(plies.plies)} plies, in {fmt(sim.wall_seconds)} s wall",
                           "warn" if len(sim.plies) < len(plies.plies) else ""))
        if worst:
            cards.append(_card("worst placement error", f"{worst.placed.max:.1f} mm",
                               esc(f"{worst.name} (on the plies under it)")))
        if sag:
            cards.append(_card("worst sag", f"{sag.max_sag_mm:.1f} mm", esc(sag.name)))
        cards.append(_card("breakaways", str(len(breakaways)), esc(", ".join(breakaways)) or "none",
                           "bad" if breakaways else "good"))
        cards.append(_card("collisions", str(len(sim.collisions)), "", "bad" if sim.collisions else "good"))
        cards.append(_card("slot overruns", str(len(sim.overruns)), "", "warn" if sim.overruns else "good"))
    else:
        cards.append(_card("simulation", "—", "not simulated yet"))
    warnings = "".join(f"<li>{esc(w)}</li>" for w in plies.warnings + (run.assignment.warnings if run.assignment else []))
    warnings += "".join(
        f"<li>ply {esc(p.name)}: {esc(p.infeasible_reason)}</li>"
        for p in (run.assignment.plies if run.assignment else []) if p.infeasible_reason
    )
    notes = f'<ul class="warnings">{warnings}</ul>' if warnings else ""
    return f'<section id="summary"><h2>Summary</h2><div class="cards">{"".join(cards)}</div>{notes}</section>'


def _schedule(run: RunArtifacts, rank: dict, robots: list[str], placed: list[Placement]) -> str:
    head = '<section id="schedule"><h2>Schedule — Gantt chart of the robot team</h2>'
    plan = run.plan
    if plan is None:
        return head + _missing("not planned yet", f"layup plan {run.run}") + "</section>"
    if not plan.actions:
        return head + f'<p class="missing">no schedule: the {esc(plan.approach)} plan is {esc(plan.status)}</p></section>'
    per_unit = plan.seconds_per_unit()
    unit_note = (f"1 {esc(plan.time_unit)} = {fmt(per_unit)} s (the cell's step)"
                 if per_unit and plan.time_unit == "step" else f"times in {esc(plan.time_unit)}")
    facts = (f'<p class="facts">{esc(plan.approach)} plan by {esc(plan.planner)}: {esc(plan.status)},'
             f" makespan {fmt(plan.makespan)} {esc(plan.time_unit)}, {len(plan.actions)} actions, {unit_note}."
             " Hover a bar for its ply, robots, option and times.</p>" + _safety(plan))
    overruns, events = {}, []
    if run.simulation is not None:
        overruns = {o.action: f"needed {fmt(o.needed_s)} s of a {fmt(o.slot_s)} s slot" for o in run.simulation.overruns}
        if per_unit:
            events = [(c.time / per_unit, f"collision at {fmt(c.time)} s: {' ↔ '.join(c.bodies)}")
                      for c in run.simulation.collisions]
    chart = gantt_svg(plan, rank, robots=robots, id_prefix="main", overruns=overruns, events=events,
                      held=plan.held_back)
    scale = (f'<svg class="scale-only" viewBox="0 0 520 30" width="520" height="30">'
             f'{order_scale(4, 2, 300, len(rank), "gantt-scale", "placed")}</svg>')
    others = []
    for stem, other in sorted(run.plans.items(), key=lambda item: approach_key(item[1].approach)):
        if other.approach == plan.approach and other.makespan == plan.makespan and len(other.actions) == len(plan.actions):
            continue  # the same plan as plan.json
        if not other.actions:
            continue
        other_rank = {p.ply: p.rank for p in placements(other)}
        others.append(f"<details><summary>Gantt of the {esc(other.approach)} plan (plans/{esc(stem)}.json):"
                      f" makespan {fmt(other.makespan)} {esc(other.time_unit)}, {esc(other.status)}</summary>"
                      f'{gantt_svg(other, other_rank, robots=robots, id_prefix="plan-" + str(len(others)))}</details>')
    legend = gantt_legend(overruns=bool(overruns), events=bool(events), held=bool(plan.held_back))
    return head + facts + legend + f'<div class="figure">{chart}{scale}</div>' + "".join(others) + "</section>"


def _safety(plan) -> str:
    """What keeping the robots apart costs: the conflicts, the unconstrained optimum, the held-back starts."""
    if plan.clearance_mm is None:
        return ""
    unit = esc(plan.time_unit)
    text = (f"The robots keep {fmt(plan.clearance_mm)} mm apart: {plan.conflicts} conflicts between their motions"
            " (conflicts.json) hold in this plan")
    free = plan.unconstrained_optimum
    if free is not None and plan.makespan is not None:
        price = gap(plan.makespan, free.makespan)
        text += (f"; without them the optimum is {fmt(free.makespan)} {unit} ({esc(free.status)}),"
                 f" {'' if price is None else f'{price:+.1%} for this plan'}")
    if plan.makespan_unconstrained is not None:
        text += f"; the same plan without them would take {fmt(plan.makespan_unconstrained)} {unit}"
    if plan.held_back:
        text += f". Hatched red on the chart: {len(plan.held_back)} starts the conflicts hold back"
    return f'<p class="facts">{text}.</p>'


def _comparison(run: RunArtifacts) -> str:
    head = '<section id="comparison"><h2>Approaches compared</h2>'
    results = results_of(run.plan, run.comparison.results if run.comparison else [])
    if not results:
        return head + _missing("not planned yet", f"layup plan {run.run} --compare") + "</section>"
    per_unit = run.plan.seconds_per_unit() if run.plan else None
    note = "" if run.comparison else _missing("only one approach planned", f"layup plan {run.run} --compare")
    chosen = run.plan.approach if run.plan else None
    return (head + reference_sentence(results, len(run.plies.plies)) + comparison_table(results, chosen, per_unit)
            + f'<div class="figure">{comparison_chart(results)}</div>' + note + "</section>")


def _order(run: RunArtifacts, rank: dict, placed: list[Placement]) -> str:
    out = ['<section id="order"><h2>Placement order and Hasse diagram</h2>']
    if placed:
        count = len(placed)
        chips = []
        for p in placed:
            fill = order_colour(p.rank, count)
            chips.append(f'<li data-ply="{esc(p.ply)}" style="background:{fill};color:{ink_on(fill)}"'
                         f' title="{esc(p.ply)}: t {fmt(p.start)}–{fmt(p.end)}, {esc(" + ".join(p.robots))}">'
                         f"<b>{p.rank + 1}</b> {esc(p.ply)} <small>{esc('+'.join(p.robots))}</small></li>")
        out.append(f'<h3>Ply order (as the plan places them)</h3><ol class="chips">{"".join(chips)}</ol>')
    else:
        out.append(_missing("no placement order yet", f"layup plan {run.run}"))
    out.append("<h3>Hasse diagram (j to the right of i: j may follow i directly)</h3>")
    if run.dependencies:
        note = "" if placed else '<p class="sub">coloured by layer until a plan exists</p>'
        out.append(f'<div class="figure scroll">{hasse_svg(run.dependencies, rank)}</div>{note}')
    else:
        out.append(_missing("no dependencies.json", f"layup parse PLYBOOK -o {run.run}"))
    out.append("</section>")
    return "".join(out)


def _side(surface) -> str:
    """The plies' side of the tool, drawn as a cross-section, with what each source of evidence said."""
    if surface.side is None:
        return ""
    outside = surface.side in ("outside", "up")
    if surface.kind == "cylinder":
        tool = "M20,30 A90,90 0 0,0 200,30"          # a trough's section; the plies on its inside or outside
        plies = "M28,26 A82,82 0 0,0 192,26" if not outside else "M12,34 A98,98 0 0,0 208,34"
        tool_label = "concave: inside" if not outside else "convex: outside"
    else:
        tool, tool_label = "M20,70 L200,70", f"plane: plies {'above' if outside else 'below'}"
        plies = "M20,62 L200,62" if outside else "M20,78 L200,78"
    svg = (f'<svg class="side" viewBox="0 0 220 150" width="220" height="150" role="img"'
           f' aria-label="the plies lie {esc(surface.side)}"><path d="{tool}" fill="none" stroke="#5e6b78"'
           f' stroke-width="6"/><path d="{plies}" fill="none" stroke="#c65b00" stroke-width="3"/>'
           f'<text x="110" y="146" text-anchor="middle" font-size="11">{esc(tool_label)} (plies orange)</text></svg>')
    how = "stated with --side" if surface.side_stated else f"decided from {', '.join(surface.side_sources) or '—'}"
    rows = "".join(f"<li><b>{esc(name)}</b>: {esc(e.says or 'no evidence')} ({e.plies} plies"
                   f"{'; other side: ' + esc(', '.join(e.odd_plies)) if e.odd_plies else ''})</li>"
                   for name, e in surface.side_evidence.items())
    return (f'<div class="figure side-figure">{svg}<div><p class="facts">The plies lie <b>{esc(surface.side)}</b>,'
            f" {esc(how)}.</p><ul>{rows}</ul></div></div>")


def _faults(run: RunArtifacts) -> dict[str, str]:
    """Each ply no gripper option takes, with its reason (from the assignment, or from where the run stopped)."""
    faults = {p.name: p.infeasible_reason for p in run.assignment.plies if p.infeasible_reason} if run.assignment else {}
    if run.stopped is not None:
        faults.update(run.stopped.plies)
    return faults


def _fault_list(run: RunArtifacts) -> str:
    faults = _faults(run)
    if not faults:
        return ""
    rows = "".join(f"<li><b>{esc(name)}</b>: {esc(reason)}</li>" for name, reason in faults.items())
    return f'<p class="facts">Drawn red and dashed: the plies no gripper option takes.</p><ul class="faults">{rows}</ul>'


def _mold(run: RunArtifacts, rank: dict, caption: str, placed: list[Placement]) -> str:
    surface = run.plies.tool_surface
    what = (f"cylinder r = {fmt(surface.radius_mm, 4)} mm, {'concave' if surface.concave else 'convex'},"
            " unrolled and seen from the plies' side" if surface.kind == "cylinder" else "plane")
    colour = "the placement order" if placed else "layer (no plan yet)"
    if placed:
        unit = run.plan.time_unit
        sequence = [p.ply for p in placed]
        captions = {p.ply: f"{' + '.join(p.robots)} · t {fmt(p.start)}–{fmt(p.end)} {unit}" for p in placed}
    else:
        by_layer = sorted(run.plies.plies, key=lambda p: p.index)
        sequence = [p.name for p in by_layer]
        captions = {p.name: f"layer {p.index + 1} · {p.material} · {fmt(p.direction_deg)}°" for p in by_layer}
    return ('<section id="mold"><h2>Mold map</h2>'
            f'<p class="facts">Every ply in the form on the tool surface ({esc(what)}), outlined in the colour of'
            f" {colour}; a label sits where a ply shows from above and the label fits. Hover for details.</p>"
            f"{_side(run.plies.tool_surface)}"
            f'<div class="figure">{mold_map_svg(run.plies, rank, rank_caption=caption, faults=_faults(run))}</div>'
            f"{_fault_list(run)}"
            f"<h3>Step by step ({'placement order' if placed else 'by layer, no plan yet'})</h3>"
            f'<div class="figure">{mold_steps_svg(run.plies, sequence, captions)}</div>{_error_map(run)}</section>')


def _error_map(run: RunArtifacts) -> str:
    """The simulated placement error on the mold map, where the simulation recorded settled nodes."""
    sim = run.simulation
    settled = {o.name: o.settled_nodes_3d for o in (sim.plies if sim else []) if o.settled_nodes_3d}
    if not settled:
        return ""
    below = {o.name: o.stack_below_mm for o in sim.plies if o.stack_below_mm is not None}
    limit = ToleranceSpec().placement_max_mm  # the default worst-node tolerance (the page reads no cell)
    return ("<h3>Placement error on the mold</h3><p class=\"facts\">Each node against where it belongs on the"
            " plies laid under it (its Mesh_3D node on the tool, raised by them and half its own thickness).</p>"
            f'<div class="figure">{error_map_svg(run.plies, settled, limit, below)}</div>')


def _ply_section(run: RunArtifacts, placed: list[Placement]) -> str:
    unit = run.plan.time_unit if run.plan else ""
    rows = ply_rows(run.plies, {p.ply: p for p in placed}, run.assignment, run.simulation)
    notes = []
    if run.assignment is None:
        notes.append(_missing("not assigned yet", f"layup assign {run.run}"))
    if run.simulation is None:
        notes.append(_missing("not simulated yet", f"layup simulate {run.run}"))
    return ('<section id="plies"><h2>Plies</h2><p class="facts">Worst rows are flagged: highest placement error and'
            " sag, any breakaway, strain over the material's limit, collisions, no gripper option. A figure marked"
            " <sup class=\"estimate\">est.</sup> rests on estimated material properties (hover for the rules).</p>"
            + "".join(notes)
            + f'<div class="scroll">{ply_table(rows, run.plies, unit, run.simulation is not None)}</div>'
            + "<h3>Materials</h3><p class=\"facts\">Each property from the plybook, a library, or an estimate"
            " (hover a value for its source; <code>layup materials RUN</code> lists them).</p>"
            + f'<div class="scroll">{materials_table(run.plies)}</div></section>')


def _simulation(run: RunArtifacts) -> str:
    head = '<section id="simulation"><h2>Simulation</h2>'
    sim = run.simulation
    if sim is None:
        return head + _missing("not simulated yet", f"layup simulate {run.run}") + "</section>"
    lapse = f", time lapse {fmt(sim.time_lapse)}×" if sim.time_lapse else ""
    out = [head, f'<p class="facts">{fmt(sim.process_seconds)} s of process simulated in {fmt(sim.wall_seconds)} s'
                 f"{lapse}.</p>"]
    if run.video:
        out.append(f'<video controls preload="metadata" src="{esc(run.video)}"></video>')
    elif sim.video:
        out.append(f'<p class="missing">the video {esc(sim.video)} is not beside this page</p>')
    else:
        out.append(_missing("no video: simulated with --no-video", f"layup simulate {run.run}"))
    if sim.robot_clearance:
        clearance = run.plan.clearance_mm if run.plan and run.plan.clearance_mm is not None else None
        out.append("<h3>Robot clearance over time</h3>" + f'<div class="figure">{clearance_svg(sim, clearance)}</div>')
    out.append("<h3>Collisions</h3>" + collisions_table(sim.collisions, run.plan))
    out.append("<h3>Slot overruns</h3>" + overruns_table(sim, run.plan))
    out.append("</section>")
    return "".join(out)


def _sources(run: RunArtifacts) -> str:
    rows = "".join(
        f'<tr><td><code>{esc(s.name)}</code></td><td>{esc(s.schema or "")}</td><td>{esc(s.producer or "")}</td>'
        f'<td><code title="{esc(s.sha256)}">{esc(s.sha256[:16])}…</code></td></tr>'
        for s in run.sources
    )
    return ('<section id="sources"><h2>Made from</h2><table class="sources"><thead><tr><th>file</th><th>schema</th>'
            f"<th>made by</th><th>sha256</th></tr></thead><tbody>{rows}</tbody></table></section>")


# --------------------------------------------------------------------------- template

PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title}</title>
<style>{css}</style>
</head>
<body>
<header>
<h1>{part}</h1>
<p class="sub">plybook <code>{plybook}</code> · run <code>{run}</code> · page made {generated}</p>
<nav>{nav}</nav>
</header>
<main>
{body}
</main>
<script>{js}</script>
</body>
</html>
"""

CSS = """
:root { --ink:#1d232b; --muted:#5e6b78; --line:#d8dde3; --bg:#f5f7f9; --good:#1a7f37; --warn:#b35900; --bad:#c62828;
  --info:#0b5cad; font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; }
body { margin:0; color:var(--ink); background:var(--bg); font-size:14px; line-height:1.45; }
header { background:#1f2a36; color:#fff; padding:14px 28px 0; }
header h1 { margin:0; font-size:22px; }
header .sub { color:#c3ccd6; margin:4px 0 8px; }
header code { color:#fff; }
nav { display:flex; gap:2px; flex-wrap:wrap; }
nav a { color:#dfe6ee; text-decoration:none; padding:6px 12px; border-radius:6px 6px 0 0; }
nav a:hover { background:var(--bg); color:var(--ink); }
main { padding:10px 28px 40px; max-width:1500px; }
section { background:#fff; border:1px solid var(--line); border-radius:8px; padding:12px 20px 16px; margin:16px 0; }
h2 { font-size:18px; margin:4px 0 10px; }
h3 { font-size:14px; margin:14px 0 6px; color:var(--muted); text-transform:uppercase; letter-spacing:.04em; }
.sub { color:var(--muted); font-size:12px; }
.facts { color:var(--muted); margin:0 0 8px; }
.side-figure { display:flex; gap:16px; align-items:center; }
sup.estimate { color:var(--warn); font-size:10px; cursor:help; }
.verdict { border-left:6px solid var(--good); background:#eef8f0; padding:8px 14px; margin:10px 0; }
.verdict.bad { border-left-color:var(--bad); background:#fdecec; }
.verdict h2 { margin:2px 0 6px; }
.missing { background:#fff8e1; border-left:4px solid #f0b400; padding:6px 10px; margin:6px 0; }
.good-note { color:var(--good); }
.cards { display:grid; grid-template-columns:repeat(auto-fill, minmax(170px, 1fr)); gap:10px; }
.card { border:1px solid var(--line); border-radius:8px; padding:8px 12px; border-top:4px solid var(--info); }
.card.good { border-top-color:var(--good); } .card.warn { border-top-color:var(--warn); }
.card.bad { border-top-color:var(--bad); }
.card .label { color:var(--muted); font-size:12px; text-transform:uppercase; letter-spacing:.04em; }
.card .value { font-size:22px; font-weight:600; }
.warnings { color:var(--warn); }
table { border-collapse:collapse; width:100%; font-size:13px; }
table.collisions, table.overruns, table.sources { width:auto; min-width:50%; }
th, td { border-bottom:1px solid var(--line); padding:4px 8px; text-align:left; vertical-align:top; }
thead th { background:#eef1f4; position:sticky; top:0; font-weight:600; }
td.num { text-align:right; font-variant-numeric:tabular-nums; white-space:nowrap; }
tr.chosen { background:#eef5ff; }
tr.warn { background:#fff6ec; } tr.bad { background:#fdecec; }
tr.hl, li.hl { outline:2px solid #111; }
.badge { display:inline-block; font-size:11px; padding:0 6px; border-radius:8px; color:#fff; background:var(--muted);
  font-weight:600; white-space:nowrap; }
.badge.good { background:var(--good); } .badge.ok { background:#4a7d4f; } .badge.warn { background:var(--warn); }
.badge.bad { background:var(--bad); } .badge.info { background:var(--info); }
.reference { background:#f0f4f8; border-left:4px solid var(--info); padding:6px 10px; }
.figure { margin:6px 0; } .scroll { overflow-x:auto; }
svg text { font-size:11px; fill:var(--ink); }
svg .tick { font-size:11px; fill:var(--muted); } svg .tick.strong { fill:var(--ink); font-weight:600; }
svg .tick.sec { fill:#8a96a3; }
svg .grid { stroke:#e3e7eb; stroke-width:1; }
svg .lane-bg { fill:#f6f8fa; stroke:#e3e7eb; }
svg .lane-label { font-size:13px; font-weight:600; }
svg .bar-label { font-size:11px; pointer-events:none; }
svg .makespan { stroke:#c62828; stroke-width:1.5; }
svg .bound { stroke:#0b5cad; stroke-width:1.5; stroke-dasharray:5 3; }
svg .link { stroke:#222; stroke-width:2; }
.legend { display:flex; flex-wrap:wrap; gap:4px 18px; color:var(--muted); font-size:12px; margin:4px 0 0 6.5%; }
.legend span { display:inline-flex; align-items:center; gap:6px; }
svg .bar.overrun rect { stroke:#c62828; stroke-width:3; stroke-dasharray:none; }
svg .event path { fill:#c62828; stroke:#fff; stroke-width:.8; }
svg .bar.hl rect { stroke:#000; stroke-width:2.5; }
svg .edge { fill:none; stroke:#8a96a3; stroke-width:1.3; }
svg .node-label { font-size:11px; pointer-events:none; }
svg .node.hl rect { stroke-width:3; }
svg .mold { fill:#fbfbfc; stroke:#c9d0d7; }
svg .ply polygon { fill-opacity:.07; stroke-width:1.6; stroke-linejoin:round; }
svg.steps .done { fill:#d5dbe1; stroke:#9aa5b1; stroke-width:.6; }
svg.steps .now { stroke:#111; stroke-width:1.2; fill-opacity:.92; }
svg.steps .step.hl .now { stroke-width:3; } svg .step-label { font-size:12px; font-weight:600; }
table.plies td, table.plies tbody th { white-space:nowrap; }
table.plies { font-size:12.5px; } table.plies th.ply { white-space:normal; min-width:7em; max-width:16em; } table.plies th, table.plies td { padding:3px 6px; }
svg .ply.hl polygon { fill-opacity:.65; stroke:#000; stroke-width:2.5; }
svg .ply-label { font-size:10.5px; font-weight:600; paint-order:stroke; stroke:#fff; stroke-width:3px; }
svg .cbar { fill:#6b8fb8; } svg .cbar.optimal { fill:#1a7f37; } svg .cbar.timeout { fill:#b35900; }
ol.chips { list-style:none; display:flex; flex-wrap:wrap; gap:4px; padding:0; margin:0; }
ol.chips li { padding:2px 8px; border-radius:10px; font-size:12px; }
ol.chips small { opacity:.8; }
details { margin:8px 0; } summary { cursor:pointer; color:var(--info); }
video { width:100%; max-width:960px; background:#000; border-radius:6px; }
code { font-family: ui-monospace, "DejaVu Sans Mono", monospace; font-size:12px; }
"""

JS = """
(function () {
  var current = null;
  document.addEventListener('mouseover', function (event) {
    var el = event.target.closest ? event.target.closest('[data-ply]') : null;
    var name = el ? el.getAttribute('data-ply') : null;
    if (name === current) return;
    current = name;
    document.querySelectorAll('.hl').forEach(function (n) { n.classList.remove('hl'); });
    if (name === null) return;
    document.querySelectorAll('[data-ply]').forEach(function (n) {
      if (n.getAttribute('data-ply') === name) n.classList.add('hl');
    });
  });
})();
"""
