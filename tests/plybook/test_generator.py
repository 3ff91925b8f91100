"""The random plybook generator (tests/factories/generator.py) writes files that keep the format's rules.

Each file is checked twice: against plybook-format.md by the checks here (read with plain
lxml, independently of the project's reader) and, where the reader accepts it, by
``read_plybook``. The known parse-stage refusals (materials only in the file) are not tested here.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from lxml import etree

from factories.generator import LIBRARY_MATERIALS, TYPES, UNKNOWN_TYPES, corpus, generate
from pipeline.errors import BadInput
from pipeline.geometry.measure import top_normals
from pipeline.geometry.surface import fit_tool_surface
from pipeline.plybook.reader import read_plybook
from pipeline.resources import material_library

FAST = dict(n_plies=8, spacing_mm=90.0)
CASES = {
    "plane-A": (1, dict(surface="plane", dialect="A")),
    "concave-B": (2, dict(surface="concave", dialect="B", slivers=False)),
    "convex-mixed-slivers": (3, dict(surface="convex", dialect="mixed", slivers=True)),
    "concave-mixed-dup-2dec": (4, dict(surface="concave", dialect="mixed", duplicates=True, decimals=2)),
    "convex-A-slivers-3dec": (5, dict(surface="convex", dialect="A", slivers=True, decimals=3)),
    "plane-B-slivers-dup": (6, dict(surface="plane", dialect="B", slivers=True, duplicates=True)),
    "concave-A-35deg": (7, dict(surface="concave", dialect="A", max_slope_deg=35.0)),
    "plane-mixed-collada": (8, dict(surface="plane", dialect="mixed", collada=0.5)),
    "convex-B-4dec": (9, dict(surface="convex", dialect="B", decimals=4, n_plies=12)),
    "concave-mixed-slivers-collada": (10, dict(surface="concave", dialect="mixed", slivers=True, collada=0.3)),
}
AMBIGUOUS = {"draping": (11, dict(surface="concave", ambiguous="draping")),
             "mirror": (12, dict(surface="convex", ambiguous="mirror"))}


def _make(seed, options):
    return generate(seed, **{**FAST, **options})


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """Generated parts by case id, each with its written path."""
    cache = {}

    def get(case):
        if case not in cache:
            seed, options = {**CASES, **AMBIGUOUS}[case]
            part = _make(seed, options)
            cache[case] = part, part.write(tmp_path_factory.mktemp(case))
        return cache[case]

    return get


# --------------------------------------------------------------------------- an independent reading of the file


def _array(element, child, names):
    return np.array([[float(c.get(n)) for n in names] for c in element.findall(child)])


def file_plies(path):
    """Per Ply: name, attributes (Ply's and PlyAttributes'), group's DRAPING_DIR, contours, meshes (by ID)."""
    root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True)).getroot()
    out = []
    for ply in root.iter("Ply"):
        attrs = dict(ply.attrib)
        if ply.find("PlyAttributes") is not None:
            attrs.update(ply.find("PlyAttributes").attrib)
        group = next(a for a in ply.iterancestors() if a.tag == "Plies_Group")
        record = {"name": ply.get("NAME"), "attrs": attrs, "group_draping": group.get("DRAPING_DIR"), "element": ply}
        for tag, names in (("Contour_3D", "XYZ"), ("Contour_2D", "XY")):
            element = ply.find(tag)
            record[tag] = _array(element, "Point", names)
            assert int(element.get("POINTS_COUNT")) == len(record[tag]), (record["name"], tag)
        m3, m2 = ply.find("Mesh_3D"), ply.find("Mesh_2D")
        if m3 is not None:
            ids3 = [n.get("ID") for n in m3.findall("Node")]
            ids2 = [n.get("ID") for n in m2.findall("Node")]
            assert int(m3.get("NODES_COUNT")) == len(ids3) and int(m2.get("NODES_COUNT")) == len(ids2)
            assert int(m3.get("TRIANGLES_COUNT")) == len(m3.findall("Triangle"))
            assert len(set(ids3)) == len(ids3) and set(ids3) == set(ids2), record["name"]
            position = {i: k for k, i in enumerate(ids3)}
            nodes_2d = np.empty((len(ids3), 2))
            nodes_2d[[position[i] for i in ids2]] = _array(m2, "Node", "XY")
            record["nodes_3d"], record["nodes_2d"] = _array(m3, "Node", "XYZ"), nodes_2d
            record["triangles"] = np.array([[position[t.get(n)] for n in ("N1", "N2", "N3")]
                                            for t in m3.findall("Triangle")])
        out.append(record)
    return root, out


def _rounding(part):
    """The largest distance (mm) rounding moves a 3-D point."""
    return 0.5 * math.sqrt(3) * 10.0 ** -part.settings["decimals"] + 1e-9


def _signed_2d(nodes, tris):
    a, b, c = (nodes[tris[:, k]] for k in range(3))
    return 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])


def _inline(plies):
    return [p for p in plies if "nodes_3d" in p]


# --------------------------------------------------------------------------- the format's rules


@pytest.mark.parametrize("case", list(CASES))
def test_counts_ids_and_contour_correspondence(written, case):
    part, path = written(case)
    _, plies = file_plies(path)             # counts and IDs are asserted while reading
    assert [p["name"] for p in plies] == [p.name for p in part.plies]
    tol = 2 * _rounding(part)
    for ply in _inline(plies):
        assert len(ply["Contour_2D"]) == len(ply["Contour_3D"]) >= 3
        # point k of both contours is the same mesh node: nearest in 3-D, the same in 2-D
        nearest = np.argmin(np.linalg.norm(ply["Contour_3D"][:, None] - ply["nodes_3d"][None], axis=2), axis=1)
        assert np.abs(ply["nodes_2d"][nearest] - ply["Contour_2D"]).max() <= tol, ply["name"]


@pytest.mark.parametrize("case", list(CASES))
def test_meshes_are_isometric_on_the_declared_surface(written, case):
    part, path = written(case)
    surface, tol = part.surface, 4 * _rounding(part)   # both ends, in 2-D and in 3-D
    radius = surface.radius or math.inf
    for ply in _inline(file_plies(path)[1]):
        assert np.abs(surface.heights(ply["nodes_3d"])).max() <= _rounding(part) + 1e-6, ply["name"]
        tris = ply["triangles"]
        edges = np.vstack([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
        flat = np.linalg.norm(np.diff(ply["nodes_2d"][edges], axis=1)[:, 0], axis=1)
        form = np.linalg.norm(np.diff(ply["nodes_3d"][edges], axis=1)[:, 0], axis=1)
        chord = flat * (1 - (flat / radius) ** 2 / 24)        # a chord is shorter than its arc
        assert (form <= flat + tol).all() and (form >= chord - tol - 1e-9 * flat).all(), ply["name"]


@pytest.mark.parametrize("case", list(CASES))
def test_contours_are_simple_and_walls_within_the_slope(written, case):
    part, path = written(case)
    for ply in file_plies(path)[1]:
        assert shapely.LinearRing(ply["Contour_2D"]).is_simple, ply["name"]
        assert shapely.Polygon(ply["Contour_2D"]).is_valid, ply["name"]
        assert shapely.LinearRing(part.surface.st(ply["Contour_3D"])).is_simple, ply["name"]
        if part.surface.kind == "cylinder":
            arc_deg = np.degrees(np.abs(part.surface.st(ply["Contour_3D"])[:, 0]) / part.surface.radius)
            assert arc_deg.max() <= part.settings["max_slope_deg"] + 0.01, ply["name"]


def _sides(part, ply):
    """The plies' side each indication gives, +1 = the true one (``part.surface``'s normal side):
    (flat handedness, Mesh_3D winding, DRAPING_DIR), over triangles of real area."""
    nodes_3d, tris = ply["nodes_3d"], ply["triangles"]
    a, b, c = (nodes_3d[tris[:, k]] for k in range(3))
    winding = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(winding, axis=1)
    real = area > 0.01 * np.median(area)                            # not a sliver
    toward = np.einsum("ij,ij->i", winding, part.surface.normals((a + b + c) / 3))[real]
    flat = _signed_2d(ply["nodes_2d"], tris)[real] * np.sign(toward)   # 2-D vs 3-D: which way up
    drapings = {ply["attrs"]["DRAPING_DIR"].upper(), ply["group_draping"].upper()}
    assert len(drapings) == 1 and np.all(toward != 0) and np.all(flat != 0)
    side = lambda v: int(np.sign(v).min()) if len(set(np.sign(v))) == 1 else 0  # noqa: E731
    return side(flat), side(toward), 1 if drapings == {"POSITIVE"} else -1


@pytest.mark.parametrize("case", list(CASES))
def test_the_plies_side_agrees_in_consistent_files(written, case):
    part, path = written(case)
    for ply in _inline(file_plies(path)[1]):
        assert _sides(part, ply) == (1, 1, 1), ply["name"]


@pytest.mark.parametrize("case, expected", [("draping", (1, 1, -1)), ("mirror", (-1, 1, 1))])
def test_ambiguous_files_disagree_on_the_side(written, case, expected):
    part, path = written(case)
    assert part.ambiguous == case
    for ply in _inline(file_plies(path)[1]):
        assert _sides(part, ply) == expected, ply["name"]


def test_slivers_have_arbitrary_orientation_once_rounded(written):
    flipped = total = 0
    for case in ("convex-mixed-slivers", "convex-A-slivers-3dec", "plane-B-slivers-dup"):
        part, path = written(case)
        for made, ply in zip(part.plies, file_plies(path)[1]):
            assert made.slivers, made.name
            if "nodes_2d" in ply:
                every = np.abs(_signed_2d(ply["nodes_2d"], ply["triangles"]))
                area = _signed_2d(ply["nodes_2d"], ply["triangles"][made.slivers])
                assert np.abs(area).max() < 1e-3 * np.median(every)        # near-zero
                flipped += int((area <= 0).sum())
                total += len(area)
    assert 0 < flipped < total


def test_duplicate_nodes_share_coordinates(written):
    part, path = written("plane-B-slivers-dup")
    found = 0
    for made, ply in zip(part.plies, file_plies(path)[1]):
        for node, copy in made.duplicates:
            assert np.array_equal(ply["nodes_3d"][node], ply["nodes_3d"][copy])
            assert np.array_equal(ply["nodes_2d"][node], ply["nodes_2d"][copy])
            assert (ply["triangles"] == copy).any() and (ply["triangles"] == node).any()
            found += 1
    assert found


# --------------------------------------------------------------------------- layout, dialects, materials


@pytest.mark.parametrize("case", ["plane-A", "convex-B-4dec", "concave-mixed-dup-2dec"])
def test_plies_overlap_and_touching_pairs_share_only_an_edge(written, case):
    part, _ = written(case)
    outlines = [p.outline_uv for p in part.plies]
    pairs = [(i, j) for i in range(len(outlines)) for j in range(i)]
    overlapping = sum(outlines[i].intersection(outlines[j]).area > 1e3 for i, j in pairs)
    assert overlapping >= len(outlines) // 2
    by_name = {p.name: p.outline_uv for p in part.plies}
    for a, b in part.touching:
        shared = by_name[a].intersection(by_name[b])
        assert shared.area < 1e-3 and shared.length > 50.0, (a, b)


def test_touching_pairs_occur():
    assert any(generate(seed, n_plies=20, spacing_mm=200.0).touching for seed in range(3))


@pytest.mark.parametrize("case", list(CASES))
def test_dialect_features(written, case):
    part, path = written(case)
    root, plies = file_plies(path)
    text = path.read_bytes()
    styles = {"B" if p["element"].find("PlyAttributes") is not None else "A" for p in plies}
    dialect = part.settings["dialect"]
    assert styles == ({"A", "B"} if dialect == "mixed" else {dialect})
    assert (b"<!DOCTYPE Part [" in text) == (dialect != "B")
    if dialect == "A":
        assert all(g.getparent().tag == "Stacking" for g in root.iter("Plies_Group"))
        assert root.find(".//Units/Surfacic_weight") is not None and root.find(".//Orientations") is not None
    orientations = {o.get("NAME") for o in root.iter("Orientation")}
    for ply in plies:
        if "PlyAttributes" in [c.tag for c in ply["element"]]:
            float(ply["attrs"]["DIRECTION"])
        else:
            assert ply["attrs"]["ORIENTATION"] in orientations


def test_groups_and_sequences_sit_where_the_format_allows(written):
    parents, most_groups, most_sequences = set(), 0, 0
    for case in CASES:
        part, path = written(case)
        root, plies = file_plies(path)
        groups = list(root.iter("Plies_Group"))
        parents |= {g.getparent().tag for g in groups}
        most_groups = max(most_groups, len(groups))
        most_sequences = max(most_sequences, max(len(g.findall("Sequence")) for g in groups))
        in_order = [p.get("NAME") for g in groups for q in g.findall("Sequence") for p in q.findall("Ply")]
        assert in_order == [p.name for p in part.plies]          # document order is stacking order
        for ply in plies:                                         # AREA: mm² on Ply (A), m² on PlyAttributes (B)
            made = next(p for p in part.plies if p.name == ply["name"])
            scale = 1.0 if made.style == "A" else 1e-6
            assert float(ply["attrs"]["AREA"]) == pytest.approx(made.area_mm2 * scale, rel=1e-3)
    assert parents == {"CATIA_V5_CPD_Composites_Data_Model", "Part", "Stacking"}
    assert most_groups >= 2 and most_sequences >= 2


def test_plies_come_in_every_shape_and_size(written):
    shapes, sizes = set(), []
    for case in CASES:
        for ply in written(case)[0].plies:
            shapes.add(ply.shape)
            edges = np.diff(np.asarray(ply.outline_uv.minimum_rotated_rectangle.exterior.coords)[:3], axis=0)
            sizes += list(np.linalg.norm(edges, axis=1))
    assert shapes == {"rectangle", "strip", "l_shape", "trapezoid"}
    assert 100 <= min(sizes) <= 300 and 1800 <= max(sizes) <= 2600


def test_materials_are_in_the_file_and_not_in_the_library(written):
    library = {m["name"] for m in json.loads(material_library().read_text())["materials"]}
    types, used = set(), set()
    for case in CASES:
        part, path = written(case)
        root, plies = file_plies(path)
        defined = {m.get("NAME"): m for m in root.iter("Material")}
        assert set(defined) == set(part.materials) and not set(defined) & library
        for name, element in defined.items():
            if part.materials[name]["style"] == "A":
                assert element.getparent().tag == "Materials"
                assert {c.tag for c in element} == {"Type", "Cured_thickness", "Uncured_thickness", "Width",
                                                    "Surfacic_weight"}
                assert 0.1 <= float(element.findtext("Surfacic_weight")) <= 0.7      # kg/m²
                types.add(element.findtext("Type"))
            else:
                assert {"FAMILY", "AREAL_WEIGHT", "THICKNESS"} <= set(element.attrib)
                assert 100 <= float(element.get("AREAL_WEIGHT")) <= 700             # g/m²
        for ply in plies:
            used.add(ply["attrs"]["MATERIAL"])
            assert ply["attrs"]["MATERIAL"] in defined or ply["attrs"]["MATERIAL"] in LIBRARY_MATERIALS
    assert types <= set(TYPES) | set(UNKNOWN_TYPES) and len(types) >= 3
    assert used & set(LIBRARY_MATERIALS)


def test_surfaces_have_any_axis_radius_and_origin():
    parts = [generate(seed, n_plies=5, spacing_mm=250.0, surface=kind)
             for seed, kind in enumerate(["concave", "convex"] * 3)]
    axes = np.array([p.surface.axis for p in parts])
    assert np.abs(axes).max(axis=0).min() > 0.3                  # not all along one coordinate axis
    assert all(800 <= p.surface.radius <= 5000 for p in parts)
    assert max(np.abs(p.surface.origin).max() for p in parts) > 1000
    assert {p.surface.concave for p in parts} == {True, False}


def test_deterministic_per_seed_and_varied_by_corpus():
    assert generate(5, **FAST).xml == generate(5, **FAST).xml
    assert generate(5, **FAST).xml != generate(6, **FAST).xml
    parts = list(corpus(6, seed0=40, **FAST))
    assert {p.settings["surface"] for p in parts} == {"plane", "concave", "convex"}
    assert {p.settings["dialect"] for p in parts} >= {"A", "B"}
    assert len({p.label for p in parts}) == 6
    json.dumps([p.summary() for p in parts])


# --------------------------------------------------------------------------- the project's reader


@pytest.mark.parametrize("case", [c for c in CASES if not c.startswith("plane")])
def test_the_projects_surface_fit_finds_the_tool_and_the_plies_side(written, case):
    part, _ = written(case)
    plies = part.plies
    corners = np.vstack([p.nodes_3d[p.triangles].reshape(-1, 3) for p in plies])
    ups = np.vstack([np.repeat(top_normals(p.nodes_2d, p.nodes_3d, p.triangles), 3, axis=0) for p in plies])
    fit = fit_tool_surface(corners, ups)
    assert fit.kind == "cylinder" and fit.concave == part.surface.concave
    assert fit.radius_mm == pytest.approx(part.surface.radius, rel=1e-3)
    assert abs(fit.axis @ part.surface.axis) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("case", [*CASES, *AMBIGUOUS])
def test_the_reader_reads_every_ply(written, case):
    part, path = written(case)
    try:
        book = read_plybook(path)
    except BadInput as error:           # report, do not hide: the reader is being fixed separately
        pytest.fail(f"read_plybook refused {part.label}: {error}")
    assert [p.name for p in book.plies] == [p.name for p in part.plies]
    tol = 2 * _rounding(part)
    for raw, made in zip(book.plies, part.plies):
        assert raw.material == made.material and raw.direction_deg == pytest.approx(made.direction_deg)
        assert raw.nodes_3d.shape == made.nodes_3d.shape and np.abs(raw.nodes_3d - made.nodes_3d).max() <= tol
        assert np.array_equal(raw.triangles, made.triangles)
    if part.settings["collada"]:
        assert book.files_read and all(f.is_relative_to(path.parent) for f in book.files_read)
    assert set(part.materials) <= set(book.materials)
