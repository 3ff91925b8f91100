"""Reading plybooks: both dialects, units, synonyms, and every refusal naming the ply."""

import math
import os

import numpy as np
import pytest
from lxml import etree
from factories.plybooks import cylinder_surface, dialect_a, dialect_b, grid_ply, two_plies, write

from pipeline.errors import BadInput
from pipeline.plybook.reader import read_plybook
from pipeline.plybook.xmlsafe import load_xml


def test_dialect_b_reads_plies_in_document_order(tmp_path):
    book = read_plybook(write(tmp_path, dialect_b(two_plies())))
    assert book.part == "Tiny part"
    assert [p.name for p in book.plies] == ["A", "B"]
    assert [p.index for p in book.plies] == [0, 1]
    first = book.plies[0]
    assert first.sequence == "Sequence.1" and first.group == "G1"
    assert first.nodes_2d.shape == (20, 2) and first.nodes_3d.shape == (20, 3)
    assert first.triangles.shape == (24, 3) and first.triangles.min() == 0
    assert first.contour_2d.shape == (14, 2) and first.contour_3d.shape == (14, 3)
    assert book.materials["CF-NCF-300"].areal_weight_kg_m2 == pytest.approx(0.3)
    assert book.materials["CF-NCF-300"].air_permeable is False


def test_dialect_a_units_orientation_names_child_materials(tmp_path):
    plies = two_plies()
    book = read_plybook(write(tmp_path, dialect_a(plies, length_unit="cm", scale=10.0)))
    ply = book.plies[1]
    assert ply.direction_deg == 45.0
    np.testing.assert_allclose(ply.nodes_3d, plies[1].nodes_3d, atol=1e-9)   # cm → mm
    material = book.materials["CF-NCF-300"]
    assert material.areal_weight_kg_m2 == pytest.approx(0.31)
    assert material.thickness_mm == pytest.approx(0.32)
    assert ply.area_attribute == pytest.approx(120000.0, rel=1e-6)  # written in mm²


@pytest.mark.parametrize("unit,scale", [("mm", 1.0), ("m", 1000.0), ("in", 25.4)])
def test_length_units(tmp_path, unit, scale):
    plies = two_plies()
    book = read_plybook(write(tmp_path, dialect_a(plies, length_unit=unit, scale=scale)))
    np.testing.assert_allclose(book.plies[0].contour_2d, plies[0].nodes_2d[plies[0].boundary], atol=1e-6)


def test_mixed_dialects_synonyms_and_unknown_things(tmp_path):
    root = dialect_b(two_plies())
    ply_b = root.find(".//Ply[@NAME='B']")
    attrs = ply_b.find("PlyAttributes")
    # move B's attributes onto the Ply itself (dialect A placement), using synonyms
    ply_b.remove(attrs)
    ply_b.set("MATERIAL", "CF-NCF-300")
    ply_b.set("ORIENTATION", "-45")
    ply_b.set("REF_SURF", "Surf")
    ply_b.set("ROSSETTE", "Axis")
    etree.SubElement(ply_b, "Future_Element", WHATEVER="1")
    ply_b.find("Mesh_3D").set("UNKNOWN_ATTRIBUTE", "x")
    book = read_plybook(write(tmp_path, root))
    b = book.plies[1]
    assert b.direction_deg == -45.0 and b.surface == "Surf" and b.rosette == "Axis"


def test_groups_under_root_part_and_stacking_in_document_order(tmp_path):
    plies = [grid_ply(n, 100, 100, center=(0, 150 * k)) for k, n in enumerate("PQRS")]
    root = dialect_b(plies)
    part = root.find("Part")
    sequence = root.find(".//Sequence")
    for name, parent_tag in (("R", "Part"), ("S", "Stacking")):
        parent = part if parent_tag == "Part" else etree.SubElement(part, "Stacking", NAME="St")
        group = etree.SubElement(parent, "Plies_Group", NAME=f"under-{parent_tag}")
        seq = etree.SubElement(group, "Sequence", NAME=f"Seq-{name}")
        seq.append(sequence.find(f"Ply[@NAME='{name}']"))
    book = read_plybook(write(tmp_path, root))
    # document order: R and S now come first (Part precedes the root-level group)
    assert [p.name for p in book.plies] == ["R", "S", "P", "Q"]
    assert book.plies[1].group == "under-Stacking" and book.plies[1].sequence == "Seq-S"


def test_mesh_2d_matched_by_node_id_not_by_order(tmp_path):
    plies = two_plies()
    root = dialect_b(plies)
    mesh_2d = root.find(".//Ply[@NAME='A']/Mesh_2D")
    nodes = list(mesh_2d)
    for node in nodes:
        mesh_2d.remove(node)
    for node in reversed(nodes):
        mesh_2d.append(node)
    book = read_plybook(write(tmp_path, root))
    np.testing.assert_allclose(book.plies[0].nodes_2d, plies[0].nodes_2d)


def test_explicitly_closed_contour_is_accepted(tmp_path):
    root = dialect_b(two_plies())
    contour = root.find(".//Ply[@NAME='A']/Contour_2D")
    contour.append(etree.fromstring(etree.tostring(contour[0])))
    contour.set("POINTS_COUNT", str(len(contour)))
    c3 = root.find(".//Ply[@NAME='A']/Contour_3D")
    c3.append(etree.fromstring(etree.tostring(c3[0])))
    c3.set("POINTS_COUNT", str(len(c3)))
    book = read_plybook(write(tmp_path, root))
    assert len(book.plies[0].contour_2d) == 14


def test_doctype_with_only_comments_parses(tmp_path):
    data = dialect_a(two_plies())
    assert b"<!DOCTYPE" in data
    assert len(read_plybook(write(tmp_path, data)).plies) == 2


# --------------------------------------------------------------------------- refusals


def _refused(tmp_path, root, ply=None, fault=""):
    path = write(tmp_path, root)
    with pytest.raises(BadInput) as info:
        read_plybook(path)
    error = info.value
    assert error.file == str(path)
    if ply is not None:
        assert error.ply == ply and f"ply {ply!r}" in error.line()
    assert fault.lower() in error.fault.lower(), error.line()
    return error


def _mutate(fn):
    root = dialect_b(two_plies())
    fn(root.find(".//Ply[@NAME='B']"), root)
    return root


@pytest.mark.parametrize("mutation,fault", [
    (lambda p, r: p.find("Contour_2D").set("POINTS_COUNT", "99"), "POINTS_COUNT=99"),
    (lambda p, r: p.find("Mesh_3D").set("NODES_COUNT", "7"), "NODES_COUNT=7"),
    (lambda p, r: p.find("Mesh_3D").set("TRIANGLES_COUNT", "1"), "TRIANGLES_COUNT=1"),
    (lambda p, r: p.find("Mesh_2D").set("NODES_COUNT", "3"), "NODES_COUNT=3"),
    (lambda p, r: p.find("Contour_3D")[2].set("Z", "nan"), "not finite"),
    (lambda p, r: p.find("Mesh_2D")[4].set("X", "inf"), "not finite"),
    (lambda p, r: p.find("Mesh_3D")[1].set("Y", "1,5"), "not a number"),
    (lambda p, r: p.find("Mesh_3D")[1].set("X", "1e308"), "out of range"),   # finite, but no part's
    (lambda p, r: p.find("Contour_2D")[0].set("Y", "-2e7"), "out of range"),
    (lambda p, r: p.find("PlyAttributes").set("AREA", "-inf"), "not a finite number"),
    (lambda p, r: p.find("PlyAttributes").set("DIRECTION", "NaN"), "not a finite number"),
    (lambda p, r: p.find("Mesh_3D").find("Triangle").set("N2", "999"), "'999', which does not exist"),
    (lambda p, r: p.find("Mesh_3D")[0].set("ID", "2"), "used twice"),
    (lambda p, r: p.find("Mesh_2D")[0].set("ID", "X1"), "no Mesh_2D node"),
    (lambda p, r: [p.remove(e) for e in p.findall("Mesh_3D") + p.findall("Mesh_2D")], "neither Mesh_2D/Mesh_3D nor Collada"),
    (lambda p, r: p.remove(p.find("Mesh_2D")), "no Mesh_2D"),
    (lambda p, r: p.remove(p.find("Contour_3D")), "no Contour_3D"),
    (lambda p, r: p.find("Contour_3D").remove(p.find("Contour_3D")[0]), "POINTS_COUNT"),
    (lambda p, r: p.find("PlyAttributes").attrib.pop("MATERIAL"), "names no MATERIAL"),
    (lambda p, r: p.set("NAME", "A"), "must be unique"),
])
def test_rule_breaks_are_refused_naming_the_ply(tmp_path, mutation, fault):
    root = _mutate(mutation)
    expected = "A" if fault == "must be unique" else "B"
    _refused(tmp_path, root, ply=expected, fault=fault)


def _set_contour_2d(ply_el, points):
    contour = ply_el.find("Contour_2D")
    for point in list(contour):
        contour.remove(point)
    for x, y in points:
        etree.SubElement(contour, "Point", X=str(x), Y=str(y))
    contour.set("POINTS_COUNT", str(len(points)))
    c3 = ply_el.find("Contour_3D")
    for point in list(c3):
        c3.remove(point)
    for x, y in points:
        etree.SubElement(c3, "Point", X=str(x), Y=str(y), Z="0")
    c3.set("POINTS_COUNT", str(len(points)))


def test_self_crossing_contour_refused(tmp_path):
    root = _mutate(lambda p, r: _set_contour_2d(p, [(0, 0), (100, 100), (100, 0), (0, 100)]))  # bow tie
    _refused(tmp_path, root, ply="B", fault="crosses itself")


def test_contour_with_two_points_refused(tmp_path):
    root = _mutate(lambda p, r: _set_contour_2d(p, [(0, 0), (100, 100)]))
    _refused(tmp_path, root, ply="B", fault="at least 3")


def test_contour_counts_must_agree_between_2d_and_3d(tmp_path):
    def drop_one(p, r):
        c3 = p.find("Contour_3D")
        c3.remove(c3[0])
        c3.set("POINTS_COUNT", str(len(c3)))

    _refused(tmp_path, _mutate(drop_one), ply="B", fault="point k of one must match")


def test_duplicate_material_refused(tmp_path):
    root = dialect_b(two_plies())
    etree.SubElement(root.find("Part"), "Material", NAME="CF-NCF-300", AREAL_WEIGHT="200")
    _refused(tmp_path, root, fault="defined twice")


def test_unknown_orientation_name_refused(tmp_path):
    root = dialect_b(two_plies())
    attrs = root.find(".//Ply[@NAME='A']/PlyAttributes")
    attrs.attrib.pop("DIRECTION")
    attrs.set("ORIENTATION", "sideways")
    _refused(tmp_path, root, ply="A", fault="not defined in Orientations")


def test_bad_units_refused(tmp_path):
    data = dialect_a(two_plies(), length_unit="furlong")
    _refused(tmp_path, data, fault="Units/Length")


def test_no_plies_refused(tmp_path):
    _refused(tmp_path, b"<CATIA_V5_CPD_Composites_Data_Model><Part NAME='x'/></CATIA_V5_CPD_Composites_Data_Model>",
             fault="no Ply")


# --------------------------------------------------------------------------- hostile XML

BILLION_LAUGHS = b"""<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol1 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol2 "&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
 <!ENTITY lol5 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
 <!ENTITY lol6 "&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;">
 <!ENTITY lol7 "&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;">
 <!ENTITY lol8 "&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;">
 <!ENTITY lol9 "&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;">
]>
<CATIA_V5_CPD_Composites_Data_Model><Part NAME="&lol9;"/></CATIA_V5_CPD_Composites_Data_Model>
"""

EXTERNAL_ENTITY = b"""<?xml version="1.0"?>
<!DOCTYPE r [ <!ENTITY secret SYSTEM "file:///etc/passwd"> ]>
<CATIA_V5_CPD_Composites_Data_Model><Part NAME="&secret;"/></CATIA_V5_CPD_Composites_Data_Model>
"""

EXTERNAL_DTD = b"""<?xml version="1.0"?>
<!DOCTYPE r SYSTEM "http://example.invalid/evil.dtd">
<CATIA_V5_CPD_Composites_Data_Model/>
"""

PARAMETER_ENTITY = b"""<?xml version="1.0"?>
<!DOCTYPE r [ <!ENTITY % remote SYSTEM "http://example.invalid/x.dtd"> %remote; ]>
<CATIA_V5_CPD_Composites_Data_Model/>
"""


@pytest.mark.parametrize("data,fault", [
    (BILLION_LAUGHS, "entit"),
    (EXTERNAL_ENTITY, "entit"),
    (EXTERNAL_DTD, "external DTD"),
    (PARAMETER_ENTITY, "entit"),
])
def test_hostile_doctypes_refused(tmp_path, data, fault):
    _refused(tmp_path, data, fault=fault)


def test_entities_refused_even_when_utf16_hides_them_from_a_byte_scan(tmp_path):
    data = EXTERNAL_ENTITY.replace(b'"1.0"?>', b'"1.0" encoding="UTF-16"?>', 1).decode().encode("utf-16")
    _refused(tmp_path, data, fault="entit")


def test_truncated_xml_names_the_line(tmp_path):
    data = etree.tostring(dialect_b(two_plies()), pretty_print=True)
    cut = data[: len(data) // 2]
    line = cut.count(b"\n") + 1
    error = _refused(tmp_path, cut, fault="not well-formed XML at line")
    reported = int(error.fault.split("line ")[1].split(":")[0])
    assert abs(reported - line) <= 1
    assert "\n" not in error.line()


def test_depth_limit(tmp_path):
    deep = b"<a>" * 70 + b"</a>" * 70
    _refused(tmp_path, deep, fault="deeper than 64")


def test_size_limit(tmp_path):
    path = write(tmp_path, dialect_b(two_plies()))
    with pytest.raises(BadInput, match="over the"):
        load_xml(path, max_bytes=1000)


def test_missing_file(tmp_path):
    with pytest.raises(BadInput, match="not found"):
        read_plybook(tmp_path / "nope.xml")


# --------------------------------------------------------------------------- Collada-only plies


def _collada_ply(tmp_path, path_2d, path_3d):
    import trimesh

    ply = grid_ply("C", 300, 500, surface=cylinder_surface(1500.0), flat_angle_deg=20)
    folder = tmp_path / "book"
    (folder / "Collada").mkdir(parents=True, exist_ok=True)
    flat3 = np.column_stack([ply.nodes_2d, np.zeros(len(ply.nodes_2d))])
    trimesh.Trimesh(flat3, ply.triangles, process=False).export(folder / "Collada" / "C_2D.dae")
    trimesh.Trimesh(ply.nodes_3d, ply.triangles, process=False).export(folder / "Collada" / "C_3D.dae")
    root = dialect_b([ply])
    ply_el = root.find(".//Ply")
    for tag in ("Mesh_3D", "Mesh_2D"):
        ply_el.remove(ply_el.find(tag))
    etree.SubElement(ply_el, "Collada_2D", PATH=path_2d)
    etree.SubElement(ply_el, "Collada_3D", PATH=path_3d)
    return ply, write(folder, root)


def test_collada_only_ply_shares_vertex_order(tmp_path):
    ply, path = _collada_ply(tmp_path, "Collada/C_2D.dae", "Collada/C_3D.dae")
    book = read_plybook(path)
    raw = book.plies[0]
    np.testing.assert_allclose(raw.nodes_3d, ply.nodes_3d, atol=1e-3)
    np.testing.assert_allclose(raw.nodes_2d, ply.nodes_2d, atol=1e-3)
    np.testing.assert_array_equal(raw.triangles, ply.triangles)
    assert sorted(p.name for p in book.files_read) == ["C_2D.dae", "C_3D.dae"]


@pytest.mark.parametrize("path_3d", ["../outside.dae", "/etc/passwd", "Collada/../../outside.dae"])
def test_collada_path_outside_the_folder_refused(tmp_path, path_3d):
    (tmp_path / "outside.dae").write_text("<COLLADA/>")
    _, path = _collada_ply(tmp_path, "Collada/C_2D.dae", path_3d)
    with pytest.raises(BadInput, match="outside the plybook's folder") as info:
        read_plybook(path)
    assert info.value.ply == "C"


def test_collada_symlink_escaping_the_folder_refused(tmp_path):
    _, path = _collada_ply(tmp_path, "Collada/C_2D.dae", "Collada/link.dae")
    (tmp_path / "elsewhere.dae").write_text("<COLLADA/>")
    os.symlink(tmp_path / "elsewhere.dae", path.parent / "Collada" / "link.dae")
    with pytest.raises(BadInput, match="outside the plybook's folder"):
        read_plybook(path)


def test_collada_file_with_entities_refused(tmp_path):
    _, path = _collada_ply(tmp_path, "Collada/C_2D.dae", "Collada/evil.dae")
    (path.parent / "Collada" / "evil.dae").write_bytes(BILLION_LAUGHS)
    with pytest.raises(BadInput, match="entit"):
        read_plybook(path)


def test_collada_mesh_with_a_vertex_out_of_any_part_refused(tmp_path):
    import trimesh

    ply, path = _collada_ply(tmp_path, "Collada/C_2D.dae", "Collada/C_3D.dae")
    far = ply.nodes_3d.copy()
    far[3, 0] = 1e30       # finite (Collada stores float32), but no part's
    trimesh.Trimesh(far, ply.triangles, process=False).export(path.parent / "Collada" / "C_3D.dae")
    with pytest.raises(BadInput, match="C_3D.dae has a vertex out of range") as info:
        read_plybook(path)
    assert info.value.ply == "C"


def test_nonfinite_coordinate_anywhere_in_a_real_sample_is_found(tmp_path):
    """The rule holds on the bundled sample too: poison one node deep inside a ply."""
    from pathlib import Path

    sample = Path(__file__).resolve().parents[2] / "data" / "v5r18_plate.xml"
    tree = etree.parse(str(sample))
    node = tree.getroot().findall(".//Ply")[3].find("Mesh_3D")[57]
    node.set("Z", "1e999")
    data = etree.tostring(tree, xml_declaration=True, encoding="utf-8")
    error = _refused(tmp_path, data, ply="Ply.4", fault="not finite")
    assert "Node 58" in error.fault
    assert math.isinf(float("1e999"))


def test_entity_text_outside_the_doctype_is_just_text(tmp_path):
    root = dialect_b(two_plies())
    root.insert(0, etree.Comment(" notes: <!ENTITY is not declared here ]> "))
    data = b'<?xml version="1.0"?>\n<!DOCTYPE Part [\n<!-- CATIA V5R18 -->\n]>\n' + etree.tostring(root)
    assert len(read_plybook(write(tmp_path, data)).plies) == 2


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=25, deadline=None)
@given(width=st.floats(50, 2000), length=st.floats(50, 2000), angle=st.floats(-180, 180),
       ox=st.floats(-5000, 5000), oy=st.floats(-5000, 5000), radius=st.floats(800, 10000),
       dialect=st.sampled_from(["A", "B"]), unit=st.sampled_from([("mm", 1.0), ("cm", 10.0), ("m", 1000.0)]))
def test_round_trip_of_any_grid_ply(tmp_path_factory, width, length, angle, ox, oy, radius, dialect, unit):
    ply = grid_ply("R", width, length, nu=4, nv=5, surface=cylinder_surface(radius), flat_angle_deg=angle,
                   flat_offset=(ox, oy))
    data = dialect_b([ply]) if dialect == "B" else dialect_a([ply], length_unit=unit[0], scale=unit[1])
    raw = read_plybook(write(tmp_path_factory.mktemp("rt"), data)).plies[0]
    np.testing.assert_allclose(raw.nodes_3d, ply.nodes_3d, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(raw.nodes_2d, ply.nodes_2d, rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(raw.triangles, ply.triangles)
    np.testing.assert_allclose(raw.contour_2d, ply.nodes_2d[ply.boundary], rtol=1e-12, atol=1e-9)


def test_collada_unit_is_honoured_and_otherwise_the_plybook_unit(tmp_path):
    ply, path = _collada_ply(tmp_path, "Collada/C_2D.dae", "Collada/C_3D.dae")
    dae_3d = path.parent / "Collada" / "C_3D.dae"
    # the 3-D file says metres: its coordinates (written in mm) become 1000× larger
    dae_3d.write_text(dae_3d.read_text().replace("<up_axis>", '<unit meter="1.0" name="meter"/><up_axis>', 1))
    raw = read_plybook(path).plies[0]
    np.testing.assert_allclose(raw.nodes_3d, ply.nodes_3d * 1000.0, rtol=1e-6)
    np.testing.assert_allclose(raw.nodes_2d, ply.nodes_2d, atol=1e-3)     # no unit: the plybook's (mm)


def test_tag_count_limit_holds_before_parsing(tmp_path):
    path = write(tmp_path, dialect_b(two_plies()))
    with pytest.raises(BadInput, match="tags, over the limit of 100"):
        load_xml(path, max_markup=100)


def test_a_namespaced_export_reads_like_a_plain_one(tmp_path):
    text = etree.tostring(dialect_b(two_plies())).decode()
    text = text.replace("<CATIA_V5_CPD_Composites_Data_Model ",
                        '<CATIA_V5_CPD_Composites_Data_Model xmlns="urn:example:cpd" ', 1)
    book = read_plybook(write(tmp_path, text))
    assert [p.name for p in book.plies] == ["A", "B"]


def test_draping_dir_is_the_plys_else_its_groups(tmp_path):
    root = dialect_b(two_plies())
    root.find(".//Plies_Group").set("DRAPING_DIR", "POSITIVE")
    root.find(".//Ply[@NAME='B']/PlyAttributes").set("DRAPING_DIR", "Negative")
    assert [p.draping_dir for p in read_plybook(write(tmp_path, root)).plies] == ["POSITIVE", "NEGATIVE"]
    assert read_plybook(write(tmp_path, dialect_b(two_plies()), "none.xml")).plies[0].draping_dir is None
    root.find(".//Ply[@NAME='B']/PlyAttributes").set("DRAPING_DIR", "SIDEWAYS")
    with pytest.raises(BadInput, match="DRAPING_DIR 'SIDEWAYS' is neither POSITIVE nor NEGATIVE") as info:
        read_plybook(write(tmp_path, root, "bad.xml"))
    assert info.value.ply == "B"
