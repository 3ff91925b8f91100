"""The PyBullet world: robots where pinocchio says, collisions found and named, video frames."""

from pathlib import Path

import numpy as np
import pytest

from pipeline.cell.model import load_cell
from pipeline.cell.mold import place_mold
from pipeline.cell.robot import RobotKinematics
from pipeline.physics import video as vid
from pipeline.physics.bullet import pybullet
from pipeline.physics.scene import Scene
from pipeline.physics.colliders import mold_collider
from pipeline.physics.simulator import _Collisions, mold_solid_m
from factories.sims import plies_artifact


@pytest.fixture(scope="module")
def world():
    cell = load_cell()
    mold = place_mold(plies_artifact({"T1": (1200.0, 800.0)}), cell.spec.mold)
    scene = Scene(cell, mold_solid_m(mold))
    yield cell, mold, scene
    scene.close()


def _home(cell, robot, axis_m=1.6):
    return RobotKinematics(cell, robot).home(axis_m)


def test_tcp_from_pybullet_matches_pinocchio(world):
    cell, _, scene = world
    rng = np.random.default_rng(1)
    for robot in ("rob1", "rob2"):
        kin = RobotKinematics(cell, robot)
        lim = kin.limits()
        for _ in range(5):
            q = rng.uniform(np.maximum(lim.lower, -2), np.minimum(lim.upper, 2))
            scene.set_q(robot, q)
            assert np.allclose(scene.tcp_pose(robot), kin.fk(q), atol=1e-6)


def test_home_is_free_and_an_injected_robot_robot_collision_is_found_with_link_names(world):
    cell, _, scene = world
    q1, q2 = _home(cell, "rob1"), _home(cell, "rob2")
    scene.set_q("rob1", q1)
    scene.set_q("rob2", q2)
    assert scene.collisions() == set()
    # both upper arms tilted towards the middle: the wrists meet above the table
    q1[2] = q2[2] = -1.0
    scene.set_q("rob1", q1)
    scene.set_q("rob2", q2)
    pairs = scene.collisions()
    assert pairs, "the wrists overlap but nothing was reported"
    assert all(a.split("/")[0] == "rob1" and b.split("/")[0] == "rob2" for a, b in pairs)
    assert ("rob1/gripper", "rob2/gripper") in pairs
    scene.set_q("rob1", _home(cell, "rob1"))
    scene.set_q("rob2", _home(cell, "rob2"))


def test_an_arm_driven_into_the_table_is_reported_but_the_gripper_on_it_is_not(world):
    cell, _, scene = world
    kin = RobotKinematics(cell, "rob1")
    q = kin.home(1.6)
    scene.set_q("rob2", _home(cell, "rob2", 6.5))
    q[2] = -0.6  # the upper arm leans far forward: the wrist goes into the table top
    scene.set_q("rob1", q)
    pairs = scene.collisions()
    assert pairs and all("table" in pair for pair in pairs)
    assert not any("rob1/gripper" in pair for pair in pairs)
    # the gripper resting on the table top (TCP on it) is the grip itself, not a collision
    X = kin.fk(kin.home(1.6))
    X[2, 3] = cell.spec.table.top_z / 1000.0 + 0.0003
    q_on, ok, _ = kin.ik(X, kin.home(1.6))
    assert ok
    scene.set_q("rob1", q_on)
    assert scene.collisions() == set()
    scene.set_q("rob1", kin.home(1.6))
    scene.set_q("rob2", _home(cell, "rob2"))


def test_robot_distance_is_the_gap_between_the_closest_links_and_none_beyond_the_cap(world):
    cell, _, scene = world
    q1, q2 = _home(cell, "rob1"), _home(cell, "rob2")
    scene.set_q("rob1", q1)
    scene.set_q("rob2", q2)
    distance_m, a, b = scene.robot_distance(1.0)
    assert 0.0 < distance_m < 1.0
    assert a.startswith("rob1/") and b.startswith("rob2/")
    # the upper arms tilted towards each other: closer, then into each other (the wrists meet)
    q1[2] = q2[2] = -1.3
    scene.set_q("rob1", q1)
    scene.set_q("rob2", q2)
    nearer = scene.robot_distance(1.0)[0]
    assert nearer < distance_m
    q1[2] = q2[2] = -1.0
    scene.set_q("rob1", q1)
    scene.set_q("rob2", q2)
    assert scene.robot_distance(1.0)[0] < 0.0
    # rob2 parked at the other end of its track: nothing within a cap of half a metre
    scene.set_q("rob1", _home(cell, "rob1", 0.0))
    scene.set_q("rob2", _home(cell, "rob2", 7.0))
    assert scene.robot_distance(0.5) is None
    scene.set_q("rob1", _home(cell, "rob1"))
    scene.set_q("rob2", _home(cell, "rob2"))


def test_links_near_points_are_found_by_their_shapes_not_only_their_boxes(world):
    cell, _, scene = world
    kin = RobotKinematics(cell, "rob1")
    q = kin.home(1.6)
    scene.set_q("rob2", _home(cell, "rob2", 6.5))
    scene.set_q("rob1", q)
    X_CT = kin.fk(q)
    under_bar = X_CT[:3, 3] + 0.005 * X_CT[:3, 2]           # 5 mm below the bar's underside (TCP z points out)
    assert scene.links_near(under_bar[None], 0.010) == {"rob1/gripper"}
    assert scene.links_near(under_bar[None], 0.003) == set()
    gripper = scene.robots["rob1"].gripper_links
    assert scene.links_near(under_bar[None], 0.010, {"rob1": gripper}) == set()   # the holder's own grip
    # the upper arm slanted: a corner of its bounding box lies far from the link itself
    q[2] = -0.8
    scene.set_q("rob1", q)
    robot = scene.robots["rob1"]
    upper_arm = next(j for j, name in robot.link_names.items() if name == "link_2")
    lo, hi = (np.asarray(c) for c in pybullet.getAABB(robot.body, upper_arm, physicsClientId=scene.client))
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    centre = 0.5 * (lo + hi)
    inset = centre + 0.98 * (corners - centre)               # inside the box, near its corners
    near = [scene.links_near(p[None], 0.010) for p in inset]
    assert any("rob1/link_2" not in found for found in near), "every corner of a slanted box touches the link"
    assert "rob1/link_2" in scene.links_near(centre[None], 0.010)
    scene.set_q("rob1", kin.home(1.6))
    scene.set_q("rob2", _home(cell, "rob2"))


def test_collision_episodes_are_reported_once_at_their_first_time():
    episodes = _Collisions()
    pair = {("rob1/link_4", "rob2/link_5")}
    episodes.update(1.0, pair)
    episodes.update(1.1, pair | {("rob1/link_5", "rob2/link_5")})
    episodes.update(1.2, set())
    episodes.update(1.4, pair)  # apart for 0.3 s only: the same episode
    episodes.update(2.0, {("mold", "rob1/link_2")})
    episodes.update(2.5, pair)  # apart for 1.1 s: a new one
    assert [(c.time, c.bodies) for c in episodes.found] == [
        (1.0, ["rob1/link_4", "rob2/link_5"]),
        (2.0, ["mold", "rob1/link_2"]),
        (2.5, ["rob1/link_4", "rob2/link_5"]),
    ]


def test_mold_collider_lies_on_the_mold_solid_top(world):
    _, mold, _ = world
    collider = mold_collider(mold)
    s, t = np.meshgrid(np.linspace(*collider.s_range_m, 5), np.linspace(*collider.t_range_m, 5))
    st_m = np.column_stack([s.ravel(), t.ravel()])
    points = collider.surface.points(st_m)
    # the same (s, t) on both: s across (arc length from first_C), t along the axis
    assert np.allclose(points * 1000.0, mold.surface_points(st_m * 1000.0), atol=1e-6)
    assert np.allclose(collider.distance(points), 0.0, atol=1e-9)
    np.testing.assert_allclose(np.array([collider.s_range_m, collider.t_range_m]) * 1000.0,
                               [mold.s_range, mold.t_range], atol=1e-9)


def test_frame_draws_a_cloth_in_front_of_the_mold_and_writes_decodable_h264(world, tmp_path: Path):
    cell, mold, scene = world
    cam = vid.camera(cell, "mold", mold.surface_C.origin / 1000.0 + [0, 0, -2.2])
    image, depth = scene.render(cam.view, cam.projection, vid.WIDTH, vid.HEIGHT, cam.near_m, cam.far_m)
    assert image.shape == (vid.HEIGHT, vid.WIDTH, 3) and np.isfinite(depth).any()
    surface = mold_collider(mold).surface
    t, s = np.meshgrid(np.linspace(-0.5, 0.5, 11), np.linspace(-0.4, 0.4, 9), indexing="ij")   # along, across
    x = surface.points(np.column_stack([s.ravel(), t.ravel()]), 0.00015)
    tris = []
    for i in range(10):
        for j in range(8):
            k = i * 9 + j
            tris += [(k, k + 9, k + 10), (k, k + 10, k + 1)]
    before = vid.compose(image, depth, vid.backdrop(cam))
    after = before.copy()
    vid.draw_cloth(after, depth, np.full(depth.shape, np.inf), cam, x, np.array(tris), vid.ply_rgba(0))
    changed = np.any(after != before, axis=2)
    assert changed.sum() > 500  # a 1 m × 0.8 m ply on the mold covers many pixels
    assert np.all(after[changed][:, 0] >= after[changed][:, 2])  # the first ply colour is red
    path = tmp_path / "clip.mp4"
    writer = vid.VideoWriter(path)
    for k in range(12):
        writer.add(vid.caption(after, [f"t = {k} s", "rob1: pick P1"]))
    writer.close()
    frames, size, codec = vid.decode_info(path)
    assert frames == 12 and size == (vid.WIDTH, vid.HEIGHT) and size[0] >= 854 and size[1] >= 480
    assert "h264" in codec


def test_a_second_bar_out_on_its_slide_follows_the_tcp_and_counts_as_the_robot_s(world):
    cell, _, scene = world
    q1, q2 = _home(cell, "rob1", 1.6), _home(cell, "rob2", 1.6)
    scene.set_q("rob1", q1)
    scene.set_q("rob2", q2)
    assert scene.collisions() == set()
    before = scene.robot_distance(5.0)[0]
    # rob1's second bar put out towards rob2, into its wrist
    X1, X2 = scene.tcp_pose("rob1"), scene.tcp_pose("rob2")
    towards = (X2[:3, 3] - X1[:3, 3]) @ X1[:3, :3]
    towards[2] = 0.0
    scene.show_second_bar("rob1", towards, 1.8, 0.12)
    assert scene.bodies_of("rob1")[1] == scene.second_bars["rob1"]
    closest = scene.robot_distance(5.0)
    assert closest[0] < before and "rob1/second_bar" in closest[1:]
    assert any("rob1/second_bar" in pair for pair in scene.collisions())
    # moved by its stroke with the TCP, and back on its slide
    scene.shift_second_bar("rob1", [0.0, 0.0, -1.0])
    position = np.asarray(pybullet.getBasePositionAndOrientation(scene.second_bars["rob1"],
                                                                physicsClientId=scene.client)[0])
    np.testing.assert_allclose(position, X1[:3, 3] - X1[:3, 2], atol=1e-9)
    scene.park_second_bar("rob1")
    assert scene.bodies_of("rob1") == [scene.robots["rob1"].body] and scene.collisions() == set()
    assert scene.robot_distance(5.0)[0] == pytest.approx(before)
