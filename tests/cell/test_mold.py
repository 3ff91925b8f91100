"""Mold placement: X_CP of the auto rule, the mold description, its solid."""

import numpy as np
import pytest
import trimesh

from pipeline.cell.model import MoldSpec, PoseSpec
from pipeline.cell.mold import place_mold
from factories.cells import RADIUS, make_plies, rectangle

SPEC = MoldSpec(center=(5200.0, 0.0, 1000.0), margin_mm=300.0, thickness_mm=40.0)


def cell_nodes(plies, mold):
    nodes = np.vstack([np.asarray(p.mesh.nodes_3d) for p in plies.plies])
    return nodes @ mold.X_CP[:3, :3].T + mold.X_CP[:3, 3]


@pytest.mark.parametrize("tool", ["cylinder", "plane"])
def test_auto_placement_puts_axis_along_x_normal_up_centre_on_spot(tool):
    plies = make_plies([rectangle(1200, 2000), rectangle(400, 900, centre=(-300, 700))], tool=tool)
    mold = place_mold(plies, SPEC)
    R = mold.X_CP[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(R), 1.0)
    nodes = cell_nodes(plies, mold)
    centre = 0.5 * (nodes.min(axis=0) + nodes.max(axis=0))
    assert np.allclose(centre, SPEC.center, atol=1e-6)
    # the long extent (here the cylinder axis, part x) runs along cell x
    assert np.allclose(np.abs(R @ [1.0, 0.0, 0.0]), [1.0, 0.0, 0.0], atol=1e-6)
    # normal at the plies' centre points up; for the concave cylinder, the axis lies above
    top = mold.normals(centre[None, :])[0]
    assert top[2] > 0.999
    if tool == "cylinder":
        assert mold.axis_C is not None and abs(mold.axis_C[0]) > 0.999
        assert mold.point_C[2] > centre[2] + RADIUS * 0.9


def test_mold_surface_holds_every_ply_node_and_reaches_past_them_by_the_margin():
    plies = make_plies([rectangle(1400, 2000)])
    mold = place_mold(plies, SPEC)
    nodes = cell_nodes(plies, mold)
    offset = nodes - mold.point_C
    radial = offset - np.outer(offset @ mold.axis_C, mold.axis_C)
    assert np.allclose(np.linalg.norm(radial, axis=1), RADIUS, atol=1e-6)
    assert mold.s_range[1] - mold.s_range[0] == pytest.approx(1400 + 2 * 300, abs=1e-6)
    assert mold.t_range[1] - mold.t_range[0] == pytest.approx(2000 + 2 * 300, abs=1e-6)


@pytest.mark.parametrize("tool", ["cylinder", "plane"])
def test_solid_mesh_is_closed_outward_and_has_the_thickness(tool):
    plies = make_plies([rectangle(1400, 2000)], tool=tool)
    mold = place_mold(plies, SPEC)
    vertices, faces = mold.solid_mesh(max_edge_mm=80)
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    assert mesh.is_watertight
    assert mesh.volume > 0
    expected = (1400 + 600) * (2000 + 600) * 40.0
    assert mesh.volume == pytest.approx(expected, rel=0.03)


def test_explicit_placement_is_used_as_given():
    plies = make_plies([rectangle(600, 900)])
    spec = MoldSpec(placement=PoseSpec(position=(4000.0, 100.0, 2200.0 + 900.0), rpy_deg=(0.0, 0.0, 90.0)), center=(0, 0, 0))
    mold = place_mold(plies, spec)
    assert np.allclose(mold.X_CP[:3, 3], [4000.0, 100.0, 3100.0])
    assert np.allclose(mold.X_CP[:3, :3] @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)


def test_info_round_trips_through_the_artifact_model():
    from pipeline.artifacts import MoldInfo
    from pipeline.cell.mold import Mold

    plies = make_plies([rectangle(1200, 2000)])
    mold = place_mold(plies, SPEC)
    again = Mold.from_info(MoldInfo(**mold.info()), mold.X_CP)
    st = np.array([[0.0, 1000.0], [300.0, 500.0]])
    assert np.allclose(again.surface_points(st), mold.surface_points(st))
