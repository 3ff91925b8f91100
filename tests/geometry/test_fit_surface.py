"""Curvature classes and tool-surface fits against analytic surfaces; the developable unroll."""

import math

import numpy as np
import pytest
from factories.shapes import make_samples, on_cylinder

from pipeline.artifacts import ToolSurface
from pipeline.geometry.fit import classify_curvature, fit_cylinder
from pipeline.geometry.measure import polyline_length_mm, top_normals
from pipeline.geometry.surface import fit_tool_surface, unroll


def _strip(long=1200, short=250, spacing=50.0):
    return make_samples.mesh_polygon(make_samples.rectangle(long, short), spacing)


def test_cylinder_strip_radius_and_axis():
    nodes, triangles, _ = _strip()
    form = on_cylinder(nodes, 2200.0)
    fit = classify_curvature(form, math.hypot(1200, 250))
    assert fit.kind == "single"
    assert fit.cylinder.radius == pytest.approx(2200.0, rel=1e-6)
    np.testing.assert_allclose(fit.cylinder.axis, [1, 0, 0], atol=1e-6)
    # the axis passes through the part-frame X axis
    assert np.linalg.norm(fit.cylinder.axis_point[1:]) < 1e-3


def test_tilted_cylinder_axis_found():
    nodes, _, _ = _strip(900, 600)
    form = on_cylinder(nodes, 1500.0)
    angle = math.radians(30)
    rot = np.array([[math.cos(angle), 0, math.sin(angle)], [0, 1, 0], [-math.sin(angle), 0, math.cos(angle)]])
    fit = fit_cylinder(form @ rot.T + [100, 200, 300])
    assert fit.radius == pytest.approx(1500.0, rel=1e-6)
    assert abs(fit.axis @ rot[:, 0]) == pytest.approx(1.0, abs=1e-8)


def test_flat_ply_is_flat_and_sphere_cap_is_double():
    nodes, _, _ = _strip(1000, 800)
    plane = np.column_stack([nodes, 0.1 * nodes[:, 0] + 5])
    assert classify_curvature(plane, math.hypot(1000, 800)).kind == "flat"
    radius = 2200.0
    z = -np.sqrt(radius ** 2 - (nodes ** 2).sum(axis=1))
    assert classify_curvature(np.column_stack([nodes, z]), math.hypot(1000, 800)).kind == "double"


def test_gently_curved_strip_below_tolerance_is_flat():
    nodes, _, _ = _strip(1200, 40)   # 40 mm wide on R 2200: sag 0.09 mm
    assert classify_curvature(on_cylinder(nodes, 2200.0), math.hypot(1200, 40)).kind == "flat"


def test_tool_surface_concave_and_convex():
    nodes, triangles, _ = _strip(1500, 1200)
    form = on_cylinder(nodes, 2200.0)
    corners = form[triangles].reshape(-1, 3)
    up = np.repeat(top_normals(nodes, form, triangles), 3, axis=0)
    inside = fit_tool_surface(corners, up)
    assert inside.kind == "cylinder" and inside.concave is True
    assert inside.radius_mm == pytest.approx(2200.0, rel=1e-6)
    outside = fit_tool_surface(corners, -up)
    assert outside.concave is False


def test_plane_tool_normal_points_to_the_plies():
    nodes, triangles, _ = _strip(800, 600)
    form = np.column_stack([nodes[:, 1], -nodes[:, 0], np.full(len(nodes), 40.0)])
    up = np.repeat(top_normals(nodes, form, triangles), 3, axis=0)
    fit = fit_tool_surface(form[triangles].reshape(-1, 3), up)
    assert fit.kind == "plane"
    np.testing.assert_allclose(fit.normal, [0, 0, 1], atol=1e-9)


def _tool(fit):
    return ToolSurface(kind=fit.kind, point=fit.point.tolist(),
                       normal=None if fit.normal is None else fit.normal.tolist(),
                       axis=None if fit.axis is None else fit.axis.tolist(), radius_mm=fit.radius_mm,
                       concave=fit.concave, bounds_min=fit.bounds_min.tolist(), bounds_max=fit.bounds_max.tolist())


def test_unroll_is_an_isometry_of_the_cylinder():
    nodes, triangles, b = _strip(1800, 1500, 60.0)
    form = on_cylinder(nodes + [300, 0], 2200.0)
    up = np.repeat(top_normals(nodes, form, triangles), 3, axis=0)
    tool = _tool(fit_tool_surface(form[triangles].reshape(-1, 3), up))
    flat = unroll(form, tool)
    # pairwise distances of the unrolled nodes equal those of the developable design
    pick = np.random.default_rng(1).choice(len(nodes), 60, replace=False)
    d_design = np.linalg.norm(nodes[pick, None] - nodes[None, pick], axis=-1)
    d_unrolled = np.linalg.norm(flat[pick, None] - flat[None, pick], axis=-1)
    np.testing.assert_allclose(d_unrolled, d_design, atol=1e-3)
    assert polyline_length_mm(flat[:b]) == pytest.approx(2 * (1800 + 1500), rel=1e-6)
