"""Kinematics of one cell robot (a linear axis and a 6-axis arm) with pinocchio.

Joint vector ``q`` (shape ``(7,)``): the carriage position on the rail in metres,
then the arm joints A1..A6 in radians, in the order of :attr:`RobotKinematics.joint_names`
(the URDF's movable joints; PyBullet lists them in the same order, with fixed joints
in between).

Poses are 4×4 homogeneous matrices in the cell frame C **in metres** (the cell
file and the artifacts use mm; convert at the border). ``X_CT`` is the pose of
the robot's TCP frame T (``RobotSpec.tcp_link``) in C; the TCP's z axis points
out of the flange, from the gripper into the material, its x axis along the
gripper bar.

The pinocchio model is built once per robot and never changed; the scratch
``pinocchio.Data`` belongs to the object too, so one ``RobotKinematics`` must not
be shared between threads.
"""

from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np
import pinocchio as pin
from lxml import etree

from pipeline.cell.model import Cell, PoseSpec
from pipeline.errors import BadInput
from pipeline.geometry.pose import backed_off, pose_m_from_mm, rpy_matrix


class JointLimits(NamedTuple):
    """Per joint (``(7,)`` arrays): m, m/s, m/s² for the axis; rad, rad/s, rad/s² for the arm."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class PoseError(NamedTuple):
    position_mm: float
    rotation_deg: float


class IkResult(NamedTuple):
    """``q`` (7,) within the joint limits; ``ok`` when the pose is met within the tolerances."""

    q: np.ndarray
    ok: bool
    err: PoseError


def spec_pose_m(spec: PoseSpec) -> np.ndarray:
    """A cell file's pose (mm, roll-pitch-yaw degrees) as a 4×4 matrix in metres."""
    return pose_m_from_mm(spec.position, rpy_matrix(spec.rpy_deg))


def _urdf_accelerations(path) -> dict[str, float]:
    """Joint accelerations from the URDF's ``<layup_limits>`` element (URDF has no field for them)."""
    root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True)).getroot()
    return {el.get("joint"): float(el.get("value")) for el in root.iterfind("layup_limits/acceleration")}


class RobotKinematics:
    """Forward and inverse kinematics of robot ``name`` of ``cell``.

    >>> kin = RobotKinematics(load_cell(), "rob1")
    >>> X_CT = kin.fk(kin.home())            # 4×4, metres, cell frame
    >>> q, ok, err = kin.ik(X_CT)            # err.position_mm, err.rotation_deg

    Attributes: ``joint_names`` (7 URDF joint names, the order of ``q``); ``X_CR``
    (4×4, metres: the rail frame = the URDF root in the cell, from ``RobotSpec.base``;
    load the URDF there in a simulator); ``urdf_path``; ``spec`` (the RobotSpec);
    ``model``/``data`` (pinocchio); ``tcp_frame`` (frame id of ``spec.tcp_link``).
    """

    #: convergence: position (m) and rotation (rad) error at which the solve stops
    tol_position_m = 1e-5
    tol_rotation_rad = 1e-4
    #: what counts as reached in :class:`IkResult` (mm, degrees)
    accept_position_mm = 0.1
    accept_rotation_deg = 0.1

    def __init__(self, cell: Cell, name: str, *, damping: float = 1e-2, max_iterations: int = 60):
        self.spec = cell.robot(name)
        self.name = name
        self.urdf_path = cell.resolve(self.spec.urdf)
        self.model = pin.buildModelFromUrdf(str(self.urdf_path))
        self.data = self.model.createData()
        self.joint_names: list[str] = [self.model.names[i] for i in range(1, self.model.njoints)]
        if self.model.nq != 7 or self.joint_names[0] != self.spec.axis.joint:
            raise BadInput(
                f"robot {name}: URDF {self.spec.urdf} must have the prismatic axis {self.spec.axis.joint!r} "
                f"first and six arm joints (found {self.joint_names})",
                file=cell.path,
            )
        if not self.model.existFrame(self.spec.tcp_link):
            raise BadInput(f"robot {name}: tcp_link {self.spec.tcp_link!r} is not a link of {self.spec.urdf}", file=cell.path)
        self.tcp_frame = self.model.getFrameId(self.spec.tcp_link)
        self.X_CR = spec_pose_m(self.spec.base)  # the rail (URDF root) in the cell
        self.X_RC = np.linalg.inv(self.X_CR)
        self._limits = self._make_limits(cell)
        self.damping = damping
        self.max_iterations = max_iterations
        home = self.spec.home_joints
        arm_mid = 0.5 * (self._limits.lower[1:] + self._limits.upper[1:])
        self._home_arm = np.asarray(home, dtype=float) if home is not None else arm_mid
        if self._home_arm.shape != (6,):
            raise BadInput(f"robot {name}: home_joints must list six arm joints", file=cell.path)

    # ------------------------------------------------------------------ limits

    def _make_limits(self, cell: Cell) -> JointLimits:
        lower = self.model.lowerPositionLimit.copy()
        upper = self.model.upperPositionLimit.copy()
        velocity = self.model.velocityLimit.copy()
        accelerations = _urdf_accelerations(self.urdf_path)
        missing = [j for j in self.joint_names[1:] if j not in accelerations]
        if missing:
            raise BadInput(f"robot {self.name}: no <layup_limits> acceleration for {missing}", file=self.urdf_path)
        acceleration = np.array([0.0] + [accelerations[j] for j in self.joint_names[1:]])
        axis = self.spec.axis
        lower[0] = max(lower[0], axis.travel_mm[0] / 1000.0)
        upper[0] = min(upper[0], axis.travel_mm[1] / 1000.0)
        if lower[0] >= upper[0]:
            raise BadInput(f"robot {self.name}: axis travel {axis.travel_mm} lies outside the URDF's", file=cell.path)
        velocity[0] = min(velocity[0], axis.velocity_mm_s / 1000.0)
        acceleration[0] = axis.acceleration_mm_s2 / 1000.0
        return JointLimits(lower, upper, velocity, acceleration)

    def limits(self) -> JointLimits:
        """Position, velocity and acceleration limits, each ``(7,)`` (copies)."""
        return JointLimits(*(a.copy() for a in self._limits))

    def home(self, axis_m: Optional[float] = None) -> np.ndarray:
        """The rest configuration ``(7,)``: the cell's ``home_joints``, carriage at ``axis_m`` (default: travel start)."""
        axis = self._limits.lower[0] if axis_m is None else float(np.clip(axis_m, self._limits.lower[0], self._limits.upper[0]))
        return np.concatenate([[axis], self._home_arm])

    def home_x_C(self) -> np.ndarray:
        """The TCP's x axis (3,) in the cell at the home arm joints (the carriage does not turn it)."""
        return self.fk(self.home())[:3, 0]

    # ------------------------------------------------------------------ kinematics

    def fk(self, q) -> np.ndarray:
        """X_CT (4×4, metres, cell frame) at joints ``q`` (7,)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.X_CR @ self.data.oMf[self.tcp_frame].homogeneous

    def _seeds(self, X_RT: np.ndarray, q0) -> list[np.ndarray]:
        """Starting points: the caller's, then the home arm with the carriage beside the target."""
        lo, hi = self._limits.lower, self._limits.upper
        seeds = [] if q0 is None else [np.clip(np.asarray(q0, dtype=float), lo, hi)]
        x = X_RT[0, 3]
        for shift in (0.0, -0.6, 0.6, -1.2, 1.2):
            seeds.append(self.home(x + shift))
        axis = np.clip(x, lo[0], hi[0])
        flipped = self._home_arm.copy()
        flipped[5] = flipped[5] - np.pi if flipped[5] > 0 else flipped[5] + np.pi
        seeds.append(np.concatenate([[axis], flipped]))
        for turn in (np.pi / 2, -np.pi / 2, np.pi):  # the arm turned about A1 (targets behind or beside it)
            turned = self._home_arm.copy()
            turned[0] = np.clip(turned[0] + turn, lo[1], hi[1])
            seeds.append(np.concatenate([[axis], turned]))
        return seeds

    def _solve(self, M_target: pin.SE3, q: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Damped least squares from ``q`` with joint clamping (active set) and a null-space pull to home.

        A step that would cross a limit puts that joint on the limit and solves the
        remaining joints for what is left of the error, so the iteration never
        stalls against a clipped joint. Returns (q, position error m, rotation error rad).
        """
        model, data, fid = self.model, self.data, self.tcp_frame
        lo, hi = self._limits.lower, self._limits.upper
        home = self.home(q[0])  # the carriage goes where the arm is comfortable: no pull on it
        lam2 = self.damping**2
        eye6 = np.eye(6)
        e_pos = e_rot = np.inf
        for _ in range(self.max_iterations):
            pin.framesForwardKinematics(model, data, q)
            M = data.oMf[fid]
            error = np.concatenate([M_target.translation - M.translation, pin.log3(M_target.rotation @ M.rotation.T)])
            e_pos, e_rot = np.linalg.norm(error[:3]), np.linalg.norm(error[3:])
            if e_pos < self.tol_position_m and e_rot < self.tol_rotation_rad:
                break
            pin.computeJointJacobians(model, data, q)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            # far from the target, take a bounded step of the error
            scale = min(1.0, 0.3 / max(e_pos, 1e-12), 0.5 / max(e_rot, 1e-12))
            target = scale * error
            free = np.ones(7, dtype=bool)
            dq = np.zeros(7)
            for _clamp in range(7):
                Jf = J[:, free]
                residual = target - J[:, ~free] @ dq[~free]
                pinv = Jf.T @ np.linalg.inv(Jf @ Jf.T + lam2 * eye6)
                step = pinv @ residual
                null = np.eye(Jf.shape[1]) - pinv @ Jf
                if e_pos > 1e-3:  # near the target, converge on the pose alone
                    step = step + null @ (0.1 * (home - q)[free])
                dq[free] = step
                q_new = q + dq
                crossing = free & ((q_new < lo) | (q_new > hi))
                if not crossing.any():
                    break
                dq[crossing] = np.clip(q_new, lo, hi)[crossing] - q[crossing]
                free &= ~crossing
                if not free.any():
                    break
            q = np.clip(q + dq, lo, hi)
        return q, e_pos, e_rot

    def ik(self, X_CT: np.ndarray, q0=None, *, approach_m: float = 0.0) -> IkResult:
        """Joints that put the TCP at ``X_CT`` (4×4, metres, cell frame), within the joint limits.

        ``q0`` (7,): warm start (e.g. the solution of a nearby pose); without it, or
        when it fails, the home arm with the carriage beside the target and a few
        variants are tried. ``approach_m``: solve for the pose that far back along the
        TCP's −z instead (the approach pose above a pick or drop).
        Returns ``IkResult(q, ok, err)``; ``ok`` when within ``accept_position_mm`` and
        ``accept_rotation_deg``; otherwise ``q`` is the best configuration found.
        """
        X_CT = np.asarray(X_CT, dtype=float)
        if approach_m:
            X_CT = backed_off(X_CT, approach_m)
        X_RT = self.X_RC @ X_CT
        M_target = pin.SE3(X_RT[:3, :3], X_RT[:3, 3])
        best = None
        for seed in self._seeds(X_RT, q0):
            q, e_pos, e_rot = self._solve(M_target, seed)
            err = PoseError(e_pos * 1000.0, float(np.degrees(e_rot)))
            ok = err.position_mm <= self.accept_position_mm and err.rotation_deg <= self.accept_rotation_deg
            if ok:
                return IkResult(q, True, err)
            if best is None or err.position_mm + 10 * err.rotation_deg < best.err.position_mm + 10 * best.err.rotation_deg:
                best = IkResult(q, False, err)
        return best
