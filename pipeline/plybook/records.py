"""Raw plies (``pipeline.plybook.reader``) → the measured records of plies.json.

Owns the repair of each ply's meshes as exported (:func:`repair_ply`, through
``geometry.repair``: one warning per ply that needed it), the measurement of each ply
(area and perimeter from its geometry, the minimum rectangle of its flat pattern, its
curvature class), the cross-checks of the file's own attributes against them (warnings,
never refusals), and the tool surface fitted through all plies with the plies' side and
its evidence (``plybook.side``). Hands on repaired ``RawPly``, ``artifacts.Ply`` and
``artifacts.ToolSurface``; knows no files beyond naming the plybook in its messages.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Optional

import numpy as np

from pipeline.artifacts import Curvature, Mesh, MinRect, Ply, ToolSurface
from pipeline.errors import BadInput
from pipeline.geometry.fit import classify_curvature
from pipeline.geometry.measure import (
    area_attribute_m2, mesh_area_mm2, mesh_centroid, polyline_length_mm, signed_areas_2d, top_normals, upward,
)
from pipeline.geometry.rectangle import min_area_rectangle
from pipeline.geometry.repair import repair_mesh
from pipeline.geometry.surface import fit_tool_surface
from pipeline.plybook.reader import RawPly
from pipeline.plybook.side import decide_side

AREA_TOLERANCE = 0.03  # warn when the AREA (PERIMETER) attribute is further off the mesh's (contour's)
CG_TOLERANCE = 0.02    # warn when the CG attribute is further than this share of the ply's diagonal


def _rounded(array: np.ndarray, digits: int = 4) -> list:
    return np.round(np.asarray(array, dtype=float), digits).tolist()


def repair_ply(raw: RawPly, file: Path, warnings: list[str]) -> RawPly:
    """``raw`` with its meshes repaired of what is only numerical (slivers, duplicate nodes:
    ``geometry.repair``), and one warning saying what was done; ``raw`` itself when nothing was.
    BadInput when no triangle of real area is left."""
    fixed = repair_mesh(raw.nodes_2d, raw.nodes_3d, raw.triangles)
    if not len(fixed.triangles):
        raise BadInput(f"the meshes have no triangle of real area (all {len(raw.triangles)} are slivers)",
                       file=file, ply=raw.name)
    if not fixed.changed:
        return raw
    warnings.append(f"ply {raw.name!r}: mesh repaired: {fixed.summary()}")
    return replace(raw, nodes_2d=fixed.nodes_2d, nodes_3d=fixed.nodes_3d, triangles=fixed.triangles)


def measure_ply(raw: RawPly, file: Path, warnings: list[str]) -> Ply:
    """The ``Ply`` record of one raw ply: geometry measured, attributes cross-checked."""
    area_mm2 = mesh_area_mm2(raw.nodes_3d, raw.triangles)
    if not area_mm2 > 0:
        raise BadInput("Mesh_3D has zero area", file=file, ply=raw.name)
    area_m2 = area_mm2 / 1e6
    signed = signed_areas_2d(raw.nodes_2d, raw.triangles)
    flat_m2 = float(np.abs(signed).sum()) / 1e6
    flipped = int(min((signed > 0).sum(), (signed < 0).sum()))
    if flipped:
        warnings.append(f"ply {raw.name!r}: the flat pattern folds over: {flipped} of {len(signed)} Mesh_2D "
                        "triangles are turned the other way")
    if abs(flat_m2 / area_m2 - 1) > AREA_TOLERANCE:
        warnings.append(f"ply {raw.name!r}: the flat pattern's mesh area {flat_m2:.4f} m² differs from the "
                        f"form's {area_m2:.4f} m² by more than {AREA_TOLERANCE:.0%}")
    attribute_m2 = None
    if raw.area_attribute is not None:
        attribute_m2 = area_attribute_m2(raw.area_attribute, area_m2)
        if abs(attribute_m2 / area_m2 - 1) > AREA_TOLERANCE:
            warnings.append(f"ply {raw.name!r}: AREA attribute {raw.area_attribute:g} is {attribute_m2:.4f} m², "
                            f"the mesh gives {area_m2:.4f} m² (more than {AREA_TOLERANCE:.0%} off)")
    perimeter = polyline_length_mm(raw.contour_3d)
    if raw.perimeter_attribute_mm and abs(raw.perimeter_attribute_mm / perimeter - 1) > AREA_TOLERANCE:
        warnings.append(f"ply {raw.name!r}: PERIMETER attribute {raw.perimeter_attribute_mm:g} mm, the contour "
                        f"gives {perimeter:.1f} mm")
    rect = min_area_rectangle(np.vstack([raw.contour_2d, raw.nodes_2d]))
    fit = classify_curvature(raw.nodes_3d, float(np.hypot(*rect.size)))
    if fit.kind == "single":
        curvature = Curvature(class_="single", radius_mm=round(fit.cylinder.radius, 3),
                              axis=_rounded(fit.cylinder.axis, 6), axis_point=_rounded(fit.cylinder.axis_point, 3),
                              rms_error_mm=round(fit.rms_error_mm, 4))
    else:
        curvature = Curvature(class_=fit.kind, normal=_rounded(fit.plane.normal, 6),
                              rms_error_mm=round(fit.rms_error_mm, 4))
    cg = mesh_centroid(raw.nodes_3d, raw.triangles)
    diagonal = float(np.hypot(*rect.size))
    if raw.cg_mm is not None and np.linalg.norm(raw.cg_mm - cg) > CG_TOLERANCE * diagonal:
        warnings.append(f"ply {raw.name!r}: CG attribute {np.round(raw.cg_mm, 1).tolist()} mm is "
                        f"{np.linalg.norm(raw.cg_mm - cg):.0f} mm from the mesh's centroid")
    return Ply(
        name=raw.name, index=raw.index, sequence=raw.sequence, group=raw.group, material=raw.material,
        direction_deg=raw.direction_deg, area_m2=round(area_m2, 7), perimeter_mm=round(perimeter, 3),
        contour_2d=_rounded(raw.contour_2d), contour_3d=_rounded(raw.contour_3d),
        mesh=Mesh(nodes_2d=_rounded(raw.nodes_2d), nodes_3d=_rounded(raw.nodes_3d),
                  triangles=raw.triangles.astype(int).tolist()),
        curvature=curvature,
        min_rect_2d=MinRect(center=_rounded(rect.center, 3), size=_rounded(rect.size, 3),
                            angle_deg=round(rect.angle_deg, 4)),
        cg_mm=_rounded(cg, 3), area_attribute_m2=attribute_m2,
    )


def tool_surface(raw_plies: list[RawPly], file: Optional[Path] = None, side: Optional[str] = None,
                 warnings: Optional[list[str]] = None) -> ToolSurface:
    """The plane or cylinder through every (repaired) ply's 3-D mesh, on the plies' side (part
    frame, mm), with the evidence that side was decided from (``plybook.side``).

    ``side``: the side stated by the user (``artifacts.SIDES``), deciding over the evidence;
    evidence against it adds to ``warnings``. BadInput when the evidence disagrees and no
    side is stated. (The fit's own guess of the side, from the top normals alone, gives way
    to this decision.)"""
    nodes = np.vstack([p.nodes_3d for p in raw_plies])
    ups = np.vstack([np.repeat(top_normals(p.nodes_2d, p.nodes_3d, p.triangles), 3, axis=0) for p in raw_plies])
    corners = np.vstack([p.nodes_3d[p.triangles].reshape(-1, 3) for p in raw_plies])
    fit = fit_tool_surface(corners, ups)
    decision = decide_side(raw_plies, fit, side, file)
    if warnings is not None:
        warnings.extend(decision.warnings)
    normal = None
    if fit.kind == "plane":     # rounded first, so that the recorded normal is up or down as recorded
        written = np.round(fit.normal, 6)
        flip = (float(upward(written) @ written) > 0) != (decision.side == "up")
        normal = (-written if flip else written).tolist()
    return ToolSurface(kind=fit.kind, point=_rounded(fit.point, 3), normal=normal,
                       axis=None if fit.axis is None else _rounded(fit.axis, 6),
                       radius_mm=None if fit.radius_mm is None else round(fit.radius_mm, 3),
                       concave=None if fit.kind == "plane" else decision.side == "inside",
                       bounds_min=_rounded(nodes.min(axis=0), 3), bounds_max=_rounded(nodes.max(axis=0), 3),
                       side=decision.side, side_stated=decision.stated, side_sources=decision.sources,
                       side_evidence=decision.evidence)
