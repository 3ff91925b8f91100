"""Read a CATIA V5 composites plybook (both dialects of plybook-format.md) into plain ply records.

The reader enforces every rule of the format and raises :class:`BadInput`
naming the file, the ply and the fault. Coordinates come out in mm, angles in
degrees, areal weights in kg/m²; ``RawPly`` arrays are numpy, 0-based.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
import shapely
from lxml import etree

from pipeline.errors import BadInput
from pipeline.plybook.xmlsafe import load_xml

MAX_PLIES = 20_000
MAX_NODES_PER_PLY = 2_000_000
MAX_COORDINATE = 1e7
"""A coordinate (in the file's length unit) larger than this in magnitude is no part's (10 km in mm):
refused where it is read, before the geometry squares and sums it past the floats' range."""

LENGTH_TO_MM = {"mm": 1.0, "millimeter": 1.0, "millimetre": 1.0, "cm": 10.0, "m": 1000.0, "meter": 1000.0,
                "metre": 1000.0, "in": 25.4, "inch": 25.4}
ANGLE_TO_DEG = {"deg": 1.0, "degree": 1.0, "degrees": 1.0, "rad": 180.0 / math.pi, "radian": 180.0 / math.pi}
WEIGHT_TO_KG_M2 = {"kg/m2": 1.0, "kg/m^2": 1.0, "kg/m²": 1.0, "g/m2": 1e-3, "g/m^2": 1e-3, "g/m²": 1e-3,
                   "g/mm2": 1e3, "kg/mm2": 1e6}

SYNONYMS = {
    "surface": ("SURFACE", "REF_SURFACE", "REF_SURF"),
    "rosette": ("ROSETTE", "ROSSETTE"),
    "material": ("MATERIAL",),
    "direction": ("DIRECTION",),
    "orientation": ("ORIENTATION",),
}


@dataclass
class RawMaterial:
    """A ``Material`` of the file: only the properties it states (SI-ish units as named)."""

    name: str
    family: Optional[str] = None          # FAMILY: the handling class (dry fabric, prepreg), as the file says it
    architecture: Optional[str] = None    # V5R18 Type: the fibre architecture (Uni-dir, Bi-dir, …), as the file says it
    areal_weight_kg_m2: Optional[float] = None
    thickness_mm: Optional[float] = None
    air_permeable: Optional[bool] = None
    bending_rigidity_Nm: Optional[float] = None
    max_strain: Optional[float] = None

    def stated(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "name" and v is not None}


@dataclass
class RawPly:
    """One ply as the file gives it. Arrays: contour_2d (c, 2), contour_3d (c, 3), nodes_2d (n, 2),
    nodes_3d (n, 3) mm, triangles (m, 3) int 0-based (node order of Mesh_3D)."""

    name: str
    index: int
    sequence: str
    group: Optional[str]
    material: str
    direction_deg: float
    contour_2d: np.ndarray
    contour_3d: np.ndarray
    nodes_2d: np.ndarray
    nodes_3d: np.ndarray
    triangles: np.ndarray
    area_attribute: Optional[float] = None       # as written; unit unknown (mm² or m²)
    perimeter_attribute_mm: Optional[float] = None
    cg_mm: Optional[np.ndarray] = None
    surface: Optional[str] = None
    rosette: Optional[str] = None
    draping_dir: Optional[str] = None            # POSITIVE | NEGATIVE: the ply's, else its Plies_Group's


@dataclass
class RawPlybook:
    path: Path
    part: str
    length_to_mm: float
    materials: dict[str, RawMaterial]
    plies: list[RawPly]
    files_read: list[Path] = field(default_factory=list)   # Collada files loaded


# --------------------------------------------------------------------------- small helpers


def _text(element: Optional[etree._Element]) -> Optional[str]:
    if element is None or element.text is None:
        return None
    return element.text.strip().strip('"').strip("'").strip()


def _child(element: etree._Element, *tags: str) -> Optional[etree._Element]:
    for tag in tags:
        found = element.find(tag)
        if found is not None:
            return found
    return None


def _attr(attrs: dict, key: str) -> Optional[str]:
    for name in SYNONYMS.get(key, (key,)):
        value = attrs.get(name)
        if value is not None:
            return value
    return None


class _Context:
    """What every check needs to build its message: the file and the ply."""

    def __init__(self, path: Path):
        self.path = path
        self.ply: Optional[str] = None

    def fail(self, fault: str) -> BadInput:
        return BadInput(fault, file=self.path, ply=self.ply)

    def number(self, text: Optional[str], what: str) -> Optional[float]:
        if text is None or not text.strip():
            return None
        try:
            value = float(text.strip().strip('"'))
        except ValueError:
            raise self.fail(f"{what} {text!r} is not a number") from None
        if not math.isfinite(value):
            raise self.fail(f"{what} is {text!r}, not a finite number")
        return value

    def count(self, element: etree._Element, attribute: str, actual: int, what: str) -> None:
        stated = element.get(attribute)
        if stated is None:
            return
        try:
            expected = int(stated.strip())
        except ValueError:
            raise self.fail(f"{element.tag} {attribute}={stated!r} is not an integer") from None
        if expected != actual:
            raise self.fail(f"{element.tag} {attribute}={expected} but it holds {actual} {what}")

    def columns(self, element: etree._Element, child: str, names: tuple[str, ...], what: str) -> np.ndarray:
        """Numeric attributes ``names`` of every ``child`` of ``element``, as (n, len(names)) float."""
        children = element.findall(child)
        n = len(children)
        if n > MAX_NODES_PER_PLY:
            raise self.fail(f"{what} has {n} {child} elements, over the limit of {MAX_NODES_PER_PLY}")
        out = np.empty((n, len(names)))
        for k, name in enumerate(names):
            values = [c.get(name) for c in children]
            try:
                out[:, k] = np.asarray(values, dtype=float)
            except (ValueError, TypeError):
                for i, value in enumerate(values):
                    if value is None:
                        raise self.fail(f"{what} {child} {i + 1} has no {name}") from None
                    try:
                        out[i, k] = float(value)
                    except ValueError:
                        raise self.fail(f"{what} {child} {i + 1}: {name}={value!r} is not a number") from None
        bad = ~np.isfinite(out)
        if bad.any():
            i, k = np.argwhere(bad)[0]
            raise self.fail(f"{what} {child} {i + 1}: {names[k]}={children[i].get(names[k])!r} is not finite")
        far = np.abs(out) > MAX_COORDINATE
        if far.any():
            i, k = np.argwhere(far)[0]
            raise self.fail(f"{what} {child} {i + 1}: {names[k]}={children[i].get(names[k])!r} is out of range "
                            f"(more than {MAX_COORDINATE:.0e} in magnitude)")
        return out


# --------------------------------------------------------------------------- units, materials, orientations


def _units(root: etree._Element, ctx: _Context) -> tuple[float, float, float]:
    """(length → mm, angle → deg, surfacic weight → kg/m²) from the first ``Units``."""
    units = root.find(".//Units")
    factors = [1.0, 1.0, 1.0]
    if units is None:
        return tuple(factors)
    for k, (tag, table) in enumerate((("Length", LENGTH_TO_MM), ("Angle", ANGLE_TO_DEG),
                                      ("Surfacic_weight", WEIGHT_TO_KG_M2))):
        value = _text(units.find(tag))
        if value is None:
            continue
        key = value.lower().replace(" ", "")
        if key not in table:
            raise ctx.fail(f"Units/{tag} {value!r} is not one of {', '.join(sorted(set(table)))}")
        factors[k] = table[key]
    return tuple(factors)


def _yes_no(value: Optional[str], ctx: _Context, what: str) -> Optional[bool]:
    if value is None:
        return None
    key = value.strip().lower()
    if key in ("yes", "true", "1", "y"):
        return True
    if key in ("no", "false", "0", "n"):
        return False
    raise ctx.fail(f"{what} {value!r} is neither Yes nor No")


def _materials(root: etree._Element, ctx: _Context, to_mm: float, weight_unit: float) -> dict[str, RawMaterial]:
    """Every ``Material`` with a NAME, from attributes (dialect B) or child elements (dialect A)."""
    found: dict[str, RawMaterial] = {}
    for element in root.iter("Material"):
        name = element.get("NAME")
        if name is None:
            continue
        if name in found:
            raise ctx.fail(f"material {name!r} is defined twice")
        a = element.attrib

        def child(*tags):
            return _text(_child(element, *tags))

        what = f"material {name!r}"
        weight = ctx.number(a.get("AREAL_WEIGHT"), f"{what} AREAL_WEIGHT")
        weight_kg = None if weight is None else weight * 1e-3  # attribute: g/m²
        if weight_kg is None:
            value = ctx.number(a.get("SURFACIC_WEIGHT") or child("Surfacic_weight", "Surfacic_Weight"),
                               f"{what} surfacic weight")
            weight_kg = None if value is None else value * weight_unit
        thickness = ctx.number(a.get("THICKNESS") or a.get("UNCURED_THICKNESS")
                               or child("Uncured_thickness", "Thickness", "Cured_thickness"), f"{what} thickness")
        rigidity = ctx.number(a.get("BENDING_RIGIDITY") or child("Bending_rigidity"), f"{what} bending rigidity")
        strain = ctx.number(a.get("MAX_STRAIN") or child("Max_strain"), f"{what} max strain")
        for label, value in (("areal weight", weight_kg), ("thickness", thickness),
                             ("bending rigidity", rigidity), ("max strain", strain)):
            if value is not None and value <= 0:
                raise ctx.fail(f"{what} has {label} {value:g}, not positive")
        found[name] = RawMaterial(
            name=name,
            family=a.get("FAMILY") or child("Family"),
            architecture=a.get("TYPE") or child("Type"),
            areal_weight_kg_m2=weight_kg,
            thickness_mm=None if thickness is None else thickness * to_mm,
            air_permeable=_yes_no(a.get("AIR_PERMEABLE") or child("Air_permeable"), ctx, f"{what} air permeability"),
            bending_rigidity_Nm=rigidity,
            max_strain=strain,
        )
    return found


def _orientations(root: etree._Element, ctx: _Context, to_deg: float) -> dict[str, float]:
    table = {}
    for element in root.iter("Orientation"):
        name = element.get("NAME")
        if name is not None:
            value = ctx.number(element.get("VALUE"), f"orientation {name!r} VALUE")
            if value is not None:
                table[name] = value * to_deg
    return table


# --------------------------------------------------------------------------- geometry of one ply


def _contour(ply: etree._Element, tag: str, names: tuple[str, ...], ctx: _Context, to_mm: float) -> Optional[np.ndarray]:
    element = ply.find(tag)
    if element is None:
        return None
    points = ctx.columns(element, "Point", names, tag)
    ctx.count(element, "POINTS_COUNT", len(points), "points")
    if len(points) > 3 and np.allclose(points[0], points[-1]):
        points = points[:-1]  # explicitly closed: drop the repeated first point
    if len(points) < 3:
        raise ctx.fail(f"{tag} has {len(points)} points; a contour needs at least 3")
    return points * to_mm


def _node_ids(element: etree._Element, ctx: _Context, what: str) -> np.ndarray:
    ids = [node.get("ID") for node in element.findall("Node")]
    if any(i is None for i in ids):
        raise ctx.fail(f"{what} Node {ids.index(None) + 1} has no ID")
    ids = np.asarray([i.strip() for i in ids])
    unique = np.unique(ids)
    if len(unique) != len(ids):
        values, counts = np.unique(ids, return_counts=True)
        raise ctx.fail(f"{what} node ID {str(values[counts > 1][0])!r} is used twice")
    return ids


def _lookup(ids: np.ndarray, wanted: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions of ``wanted`` in ``ids`` and a mask of the ones found."""
    order = np.argsort(ids)
    pos = np.searchsorted(ids[order], wanted)
    pos = np.clip(pos, 0, len(ids) - 1)
    found = ids[order][pos] == wanted
    return order[pos], found


def _inline_meshes(ply: etree._Element, ctx: _Context, to_mm: float):
    m3, m2 = ply.find("Mesh_3D"), ply.find("Mesh_2D")
    if m3 is None and m2 is None:
        return None
    if m3 is None or m2 is None:
        raise ctx.fail(f"has {'Mesh_2D' if m3 is None else 'Mesh_3D'} but no {'Mesh_3D' if m3 is None else 'Mesh_2D'}")
    nodes_3d = ctx.columns(m3, "Node", ("X", "Y", "Z"), "Mesh_3D") * to_mm
    ctx.count(m3, "NODES_COUNT", len(nodes_3d), "nodes")
    ids_3d = _node_ids(m3, ctx, "Mesh_3D")
    triangles_el = m3.findall("Triangle")
    ctx.count(m3, "TRIANGLES_COUNT", len(triangles_el), "triangles")
    if not triangles_el:
        raise ctx.fail("Mesh_3D has no triangles")
    corners = []
    for k, tri in enumerate(triangles_el):
        names = (tri.get("N1"), tri.get("N2"), tri.get("N3"))
        if None in names:
            raise ctx.fail(f"Mesh_3D Triangle {k + 1} lacks N1, N2 or N3")
        corners.append([n.strip() for n in names])
    corners = np.asarray(corners)
    index, found = _lookup(ids_3d, corners.ravel())
    if not found.all():
        k = int(np.argmin(found))
        raise ctx.fail(f"Mesh_3D Triangle {k // 3 + 1} names node {str(corners.ravel()[k])!r}, which does not exist")
    triangles = index.reshape(-1, 3)
    nodes_2d_any = ctx.columns(m2, "Node", ("X", "Y"), "Mesh_2D") * to_mm
    ctx.count(m2, "NODES_COUNT", len(nodes_2d_any), "nodes")
    ids_2d = _node_ids(m2, ctx, "Mesh_2D")
    if len(ids_2d) != len(ids_3d):
        raise ctx.fail(f"Mesh_2D has {len(ids_2d)} nodes, Mesh_3D {len(ids_3d)}; they must carry the same IDs")
    where, found = _lookup(ids_2d, ids_3d)
    if not found.all():
        raise ctx.fail(f"Mesh_3D node {str(ids_3d[np.argmin(found)])!r} has no Mesh_2D node of the same ID")
    return nodes_2d_any[where], nodes_3d, triangles


DRAPING = {"positive": "POSITIVE", "negative": "NEGATIVE"}


def _draping(ply_value: Optional[str], group_value: Optional[str], ctx: _Context) -> Optional[str]:
    """DRAPING_DIR of a ply (else of its group) as POSITIVE or NEGATIVE; None when neither gives one."""
    for value, where in ((ply_value, "DRAPING_DIR"), (group_value, "its Plies_Group's DRAPING_DIR")):
        if value is not None and value.strip():
            key = value.strip().strip('"').lower()
            if key not in DRAPING:
                raise ctx.fail(f"{where} {value!r} is neither POSITIVE nor NEGATIVE")
            return DRAPING[key]
    return None


def _check_contour_2d(contour: np.ndarray, ctx: _Context) -> None:
    ring = shapely.LinearRing(contour)
    if not ring.is_simple or not shapely.Polygon(contour).is_valid:
        reason = shapely.is_valid_reason(shapely.Polygon(contour))
        raise ctx.fail(f"Contour_2D crosses itself ({reason})")


# --------------------------------------------------------------------------- the plybook


def _drop_namespaces(root: etree._Element) -> None:
    """Element names without namespaces, so a namespaced export reads like a plain one."""
    if not any(isinstance(el.tag, str) and el.tag.startswith("{") for el in (root, *root[:8])):
        return
    for element in root.iter():
        if isinstance(element.tag, str) and element.tag.startswith("{"):
            element.tag = etree.QName(element).localname
    etree.cleanup_namespaces(root)


def read_plybook(path: Path, collada_loader=None) -> RawPlybook:
    """Read and check a plybook. ``collada_loader(folder, ply_element, ctx, to_mm)`` supplies meshes
    of Collada-only plies (see :mod:`pipeline.plybook.collada`); it returns ``(nodes_2d, nodes_3d,
    triangles, files)`` in mm, or None when the ply names no Collada file."""
    from pipeline.plybook.collada import load_collada_meshes

    collada_loader = collada_loader or load_collada_meshes
    path = Path(path)
    tree = load_xml(path)
    root = tree.getroot()
    _drop_namespaces(root)
    ctx = _Context(path)
    to_mm, to_deg, weight_unit = _units(root, ctx)
    materials = _materials(root, ctx, to_mm, weight_unit)
    orientations = _orientations(root, ctx, to_deg)
    part_el = root if root.tag == "Part" else root.find(".//Part")
    part = (part_el.get("NAME") if part_el is not None else None) or root.get("NAME") or path.stem

    ply_elements = list(root.iter("Ply"))
    if not ply_elements:
        raise ctx.fail("holds no Ply element")
    if len(ply_elements) > MAX_PLIES:
        raise ctx.fail(f"holds {len(ply_elements)} plies, over the limit of {MAX_PLIES}")
    plies: list[RawPly] = []
    names: set[str] = set()
    files_read: list[Path] = []
    for index, element in enumerate(ply_elements):
        name = element.get("NAME")
        ctx.ply = None
        if name is None or not name.strip():
            raise ctx.fail(f"Ply number {index + 1} (line {element.sourceline}) has no NAME")
        ctx.ply = name
        if name in names:
            raise ctx.fail("the name is used by an earlier ply; ply names must be unique")
        names.add(name)
        attrs = dict(element.attrib)
        attributes_el = element.find("PlyAttributes")
        if attributes_el is not None:
            attrs.update(attributes_el.attrib)
        sequence_el = next((a for a in element.iterancestors() if a.tag == "Sequence"), None)
        group_el = next((a for a in element.iterancestors() if a.tag == "Plies_Group"), None)
        group = None if group_el is None else group_el.get("NAME")
        sequence = (sequence_el.get("NAME") if sequence_el is not None else None) or group or "Sequence"

        material = _attr(attrs, "material")
        if material is None or not material.strip():
            raise ctx.fail("names no MATERIAL")
        direction = ctx.number(_attr(attrs, "direction"), "DIRECTION")
        if direction is not None:
            direction *= to_deg
        else:
            orientation = _attr(attrs, "orientation")
            if orientation is None:
                direction = 0.0
            elif orientation in orientations:
                direction = orientations[orientation]
            else:
                try:
                    direction = float(orientation) * to_deg
                except ValueError:
                    raise ctx.fail(f"ORIENTATION {orientation!r} is not defined in Orientations") from None
                if not math.isfinite(direction):
                    raise ctx.fail(f"ORIENTATION {orientation!r} is not finite")

        contour_3d = _contour(element, "Contour_3D", ("X", "Y", "Z"), ctx, to_mm)
        contour_2d = _contour(element, "Contour_2D", ("X", "Y"), ctx, to_mm)
        if contour_3d is None or contour_2d is None:
            missing = " and ".join(t for t, c in (("Contour_3D", contour_3d), ("Contour_2D", contour_2d)) if c is None)
            raise ctx.fail(f"has no {missing}")
        if len(contour_2d) != len(contour_3d):
            raise ctx.fail(f"Contour_2D has {len(contour_2d)} points, Contour_3D {len(contour_3d)}; "
                           "point k of one must match point k of the other")
        _check_contour_2d(contour_2d, ctx)

        meshes = _inline_meshes(element, ctx, to_mm)
        if meshes is None:
            loaded = collada_loader(path.parent, element, ctx, to_mm)
            if loaded is None:
                raise ctx.fail("has neither Mesh_2D/Mesh_3D nor Collada_2D/Collada_3D paths")
            *meshes, used = loaded
            files_read.extend(used)
        nodes_2d, nodes_3d, triangles = meshes

        cg = [ctx.number(attrs.get(k), k) for k in ("CG_X", "CG_Y", "CG_Z")]
        plies.append(RawPly(
            name=name, index=index, sequence=sequence, group=group, material=material.strip(),
            direction_deg=float(direction), contour_2d=contour_2d, contour_3d=contour_3d,
            nodes_2d=nodes_2d, nodes_3d=nodes_3d, triangles=triangles,
            area_attribute=ctx.number(attrs.get("AREA"), "AREA"),
            perimeter_attribute_mm=(lambda p: None if p is None else p * to_mm)(ctx.number(attrs.get("PERIMETER"), "PERIMETER")),
            cg_mm=None if None in cg else np.asarray(cg) * to_mm,
            surface=_attr(attrs, "surface"), rosette=_attr(attrs, "rosette"),
            draping_dir=_draping(attrs.get("DRAPING_DIR"), None if group_el is None else group_el.get("DRAPING_DIR"), ctx),
        ))
    return RawPlybook(path=path, part=part, length_to_mm=to_mm, materials=materials, plies=plies, files_read=files_read)
