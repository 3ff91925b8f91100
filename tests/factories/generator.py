"""Random valid plybooks (docs plybook-format.md) for property tests and benches.

API::

    part = generate(7, n_plies=12, surface="concave", dialect="mixed", slivers=True)
    path = part.write(folder)        # folder/<part.name>.xml, + folder/Collada/*.dae of Collada-only plies
    part.summary()                   # surface kind, radius, axis, concave, plies' shapes ... (JSON-able)
    for part in corpus(30, seed0=100): ...      # varied surfaces, dialects and options

Everything is deterministic per seed. Lengths are mm, angles degrees, in the part frame P.

How a part is made. The tool is a ``pipeline.geometry.surface.Surface``: a plane of any
orientation, or a concave or convex circular cylinder (radius 800-5000 mm) about an axis of
any direction; the frame's origin is metres away. Each ply is a polygon (rectangle, strip,
L-shape, trapezoid; 0.15-2.5 m) in design coordinates (u, v) on the developable surface,
inside a window |u| <= S that keeps the wall slope within ``max_slope_deg`` of the s = 0 line
(the cylinder's bottom or crown line). It is meshed there by ``make_samples.mesh_polygon``
(boundary loop first, counter-clockwise), then
- into the form: (s, t) = (±u, v) → ``Surface.points`` (an isometry); the sign makes
  (u, v) counter-clockwise appear counter-clockwise seen from the plies' side;
- onto the table: a rotation by an arbitrary angle and an offset of metres of (u, v).
So the flat pattern seen from above has the handedness of the form seen from the plies'
side, the Mesh_3D triangles (counter-clockwise in (u, v)) have right-hand normals toward the
plies, and DRAPING_DIR is POSITIVE: all three indications of the plies' side agree.
``ambiguous="draping"`` writes NEGATIVE instead; ``ambiguous="mirror"`` mirrors every flat
pattern: files the format says must be refused as ambiguous.

Exporter habits: coordinates written with ``decimals`` decimals; straight edges densified
with collinear points (mesh_polygon) and, with ``slivers``, boundary points bowed out by about
the rounding (0.05-2 units of the last decimal), each closing a near-zero-area sliver triangle
whose orientation is arbitrary once rounded; duplicate nodes (a second ID at the same coordinates, taken by the
triangles on one side of it); Mesh_2D written in another order than Mesh_3D, IDs not from 1.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Optional, Union

import numpy as np
from lxml import etree
from shapely.affinity import rotate, scale
from shapely.geometry import Polygon

from factories.shapes import make_samples, rotation
from pipeline.geometry.measure import mesh_area_mm2, mesh_centroid, polyline_length_mm
from pipeline.geometry.surface import Surface

SURFACES = ("plane", "concave", "convex")
DIALECTS = ("A", "B", "mixed")
SHAPES = ("rectangle", "strip", "l_shape", "trapezoid")
AMBIGUOUS = (None, "draping", "mirror")
LIBRARY_MATERIALS = ("CF-NCF-300", "CF-NCF-600", "CF-WOVEN-200-TW")   # names in data/materials.json
TYPES = ("Uni-dir", "Bi-dir", "Fabric", "NCF", "Woven", "Biaxial", "UD")
UNKNOWN_TYPES = ("Spacer-3D", "Hybrid braid")
FIBRES = {"T700": 1.80, "HTS40": 1.77, "IM7": 1.78, "AS4": 1.79, "E-glass": 2.54}   # g/cm³
ORIENTATIONS = {**make_samples.ORIENTATION_NAMES, 30.0: "30/-60", -60.0: "-60/30", 15.0: "15/-75"}
WINDOW_S_MAX_MM = 1600.0        # half-width of the plies' window across the tool


@dataclass
class GeneratedPly:
    """One ply. ``uv`` (n, 2) design coordinates, ``nodes_2d`` (n, 2) flat, ``nodes_3d`` (n, 3)
    form, ``triangles`` (m, 3) 0-based, ``contour`` (b,) node indices of the boundary loop, mm."""

    name: str
    shape: str
    style: str                     # "A": attributes on Ply; "B": PlyAttributes child
    material: str
    direction_deg: float
    group: str
    sequence: str
    outline_uv: Polygon            # the designed polygon, exact
    uv: np.ndarray
    nodes_2d: np.ndarray
    nodes_3d: np.ndarray
    triangles: np.ndarray
    contour: np.ndarray
    slivers: list[int] = field(default_factory=list)                 # triangle indices
    duplicates: list[tuple[int, int]] = field(default_factory=list)  # (node, its copy)
    collada: bool = False          # meshes only in Collada files
    id_base: int = 1               # node k has ID id_base + k
    order_2d: Optional[np.ndarray] = None   # the order Mesh_2D lists the nodes in (None: as Mesh_3D)

    @property
    def area_mm2(self) -> float:
        return mesh_area_mm2(self.nodes_3d, self.triangles)


@dataclass
class GeneratedPart:
    """A generated plybook: ``xml`` (bytes), ``collada`` {path relative to the XML's folder: bytes},
    the true ``surface`` with the plies' side, the plies in stacking order and the settings."""

    seed: int
    name: str
    xml: bytes
    surface: Surface
    window_mm: tuple[float, float]       # (S, T): plies within |u| <= S, |v| <= T/2
    plies: list[GeneratedPly]
    materials: dict[str, dict]           # in the file: name → {"style", "type", ...}
    touching: list[tuple[str, str]]      # pairs designed to share an edge and no area
    settings: dict
    collada: dict[str, bytes] = field(default_factory=dict)

    @property
    def ambiguous(self) -> Optional[str]:
        return self.settings["ambiguous"]

    @property
    def label(self) -> str:
        """A short id for tests and bench tables, e.g. ``s7-concave-R2150-mixed-12p-slivers``."""
        s = self.settings
        kind = s["surface"] + (f"-R{self.surface.radius:.0f}" if self.surface.kind == "cylinder" else "")
        extras = [k for k in ("slivers", "collada") if s[k]] + [f"ambiguous-{s['ambiguous']}"] * bool(s["ambiguous"])
        return "-".join([f"s{self.seed}", kind, s["dialect"], f"{len(self.plies)}p", *extras])

    def summary(self) -> dict:
        """Plain (JSON-able) facts of the part, for test ids and bench tables."""
        sf = self.surface
        vec = lambda v: None if v is None else [round(float(x), 6) for x in v]  # noqa: E731
        shapes = {k: sum(p.shape == k for p in self.plies) for k in SHAPES}
        return {"label": self.label, "seed": self.seed, **self.settings, "kind": sf.kind,
                "concave": sf.concave, "radius_mm": sf.radius, "axis": vec(sf.axis), "normal": vec(sf.normal),
                "origin_mm": vec(sf.origin), "n_plies": len(self.plies), "shapes": shapes,
                "nodes": sum(len(p.uv) for p in self.plies),
                "sliver_triangles": sum(len(p.slivers) for p in self.plies),
                "duplicate_nodes": sum(len(p.duplicates) for p in self.plies),
                "collada_plies": sum(p.collada for p in self.plies), "touching": [list(t) for t in self.touching],
                "file_materials": sorted(self.materials), "xml_bytes": len(self.xml)}

    def write(self, folder: Union[str, Path]) -> Path:
        """Write ``folder/<name>.xml`` (and its Collada files); return the XML's path."""
        folder = Path(folder)
        for relative, data in self.collada.items():
            (folder / relative).parent.mkdir(parents=True, exist_ok=True)
            (folder / relative).write_bytes(data)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{self.name}.xml"
        path.write_bytes(self.xml)
        return path


# --------------------------------------------------------------------------- tool surface


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def random_surface(rng: np.random.Generator, kind: str, max_slope_deg: float) -> tuple[Surface, float]:
    """A tool ``Surface`` of ``kind`` (plane | concave | convex) placed at random in P, and the
    half-width S (mm) of the plies' window across it (slope within ``max_slope_deg`` of s = 0)."""
    origin = rng.uniform(-6000.0, 6000.0, size=3)
    if kind == "plane":
        return Surface.plane(origin, _unit(rng), first_hint=_unit(rng)), float(rng.uniform(700.0, WINDOW_S_MAX_MM))
    radius = float(rng.uniform(800.0, 5000.0))
    surface = Surface.cylinder(origin, _unit(rng), radius, concave=kind == "concave", reference=_unit(rng))
    return surface, min(radius * math.radians(max_slope_deg), WINDOW_S_MAX_MM)


def design_to_st(surface: Surface, uv: np.ndarray) -> np.ndarray:
    """(s, t) (n, 2) of design points ``uv`` (n, 2): s = -u where ∂s × ∂t points away from the
    plies (inside a concave cylinder), so (u, v) counter-clockwise is counter-clockwise seen
    from the plies' side on every surface."""
    return uv * np.array([-1.0 if surface.concave else 1.0, 1.0])


# --------------------------------------------------------------------------- ply shapes and layout


def random_shape(rng: np.random.Generator, kind: str) -> Polygon:
    """A centred design polygon of ``kind``, long side along v, mm (make_samples' shapes)."""
    u = lambda lo, hi: float(rng.uniform(lo, hi))  # noqa: E731
    if kind == "rectangle":
        long_mm = u(300, 2500)
        return make_samples.rectangle(long_mm, u(200, min(long_mm, 1400)))
    if kind == "strip":
        return make_samples.rectangle(u(800, 2500), u(150, 300))
    if kind == "l_shape":
        length, width = u(500, 2200), u(400, 1200)
        return make_samples.l_shape(length, width, length * u(0.3, 0.6), width * u(0.3, 0.6))
    wide = u(300, 1300)
    return make_samples.trapezoid(u(400, 2500), wide, wide * u(0.3, 0.9))


def _fit_across(rng, shape: Polygon, half_s: float) -> tuple[Polygon, float]:
    """The shape and a turn (deg) whose u-extent fits the window 2·half_s (turned along v, else narrowed)."""
    turn = float(rng.uniform(-180, 180)) if rng.random() < 0.4 else float(rng.choice([0, 90, 180, 45, -45]))
    for angle in (turn, 0.0):
        x0, _, x1, _ = rotate(shape, angle, origin=(0, 0)).bounds
        if x1 - x0 <= 1.9 * half_s:
            return shape, angle
    x0, _, x1, _ = shape.bounds
    return scale(shape, 1.8 * half_s / (x1 - x0), 1.0, origin=(0, 0)), 0.0


def _inside(polygon: Polygon, half_s: float, half_t: float) -> bool:
    x0, y0, x1, y1 = polygon.bounds
    return -half_s <= x0 and x1 <= half_s and -half_t <= y0 and y1 <= half_t


def layout(rng, n_plies: int, half_s: float, touch_share: float = 0.2):
    """``(kinds, designs, touching, T)``: shape kinds and ``make_samples.PlyDesign``s in stacking
    order on the window |u| <= S = ``half_s``, |v| <= T/2, T sized so the stack is 2.5-5 plies
    deep (many overlaps); ``touching`` the (earlier, later) index pairs placed edge to edge: a
    rectangle beside an earlier rectangle, same turn, sharing part of a side and no area."""
    kinds = [str(rng.choice(SHAPES, p=[0.4, 0.2, 0.2, 0.2])) for _ in range(n_plies)]
    fitted = [_fit_across(rng, random_shape(rng, k), half_s) for k in kinds]
    turned = [rotate(s, a, origin=(0, 0)) for s, a in fitted]
    longest = max(p.bounds[3] - p.bounds[1] for p in turned)
    half_t = 0.5 * max(longest * 1.05, sum(p.area for p in turned) / (2 * half_s * rng.uniform(2.5, 5.0)))
    designs, touching = [], []
    for k, ((shape, turn), placed) in enumerate(zip(fitted, turned)):
        design = None
        partners = [j for j in range(k) if kinds[j] in ("rectangle", "strip")]
        if kinds[k] in ("rectangle", "strip") and partners and rng.random() < touch_share:
            j = int(rng.choice(partners))
            other = designs[j]
            (sx0, sy0, sx1, sy1), (x0, y0, x1, y1) = other.shape.bounds, shape.bounds
            slide = rng.uniform(-0.3, 0.3) * min(sy1 - sy0, y1 - y0)
            for side in rng.permutation([-1.0, 1.0]):
                offset = rotation(other.turn_deg) @ [side * ((sx1 - sx0) + (x1 - x0)) / 2, slide]
                candidate = make_samples.PlyDesign("", shape, tuple(np.add(other.center, offset)), other.turn_deg)
                if _inside(candidate.placed(), half_s, half_t):
                    design = candidate
                    touching.append((j, k))
                    break
        if design is None:
            x0, y0, x1, y1 = placed.bounds
            center = (rng.uniform(-half_s - x0, half_s - x1), rng.uniform(-half_t - y0, half_t - y1))
            design = make_samples.PlyDesign("", shape, center, turn)
        designs.append(design)
    return kinds, designs, touching, 2 * half_t


# --------------------------------------------------------------------------- exporter habits


def add_slivers(uv, triangles, loop, rng, count: int, size_mm: float):
    """Bow ``count`` boundary edges (a, b) of ``loop`` out by 0.05-2 × ``size_mm`` at a point m,
    adding the sliver (a, m, b) (counter-clockwise) and m to the loop. ``uv`` (n, 2),
    ``triangles`` (m, 3). Returns uv, triangles, loop and the slivers' triangle indices."""
    uv, triangles, loop = list(uv), list(map(tuple, triangles)), list(loop)
    slivers = []
    for i in sorted(rng.choice(len(loop), size=min(count, len(loop)), replace=False), reverse=True):
        a, b = loop[i], loop[(i + 1) % len(loop)]
        pa, pb = uv[a], uv[b]
        d = pb - pa
        m = pa + d * rng.uniform(0.25, 0.75) + rng.uniform(0.05, 2.0) * size_mm * np.array([d[1], -d[0]]) / np.hypot(*d)
        uv.append(m)
        slivers.append(len(triangles))
        triangles.append((a, len(uv) - 1, b))
        loop.insert(i + 1, len(uv) - 1)
    return np.asarray(uv), np.asarray(triangles), np.asarray(loop), slivers


def add_duplicates(uv, triangles, rng, count: int):
    """Give ``count`` nodes a copy (same coordinates, new index) that the triangles on one side of
    the node use instead. Returns uv, triangles, [(node, copy)]."""
    uv, triangles, pairs = uv.copy(), triangles.copy(), []
    used = np.bincount(triangles.ravel(), minlength=len(uv))
    for node in rng.choice(np.flatnonzero(used >= 2), size=count, replace=False):
        around = np.flatnonzero((triangles == node).any(axis=1))
        centre = uv[triangles[around]].mean(axis=1) - uv[node]
        half = around[np.argsort(np.arctan2(centre[:, 1], centre[:, 0]))[: len(around) // 2]]
        triangles[half] = np.where(triangles[half] == node, len(uv), triangles[half])
        uv = np.vstack([uv, uv[node]])
        pairs.append((int(node), len(uv) - 1))
    return uv, triangles, pairs


# --------------------------------------------------------------------------- XML


def _num(x: float, decimals: int) -> str:
    text = f"{x:.{decimals}f}"
    text = text.rstrip("0").rstrip(".") if "." in text else text
    return "0" if text in ("-0", "") else text


def _points(parent, tag: str, points: np.ndarray, decimals: int, ids=None):
    for k, p in enumerate(points):
        attrs = {} if ids is None else {"ID": str(ids[k])}
        attrs.update(zip("XYZ", (_num(c, decimals) for c in p)))
        etree.SubElement(parent, tag, attrs)


def geometry(el, ply: GeneratedPly, decimals: int, collada_paths=None) -> None:
    """Contour_3D, Contour_2D and the meshes (inline, or the Collada paths) of ``ply`` under ``el``."""
    for tag, nodes in (("Contour_3D", ply.nodes_3d), ("Contour_2D", ply.nodes_2d)):
        _points(etree.SubElement(el, tag, POINTS_COUNT=str(len(ply.contour))), "Point", nodes[ply.contour], decimals)
    if collada_paths:
        for tag, path in zip(("Collada_2D", "Collada_3D"), collada_paths):
            etree.SubElement(el, tag, PATH=path)
        return
    ids = ply.id_base + np.arange(len(ply.uv))
    m3 = etree.SubElement(el, "Mesh_3D", NODES_COUNT=str(len(ids)), TRIANGLES_COUNT=str(len(ply.triangles)))
    _points(m3, "Node", ply.nodes_3d, decimals, ids)
    for t in ids[ply.triangles]:
        etree.SubElement(m3, "Triangle", N1=str(t[0]), N2=str(t[1]), N3=str(t[2]))
    order = np.arange(len(ids)) if ply.order_2d is None else ply.order_2d
    m2 = etree.SubElement(el, "Mesh_2D", NODES_COUNT=str(len(ids)))
    _points(m2, "Node", ply.nodes_2d[order], decimals, ids[order])


def collada_mesh(vertices: np.ndarray, triangles: np.ndarray, decimals: int) -> bytes:
    """A minimal COLLADA 1.4.1 document (unit mm) with one triangle mesh, vertices in the given order."""
    ns = "http://www.collada.org/2005/11/COLLADASchema"
    root = etree.Element("COLLADA", nsmap={None: ns}, version="1.4.1")
    asset = etree.SubElement(root, "asset")
    etree.SubElement(asset, "unit", meter="0.001", name="millimeter")
    etree.SubElement(asset, "up_axis").text = "Z_UP"
    geometries = etree.SubElement(root, "library_geometries")
    mesh = etree.SubElement(etree.SubElement(geometries, "geometry", id="ply"), "mesh")
    source = etree.SubElement(mesh, "source", id="ply-pos")
    flat = np.column_stack([vertices, np.zeros((len(vertices), 3 - vertices.shape[1]))]).ravel()
    array = etree.SubElement(source, "float_array", id="ply-pos-array", count=str(len(flat)))
    array.text = " ".join(_num(x, decimals) for x in flat)
    accessor = etree.SubElement(etree.SubElement(source, "technique_common"), "accessor", source="#ply-pos-array",
                                count=str(len(vertices)), stride="3")
    for axis in "XYZ":
        etree.SubElement(accessor, "param", name=axis, type="float")
    etree.SubElement(etree.SubElement(mesh, "vertices", id="ply-vtx"), "input", semantic="POSITION", source="#ply-pos")
    tris = etree.SubElement(mesh, "triangles", count=str(len(triangles)))
    etree.SubElement(tris, "input", semantic="VERTEX", source="#ply-vtx", offset="0")
    etree.SubElement(tris, "p").text = " ".join(map(str, np.asarray(triangles).ravel()))
    return etree.tostring(root, xml_declaration=True, encoding="utf-8", pretty_print=True)


def _file_materials(rng, dialect: str) -> dict[str, dict]:
    """1-4 materials that only the file defines (names in no library), each in dialect A or B form."""
    materials = {}
    for k in range(int(rng.integers(1, 5))):
        fibre = str(rng.choice(list(FIBRES)))
        kind = str(rng.choice(UNKNOWN_TYPES if rng.random() < 0.15 else TYPES))
        grams = int(rng.choice([150, 200, 245, 300, 450, 600]))
        thickness = grams / FIBRES[fibre] / 0.55 / 1000.0      # mm at 55 % fibre volume
        style = dialect if dialect != "mixed" else str(rng.choice(["A", "B"]))
        materials[f"{fibre} {kind} {grams} #{k + 1}"] = {
            "style": style, "type": kind, "areal_weight_g_m2": grams, "cured_thickness_mm": round(thickness, 3),
            "uncured_thickness_mm": round(thickness * 1.15, 3), "width_mm": int(rng.choice([1000, 1270, 1500])),
            "air_permeable": None if rng.random() < 0.4 else bool(rng.random() < 0.2)}
    return materials


def _part_header(part, dialect: str, surface: Surface, materials: dict) -> None:
    """Units, Rosettes, Materials (dialect A), Material (dialect B) and Orientations under ``part``."""
    if dialect != "B":
        units = etree.SubElement(part, "Units")
        for tag, text in (("Length", '"mm"'), ("Angle", '"deg"'), ("Surfacic_weight", '"Kg/m2"')):
            etree.SubElement(units, tag).text = text
        rosette = etree.SubElement(etree.SubElement(part, "Rosettes"), "Rosette", NAME="Rosette.1")
        z = surface.normals_at(np.zeros((1, 2)))[0]
        for tag, axis in zip("XYZ", (surface.second, np.cross(z, surface.second), z)):
            etree.SubElement(rosette, tag).text = ",".join(_num(c, 6) for c in axis)
    listing = None
    for name, m in materials.items():
        if m["style"] == "A":
            listing = etree.SubElement(part, "Materials") if listing is None else listing
            el = etree.SubElement(listing, "Material", NAME=name)
            for tag, value in (("Type", m["type"]), ("Cured_thickness", m["cured_thickness_mm"]),
                               ("Uncured_thickness", m["uncured_thickness_mm"]), ("Width", m["width_mm"]),
                               ("Surfacic_weight", m["areal_weight_g_m2"] / 1000.0)):      # kg/m², per Units
                etree.SubElement(el, tag).text = str(value)
        else:
            extra = {} if m["air_permeable"] is None else {"AIR_PERMEABLE": "Yes" if m["air_permeable"] else "No"}
            etree.SubElement(part, "Material", NAME=name, FAMILY="DRY_FABRIC", AREAL_WEIGHT=str(m["areal_weight_g_m2"]),
                             THICKNESS=str(m["uncured_thickness_mm"]), **extra)
    if dialect != "B":
        orientations = etree.SubElement(part, "Orientations")
        for value, name in ORIENTATIONS.items():
            etree.SubElement(orientations, "Orientation", NAME=name, VALUE=_num(value, 3))


def _group_elements(root, part, dialect: str, groups: list[str], draping: str, rng) -> dict:
    """A ``Plies_Group`` per name, in order: the first ones in ``part`` directly or in a
    ``Stacking`` (dialect A: all in a Stacking), the rest under the root (after ``part``)."""
    in_part = len(groups) if dialect == "A" else int(rng.integers(0, len(groups) + 1))
    elements, stacking = {}, None
    for k, group in enumerate(groups):
        if k >= in_part:
            level = "root"
        else:
            level = {"A": "stacking", "B": "part"}.get(dialect) or str(rng.choice(["part", "stacking"]))
        if level == "stacking":
            if stacking is None:
                stacking = etree.SubElement(part, "Stacking", NAME="Stacking", TYPE="Engineering")
            elements[group] = etree.SubElement(stacking, "Plies_Group", NAME=group, REF_SURFACE="Surface.1",
                                               DRAPING_DIR=draping.capitalize(), ROSETTE="Rosette.1", STRUCTURAL="Yes")
        else:
            stacking = None
            elements[group] = etree.SubElement(root if level == "root" else part, "Plies_Group", NAME=group,
                                               ROSETTE=" ", SURFACE="Inverse.TOOLSURFACE", STRUCTURAL="No",
                                               DRAPING_DIR=draping)
    return elements


def _ply_element(sequence, ply: GeneratedPly, draping: str):
    """The ``Ply`` with its attributes: on itself (style A, AREA mm²) or on PlyAttributes (style B, AREA m²)."""
    area = ply.area_mm2
    cg = {f"CG_{c}": _num(v, 2) for c, v in zip("XYZ", mesh_centroid(ply.nodes_3d, ply.triangles))}
    perimeter = f"{polyline_length_mm(ply.nodes_3d[ply.contour]):.2f}"
    if ply.style == "A":
        return etree.SubElement(sequence, "Ply", NAME=ply.name, MATERIAL=ply.material,
                                ORIENTATION=ORIENTATIONS[ply.direction_deg], ROSETTE="Rosette.1",
                                REF_SURFACE="Surface.1", DRAPING_DIR=draping.capitalize(), **cg,
                                AREA=f"{area:.1f}", PERIMETER=perimeter)
    el = etree.SubElement(sequence, "Ply", NAME=ply.name)
    etree.SubElement(el, "PlyAttributes", AREA=f"{area / 1e6:.5f}", **cg, COST="0", WEIGHT="0",
                     REF_SURF="Inverse.TOOLSURFACE", ROSSETTE="RefAxis_3D", PERIMETER=perimeter,
                     DRAPING_DIR=draping, MATERIAL=ply.material, DIRECTION=_num(ply.direction_deg, 3))
    return el


def write_xml(part_name: str, dialect: str, surface: Surface, materials: dict, plies: list[GeneratedPly],
              decimals: int, draping: str, rng) -> tuple[bytes, dict[str, bytes]]:
    """The plybook and its Collada files {path relative to the XML's folder: bytes}. Groups and
    sequences follow the plies' order, so document order is stacking order."""
    root = etree.Element("CATIA_V5_CPD_Composites_Data_Model", VERSION="1.0")
    part = etree.SubElement(root, "Part", NAME=part_name)
    _part_header(part, dialect, surface, materials)
    groups = _group_elements(root, part, dialect, list(dict.fromkeys(p.group for p in plies)), draping, rng)
    sequences, collada = {}, {}
    for ply in plies:
        key = (ply.group, ply.sequence)
        if key not in sequences:
            sequences[key] = etree.SubElement(groups[ply.group], "Sequence", NAME=ply.sequence)
        paths = None
        if ply.collada:
            paths = [f"Collada/{part_name}_{ply.name}_{d}.dae" for d in ("2D", "3D")]
            collada[paths[0]] = collada_mesh(ply.nodes_2d, ply.triangles, decimals)
            collada[paths[1]] = collada_mesh(ply.nodes_3d, ply.triangles, decimals)
        geometry(_ply_element(sequences[key], ply, draping), ply, decimals, paths)
    head = '<?xml version="1.0" encoding="utf-8"?>\n'
    if dialect != "B":
        head += "<!DOCTYPE Part [\n<!-- CATIA V5R18 -->\n<!-- XML export of CPD data -->\n]>\n"
    return (head + etree.tostring(root, encoding="unicode", pretty_print=True)).encode("utf-8"), collada


# --------------------------------------------------------------------------- the part


def mesh_ply(rng, outline: Polygon, surface: Surface, spacing_mm: float, decimals: int, slivers: bool,
             duplicates: bool, mirror: bool) -> dict:
    """The meshes of one ply: ``uv``, ``nodes_2d``, ``nodes_3d``, ``triangles``, ``contour``,
    ``slivers``, ``duplicates`` (see :class:`GeneratedPly`); ``mirror`` flips the flat pattern."""
    uv, triangles, n_boundary = make_samples.mesh_polygon(outline, spacing_mm)
    loop, sliver_ids, pairs = np.arange(n_boundary), [], []
    if slivers:
        uv, triangles, loop, sliver_ids = add_slivers(uv, triangles, loop, rng, max(1, n_boundary // 10),
                                                      10.0 ** -decimals)
    if duplicates and rng.random() < 0.5:
        uv, triangles, pairs = add_duplicates(uv, triangles, rng, int(rng.integers(1, 4)))
    flat_uv = (uv - np.asarray(outline.centroid.coords[0])) * [1.0, -1.0 if mirror else 1.0]
    nodes_2d = flat_uv @ rotation(rng.uniform(-180, 180)).T + rng.uniform(-3000, 3000, size=2)
    return dict(uv=uv, nodes_2d=nodes_2d, nodes_3d=surface.points(design_to_st(surface, uv)), triangles=triangles,
                contour=loop, slivers=sliver_ids, duplicates=pairs)


def _chunks(rng, n: int, most: int, within=None) -> np.ndarray:
    """Sorted start indices (> 0) of up to ``most`` chunks after the first, drawn from ``within``."""
    pool = np.arange(1, n) if within is None else within
    return np.sort(rng.choice(pool, size=min(len(pool), int(rng.integers(0, most + 1))), replace=False))


def generate(seed: Union[int, np.random.Generator], *, n_plies: Union[int, tuple[int, int], None] = None,
             surface: Optional[str] = None,
             dialect: str = "mixed", slivers: Optional[bool] = None, decimals: Optional[int] = None,
             duplicates: Optional[bool] = None, max_slope_deg: float = 40.0, spacing_mm: Optional[float] = None,
             library_share: float = 0.25, touch_share: float = 0.2, collada: float = 0.0,
             ambiguous: Optional[str] = None) -> GeneratedPart:
    """One random valid plybook (deterministic per ``seed``; a Generator is used as given, seed -1).

    ``n_plies`` (a count, or a (lo, hi) range drawn from; default 5-60), ``surface`` plane | concave | convex (default random),
    ``dialect`` A | B | mixed, ``slivers`` / ``duplicates`` (default: at random), ``decimals``
    written (default 2-4), ``max_slope_deg`` of the plies' wall against the s = 0 line,
    ``spacing_mm`` of the mesh (default 45-80), ``library_share`` of plies using a library
    material, ``touch_share`` of rectangles placed edge to edge with an earlier one,
    ``collada`` share of Collada-only plies, ``ambiguous`` None | "draping" | "mirror".
    """
    if surface not in (None, *SURFACES) or dialect not in DIALECTS or ambiguous not in AMBIGUOUS:
        raise ValueError(f"surface in {SURFACES}, dialect in {DIALECTS}, ambiguous in {AMBIGUOUS}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    seed_value = -1 if isinstance(seed, np.random.Generator) else int(seed)
    if n_plies is None or isinstance(n_plies, tuple):          # a (lo, hi) range, both included
        lo, hi = n_plies or (5, 60)
        n_plies = int(rng.integers(lo, hi + 1))
    kind = str(rng.choice(SURFACES)) if surface is None else surface
    slivers = bool(rng.random() < 0.5) if slivers is None else slivers
    duplicates = bool(rng.random() < 0.3) if duplicates is None else duplicates
    decimals = int(rng.integers(2, 5)) if decimals is None else decimals
    spacing_mm = float(rng.uniform(45, 80)) if spacing_mm is None else spacing_mm
    tool, half_s = random_surface(rng, kind, max_slope_deg)
    materials = _file_materials(rng, dialect)
    kinds, designs, touching, length_t = layout(rng, n_plies, half_s, touch_share)
    sequence_starts = _chunks(rng, n_plies, 7)
    group_starts = _chunks(rng, n_plies, 3, within=sequence_starts)
    plies = []
    for k, (shape_kind, design) in enumerate(zip(kinds, designs)):
        style = dialect if dialect != "mixed" else str(rng.choice(["A", "B"]))
        meshes = mesh_ply(rng, design.placed(), tool, spacing_mm, decimals, slivers, duplicates, ambiguous == "mirror")
        library = rng.random() < library_share
        plies.append(GeneratedPly(
            name=f"Ply.{k + 1}" if style == "A" else f"Ply_P{k + 1:03d}", shape=shape_kind, style=style,
            material=str(rng.choice(LIBRARY_MATERIALS if library else list(materials))),
            direction_deg=float(rng.choice(list(ORIENTATIONS))),
            group=f"Plies Group.{np.searchsorted(group_starts, k, side='right') + 1}",
            sequence=f"Sequence.{np.searchsorted(sequence_starts, k, side='right') + 1}",
            outline_uv=design.placed(), **meshes, collada=bool(rng.random() < collada),
            id_base=1 if rng.random() < 0.6 else int(rng.integers(2, 100_000)),
            order_2d=rng.permutation(len(meshes["uv"])) if rng.random() < 0.3 else None))
    settings = {"surface": kind, "dialect": dialect, "decimals": decimals, "slivers": slivers,
                "duplicates": duplicates, "max_slope_deg": max_slope_deg, "spacing_mm": round(spacing_mm, 2),
                "collada": any(p.collada for p in plies), "ambiguous": ambiguous}
    name = f"generated_{seed_value}_{kind}_{dialect}"
    xml, files = write_xml(name, dialect, tool, materials, plies, decimals,
                           "NEGATIVE" if ambiguous == "draping" else "POSITIVE", rng)
    return GeneratedPart(seed_value, name, xml, tool, (half_s, length_t), plies, materials,
                         [(plies[a].name, plies[b].name) for a, b in touching], settings, files)


def corpus(n: int, seed0: int = 0, **fixed) -> Iterator[GeneratedPart]:
    """``n`` parts, seeds ``seed0``…, cycling surface kinds and dialects and alternating slivers
    (unless given in ``fixed``, which is passed on to :func:`generate`)."""
    for k in range(n):
        varied = {"surface": SURFACES[k % 3], "dialect": DIALECTS[(k // 3) % 3], "slivers": k % 2 == 0}
        yield generate(seed0 + k, **{**varied, **fixed})


if __name__ == "__main__":   # a quick look: python tests/factories/generator.py SEED
    import sys

    print(json.dumps(generate(int(sys.argv[1]) if len(sys.argv) > 1 else 0).summary(), indent=1))
