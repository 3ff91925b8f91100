"""Mold placement: X_CP of the auto rule, the mold description (a Surface in the cell), its solid."""

import numpy as np
import pytest
import trimesh

from pipeline.artifacts import MoldInfo, Pose
from pipeline.cell.model import MoldSpec, PoseSpec
from pipeline.cell.mold import Mold, part_pose_mm, place_mold
from pipeline.geometry.pose import apply, rpy_matrix
from pipeline.geometry.surface import Surface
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
        assert mold.surface_C.axis is not None and abs(mold.surface_C.axis[0]) > 0.999
        assert mold.surface_C.origin[2] > centre[2] + RADIUS * 0.9


def test_mold_surface_holds_every_ply_node_and_reaches_past_them_by_the_margin():
    plies = make_plies([rectangle(1400, 2000)])
    mold = place_mold(plies, SPEC)
    nodes = cell_nodes(plies, mold)
    offset = nodes - mold.surface_C.origin
    radial = offset - np.outer(offset @ mold.surface_C.axis, mold.surface_C.axis)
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


def part_pose(mold):
    return Pose(position=mold.X_CP[:3, 3].tolist(), rotation=mold.X_CP[:3, :3].tolist())


@pytest.mark.parametrize("tool", ["cylinder", "plane"])
def test_info_round_trips_through_the_artifact_model(tool):
    plies = make_plies([rectangle(1200, 2000)], tool=tool)
    mold = place_mold(plies, SPEC)
    again = Mold.from_info(MoldInfo(**mold.info()), part_pose(mold))
    st = np.array([[0.0, 1000.0], [300.0, 500.0]])
    assert np.allclose(again.surface_points(st), mold.surface_points(st))
    assert np.allclose(again.X_CP, mold.X_CP)
    assert again.info() == mold.info()
    assert (again.s_range, again.t_range, again.thickness_mm) == (mold.s_range, mold.t_range, mold.thickness_mm)


def test_a_mold_info_without_a_part_pose_puts_the_part_at_the_cell_origin():
    mold = place_mold(make_plies([rectangle(600, 900)]), SPEC)
    again = Mold.from_info(MoldInfo(**mold.info()), None)
    assert np.array_equal(again.X_CP, np.eye(4))
    assert np.allclose(again.surface_C.origin, mold.surface_C.origin)  # the surface is stored in the cell frame


def test_part_pose_mm_is_the_recorded_pose():
    rotation = rpy_matrix([0.0, 0.0, 90.0])
    X_CP = part_pose_mm(Pose(position=[4000.0, 100.0, 3100.0], rotation=rotation.tolist()))
    assert np.allclose(X_CP[:3, :3], rotation) and np.allclose(X_CP[:3, 3], [4000.0, 100.0, 3100.0])
    assert np.array_equal(X_CP[3], [0.0, 0.0, 0.0, 1.0])


@pytest.mark.parametrize("tool", ["cylinder", "plane"])
def test_the_mold_surface_is_the_tool_surface_moved_into_the_cell(tool):
    plies = make_plies([rectangle(1400, 2000)], tool=tool)
    mold = place_mold(plies, SPEC)
    surface_P = Surface.from_tool(plies.tool_surface)
    s0, s1 = mold.s_range
    t0, t1 = mold.t_range
    st = np.column_stack([np.linspace(s0, s1, 7), np.linspace(t1, t0, 7)])
    # the same developable coordinates give the same material point, in the cell and in the part
    points_C = mold.surface_points(st)
    assert np.allclose(points_C, apply(mold.X_CP, surface_P.points(st)), atol=1e-9)
    assert np.allclose(mold.surface_C.st(points_C), st, atol=1e-9)
    # normals: unit, toward the plies, those of the part's surface turned by R_CP
    normals_C = mold.normals(points_C)
    assert np.allclose(np.linalg.norm(normals_C, axis=1), 1.0)
    assert np.allclose(normals_C, surface_P.normals_at(st) @ mold.X_CP[:3, :3].T, atol=1e-12)
    assert np.allclose(mold.surface_C.heights(points_C + 5.0 * normals_C), 5.0)
    # every ply node lies on the surface (height 0)
    assert np.allclose(mold.surface_C.heights(cell_nodes(plies, mold)), 0.0, atol=1e-6)
    # the placed surface keeps the part's kind and side
    assert mold.surface_C.kind == tool
    if tool == "cylinder":
        assert mold.surface_C.normal is None and mold.surface_C.radius == RADIUS and mold.surface_C.concave is True
        assert np.array_equal(mold.surface_C.axis, mold.surface_C.second)
    else:
        assert mold.surface_C.axis is None and mold.surface_C.radius is None
        assert np.allclose(mold.surface_C.normal, normals_C[0])


def test_the_solid_reaches_the_thickness_behind_the_surface():
    mold = place_mold(make_plies([rectangle(1400, 2000)]), SPEC)
    vertices, _ = mold.solid_mesh(max_edge_mm=80)
    heights = mold.surface_C.heights(vertices)
    top, bottom = heights[: len(heights) // 2], heights[len(heights) // 2:]
    assert np.allclose(top, 0.0, atol=1e-9) and np.allclose(bottom, -SPEC.thickness_mm, atol=1e-9)


def test_a_plane_mold_runs_along_the_tracks_however_its_plies_lie_in_the_part():
    """Plies along a diagonal of the part's plane: the auto placement turns them along cell x, and
    the mold's box (plies + margin) is then as narrow across the tracks as the plies are, not the
    part frame's axis-aligned box turned with them."""
    from shapely.affinity import rotate

    strip = rotate(rectangle(400, 2400, centre=(0.0, 0.0)), 40.0, origin=(0, 0))
    plies = make_plies([strip], tool="plane")
    mold = place_mold(plies, SPEC)
    assert np.allclose(mold.surface_C.first, [1.0, 0.0, 0.0], atol=1e-9)
    vertices, _ = mold.solid_mesh()
    across = np.ptp(vertices[:, 1])
    assert across == pytest.approx(400 + 2 * 300, abs=1.0)
    st = mold.surface_C.st(cell_nodes(plies, mold))
    assert (st[:, 0] >= mold.s_range[0]).all() and (st[:, 0] <= mold.s_range[1]).all()
    assert (st[:, 1] >= mold.t_range[0]).all() and (st[:, 1] <= mold.t_range[1]).all()
