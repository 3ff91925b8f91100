"""Stage 1, parse: plybook → plies.json, dependencies.json, hasse.svg.

Read the plybook (hardened, ``pipeline.plybook.reader``), resolve its materials
(``pipeline.plybook.materials``), repair and measure each ply and fit the tool surface on
the plies' side (``pipeline.plybook.records``), find overlaps on the unrolled surface
(``pipeline.geometry.overlap``) and derive the placement order (``pipeline.ordering``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from pipeline import resources
from pipeline.artifacts import SIDES, DependenciesArtifact, MaterialProps, PliesArtifact, Producer
from pipeline.errors import BadInput
from pipeline.geometry.overlap import overlap_areas
from pipeline.geometry.surface import unroll
from pipeline.ordering import placement_order
from pipeline.plybook.materials import layered, load_library, resolve_materials
from pipeline.plybook.reader import read_plybook
from pipeline.plybook.records import measure_ply, repair_ply, tool_surface
from pipeline.progress import ProgressFn, progress_or_silent
from pipeline.report.hasse import hasse_svg
from pipeline.runfiles import input_ref, staged_outputs


def _name(path: Path) -> str:
    return resources.bundled_name(Path(path)) or str(Path(path).resolve())


def params(plybook: Path, materials: Optional[Path] = None, side: Optional[str] = None) -> dict:
    """The options plies.json and dependencies.json record (``layup run`` compares them to skip)."""
    return {"plybook": _name(plybook), "materials": None if materials is None else _name(materials), "side": side}


def run(plybook: Path, run_dir: Path, progress: Optional[ProgressFn] = None,
        materials: Optional[Path] = None, side: Optional[str] = None) -> tuple[PliesArtifact, DependenciesArtifact]:
    """Parse ``plybook`` into ``run_dir``: plies.json, dependencies.json, hasse.svg (all or none).

    ``materials``: a user's material library (the schema of data/materials.json) whose entries
    win over the bundled library's. ``side``: the plies' side of the tool, stated: ``inside``
    or ``outside`` a cylinder, ``up`` or ``down`` of a plane (``artifacts.SIDES``); it decides
    where the plybook's own evidence disagrees (or contradicts it, with a warning). None:
    decided from the evidence (``pipeline.plybook.side``), refused as ambiguous if it disagrees."""
    progress = progress_or_silent(progress)
    plybook, run_dir = Path(plybook), Path(run_dir)
    names = [name for pair in SIDES.values() for name in pair]
    if side is not None and side not in names:
        raise BadInput(f"side {side!r} is none of {', '.join(names)}")
    if not plybook.is_file():
        raise BadInput("plybook not found", file=plybook)
    libraries = ([Path(materials)] if materials is not None else []) + [resources.material_library()]
    with staged_outputs(run_dir, "dependencies.json", also=["plies.json", "hasse.svg"]) as out:
        raw = read_plybook(plybook)
        used = {}
        for ply in raw.plies:
            used.setdefault(ply.material, ply.name)
        resolved, warnings = resolve_materials(used, raw.materials, layered(*map(load_library, libraries)), plybook)
        fabrics = [MaterialProps(**props) for props in resolved]
        plies, repaired = [], []
        for k, ply in enumerate(raw.plies):
            repaired.append(repair_ply(ply, plybook, warnings))
            plies.append(measure_ply(repaired[-1], plybook, warnings))
            progress("plies measured", k + 1, len(raw.plies))
        tool = tool_surface(repaired, plybook, side, warnings)
        overlaps = overlap_areas([unroll(p.contour_3d, tool) for p in raw.plies], progress=progress)
        order = placement_order(overlaps.overlap)

        files = [plybook, *libraries, *dict.fromkeys(raw.files_read)]
        inputs = [input_ref(path, run_dir) for path in files]
        recorded = params(plybook, materials, side)
        plies_artifact = PliesArtifact(
            producer=Producer(stage="parse"), inputs=inputs, params=recorded, part=raw.part,
            plybook=recorded["plybook"], materials=fabrics, tool_surface=tool, plies=plies, warnings=warnings,
        )
        names = [p.name for p in plies]
        deps = DependenciesArtifact(
            producer=Producer(stage="parse"), inputs=inputs, params=recorded, plies=names,
            direct=order.direct.tolist(), closure=order.closure.tolist(), hasse=order.hasse.tolist(),
            overlap_m2=np.round(overlaps.area_mm2 / 1e6, 6).tolist(),
        )
        out.write_artifact("plies.json", plies_artifact)
        out.write_artifact("dependencies.json", deps)
        out.write("hasse.svg", hasse_svg(deps, rank={}, title=f"Placement order of {raw.part}", standalone=True))
    return plies_artifact, deps
