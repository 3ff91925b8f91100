"""Tiny plybooks built in code: grid plies on a plane or a cylinder, in either dialect."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np
from lxml import etree


@dataclass
class TinyPly:
    name: str
    nodes_2d: np.ndarray   # (n, 2)
    nodes_3d: np.ndarray   # (n, 3)
    triangles: np.ndarray  # (m, 3) 0-based
    boundary: np.ndarray   # (b,) node indices of the contour loop
    material: str = "CF-NCF-300"
    direction: float = 0.0


def plane_surface(s: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.column_stack([x, -s, np.zeros_like(s)])


def cylinder_surface(radius: float) -> Callable:
    """Concave cylinder, axis along +X through the origin, plies below it (as the sample)."""

    def surface(s, x):
        return np.column_stack([x, -radius * np.sin(s / radius), -radius * np.cos(s / radius)])

    return surface


def grid_ply(name: str, width: float, length: float, *, center=(0.0, 0.0), nu: int = 5, nv: int = 4,
             surface: Callable = plane_surface, flat_angle_deg: float = 0.0, flat_offset=(0.0, 0.0),
             **extra) -> TinyPly:
    """A rectangle ``width`` (s) × ``length`` (x) meshed by an nu × nv grid; flat = rigid motion of (s, x)."""
    s = np.linspace(-width / 2, width / 2, nu) + center[0]
    x = np.linspace(-length / 2, length / 2, nv) + center[1]
    ss, xx = np.meshgrid(s, x)          # (nv, nu)
    flat = np.column_stack([ss.ravel(), xx.ravel()])
    ids = np.arange(nu * nv).reshape(nv, nu)
    triangles = []
    for r in range(nv - 1):
        for c in range(nu - 1):
            a, b, cc, d = ids[r, c], ids[r, c + 1], ids[r + 1, c + 1], ids[r + 1, c]
            triangles += [[a, b, cc], [a, cc, d]]
    boundary = np.concatenate([ids[0, :], ids[1:, -1], ids[-1, -2::-1], ids[-2:0:-1, 0]])
    angle = math.radians(flat_angle_deg)
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    nodes_2d = flat @ rot.T + np.asarray(flat_offset)
    return TinyPly(name, nodes_2d, surface(flat[:, 0], flat[:, 1]), np.asarray(triangles), boundary, **extra)


def _fmt(v: float) -> str:
    return repr(float(v))


def add_geometry(ply_el, ply: TinyPly, *, contours=True, meshes=True) -> None:
    if contours:
        c3 = etree.SubElement(ply_el, "Contour_3D", POINTS_COUNT=str(len(ply.boundary)))
        for p in ply.nodes_3d[ply.boundary]:
            etree.SubElement(c3, "Point", X=_fmt(p[0]), Y=_fmt(p[1]), Z=_fmt(p[2]))
        c2 = etree.SubElement(ply_el, "Contour_2D", POINTS_COUNT=str(len(ply.boundary)))
        for p in ply.nodes_2d[ply.boundary]:
            etree.SubElement(c2, "Point", X=_fmt(p[0]), Y=_fmt(p[1]))
    if meshes:
        m3 = etree.SubElement(ply_el, "Mesh_3D", NODES_COUNT=str(len(ply.nodes_3d)),
                              TRIANGLES_COUNT=str(len(ply.triangles)))
        for k, p in enumerate(ply.nodes_3d):
            etree.SubElement(m3, "Node", ID=str(k + 1), X=_fmt(p[0]), Y=_fmt(p[1]), Z=_fmt(p[2]))
        for t in ply.triangles + 1:
            etree.SubElement(m3, "Triangle", N1=str(t[0]), N2=str(t[1]), N3=str(t[2]))
        m2 = etree.SubElement(ply_el, "Mesh_2D", NODES_COUNT=str(len(ply.nodes_2d)))
        for k, p in enumerate(ply.nodes_2d):
            etree.SubElement(m2, "Node", ID=str(k + 1), X=_fmt(p[0]), Y=_fmt(p[1]))


def dialect_b(plies: list[TinyPly], *, materials: Optional[dict] = None) -> etree._Element:
    root = etree.Element("CATIA_V5_CPD_Composites_Data_Model", VERSION="1.0")
    part = etree.SubElement(root, "Part", NAME="Tiny part")
    for name, attrs in (materials or {"CF-NCF-300": {"AREAL_WEIGHT": "300", "THICKNESS": "0.3",
                                                     "AIR_PERMEABLE": "No"}}).items():
        etree.SubElement(part, "Material", NAME=name, **attrs)
    group = etree.SubElement(root, "Plies_Group", NAME="G1")
    sequence = etree.SubElement(group, "Sequence", NAME="Sequence.1")
    for ply in plies:
        el = etree.SubElement(sequence, "Ply", NAME=ply.name)
        etree.SubElement(el, "PlyAttributes", MATERIAL=ply.material, DIRECTION=_fmt(ply.direction),
                         AREA=f"{area_of(ply) / 1e6:.6f}")
        add_geometry(el, ply)
    return root


def dialect_a(plies: list[TinyPly], *, length_unit: str = "mm", scale: float = 1.0) -> bytes:
    """V5R18 style; coordinates divided by ``scale`` (so that ``length_unit`` = scale mm)."""
    root = etree.Element("CATIA_V5_CPD_Composites_Data_Model", VERSION="1.0")
    part = etree.SubElement(root, "Part", NAME="Plate A")
    units = etree.SubElement(part, "Units")
    etree.SubElement(units, "Length").text = f'"{length_unit}"'
    etree.SubElement(units, "Surfacic_weight").text = '"Kg/m2"'
    mats = etree.SubElement(part, "Materials")
    mat = etree.SubElement(mats, "Material", NAME="CF-NCF-300")
    etree.SubElement(mat, "Surfacic_weight").text = "0.31"
    etree.SubElement(mat, "Uncured_thickness").text = _fmt(0.32 / scale)
    orients = etree.SubElement(part, "Orientations")
    etree.SubElement(orients, "Orientation", NAME="45/-45", VALUE="45")
    stacking = etree.SubElement(part, "Stacking", NAME="Stacking")
    group = etree.SubElement(stacking, "Plies_Group", NAME="Plies Group.1")
    sequence = etree.SubElement(group, "Sequence", NAME="Sequence.1")
    for ply in plies:
        el = etree.SubElement(sequence, "Ply", NAME=ply.name, MATERIAL=ply.material, ORIENTATION="45/-45",
                              AREA=f"{area_of(ply):.1f}")
        scaled = TinyPly(ply.name, ply.nodes_2d / scale, ply.nodes_3d / scale, ply.triangles, ply.boundary)
        add_geometry(el, scaled)
    body = etree.tostring(root, encoding="unicode")
    return ('<?xml version="1.0" encoding="utf-8"?>\n<!DOCTYPE Part [\n<!-- CATIA V5R18 -->\n]>\n' + body).encode()


def area_of(ply: TinyPly) -> float:
    a, b, c = (ply.nodes_3d[ply.triangles[:, k]] for k in range(3))
    return 0.5 * float(np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())


def write(folder: Path, root, name: str = "plybook.xml") -> Path:
    path = Path(folder) / name
    data = root if isinstance(root, (bytes, str)) else etree.tostring(root, xml_declaration=True, encoding="utf-8")
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


def two_plies() -> list[TinyPly]:
    """Two overlapping 400 × 300 plies on a plane, the second shifted by 200 mm along x."""
    return [grid_ply("A", 300, 400, flat_angle_deg=30, flat_offset=(50, -20)),
            grid_ply("B", 300, 400, center=(0, 200), flat_angle_deg=-70, flat_offset=(900, 10))]
