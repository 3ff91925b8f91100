"""Maps of the mold: every ply's 3-D contour unrolled onto the tool surface (inline SVG).

The unroll is ``pipeline.geometry.surface.unroll``; the map puts the tool
axis (cylinder, in the part frame's coordinate along it) or the first in-plane
direction (plane) to the right and is seen from the side the plies lie on (the
inside of a concave tool, the outside of a convex one), so it is not mirrored
against the real part.

Three figures: an overview with every ply outlined in its placement-order colour
(labelled where a label fits on the part of the ply not hidden under later
plies), the lay-up step by step, one small map per placed ply, and the simulated
placement error of every ply as a heat map (`error_map_svg`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Optional, Sequence

import numpy as np
from shapely import box
from shapely.geometry import Polygon
from shapely.ops import polylabel, unary_union

from pipeline.artifacts import PliesArtifact, ToolSurface
from pipeline.geometry.surface import Surface, unroll
from pipeline.report.svg import clip_text, esc, fmt, order_colour, order_scale, text_width, ticks

MAP_W = 1000.0  # px, the overview's widest extent
MAX_H = 520.0  # px
PAD_L, PAD_R, PAD_T, PAD_B = 64.0, 24.0, 16.0, 78.0
FONT = 10.5
STEP_COLS = 6
STEP_W = 224.0  # px per small map, including its margin
STEP_GAP = 14.0


def map_coordinates(p_P: np.ndarray, tool: ToolSurface) -> np.ndarray:
    """Points on the tool (n, 3) mm, part frame → map coordinates (n, 2) mm, (right, up) as seen by a viewer
    on the plies' side: plane: the unroll's (s, t); cylinder: (part coordinate along the axis, ±arc)."""
    developed = unroll(np.asarray(p_P, dtype=float).reshape(-1, 3), tool)
    if tool.kind == "plane":
        return developed
    # unroll's arc grows towards axis × (reference radial): right-handed with (axial, arc) for a viewer on
    # the axis side, i.e. inside a concave tool; from outside a convex one the arc runs the other way.
    arc = developed[:, 0] if tool.concave else -developed[:, 0]
    station = float(np.dot(tool.point, tool.axis))  # so the axial coordinate reads as in the part frame
    return np.column_stack([developed[:, 1] + station, arc])


def developed_contours(plies: PliesArtifact) -> dict[str, np.ndarray]:
    """Each ply's ``contour_3d`` on the mold map: name → (n, 2) float mm."""
    return {p.name: map_coordinates(np.asarray(p.contour_3d, float), plies.tool_surface)
            for p in plies.plies if p.contour_3d}


def _polygon(uv: np.ndarray) -> Polygon:
    shape = Polygon(uv)
    return shape if shape.is_valid else shape.buffer(0)


def _outline(shape) -> np.ndarray:
    """The outer ring (n, 2) of a polygon, or of the largest piece of a multipolygon."""
    pieces = getattr(shape, "geoms", [shape])
    return np.asarray(max(pieces, key=lambda g: g.area).exterior.coords)


@dataclass(frozen=True)
class _Frame:
    """Chart mm → SVG px: origin at (x0, y0) px, ``scale`` px/mm, v up."""

    lo: np.ndarray
    hi: np.ndarray
    scale: float
    x0: float
    y0: float

    def px(self, uv: np.ndarray) -> np.ndarray:
        return np.column_stack([self.x0 + (uv[:, 0] - self.lo[0]) * self.scale,
                                self.y0 + (self.hi[1] - uv[:, 1]) * self.scale])

    @property
    def size(self) -> np.ndarray:
        return (self.hi - self.lo) * self.scale


def _fit(contours: Mapping[str, np.ndarray], width: float, height: float, x0: float = 0.0, y0: float = 0.0) -> _Frame:
    stacked = np.concatenate(list(contours.values()))
    lo, hi = stacked.min(0), stacked.max(0)
    span = np.maximum(hi - lo, 1e-6)
    return _Frame(lo, hi, float(min(width / span[0], height / span[1])), x0, y0)


def _points(xy: np.ndarray) -> str:
    return " ".join(f"{x:.1f},{y:.1f}" for x, y in xy)


def _label_spot(visible, label: str, scale: float):
    """Where ``label`` fits inside the ``visible`` region (chart mm), or None: the pole of inaccessibility
    of its largest piece, if a box of the label's size around it lies inside the region."""
    pieces = getattr(visible, "geoms", [visible])
    piece = max(pieces, key=lambda g: g.area)
    if piece.is_empty or piece.geom_type != "Polygon":
        return None
    spot = polylabel(piece, tolerance=2.0 / scale)
    half_w, half_h = (text_width(label, FONT) + 4) / 2 / scale, 7.0 / scale
    if piece.buffer(1.0 / scale).contains(box(spot.x - half_w, spot.y - half_h, spot.x + half_w, spot.y + half_h)):
        return spot
    return None


INFEASIBLE_COLOUR = "#c62828"


def mold_map_svg(plies: PliesArtifact, rank: Mapping[str, int], *, rank_caption: str = "placed",
                 faults: Mapping[str, str] = {}) -> str:
    """The overview map as an ``<svg>``; ``rank`` maps ply → placement rank (0-based) for colours;
    ``faults`` maps each ply no gripper can take to its reason (drawn red and dashed, reason in its title)."""
    contours = developed_contours(plies)
    if not contours:
        return '<p class="missing">no ply has a 3-D contour to draw</p>'
    frame = _fit(contours, MAP_W, MAX_H, PAD_L, PAD_T)
    w, h = frame.size
    width, height = PAD_L + w + PAD_R, PAD_T + h + PAD_B
    count = max(len(rank), 1)
    cylinder = plies.tool_surface.kind == "cylinder"
    u_name = "x along the tool axis (part frame)" if cylinder else "s"
    v_name = "arc around the tool" if cylinder else "t"
    out = [f'<svg class="moldmap" viewBox="0 0 {width:.0f} {height:.0f}" width="100%" style="max-width:{width:.0f}px"'
           f' role="img" aria-label="map of the mold with every ply">']
    bottom = PAD_T + h
    out.append(f'<rect class="mold" x="{PAD_L:.1f}" y="{PAD_T:.1f}" width="{w:.1f}" height="{h:.1f}"/>')
    for u in ticks(frame.lo[0], frame.hi[0], n=10):
        px = PAD_L + (u - frame.lo[0]) * frame.scale
        out.append(f'<line class="grid" x1="{px:.1f}" x2="{px:.1f}" y1="{PAD_T:.1f}" y2="{bottom:.1f}"/>')
        out.append(f'<text class="tick" x="{px:.1f}" y="{bottom + 13:.1f}" text-anchor="middle">{fmt(u, 5)}</text>')
    for v in ticks(frame.lo[1], frame.hi[1], n=6):
        py = PAD_T + (frame.hi[1] - v) * frame.scale
        out.append(f'<line class="grid" x1="{PAD_L:.1f}" x2="{PAD_L + w:.1f}" y1="{py:.1f}" y2="{py:.1f}"/>')
        out.append(f'<text class="tick" x="{PAD_L - 5:.1f}" y="{py + 4:.1f}" text-anchor="end">{fmt(v, 5)}</text>')
    out.append(f'<text class="tick" x="{PAD_L + w / 2:.1f}" y="{bottom + 28:.1f}" text-anchor="middle">'
               f"{u_name} [mm]</text>")
    out.append(f'<text class="tick" transform="translate(14,{PAD_T + h / 2:.1f}) rotate(-90)"'
               f' text-anchor="middle">{v_name} [mm]</text>')

    by_index = sorted((p for p in plies.plies if p.name in contours), key=lambda p: p.index)
    shapes = {p.name: _polygon(contours[p.name]) for p in by_index}
    for ply in by_index:
        colour = order_colour(rank[ply.name], count) if ply.name in rank else "#999999"
        order = f"{rank_caption} #{rank[ply.name] + 1}" if ply.name in rank else "not placed by the plan"
        title = (f"{ply.name}: layer {ply.index + 1} of {len(plies.plies)}, {order}; {ply.material},"
                 f" {fmt(ply.direction_deg)}°, {fmt(ply.area_m2)} m²")
        kind, stroke = "ply", f'stroke="{colour}"'
        if ply.name in faults:
            kind, title = "ply infeasible", f"{title}; INFEASIBLE: {faults[ply.name]}"
            stroke = f'stroke="{INFEASIBLE_COLOUR}" stroke-width="3" stroke-dasharray="8 4"'
        out.append(f'<g class="{kind}" data-ply="{esc(ply.name)}"><title>{esc(title)}</title>'
                   f'<polygon points="{_points(frame.px(contours[ply.name]))}" fill="{colour}" {stroke}/></g>')
    # labels last, each where its ply shows from above and the label fits
    for k, ply in enumerate(by_index):
        above = [shapes[p.name] for p in by_index[k + 1 :]]
        visible = shapes[ply.name].difference(unary_union(above)) if above else shapes[ply.name]
        if visible.is_empty:
            continue
        tag = f"#{rank[ply.name] + 1}" if ply.name in rank else ""
        for label in (f"{tag} {clip_text(ply.name, 110, FONT)}".strip(), tag):
            spot = _label_spot(visible, label, frame.scale) if label else None
            if spot is not None:
                (px, py), = frame.px(np.array([[spot.x, spot.y]]))
                out.append(f'<text class="ply-label" x="{px:.1f}" y="{py + 4:.1f}" text-anchor="middle"'
                           f' data-ply="{esc(ply.name)}">{esc(label)}</text>')
                break
    out.append(order_scale(PAD_L, bottom + 40, min(320.0, w), len(rank), "moldmap-scale", rank_caption))
    out.append("</svg>")
    return "".join(out)


def mold_steps_svg(plies: PliesArtifact, sequence: Sequence[str], captions: Mapping[str, str]) -> str:
    """The lay-up step by step: one small map per ply of ``sequence`` (in that order), earlier plies grey,
    the ply of the step in its order colour; ``captions`` gives each step's second line (robots, time)."""
    contours = developed_contours(plies)
    sequence = [name for name in sequence if name in contours]
    if not sequence:
        return ""
    inner_w = STEP_W - STEP_GAP
    frame = _fit(contours, inner_w, inner_w * 0.75)
    map_h = frame.size[1]
    cell_h = map_h + 38 + STEP_GAP
    rows = -(-len(sequence) // STEP_COLS)
    width, height = STEP_COLS * STEP_W, rows * cell_h
    ids = {name: f"step-ply-{k}" for k, name in enumerate(sequence)}
    out = [f'<svg class="steps" viewBox="0 0 {width:.0f} {height:.0f}" width="100%" role="img"'
           ' aria-label="the lay-up step by step"><defs>']
    for name in sequence:
        ring = _outline(_polygon(contours[name]).simplify(0.6 / frame.scale))
        out.append(f'<polygon id="{ids[name]}" points="{_points(frame.px(ring))}"/>')
    out.append("</defs>")
    for k, name in enumerate(sequence):
        x0, y0 = (k % STEP_COLS) * STEP_W, (k // STEP_COLS) * cell_h
        colour = order_colour(k, len(sequence))
        out.append(f'<g class="step" data-ply="{esc(name)}" transform="translate({x0:.1f},{y0:.1f})">'
                   f"<title>step {k + 1}: {esc(name)} {esc(captions.get(name, ''))}</title>")
        out.append(f'<rect class="mold" x="0" y="0" width="{frame.size[0]:.1f}" height="{map_h:.1f}"/>')
        for before in sequence[:k]:
            out.append(f'<use href="#{ids[before]}" class="done"/>')
        out.append(f'<use href="#{ids[name]}" class="now" fill="{colour}"/>')
        out.append(f'<text class="step-label" x="0" y="{map_h + 14:.1f}">{k + 1}. '
                   f"{esc(clip_text(name, inner_w - 24, 12))}</text>")
        out.append(f'<text class="tick" x="0" y="{map_h + 28:.1f}">{esc(clip_text(captions.get(name, ""), inner_w, 11))}'
                   "</text></g>")
    out.append("</svg>")
    return "".join(out)


def _heat(value: float, limit: float) -> str:
    """Green (0) → yellow (``limit``) → red (2 × ``limit`` and beyond), as #rrggbb."""
    f = float(np.clip(value / (2.0 * limit), 0.0, 1.0)) if limit > 0 else 1.0
    stops = np.array([[46, 160, 67], [240, 200, 40], [198, 40, 40]], float)
    k = min(int(f * 2), 1)
    t = f * 2 - k
    r, g, b = stops[k] + t * (stops[k + 1] - stops[k])
    return f"#{int(r):02x}{int(g):02x}{int(b):02x}"


def error_map_svg(plies: PliesArtifact, settled: Mapping[str, np.ndarray], limit_mm: float,
                  below: Optional[Mapping[str, np.ndarray]] = None) -> str:
    """Each simulated ply's placement error on the mold map as a heat map (an ``<svg>``): its
    ``Mesh_3D`` triangles, where the plybook puts them, coloured by the mean error of their three
    nodes (``settled``: ply → settled node positions (n, 3), part frame, mm, as in simulation.json)
    against where each belongs on the plies under it (``below``: ply → the laminate under each node,
    mm, simulation.json's ``stack_below_mm``; the node raised by it and half the ply's thickness
    along the tool surface's normal; without it, against ``Mesh_3D``);
    green at 0, yellow at ``limit_mm`` (the cell's worst-node tolerance), red from twice that. The
    plies are drawn in stacking order, so the map shows the top ply where plies overlap."""
    drawn = [p for p in sorted(plies.plies, key=lambda p: p.index) if p.name in settled and p.mesh.nodes_3d]
    if not drawn:
        return '<p class="missing">no simulated ply to draw</p>'
    nodes = {p.name: map_coordinates(np.asarray(p.mesh.nodes_3d, float), plies.tool_surface) for p in drawn}
    frame = _fit(nodes, MAP_W, MAX_H, PAD_L, PAD_T)
    w, h = frame.size
    width, height = PAD_L + w + PAD_R, PAD_T + h + 56
    out = [f'<svg class="errormap" viewBox="0 0 {width:.0f} {height:.0f}" width="100%"'
           f' style="max-width:{width:.0f}px" role="img" aria-label="placement error of every ply on the mold">',
           f'<rect class="mold" x="{PAD_L:.1f}" y="{PAD_T:.1f}" width="{w:.1f}" height="{h:.1f}"/>']
    surface = Surface.from_tool(plies.tool_surface)
    for ply in drawn:
        goal = np.asarray(ply.mesh.nodes_3d, float)
        if below and ply.name in below:
            rise = np.asarray(below[ply.name], float) + 0.5 * plies.material(ply.material).thickness_mm
            goal = goal + rise[:, None] * surface.normals(goal)
        error = np.linalg.norm(np.asarray(settled[ply.name], float) - goal, axis=1)
        xy = frame.px(nodes[ply.name])
        tri = np.asarray(ply.mesh.triangles, int)
        mean = error[tri].mean(axis=1)
        title = esc(f"{ply.name}: placement error {error.mean():.1f} mm mean, {error.max():.1f} mm max")
        out.append(f'<g class="ply-error" data-ply="{esc(ply.name)}"><title>{title}</title>')
        for t, e in zip(tri, mean):
            colour = _heat(float(e), limit_mm)
            out.append(f'<polygon points="{_points(xy[t])}" fill="{colour}" stroke="{colour}" stroke-width="0.3"/>')
        out.append("</g>")
    # the scale: 0, the limit, twice the limit
    y = PAD_T + h + 18
    for k in range(41):
        value = 2.0 * limit_mm * k / 40
        out.append(f'<rect x="{PAD_L + k * 8:.1f}" y="{y:.1f}" width="8" height="10" fill="{_heat(value, limit_mm)}"/>')
    for value, x in ((0.0, PAD_L), (limit_mm, PAD_L + 160), (2 * limit_mm, PAD_L + 328)):
        out.append(f'<text class="tick" x="{x:.1f}" y="{y + 24:.1f}" text-anchor="middle">{fmt(value)} mm</text>')
    out.append(f'<text class="tick" x="{PAD_L + 350:.1f}" y="{y + 9:.1f}">placement error of the node'
               " (mean of each triangle's three), red from twice the worst-node tolerance</text>")
    out.append("</svg>")
    return "".join(out)
