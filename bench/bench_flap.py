"""A flap beyond a team's bar laid straight down onto a plane: where it lands, by flap length and cloth spacing.

    .venv/bin/python bench/bench_flap.py [--flaps 90 117 150 180] [--resolutions 60 45]

A strip 300 mm wide of a 300 g/m² NCF (bending length c = 45 mm) is held by two bars of 120 mm
across it (the SV-2400's width), the first at one end and the second 340 mm further, with a flap
of the given length beyond the second bar's edge. It is lifted 250 mm above a plane, the bars
1 % closer than the strip's length between them, left to hang, lowered straight onto the plane
in 2.5 s, pressed, let go and left to settle 2 s (the simulation's sequence, without robots).
Prints, per flap length and particle spacing, the placement error against the flat strip on the
plane (mean and max, mm) and the flap's Peirce droop angle (its chord below the horizontal). A
flap whose tip touches the plane short of its place and stays there as its bar comes down folds
under (max about its own length or more); see the README ("What is left").
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_fabric import NCF, rectangle  # noqa: E402
from pipeline.cell.grippers import bending_length_mm  # noqa: E402
from pipeline.geometry.pose import pose  # noqa: E402
from pipeline.geometry.surface import Surface  # noqa: E402
from pipeline.physics import fabric as F  # noqa: E402
from pipeline.physics.colliders import SurfaceCollider  # noqa: E402

WIDTH_MM, BAR_MM, SPAN_MM, HEIGHT_M, FRAME_S = 300.0, 120.0, 340.0, 0.25, 1.0 / 60.0


def peirce_droop_deg(flap_mm: float, bending_length_mm: float) -> float:
    """The chord angle θ of a cantilever of length ``flap_mm``: (c/l)³ = cos(θ/2) / (8 tan θ)."""
    ratio = (bending_length_mm / flap_mm) ** 3
    return math.degrees(brentq(lambda t: math.cos(t / 2) / (8 * math.tan(t)) - ratio, 1e-6, math.pi / 2 - 1e-9))


def lay(flap_mm: float, resolution_mm: float) -> tuple[float, float]:
    """(mean, max) placement error (mm) of the strip with a ``flap_mm`` flap on a ``resolution_mm`` cloth."""
    plane = SurfaceCollider(Surface.plane((0, 0, 0), (0, 0, 1), (1.0, 0, 0)), (-1, 1), (-1, 1))
    length = BAR_MM + SPAN_MM + flap_mm       # the second bar's edge, then the flap
    cloth = F.Cloth(*rectangle(length, WIDTH_MM), NCF, resolution_mm=resolution_mm, damping_per_s=0.5)
    cloth.lay_flat(np.eye(3), [0, 0, HEIGHT_M])
    goal = np.column_stack([cloth.uv_mm / 1000.0, np.zeros(cloth.n_particles)])
    centres = [BAR_MM / 2, BAR_MM / 2 + SPAN_MM]
    at = [np.array([c / 1000.0, WIDTH_MM / 2000.0, HEIGHT_M]) for c in centres]
    for key, c, p in zip("ab", centres, at):
        cloth.grasp(key, pose(p), [c, WIDTH_MM / 2], [0, 1], WIDTH_MM + 1e-6, BAR_MM + 1e-6)
    closer = 0.01 * SPAN_MM / 2000.0
    frames = int(round(1.0 / FRAME_S))
    for k in range(frames):   # 1 s: the bars closer by 1 % of the span
        d = closer * (k + 1) / frames
        cloth.drive("a", pose(at[0] + [d, 0, 0]))
        cloth.drive("b", pose(at[1] - [d, 0, 0]))
        cloth.step(FRAME_S, [plane])
    at = [at[0] + [closer, 0, 0], at[1] - [closer, 0, 0]]
    for _ in range(frames // 2):   # hang
        cloth.step(FRAME_S, [plane])
    frames = int(round(2.5 / FRAME_S))
    for k in range(frames):   # straight down onto the plane
        down = np.array([0, 0, (k + 1) / frames * (HEIGHT_M - 0.5 * NCF.thickness_m)])
        cloth.drive("a", pose(at[0] - down))
        cloth.drive("b", pose(at[1] - down))
        cloth.step(FRAME_S, [plane])
    for _ in range(12):   # pressed
        cloth.step(FRAME_S, [plane])
    cloth.release("a")
    cloth.release("b")
    cloth.contact_itself(True)
    for _ in range(int(round(2.0 / FRAME_S))):
        cloth.step(FRAME_S, [plane])
    error = np.linalg.norm(cloth.x - goal, axis=1) * 1000.0
    return float(error.mean()), float(error.max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--flaps", type=float, nargs="+", default=[90.0, 117.0, 150.0, 180.0])
    parser.add_argument("--resolutions", type=float, nargs="+", default=[60.0, 45.0])
    args = parser.parse_args()
    c = bending_length_mm(NCF)
    print(f"NCF 300 g/m², bending length c = {c:.0f} mm; error mean / max (mm) against the strip laid flat")
    print("flap mm | flap/c | Peirce droop | " + " | ".join(f"{r:g} mm cloth" for r in args.resolutions))
    for flap in args.flaps:
        cells = [lay(flap, r) for r in args.resolutions]
        print(f"{flap:7.0f} | {flap / c:6.2f} | {peirce_droop_deg(flap, c):10.1f}° | "
              + " | ".join(f"{m:6.1f} / {x:6.1f}" for m, x in cells), flush=True)


if __name__ == "__main__":
    main()
