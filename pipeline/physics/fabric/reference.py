"""Analytic mechanics the cloth is checked against: the elastica cantilever and Peirce's bending length.

Owns the reference solutions of the fabric tests and benchmark (tests/physics/test_fabric.py,
bench/bench_fabric.py): `elastica_cantilever` (a clamped overhang under its own weight, large
deflection) and `peirce_bending_length` (ASTM D1388 and Peirce's formula). The catenary between
two grippers lives with the team-spacing rule in `pipeline.cell.spacing`. numpy and scipy only.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.physics.fabric.material import FabricMaterial
from pipeline.units import GRAVITY_M_S2


def elastica_cantilever(length_m: float, material: FabricMaterial, n: int = 200):
    """Large-deflection elastica of a clamped-horizontal overhang under its own weight.

    G θ''(s) = −q (L − s) cos θ, θ(0) = 0, θ'(L) = 0 (q = m_A g per width), solved with
    scipy's solve_bvp. Returns (tip drop (m), tip angle below horizontal of the chord from
    the clamp to the tip (rad), x (n,), z (n,)) with z positive down.
    """
    from scipy.integrate import cumulative_trapezoid, solve_bvp

    L = float(length_m)
    q = material.areal_weight_kg_m2 * GRAVITY_M_S2
    G = material.bending_rigidity_Nm
    s = np.linspace(0.0, L, n)

    def rhs(s, y):
        return np.vstack([y[1], -q * (L - s) * np.cos(y[0]) / G])

    def bc(y0, yL):
        return np.array([y0[0], yL[1]])

    # linear beam guess (θ down positive)
    guess = np.vstack([q / G * (L**2 * s / 2 - L * s**2 / 2 + s**3 / 6), q / G * (L - s) ** 2 / 2])
    sol = solve_bvp(rhs, bc, s, np.minimum(guess, [[np.pi / 2], [np.inf]]), tol=1e-8, max_nodes=100000)
    if not sol.success:
        raise RuntimeError(f"elastica did not converge: {sol.message}")
    theta = sol.sol(s)[0]
    x = cumulative_trapezoid(np.cos(theta), s, initial=0.0)
    z = cumulative_trapezoid(np.sin(theta), s, initial=0.0)
    return float(z[-1]), float(math.atan2(z[-1], x[-1])), x, z


def peirce_bending_length(overhang_m: float, angle_rad: float | None = None) -> float:
    """Bending length c (m) from a cantilever test.

    ``angle_rad`` None: ASTM D1388, the overhang l at which the clamp-to-tip line has
    dropped 41.5°, c = l/2. Otherwise Peirce's formula for the measured drop θ of that
    line, c = l · (cos(θ/2) / (8 tan θ))^(1/3) (0.509 l at 41.5°, 2 % over ASTM's l/2).
    G = m_A · g · c³.
    """
    if angle_rad is None:
        return 0.5 * float(overhang_m)
    return float(overhang_m) * (math.cos(angle_rad / 2) / (8 * math.tan(angle_rad))) ** (1.0 / 3.0)
