"""Bending of the particle mesh: Bergou's quadratic energy, calibrated on the cloth's own mesh.

Owns the bending constraints' constants: the cotangent weights K of each stencil from the flat
rest state (`bending_weights`), and their compliance scaled so that a gentle cylindrical bend
about either grid axis stores E = ½ G ∫ κ² dA exactly (`calibrated_compliance`;
`bending_energy_ratio` measures the raw energy against that). Hands K and the compliances to
`pipeline.physics.fabric.cloth`, whose numba sweep (`kernels`) enforces them. numpy only.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.physics.fabric.mesh import YARN_ANGLE_DEG, edges_and_stencils, triangle_areas


def _cot(u, v):
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    return np.einsum("ij,ij->i", u, v) / np.maximum(np.abs(cross), 1e-300)


def bending_weights(X: np.ndarray, stencils: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bergou's K (b, 4) and the summed areas A0 + A1 (b,) from flat rest positions X (p, 2)."""
    x0, x1, x2, x3 = (X[stencils[:, k]] for k in range(4))
    e0, e1, e2, e3, e4 = x1 - x0, x2 - x0, x3 - x0, x2 - x1, x3 - x1
    c01, c02 = _cot(e0, e1), _cot(e0, e2)
    c03, c04 = _cot(-e0, e3), _cot(-e0, e4)
    K = np.column_stack([c03 + c04, c01 + c02, -c01 - c03, -c02 - c04])
    area = 0.5 * (np.abs(e0[:, 0] * e1[:, 1] - e0[:, 1] * e1[:, 0]) + np.abs(e0[:, 0] * e2[:, 1] - e0[:, 1] * e2[:, 0]))
    return K, area


def _raw_energy(K: np.ndarray, area: np.ndarray, stencils: np.ndarray, x: np.ndarray) -> float:
    """Σ ½·3/(A0+A1)|ΣKx|² over the stencils, G = 1, of positions ``x`` (p, 3)."""
    Kx = np.einsum("bk,bkd->bd", K, x[stencils])
    return float(np.sum(0.5 * 3.0 / area * np.einsum("bd,bd->b", Kx, Kx)))


def _cylinder_ratio(uv_m, tris, stencils, K, area, fold_axis_angle) -> float:
    """Raw discrete energy / continuum energy for a gentle cylinder with its axis at the angle."""
    if len(stencils) == 0:
        return 1.0
    axis = np.array([math.cos(fold_axis_angle), math.sin(fold_axis_angle)])
    across = np.array([-axis[1], axis[0]])
    a, b = uv_m @ across, uv_m @ axis
    extent = max(float(np.ptp(a)), 1e-6)
    R = 10.0 * extent
    th = (a - a.mean()) / R
    x = (np.outer(R * np.sin(th), np.append(across, 0.0)) + np.outer(b, np.append(axis, 0.0))
         + np.outer(R * (1 - np.cos(th)), [0.0, 0.0, 1.0]))
    total = triangle_areas(uv_m, tris).sum()
    return _raw_energy(K, area, stencils, x) / (0.5 * total / R**2)


def calibrated_compliance(uv_m: np.ndarray, tris: np.ndarray, stencils: np.ndarray, grid_angle_rad: float,
                          bending_rigidity_Nm: float) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """``(K (b, 4), compliance (b,), calibration (2,))`` of the bending stencils (b, 4) of the flat
    mesh ``uv_m`` (p, 2), ``tris`` (t, 3), with the grid's first axis at ``grid_angle_rad``.

    The constant of the energy is not taken on trust: the mesh is bent into gentle cylinders about
    the grid's two axes and ``calibration`` holds the raw energy over ½ G ∫ κ² dA for each (3 on a
    regular grid, less near free edges; bending about other axes is up to ~1.4× stiffer). Each
    stencil's compliance (A0 + A1)/(3 G) is scaled by the factor of the fold its hinge edge mostly
    carries (the mean of the two for an oblique hinge), so that E = ½ G ∫ κ² dA.
    """
    K, area = bending_weights(uv_m, stencils)
    calibration = tuple(_cylinder_ratio(uv_m, tris, stencils, K, area, grid_angle_rad + quarter)
                        for quarter in (0.0, math.pi / 2))
    axis_u = np.array([math.cos(grid_angle_rad), math.sin(grid_angle_rad)])
    hinge = uv_m[stencils[:, 1]] - uv_m[stencils[:, 0]]
    hinge_cos_u = np.abs(hinge @ axis_u) / np.maximum(np.linalg.norm(hinge, axis=1), 1e-300)
    yarn = math.radians(YARN_ANGLE_DEG)
    scale = np.where(hinge_cos_u > math.cos(yarn), calibration[0],
                     np.where(hinge_cos_u < math.sin(yarn), calibration[1], np.mean(calibration)))
    return np.ascontiguousarray(K), scale * area / (3.0 * bending_rigidity_Nm), calibration


def bending_energy_ratio(uv_m: np.ndarray, tris: np.ndarray, x_m: np.ndarray, curvature_per_m: float) -> float:
    """Discrete bending energy Σ ½·3/(A0+A1)|ΣKx|² of positions ``x_m`` over ½ κ² · area, G = 1.

    1 when the discrete energy reproduces ½ G ∫ κ² dA on a cylindrical bending of curvature κ.
    """
    _, stencils = edges_and_stencils(tris)
    K, area = bending_weights(uv_m, stencils)
    total_area = triangle_areas(uv_m, tris).sum()
    return _raw_energy(K, area, stencils, x_m) / (0.5 * curvature_per_m**2 * total_area)
