"""The files layup ships with: the sample plybooks, the material library, the cells (layouts,
URDFs, grippers) and the PDDL domains.

Their source is the repository's top-level ``data/``, ``cells/`` and ``domains/``;
``pipeline/bundled/`` links to them, so a checkout or an editable install reads them in
place and a built wheel carries copies (pyproject's ``package-data``). Everything is read
through :func:`bundled`, never by a path relative to a source file.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

from pipeline.errors import BadInput

BUNDLED_PREFIX = "bundled:"
"""How an artifact names a shipped file (``bundled:cells/default.yaml``): a run folder stays
valid when the install moves."""


def bundled(relative: str) -> Path:
    """The shipped file or folder ``relative`` (e.g. ``"cells/default.yaml"``); BadInput when absent."""
    path = Path(str(importlib.resources.files("pipeline") / "bundled" / relative))
    if not path.exists():
        raise BadInput(f"the installed layup has no bundled {relative!r} (looked in {path.parent})")
    return path


def sample_plybook() -> Path:
    """The bundled 23-ply fuselage-section sample."""
    return bundled("data/fuselage_section.xml")


def material_library() -> Path:
    """The bundled material library (``layup.materials/1``)."""
    return bundled("data/materials.json")


def default_cell() -> Path:
    """The bundled default cell: two robots on parallel tracks."""
    return bundled("cells/default.yaml")


def domain(approach: str) -> Path:
    """The PDDL domain of ``approach`` as the repository keeps it."""
    return bundled(f"domains/{approach}.pddl")


def bundled_name(path: Path) -> str | None:
    """``bundled:<relative>`` when ``path`` is a shipped file, else None."""
    root = Path(str(importlib.resources.files("pipeline") / "bundled"))
    resolved = Path(path).resolve()
    for folder in ("cells", "data", "domains"):
        base = (root / folder).resolve()
        if resolved.is_relative_to(base):
            return f"{BUNDLED_PREFIX}{folder}/{resolved.relative_to(base).as_posix()}"
    return None


def resolve_name(name: str) -> Path:
    """A path as artifacts record it: ``bundled:<relative>`` or a file-system path."""
    if name.startswith(BUNDLED_PREFIX):
        return bundled(name[len(BUNDLED_PREFIX):])
    return Path(name)
