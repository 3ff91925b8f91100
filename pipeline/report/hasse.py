"""The Hasse diagram of the placement order, drawn from dependencies.json: the project's one
drawing of it, inline in the review page and standalone as the parse stage's ``hasse.svg``.

Layers are networkx's topological generations of the Hasse graph, left to
right (the first layer holds the plies nothing has to precede); within a layer
nodes are ordered by a few barycentre sweeps to cut edge crossings. Nodes are
coloured by placement rank, as in the Gantt chart and the mold map (white before
there is a plan).
"""

from __future__ import annotations

from typing import Mapping

import networkx as nx
import numpy as np

from pipeline.artifacts import DependenciesArtifact
from pipeline.report.svg import clip_text, esc, ink_on, order_colour, text_width

NODE_W_RANGE = (60.0, 120.0)  # px, the nodes' width follows the longest name within these
NODE_H = 24.0
COL_GAP = 36.0
ROW_GAP = 10.0
PAD = 12.0
FONT = 11.0
SWEEPS = 6


def hasse_graph(deps: DependenciesArtifact) -> nx.DiGraph:
    """The Hasse matrix as a DiGraph on ply names (edge i → j: j may follow i immediately)."""
    graph = nx.DiGraph()
    graph.add_nodes_from(deps.plies)
    matrix = np.asarray(deps.hasse, dtype=int)
    for i, j in zip(*np.nonzero(matrix)):
        graph.add_edge(deps.plies[i], deps.plies[j])
    return graph


def layered_layout(graph: nx.DiGraph) -> list[list[str]]:
    """Nodes grouped in topological generations, each ordered to reduce crossings (barycentre heuristic)."""
    layers = [sorted(layer, key=str) for layer in nx.topological_generations(graph)]
    for sweep in range(SWEEPS):
        forward = sweep % 2 == 0
        sequence = range(1, len(layers)) if forward else range(len(layers) - 2, -1, -1)
        for k in sequence:
            ref = layers[k - 1] if forward else layers[k + 1]
            pos = {node: i for i, node in enumerate(ref)}
            neighbours = graph.predecessors if forward else graph.successors

            def barycentre(node: str, current: list[str] = layers[k]) -> float:
                linked = [pos[n] for n in neighbours(node) if n in pos]
                return float(np.mean(linked)) if linked else float(current.index(node))

            layers[k] = sorted(layers[k], key=barycentre)
    return layers


STANDALONE_STYLE = ("<style>.edge{fill:none;stroke:#8a96a3;stroke-width:1.3}"
                    ".node-label{font-size:11px;font-family:sans-serif}</style>")
"""What the review page's stylesheet gives the diagram, for the standalone file."""


def hasse_svg(deps: DependenciesArtifact, rank: Mapping[str, int], title: str = "",
              standalone: bool = False) -> str:
    """The Hasse diagram as an ``<svg>``; ``rank`` maps ply → placement rank (0-based) for node colours.

    ``standalone``: a complete SVG file (namespace, its own style, ``title`` as its title)
    rather than an element for the review page."""
    graph = hasse_graph(deps)
    layers = layered_layout(graph)
    count = max(len(rank), 1)
    longest = max((text_width(name, FONT) for name in deps.plies), default=0.0) + 16
    node_w = float(np.clip(longest, *NODE_W_RANGE))
    tallest = max((len(layer) for layer in layers), default=1)
    height = 2 * PAD + tallest * (NODE_H + ROW_GAP) - ROW_GAP
    width = 2 * PAD + len(layers) * (node_w + COL_GAP) - COL_GAP
    centre: dict[str, tuple[float, float]] = {}
    for k, layer in enumerate(layers):
        x = PAD + k * (node_w + COL_GAP)
        offset = (tallest - len(layer)) * (NODE_H + ROW_GAP) / 2
        for i, node in enumerate(layer):
            y = PAD + offset + i * (NODE_H + ROW_GAP)
            centre[node] = (x + node_w / 2, y + NODE_H / 2)

    label = title or "Hasse diagram of the placement order"
    namespace = ' xmlns="http://www.w3.org/2000/svg"' if standalone else ""
    out = [f'<svg{namespace} class="hasse" viewBox="0 0 {width:.0f} {height:.0f}" width="{width:.0f}"'
           f' height="{height:.0f}" role="img" aria-label="{esc(label)}"'
           f' data-edges="{graph.number_of_edges()}">']
    if standalone:
        out.append(f"{STANDALONE_STYLE}<title>{esc(label)}</title>")
    out.append('<defs><marker id="hasse-arrow" viewBox="0 0 8 8" refX="8" refY="4" markerWidth="7" markerHeight="7"'
               ' orient="auto-start-reverse"><path d="M0,0 L8,4 L0,8 z" fill="#666"/></marker></defs>')
    for u, v in graph.edges:
        (x1, y1), (x2, y2) = centre[u], centre[v]
        x1 += node_w / 2
        x2 -= node_w / 2
        mid = (x1 + x2) / 2
        out.append(f'<path class="edge" d="M{x1:.1f},{y1:.1f} C{mid:.1f},{y1:.1f} {mid:.1f},{y2:.1f} {x2:.1f},{y2:.1f}"'
                   f' marker-end="url(#hasse-arrow)"><title>{esc(u)} before {esc(v)}</title></path>')
    for node, (cx, cy) in centre.items():
        placed = node in rank
        fill = order_colour(rank[node], count) if placed else "#ffffff"
        ink = ink_on(fill)
        after = ", ".join(graph.predecessors(node)) or "nothing"
        order = f"placed #{rank[node] + 1}" if placed else "not placed by the plan"
        out.append(f'<g class="node" data-ply="{esc(node)}"><title>{esc(node)}: {order}; after {esc(after)}</title>')
        out.append(f'<rect x="{cx - node_w / 2:.1f}" y="{cy - NODE_H / 2:.1f}" width="{node_w:.1f}" height="{NODE_H:.1f}"'
                   f' rx="12" fill="{fill}" stroke="#333"/>')
        out.append(f'<text x="{cx:.1f}" y="{cy + 4:.1f}" text-anchor="middle" style="fill:{ink}" class="node-label">'
                   f"{esc(clip_text(node, node_w - 10, FONT))}</text></g>")
    out.append("</svg>")
    return "".join(out) + ("\n" if standalone else "")
