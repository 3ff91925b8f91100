"""Mesh repair: slivers of rounded, densified edges and duplicate nodes go; folds and real triangles stay."""

import numpy as np
import pytest

from pipeline.geometry.measure import signed_areas_2d, triangle_areas
from pipeline.geometry.repair import repair_mesh, rounding_step, sliver_mask


def densified_strip(extra=3, noise=0.006, decimals=2, seed=1, scale=1.0):
    """A 4 × 1 strip of 8 unit-ish squares (40 mm cells), its bottom edge densified with ``extra``
    nearly collinear points per cell, fanned into slivers; coordinates rounded to ``decimals``.
    Returns nodes_2d, nodes_3d (the strip on the plane z = 5), triangles and the sliver count."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 160, 5)
    nodes = [(x, 0.0) for x in s] + [(x, 40.0) for x in s]                 # 0..4 bottom, 5..9 top
    triangles = []
    for c in range(4):
        a, b, cc, d = c, c + 1, c + 6, c + 5
        triangles += [[a, b, cc], [a, cc, d]]
        chain = [a]
        for k in range(1, extra + 1):
            nodes.append((s[c] + 40.0 * k / (extra + 1), rng.uniform(-noise, noise)))
            chain.append(len(nodes) - 1)
        triangles += [[p, q, b] for p, q in zip(chain[:-1], chain[1:])]    # a fan of slivers from b
    flat = np.round(np.asarray(nodes) * scale, decimals)
    form = np.round(np.column_stack([flat, np.full(len(flat), 5.0 * scale)]), decimals)
    return flat, form, np.asarray(triangles), 4 * extra


def test_rounding_step_is_read_from_the_digits():
    assert rounding_step(np.array([1.25, -3.5, 120.0])) == pytest.approx(0.01)
    assert rounding_step(np.array([6000.1234, -2.0001])) == pytest.approx(1e-4)
    assert rounding_step(np.array([3.0, 12.0])) == 1.0
    assert rounding_step(np.random.default_rng(0).uniform(0, 1000, 50)) == 0.0   # written in full


def test_densified_rounded_edge_has_flipped_slivers_that_repair_drops():
    flat, form, triangles, slivers = densified_strip()
    signed = signed_areas_2d(flat, triangles)
    assert (signed < 0).any() and (signed[8:] > 0).any()      # the raw mesh "folds over" numerically
    fixed = repair_mesh(flat, form, triangles)
    assert fixed.slivers == slivers and fixed.unused_nodes == slivers and fixed.merged_nodes == 0
    assert len(fixed.triangles) == 8 and len(fixed.nodes_2d) == len(fixed.nodes_3d) == 10
    assert (signed_areas_2d(fixed.nodes_2d, fixed.triangles) > 0).all()
    np.testing.assert_allclose(fixed.nodes_2d, flat[:10])     # the nodes kept keep their order
    assert triangle_areas(fixed.nodes_3d, fixed.triangles).sum() == pytest.approx(160 * 40)
    assert fixed.summary() == "12 sliver triangles dropped, 12 unused nodes dropped"


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])
def test_tolerances_are_relative_to_the_mesh(scale):
    """The same mesh in metres, millimetres or micrometres (4 more decimals each way) repairs alike."""
    decimals = {1e-3: 5, 1.0: 2, 1e3: 0}[scale]
    flat, form, triangles, slivers = densified_strip(scale=scale, decimals=decimals, noise=0.004)
    fixed = repair_mesh(flat, form, triangles)
    assert fixed.slivers == slivers and len(fixed.triangles) == 8


def test_small_real_triangles_and_folds_are_no_slivers():
    flat = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [0.5, 0.5]], float) * 0.05   # a tiny but real part
    triangles = np.array([[0, 1, 4], [1, 3, 4], [3, 2, 4], [2, 0, 4]])
    assert not sliver_mask(flat, triangles).any()
    folded = flat.copy()
    folded[4] = [0.0813, 0.0217]                               # beyond the edge 1-3: a triangle turns over
    mask = sliver_mask(folded, triangles)
    assert not mask.any()
    assert (signed_areas_2d(folded, triangles) < 0).sum() == 1


def test_duplicate_nodes_merge_and_triangles_renumber():
    flat, form, triangles, _ = densified_strip(extra=0)
    assert len(triangles) == 8
    # node 6 written twice (as node 10, a hair off within the rounding); half its triangles use the copy
    flat2 = np.vstack([flat, flat[6] + [0.01, 0.0]])
    form2 = np.vstack([form, form[6]])
    tris = triangles.copy()
    uses = np.flatnonzero((tris == 6).any(axis=1))[::2]
    tris[uses] = np.where(tris[uses] == 6, 10, tris[uses])
    fixed = repair_mesh(flat2, form2, tris)
    assert fixed.merged_nodes == 1 and fixed.slivers == 0 and fixed.unused_nodes == 0
    np.testing.assert_array_equal(fixed.triangles, triangles)
    np.testing.assert_allclose(fixed.nodes_3d, form)
    assert fixed.summary() == "1 duplicate node merged"


def test_same_form_point_apart_on_the_table_is_a_seam_not_a_duplicate():
    flat, form, triangles, _ = densified_strip(extra=0)
    # node 10 at node 6's point of the form but elsewhere in the flat pattern, in a triangle of its own
    flat2 = np.vstack([flat, [[40.0, 70.0], [80.0, 70.0], [80.0, 100.0]]])
    form2 = np.vstack([form, form[6], [[80.0, 40.0, 10.0], [80.0, 80.0, 10.0]]])
    tris = np.vstack([triangles, [[10, 11, 12]]])
    fixed = repair_mesh(flat2, form2, tris)
    assert not fixed.changed and len(fixed.nodes_2d) == 13


def test_duplicate_and_degenerate_triangles_are_dropped():
    flat, form, triangles, _ = densified_strip(extra=0)
    tris = np.vstack([triangles, triangles[2][[0, 2, 1]], [[1, 1, 6]]])
    fixed = repair_mesh(flat, form, tris)
    assert fixed.duplicate_triangles == 1 and fixed.slivers == 1 and len(fixed.triangles) == 8
