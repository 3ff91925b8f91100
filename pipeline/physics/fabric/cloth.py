"""The cloth: a ply as particles, laid, grasped, driven, stepped and measured (`Cloth`).

Owns a ply's particle state (positions and velocities in the world frame W, masses, pins) and
its life as the simulation drives it: `lay_flat`, `grasp` / `drive` / `drive_points` /
`release`, `step` against the built-in colliders, and the measures (`max_strain`,
`gripper_loads_N`, `sag_mm`, `diverged`, …). Builds on `mesh` (particles and topology),
`bending` (calibrated bending constants), `material` and `kernels` (the numba substep loop).
See the package docstring for the model.
"""

from __future__ import annotations

import math
import time
from typing import Sequence

import numpy as np

from pipeline.geometry.mapping import locate
from pipeline.physics.colliders import Collider, PlaneBox, collider_list
from pipeline.physics.fabric.bending import calibrated_compliance
from pipeline.physics.fabric.kernels import edge_strain_max, pack_colliders, run_substeps
from pipeline.physics.fabric.material import FabricMaterial
from pipeline.physics.fabric.mesh import edges_and_stencils, orient_ccw, remesh, structural_edges, triangle_areas
from pipeline.units import GRAVITY_M_S2

GRAVITY_W = np.array([0.0, 0.0, -GRAVITY_M_S2])
"""Gravity in the world frame W (z up), m/s²."""
SELF_CONTACT_SPACINGS = 0.75
"""The self-contact distance (``Cloth(self_contact=True)``) in mesh spacings: more than the 0.71
from a square cell's centre to its corners, so a fold's particles cannot slip through the layer
under them. Off by default: on the fabric bench it costs 2.7–3.5× the CPU time and, fighting the
bars' pins, lets a held ply spike in strain (bench/bench_fabric.py's speed study); the simulation
turns it on for a ply nobody holds (`contact_itself`, `pipeline.physics.plies.PlyState.release`)."""
SELF_CONTACT_EXCLUDED = 2.0
"""Pairs closer than this many self-contact distances in the flat pattern (neighbours) are not checked."""


def under_footprint(uv_mm: np.ndarray, centre, axis, length_mm: float, width_mm: float) -> np.ndarray:
    """Which of the flat points ``uv_mm`` (k, 2) lie under a rectangular footprint: ``centre`` (2,),
    its long side ``length_mm`` along ``axis`` (2,), ``width_mm`` across; flat frame, mm."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    d = np.asarray(uv_mm, dtype=float) - np.asarray(centre, dtype=float)
    return (np.abs(d @ a) <= 0.5 * length_mm + 1e-9) & (np.abs(d @ np.array([-a[1], a[0]])) <= 0.5 * width_mm + 1e-9)


class Cloth:
    """A ply as particles. Attributes (read freely; write ``x``/``v`` only between steps):

    uv_mm (p, 2): particle flat coordinates in the ply's 2-D frame F, mm
    x (p, 3), v (p, 3): positions (m) and velocities (m/s), world frame W
    triangles (t, 3): particle triangles (counter-clockwise in F)
    mass_kg (p,): lumped masses; edges (e, 2), structural (e,) bool; stencils (b, 4)
    src_triangle (p,), src_bary (p, 3): where each particle lies in the source mesh
    """

    def __init__(self, nodes_2d_mm: np.ndarray, triangles: np.ndarray, material: FabricMaterial,
                 resolution_mm: float | None = 60.0, *, grid_angle_deg: float = 0.0,
                 substep_s: float = 1.0 / 2400.0, iterations: int = 2, bend_iterations: int = 1,
                 free_substep_s: float | None = 1.0 / 600.0, damping_per_s: float = 0.5,
                 gravity_W=GRAVITY_W, self_contact: bool = False):
        src_nodes = np.asarray(nodes_2d_mm, dtype=float)[:, :2]
        src_tris = np.asarray(triangles, dtype=np.int64)
        if src_tris.ndim != 2 or src_tris.shape[1] != 3 or src_tris.size == 0:
            raise ValueError("triangles must be a non-empty (t, 3) array")
        if src_tris.min() < 0 or src_tris.max() >= len(src_nodes):
            raise ValueError("a triangle names a node that does not exist")
        src_tris = orient_ccw(src_nodes, src_tris)
        if resolution_mm is None:
            uv, tris = src_nodes.copy(), src_tris.copy()
        else:
            uv, tris = remesh(src_nodes, src_tris, resolution_mm, grid_angle_deg)
        tris = orient_ccw(uv, tris)
        self.material = material
        self.resolution_mm = resolution_mm
        self.substep_s = float(substep_s)
        self.free_substep_s = float(free_substep_s) if free_substep_s else self.substep_s
        self.iterations = int(iterations)
        self.bend_iterations = int(bend_iterations)
        self.damping_per_s = float(damping_per_s)
        self.gravity_W = np.asarray(gravity_W, dtype=float)
        self.uv_mm = uv
        self.triangles = tris
        self._src_tris = src_tris
        # exporters' meshes carry slivers of arbitrary orientation: the project's robust point
        # location, not a triangulation library's (matplotlib's TriFinder rejects such meshes)
        self.src_triangle, self.src_bary = locate(src_nodes, src_tris, uv, clamp_outside=True)

        uv_m = uv / 1000.0
        p = len(uv)
        tri_area = triangle_areas(uv_m, tris)
        self.area_m2 = float(tri_area.sum())
        mass = np.zeros(p)
        np.add.at(mass, tris.ravel(), np.repeat(tri_area / 3.0, 3) * material.areal_weight_kg_m2)
        self.mass_kg = mass
        self._inv_mass = np.where(mass > 0, 1.0 / np.maximum(mass, 1e-300), 0.0)
        self.w = self._inv_mass.copy()

        edges, stencils = edges_and_stencils(tris)
        self.edges = edges.astype(np.int64)
        self.rest_m = np.linalg.norm(uv_m[edges[:, 0]] - uv_m[edges[:, 1]], axis=1)
        grid_angle_rad = math.radians(grid_angle_deg)
        self.structural = structural_edges(uv_m, edges, self.rest_m, grid_angle_rad)
        self._alpha_e = np.where(self.structural, 1.0 / material.tensile_stiffness_N_m,
                                 1.0 / material.shear_stiffness_N_m)
        self.stencils = stencils.astype(np.int64)
        self._K, self._alpha_b_free, self.bending_calibration = calibrated_compliance(
            uv_m, tris, stencils, grid_angle_rad, material.bending_rigidity_Nm)
        self._alpha_b = self._alpha_b_free.copy()

        # self-contact: particles that are not neighbours in the flat pattern keep SELF_CONTACT_SPACINGS
        # mesh spacings apart, enough that no particle passes between the four of a mesh cell
        self._spacing_m = (resolution_mm / 1000.0) if resolution_mm else float(np.median(self.rest_m))
        self.contact_itself(self_contact)
        self._rest_xy = np.ascontiguousarray(uv_m)
        self._buckets = np.zeros(2 * p + 1, np.int64)
        self._bucket_entries = np.zeros(p, np.int64)

        self.x = np.column_stack([uv_m, np.zeros(p)])
        self.v = np.zeros((p, 3))
        self._x_prev = self.x.copy()
        self._force = np.zeros((p, 3))
        self._contact_hits = np.zeros(p, np.int64)
        self._n_hit = np.zeros((p, 3))
        self._grips: dict[str, dict] = {}
        self._pinned_by = -np.ones(p, np.int64)
        self._origin = self.x.mean(axis=0)
        self.time_s = 0.0
        self.substeps_done = 0          # substeps integrated so far (for speed figures)

    # ---------------------------------------------------------------- placement & interpolation

    @property
    def n_particles(self) -> int:
        return len(self.uv_mm)

    def lay_flat(self, R_WF: np.ndarray, p_WF: np.ndarray) -> None:
        """x = R_WF @ [u, v, 0] / 1000 + p_WF: put the flat pattern down (F = the flat frame); v = 0.

        Only while nothing holds the ply (the grips' offsets would no longer match)."""
        if self._grips:
            raise ValueError(f"lay_flat while held by {sorted(self._grips)}: release first")
        R_WF = np.asarray(R_WF, dtype=float)
        flat = np.column_stack([self.uv_mm / 1000.0, np.zeros(self.n_particles)])
        self.x = flat @ R_WF.T + np.asarray(p_WF, dtype=float)
        self.v = np.zeros_like(self.x)
        self._x_prev = self.x.copy()
        self._origin = self.x.mean(axis=0)

    def move_rigidly(self, R: np.ndarray, t: np.ndarray) -> None:
        """x ← R x + t for every particle and every grip's pin targets, at rest (v = 0): the ply and
        what holds it carried somewhere else in no time (a coarse model's shortcut)."""
        R, t = np.asarray(R, dtype=float), np.asarray(t, dtype=float)
        self.x = self.x @ R.T + t
        self.v = np.zeros_like(self.x)
        self._x_prev = self.x.copy()
        for grip in self._grips.values():
            grip["from"] = grip["from"] @ R.T + t
            grip["to"] = grip["to"] @ R.T + t

    def interpolate(self, values: np.ndarray) -> np.ndarray:
        """A per-node field of the source mesh (n_src, k) → (p, k) at the particles (barycentric)."""
        values = np.asarray(values, dtype=float)
        corner = values[self._src_tris[self.src_triangle]]          # (p, 3, k)
        return np.einsum("pc,pck->pk", self.src_bary, corner.reshape(len(corner), 3, -1)).reshape(
            (self.n_particles,) + values.shape[1:])

    # ---------------------------------------------------------------- grippers

    def grasp(self, key: str, X_WG: np.ndarray, center_uv_mm, axis_uv, length_mm: float,
              width_mm: float, more: Sequence[tuple] = ()) -> np.ndarray:
        """Pin the particles under a gripper's rectangular footprint; returns their indices.

        The footprint is centred at ``center_uv_mm`` (flat frame F, mm) with its long
        side ``length_mm`` along ``axis_uv``; ``more``: further footprints of the same gripper
        along the same axis, ``(centre, length_mm, width_mm)`` each (a second bar on its tool).
        Particles already held by another grip are left to it. If a footprint covers fewer than
        two particles (a narrow bar on a coarse mesh) the nearest particle within one resolution
        of each point along its centre line is taken. Their offsets in the gripper's frame G
        (``X_WG`` 4×4, metres; the simulation passes the robot's TCP pose X_CT) are remembered.
        """
        if key in self._grips:
            raise ValueError(f"gripper {key!r} already holds the ply")
        a = np.asarray(axis_uv, dtype=float)
        a = a / np.linalg.norm(a)
        idx = np.zeros(0, dtype=int)
        for centre, length, width in [(center_uv_mm, length_mm, width_mm), *more]:
            idx = np.union1d(idx, self._footprint(np.asarray(centre, dtype=float), a, length, width))
        if idx.size == 0:
            raise ValueError(f"gripper {key!r}: its footprint covers no particle of the ply")
        X_WG = np.asarray(X_WG, dtype=float)
        R, p = X_WG[:3, :3], X_WG[:3, 3]
        offsets_G = (self.x[idx] - p) @ R
        gid = self._next_grip_id()
        self._grips[key] = {"id": gid, "idx": idx, "p_G": offsets_G,
                            "from": self.x[idx].copy(), "to": self.x[idx].copy()}
        self._pinned_by[idx] = gid
        self.w[idx] = 0.0
        self.v[idx] = 0.0
        self._update_pins()
        return idx

    def _footprint(self, c: np.ndarray, a: np.ndarray, length_mm: float, width_mm: float) -> np.ndarray:
        """The free particles under one footprint (centre ``c``, unit axis ``a``, flat mm; see `grasp`)."""
        free = self._pinned_by < 0
        inside = under_footprint(self.uv_mm, c, a, length_mm, width_mm) & free
        idx = np.flatnonzero(inside)
        if idx.size < 2:
            reach = self.resolution_mm or float(np.median(self.rest_m) * 1000.0)
            n = max(2, int(math.ceil(length_mm / (0.5 * reach))) + 1)
            line = c + np.linspace(-0.5 * length_mm, 0.5 * length_mm, n)[:, None] * a
            cand = np.flatnonzero(free)
            if cand.size:
                dist = np.linalg.norm(self.uv_mm[cand][None, :, :] - line[:, None, :], axis=2)
                near = np.argmin(dist, axis=1)
                ok = dist[np.arange(n), near] <= reach
                idx = np.union1d(idx, cand[near[ok]])
        return idx

    def _next_grip_id(self) -> int:
        used = {g["id"] for g in self._grips.values()}
        gid = 0
        while gid in used:
            gid += 1
        return gid

    def drive(self, key: str, X_WG: np.ndarray) -> None:
        """The pinned particles follow the gripper rigidly to ``X_WG`` by the end of the next step."""
        grip = self._grips[key]
        X_WG = np.asarray(X_WG, dtype=float)
        grip["to"] = grip["p_G"] @ X_WG[:3, :3].T + X_WG[:3, 3]

    def drive_points(self, key: str, p_W: np.ndarray) -> None:
        """Set the pinned particles' targets directly ((k, 3), in `grasp`'s index order)."""
        grip = self._grips[key]
        p_W = np.asarray(p_W, dtype=float)
        if p_W.shape != grip["to"].shape:
            raise ValueError(f"gripper {key!r} holds {len(grip['idx'])} particles, got {p_W.shape}")
        grip["to"] = p_W.copy()

    def contact_itself(self, on: bool) -> None:
        """Turn the self-contact on or off from the next step on (see `SELF_CONTACT_SPACINGS`)."""
        self.self_contact_m = SELF_CONTACT_SPACINGS * self._spacing_m if on else 0.0

    def release(self, key: str) -> None:
        """Let go: the particles become free, keeping the gripper's last velocity."""
        grip = self._grips.pop(key)
        idx = grip["idx"]
        self._pinned_by[idx] = -1
        self.w[idx] = self._inv_mass[idx]
        self._update_pins()

    def _update_pins(self) -> None:
        """A hinge on the edge of a gripper's footprint (both hinge vertices and one opposite
        vertex pinned) stands for only the free half of its area, the other half being held
        straight: it gets twice the stiffness (a clamped end, as in the Peirce test)."""
        pinned_mask = self._pinned_by >= 0
        pinned = pinned_mask[self.stencils]
        clamp = pinned[:, 0] & pinned[:, 1] & (pinned[:, 2] ^ pinned[:, 3])
        self._alpha_b = np.where(clamp, 0.5, 1.0) * self._alpha_b_free

    @property
    def grips(self) -> dict[str, np.ndarray]:
        """Particle indices held by each gripper key."""
        return {k: g["idx"] for k, g in self._grips.items()}

    # ---------------------------------------------------------------- stepping

    def step(self, dt: float, colliders: Sequence[Collider] = ()) -> None:
        """Advance by ``dt`` seconds in ⌈dt / substep_s⌉ substeps (⌈dt / free_substep_s⌉ while no
        gripper holds the ply), against the built-in ``colliders``; see the package docstring."""
        if not dt > 0:
            raise ValueError("dt must be positive")
        colliders = collider_list(colliders)
        # nothing held: no tension to resolve, so the ply settles with coarser substeps
        substep = self.substep_s if self._grips else max(self.substep_s, self.free_substep_s)
        n = max(1, int(math.ceil(dt / substep - 1e-9)))
        h = dt / n
        damp = math.exp(-self.damping_per_s * h)
        g = self.gravity_W
        self._force[:] = 0.0
        self._contact_hits[:] = 0
        grips = list(self._grips.values())
        if grips:
            pin_idx = np.concatenate([grip["idx"] for grip in grips])
            pin_from = np.concatenate([grip["from"] for grip in grips])
            pin_to = np.concatenate([grip["to"] for grip in grips])
        else:
            pin_idx, pin_from, pin_to = np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3))
        # the bond forms once the ply is pressed and let go: tack holds a ply nobody holds
        tack = 0.0 if self._grips else self.material.tack_Pa / self.material.areal_weight_kg_m2 * h * h
        kinds, params, raster_flat, raster_meta = pack_colliders(
            [c.kernel_args() for c in self._reachable(colliders, dt)])
        run_substeps(self.x, self.v, self._x_prev, self.w, n, h, g[0], g[1], g[2], damp, self.edges,
                     self.rest_m, self._alpha_e, self.stencils, self._K, self._alpha_b, self.iterations,
                     self.bend_iterations, self._force, pin_idx, pin_from, pin_to, self.material.friction,
                     tack, 0.5 * self.material.thickness_m, kinds, params, raster_flat, raster_meta,
                     self._contact_hits, self._n_hit, self.self_contact_m, self._rest_xy,
                     (SELF_CONTACT_EXCLUDED * self.self_contact_m) ** 2, self._buckets, self._bucket_entries)
        for grip in grips:
            grip["from"] = grip["to"].copy()
        self._force /= n
        self.substeps_done += n
        self.time_s += dt

    def _reachable(self, colliders: list[Collider], dt: float) -> list[Collider]:
        """The colliders whose box the cloth can reach within ``dt`` (its speed and a free fall, + 10 mm)."""
        g = self.gravity_W
        reach = float(np.abs(self.v).max(initial=0.0)) * dt + 0.5 * float(np.linalg.norm(g)) * dt * dt + 0.01
        lo, hi = self.x.min(axis=0) - reach, self.x.max(axis=0) + reach
        return [c for c in colliders if np.all(c.aabb()[0] <= hi) and np.all(lo <= c.aabb()[1])]

    # ---------------------------------------------------------------- measures

    def diverged(self, max_distance_m: float = 100.0, max_speed_m_s: float = 100.0) -> bool:
        """True when a position or velocity is not finite, a particle is farther than
        ``max_distance_m`` from where the ply was laid, moves faster than ``max_speed_m_s``,
        or a structural edge is stretched beyond twice its length."""
        if not (np.all(np.isfinite(self.x)) and np.all(np.isfinite(self.v))):
            return True
        if np.max(np.linalg.norm(self.x - self._origin, axis=1)) > max_distance_m:
            return True
        if np.max(np.linalg.norm(self.v, axis=1)) > max_speed_m_s:
            return True
        return bool(self.max_strain() > 1.0)

    def max_strain(self) -> float:
        """Max stretch l/l₀ − 1 over the structural (yarn) edges now (shear edges excluded)."""
        return float(edge_strain_max(self.x, self.edges, self.rest_m, self.structural))

    def gripper_loads_N(self) -> dict[str, float]:
        """|force| each gripper exerts on the fabric, averaged over the last step's substeps:
        the constraint multipliers on its pinned particles (λ∇C/h²) plus their weight."""
        loads = {}
        for key, grip in self._grips.items():
            idx = grip["idx"]
            f = -self._force[idx].sum(axis=0) - self.mass_kg[idx].sum() * self.gravity_W
            loads[key] = float(np.linalg.norm(f))
        return loads

    def held_plane(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(point, unit normal with n·z ≥ 0) of the grippers' plane, or None when nothing is held.

        The least-squares plane through every pinned particle when they span a plane
        whose normal is within 60° of vertical; otherwise (one bar, or pins in a
        near-vertical plane) the horizontal plane through the lowest pinned particle.
        """
        pinned = np.flatnonzero(self._pinned_by >= 0)
        if pinned.size == 0:
            return None
        P = self.x[pinned]
        up = -self.gravity_W / np.linalg.norm(self.gravity_W)
        if pinned.size >= 3:
            c = P.mean(axis=0)
            _, s, vt = np.linalg.svd(P - c, full_matrices=False)
            n = vt[-1]
            if s[1] > 1e-3 * max(s[0], 1e-12) and abs(n @ up) >= 0.5:
                return c, n if n @ up >= 0 else -n
        low = P[np.argmin(P @ up)]
        return low, up

    def sag_mm(self) -> float:
        """Max distance (mm) of any free particle below the grippers' plane (`held_plane`); 0 if
        nothing is held or nothing hangs below it."""
        plane = self.held_plane()
        if plane is None:
            return 0.0
        c, n = plane
        free = self._pinned_by < 0
        if not np.any(free):
            return 0.0
        below = -((self.x[free] - c) @ n)
        return float(max(0.0, below.max()) * 1000.0)

    def contact_fraction(self) -> float:
        """Share of free particles touched by a collider during the last step."""
        free = self._pinned_by < 0
        return float(np.mean(self._contact_hits[free] > 0)) if np.any(free) else 0.0

    def kinetic_energy_J(self) -> float:
        return float(0.5 * np.sum(self.mass_kg[:, None] * self.v**2))


def warm_up() -> float:
    """Compile (or load from numba's cache) the kernels on a tiny cloth over a table; returns
    the seconds taken (call it once at start-up to keep the first real step fast)."""
    t0 = time.perf_counter()
    nodes = np.array([[0, 0], [100, 0], [100, 100], [0, 100]], float)
    cloth = Cloth(nodes, np.array([[0, 1, 2], [0, 2, 3]]), FabricMaterial(0.3, 1e-4, 3e-4, 0.02), resolution_mm=50)
    table = PlaneBox((0.05, 0.05), (1.0, 1.0), 0.0)
    cloth.step(1e-3, [table])
    table.project(cloth.x, 3e-4)
    cloth.max_strain()
    return time.perf_counter() - t0
