"""The one pose helper and the one developable surface type, against analytic cases."""

import numpy as np
import pytest

from pipeline.geometry.mapping import locate, map_flat_to_form
from pipeline.geometry.pose import apply, backed_off, pose, pose_m_from_mm, rotation_z, rpy_matrix, unit
from pipeline.geometry.surface import Surface


def test_pose_builds_applies_and_converts_units():
    X_AB = pose([1000.0, 0.0, 0.0], rotation_z(90.0))
    np.testing.assert_allclose(apply(X_AB, [[1.0, 0.0, 0.0]]), [[1000.0, 1.0, 0.0]], atol=1e-12)
    X_m = pose_m_from_mm([1000.0, 20.0, 3.0], np.eye(3))
    np.testing.assert_allclose(X_m[:3, 3], [1.0, 0.02, 0.003])
    np.testing.assert_allclose(backed_off(pose([0, 0, 1.0]), 0.25)[:3, 3], [0, 0, 0.75])  # back along −z
    np.testing.assert_allclose(rpy_matrix([0, 0, 90]), rotation_z(90), atol=1e-12)
    with pytest.raises(ValueError, match="no length"):
        unit([0.0, 0.0, 0.0])


@pytest.mark.parametrize("concave", [True, False])
@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0.6, 0.0, 0.8], [0.3, -0.5, 0.81]])
def test_cylinder_coordinates_round_trip_for_any_axis(concave, axis):
    surface = Surface.cylinder([100.0, -50.0, 2000.0], axis, 1500.0, concave, reference=[0.0, 0.0, -1.0])
    st = np.array([[0.0, 0.0], [300.0, 120.0], [-900.0, -400.0]])
    for height in (0.0, 5.0):
        points = surface.points(st, height)
        np.testing.assert_allclose(surface.st(points), st, atol=1e-9)
        np.testing.assert_allclose(surface.heights(points), height, atol=1e-9)
    # normals point to the plies' side: a point a little along the normal is higher above the surface
    points = surface.points(st)
    assert (surface.heights(points + 1.0 * surface.normals(points)) > 0.99).all()
    # the unroll is an isometry along the arc
    arc = surface.points(np.column_stack([np.linspace(0, 1000, 201), np.zeros(201)]))
    assert np.linalg.norm(np.diff(arc, axis=0), axis=1).sum() == pytest.approx(1000.0, rel=1e-5)


def test_plane_and_change_of_frame():
    plane = Surface.plane([0.0, 0.0, 10.0], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(plane.points([[3.0, 4.0]], 2.0), [[3.0, 4.0, 12.0]])
    X_CP = pose([500.0, 0.0, 0.0], rotation_z(30.0))
    moved = plane.transformed(X_CP)
    p_P = plane.points([[3.0, 4.0]], 2.0)
    np.testing.assert_allclose(moved.points([[3.0, 4.0]], 2.0), apply(X_CP, p_P), atol=1e-9)
    np.testing.assert_allclose(plane.scaled(0.001).points([[0.003, 0.004]]) * 1000.0, plane.points([[3.0, 4.0]]))


def test_slope_of_a_trough_wall():
    trough = Surface.cylinder([0.0, 0.0, 1000.0], [1.0, 0.0, 0.0], 1000.0, True, reference=[0.0, 0.0, -1.0])
    s = 1000.0 * np.radians([0.0, 20.0, -35.0])
    np.testing.assert_allclose(trough.slope_deg(np.column_stack([s, np.zeros(3)])), [0.0, 20.0, 35.0], atol=1e-9)


def test_locate_on_exporter_slivers_picks_a_real_triangle():
    # a unit square split in two, plus a sliver along its bottom edge made of a nearly collinear node
    nodes = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 1e-12]], dtype=float) * 100
    triangles = np.array([[0, 4, 2], [4, 1, 2], [0, 2, 3], [0, 1, 4]])   # the last one is the sliver, turned over
    points = np.array([[50.0, 0.0], [20.0, 60.0], [99.0, 1.0], [50.0, -3.0]])
    chosen, weights = locate(nodes, triangles, points)
    assert 3 not in chosen[:3]                                       # never the sliver while a real one holds it
    np.testing.assert_allclose(weights.sum(axis=1), 1.0)
    assert np.isfinite(weights).all()
    form = np.column_stack([nodes, np.zeros(len(nodes))])
    np.testing.assert_allclose(map_flat_to_form(nodes, form, triangles, points)[:, :2], points, atol=1e-6)
    _, clamped = locate(nodes, triangles, points, clamp_outside=True)
    assert (clamped >= 0).all()
