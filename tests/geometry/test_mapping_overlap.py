"""The flat→form map and overlaps on the tool."""

import numpy as np
import pytest
from factories.shapes import make_samples, on_cylinder, rotation

from pipeline.geometry.mapping import map_flat_to_form
from pipeline.geometry.overlap import overlap_areas


def _cylinder_ply(radius=2200.0):
    design, triangles, _ = make_samples.mesh_polygon(make_samples.l_shape(800, 600, 400, 300), 40.0)
    flat = design @ rotation(57).T + [1234, -321]   # an arbitrary flat frame
    return design, flat, on_cylinder(design, radius), triangles


def test_nodes_map_to_their_nodes():
    _, flat, form, triangles = _cylinder_ply()
    np.testing.assert_allclose(map_flat_to_form(flat, form, triangles, flat), form, atol=1e-9)


def test_interior_points_follow_the_analytic_flattening():
    design, flat, form, triangles = _cylinder_ply()
    rng = np.random.default_rng(3)
    pts_design = rng.uniform([-300, -400], [300, 400], size=(2000, 2))
    shape = make_samples.l_shape(800, 600, 400, 300)
    import shapely
    inside = shapely.contains_xy(shape, pts_design[:, 0], pts_design[:, 1])
    pts_design = pts_design[inside]
    pts_flat = pts_design @ rotation(57).T + [1234, -321]
    mapped = map_flat_to_form(flat, form, triangles, pts_flat)
    exact = on_cylinder(pts_design, 2200.0)
    # linear interpolation inside 40 mm triangles on R 2200: chord sag ≤ h²/(8R) ≈ 0.1 mm
    assert np.abs(mapped - exact).max() < 0.15


def test_points_just_outside_use_the_nearest_triangle():
    design, flat, form, triangles = _cylinder_ply()
    outside_design = np.array([[-305.0, 0.0], [0.0, -404.0]])   # 5 and 4 mm beyond the edges
    mapped = map_flat_to_form(flat, form, triangles, outside_design @ rotation(57).T + [1234, -321])
    np.testing.assert_allclose(mapped, on_cylinder(outside_design, 2200.0), atol=0.2)


def _square(x0, y0, size=100.0):
    return np.array([[x0, y0], [x0 + size, y0], [x0 + size, y0 + size], [x0, y0 + size]])


def test_edge_touching_plies_do_not_overlap_and_overlapping_ones_do():
    result = overlap_areas([_square(0, 0), _square(100, 0), _square(50, 50), _square(99.5, 0)])
    assert not result.overlap[0, 1]                                 # touch along an edge
    assert result.overlap[0, 2] and result.area_mm2[0, 2] == pytest.approx(2500)
    assert not result.overlap[0, 3]                                 # 0.5 % of the smaller ply: below 1 %
    assert result.area_mm2[0, 3] == pytest.approx(50)
    assert (result.overlap == result.overlap.T).all() and not result.overlap.diagonal().any()


def test_spatial_index_prunes_far_pairs():
    contours = [_square(150.0 * i, 150.0 * j) for i in range(10) for j in range(10)]
    result = overlap_areas(contours)
    assert result.pairs_tested == 0 and not result.overlap.any()
    shifted = contours + [_square(40.0, 40.0)]
    assert overlap_areas(shifted).pairs_tested == 1


def _brute_force(contours):
    import shapely

    polygons = [shapely.Polygon(c) for c in contours]
    n = len(polygons)
    area = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i != j:
                area[i, j] = polygons[i].intersection(polygons[j]).area
    return area


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 800), st.floats(0, 800), st.floats(20, 300), st.floats(0, 90)),
                min_size=1, max_size=25))
def test_prefilter_loses_no_overlap(boxes):
    contours = [np.array([[-w / 2, -w / 3], [w / 2, -w / 3], [w / 2, w / 3], [-w / 2, w / 3]]) @ rotation(a).T + [x, y]
                for x, y, w, a in boxes]
    result = overlap_areas(contours)
    np.testing.assert_allclose(result.area_mm2, _brute_force(contours), atol=1e-6)
    assert result.pairs_tested <= len(boxes) * (len(boxes) - 1) // 2
