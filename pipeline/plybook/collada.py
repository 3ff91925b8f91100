"""Meshes of Collada-only plies, confined to the plybook's folder.

A ply may carry ``Collada_2D``/``Collada_3D`` PATHs instead of inline meshes; the
two files share vertex order, the triangles are those of the 3-D file. A path
that resolves (symlinks included) outside the plybook's folder is refused, and
each file passes the same hardened XML checks as the plybook before pycollada
reads it. A file's own ``<asset><unit meter=...>`` sets its length unit; without
one, coordinates are in the plybook's length unit. Coordinates are used as
stored (``up_axis`` does not rotate them: the part frame is the plybook's).
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
from lxml import etree

from pipeline.plybook.reader import MAX_COORDINATE
from pipeline.plybook.xmlsafe import load_xml


def confined(folder: Path, relative: str, ctx) -> Path:
    """``folder / relative`` resolved; BadInput when it leaves ``folder`` or does not exist."""
    base = Path(folder).resolve()
    target = (base / relative.strip()).resolve()
    if not target.is_relative_to(base):
        raise ctx.fail(f"Collada path {relative!r} leads outside the plybook's folder {base}")
    if not target.is_file():
        raise ctx.fail(f"Collada file {relative!r} not found (looked for {target})")
    return target


def _mesh(path: Path, ctx, what: str, to_mm: float):
    """Vertices (n, 3) mm in the file's source order and triangles (m, 3) of a Collada file's first mesh.

    pycollada (the reader trimesh uses) is asked directly, because trimesh renumbers
    vertices by first use and the 2-D/3-D correspondence lives in the source order.
    """
    import collada

    load_xml(path)  # entity / DTD / size checks before pycollada sees it

    def no_aux_files(name):  # textures or other files the document names are never opened
        return None

    try:
        document = collada.Collada(str(path), aux_file_loader=no_aux_files,
                                   ignore=[collada.common.DaeUnsupportedError, collada.common.DaeBrokenRefError])
        triangle_sets = [primitive for geometry in document.geometries for primitive in geometry.primitives
                         if isinstance(primitive, (collada.triangleset.TriangleSet, collada.polylist.Polylist))]
        if not triangle_sets:
            raise ctx.fail(f"{what} {path.name} holds no triangle mesh")
        primitive = triangle_sets[0]
        if isinstance(primitive, collada.polylist.Polylist):
            primitive = primitive.triangleset()
        unit_m = document.assetInfo.unitmeter
        vertices = np.asarray(primitive.vertex, dtype=float) * (to_mm if unit_m is None else float(unit_m) * 1000.0)
        faces = np.asarray(primitive.vertex_index, dtype=int).reshape(-1, 3)
    except (collada.common.DaeError, ValueError, KeyError, IndexError, TypeError, AttributeError) as error:
        raise ctx.fail(f"{what} {path.name} is not a readable Collada mesh ({type(error).__name__}: {error})") from None
    if len(vertices) == 0 or not np.isfinite(vertices).all():
        raise ctx.fail(f"{what} {path.name} has no vertices or non-finite ones")
    if np.abs(vertices).max() > MAX_COORDINATE:
        raise ctx.fail(f"{what} {path.name} has a vertex out of range (more than {MAX_COORDINATE:.0e} mm from the origin)")
    if len(faces) and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise ctx.fail(f"{what} {path.name} has a triangle naming a missing vertex")
    return vertices, faces


def load_collada_meshes(folder: Path, ply: etree._Element, ctx, to_mm: float = 1.0) -> Optional[tuple]:
    """``(nodes_2d (n, 2) mm, nodes_3d (n, 3) mm, triangles (m, 3), [files])`` of a ply, or None if it
    names none. ``to_mm``: the plybook's length unit, for files that declare none."""
    e2, e3 = ply.find("Collada_2D"), ply.find("Collada_3D")
    p2 = None if e2 is None else e2.get("PATH")
    p3 = None if e3 is None else e3.get("PATH")
    if not p2 and not p3:
        return None
    if not p2 or not p3:
        raise ctx.fail(f"has {'Collada_3D' if p3 else 'Collada_2D'} but no {'Collada_2D' if p3 else 'Collada_3D'} path")
    path_2d, path_3d = confined(folder, p2, ctx), confined(folder, p3, ctx)
    v3, faces = _mesh(path_3d, ctx, "Collada_3D", to_mm)
    v2, _ = _mesh(path_2d, ctx, "Collada_2D", to_mm)
    if len(v2) != len(v3):
        raise ctx.fail(f"Collada_2D has {len(v2)} vertices, Collada_3D {len(v3)}; they must share vertex order")
    if len(faces) == 0:
        raise ctx.fail("Collada_3D has no triangles")
    return v2[:, :2].copy(), v3, faces, [path_2d, path_3d]
