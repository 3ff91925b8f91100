"""Carry spacing of a robot team holding one ply by two rim bars: the inextensible catenary.

Pure numpy/scipy (no physics engine), so the robot motions (`pipeline.cell.motion`), which both the
planner's kinematic durations and the simulation use, can carry a team ply at the spacing this
rule recommends. ``material``: anything with ``areal_weight_kg_m2`` (kg/m²): a
`pipeline.physics.fabric.FabricMaterial` or a `pipeline.artifacts.MaterialProps`. Checked against
the particle fabric in tests/physics/test_fabric.py and bench/bench_fabric.py.
"""

from __future__ import annotations

import math

from pipeline.units import GRAVITY_M_S2

__all__ = ["catenary_sag", "team_catenary", "team_spacing_limits", "recommended_team_inset"]


# --------------------------------------------------------------------------- catenary


def catenary_sag(span_m: float, length_m: float) -> float:
    """Mid-span sag (m) of an inextensible chain of arc length ``length_m`` hung between two
    points ``span_m`` apart at equal height: s = 2a sinh(s/2a)… solved for a, sag = a(cosh(s/2a) − 1)."""
    s, L = float(span_m), float(length_m)
    if not 0 < s < L:
        raise ValueError("the span must be positive and shorter than the chain")
    z = _catenary_z(s, L)
    a = s / (2 * z)
    return a * (math.cosh(z) - 1.0)


# --------------------------------------------------------------------------- team spacing rule


def team_spacing_limits(span_mm: float, material, width_mm: float,
                        holding_force_N: float, sag_limit_mm: float | None = None,
                        grip_inset_mm: float = 60.0, bar_length_mm: float | None = None) -> tuple[float, float]:
    """Admissible carry spacing of two rim grippers, as fractions (lo, hi) of the rim span.

    Two bars grip the ply along lines ``grip_inset_mm`` inside its rims (the centre
    lines of 120 mm bars laid at the rims), so L₀ = span − 2·inset of fabric lies
    between them; they are carried ``s`` apart, level (`team_catenary`):
    - lower bound: the mid-span sag reaches ``sag_limit_mm`` (default 5 % of the span);
    - upper bound: the force on one bar reaches ``holding_force_N``. Beyond s = L₀
      the ply is stretched by (s − L₀)/L₀ and the load grows with the tensile
      stiffness, so hi < L₀/span always.
    ``width_mm``: the ply's extent along the bars; ``bar_length_mm``: the bars' length
    (the tension is carried over the shorter of the two). bench/bench_fabric.py checks
    these against the particle model.
    """
    from scipy.optimize import brentq

    D = float(span_mm) / 1000.0
    L0 = D - 2.0 * float(grip_inset_mm) / 1000.0
    if not L0 > 0:
        raise ValueError("the grip inset leaves no fabric between the grippers")
    sag_limit = (0.05 * D) if sag_limit_mm is None else float(sag_limit_mm) / 1000.0

    def sag(s):
        return team_catenary(span_mm, material, width_mm, s * 1000.0, grip_inset_mm, bar_length_mm)[0]

    def load(s):
        return team_catenary(span_mm, material, width_mm, s * 1000.0, grip_inset_mm, bar_length_mm)[1]

    s_min, s_max = 1e-3 * L0, L0 * (1 - 1e-9)
    lo = brentq(lambda s: sag(s) - sag_limit, s_min, s_max, xtol=1e-9) if sag(s_min) > sag_limit else s_min
    if load(lo) >= holding_force_N:
        raise ValueError(f"no spacing keeps the sag under {sag_limit * 1000:.0f} mm with a "
                         f"{holding_force_N:.0f} N grip")
    hi = brentq(lambda s: load(s) - holding_force_N, lo, s_max, xtol=1e-9) if load(s_max) > holding_force_N else s_max
    return lo / D, hi / D


def team_catenary(span_mm: float, material, width_mm: float, spacing_mm: float,
                  grip_inset_mm: float = 60.0, bar_length_mm: float | None = None) -> tuple[float, float]:
    """(mid-span sag (m), force on one bar (N)) of a ply of ``span_mm`` between its rims and
    ``width_mm`` along the bars, gripped by two level bars ``grip_inset_mm`` inside the rims
    and carried ``spacing_mm`` apart (< span − 2·inset): the inextensible catenary of
    L₀ = span − 2·inset over the spacing; horizontal tension H = m_A·g·b·a over the held
    width b = min(width, bar length), vertical V = half the ply's weight."""
    D = float(span_mm) / 1000.0
    e = float(grip_inset_mm) / 1000.0
    L0, s = D - 2.0 * e, float(spacing_mm) / 1000.0
    q = material.areal_weight_kg_m2 * GRAVITY_M_S2
    width = float(width_mm) / 1000.0
    held = min(width, float(bar_length_mm) / 1000.0) if bar_length_mm else width
    z = _catenary_z(s, L0)
    a = s / (2 * z)
    return a * (math.cosh(z) - 1.0), math.hypot(q * held * a, q * width * D / 2)


def _catenary_z(span_m: float, length_m: float) -> float:
    """z = s/(2a) of the catenary of ``length_m`` over ``span_m``: sinh(z)/z = L/s."""
    from scipy.optimize import brentq

    return brentq(lambda z: math.sinh(z) / z - length_m / span_m, 1e-9, 50.0, xtol=1e-14)


def recommended_team_inset(span_mm: float, material, width_mm: float | None = None,
                           holding_force_N: float = 250.0, sag_limit_mm: float | None = None,
                           grip_inset_mm: float = 60.0, bar_length_mm: float | None = None) -> float:
    """Carry inset per side, as a fraction of the ply's span between its rims.

    Grip the ply at its rims (bar centre lines ``grip_inset_mm`` inside them), then,
    before lifting, bring the two grippers together so that they are carried
    ``(1 − 2·inset) · span`` apart: the middle of `team_spacing_limits` (sag under the
    limit, each bar's load under ``holding_force_N``). ``width_mm``: the ply's extent
    along the bars (default: the span). Keeping the grip spacing of the flat ply
    (taut) overloads the grippers; much closer and the ply sags into whatever is below.
    """
    lo, hi = team_spacing_limits(span_mm, material, width_mm or span_mm, holding_force_N,
                                 sag_limit_mm, grip_inset_mm, bar_length_mm)
    return 0.5 * (1.0 - 0.5 * (lo + hi))
