"""The poses of a grip layout and whether the robots reach them: a :class:`Candidate` → an ``Option``.

Owns: the TCP rotation of a grip (:func:`tcp_rotation`), the pick and drop poses of one grip
(:func:`grip_poses`) and the reach check that turns a candidate into an ``artifacts.Option``
with poses and joints, or into the reason it is dropped (:func:`option`,
:func:`reachable_options`).

``pick_tcp`` lies on the table (the flat pattern at its ``TablePlacement``), ``drop_tcp`` in the
form through the Mesh_2D → Mesh_3D map (``PlyForm``), both on the fabric's top face; the TCP's z
points into the material (against the surface normal), its x along the gripper (the drop axis:
the flat axis through the map's Jacobian). Each must be reached, together with its approach pose
``approach_mm`` back along the TCP's −z, by ``RobotKinematics.ik``; the bar is symmetric, so the
grip turned by 180° about z is tried too. A robot's second bar (:func:`second_bar`) must settle onto
its place within its stroke and swivel. Hands on: the options and the dropped reasons to the
assignment (``pipeline.cell.assign``). Poses: ``X_CT`` (4, 4), the TCP T in the cell C; mm in
the artifacts, m for the kinematics.
"""

from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np

from pipeline.artifacts import Grip, Option, Pose, SecondBar, TablePlacement
from pipeline.cell.candidates import Candidate, SecondGrip, unheld_flap_mm
from pipeline.cell.form import PlyForm
from pipeline.cell.model import SecondBarSpec
from pipeline.cell.robot import PoseError, RobotKinematics
from pipeline.geometry.pose import apply, pose, pose_m_from_mm, unit


def tcp_rotation(x_C: np.ndarray, normal_C: np.ndarray) -> np.ndarray:
    """R_CT (3, 3): z against ``normal_C`` (3,) (into the material), x along ``x_C`` (3,) made orthogonal to it."""
    z = -unit(normal_C)
    x = unit(x_C - (x_C @ z) * z)
    return np.column_stack([x, np.cross(z, x), z])


class GripPoses(NamedTuple):
    """One grip's TCP poses (4, 4), mm, cell frame, and the drop point p_PD (3,) mm in the part frame."""

    X_CT_pick_mm: np.ndarray
    X_CT_drop_mm: np.ndarray
    p_PD_mm: np.ndarray


def grip_poses(form: PlyForm, table: TablePlacement, centre_2d: np.ndarray, axis_2d: np.ndarray,
               thickness_mm: float) -> GripPoses:
    """The pick and drop TCPs of a grip at ``centre_2d`` (2,) along ``axis_2d`` (2,) of the flat
    pattern, on the top face of a fabric ``thickness_mm`` thick."""
    z_C = np.array([0.0, 0.0, 1.0])
    X_CF = table.X_CF_mm()
    p_CT_pick = table.laid_mm(centre_2d)[0] + thickness_mm * z_C
    R_CT_pick = tcp_rotation(X_CF[:3, :3] @ np.append(axis_2d, 0.0), z_C)
    p_PD = form.to_part(centre_2d[None, :])[0]
    p_CD = apply(form.mold.X_CP, p_PD)
    normal_C = form.mold.normals(p_CD[None, :])[0]
    R_CT_drop = tcp_rotation(form.jacobian_C(centre_2d) @ axis_2d, normal_C)
    return GripPoses(pose(p_CT_pick, R_CT_pick), pose(p_CD + thickness_mm * normal_C, R_CT_drop), p_PD)


class Miss(NamedTuple):
    """The first pose of a grip a robot does not reach: ``what`` (pick | drop), whether its approach
    pose, the pose X_CT (4, 4, m) and the IK's error."""

    what: str
    approach: bool
    X_CT_m: np.ndarray
    err: PoseError


def reach(kin: RobotKinematics, X_CT_pick_m: np.ndarray, X_CT_drop_m: np.ndarray,
          approach_m: float) -> tuple[Optional[tuple[np.ndarray, np.ndarray]], Optional[Miss]]:
    """IK of the approach pose and then the pose itself, for the pick and for the drop (4, 4, m).

    Returns ``((q_pick (7,), q_drop (7,)), None)``, or ``(None, Miss)`` for the first miss.
    """
    solved = []
    for what, X_CT in (("pick", X_CT_pick_m), ("drop", X_CT_drop_m)):
        above = kin.ik(X_CT, approach_m=approach_m)
        if not above.ok:
            return None, Miss(what, True, X_CT, above.err)
        at = kin.ik(X_CT, above.q)
        if not at.ok:
            return None, Miss(what, False, X_CT, at.err)
        solved.append(at.q)
    return tuple(solved), None


def unreachable(robot: str, miss: Miss) -> str:
    """The reason an option is dropped: which pose of ``robot`` is missed, where, by how much."""
    p_mm = miss.X_CT_m[:3, 3] * 1000.0
    approach = "approach " if miss.approach else ""
    return (
        f"{robot} cannot reach the {miss.what} {approach}pose at ({p_mm[0]:.0f}, {p_mm[1]:.0f}, {p_mm[2]:.0f}) mm "
        f"(IK {miss.err.position_mm:.0f} mm, {miss.err.rotation_deg:.1f}° off)"
    )


def _artifact_pose(X_CT_mm: np.ndarray) -> Pose:
    return Pose(position=X_CT_mm[:3, 3].tolist(), rotation=X_CT_mm[:3, :3].tolist())


def second_bar(form: PlyForm, table: TablePlacement, second: SecondGrip, poses: GripPoses, axis_2d: np.ndarray,
               thickness_mm: float, spec: SecondBarSpec) -> SecondBar | str:
    """The `SecondBar` of a grip whose TCP poses are ``poses`` (along ``axis_2d``), or why it cannot
    settle onto its place: its slide holds it where it lies beside the TCP on the table, and at the drop
    its place must lie within the spec's ``stroke_mm`` of that along the TCP's z and its normal within
    ``swivel_deg`` of the TCP's."""
    at = grip_poses(form, table, second.centre, axis_2d, thickness_mm)
    X_pick, X_drop = poses.X_CT_pick_mm, poses.X_CT_drop_mm
    offset = (at.X_CT_pick_mm[:3, 3] - X_pick[:3, 3]) @ X_pick[:3, :3]
    dropped = (at.X_CT_drop_mm[:3, 3] - X_drop[:3, 3]) @ X_drop[:3, :3]
    give = float(dropped[2] - offset[2])
    if abs(give) > spec.stroke_mm:
        return (f"its second bar {second.gripper.name} would have to give {abs(give):.0f} mm along the TCP's z to "
                f"reach the form, more than its {spec.stroke_mm:g} mm stroke")
    tilt = float(np.degrees(np.arccos(np.clip(at.X_CT_drop_mm[:3, 2] @ X_drop[:3, 2], -1.0, 1.0))))
    if tilt > spec.swivel_deg:
        return (f"its second bar {second.gripper.name} would have to tilt {tilt:.0f}° to lie on the form, more than "
                f"its {spec.swivel_deg:g}° swivel")
    return SecondBar(gripper=second.gripper.name, grip_point_2d=[float(v) for v in second.centre],
                     drop_point_3d=[float(v) for v in at.p_PD_mm], offset_tcp_mm=[float(v) for v in offset])


def option(form: PlyForm, cand: Candidate, table: TablePlacement, thickness_mm: float,
           kins: dict[str, RobotKinematics], approach_m: float) -> Option | str:
    """The Option of ``cand`` with poses and joints, or the reason a robot does not reach it."""
    grips = []
    form.prefetch(cand.centres)
    for k, (robot, g, centre, axis) in enumerate(zip(cand.robots, cand.grippers, cand.centres, cand.axes)):
        kin = kins[robot]
        first_miss = None
        # the bar is symmetric: the grip turned by 180° about z is the same grip; try first the
        # one whose x on the table agrees with the robot's x at rest (wrist near its home angle)
        x_C_pick = table.X_CF_mm()[:3, :3] @ np.append(axis, 0.0)
        first = axis if x_C_pick @ kin.home_x_C() >= 0 else -axis
        for variant in (first, -first):
            poses = grip_poses(form, table, centre, variant, thickness_mm)
            X_CT_pick_m = pose_m_from_mm(poses.X_CT_pick_mm[:3, 3], poses.X_CT_pick_mm[:3, :3])
            X_CT_drop_m = pose_m_from_mm(poses.X_CT_drop_mm[:3, 3], poses.X_CT_drop_mm[:3, :3])
            joints, miss = reach(kin, X_CT_pick_m, X_CT_drop_m, approach_m)
            if joints is not None:
                break
            first_miss = first_miss or miss
        if joints is None:
            return unreachable(robot, first_miss)
        second = None
        if cand.second is not None and cand.second.holder == k:
            second = second_bar(form, table, cand.second, poses, variant, thickness_mm, kin.spec.second_bar)
            if isinstance(second, str):
                return f"{robot}: {second}"
        grips.append(
            Grip(
                robot=robot,
                gripper=g.name,
                grip_point_2d=[float(v) for v in centre],
                grip_axis_2d=[float(v) for v in variant],
                drop_point_3d=[float(v) for v in poses.p_PD_mm],
                pick_tcp=_artifact_pose(poses.X_CT_pick_mm),
                drop_tcp=_artifact_pose(poses.X_CT_drop_mm),
                pick_joints=joints[0].tolist(),
                drop_joints=joints[1].tolist(),
                second_bar=second,
            )
        )
    return Option(id=cand.id, robots=cand.robots, grips=grips, spacing_mm=cand.spacing_mm,
                  unheld_flap_mm=round(unheld_flap_mm(form, cand), 1), layout=cand.layout,
                  spare=cand.spare)


def reachable_options(form: PlyForm, candidates: list[Candidate], table: TablePlacement, thickness_mm: float,
                      kins: dict[str, RobotKinematics], approach_m: float) -> tuple[list[Option], list[str]]:
    """(options, dropped): the candidates the robots reach, as options; the others as
    ``"<robots>: <reason>"``."""
    options, dropped = [], []
    for cand in candidates:
        found = option(form, cand, table, thickness_mm, kins, approach_m)
        if isinstance(found, Option):
            options.append(found)
        else:
            dropped.append(f"{cand.id}: {found}")
    return options, dropped
