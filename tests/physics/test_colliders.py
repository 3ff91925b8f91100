"""Colliders of the particle fabric: projection to thickness/2, extents, normals, the laid stack."""

import math

import numpy as np
import pytest

from pipeline.geometry.surface import Surface
from pipeline.physics.colliders import LaidStack, PlaneBox, SurfaceCollider

T = 0.002  # sheet thickness (m): particles end 1 mm in front of the surface


def cylinder(axis_point, axis, R, concave, s_range, t_range):
    """A cylinder patch whose s = 0 line faces up (a trough's bottom line, a convex tool's crown):
    s = arc length across, t = along the axis (`Surface`'s conventions)."""
    bottom_or_crown = (0.0, 0.0, -1.0 if concave else 1.0)
    return SurfaceCollider(Surface.cylinder(axis_point, axis, R, concave, reference=bottom_or_crown), s_range, t_range)


def st(s, t):
    return np.column_stack(np.broadcast_arrays(np.asarray(s, float), np.asarray(t, float)))


def test_table_top_pushes_points_up_to_half_thickness_within_its_extent():
    table = PlaneBox(center_xy_m=(1.0, 0.0), size_xy_m=(2.0, 1.0), top_z_m=0.8)
    x = np.array([
        [1.0, 0.0, 0.79],    # 10 mm into the table: pushed up
        [1.5, 0.4, 0.8005],  # closer than t/2: pushed up
        [1.0, 0.0, 0.85],    # above: untouched
        [2.5, 0.0, 0.79],    # outside the table's x extent: untouched
        [1.0, 0.0, 0.75],    # deeper than depth_m (0.02): untouched
    ])
    out, n = table.project(x, T)
    assert out[0, 2] == pytest.approx(0.801) and out[1, 2] == pytest.approx(0.801)
    np.testing.assert_allclose(out[0, :2], x[0, :2])
    np.testing.assert_array_equal(out[2:], x[2:])
    np.testing.assert_allclose(n[:2], [[0, 0, 1], [0, 0, 1]])
    assert not n[2:].any()


def test_tilted_plane_projects_along_its_normal():
    normal = np.array([0.0, -math.sin(0.3), math.cos(0.3)])
    plane = SurfaceCollider(Surface.plane((0, 0, 0), normal, (1, 0, 0)), (-1, 1), (-1, 1))
    x = np.array([[0.2, 0.0, -0.01]])
    out, n = plane.project(x, T)
    assert plane.distance(out)[0] == pytest.approx(T / 2)
    np.testing.assert_allclose(n[0], normal)
    np.testing.assert_allclose(np.cross(out[0] - x[0], normal), 0, atol=1e-12)


@pytest.mark.parametrize("concave", [True, False])
def test_cylinder_projection_lands_at_half_thickness_with_normal_to_the_axis(concave):
    R = 2.2
    axis_point = np.array([0.0, 0.0, R if concave else -R])
    cyl = cylinder(axis_point, (1, 0, 0), R, concave, (-0.5 * R, 0.5 * R), (-1.0, 1.0))
    rng = np.random.default_rng(1)
    s, t = rng.uniform(-1.0, 1.0, 50), rng.uniform(-0.9, 0.9, 50)
    below = cyl.surface.points(st(s, t), height=-0.01)          # 10 mm inside the solid
    out, n = cyl.project(below, T)
    np.testing.assert_allclose(cyl.distance(out), T / 2, atol=1e-12)
    np.testing.assert_allclose(cyl.surface.st(out), st(s, t), atol=1e-12)
    to_axis = axis_point[1:] - out[:, 1:]
    dots = np.einsum("ij,ij->i", n[:, 1:], to_axis / np.linalg.norm(to_axis, axis=1)[:, None])
    np.testing.assert_allclose(dots, 1.0 if concave else -1.0, atol=1e-12)
    # the surface at s = 0 faces up, and s grows toward axis × first (+y for the trough, −y on the crown)
    assert cyl.surface.points(st(0.0, 0.0))[0, 2] == pytest.approx(0.0)
    assert np.sign(cyl.surface.points(st(0.1, 0.0))[0, 1]) == (1.0 if concave else -1.0)


def test_cylinder_leaves_points_outside_its_arc_and_length_alone():
    R = 2.2
    cyl = cylinder((0, 0, R), (1, 0, 0), R, True, (-0.3 * R, 0.3 * R), (-1.0, 1.0))
    x = cyl.surface.points(st([0.0, 0.4 * R, 0.0], [1.2, 0.0, 0.0]), height=[-0.01, -0.01, 0.1])
    out, n = cyl.project(x, T)
    np.testing.assert_array_equal(out, x)
    assert not n.any()


def test_laid_stack_raises_the_surface_where_a_ply_lies():
    R = 2.2
    cyl = cylinder((0, 0, R), (1, 0, 0), R, True, (-0.5 * R, 0.5 * R), (-1.0, 1.0))
    stack = LaidStack(cyl, thickness_m=0.0003, cell_m=0.01)
    # a laid patch: s in [-0.3, 0.3] (across), t in [-0.2, 0.2] (along), resting at half its thickness
    S, Tt = np.meshgrid(np.linspace(-0.3, 0.3, 7), np.linspace(-0.2, 0.2, 5), indexing="ij")
    patch = cyl.surface.points(st(S.ravel(), Tt.ravel()), height=0.00015)
    idx = np.arange(35).reshape(7, 5)
    tris = np.concatenate([np.column_stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()]),
                           np.column_stack([idx[:-1, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()])])
    stack.add_ply(patch, tris)
    stack.add_ply(patch, tris)                      # two plies on top of each other
    x = cyl.surface.points(st([0.0, 0.0, 0.7], [0.0, 0.1, 0.0]), height=-0.005)
    out, _ = stack.project(x, T)
    d = cyl.distance(out)
    np.testing.assert_allclose(d[:2], 2 * 0.0003 + T / 2, atol=1e-12)   # over the laid plies
    assert d[2] == pytest.approx(T / 2)                                # beside them
    np.testing.assert_allclose(stack.distance(out), T / 2, atol=1e-12)
    assert stack.plies == 2


def test_kernel_and_numpy_signed_distance_agree():
    cyl = cylinder((0, 0, 2.0), (0.6, 0.8, 0), 2.0, True, (-1.5 * 2.0, 1.5 * 2.0), (-5, 5))
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, (200, 3)) + [0, 0, 0.2]
    out, n = cyl.project(x, T)
    hit = n.any(axis=1)
    assert hit.any() and (~hit).any()
    np.testing.assert_allclose(cyl.distance(out[hit]), T / 2, atol=1e-12)
    d = cyl.distance(x[~hit])
    s = cyl.surface.st(x[~hit])[:, 0]
    outside_arc = np.abs(s) > 1.5 * 2.0
    assert np.all((d >= T / 2) | (d <= -cyl.depth_m) | outside_arc)
    np.testing.assert_array_equal(out[~hit], x[~hit])


def test_bounding_boxes_hold_every_point_a_collider_acts_on():
    R = 2.2
    cyl = cylinder((0, 0, R), (1, 0, 0), R, True, (-0.5 * R, 0.5 * R), (-1.0, 1.0))
    stack = LaidStack(cyl, 0.0003)
    table = PlaneBox((1.0, 0.0), (2.0, 1.0), 0.8)
    rng = np.random.default_rng(5)
    for col in (cyl, stack, table):
        base = cyl if col is stack else col
        (s0, s1), (t0, t1) = base.s_range_m, base.t_range_m
        pts = base.surface.points(st(rng.uniform(s0, s1, 500), rng.uniform(t0, t1, 500)),
                                  height=rng.uniform(-0.019, 0.0005, 500))
        out, n = col.project(pts, T)
        assert n.any(axis=1).all()
        lo, hi = col.aabb()
        assert np.all(pts >= lo) and np.all(pts <= hi)
