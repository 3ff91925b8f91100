"""trajectories.json, the robot program: replayed in a fresh PyBullet on the URDF copies the stage
wrote, it puts every TCP where the simulation's kinematics had it, and its events are the
choreography's grasps and releases."""

from pathlib import Path

import numpy as np
import pytest
import trimesh
from factories.sims import two_ply_case

from pipeline.artifacts import TrajectoriesArtifact
from pipeline.cell.model import load_cell
from pipeline.cell.motion import obstacle_top_m
from pipeline.cell.robot import RobotKinematics
from pipeline.cell.urdf import portable_urdf
from pipeline.errors import BadInput
from pipeline.physics.bullet import pybullet
from pipeline.physics.choreography import Choreographer, selected_actions
from pipeline.runfiles import dump_artifact, load_artifact
from pipeline.stages import simulate as stage


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The two-ply case (a strip for rob1, then a team ply) simulated by the stage, no video, and
    the choreography the simulation plays, built again here."""
    run_dir = tmp_path_factory.mktemp("trajectories")
    cell = load_cell()
    plies, assignment, plan, mold = two_ply_case(cell)
    for name, artifact in (("plies.json", plies), ("assignment.json", assignment), ("plan.json", plan)):
        (run_dir / name).write_text(dump_artifact(artifact))
    stage.run(run_dir, video=False)
    kin = {r.name: RobotKinematics(cell, r.name) for r in cell.spec.robots}
    choreo = Choreographer(cell, assignment, plies, kin, cell.spec.step_seconds, obstacle_top_m(cell, mold), mold).build(
        selected_actions(plan, None))
    program = load_artifact(run_dir / "trajectories.json", TrajectoriesArtifact, stage_hint="layup simulate")
    return run_dir, cell, plan, kin, choreo, program


def _load(client: int, urdf: Path, base_pose) -> tuple[int, dict[str, int], dict[str, int]]:
    """The URDF at its base pose (mm, 3×3) in ``client``: body, joint index by name, link index by name."""
    R = np.asarray(base_pose.rotation)
    quaternion = trimesh.transformations.quaternion_from_matrix(np.block([[R, np.zeros((3, 1))], [0, 0, 0, 1]]))
    body = pybullet.loadURDF(str(urdf), basePosition=(np.asarray(base_pose.position) / 1000.0).tolist(),
                             baseOrientation=[*quaternion[1:], quaternion[0]], useFixedBase=True,
                             physicsClientId=client)
    joints, links = {}, {}
    for j in range(pybullet.getNumJoints(body, physicsClientId=client)):
        info = pybullet.getJointInfo(body, j, physicsClientId=client)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    return body, joints, links


def test_replaying_the_program_puts_every_tcp_where_the_simulation_had_it(run):
    run_dir, cell, _, kin, choreo, program = run
    assert program.rate_hz >= 25
    assert choreo.end_s <= program.duration_s < choreo.end_s + 1.0 / program.rate_hz + 1e-9
    count = len(program.robots[0].positions)
    # samples spread over the whole program, most of them inside motions (not at rest poses)
    picks = np.unique(np.linspace(0, count - 1, 23).round().astype(int))
    client = pybullet.connect(pybullet.DIRECT)
    try:
        for robot in program.robots:
            spec = cell.robot(robot.name)
            assert robot.joint_names == kin[robot.name].joint_names and robot.joint_names[0] == spec.axis.joint
            urdf = run_dir / robot.urdf
            assert urdf.is_file() and urdf.parent == run_dir / "robots"
            body, joints, links = _load(client, urdf, robot.base_pose)
            tcp = links[spec.tcp_link]
            moved = 0.0
            for k in picks:
                t_s = k / program.rate_hz
                q_sim = choreo.timelines[robot.name].q(robot.name, t_s)
                for name, value in zip(robot.joint_names, robot.positions[k]):
                    pybullet.resetJointState(body, joints[name], value, physicsClientId=client)
                state = pybullet.getLinkState(body, tcp, computeForwardKinematics=True, physicsClientId=client)
                X_sim = kin[robot.name].fk(q_sim)
                error_mm = 1000.0 * np.linalg.norm(np.asarray(state[4]) - X_sim[:3, 3])
                assert error_mm < 1.0, (robot.name, t_s, error_mm)
                R_replay = np.reshape(pybullet.getMatrixFromQuaternion(state[5]), (3, 3))
                angle = np.degrees(np.arccos(np.clip((np.trace(R_replay.T @ X_sim[:3, :3]) - 1) / 2, -1, 1)))
                assert angle < 0.01, (robot.name, t_s, angle)
                moved = max(moved, np.linalg.norm(X_sim[:3, 3] - kin[robot.name].fk(robot.positions[0])[:3, 3]))
            assert moved > 0.5  # the samples checked are not all at the start pose
    finally:
        pybullet.disconnect(physicsClientId=client)


def test_events_are_the_choreographys_grasps_and_releases_with_their_actions(run):
    _, _, plan, _, choreo, program = run
    actions = {a.id: a for a in plan.actions}
    for robot in program.robots:
        expected = [(e.time_s, {"grasp": "grip", "release": "release"}[e.kind], e.ply)
                    for e in choreo.events if e.robot == robot.name]
        got = [(e.time_s, e.kind, e.ply) for e in robot.events]
        assert len(got) == len(expected) > 0
        for (t_got, kind_got, ply_got), (t_exp, kind_exp, ply_exp) in zip(got, expected):
            assert t_got == pytest.approx(t_exp, abs=1e-6) and (kind_got, ply_got) == (kind_exp, ply_exp)
        for event in robot.events:
            action = actions[event.action]
            assert action.ply == event.ply and robot.name in action.robots
            assert action.kind == {"grip": "pick", "release": "place"}[event.kind]
    # rob1 grips and releases both plies, rob2 only the team ply
    assert [(e.kind, e.ply) for e in program.robot("rob2").events] == [("grip", "T1"), ("release", "T1")]
    assert [e.ply for e in program.robot("rob1").events] == ["S1", "S1", "T1", "T1"]


def test_each_robots_csv_holds_the_same_samples(run):
    run_dir, _, _, _, _, program = run
    for robot in program.robots:
        lines = (run_dir / "trajectories" / f"{robot.name}.csv").read_text().splitlines()
        assert lines[0] == ",".join(["time_s", *robot.joint_names])
        table = np.loadtxt(lines[1:], delimiter=",")
        assert table.shape == (len(robot.positions), 1 + len(robot.joint_names))
        np.testing.assert_allclose(table[:, 0], np.arange(len(table)) / program.rate_hz, atol=1e-9)
        np.testing.assert_allclose(table[:, 1:], robot.positions, atol=1e-9)


def test_a_urdf_copy_brings_its_meshes_and_loads_on_its_own(tmp_path: Path):
    source = tmp_path / "cell"
    (source / "meshes").mkdir(parents=True)
    (source / "other").mkdir()
    trimesh.creation.box(extents=(0.2, 0.1, 0.05)).export(source / "meshes" / "part.obj")
    trimesh.creation.box(extents=(0.4, 0.1, 0.05)).export(source / "other" / "part.obj")   # the same file name
    urdf = source / "arm.urdf"
    urdf.write_text(f"""<?xml version="1.0"?>
<robot name="arm">
  <link name="base"><collision><geometry><mesh filename="meshes/part.obj"/></geometry></collision>
    <visual><geometry><mesh filename="meshes/part.obj"/></geometry></visual></link>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="tip"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1" effort="1" velocity="1"/></joint>
  <link name="tip"><collision><geometry><mesh filename="file://{source / 'other' / 'part.obj'}"/></geometry>
    </collision></link>
</robot>""")
    text, files = portable_urdf(urdf, "arm_files")
    assert sorted(files) == ["arm_files/0_part.obj", "arm_files/1_part.obj"]
    copy = tmp_path / "run" / "robots"
    copy.mkdir(parents=True)
    (copy / "arm.urdf").write_bytes(text)
    for relative, path in files.items():
        (copy / relative).parent.mkdir(parents=True, exist_ok=True)
        (copy / relative).write_bytes(path.read_bytes())
    for folder in (source / "meshes", source / "other"):   # the originals gone: the copy stands alone
        for f in folder.iterdir():
            f.unlink()
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(copy / "arm.urdf"), useFixedBase=True, physicsClientId=client)
        lo, hi = (np.asarray(c) for c in pybullet.getAABB(body, 0, physicsClientId=client))
        assert hi[0] - lo[0] == pytest.approx(0.4, abs=0.01)   # the tip's mesh is the other part.obj
    finally:
        pybullet.disconnect(physicsClientId=client)
    # a URDF that names no file is copied byte for byte; a package:// URI cannot be copied
    plain = tmp_path / "plain.urdf"
    plain.write_text('<robot name="p"><link name="a"/></robot>')
    assert portable_urdf(plain, "x") == (plain.read_bytes(), {})
    urdf.write_text(urdf.read_text().replace("meshes/part.obj", "package://arm/meshes/part.obj"))
    with pytest.raises(BadInput, match="package://"):
        portable_urdf(urdf, "arm_files")
