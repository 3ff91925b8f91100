"""The plies' side: what the flat patterns, the Mesh_3D winding and DRAPING_DIR say, and the decision."""

import numpy as np
import pytest
from factories.plybooks import cylinder_surface, dialect_b, grid_ply, plane_surface, write

from pipeline.artifacts import SideEvidence, ToolSurface
from pipeline.errors import BadInput
from pipeline.plybook.reader import read_plybook
from pipeline.plybook.records import repair_ply, tool_surface

RADIUS = 1500.0


def convex_surface(radius: float):
    """The outside of a cylinder about +X, plies above the axis; (s, x) counter-clockwise seen from outside."""

    def surface(s, x):
        return np.column_stack([x, -radius * np.sin(s / radius), radius * np.cos(s / radius)])

    return surface


def plane_below(s, x):
    """The plane z = 0 with the plies under it: (s, x) counter-clockwise seen from -Z."""
    return np.column_stack([x, s, np.zeros_like(s)])


def plies_on(surface, names=("A", "B", "C")):
    return [grid_ply(name, 300, 400, center=(k * 150.0, k * 100.0), surface=surface, flat_angle_deg=40 * k,
                     flat_offset=(k * 700.0, 0)) for k, name in enumerate(names)]


def book(tmp_path, surface, draping=None, reverse=(), mirror=(), names=("A", "B", "C")):
    """A plybook of ``plies_on(surface)``; DRAPING_DIR per ply name (or "*" for the group), Mesh_3D
    triangles of ``reverse`` plies wound the other way, flat patterns of ``mirror`` plies mirrored."""
    root = dialect_b(plies_on(surface, names))
    for name, value in (draping or {}).items():
        if name == "*":
            root.find(".//Plies_Group").set("DRAPING_DIR", value)
        else:
            root.find(f".//Ply[@NAME='{name}']/PlyAttributes").set("DRAPING_DIR", value)
    for name in reverse:
        for tri in root.find(f".//Ply[@NAME='{name}']/Mesh_3D").iter("Triangle"):
            n2, n3 = tri.get("N2"), tri.get("N3")
            tri.set("N2", n3)
            tri.set("N3", n2)
    for name in mirror:
        ply = root.find(f".//Ply[@NAME='{name}']")
        for point in (*ply.find("Mesh_2D").iter("Node"), *ply.find("Contour_2D").iter("Point")):
            point.set("X", repr(-float(point.get("X"))))
    return write(tmp_path, root)


def decide(path, side=None, warnings=None):
    raw = read_plybook(path)
    return tool_surface([repair_ply(p, path, []) for p in raw.plies], path, side, warnings)


@pytest.mark.parametrize("surface,kind,side", [
    (cylinder_surface(RADIUS), "cylinder", "inside"),
    (convex_surface(RADIUS), "cylinder", "outside"),
    (plane_surface, "plane", "up"),
    (plane_below, "plane", "down"),
])
def test_the_side_is_recorded_with_its_evidence(tmp_path, surface, kind, side):
    tool = decide(book(tmp_path, surface, draping={"*": "POSITIVE"}))
    assert tool.kind == kind and tool.side == side and not tool.side_stated
    assert tool.side_sources == ["flat_pattern", "mesh_3d_winding", "draping_dir"]
    for source, evidence in tool.side_evidence.items():
        assert evidence.says == side and evidence.plies == 3 and evidence.odd_plies == [], source
    if kind == "cylinder":
        assert tool.concave is (side == "inside")
    else:
        assert np.sign(tool.normal[2]) == (1 if side == "up" else -1)


def test_without_draping_dir_the_side_comes_from_the_meshes(tmp_path):
    tool = decide(book(tmp_path, convex_surface(RADIUS)))
    assert tool.side == "outside" and tool.side_sources == ["flat_pattern", "mesh_3d_winding"]
    assert tool.side_evidence["draping_dir"].says is None and "not given" in tool.side_evidence["draping_dir"].detail


def test_negative_draping_with_the_winding_reversed_agrees(tmp_path):
    """NEGATIVE: the plies lie against the reference surface's normal, which the winding gives."""
    tool = decide(book(tmp_path, cylinder_surface(RADIUS), draping={"*": "NEGATIVE"}, reverse="ABC"))
    assert tool.side == "inside"
    assert tool.side_evidence["mesh_3d_winding"].says == "outside"      # the normals point out ...
    assert tool.side_evidence["draping_dir"].says == "inside"           # ... and the plies drape against them
    assert "NEGATIVE in 3 plies" in tool.side_evidence["draping_dir"].detail


def test_a_ply_whose_winding_and_draping_both_turn_is_consistent_but_named(tmp_path):
    tool = decide(book(tmp_path, cylinder_surface(RADIUS), draping={"*": "POSITIVE", "B": "NEGATIVE"}, reverse="B"))
    assert tool.side == "inside"
    assert tool.side_evidence["mesh_3d_winding"].odd_plies == ["B"]
    assert tool.side_evidence["draping_dir"].odd_plies == []


def test_winding_against_the_flat_patterns_is_ambiguous(tmp_path):
    path = book(tmp_path, cylinder_surface(RADIUS), reverse="ABC")
    with pytest.raises(BadInput) as info:
        decide(path)
    message = str(info.value)
    assert "the plies' side is ambiguous" in message and "--side inside or --side outside" in message
    assert "flat patterns put the plies inside the cylinder" in message and "winding outside the cylinder" in message
    assert "'A', 'B', 'C'" in message


def test_one_ply_against_the_others_is_named(tmp_path):
    with pytest.raises(BadInput, match=r"winding with DRAPING_DIR inside the cylinder but outside for plies 'C'"):
        decide(book(tmp_path, cylinder_surface(RADIUS), draping={"*": "POSITIVE"}, reverse="C"))
    with pytest.raises(BadInput, match=r"flat patterns put the plies above the plane but below for plies 'B'"):
        decide(book(tmp_path, plane_surface, mirror="B"))


def test_draping_dir_against_the_meshes_is_ambiguous(tmp_path):
    with pytest.raises(BadInput, match="ambiguous: the flat patterns put the plies inside the cylinder, the Mesh_3D "
                                       "winding with DRAPING_DIR outside the cylinder"):
        decide(book(tmp_path, cylinder_surface(RADIUS), draping={"*": "NEGATIVE"}))


def test_a_stated_side_decides_and_evidence_against_it_is_a_warning(tmp_path):
    path = book(tmp_path, cylinder_surface(RADIUS), reverse="A")
    warnings = []
    tool = decide(path, side="outside", warnings=warnings)
    assert tool.side == "outside" and tool.concave is False and tool.side_stated and tool.side_sources == []
    assert len(warnings) == 1 and "stated as outside" in warnings[0] and "'A', 'B', 'C'" in warnings[0]
    assert tool.side_evidence["mesh_3d_winding"].odd_plies == ["A"]      # the evidence is kept
    warnings = []
    assert decide(path, side="inside", warnings=warnings).side == "inside"
    assert len(warnings) == 1 and "for plies 'A'" in warnings[0]


def test_a_stated_side_must_fit_the_tool(tmp_path):
    with pytest.raises(BadInput, match="side 'up' does not apply to a cylinder tool: state inside or outside"):
        decide(book(tmp_path, cylinder_surface(RADIUS)), side="up")


def test_tool_surface_side_must_match_its_geometry():
    base = dict(kind="cylinder", point=[0, 0, 0], axis=[1, 0, 0], radius_mm=RADIUS, bounds_min=[0, 0, 0],
                bounds_max=[1, 1, 1])
    ToolSurface(**base, concave=True, side="inside", side_sources=["flat_pattern"])
    ToolSurface(**base, concave=True)                                      # files made before sides were recorded
    for bad in (dict(concave=False, side="inside", side_sources=["flat_pattern"]),
                dict(concave=True, side="up", side_sources=["flat_pattern"]),
                dict(concave=True, side="inside")):                         # decided, but from nothing
        with pytest.raises(ValueError):
            ToolSurface(**base, **bad)
    plane = dict(kind="plane", point=[0, 0, 0], bounds_min=[0, 0, 0], bounds_max=[1, 1, 0], side_stated=True)
    ToolSurface(**plane, normal=[0, 0, -1], side="down")
    with pytest.raises(ValueError):
        ToolSurface(**plane, normal=[0, 0, -1], side="up")
    with pytest.raises(ValueError):
        SideEvidence(says="sideways")
