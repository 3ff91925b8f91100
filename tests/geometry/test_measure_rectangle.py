"""Areas, perimeters and the exact minimum rectangle against analytic shapes."""

import math

import numpy as np
import pytest
from factories.shapes import make_samples, on_cylinder, rotation
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from pipeline.geometry.measure import (
    area_attribute_m2, longest_edges, mesh_area_mm2, polyline_length_mm, signed_areas_2d, top_normals,
    triangle_areas, upward,
)
from pipeline.geometry.rectangle import min_area_rectangle


def test_l_shape_area_and_perimeter():
    shape = make_samples.l_shape(1500, 1300, 600, 550)
    nodes, triangles, b = make_samples.mesh_polygon(shape, 55.0)
    expected = 1500 * 1300 - 600 * 550
    flat3 = np.column_stack([nodes, np.zeros(len(nodes))])
    assert mesh_area_mm2(flat3, triangles) == pytest.approx(expected, rel=1e-9)
    assert polyline_length_mm(nodes[:b]) == pytest.approx(2 * (1500 + 1300), rel=1e-9)
    # on a cylinder the developable shape keeps its area (chords lose a little)
    assert mesh_area_mm2(on_cylinder(nodes, 2200.0), triangles) == pytest.approx(expected, rel=1e-4)


def test_trapezoid_min_rectangle():
    shape = make_samples.trapezoid(1000, 500, 300)
    rect = min_area_rectangle(np.asarray(shape.exterior.coords)[:-1] @ rotation(33).T + [400, -70])
    np.testing.assert_allclose(rect.size, [1000, 500], atol=1e-6)
    assert rect.angle_deg == pytest.approx(90 + 33, abs=1e-6)


def test_rotated_rectangle_min_rect_center_and_corners():
    corners = np.array([[-600, -150], [600, -150], [600, 150], [-600, 150]]) @ rotation(-20).T + [10, 20]
    rect = min_area_rectangle(corners)
    np.testing.assert_allclose(rect.size, [1200, 300], atol=1e-6)
    np.testing.assert_allclose(rect.center, [10, 20], atol=1e-6)
    assert rect.angle_deg == pytest.approx(160, abs=1e-6)
    assert ConvexHull(rect.corners).volume == pytest.approx(1200 * 300, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-1000, 1000), st.floats(-1000, 1000)), min_size=4, max_size=30, unique=True))
def test_min_rectangle_is_minimal_and_encloses(points):
    points = np.asarray(points)
    try:
        hull = ConvexHull(points)
    except Exception:
        return  # degenerate (collinear) sets have no area to enclose
    if hull.volume < 1.0:
        return
    rect = min_area_rectangle(points)
    area = rect.size[0] * rect.size[1]
    # encloses every point
    axis = np.array([math.cos(math.radians(rect.angle_deg)), math.sin(math.radians(rect.angle_deg))])
    u = (points - rect.center) @ axis
    v = (points - rect.center) @ np.array([-axis[1], axis[0]])
    assert np.all(np.abs(u) <= rect.size[0] / 2 + 1e-6) and np.all(np.abs(v) <= rect.size[1] / 2 + 1e-6)
    # no orientation on a fine sweep does better
    for angle in np.linspace(0, math.pi / 2, 721):
        c, s = math.cos(angle), math.sin(angle)
        pu, pv = points @ [c, s], points @ [-s, c]
        assert area <= np.ptp(pu) * np.ptp(pv) + 1e-6 * max(area, 1.0)
    assert rect.size[0] >= rect.size[1]


def test_top_normals_follow_the_flat_winding():
    nodes, triangles, _ = make_samples.mesh_polygon(make_samples.rectangle(400, 300), 50.0)
    form = on_cylinder(nodes, 2000.0)   # CCW (s, x) is seen from the axis side
    up = top_normals(nodes, form, triangles)
    assert np.all(up[:, 2] > 0.9)
    mirrored = nodes * [-1, 1]          # a mirrored flat pattern is the ply seen from below
    assert np.all(top_normals(mirrored, form, triangles)[:, 2] < -0.9)
    assert np.all(signed_areas_2d(nodes, triangles) > 0)


@pytest.mark.parametrize("written,expected", [(1.01885, 1.01885), (1018850.0, 1.01885), (458512.2, 0.4585122)])
def test_area_attribute_unit_is_guessed_from_the_geometry(written, expected):
    assert area_attribute_m2(written, expected * 1.01) == pytest.approx(expected)


def test_upward_is_toward_plus_z_then_plus_y_then_plus_x():
    np.testing.assert_allclose(upward([0.1, 0.2, -0.9]), -np.array([0.1, 0.2, -0.9]) / np.linalg.norm([0.1, 0.2, -0.9]))
    np.testing.assert_allclose(upward([0.6, -0.8, 0.0]), [-0.6, 0.8, 0.0])     # a wall: +Y
    np.testing.assert_allclose(upward([-1.0, 0.0, 1e-4]), [1.0, 0.0, -1e-4])   # nearly contains Z: +X


def test_triangle_areas_and_edges_in_2d_and_3d():
    flat = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])
    triangles = np.array([[0, 1, 2], [0, 2, 1]])
    np.testing.assert_allclose(triangle_areas(flat, triangles), [6.0, 6.0])
    np.testing.assert_allclose(triangle_areas(np.column_stack([flat, [0, 0, 7]]), triangles[:1]),
                               [0.5 * np.linalg.norm(np.cross([4, 0, 0], [0, 3, 7]))])
    np.testing.assert_allclose(longest_edges(flat, triangles), [5.0, 5.0])
