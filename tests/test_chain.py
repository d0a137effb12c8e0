"""The servo's numpy kinematics of the joint chain (robot.chain_kinematics) against Pinocchio,
the reference: UR5, Panda and a small URDF that is neither (a prismatic joint, unaligned and
negative axes, rotated joint origins, a fixed joint and a joint on another branch)."""

import math

import numpy as np
import pytest

from disasm_gui.core.product.model import Camera, Pose, Robot, ServoSettings
from disasm_gui.core.servo import servo as sv
from disasm_gui.core.servo import tasks as servo_tasks
from disasm_gui.core.servo.robot import build_robot, chain_kinematics, kinematic_chain, load_robot

UR5_HOME = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
PANDA_READY = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)

ODD_URDF = """<?xml version="1.0"?>
<robot name="odd">
  <link name="base"/>
  <link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/><link name="l5"/>
  <link name="l6"/><link name="tool0"/><link name="side"/>
  <joint name="turn" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.12" rpy="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="lift" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.05 0 0.1" rpy="0.2 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 0.3" rpy="0 0.1 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-0.2" upper="0.4" effort="1" velocity="1"/>
  </joint>
  <joint name="aux" type="revolute">
    <parent link="l2"/><child link="side"/>
    <origin xyz="0 0.1 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="bend" type="revolute">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0.02 0 0.2" rpy="0 0 0"/><axis xyz="0 0.28 0.96"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="wrist1" type="revolute">
    <parent link="l4"/><child link="l5"/>
    <origin xyz="0 0 0.1" rpy="0 -0.4 0"/><axis xyz="-1 0 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="wrist2" type="revolute">
    <parent link="l5"/><child link="l6"/>
    <origin xyz="0 0 0.08"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="l6"/><child link="tool0"/>
    <origin xyz="0 0 0.05" rpy="0 0 0.7"/>
  </joint>
</robot>
"""
ODD_HOME = (0.1, 0.3, 0.05, 0.0, 0.2, -0.3, 0.4)


def odd_robot():
    return build_robot(ODD_URDF, Robot(urdf="odd.urdf", tip_frame="tool0", home=ODD_HOME,
                                       hand_eye=Pose((0.01, 0.0, 0.04), (0.0, 0.1, 0.2))), name="odd")


def robots():
    return {
        "ur5": load_robot(Robot(urdf="ur5", home=UR5_HOME)),
        "panda": load_robot(Robot(urdf="panda", home=PANDA_READY)),
        "odd": odd_robot(),
    }


@pytest.fixture(scope="module")
def arms():
    return robots()


@pytest.mark.parametrize("name", ["ur5", "panda", "odd"])
def test_chain_equals_pinocchio_at_random_joint_vectors(arms, name):
    robot = arms[name]
    assert robot.chain is not None
    rng = np.random.default_rng(7)
    q = rng.uniform(robot.lower, robot.upper, size=(64, robot.n))
    poses, J = chain_kinematics(robot.chain, q)
    for i in range(len(q)):
        np.testing.assert_allclose(poses[i], robot.camera_pose(q[i]), rtol=0, atol=1e-13)
        np.testing.assert_allclose(J[i], robot.camera_jacobian(q[i]), rtol=0, atol=1e-13)


def test_odd_robot_has_what_the_test_needs(arms):
    """A joint off the chain (aux) has a zero column; the slide moves along its axis only."""
    robot = arms["odd"]
    assert robot.n == 7 and not robot.chain.revolute.all()
    aux = robot.joint_names.index("aux")
    J = robot.camera_jacobian(np.array(ODD_HOME))
    assert not J[:, aux].any()
    slide = robot.joint_names.index("slide")
    assert not J[3:, slide].any() and np.linalg.norm(J[:3, slide]) == pytest.approx(1.0)


def test_a_joint_the_chain_does_not_model_gives_no_chain():
    """A helical joint (turns and slides: nq = nv = 1, but not revolute nor prismatic) or a
    ball joint on the way to the camera: no chain, the servo asks Pinocchio."""
    import pinocchio as pin

    for odd in (pin.JointModelHZ(0.01), pin.JointModelSpherical()):
        model = pin.Model()
        j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
        j2 = model.addJoint(j1, odd, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.2])), "j2")
        assert kinematic_chain(model, j2, np.eye(4)) is None
        assert kinematic_chain(model, j1, np.eye(4)) is not None  # up to j1 it is plain


def _tasks_near_home(robot, count=3):
    """Trajectories that start at home and end at camera poses a few cm and degrees away."""
    home = robot.camera_pose(robot.home)
    out = []
    for i in range(count):
        offset = Pose((0.01 * (i - 1), 0.008, 0.015 * (i + 1)), (0.03 * i, -0.02, 0.05 * (i - 1))).matrix()
        goal = home @ offset
        pts_c = np.array([[-0.04, -0.03, 0.3], [0.04, -0.03, 0.3], [0.04, 0.03, 0.32], [-0.04, 0.03, 0.28]])
        points = pts_c @ goal[:3, :3].T + goal[:3, 3]
        out.append(servo_tasks.ServoTask(
            item=f"x{i}", tool="t", points_w=points, goal=goal, camera=Camera(),
            settings=ServoSettings(gain=1.0, dt=0.04, max_iterations=400, tolerance=0.5),
            robot=robot, start=np.array(robot.home, dtype=float)))
    return out


@pytest.mark.parametrize("loop", ["kernel", "numpy"])
@pytest.mark.parametrize("name", ["ur5", "panda", "odd"])
def test_every_batched_step_follows_pinocchio(arms, name, loop, monkeypatch):
    """Trajectories stepped together (the compiled kernel, or the numpy loop's batched chain):
    every sample's camera pose and ω_r, and every joint step q_{k+1} − q_k = dt · pinv(J(q_k)) v_k,
    recomputed with Pinocchio."""
    from disasm_gui.core.servo import kernel

    if loop == "kernel":
        assert kernel.load()
    else:
        _numpy_only(monkeypatch)
    robot = arms[name]
    tasks = _tasks_near_home(robot)
    trajs = sv.simulate(tasks)
    for task, traj in zip(tasks, trajs):
        assert traj.converged, traj.failure_message
        assert traj.iterations > 20
        dt = task.settings.dt
        for k in range(traj.samples):
            q = traj.q[k]
            np.testing.assert_allclose(traj.camera_poses[k], robot.camera_pose(q), rtol=0, atol=1e-12)
            J = robot.camera_jacobian(q)
            assert traj.omega_r[k] == pytest.approx(math.sqrt(np.linalg.det(J @ J.T)), rel=1e-9)
            if k < traj.iterations:
                qdot = np.linalg.pinv(J) @ traj.camera_velocity[k]
                np.testing.assert_allclose(traj.q[k + 1] - q, dt * qdot, rtol=1e-9, atol=1e-13)


@pytest.mark.parametrize("name", ["ur5", "panda", "odd"])
def test_batch_equals_single_trajectory_runs(arms, name, monkeypatch):
    """In the numpy loop, the chain (a batch) and Pinocchio (a single trajectory) give the same
    trajectory."""
    _numpy_only(monkeypatch)
    robot = arms[name]
    tasks = _tasks_near_home(robot)
    for task, batched in zip(tasks, sv.simulate(tasks)):
        one = sv.run_servo(task)
        assert (one.failure, one.iterations) == (batched.failure, batched.iterations)
        assert one.c_r == pytest.approx(batched.c_r, rel=1e-10)
        np.testing.assert_allclose(one.q, batched.q, rtol=0, atol=1e-11)


# ------------------------------------------------------------------------------------------
# the compiled kernel (servo/kernel.py) against the numpy loop


def _numpy_only(monkeypatch):
    from disasm_gui.core.servo import kernel

    monkeypatch.setattr(kernel, "available", lambda: False)


def _variants():
    from disasm_gui.core.loading import load_product
    from pathlib import Path

    pc = load_product(Path(__file__).resolve().parents[1] / "products" / "desktop_pc.yaml")
    out = []
    for mode in ("current", "desired", "mean"):
        p = pc.copy()
        p.servo.interaction = mode
        out.append((f"desktop_pc {mode}", p))
    p = pc.copy()
    p.servo.max_iterations = 60
    out.append(("max_iterations 60", p))
    p = pc.copy()
    p.robot.home = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 6.2)  # the last joint near its limit 2π
    out.append(("near a joint limit", p))
    p = pc.copy()
    p.robot = Robot(urdf="panda", tip_frame="tool0", home=PANDA_READY, hand_eye=Pose((0.0, 0.0, 0.05), (0.0, 0.0, 0.0)))
    out.append(("panda", p))
    return out


@pytest.mark.parametrize("name,product", _variants(), ids=lambda v: v if isinstance(v, str) else "")
def test_kernel_equals_numpy_loop(monkeypatch, name, product):
    """Every item × tool: same failure code, message and iterations; the same numbers to rounding."""
    from disasm_gui.core.product.moves import all_pairs
    from disasm_gui.core.servo import kernel

    assert kernel.load()
    setting = servo_tasks.resolve_setting(product)
    tasks = [servo_tasks.make_task_for(setting, *servo_tasks.lookup(product, servo_tasks.items_by_id(product), i, t))
             for i, t in all_pairs(product)]
    fast = sv.simulate(tasks)
    _numpy_only(monkeypatch)
    slow = sv.simulate(tasks)
    codes = set()
    for a, b in zip(fast, slow):
        codes.add(a.failure)
        assert (a.failure, a.failure_message, a.iterations) == (b.failure, b.failure_message, b.iterations)
        if a.c_r is not None:
            assert a.c_r == pytest.approx(b.c_r, rel=1e-9)
        for f in ("q", "camera_poses", "features_px", "omega_r"):
            np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0, atol=1e-9)
        np.testing.assert_allclose(a.omega_v, b.omega_v, rtol=1e-8, atol=1e-14)
        # atol: rounding amplified by cond(L), larger for the bundled parts' few-mm feature squares
        np.testing.assert_allclose(a.camera_velocity, b.camera_velocity, rtol=1e-8, atol=1e-11)
    if name == "max_iterations 60":
        assert "max_iterations" in codes
    if name == "near a joint limit":
        assert "joint_limit" in codes


def test_kernel_deadline_and_cancel(monkeypatch):
    """Rounds of _KERNEL_CHUNK steps: a deadline cuts every running trajectory, each having
    had its share; a cancel leaves them None."""
    import time

    from disasm_gui.core.progress import TaskState

    from disasm_gui.core.servo import kernel

    assert kernel.load()
    robot = odd_robot()
    tasks = _tasks_near_home(robot)
    for t in tasks:
        t.settings = ServoSettings(gain=1e-6, dt=0.04, max_iterations=10**9, tolerance=0.5)
    monkeypatch.setattr(sv, "_KERNEL_CHUNK", 256)
    out = sv.simulate(tasks, deadline=time.monotonic() + 0.2)
    assert all(t.failure == "time_limit" and t.iterations >= 256 and t.samples == t.iterations for t in out)
    state = TaskState()
    state.cancel()
    assert sv.simulate(tasks, state) == [None, None, None]
