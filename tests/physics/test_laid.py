"""The laid-ply figures against cases whose answer is known: a rigid move, a fold, a slide, a fall."""

import numpy as np
import pytest
from scipy.spatial import Delaunay

from pipeline.geometry.pose import rotation_z
from pipeline.geometry.surface import Surface
from pipeline.physics import laid

PLANE = Surface.plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])


def _sheet(n=9, size_mm=800.0):
    u, v = np.meshgrid(np.linspace(0, size_mm, n), np.linspace(0, size_mm / 2, n // 2 + 1))
    uv = np.column_stack([u.ravel(), v.ravel()])
    return uv, Delaunay(uv).simplices


def _on_plane(uv_mm):
    return np.column_stack([uv_mm / 1000.0, np.zeros(len(uv_mm))])


def test_nodes_follow_the_cloth_and_a_rigid_turn_is_the_fibre_deviation():
    uv, tris = _sheet()
    goal = _on_plane(uv)
    turned = goal @ rotation_z(5.0).T + [0.01, 0.02, 0.0]
    nodes = np.array([[100.0, 50.0], [733.0, 391.0]])
    expected = _on_plane(nodes) @ rotation_z(5.0).T + [0.01, 0.02, 0.0]
    np.testing.assert_allclose(laid.nodes_at(uv, tris, turned, nodes), expected, atol=1e-12)
    for direction in (0.0, 45.0, 90.0):          # a rotation shows whatever the fibre direction
        mean, worst = laid.fibre_deviation_deg(uv, tris, goal, turned, direction, PLANE)
        assert mean == pytest.approx(5.0, abs=1e-6) and worst == pytest.approx(5.0, abs=1e-6)
    assert laid.folds(uv, tris, goal, turned) == 0


def test_a_flap_turned_over_is_a_fold():
    uv, tris = _sheet()
    goal = _on_plane(uv)
    folded = goal.copy()
    flap = uv[:, 0] > 500.0                                           # fold the end back over x = 0.5 m
    folded[flap, 0] = 1.0 - folded[flap, 0]
    folded[flap, 2] = 0.002
    count = laid.folds(uv, tris, goal, folded)
    in_flap = flap[tris].all(axis=1).sum()
    assert in_flap <= count <= in_flap + 2 * 4                       # the flap, and at most the hinge's column


def test_slide_is_the_movement_along_the_form_not_the_fall_onto_it():
    uv, _ = _sheet()
    released = _on_plane(uv) + [0.0, 0.0, 0.05]
    assert laid.slide_mm(released, released + [0.03, 0.0, -0.05], PLANE) == pytest.approx(30.0)
    assert laid.slide_mm(released, released + [0.0, 0.0, -0.05], PLANE) == pytest.approx(0.0)


def test_a_ply_on_the_floor_has_left_the_form():
    uv, _ = _sheet()
    on_form = _on_plane(uv)
    assert not laid.left_form(on_form + [0, 0, 0.0005], PLANE, lost_mm=100.0)
    assert laid.left_form(on_form - [0, 0, 0.85], PLANE, lost_mm=100.0)


def test_the_largest_wrinkle_is_the_highest_rise_off_the_form():
    goal = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]])
    flat = goal + [0.0, 0.0, 0.0003]                       # on a ply 0.3 mm thick: it rises by that
    assert laid.wrinkle_mm(flat, goal, PLANE) == pytest.approx(0.3)
    bulged = flat.copy()
    bulged[1, 2] = 0.031                                   # a bulge 31 mm off the form in the middle
    assert laid.wrinkle_mm(bulged, goal, PLANE) == pytest.approx(31.0)
    assert laid.wrinkle_mm(goal - [0.0, 0.0, 0.002], goal, PLANE) == 0.0


def test_the_laminate_under_a_ply_is_the_thickness_of_the_earlier_plies_that_cover_each_node():
    import shapely
    nodes = np.array([[50.0, 50.0], [150.0, 50.0], [250.0, 50.0]])
    below = [(shapely.box(0, 0, 200, 100), 0.3), (shapely.box(100, 0, 300, 100), 0.6), (shapely.box(0, 500, 9, 600), 1.0)]
    np.testing.assert_allclose(laid.stack_below_mm(nodes, below), [0.3, 0.9, 0.6])
    np.testing.assert_allclose(laid.stack_below_mm(nodes, []), [0.0, 0.0, 0.0])
