"""RobotKinematics: the URDF in pinocchio, FK/IK round trips, limits."""

import numpy as np
import pinocchio as pin
import pytest

from pipeline.cell.model import NotInCell, PoseSpec, load_cell
from pipeline.cell.robot import RobotKinematics, spec_pose_m
from pipeline.geometry.pose import backed_off, pose


@pytest.fixture(scope="module")
def kin():
    return RobotKinematics(load_cell(), "rob1")


def down_pose(p_C, yaw=0.0, tilt=0.0):
    """TCP z pointing down (into a table), x at ``yaw`` about cell z, tilted about x."""
    c, s = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    a = np.pi + tilt
    Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    return pose(p_C, Rz @ Rx)


def test_urdf_loads_in_pinocchio_with_axis_first():
    cell = load_cell()
    model = pin.buildModelFromUrdf(str(cell.resolve(cell.robot("rob1").urdf)))
    assert model.nq == 7
    assert model.names[1] == "rail_axis"
    assert model.joints[1].shortname() == "JointModelPX"


def test_limits_are_consistent(kin):
    limits = kin.limits()
    for array in limits:
        assert array.shape == (7,)
    assert (limits.lower < limits.upper).all()
    assert (limits.velocity > 0).all() and (limits.acceleration > 0).all()
    assert limits.lower[0] == 0.0 and limits.upper[0] == 7.0
    assert limits.velocity[0] == pytest.approx(1.5)
    assert np.degrees(limits.upper[1]) == pytest.approx(185.0, abs=1e-3)


def test_fk_is_a_rigid_transform_in_metres(kin):
    X_CT = kin.fk(kin.home(2.0))
    R = X_CT[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(R), 1.0)
    # home: the arm of rob1 (rail at y = -1.8 m) reaches towards +y, within its 2.7 m reach
    assert -1.8 < X_CT[1, 3] < 0.9 and 0.5 < X_CT[2, 3] < 2.5


@pytest.mark.parametrize(
    "p_C, yaw, tilt",
    [((1.6, -0.4, 0.86), 0.0, 0.0), ((5.2, 0.3, 1.0), np.pi, 0.35), ((6.4, -0.8, 1.2), 0.2, -0.4), ((0.5, 0.0, 0.9), 1.2, 0.0)],
)
def test_fk_of_ik_meets_the_pose(kin, p_C, yaw, tilt):
    X = down_pose(p_C, yaw, tilt)
    q, ok, err = kin.ik(X)
    assert ok, err
    limits = kin.limits()
    assert ((q >= limits.lower) & (q <= limits.upper)).all()
    X_back = kin.fk(q)
    assert np.linalg.norm(X_back[:3, 3] - X[:3, 3]) * 1000 <= 0.1
    angle = np.degrees(np.linalg.norm(pin.log3(X_back[:3, :3] @ X[:3, :3].T)))
    assert angle <= 0.1


def test_warm_start_and_approach_offset(kin):
    X = down_pose((3.0, -0.5, 0.9))
    q, ok, _ = kin.ik(X)
    assert ok
    q_up, ok_up, _ = kin.ik(X, q, approach_m=0.1)
    assert ok_up
    assert np.allclose(kin.fk(q_up), backed_off(X, 0.1), atol=1e-4)
    assert kin.fk(q_up)[2, 3] == pytest.approx(1.0, abs=1e-4)  # z down, so backing off lifts


def test_out_of_reach_pose_is_reported_not_raised(kin):
    q, ok, err = kin.ik(down_pose((3.0, 1.6, 0.9)))  # 3.4 m across from rob1's rail
    assert not ok
    assert err.position_mm > 100
    limits = kin.limits()
    assert ((q >= limits.lower) & (q <= limits.upper)).all()


def test_a_robot_the_cell_lacks_is_named():
    cell = load_cell()
    with pytest.raises(NotInCell, match=r"no robot 'rob9' in the cell"):
        RobotKinematics(cell, "rob9")


def test_a_cell_files_base_pose_is_in_metres_with_its_roll_pitch_yaw():
    X_CR = spec_pose_m(PoseSpec(position=(1000.0, -1800.0, 4600.0), rpy_deg=(180.0, 0.0, 90.0)))
    assert np.allclose(X_CR[:3, 3], [1.0, -1.8, 4.6])
    assert np.allclose(X_CR[:3, :3], pin.rpy.rpyToMatrix(np.pi, 0.0, np.pi / 2), atol=1e-12)
