"""The particle fabric against analytic mechanics (coarse meshes; bench/bench_fabric.py has the fine figures)."""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import brentq

from pipeline.cell import spacing as S
from pipeline.geometry.pose import pose, rotation_z
from pipeline.geometry.surface import Surface
from pipeline.physics import fabric as F
from pipeline.physics.colliders import LaidStack, SurfaceCollider
from pipeline.units import GRAVITY_M_S2

NCF = F.FabricMaterial(areal_weight_kg_m2=0.3, bending_rigidity_Nm=2.682e-4, thickness_m=3e-4, max_strain=0.03)
STRING = F.FabricMaterial(areal_weight_kg_m2=0.3, bending_rigidity_Nm=1e-7, thickness_m=3e-4, max_strain=0.03)


def rectangle(length_mm, width_mm):
    """A two-triangle flat mesh of a length × width rectangle (the 'source' mesh)."""
    nodes = np.array([[0, 0], [length_mm, 0], [length_mm, width_mm], [0, width_mm]], float)
    return nodes, np.array([[0, 1, 2], [0, 2, 3]])


def hang_between_bars(material, L0, width, spacing, res, settle_s=4.0, **kw):
    """A strip gripped by two bars across it at its two ends, brought to ``spacing`` apart."""
    cloth = F.Cloth(*rectangle(L0 * 1000, width * 1000), material, resolution_mm=res, damping_per_s=2.0, **kw)
    cloth.lay_flat(np.eye(3), [0, 0, 1.0])
    a, b = np.array([0, width / 2, 1.0]), np.array([L0, width / 2, 1.0])
    cloth.grasp("a", pose(a), [0, width * 500], [0, 1], width * 1000, 1.0)
    cloth.grasp("b", pose(b), [L0 * 1000, width * 500], [0, 1], width * 1000, 1.0)
    steps = 60
    for k in range(steps):                       # 1 s to close the bars
        d = (L0 - spacing) / 2 * (k + 1) / steps
        cloth.drive("a", pose(a + [d, 0, 0]))
        cloth.drive("b", pose(b - [d, 0, 0]))
        cloth.step(1 / 60)
    for _ in range(int(settle_s * 60)):
        cloth.step(1 / 60)
    return cloth


# --------------------------------------------------------------------------- model building


def test_remesh_keeps_the_outline_and_interpolates_source_fields():
    # an L-shaped ply as a fan of source triangles
    nodes = np.array([[0, 0], [600, 0], [600, 200], [200, 200], [200, 500], [0, 500]], float)
    tris = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])
    cloth = F.Cloth(nodes, tris, NCF, resolution_mm=50)
    assert cloth.area_m2 == pytest.approx(0.6 * 0.2 + 0.2 * 0.3, rel=0.01)
    assert cloth.mass_kg.sum() == pytest.approx(0.3 * cloth.area_m2)
    # a linear field of the source nodes is reproduced exactly at the particles
    field = np.column_stack([nodes, 3 * nodes[:, 0] - nodes[:, 1] + 7])
    np.testing.assert_allclose(cloth.interpolate(field)[:, :2], cloth.uv_mm, atol=1e-9)
    np.testing.assert_allclose(cloth.interpolate(field)[:, 2], 3 * cloth.uv_mm[:, 0] - cloth.uv_mm[:, 1] + 7, atol=1e-8)
    # no particle outside the outline, no particle farther than a cell from another
    assert cloth.uv_mm[:, 0].min() >= -1e-9 and cloth.uv_mm[:, 1].max() <= 500 + 1e-9
    assert not np.any((cloth.uv_mm[:, 0] > 200 + 1e-6) & (cloth.uv_mm[:, 1] > 200 + 1e-6))
    assert cloth.rest_m.max() < 2 * 0.05


@pytest.mark.parametrize("resolution_mm", [60.0, 100.0])
def test_no_corner_hangs_on_one_triangle(resolution_mm):
    """An outline corner on a single triangle turns about that triangle's far side as a rigid flap;
    on generated parts such a right-angle corner beyond a gripper turned over as its ply was laid."""
    outlines = [np.array([[0, 0], [1000, 0], [1000, 600], [0, 600]], float),          # rectangle
                np.array([[0, 0], [1200, 0], [900, 500], [100, 500]], float),         # trapezoid
                np.array([[0, 0], [800, 0], [0, 300]], float),                        # acute corner
                np.array([[0, 0], [600, 0], [600, 200], [200, 200], [200, 500], [0, 500]], float)]   # L
    ears = corners = 0
    for nodes in outlines:
        for turn_deg in (0.0, 17.0, 33.0):
            turned = nodes @ rotation_z(turn_deg)[:2, :2].T
            fan = np.array([[0, k, k + 1] for k in range(1, len(nodes) - 1)])
            uv, tris = F.remesh(turned, fan, resolution_mm)
            on = np.bincount(tris.ravel(), minlength=len(uv))
            assert on.min() >= 1                                       # every particle is in the cloth
            ears += int((on == 1).sum())
            corners += sum(np.linalg.norm(uv - c, axis=1).min() < 1e-6 for c in turned)
    assert ears == 0
    assert corners == sum(len(n) for n in outlines) * 3                 # and every corner is a particle


def test_a_remeshed_cloth_is_its_own_and_the_same_as_the_first():
    # the last meshes are kept (a ply's layouts are rehearsed on the same cloth): each call gets
    # arrays of its own, equal to a mesh made afresh
    nodes = np.array([[0, 0], [600, 0], [600, 200], [200, 200], [200, 500], [0, 500]], float)
    tris = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])
    F.clear_remesh_cache()
    uv, tri = F.remesh(nodes, tris, 50.0)
    kept = uv.copy(), tri.copy()
    uv[:] = 0.0
    tri[:] = 0
    again = F.remesh(nodes, tris, 50.0)
    F.clear_remesh_cache()
    fresh = F.remesh(nodes, tris, 50.0)
    for a, b, c in zip(kept, again, fresh):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
    assert F.remesh(nodes, tris, 60.0)[0].shape != uv.shape       # another resolution, another mesh


def test_bending_energy_is_half_G_kappa_squared_on_a_cylinder():
    cloth = F.Cloth(*rectangle(1000, 600), NCF, resolution_mm=50)
    uv = cloth.uv_mm / 1000
    flat = np.column_stack([uv, np.zeros(len(uv))])
    assert F.bending_energy_ratio(uv, cloth.triangles, flat, 1.0) < 1e-20
    R = 0.5
    theta = uv[:, 0] / R
    bent = np.column_stack([R * np.sin(theta), uv[:, 1], R * (1 - np.cos(theta))])
    Kx = np.einsum("bk,bkd->bd", cloth._K, bent[cloth.stencils])
    energy = np.sum(0.5 * np.einsum("bd,bd->b", Kx, Kx) / cloth._alpha_b)
    assert energy == pytest.approx(0.5 * NCF.bending_rigidity_Nm * cloth.area_m2 / R**2, rel=0.02)


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize("ratio", [0.9, 0.7])
def test_sag_between_two_bars_follows_the_inextensible_catenary(ratio):
    L0, width = 1.0, 0.2
    cloth = hang_between_bars(STRING, L0, width, ratio * L0, res=100)
    expected = S.catenary_sag(ratio * L0, L0)
    assert cloth.sag_mm() / 1000 == pytest.approx(expected, rel=0.05)
    assert cloth.max_strain() < 0.01
    # each bar carries half the weight vertically, the catenary's H horizontally
    z = S._catenary_z(ratio * L0, L0)
    a = ratio * L0 / (2 * z)
    weight = STRING.areal_weight_kg_m2 * GRAVITY_M_S2 * L0 * width
    tension = weight / L0 * math.sqrt(a**2 + (L0 / 2) ** 2)
    for load in cloth.gripper_loads_N().values():
        assert load == pytest.approx(tension, rel=0.05)


def grid_strip(nx, ny, h_mm):
    """A regular triangulated grid of nx × ny nodes at h_mm (used as is: resolution_mm=None)."""
    u, v = np.meshgrid(np.arange(nx) * h_mm, np.arange(ny) * h_mm, indexing="ij")
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return np.column_stack([u.ravel(), v.ravel()]), np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def test_cantilever_matches_the_elastica_and_peirce():
    c = NCF.bending_length_m
    h = 2 * c / 9 * 1000                               # 9 cells of overhang = 2c exactly, 3 cells clamped
    nodes, tris = grid_strip(13, 4, h)
    cloth = F.Cloth(nodes, tris, NCF, resolution_mm=None, substep_s=1 / 600, iterations=30, bend_iterations=30,
                    damping_per_s=5.0)
    cloth.lay_flat(np.eye(3), [0, 0, 1.0])
    held = cloth.grasp("clamp", pose([1.5 * h / 1000, 1.5 * h / 1000, 1.0]), [1.5 * h, 1.5 * h], [1, 0],
                       3 * h + 1e-6, 3 * h + 1e-6)
    assert len(held) == 16                             # the first four columns of nodes
    for _ in range(150):
        cloth.step(1 / 60)
    tip = cloth.uv_mm[:, 0] > cloth.uv_mm[:, 0].max() - 1e-6
    drop = 1.0 - cloth.x[tip, 2].mean()
    reach = cloth.x[tip, 0].mean() - 3 * h / 1000
    ref_drop, ref_angle, *_ = F.elastica_cantilever(2 * c, NCF)
    assert drop == pytest.approx(ref_drop, rel=0.10)
    # ASTM D1388: at an overhang of 2c the tip line has dropped 41.5° (the elastica agrees);
    # Peirce's formula gives G back from the angle the particles reach
    assert math.degrees(ref_angle) == pytest.approx(41.5, abs=0.5)
    angle = math.atan2(drop, reach)
    G_peirce = NCF.areal_weight_kg_m2 * GRAVITY_M_S2 * F.peirce_bending_length(2 * c, angle) ** 3
    assert G_peirce == pytest.approx(NCF.bending_rigidity_Nm, rel=0.10)


def test_the_astm_overhang_of_the_elastica_gives_back_the_bending_rigidity():
    c = NCF.bending_length_m
    weight = NCF.areal_weight_kg_m2 * GRAVITY_M_S2
    # ASTM D1388: find the overhang at which the elastica's clamp-to-tip line has dropped 41.5°;
    # half of it is the bending length, and m_A g c³ is G
    overhang = brentq(lambda l: math.degrees(F.elastica_cantilever(l, NCF)[1]) - 41.5, 1.5 * c, 2.5 * c, xtol=1e-7)
    assert weight * F.peirce_bending_length(overhang) ** 3 == pytest.approx(NCF.bending_rigidity_Nm, rel=0.005)
    # Peirce's formula on the elastica's own angle: exact for a small drop, over G as the drop grows
    G_peirce = [weight * F.peirce_bending_length(k * c, F.elastica_cantilever(k * c, NCF)[1]) ** 3 for k in (1, 2)]
    assert G_peirce[0] == pytest.approx(NCF.bending_rigidity_Nm, rel=0.005)
    assert NCF.bending_rigidity_Nm * 1.03 < G_peirce[1] < NCF.bending_rigidity_Nm * 1.08


def test_elastica_tends_to_the_linear_beam_for_short_overhangs():
    l = 0.2 * NCF.bending_length_m
    drop, *_ = F.elastica_cantilever(l, NCF)
    q = NCF.areal_weight_kg_m2 * GRAVITY_M_S2
    assert drop == pytest.approx(q * l**4 / (8 * NCF.bending_rigidity_Nm), rel=0.01)


def test_ply_released_above_a_concave_mold_settles_onto_it():
    R = 2.2
    trough = Surface.cylinder((0.4, 0.0, R), (1, 0, 0), R, True, reference=(0, 0, -1))   # s = 0 on its bottom line
    mold = SurfaceCollider(trough, (-0.5 * R, 0.5 * R), (-0.6, 0.6))
    cloth = F.Cloth(*rectangle(800, 600), NCF, resolution_mm=50, damping_per_s=2.0)
    cloth.lay_flat(np.eye(3), [0.0, -0.3, 0.05])        # flat, 30 mm above the mold at its rims
    for _ in range(120):
        cloth.step(1 / 60, [mold])
        assert not cloth.diverged()
    gap = mold.distance(cloth.x) - NCF.thickness_m / 2   # particles rest at thickness/2
    assert np.abs(gap).max() < 0.002
    assert cloth.contact_fraction() > 0.95
    assert cloth.max_strain() < 0.01


def slide_on_slope(slope_deg: float, material: F.FabricMaterial) -> float:
    """How far (m) a 300 × 200 mm ply laid on a plane of ``slope_deg`` moves in 0.5 s, nobody holding it."""
    slope = math.radians(slope_deg)
    normal = np.array([0.0, -math.sin(slope), math.cos(slope)])
    plane = SurfaceCollider(Surface.plane((0, 0, 0), normal, (1, 0, 0)), (-1, 1), (-1, 1))
    R_WF = np.column_stack([[1, 0, 0], np.cross(normal, [1, 0, 0]), normal])
    cloth = F.Cloth(*rectangle(300, 200), material, resolution_mm=50)
    cloth.lay_flat(R_WF, np.array([-0.15, 0, 0]) + normal * 1.5e-4)
    start = cloth.x.mean(axis=0)
    for _ in range(30):
        cloth.step(1 / 60, [plane])
    return float(np.linalg.norm(cloth.x.mean(axis=0) - start))


def test_friction_holds_a_ply_on_a_slope_below_its_friction_angle_only():
    # tan 15° = 0.27
    moved = {mu: slide_on_slope(15, F.FabricMaterial(0.3, 2.7e-4, 3e-4, 0.03, friction=mu)) for mu in (0.5, 0.1)}
    assert moved[0.5] < 1e-4
    assert moved[0.1] > 0.05


def test_tack_holds_a_released_ply_on_a_slope_friction_alone_cannot_hold():
    # tan 35° = 0.70 > μ = 0.4; m_A g (sin 35° − 0.4 cos 35°) = 0.72 Pa
    moved = {tack: slide_on_slope(35, F.FabricMaterial(0.3, 2.7e-4, 3e-4, 0.03, friction=0.4, tack_Pa=tack))
             for tack in (0.0, 1.0, 10.0)}
    assert moved[0.0] > 0.05
    assert moved[1.0] < 1e-3 and moved[10.0] < 1e-3


def test_tack_does_not_act_while_a_gripper_drags_the_ply():
    material = F.FabricMaterial(0.3, 2.7e-4, 3e-4, 0.03, friction=0.4, tack_Pa=1000.0)
    plane = SurfaceCollider(Surface.plane((0, 0, 0), (0, 0, 1), (1, 0, 0)), (-2, 2), (-2, 2))
    cloth = F.Cloth(*rectangle(300, 200), material, resolution_mm=50)
    cloth.lay_flat(np.eye(3), [0, 0, 1.5e-4])
    X0 = pose([0.15, 0.19, 1.5e-4])
    held = cloth.grasp("g", X0, [150, 190], [1, 0], 300, 20)
    X1 = pose([0.35, 0.19, 1.5e-4])
    for _ in range(60):
        cloth.drive("g", X1)
        cloth.step(1 / 60, [plane])
    free = np.setdiff1d(np.arange(cloth.n_particles), held)
    # dragged 200 mm along the plane, the free fabric follows (friction only, no bond)
    assert cloth.x[free, 0].mean() - 0.15 > 0.15
    assert cloth.max_strain() < 0.03


def fold_in_half(self_contact: bool) -> F.Cloth:
    """A 600 × 200 mm strip on a plane, one short edge lifted over the other half and let go."""
    plane = SurfaceCollider(Surface.plane((0, 0, 0), (0, 0, 1), (1, 0, 0)), (-1, 1), (-1, 1))
    cloth = F.Cloth(*rectangle(600, 200), NCF, resolution_mm=50, damping_per_s=2.0, self_contact=self_contact)
    cloth.lay_flat(np.eye(3), [0, 0, 1.5e-4])
    cloth.grasp("g", pose([0.59, 0.1, 1.5e-4]), [590, 100], [0, 1], 200, 20)
    for k in range(1, 61):                              # over the strip's middle, in a half circle
        phi = math.pi * k / 60
        cloth.drive("g", pose([0.38 + 0.21 * math.cos(phi), 0.1, 0.06 + 0.21 * math.sin(phi)]))
        cloth.step(1 / 40, [plane])
    cloth.release("g")
    for _ in range(60):
        cloth.step(1 / 40, [plane])
    return cloth


def test_a_flap_folded_over_rests_on_the_layer_under_it_not_through_it():
    flap = {}
    for self_contact in (True, False):
        cloth = fold_in_half(self_contact)
        assert not cloth.diverged()
        flap[self_contact] = cloth.x[cloth.uv_mm[:, 0] > 420, 2]   # the folded half's far end
    d = 0.75 * 0.050
    assert flap[False].max() < 0.005                    # without self-contact it falls through onto the plane
    assert flap[True].min() > 0.3 * d                   # with it, it lies on the layer under it


def test_a_flap_lying_in_the_layer_under_it_when_the_self_contact_is_turned_on_is_parted_not_thrown():
    """A 600 × 200 mm strip folded over at its middle onto its other half, 5 mm above it (as a flap
    a bar pressed under the layer lies when the simulation turns the contact on, letting the ply
    go): the contact parts the two layers at a collider's separation speed and the flap comes to
    rest on the layer under it. Pushed the whole way apart in one substep, the flap was thrown
    0.38 m up and fell back through the layer onto the plane."""
    plane = SurfaceCollider(Surface.plane((0, 0, 0), (0, 0, 1), (1, 0, 0)), (-1, 1), (-1, 1))
    cloth = F.Cloth(*rectangle(600, 200), NCF, resolution_mm=50, damping_per_s=2.0)
    cloth.lay_flat(np.eye(3), [0, 0, 1.5e-4])
    u = cloth.uv_mm[:, 0]
    folded = cloth.x.copy()
    folded[u > 300, 0] = (600 - u[u > 300]) / 1000
    folded[u > 300, 2] = 0.005
    cloth.x = folded
    cloth.contact_itself(True)
    highest = 0.0
    for _ in range(80):
        cloth.step(1 / 40, [plane])
        highest = max(highest, float(cloth.x[:, 2].max()))
    d = 0.75 * 0.050
    assert highest < 0.15                               # the crease opens to the layers' distance, no more
    assert cloth.x[u > 420, 2].min() > 0.3 * d
    assert not cloth.diverged()


# --------------------------------------------------------------------------- grippers & guards


def test_gripper_carries_its_particles_rigidly_and_holds_the_weight():
    cloth = F.Cloth(*rectangle(400, 300), NCF, resolution_mm=50, damping_per_s=3.0)
    cloth.lay_flat(np.eye(3), [0, 0, 1.0])
    X0 = pose([0.2, 0.3, 1.0])
    held = cloth.grasp("g", X0, [200, 290], [1, 0], 400, 20)
    assert len(held) >= 5 and set(cloth.grips) == {"g"}
    with pytest.raises(ValueError):
        cloth.grasp("g", X0, [200, 290], [1, 0], 400, 20)
    X1 = pose([0.3, 0.5, 1.2], rotation_z(math.degrees(0.3)))
    for _ in range(240):
        cloth.drive("g", X1)
        cloth.step(1 / 60)
    offsets = np.column_stack([cloth.uv_mm[held] / 1000, np.full(len(held), 1.0)]) - X0[:3, 3]
    expected = offsets @ X1[:3, :3].T + X1[:3, 3]
    np.testing.assert_allclose(cloth.x[held], expected, atol=1e-12)
    # hanging still from one bar: the bar holds the ply's weight
    assert cloth.gripper_loads_N()["g"] == pytest.approx(cloth.mass_kg.sum() * GRAVITY_M_S2, rel=0.02)
    assert cloth.sag_mm() == pytest.approx(300, abs=5)        # hangs its length below the bar's edge row
    cloth.release("g")
    assert cloth.grips == {} and cloth.sag_mm() == 0.0
    cloth.step(0.1)
    assert cloth.x[:, 2].max() < 1.2 - 0.03                    # it falls once released


def test_deformable_gripper_points_can_be_driven_directly():
    cloth = F.Cloth(*rectangle(400, 300), NCF, resolution_mm=50)
    cloth.lay_flat(np.eye(3), [0, 0, 1.0])
    held = cloth.grasp("snake", pose([0.2, 0.0, 1.0]), [200, 10], [1, 0], 400, 20)
    target = cloth.x[held] + [0, 0, 0.1] + 0.05 * np.sin(cloth.x[held, :1] * 5) * [0, 0, 1]
    cloth.drive_points("snake", target)
    cloth.step(1 / 60)
    np.testing.assert_allclose(cloth.x[held], target, atol=1e-12)
    with pytest.raises(ValueError):
        cloth.drive_points("snake", target[:-1])


def test_divergence_guard_fires_on_injected_blow_ups():
    cloth = F.Cloth(*rectangle(300, 200), NCF, resolution_mm=50)
    cloth.lay_flat(np.eye(3), [0, 0, 1.0])
    cloth.step(1 / 60)
    assert not cloth.diverged()
    cloth.x[3, 1] = np.nan
    assert cloth.diverged()
    cloth.lay_flat(np.eye(3), [0, 0, 1.0])
    cloth.v[5] = [0, 0, 1e4]                            # an absurd kick
    assert cloth.diverged()
    cloth.lay_flat(np.eye(3), [0, 0, 1.0])
    cloth.x[7] += [3.0, 0, 0]                           # one particle torn far out
    assert cloth.diverged()


# --------------------------------------------------------------------------- team spacing


def test_team_spacing_trend_sag_falls_and_load_rises_until_overstretch():
    span, width, inset = 1.0, 0.6, 0.05
    L0 = span - 2 * inset
    results = []
    for ratio in (0.85, 0.95, 1.05):
        cloth = F.Cloth(*rectangle(span * 1000, width * 1000), NCF, resolution_mm=100, damping_per_s=3.0)
        cloth.lay_flat(np.eye(3), [0, 0, 1.0])
        a, b = np.array([inset, width / 2, 1.0]), np.array([span - inset, width / 2, 1.0])
        cloth.grasp("a", pose(a), [inset * 1000, width * 500], [0, 1], width * 1000, 100)
        cloth.grasp("b", pose(b), [(span - inset) * 1000, width * 500], [0, 1], width * 1000, 100)
        for k in range(60):
            d = (L0 - ratio * L0) / 2 * (k + 1) / 60
            cloth.drive("a", pose(a + [d, 0, 0]))
            cloth.drive("b", pose(b - [d, 0, 0]))
            cloth.step(1 / 60)
        for _ in range(120):
            cloth.step(1 / 60)
        results.append((cloth.sag_mm(), max(cloth.gripper_loads_N().values()), cloth.max_strain()))
    (sag0, load0, strain0), (sag1, load1, strain1), (_, load2, strain2) = results
    assert sag0 > sag1 > 0
    assert load0 < load1 < load2
    assert strain0 < NCF.max_strain and strain1 < NCF.max_strain < strain2   # 5 % over L0: breakaway


def test_recommended_team_inset_lies_inside_the_admissible_band():
    lo, hi = S.team_spacing_limits(1700, NCF, width_mm=2200, holding_force_N=250)
    assert 0.8 < lo < hi < 1.0
    inset = S.recommended_team_inset(1700, NCF, width_mm=2200, holding_force_N=250)
    assert lo <= 1 - 2 * inset <= hi
    # a weaker grip must be carried with more slack (closer together)
    lo_weak, hi_weak = S.team_spacing_limits(1700, NCF, width_mm=2200, holding_force_N=50)
    assert hi_weak < hi


def test_a_ply_settles_on_the_laid_stack_one_thickness_higher():
    mold = SurfaceCollider(Surface.plane((0, 0, 0), (0, 0, 1), (1, 0, 0)), (-0.1, 0.6), (-0.1, 0.5))
    stack = LaidStack(mold, thickness_m=NCF.thickness_m)
    first = F.Cloth(*rectangle(400, 300), NCF, resolution_mm=50)
    first.lay_flat(np.eye(3), [0, 0, 0.01])
    for _ in range(20):
        first.step(1 / 60, [stack])
    stack.add_ply(first.x, first.triangles)
    second = F.Cloth(*rectangle(400, 300), NCF, resolution_mm=50)
    second.lay_flat(np.eye(3), [0.1, 0.0, 0.01])            # half over the first ply
    for _ in range(20):
        second.step(1 / 60, [stack])
    inner_y = (second.x[:, 1] > 0.01) & (second.x[:, 1] < 0.29)     # off the shared side rims
    over = (second.x[:, 0] > 0.11) & (second.x[:, 0] < 0.39) & inner_y
    beyond = (second.x[:, 0] > 0.41) & inner_y
    np.testing.assert_allclose(second.x[over, 2], 1.5 * NCF.thickness_m, atol=1e-6)
    np.testing.assert_allclose(second.x[beyond, 2], 0.5 * NCF.thickness_m, atol=1e-6)


def test_a_collider_the_numba_loop_does_not_know_is_refused():
    class NumpyFloor:
        def project(self, x, thickness_m):
            return x, np.zeros_like(x)

    cloth = F.Cloth(*rectangle(400, 300), NCF, resolution_mm=50)
    with pytest.raises(TypeError, match="NumpyFloor"):
        cloth.step(1 / 60, [NumpyFloor()])
    assert cloth.time_s == 0.0


# --------------------------------------------------------------------------- exporters' meshes


def test_the_fabric_locates_its_particles_without_matplotlib():
    code = ("import sys, numpy as np; from pipeline.physics import fabric as F; "
            "F.Cloth(np.array([[0, 0], [300, 0], [300, 200], [0, 200]], float), np.array([[0, 1, 2], [0, 2, 3]]), "
            "F.FabricMaterial(0.3, 2.7e-4, 3e-4, 0.03), resolution_mm=50); print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "False"


def test_the_cloth_builds_on_a_mesh_with_a_sliver_folded_over_by_rounding():
    """An exporter's 300 × 200 mm ply: its bottom edge is straight, its nodes placed along it at
    23° and rounded to 2 decimals, and a zero-area sliver over three of them. The winding is
    consistent, but the rounding put the middle node outside the edge, so the sliver comes out
    clockwise and overlaps its neighbours: matplotlib's TriFinder refused this mesh
    ("Triangulation is invalid")."""
    along = np.array([math.cos(math.radians(23)), math.sin(math.radians(23))])
    inward = np.array([-along[1], along[0]])
    edge = np.round(np.array([0.0, 100.0, 200.0, 300.0])[:, None] * along, 2)
    top = np.round(np.array([0.0, 150.0, 300.0])[:, None] * along + 200.0 * inward, 2)
    nodes = np.vstack([edge, top])
    tris = np.array([[0, 1, 4], [1, 5, 4], [1, 2, 5], [2, 3, 5], [3, 6, 5], [0, 2, 1]])
    a, b = nodes[tris[:, 1]] - nodes[tris[:, 0]], nodes[tris[:, 2]] - nodes[tris[:, 0]]
    signed = 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    assert signed[:-1].min() > 0 and -1e-4 * signed[:-1].mean() < signed[-1] < 0
    field = np.column_stack([nodes, 3 * nodes[:, 0] - nodes[:, 1] + 7])
    for resolution in (None, 50):
        cloth = F.Cloth(nodes, tris, NCF, resolution_mm=resolution)
        assert cloth.area_m2 == pytest.approx(0.3 * 0.2, rel=1e-3)
        np.testing.assert_allclose(cloth.interpolate(field)[:, :2], cloth.uv_mm, atol=1e-6)
        np.testing.assert_allclose(cloth.interpolate(field)[:, 2], 3 * cloth.uv_mm[:, 0] - cloth.uv_mm[:, 1] + 7,
                                   atol=1e-6)
        cloth.lay_flat(np.eye(3), [0, 0, 1.0])
        cloth.step(1 / 60)
        assert not cloth.diverged()


def test_a_second_footprint_of_the_same_gripper_pins_its_particles_too_and_they_move_with_it():
    cloth = F.Cloth(*rectangle(400, 300), NCF, resolution_mm=50, damping_per_s=3.0)
    cloth.lay_flat(np.eye(3), [0, 0, 1.0])
    X0 = pose([0.2, 0.3, 1.0])
    one = F.under_footprint(cloth.uv_mm, [200, 290], [1, 0], 400, 20)
    two = F.under_footprint(cloth.uv_mm, [200, 10], [1, 0], 400, 20)
    held = cloth.grasp("g", X0, [200, 290], [1, 0], 400, 20, more=[([200, 10], 400, 20)])
    assert set(held) == set(np.flatnonzero(one | two)) and one.any() and two.any()
    X1 = pose([0.3, 0.5, 1.2], rotation_z(30.0))
    for _ in range(60):
        cloth.drive("g", X1)
        cloth.step(1 / 60)
    offsets = np.column_stack([cloth.uv_mm[held] / 1000, np.full(len(held), 1.0)]) - X0[:3, 3]
    np.testing.assert_allclose(cloth.x[held], offsets @ X1[:3, :3].T + X1[:3, 3], atol=1e-12)
    # held along both long rims, the ply hangs between them, not its width below one
    assert cloth.sag_mm() < 150
