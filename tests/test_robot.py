"""The arms: bundled URDFs against their published kinematics, Jacobians, manipulability."""

import math

import numpy as np
import pinocchio as pin
import pytest

from disasm_gui.core.product import paths
from disasm_gui.core.product.model import Pose, Robot
from disasm_gui.core.servo.robot import RobotError, build_robot, bundled_robots, load_robot, manipulability

UR5_HOME = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
PANDA_READY = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)
D1, A2, A3, D4, D5, D6 = 0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823


def ur5(**kw):
    return load_robot(Robot(urdf="ur5", home=UR5_HOME, **kw))


def panda(**kw):
    return load_robot(Robot(urdf="panda", home=PANDA_READY, **kw))


def _dh(a, alpha, d, theta):
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1.0]])


def _ur5_dh_fk(q):
    """The standard UR5 DH chain (Universal Robots' published parameters)."""
    table = [(0, math.pi / 2, D1), (A2, 0, 0), (A3, 0, 0), (0, math.pi / 2, D4), (0, -math.pi / 2, D5), (0, 0, D6)]
    T = np.eye(4)
    for (a, alpha, d), th in zip(table, q):
        T = T @ _dh(a, alpha, d, th)
    return T


def _ur5_manipulability(q):
    s, c = np.sin, np.cos
    return abs(A2 * A3 * s(q[2]) * s(q[4]) * (A2 * c(q[1]) + A3 * c(q[1] + q[2]) + D5 * s(q[1] + q[2] + q[3])))


def test_bundled_robots_include_ur5_and_a_seven_joint_arm():
    names = bundled_robots()
    assert "ur5" in names and "panda" in names
    assert ur5().n == 6 and panda().n == 7


def test_ur5_limits_2pi_except_elbow_pi():
    r = ur5()
    np.testing.assert_allclose(r.upper, [2 * math.pi] * 2 + [math.pi] + [2 * math.pi] * 3)
    np.testing.assert_allclose(r.lower, -r.upper)


def test_ur5_forward_kinematics_is_the_standard_dh_chain():
    """tool0 seen from the controller base frame ("base") equals the published DH chain."""
    r = ur5()
    rng = np.random.default_rng(0)
    for _ in range(25):
        q = rng.uniform(-math.pi, math.pi, 6)
        base = r.frame_pose(q, "base")
        tool0 = r.frame_pose(q, "tool0")
        np.testing.assert_allclose(np.linalg.inv(base) @ tool0, _ur5_dh_fk(q), atol=1e-12)


def test_panda_flange_at_published_positions():
    r = panda()
    # q = 0: the links stack up (0.333 + 0.316 + 0.384), the flange (0.107) points down,
    # and the offsets a4 = 0.0825, a5 = -0.0825, a7 = 0.088 leave x = 0.088
    T0 = r.frame_pose(np.zeros(7), "tool0")
    np.testing.assert_allclose(T0[:3, 3], (0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107), atol=1e-12)
    # the "ready" pose: flange at about (0.307, 0, 0.590), pointing down (hand TCP 0.1034 lower)
    T = r.frame_pose(PANDA_READY, "tool0")
    np.testing.assert_allclose(T[:3, 3], (0.307, 0.0, 0.590), atol=1e-3)
    np.testing.assert_allclose(T[:3, 2], (0.0, 0.0, -1.0), atol=1e-12)


def test_camera_frame_is_tip_times_hand_eye():
    he = Pose((0.01, -0.02, 0.05), (0.1, -0.2, 0.3))
    r = ur5(hand_eye=he)
    q = np.array([0.3, -1.2, 1.1, -1.4, -1.6, 0.4])
    np.testing.assert_allclose(r.camera_pose(q), r.frame_pose(q, "tool0") @ he.matrix(), atol=1e-12)


@pytest.mark.parametrize("make", [ur5, panda])
def test_camera_jacobian_is_local_finite_differences(make):
    """J_c q̇ is the camera's twist [v; ω] in the camera frame: log(T(q)⁻¹ T(q + h e_i)) / h."""
    r = make(hand_eye=Pose((0.02, 0.0, 0.05), (0.0, 0.0, 0.5)))
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(5):
        q = np.asarray(r.home) + rng.uniform(-0.3, 0.3, r.n)
        T, J = r.kinematics(q)
        for i in range(r.n):
            dq = np.zeros(r.n)
            dq[i] = h
            T2 = r.camera_pose(q + dq)
            twist = pin.log6(pin.SE3(np.linalg.inv(T) @ T2)).vector / h
            np.testing.assert_allclose(J[:, i], twist, atol=1e-5)


def test_ur5_manipulability_matches_analytic_formula():
    r = ur5()
    rng = np.random.default_rng(2)
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, 6)
        w = manipulability(r.camera_jacobian(q))
        ref = _ur5_manipulability(q)
        assert w == pytest.approx(ref, rel=1e-9, abs=1e-15)


def test_manipulability_does_not_depend_on_the_frame_of_the_last_body():
    r = ur5(hand_eye=Pose((0.03, 0.01, 0.07), (0.2, 0.1, -0.4)))
    q = np.array([0.2, -1.0, 1.3, -1.7, -1.4, 0.6])
    pin.computeJointJacobians(r.model, r.data, q)
    pin.updateFramePlacements(r.model, r.data)
    values = [manipulability(r.camera_jacobian(q))]
    for frame in ("tool0", "wrist_3_link", "ee_link"):
        fid = r.model.getFrameId(frame)
        for ref in (pin.LOCAL, pin.WORLD, pin.LOCAL_WORLD_ALIGNED):
            values.append(manipulability(pin.getFrameJacobian(r.model, r.data, fid, ref)))
    np.testing.assert_allclose(values, values[0], rtol=1e-10)


def test_ur5_wrist_singularity_has_zero_manipulability():
    r = ur5()
    q = np.array([0.1, -1.2, 1.4, -1.6, 0.0, 0.3])  # s5 = 0
    assert manipulability(r.camera_jacobian(q)) < 1e-12


def test_seven_joint_manipulability_nonzero_where_det_jtj_vanishes():
    r = panda()
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = np.asarray(PANDA_READY) + rng.uniform(-0.4, 0.4, 7)
        J = r.camera_jacobian(q)
        w = manipulability(J)
        sv = np.linalg.svd(J, compute_uv=False)
        assert w == pytest.approx(np.prod(sv), rel=1e-9)
        assert w > 1e-3
        # JᵀJ is 7×7 of rank 6: its determinant is zero (up to rounding)
        assert abs(np.linalg.det(J.T @ J)) < 1e-12 * w * w


def test_urdf_path_relative_to_the_product_file(tmp_path):
    (tmp_path / "arms").mkdir()
    text = (paths.robots_dir() / "ur5.urdf").read_text()
    (tmp_path / "arms" / "my_arm.urdf").write_text(text)
    r = load_robot(Robot(urdf="arms/my_arm.urdf", home=UR5_HOME), base_dir=tmp_path)
    np.testing.assert_allclose(r.camera_pose(UR5_HOME), ur5().camera_pose(UR5_HOME), atol=1e-15)


def test_robot_errors_say_what_is_wrong(tmp_path):
    with pytest.raises(RobotError, match="tip_frame: 'flange' is not a frame"):
        load_robot(Robot(urdf="ur5", tip_frame="flange", home=UR5_HOME))
    with pytest.raises(RobotError, match="robot.home: 6 values for a robot with 7 joints"):
        load_robot(Robot(urdf="panda", home=UR5_HOME))
    with pytest.raises(RobotError, match="neither a bundled robot"):
        load_robot(Robot(urdf="kuka_lbr", home=UR5_HOME), base_dir=tmp_path)
    with pytest.raises(RobotError, match="not a usable URDF"):
        build_robot("<robot name='x'><link name='a'/><joint", Robot(home=()))
    continuous = (paths.robots_dir() / "ur5.urdf").read_text().replace(
        '<joint name="wrist_3_joint" type="revolute">', '<joint name="wrist_3_joint" type="continuous">')
    with pytest.raises(RobotError, match="continuous"):
        build_robot(continuous, Robot(home=UR5_HOME))
