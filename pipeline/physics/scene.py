"""The rigid PyBullet world of a cell: pick table, mold, robots on linear axes (the floor is z = 0).

PyBullet runs headless (DIRECT) with the client id passed explicitly to every call, never a
module global. Robots are moved kinematically (``resetJointState``); the world is never
stepped for dynamics. Collisions come from ``performCollisionDetection`` + ``getContactPoints``; the clearance
between robots from ``getClosestPoints`` (`Scene.robot_distance`); a robot link near a held
ply's cloth from the links' bounding boxes, confirmed by a point query (`Scene.links_near`).
Cloth (computed by ``pipeline.physics.fabric``) is not a PyBullet body: `pipeline.physics.video`
rasterises it into the rendered frame against this world's depth buffer (a soft body fed by
``resetMeshData`` must be stepped to redraw, which costs 0.2–0.5 s per cloth on the mold here).

Units: metres inside PyBullet; cell frame C = PyBullet's world frame.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
from pipeline.physics.bullet import pybullet
import trimesh
from scipy.spatial.transform import Rotation

from pipeline.cell.model import Cell
from pipeline.cell.mold import Mold
from pipeline.cell.motion import MOLD_MESH_EDGE_MM

PENETRATION_M = 0.002
"""Contacts deeper than this count as collisions (PyBullet reports contacts within a small margin too)."""
PROBE_RADIUS_M = 0.0005
"""The sphere `Scene.links_near` queries a point with (a point lies within a margin of a link's
shape when the probe's surface lies within the margin less this radius)."""

TABLE_RGBA = (0.55, 0.45, 0.35, 1.0)
MOLD_RGBA = (0.62, 0.66, 0.70, 1.0)
SECOND_BAR_RGBA = (0.2, 0.4, 0.8, 1.0)
SECOND_BAR_HEIGHT_M, SLIDE_M = 0.08, 0.05
"""A second bar's height (as the first bar's in the bundled URDF) and its slide's beam, above it."""


def second_bar_shapes(offset_T_m, length_m: float, width_m: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(centre (3,), half extents (3,)) in the TCP frame (z into the material) of a second bar
    out on its slide at ``offset_T_m`` (3,), its footprint ``length_m`` × ``width_m``: the bar,
    and the slide's beam across from the first bar (level with the second bar along the first,
    within the first bar's length) above both."""
    o = np.asarray(offset_T_m, float)
    bar = (o + np.array([0.0, 0.0, -0.5 * SECOND_BAR_HEIGHT_M]), np.array([0.5 * length_m, 0.5 * width_m,
                                                                         0.5 * SECOND_BAR_HEIGHT_M]))
    top = o[2] - SECOND_BAR_HEIGHT_M - 0.5 * SLIDE_M
    beam = (np.array([o[0], 0.5 * o[1], top]), np.array([0.5 * SLIDE_M, 0.5 * abs(o[1]) + 0.5 * width_m, 0.5 * SLIDE_M]))
    return [bar, beam]


# --------------------------------------------------------------------------- the world


def mold_solid_m(mold: Mold) -> tuple[np.ndarray, np.ndarray]:
    """The mold's closed mesh (vertices (n, 3) m, faces (m, 3)) from `Mold.solid_mesh`: the
    solid `Scene` builds, as the simulation and the conflict measurement see it."""
    vertices, faces = mold.solid_mesh(max_edge_mm=MOLD_MESH_EDGE_MM)
    return vertices / 1000.0, faces


@dataclass
class RobotBody:
    """A robot loaded in PyBullet: body id, the joints of ``q`` in order (and their URDF names),
    its named links and those that have a collision shape."""

    name: str
    body: int
    joints: list[int]
    tcp_link: int
    gripper_links: set[int]
    mount_links: set[int]
    link_names: dict[int, str] = field(default_factory=dict)
    joint_names: list[str] = field(default_factory=list)
    solid_links: list[int] = field(default_factory=list)


def _quaternion(rpy_deg) -> list[float]:
    return Rotation.from_euler("xyz", rpy_deg, degrees=True).as_quat().tolist()


class Scene:
    """A cell in a fresh PyBullet DIRECT client. Close it (or use it as a context manager)."""

    def __init__(self, cell: Cell, mold: Optional[tuple[np.ndarray, np.ndarray]], workdir: Optional[Path] = None):
        """``mold``: the mold solid as (vertices (n, 3) metres, cell frame; faces (m, 3) int), e.g.
        from `pipeline.cell.mold.Mold.solid_mesh` (mm → m), or None."""
        self.cell = cell
        self.client = pybullet.connect(pybullet.DIRECT)
        self._tmp = tempfile.TemporaryDirectory(prefix="layup-scene-", dir=workdir)
        self.workdir = Path(self._tmp.name)
        c = self.client
        pybullet.resetSimulation(physicsClientId=c)
        pybullet.setGravity(0, 0, 0, physicsClientId=c)
        self.names: dict[int, str] = {}
        self._probe_shape: Optional[int] = None
        # no floor body: TinyRenderer pays per covered pixel (a floor box makes a frame 2.5× slower,
        # and a body without a visual shape is drawn from its collision shape); the video paints the
        # floor into the background (`video.backdrop`) and `collisions` checks z ≥ 0 itself
        table = cell.spec.table
        top = table.top_z / 1000
        self.table = self._box(
            "table",
            center=(table.center[0] / 1000, table.center[1] / 1000, top / 2),
            half=(table.size[0] / 2000, table.size[1] / 2000, top / 2),
            rgba=TABLE_RGBA,
        )
        self.mold = None
        if mold is not None:
            self.mold = self._mesh_body("mold", trimesh.Trimesh(*mold, process=False), MOLD_RGBA)
        self.robots: dict[str, RobotBody] = {}
        for spec in cell.spec.robots:
            self.robots[spec.name] = self._load_robot(spec)
        self.second_bars: dict[str, int] = {}  # robot → the body of its second bar while out on its slide
        self._second_shift: dict[str, np.ndarray] = {}  # robot → how far it has moved from its grip (TCP frame)

    # ------------------------------------------------------------------ building

    def _box(self, name, center, half, rgba) -> int:
        c = self.client
        body = pybullet.createMultiBody(
            0,
            pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half, physicsClientId=c),
            pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=c),
            basePosition=center,
            physicsClientId=c,
        )
        self.names[body] = name
        return body

    def _mesh_body(self, name: str, mesh: trimesh.Trimesh, rgba) -> int:
        c = self.client
        path = self.workdir / f"{name}.obj"
        mesh.export(path)
        collision = pybullet.createCollisionShape(
            pybullet.GEOM_MESH, fileName=str(path), flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=c
        )
        visual = pybullet.createVisualShape(pybullet.GEOM_MESH, fileName=str(path), rgbaColor=rgba, physicsClientId=c)
        body = pybullet.createMultiBody(0, collision, visual, physicsClientId=c)
        self.names[body] = name
        return body

    def _load_robot(self, spec) -> RobotBody:
        c = self.client
        body = pybullet.loadURDF(
            str(self.cell.resolve(spec.urdf)),
            basePosition=[v / 1000 for v in spec.base.position],
            baseOrientation=_quaternion(spec.base.rpy_deg),
            useFixedBase=True,
            physicsClientId=c,
        )
        self.names[body] = spec.name
        links = {-1: pybullet.getBodyInfo(body, physicsClientId=c)[0].decode()}
        movable, kinds = [], {}
        for j in range(pybullet.getNumJoints(body, physicsClientId=c)):
            info = pybullet.getJointInfo(body, j, physicsClientId=c)
            links[j] = info[12].decode()
            kinds[j] = info[2]
            if info[2] != pybullet.JOINT_FIXED:
                movable.append(j)
        joint_names = [pybullet.getJointInfo(body, j, physicsClientId=c)[1].decode() for j in movable]
        if not joint_names or joint_names[0] != spec.axis.joint:
            raise ValueError(f"{spec.urdf}: the first movable joint is not the axis {spec.axis.joint!r}")
        by_name = {v: k for k, v in links.items()}
        if spec.tcp_link not in by_name:
            raise ValueError(f"{spec.urdf}: no link {spec.tcp_link!r}")
        # links rigidly attached after the last movable joint's child: the flange tooling (gripper, tcp)
        gripper = {j for j in links if j > movable[-1]}
        mount = {-1, movable[0]}  # the rail and the carriage sit on the floor
        for j in movable:
            pybullet.setJointMotorControl2(body, j, pybullet.VELOCITY_CONTROL, force=0, physicsClientId=c)
        solid = [j for j in links if pybullet.getCollisionShapeData(body, j, physicsClientId=c)]
        return RobotBody(spec.name, body, movable, by_name[spec.tcp_link], gripper, mount, links, joint_names, solid)

    # ------------------------------------------------------------------ state

    def set_q(self, robot: str, q: np.ndarray) -> None:
        """Put ``robot`` at configuration ``q`` = [axis (m), joints (rad)] kinematically (its second
        bar, when out, with it)."""
        r = self.robots[robot]
        for joint, value in zip(r.joints, q):
            pybullet.resetJointState(r.body, joint, float(value), physicsClientId=self.client)
        if robot in self.second_bars:
            self._follow(robot)

    def show_second_bar(self, robot: str, offset_T_m, length_m: float, width_m: float) -> None:
        """``robot``'s second bar out on its slide, at ``offset_T_m`` (3,) in its TCP frame
        (`second_bar_shapes`): a body of its own that follows the TCP, a robot's link for
        `collisions` and `robot_distance` (its gripper tooling: not against the mold or the table)."""
        self.park_second_bar(robot)
        c = self.client
        shapes = second_bar_shapes(offset_T_m, length_m, width_m)
        centres = [centre.tolist() for centre, _ in shapes]
        halves = [half.tolist() for _, half in shapes]
        boxes = [pybullet.GEOM_BOX] * len(shapes)
        collision = pybullet.createCollisionShapeArray(boxes, halfExtents=halves, collisionFramePositions=centres,
                                                       physicsClientId=c)
        visual = pybullet.createVisualShapeArray(boxes, halfExtents=halves, visualFramePositions=centres,
                                                 rgbaColors=[SECOND_BAR_RGBA] * len(shapes), physicsClientId=c)
        body = pybullet.createMultiBody(0, collision, visual, physicsClientId=c)
        self.names[body] = f"{robot}/second_bar"
        self.second_bars[robot] = body
        self._second_shift[robot] = np.zeros(3)
        self._follow(robot)

    def shift_second_bar(self, robot: str, shift_T_m) -> None:
        """``robot``'s second bar moved by ``shift_T_m`` (3,) in its TCP frame from where it was shown
        (its stroke and swivel settling it towards the form: `pipeline.physics.plies.PlyState.second_bar_shift`)."""
        if robot in self.second_bars:
            self._second_shift[robot] = np.asarray(shift_T_m, float)
            self._follow(robot)

    def park_second_bar(self, robot: str) -> None:
        """``robot``'s second bar back on its slide above the first (no body of its own)."""
        body = self.second_bars.pop(robot, None)
        self._second_shift.pop(robot, None)
        if body is not None:
            pybullet.removeBody(body, physicsClientId=self.client)
            del self.names[body]

    def _follow(self, robot: str) -> None:
        X = self.tcp_pose(robot)
        p = X[:3, 3] + X[:3, :3] @ self._second_shift[robot]
        pybullet.resetBasePositionAndOrientation(self.second_bars[robot], p.tolist(),
                                                 Rotation.from_matrix(X[:3, :3]).as_quat().tolist(),
                                                 physicsClientId=self.client)

    def bodies_of(self, robot: str) -> list[int]:
        """The PyBullet bodies of ``robot``: the URDF's, and its second bar's while out."""
        return [self.robots[robot].body] + ([self.second_bars[robot]] if robot in self.second_bars else [])

    def tcp_pose(self, robot: str) -> np.ndarray:
        """X_CT (4, 4), metres: the TCP link frame from PyBullet's forward kinematics."""
        r = self.robots[robot]
        state = pybullet.getLinkState(r.body, r.tcp_link, computeForwardKinematics=True, physicsClientId=self.client)
        X = np.eye(4)
        X[:3, :3] = np.reshape(pybullet.getMatrixFromQuaternion(state[5]), (3, 3))
        X[:3, 3] = state[4]
        return X

    def link_name(self, body: int, link: int) -> str:
        name = self.names.get(body, f"body{body}")
        robot = self.robots.get(name)
        return f"{name}/{robot.link_names[link]}" if robot else name

    # ------------------------------------------------------------------ collisions

    def collisions(self) -> set[tuple[str, str]]:
        """Pairs of readable names (``"rob1/link_3"``, ``"mold"``) in contact now.

        Checked: robot–robot (every link, a second bar out on its slide too), robot–mold and
        robot–table (every link but the gripper tooling, which presses the ply onto the table and
        the form by design — it is a deformable bar and the ply lies between), robot–floor (a link's
        bounding box below z = 0; the rail and carriage sit on the floor).
        """
        c = self.client
        pybullet.performCollisionDetection(physicsClientId=c)
        found: set[tuple[str, str]] = set()
        robots = list(self.robots.values())

        for i, a in enumerate(robots):
            for b in robots[i + 1 :]:   # every body of each, a second bar out on its slide too
                for x in self.bodies_of(a.name):
                    for y in self.bodies_of(b.name):
                        self._contacts(x, y, found)
            self._contacts(a.body, self.table, found, skip=a.gripper_links)
            if self.mold is not None:
                self._contacts(a.body, self.mold, found, skip=a.gripper_links)
            for link in a.link_names:
                if link not in a.mount_links:
                    low = pybullet.getAABB(a.body, link, physicsClientId=c)[0][2]
                    if low < -PENETRATION_M:
                        found.add((self.link_name(a.body, link), "floor"))
        return found

    def _contacts(self, x: int, y: int, found: set[tuple[str, str]], skip: set[int] = frozenset()) -> None:
        """Add to ``found`` the contacts between the bodies ``x`` and ``y`` deeper than `PENETRATION_M`
        (every link of each but ``x``'s links ``skip``)."""
        for point in pybullet.getContactPoints(bodyA=x, bodyB=y, physicsClientId=self.client):
            if point[8] <= -PENETRATION_M and point[3] not in skip:
                names = sorted((self.link_name(x, point[3]), self.link_name(y, point[4])))
                found.add((names[0], names[1]))

    def robot_distance(self, cap_m: float) -> Optional[tuple[float, str, str]]:
        """The smallest distance (m) between the bodies of any two robots, every link included (the
        gripper and a second bar out on its slide too), with the two links' names (``"rob1/link_6"``):
        ``getClosestPoints`` between the robots' bodies, which only looks ``cap_m`` far. None when no two robots come within
        ``cap_m`` of each other (or the cell has fewer than two robots); negative when links
        interpenetrate (by that much)."""
        c = self.client
        robots = list(self.robots.values())
        best: Optional[tuple[float, str, str]] = None
        for i, a in enumerate(robots):
            for b in robots[i + 1 :]:
                for x in self.bodies_of(a.name):
                    for y in self.bodies_of(b.name):
                        for point in pybullet.getClosestPoints(bodyA=x, bodyB=y, distance=cap_m, physicsClientId=c):
                            if best is None or point[8] < best[0]:
                                best = (point[8], self.link_name(x, point[3]), self.link_name(y, point[4]))
        return best

    def links_near(self, p_C: np.ndarray, margin_m: float, skip: Optional[dict[str, set[int]]] = None) -> set[str]:
        """Names (``"rob2/link_4"``) of the robot links that come within ``margin_m`` of any of the
        points ``p_C`` ((p, 3) metres, cell frame; e.g. a held ply's cloth particles), but for the
        links ``skip`` gives per robot (e.g. the holders' gripper links, whose contact is the grip).

        An AABB test first: a link whose axis-aligned bounding box (``getAABB``), grown by
        ``margin_m``, holds none of the points is clear. Each point inside the grown box is then
        queried against the link's collision shapes (``getClosestPoints`` of a small probe sphere
        at the point) until one lies within ``margin_m``; so a slanted link whose box spans the
        points but whose shape does not reach them is not reported.
        """
        c = self.client
        p_C = np.asarray(p_C, dtype=float).reshape(-1, 3)
        if not len(p_C):
            return set()
        skip = skip or {}
        lo_points, hi_points = p_C.min(axis=0) - margin_m, p_C.max(axis=0) + margin_m
        probe = self._probe()
        reach_m = max(margin_m - PROBE_RADIUS_M, 0.0)  # the probe's surface within this: its centre within the margin
        near: set[str] = set()
        for robot in self.robots.values():
            skipped = skip.get(robot.name, set())
            for link in robot.solid_links:
                if link in skipped:
                    continue
                lo, hi = (np.asarray(corner) for corner in pybullet.getAABB(robot.body, link, physicsClientId=c))
                lo, hi = lo - margin_m, hi + margin_m
                if np.any(lo > hi_points) or np.any(hi < lo_points):
                    continue
                inside = p_C[np.all((p_C >= lo) & (p_C <= hi), axis=1)]
                for point in inside:
                    if pybullet.getClosestPoints(bodyA=-1, bodyB=robot.body, distance=reach_m, linkIndexB=link,
                                                 collisionShapeA=probe, collisionShapePositionA=point.tolist(),
                                                 physicsClientId=c):
                        near.add(self.link_name(robot.body, link))
                        break
        return near

    def _probe(self) -> int:
        """A collision shape (no body: nothing collides with it) of a sphere of `PROBE_RADIUS_M`,
        for point queries."""
        if self._probe_shape is None:
            self._probe_shape = pybullet.createCollisionShape(pybullet.GEOM_SPHERE, radius=PROBE_RADIUS_M,
                                                              physicsClientId=self.client)
        return self._probe_shape

    # ------------------------------------------------------------------ drawing

    def render(self, view: list[float], projection: list[float], width: int, height: int,
               near_m: float, far_m: float) -> tuple[np.ndarray, np.ndarray]:
        """The rigid world through TinyRenderer: RGB (height, width, 3) uint8 and the eye-space
        depth (height, width) float, metres, ``inf`` where nothing was drawn. ``near_m``/``far_m``
        must be the projection's clip planes (to undo OpenGL's depth)."""
        _, _, rgba, depth, _ = pybullet.getCameraImage(
            width,
            height,
            view,
            projection,
            shadow=0,
            renderer=pybullet.ER_TINY_RENDERER,
            flags=pybullet.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client,
        )
        rgb = np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))[:, :, :3].copy()
        d = np.reshape(np.asarray(depth, dtype=np.float64), (height, width))
        eye = near_m * far_m / (far_m - d * (far_m - near_m))
        eye[d >= 1.0 - 1e-7] = np.inf
        return rgb, eye

    # ------------------------------------------------------------------ life cycle

    def close(self) -> None:
        if self.client is not None:
            pybullet.disconnect(physicsClientId=self.client)
            self.client = None
        self._tmp.cleanup()

    def __enter__(self) -> "Scene":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
