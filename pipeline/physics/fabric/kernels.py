"""The cloth's numba kernels: one call integrates a whole `Cloth.step`.

Owns the XPBD substep loop (`run_substeps`: predict under gravity and damping, move the pins,
Gauss–Seidel sweeps over the stretch edges and bending stencils with every collider's contact
and friction after each sweep, the ply's contact with itself, velocities with the push-out capped), the strain measure
(`edge_strain_max`) and the packing of the colliders' `kernel_args()` into the flat arrays the
loop takes (`pack_colliders`). Called by `pipeline.physics.fabric.cloth`; the projection onto
one collider is `pipeline.physics.colliders.project_point`. Units: metres, seconds; positions
in the world frame W.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from pipeline.physics.colliders import project_point


@numba.njit(cache=True, fastmath=False)
def _predict(x, v, x_prev, w, h, gx, gy, gz, damp):
    for i in range(x.shape[0]):
        x_prev[i, 0] = x[i, 0]; x_prev[i, 1] = x[i, 1]; x_prev[i, 2] = x[i, 2]
        if w[i] > 0.0:
            v[i, 0] = (v[i, 0] + h * gx) * damp
            v[i, 1] = (v[i, 1] + h * gy) * damp
            v[i, 2] = (v[i, 2] + h * gz) * damp
            x[i, 0] += h * v[i, 0]
            x[i, 1] += h * v[i, 1]
            x[i, 2] += h * v[i, 2]


@numba.njit(cache=True, fastmath=False)
def _solve(x, w, edges, rest, alpha_e, stencils, K, alpha_b, h, stretch, bend, force, lam_e, lam_b):
    """One Gauss–Seidel XPBD sweep over the stretch edges (if ``stretch``) and then the
    bending stencils (if ``bend``). ``lam_e`` (e,), ``lam_b`` (b, 3): the multipliers of the
    substep so far (zeroed at each substep: small steps); ``force`` (p, 3) accumulates
    λ ∇C / h² on pinned particles (w == 0)."""
    ne = edges.shape[0] if stretch else 0
    nb = stencils.shape[0] if bend else 0
    inv_h2 = 1.0 / (h * h)
    for k in range(ne):
        i = edges[k, 0]; j = edges[k, 1]
        wi = w[i]; wj = w[j]
        wsum = wi + wj
        if wsum == 0.0:
            continue
        dx = x[i, 0] - x[j, 0]; dy = x[i, 1] - x[j, 1]; dz = x[i, 2] - x[j, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        if length < 1e-12:
            continue
        nx = dx / length; ny = dy / length; nz = dz / length
        at = alpha_e[k] * inv_h2
        dl = (-(length - rest[k]) - at * lam_e[k]) / (wsum + at)
        lam_e[k] += dl
        x[i, 0] += wi * dl * nx; x[i, 1] += wi * dl * ny; x[i, 2] += wi * dl * nz
        x[j, 0] -= wj * dl * nx; x[j, 1] -= wj * dl * ny; x[j, 2] -= wj * dl * nz
        f = dl * inv_h2
        if wi == 0.0:
            force[i, 0] += f * nx; force[i, 1] += f * ny; force[i, 2] += f * nz
        if wj == 0.0:
            force[j, 0] -= f * nx; force[j, 1] -= f * ny; force[j, 2] -= f * nz
    for k in range(nb):
        den = 0.0
        c0 = 0.0; c1 = 0.0; c2 = 0.0
        for a in range(4):
            p = stencils[k, a]
            Ka = K[k, a]
            den += w[p] * Ka * Ka
            c0 += Ka * x[p, 0]; c1 += Ka * x[p, 1]; c2 += Ka * x[p, 2]
        if den == 0.0:
            continue
        at = alpha_b[k] * inv_h2
        inv = 1.0 / (den + at)
        d0 = (-c0 - at * lam_b[k, 0]) * inv
        d1 = (-c1 - at * lam_b[k, 1]) * inv
        d2 = (-c2 - at * lam_b[k, 2]) * inv
        lam_b[k, 0] += d0; lam_b[k, 1] += d1; lam_b[k, 2] += d2
        for a in range(4):
            p = stencils[k, a]
            Ka = K[k, a]
            if w[p] > 0.0:
                s = w[p] * Ka
                x[p, 0] += s * d0; x[p, 1] += s * d1; x[p, 2] += s * d2
            else:
                s = Ka * inv_h2
                force[p, 0] += s * d0; force[p, 1] += s * d1; force[p, 2] += s * d2


@numba.njit(cache=True, inline="always")
def _friction(x, x_prev, i, pen, nx, ny, nz, mu, tack):
    """Coulomb position-based friction on particle i after a contact push ``pen`` along n:
    cancel the substep's tangential slip if below μ·pen + tack, else shorten it by that much
    (``tack``: the slip the bond's shear stress holds in one substep, τ/m_A·h²)."""
    dx = x[i, 0] - x_prev[i, 0]; dy = x[i, 1] - x_prev[i, 1]; dz = x[i, 2] - x_prev[i, 2]
    dn = dx * nx + dy * ny + dz * nz
    tx = dx - dn * nx; ty = dy - dn * ny; tz = dz - dn * nz
    t = math.sqrt(tx * tx + ty * ty + tz * tz)
    if t < 1e-15:
        return
    limit = mu * max(pen, 0.0) + tack
    s = 1.0 if t <= limit else limit / t
    x[i, 0] -= s * tx; x[i, 1] -= s * ty; x[i, 2] -= s * tz


@numba.njit(cache=True)
def _contact(x, x_prev, w, mu, tack, offset, kind, P, raster, s0, t0, cell, hit_count, n_hit):
    """Push the free particles out of one collider (`colliders.project_point`) and apply friction;
    ``hit_count`` (p,) counts the contacts, ``n_hit`` (p, 3) receives each contact normal."""
    for i in range(x.shape[0]):
        if w[i] == 0.0:
            continue
        pen, nx, ny, nz = project_point(x[i, 0], x[i, 1], x[i, 2], kind, P, raster, s0, t0, cell, offset)
        if pen == 0.0:
            continue
        x[i, 0] += pen * nx; x[i, 1] += pen * ny; x[i, 2] += pen * nz
        hit_count[i] += 1
        n_hit[i, 0] = nx; n_hit[i, 1] = ny; n_hit[i, 2] = nz
        _friction(x, x_prev, i, pen, nx, ny, nz, mu, tack)


@numba.njit(cache=True, inline="always")
def _bucket(ix, iy, iz, n_buckets):
    return abs((ix * 92837111) ^ (iy * 689287499) ^ (iz * 283923481)) % n_buckets


@numba.njit(cache=True)
def _self_contact(x, x_prev, w, rest_xy, d, exclude2, bucket_start, bucket_entries, part_step):
    """Keep particles of the ply at least ``d`` apart where the flat pattern has them at least
    √exclude2 apart (a fold or a flap, not a neighbour): a spatial hash of cell ``d`` (buckets
    ``bucket_start`` (T + 1,), ``bucket_entries`` (p,)), each close pair pushed apart along the
    line between them, weighted by their inverse masses: by as much as they came closer this
    substep (since ``x_prev``) and at most ``part_step`` more, so that a pair already closer than
    ``d`` (when the contact is turned on, a flap pressed into the layer under it) is parted at a
    collider's separation speed, not thrown apart."""
    p = x.shape[0]
    n_buckets = bucket_start.shape[0] - 1
    inv_d = 1.0 / d
    bucket_start[:] = 0
    for i in range(p):
        b = _bucket(int(math.floor(x[i, 0] * inv_d)), int(math.floor(x[i, 1] * inv_d)),
                    int(math.floor(x[i, 2] * inv_d)), n_buckets)
        bucket_start[b] += 1
    total = 0
    for b in range(n_buckets):
        total += bucket_start[b]
        bucket_start[b] = total
    bucket_start[n_buckets] = total
    for i in range(p):
        b = _bucket(int(math.floor(x[i, 0] * inv_d)), int(math.floor(x[i, 1] * inv_d)),
                    int(math.floor(x[i, 2] * inv_d)), n_buckets)
        bucket_start[b] -= 1
        bucket_entries[bucket_start[b]] = i
    d2 = d * d
    for i in range(p):
        ix = int(math.floor(x[i, 0] * inv_d)); iy = int(math.floor(x[i, 1] * inv_d))
        iz = int(math.floor(x[i, 2] * inv_d))
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                for oz in range(-1, 2):
                    b = _bucket(ix + ox, iy + oy, iz + oz, n_buckets)
                    for k in range(bucket_start[b], bucket_start[b + 1]):
                        j = bucket_entries[k]
                        if j <= i:
                            continue
                        wsum = w[i] + w[j]
                        if wsum == 0.0:
                            continue
                        ex = x[i, 0] - x[j, 0]; ey = x[i, 1] - x[j, 1]; ez = x[i, 2] - x[j, 2]
                        dist2 = ex * ex + ey * ey + ez * ez
                        if dist2 >= d2 or dist2 < 1e-18:
                            continue
                        ru = rest_xy[i, 0] - rest_xy[j, 0]; rv = rest_xy[i, 1] - rest_xy[j, 1]
                        if ru * ru + rv * rv < exclude2:
                            continue
                        dist = math.sqrt(dist2)
                        px = x_prev[i, 0] - x_prev[j, 0]; py = x_prev[i, 1] - x_prev[j, 1]
                        pz = x_prev[i, 2] - x_prev[j, 2]
                        closer = math.sqrt(px * px + py * py + pz * pz) - dist
                        corr = min(d - dist, max(closer, 0.0) + part_step) / (dist * wsum)
                        x[i, 0] += w[i] * corr * ex; x[i, 1] += w[i] * corr * ey; x[i, 2] += w[i] * corr * ez
                        x[j, 0] -= w[j] * corr * ex; x[j, 1] -= w[j] * corr * ey; x[j, 2] -= w[j] * corr * ez


MAX_SEPARATION_M_S = 0.1
"""A contact push-out turns into at most this much outward speed (m/s); the ply's contact with
itself parts a pair at most this fast."""


@numba.njit(cache=True, fastmath=False)
def _velocities(x, x_prev, v, w, inv_h, n_hit):
    """v = Δx / h; where a collider pushed the particle out this substep, the outward normal
    speed is capped at MAX_SEPARATION_M_S (a deep start inside a surface is resolved without
    launching the particle), and ``n_hit`` is cleared for the next substep."""
    for i in range(x.shape[0]):
        v[i, 0] = (x[i, 0] - x_prev[i, 0]) * inv_h
        v[i, 1] = (x[i, 1] - x_prev[i, 1]) * inv_h
        v[i, 2] = (x[i, 2] - x_prev[i, 2]) * inv_h
        nx = n_hit[i, 0]; ny = n_hit[i, 1]; nz = n_hit[i, 2]
        if nx != 0.0 or ny != 0.0 or nz != 0.0:
            vn = v[i, 0] * nx + v[i, 1] * ny + v[i, 2] * nz
            if vn > MAX_SEPARATION_M_S:
                excess = vn - MAX_SEPARATION_M_S
                v[i, 0] -= excess * nx; v[i, 1] -= excess * ny; v[i, 2] -= excess * nz
            n_hit[i, 0] = 0.0; n_hit[i, 1] = 0.0; n_hit[i, 2] = 0.0


@numba.njit(cache=True, nogil=True)   # nogil: cloths in threads step in parallel (the assignment's rehearsals)
def run_substeps(x, v, x_prev, w, n, h, gx, gy, gz, damp, edges, rest, alpha_e, stencils, K, alpha_b,
                 iterations, bend_iterations, force, pin_idx, pin_from, pin_to, mu, tack, offset, kinds, params,
                 raster_flat, raster_meta, hit_count, n_hit, self_d, rest_xy, self_exclude2, bucket_start,
                 bucket_entries):
    """``n`` substeps of XPBD of length ``h`` (one call per `Cloth.step`).

    pin_idx (k,), pin_from/pin_to (k, 3): pinned particles moved linearly over the step.
    mu: Coulomb friction; tack: the tangential slip a contact's bond holds per substep (m).
    Self-contact (`_self_contact`, once per substep after the sweeps) when ``self_d`` > 0.
    Colliders c (`pack_colliders`): kinds[c], params[c] (padded), raster_meta[c] = (start, rows,
    columns, s0, t0, cell) into raster_flat (cell 0: no raster).
    """
    inv_h = 1.0 / h
    lam_e = np.zeros(edges.shape[0])
    lam_b = np.zeros((stencils.shape[0], 3))
    for k in range(n):
        _predict(x, v, x_prev, w, h, gx, gy, gz, damp)
        frac = (k + 1.0) / n
        for m in range(pin_idx.shape[0]):
            i = pin_idx[m]
            for d in range(3):
                x[i, d] = pin_from[m, d] + frac * (pin_to[m, d] - pin_from[m, d])
        lam_e[:] = 0.0
        lam_b[:] = 0.0
        for sweep in range(max(iterations, bend_iterations)):
            _solve(x, w, edges, rest, alpha_e, stencils, K, alpha_b, h, sweep < iterations,
                   sweep < bend_iterations, force, lam_e, lam_b)
            # contacts after every sweep, so the last sweep sees (and keeps) them
            for c in range(kinds.shape[0]):
                start = int(raster_meta[c, 0]); na = int(raster_meta[c, 1]); nb = int(raster_meta[c, 2])
                raster = raster_flat[start:start + na * nb].reshape((na, nb))
                _contact(x, x_prev, w, mu, tack, offset, kinds[c], params[c], raster,
                         raster_meta[c, 3], raster_meta[c, 4], raster_meta[c, 5], hit_count, n_hit)
        if self_d > 0.0:
            _self_contact(x, x_prev, w, rest_xy, self_d, self_exclude2, bucket_start, bucket_entries,
                          MAX_SEPARATION_M_S * h)
        _velocities(x, x_prev, v, w, inv_h, n_hit)


@numba.njit(cache=True, fastmath=False)
def edge_strain_max(x, edges, rest, structural):
    """Max l/l₀ − 1 over the edges flagged ``structural`` (NaN if a length is not finite)."""
    best = -1.0
    for k in range(edges.shape[0]):
        if not structural[k]:
            continue
        i = edges[k, 0]; j = edges[k, 1]
        dx = x[i, 0] - x[j, 0]; dy = x[i, 1] - x[j, 1]; dz = x[i, 2] - x[j, 2]
        s = math.sqrt(dx * dx + dy * dy + dz * dz) / rest[k] - 1.0
        if s > best or s != s:
            best = s
    return best


def pack_colliders(kernel_args: list[tuple]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The colliders' `kernel_args()` tuples ``(kind, params, raster, s0, t0, cell)`` as `run_substeps`
    takes them: ``(kinds (c,), params (c, w) padded, raster_flat (r,), raster_meta (c, 6))`` with
    raster_meta[c] = (start in raster_flat, rows, columns, s0, t0, cell)."""
    kinds = np.array([args[0] for args in kernel_args], dtype=np.int64)
    width = max([len(args[1]) for args in kernel_args], default=1)
    params = np.zeros((len(kernel_args), width))
    meta = np.zeros((len(kernel_args), 6))
    chunks, start = [], 0
    for c, (_, P, raster, s0, t0, cell) in enumerate(kernel_args):
        params[c, :len(P)] = P
        raster = np.asarray(raster, dtype=float)
        chunks.append(raster.ravel())
        meta[c] = (start, raster.shape[0], raster.shape[1], s0, t0, cell)
        start += raster.size
    flat = np.concatenate(chunks) if chunks else np.zeros(1)
    return kinds, params, flat, meta
