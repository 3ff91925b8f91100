"""The plies' side of the tool: what each piece of evidence in a plybook says, and the decision.

The rule (plybook-format.md, "The plies' side"): the flat patterns' handedness, the winding
of the ``Mesh_3D`` triangles and ``DRAPING_DIR`` tell which side of the tool the plies lie
on; where they disagree the file is ambiguous and refused. How each is read here:

``flat_pattern``: a ply lies on the table tool side down and is picked from above, so
    ``Mesh_2D`` seen from above has the handedness of the form seen from the plies' side. A
    triangle counter-clockwise on the table is counter-clockwise in the form seen from the
    plies' side: its right-hand 3-D normal times the sign of its 2-D area points to the
    plies (``measure.top_normals``). This depends on the geometry of the two meshes only,
    not on the order in which a triangle names its nodes (that flips both signs).
``mesh_3d_winding``: the right-hand normals (b − a) × (c − a) of the ``Mesh_3D`` triangles.
    They are read as the normal of the ply's reference surface, which the file carries
    nowhere else; the source says which side they point to.
``draping_dir``: ``DRAPING_DIR`` of the ply (else of its ``Plies_Group``): the plies are
    stacked along (POSITIVE) or against (NEGATIVE) the reference surface normal. It says:
    the side the Mesh_3D normals point to when POSITIVE, the other side when NEGATIVE. A
    ply without it is read as POSITIVE, CATIA's default (a plies group drapes along its
    surface's normal unless the user reverses it).

Neither the winding nor DRAPING_DIR gives a side alone (one is a direction, the other a
sign relative to it), so together they are one vote per ply and the flat pattern another.
The side is decided when every vote of every ply agrees; the sources used are recorded.
Otherwise (the two votes of a ply differ, or a ply's vote differs from the other plies')
the plybook is refused as ambiguous, naming the sources and the odd plies, unless the side
is stated (``artifacts.SIDES``): a stated side decides, and evidence against it is a
warning. Per source, the plies that say the other side than most are recorded
(``SideEvidence.odd_plies``), also where they do not make the file ambiguous (a ply whose
winding and DRAPING_DIR both turn).

Each ply's vote is the sign of an area-weighted sum over its triangles of the normal in
question against the tool's outward direction (a cylinder: away from the axis; a plane:
``measure.upward``): a few folded triangles do not turn it.

Side names: a cylinder ``inside`` (concave: the plies lie toward the axis) or ``outside``
(convex); a plane ``up`` (the plies lie on the side its normal points toward part +Z; for a
plane containing Z, +Y, then +X: see ``measure.upward``) or ``down``.

The bundled samples agree with this reading on all three: their flat patterns and their
Mesh_3D normals point to the plies (into the fuselage section, above the plate) and their
DRAPING_DIR is POSITIVE. The fuselage's reference surface is ``Inverse.TOOLSURFACE``: the
tool surface with its normal reversed so that POSITIVE drapes into the mold. Reading
POSITIVE against a geometric normal of the fitted surface instead (a cylinder's outward
one) would call that concave sample convex: the reference surface's normal, not the
tool's shape, is what DRAPING_DIR is relative to.

Hands on :class:`SideDecision`; knows no files beyond naming the plybook in its errors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from pipeline.artifacts import SIDES, SideEvidence
from pipeline.errors import BadInput
from pipeline.geometry.measure import signed_areas_2d, triangle_vectors, upward
from pipeline.geometry.surface import ToolSurfaceFit
from pipeline.plybook.reader import RawPly

MAX_NAMED = 8   # plies named in one message before "and N more"
SIGNED = {"cylinder": {1: "outside", -1: "inside"}, "plane": {1: "up", -1: "down"}}
"""The side a vote of +1 or -1 names, per tool kind."""
WHERE = {"inside": "inside", "outside": "outside", "up": "above", "down": "below"}
TOWARD = {"inside": "into the cylinder (toward its axis)", "outside": "out of the cylinder (away from its axis)",
          "up": "up from the plane", "down": "down from the plane"}
"""Where a normal to that side points."""


@dataclass(frozen=True)
class PlyVotes:
    """One ply's evidence, each +1 (outside / up), -1 (inside / down) or 0 (none)."""

    name: str
    flat: int          # the flat pattern's handedness
    winding: int       # where the Mesh_3D right-hand normals point
    draping: Optional[int]   # DRAPING_DIR: +1 POSITIVE, -1 NEGATIVE, None not given

    @property
    def stacked(self) -> int:
        """The winding read with DRAPING_DIR (POSITIVE when not given): the second vote."""
        return self.winding * (1 if self.draping is None else self.draping)


@dataclass(frozen=True)
class SideDecision:
    side: str                              # a name of SIDES[kind]
    stated: bool
    sources: list[str]                     # the sources the side was decided from (all of them agreeing)
    evidence: dict[str, SideEvidence]
    warnings: list[str] = field(default_factory=list)


def _sign(value: float) -> int:
    return int(np.sign(value)) if np.isfinite(value) else 0


def outward(fit: ToolSurfaceFit, points: np.ndarray) -> np.ndarray:
    """Unit directions (k, 3) at ``points`` (k, 3) that count as +1: away from a cylinder's
    axis, a plane's ``upward`` normal."""
    if fit.kind == "plane":
        return np.repeat(upward(fit.normal)[None, :], len(points), axis=0)
    offset = points - fit.point
    radial = offset - np.outer(offset @ fit.axis, fit.axis)
    return radial / np.maximum(np.linalg.norm(radial, axis=1), 1e-300)[:, None]


def ply_votes(ply: RawPly, fit: ToolSurfaceFit) -> PlyVotes:
    """The evidence of one (repaired) ply against the fitted tool ``fit``."""
    vectors = triangle_vectors(ply.nodes_3d, ply.triangles)                 # (m, 3), |·| = 2·area
    along = np.einsum("ij,ij->i", vectors, outward(fit, ply.nodes_3d[ply.triangles].mean(axis=1)))
    flat = np.sign(signed_areas_2d(ply.nodes_2d, ply.triangles))
    draping = {"POSITIVE": 1, "NEGATIVE": -1}.get(ply.draping_dir) if ply.draping_dir else None
    return PlyVotes(ply.name, _sign((flat * along).sum()), _sign(along.sum()), draping)


def phrase(side: str) -> str:
    """``inside`` → "inside the cylinder", ``up`` → "above the plane", …"""
    return f"{WHERE[side]} the {'cylinder' if side in SIDES['cylinder'] else 'plane'}"


def _names(names: list[str]) -> str:
    shown = ", ".join(repr(n) for n in names[:MAX_NAMED])
    more = len(names) - MAX_NAMED
    return shown + (f" and {more} more" if more > 0 else "")


def _tally(votes: dict[str, int], kind: str) -> tuple[Optional[str], list[str], int]:
    """(the side most plies vote for, the plies voting the other way, how many plies vote) of
    per-ply votes ±1 (0: no vote). A tie goes to the first ply's vote."""
    given = {ply: v for ply, v in votes.items() if v}
    if not given:
        return None, [], 0
    total = sum(given.values())
    majority = int(np.sign(total)) or next(iter(given.values()))
    return SIGNED[kind][majority], [ply for ply, v in given.items() if v != majority], len(given)


def _evidence(votes: list[PlyVotes], kind: str) -> dict[str, SideEvidence]:
    """What each source says, over all plies (``SideEvidence``, keyed by source)."""
    out = {}
    side, odd, n = _tally({v.name: v.flat for v in votes}, kind)
    out["flat_pattern"] = SideEvidence(
        says=side, plies=n, odd_plies=odd,
        detail=(f"Mesh_2D seen from above has the handedness of the form seen from {phrase(side)} "
                f"({n - len(odd)} of {len(votes)} plies)" if side else "no ply's flat pattern decides"))
    side, odd, n = _tally({v.name: v.winding for v in votes}, kind)
    out["mesh_3d_winding"] = SideEvidence(
        says=side, plies=n, odd_plies=odd,
        detail=(f"the Mesh_3D right-hand normals (the reference surface's normal) point {TOWARD[side]} "
                f"({n - len(odd)} of {len(votes)} plies)" if side else "no ply's winding decides"))
    given = [v for v in votes if v.draping is not None]
    if not given:
        out["draping_dir"] = SideEvidence(
            says=None, plies=0, odd_plies=[],
            detail="not given: read as POSITIVE (CATIA's default), the plies on the side the Mesh_3D normals point to")
        return out
    side, odd, n = _tally({v.name: v.stacked for v in given}, kind)
    written = ", ".join(f"{word} in {count} plies" for word, count in
                        (("POSITIVE", sum(v.draping > 0 for v in given)), ("NEGATIVE", sum(v.draping < 0 for v in given)))
                        if count)
    missing = len(votes) - len(given)
    out["draping_dir"] = SideEvidence(
        says=side, plies=n, odd_plies=odd,
        detail=(f"{written}: stacked along (POSITIVE) or against (NEGATIVE) the Mesh_3D normals, the plies lie "
                f"{phrase(side)} ({n - len(odd)} of {len(votes)} plies"
                + (f"; {missing} give none, read as POSITIVE)" if missing else ")")) if side
        else f"{written}, but no ply's winding decides")
    return out


def _disagreement(votes: list[PlyVotes], kind: str, with_draping: bool) -> Optional[str]:
    """None when every vote of every ply agrees; else what disagrees, naming sources and plies."""
    second = "the Mesh_3D winding with DRAPING_DIR" if with_draping else "the Mesh_3D winding"
    clauses, sides = [], set()
    for label, attribute in (("the flat patterns", "flat"), (second, "stacked")):
        side, odd, _ = _tally({v.name: getattr(v, attribute) for v in votes}, kind)
        if side is None:
            continue
        lead = "put the plies " if not clauses else ""
        sides.add(side)
        if odd:
            other = next(name for name in SIGNED[kind].values() if name != side)
            sides.add(other)
            clauses.append(f"{label} {lead}{phrase(side)} but {WHERE[other]} for plies {_names(odd)}")
        else:
            clauses.append(f"{label} {lead}{phrase(side)}")
    if len(sides) < 2:
        return None
    text = ", ".join(clauses)
    split = [v.name for v in votes if v.flat and v.stacked and v.flat != v.stacked]
    if " for plies " not in text:
        text += f" (plies {_names(split)})"
    return text


def decide_side(plies: list[RawPly], fit: ToolSurfaceFit, stated: Optional[str] = None,
                file: Optional[Path] = None) -> SideDecision:
    """The plies' side of ``fit`` from the evidence of (repaired) ``plies``, or ``stated``.

    ``stated``: None, or a name of ``SIDES[fit.kind]``. Raises BadInput when the evidence
    disagrees and nothing is stated, or when ``stated`` does not name a side of this tool.
    """
    names = SIDES[fit.kind]
    hint = f"state it with --side {names[0]} or --side {names[1]}"
    if stated is not None and stated not in names:
        raise BadInput(f"side {stated!r} does not apply to a {fit.kind} tool: state {names[0]} or {names[1]}",
                       file=file)
    votes = [ply_votes(p, fit) for p in plies]
    evidence = _evidence(votes, fit.kind)
    with_draping = evidence["draping_dir"].says is not None
    conflict = _disagreement(votes, fit.kind, with_draping)
    if stated is not None:
        sign = next(k for k, name in SIGNED[fit.kind].items() if name == stated)
        against = [v.name for v in votes if v.flat not in (0, sign) or v.stacked not in (0, sign)]
        warnings = []
        if against:
            warnings.append(f"the plies' side is stated as {stated} ({phrase(stated)}); the plybook's evidence "
                            f"says otherwise for plies {_names(against)}" + (f": {conflict}" if conflict else ""))
        return SideDecision(stated, True, [], evidence, warnings)
    if conflict:
        raise BadInput(f"the plies' side is ambiguous: {conflict}; {hint}", file=file)
    cast = {vote for v in votes for vote in (v.flat, v.stacked) if vote}
    if not cast:
        raise BadInput(f"the plies' side cannot be told: no ply's meshes decide it; {hint}", file=file)
    used = [source for source, ev in evidence.items() if ev.says is not None]
    return SideDecision(SIGNED[fit.kind][cast.pop()], False, used, evidence, [])
