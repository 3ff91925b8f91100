"""Hasse diagram, mold map and the tables' small computations."""

import lxml.html
import numpy as np
import pytest
from lxml import etree
from factories.reports import RADIUS, _grip, dependencies_artifact, plies_artifact

from pipeline.artifacts import DependenciesArtifact, Option, Producer, ToolSurface, transitive_closure
from pipeline.report.hasse import hasse_graph, hasse_svg, layered_layout
from pipeline.report.moldmap import map_coordinates, mold_map_svg
from pipeline.report.tables import gap, names_ply, spacing_mm


def _deps(names, edges):
    n = len(names)
    direct = np.zeros((n, n), dtype=int)
    for i, j in edges:
        direct[names.index(i), names.index(j)] = 1
    closure = transitive_closure(direct)
    hasse = direct & ~((direct @ closure) > 0)
    return DependenciesArtifact(producer=Producer(stage="parse"), inputs=[], plies=names, direct=direct.tolist(),
                                closure=closure.tolist(), hasse=hasse.astype(int).tolist())


def test_hasse_draws_only_the_reduction_in_layers():
    deps = dependencies_artifact([])
    svg = lxml.html.fragment_fromstring(hasse_svg(deps, {"P1": 0, "P2": 1, "P3": 2}))
    assert svg.get("data-edges") == "2"  # P1→P3 is implied by P1→P2→P3
    titles = [t.text for t in svg.xpath('.//path[@class="edge"]/title')]
    assert sorted(titles) == ["P1 before P2", "P2 before P3"]
    assert layered_layout(hasse_graph(deps)) == [["P1"], ["P2"], ["P3"]]


def test_barycentre_order_uncrosses_two_chains():
    # a→d and b→c: sorted by name layer 2 would be [c, d], crossing; the sweep puts d first
    deps = _deps(list("abcd"), [("a", "d"), ("b", "c")])
    assert layered_layout(hasse_graph(deps)) == [["a", "b"], ["d", "c"]]


def test_standalone_hasse_file_is_wellformed_svg_and_escapes_hostile_names():
    names = ["<script>alert(1)</script>", "B & C", 'q"uote']
    deps = _deps(names, [(names[0], names[1]), (names[1], names[2]), (names[0], names[2])])
    svg = hasse_svg(deps, rank={}, title="title <x>", standalone=True)
    root = etree.fromstring(svg.encode())
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    assert "<script>" not in svg
    assert len(root.findall(".//{http://www.w3.org/2000/svg}path[@class='edge']")) == 2   # a→c is implied
    titles = [t.text for t in root.iter("{http://www.w3.org/2000/svg}title")]
    assert "title <x>" in titles and f"{names[0]} before {names[1]}" in titles


@pytest.mark.parametrize("concave, sign", [(True, 1.0), (False, -1.0)])
def test_mold_map_seen_from_the_plies_side(concave, sign):
    # cylinder axis along x through (0, 0, R); the plies at the bottom (z ≈ 0), seen from above when concave
    tool = ToolSurface(kind="cylinder", point=[0, 0, RADIUS], axis=[1, 0, 0], radius_mm=RADIUS, concave=concave,
                       bounds_min=[0, -300, 0], bounds_max=[1000, 300, 50])
    angle = 0.3
    p = np.array([[100.0, 0.0, 0.0], [250.0, RADIUS * np.sin(angle), RADIUS - RADIUS * np.cos(angle)]])
    uv = map_coordinates(p, tool)
    np.testing.assert_allclose(uv, [[100.0, 0.0], [250.0, sign * RADIUS * angle]], atol=1e-9)


def test_plane_map_keeps_lengths():
    tool = ToolSurface(kind="plane", point=[0, 0, 5], normal=[0, 0, 1], bounds_min=[0, 0, 5], bounds_max=[1, 1, 5])
    uv = map_coordinates(np.array([[0.0, 0.0, 5.0], [300.0, 400.0, 5.0]]), tool)
    assert np.linalg.norm(uv[1] - uv[0]) == pytest.approx(500.0)


def test_mold_map_has_every_ply_and_hides_labels_of_covered_plies():
    plies = plies_artifact([])
    svg = mold_map_svg(plies, {"P1": 0, "P2": 1, "P3": 2})
    tree = lxml.html.fragment_fromstring(svg)
    assert [g.get("data-ply") for g in tree.xpath('.//g[@class="ply"]')] == ["P1", "P2", "P3"]
    assert len(tree.xpath('.//text[@class="ply-label"]')) == 3
    # make P3 cover everything: P1 and P2 no longer show from above
    covering = plies.plies[0].model_copy(update={"name": "P3", "index": 2})
    plies = plies.model_copy(update={"plies": [plies.plies[0], plies.plies[1], covering]})
    tree = lxml.html.fragment_fromstring(mold_map_svg(plies, {"P1": 0, "P2": 1, "P3": 2}))
    assert [t.get("data-ply") for t in tree.xpath('.//text[@class="ply-label"]')] == ["P3"]


def test_gap_and_spacing():
    assert gap(82, 80) == pytest.approx(0.025)
    assert gap(82, None) is None and gap(None, 80) is None
    team = Option(id="t", robots=["rob1", "rob2"], grips=[_grip("rob1", [0, 0]), _grip("rob2", [300, 400])])
    assert spacing_mm(team) == pytest.approx(500.0)
    assert spacing_mm(team.model_copy(update={"spacing_mm": 480.0})) == 480.0
    assert spacing_mm(Option(id="s", robots=["rob1"], grips=[_grip("rob1", [0, 0])])) is None


def test_collision_bodies_name_plies_exactly():
    assert names_ply("ply:P1", "P1") and names_ply("P1", "P1") and names_ply("fabric/P1", "P1")
    assert not names_ply("ply:P10", "P1") and not names_ply("rob1", "P1")
