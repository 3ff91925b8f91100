"""Laying a team's ply down along the form: where it touches first and how the grippers roll it out.

A two-robot team does not lower its ply as a flat sheet onto a curved form. The ply first touches
along one line of the section between the two grips (its *first contact*); the grippers then move
outward along the surface, each keeping its free fabric on a straight line just clear of the arc
still to be laid, until both reach their drop points (the laying-down action of paper 003 in
``shared/papers``). The held fabric never spans the chord of a curved section, so the geometry
does not stretch it as the grippers go to their drop spacing, nor drag the laid part. It is off by
default (`pipeline.cell.model.CellFile.laydown`): on issue 12's corpus it did not improve the
simulated placement (the README's figures).

- `first_contact`: where along the section the ply touches first. A trough (concave tool): its
  lowest point, the bottom or, on a wall, the lower rim; a convex tool: its highest, the crown or
  the upper rim; a plane: its lower rim, or the middle when level. Of equal heights (within
  `LEVEL_MM`) the one nearest the middle.
- `laydown`: the grip points over the lay-down, from the first contact to the drop points.

The section runs across the bars (grips staggered along their bars keep their stagger) on a
straight line in the surface's developable coordinates: a geodesic, so its length is the
fabric's between the grip lines. A single bar lays its own grip line first (its drop descends
along the form's normal, `pipeline.cell.motion`), so this is for teams. Used by the robots' place
motion (`pipeline.cell.motion.ActionMotions.place`, which the plan's durations time) and by the
grip rehearsal (`pipeline.physics.grasps`). Units: those of the surface and the points given (the
same for both); no physics here.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from pipeline.geometry.pose import unit
from pipeline.geometry.surface import Surface

LIFT_DEG = 10.0
"""The free fabric leaves the contact front this far above the arc still to be laid."""
SLACK = 0.01
"""The free fabric is held this share short of its length, so it hangs a little and is never taut."""
STAGES = 6
"""Grip positions from the first contact to the drop points (the last is the drop points)."""
SECTION_SAMPLES = 41
"""Points along the section where the first contact is looked for."""
LEVEL_MM = 1.0
"""Section points within this height (mm) of the extreme count as equally low (or high)."""
STAGGER_PROBE_MM = 50.0
"""How far along a bar its direction is probed in the surface's developable coordinates."""


def _sections(surface: Surface, p_a: np.ndarray, p_b: np.ndarray, bar_axis: Optional[np.ndarray],
              unit_mm: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The two sections the lay-down runs on, as developable coordinates ``(st_a (2, 2), st_b
    (2, 2), height)``: each from its own gripper's line to the other's, across the bars
    (``bar_axis`` (3,): their direction at the drop; None: straight from grip to grip). Grips
    staggered along their bars keep their stagger: the fabric is laid across the bars, never
    pulled along them. Section a runs from ``p_a`` across, section b across to ``p_b``; both are
    the same curve moved along the bars (an isometry on a single-curved tool)."""
    st = surface.st(np.stack([p_a, p_b]))
    height = float(np.mean(surface.heights(np.stack([p_a, p_b]))))
    d = st[1] - st[0]
    if bar_axis is not None:
        along = surface.st((p_a + STAGGER_PROBE_MM / unit_mm * unit(bar_axis))[None])[0] - st[0]
        if np.linalg.norm(along) > 1e-9:
            along = along / np.linalg.norm(along)
            d = d - (d @ along) * along
    return np.stack([st[0], st[0] + d]), np.stack([st[1] - d, st[1]]), height


def _points(surface: Surface, section: np.ndarray, height: float, u: np.ndarray) -> np.ndarray:
    """Points (k, 3) at fractions ``u`` (k,) along a ``section`` (2, 2) of developable coordinates."""
    st_u = section[0][None] + np.asarray(u, float)[:, None] * (section[1] - section[0])[None]
    return surface.points(st_u, height)


def first_contact(surface: Surface, p_a, p_b, up=(0.0, 0.0, 1.0), unit_mm: float = 1.0,
                  bar_axis=None) -> float:
    """The fraction (0 at ``p_a``'s grip line, 1 at ``p_b``'s) across the section between the two
    drop points where the ply touches first (see the module docstring; heights averaged along the
    bars); ``unit_mm``: mm per unit of the points; ``bar_axis``: as `laydown`."""
    sections = _sections(surface, np.asarray(p_a, float), np.asarray(p_b, float),
                         None if bar_axis is None else np.asarray(bar_axis, float), unit_mm)
    return _first_contact(surface, *sections, up, unit_mm)


def _first_contact(surface: Surface, section_a: np.ndarray, section_b: np.ndarray, height: float, up,
                   unit_mm: float) -> float:
    """`first_contact` on the two sections of `_sections`."""
    u = np.linspace(0.0, 1.0, SECTION_SAMPLES)
    up = unit(np.asarray(up, float))
    z = 0.5 * (_points(surface, section_a, height, u) @ up + _points(surface, section_b, height, u) @ up)
    if surface.kind == "cylinder" and not surface.concave:
        z = -z
    candidates = u[z <= z.min() + LEVEL_MM / unit_mm]
    return float(candidates[np.argmin(np.abs(candidates - 0.5))])


def laydown(surface: Surface, p_a, p_b, up=(0.0, 0.0, 1.0), unit_mm: float = 1.0, bar_axis=None,
            stages: int = STAGES) -> np.ndarray:
    """Grip points (stages + 1, 2, 3) of the two grippers over the lay-down: row 0 where the ply
    first touches the form at `first_contact`, the last row the drop points ``p_a`` and ``p_b``
    (3,) themselves. At each stage the laid part grows from the first contact towards both grip
    lines in step; each gripper holds its free fabric (`SLACK` short of the arc it still has to
    cover) along the line from the contact front that clears that arc by `LIFT_DEG`. ``bar_axis``
    (3,): the bars' direction at the drop (the lay-down runs across them); None: the section is
    the straight line from grip to grip."""
    p_a, p_b = np.asarray(p_a, float), np.asarray(p_b, float)
    bar_axis = None if bar_axis is None else np.asarray(bar_axis, float)
    section_a, section_b, height = _sections(surface, p_a, p_b, bar_axis, unit_mm)
    u0 = _first_contact(surface, section_a, section_b, height, up, unit_mm)
    length = float(np.linalg.norm(section_a[1] - section_a[0]))
    out = np.empty((stages + 1, 2, 3))
    for k, tau in enumerate(np.linspace(0.0, 1.0, stages + 1)):
        out[k, 0] = _held(surface, section_a, height, u0 * (1.0 - tau), 0.0, length)
        out[k, 1] = _held(surface, section_b, height, u0 + tau * (1.0 - u0), 1.0, length)
    out[-1] = [p_a, p_b]
    return out


def _held(surface: Surface, section: np.ndarray, height: float, front: float, end: float,
          length: float) -> np.ndarray:
    """Where a gripper holds its free fabric when the contact front is at fraction ``front`` of its
    ``section`` and its grip line at ``end`` (0 or 1)."""
    free = abs(end - front) * length
    if free < 1e-9:
        return _points(surface, section, height, np.array([end]))[0]
    points = _points(surface, section, height, np.linspace(front, end, 16))
    f = points[0]
    ahead = points[1:] - f
    t = unit(ahead[0])
    n = surface.normals(f[None])[0]
    n = unit(n - (n @ t) * t)
    angles = np.arctan2(ahead @ n, ahead @ t)
    phi = max(0.0, float(angles.max())) + np.radians(LIFT_DEG)
    return f + (1.0 - SLACK) * free * (np.cos(phi) * t + np.sin(phi) * n)
