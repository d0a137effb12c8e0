"""The IBVS loop (SPEC §3): interaction matrix, control law, quality measures, stop rules."""

import json
import math
from dataclasses import replace
from pathlib import Path

import jsonschema
import numpy as np
import pinocchio as pin
import pytest

from disasm_gui.core.servo import camera as cam
from disasm_gui.core.servo import servo as sv
from disasm_gui.core.servo import tasks as servo_tasks
from disasm_gui.core.product.model import Camera, Pose, Robot, ServoSettings, Tool
from disasm_gui.core.loading import load_product
from disasm_gui.core.progress import TaskState
from disasm_gui.core.servo.robot import build_robot, load_robot

ROOT = Path(__file__).resolve().parents[1]
PC = ROOT / "products" / "desktop_pc.yaml"
PANDA_READY = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)


@pytest.fixture(scope="module")
def pc():
    return load_product(PC)


def _trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _rot_z(theta):
    T = np.eye(4)
    c, s = math.cos(theta), math.sin(theta)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _square(goal, a=0.1, Z=1.0):
    """Four world points seen at normalized (±a, ±a) and depth Z from the goal pose."""
    pc_ = np.array([[-a, -a, 1.0], [a, -a, 1.0], [a, a, 1.0], [-a, a, 1.0]]) * Z
    return pc_ @ goal[:3, :3].T + goal[:3, 3]


def _free_task(goal, start, points, **settings):
    base = dict(gain=1.0, dt=0.04, max_iterations=1000, tolerance=0.5, interaction="current")
    base.update(settings)
    return servo_tasks.ServoTask(item="x", tool="t", points_w=points, goal=goal, camera=Camera(),
                        settings=ServoSettings(**base), robot=None, start=start)


def _features(traj_pose, points):
    """x, y, Z (N each) of world points seen from camera pose traj_pose."""
    pc_ = cam.to_camera_frame(traj_pose, points)
    return pc_[:, 0] / pc_[:, 2], pc_[:, 1] / pc_[:, 2], pc_[:, 2]


# ------------------------------------------------------------------------------------------
# interaction matrix


def test_interaction_matrix_hand_values():
    L = sv.interaction_matrix([0.1], [-0.2], [2.0])
    np.testing.assert_allclose(L, [[-0.5, 0.0, 0.05, -0.02, -1.01, -0.2],
                                   [0.0, -0.5, -0.1, 1.04, 0.02, -0.1]], atol=1e-15)


def test_interaction_matrix_matches_finite_differences_of_projection():
    """ṡ = L v: move the camera by exp(v h) (v in the camera frame) and watch the features."""
    rng = np.random.default_rng(0)
    pc_ = np.column_stack([rng.uniform(-0.3, 0.3, 6), rng.uniform(-0.3, 0.3, 6), rng.uniform(0.3, 2.0, 6)])
    L = sv.interaction_matrix(pc_[:, 0] / pc_[:, 2], pc_[:, 1] / pc_[:, 2], pc_[:, 2])
    h = 1e-6
    directions = list(np.eye(6)) + [rng.normal(size=6) for _ in range(4)]
    for v in directions:
        def s(t):
            cMc2 = pin.exp6(v * t).homogeneous  # the moved camera in the old camera frame
            p2 = cam.to_camera_frame(cMc2, pc_)
            return (p2[:, :2] / p2[:, 2:3]).reshape(-1)
        fd = (s(h) - s(-h)) / (2 * h)
        np.testing.assert_allclose(L @ v, fd, atol=1e-7)


def test_hot_path_interaction_matrix_equals_formula():
    rng = np.random.default_rng(1)
    xy = rng.uniform(-0.5, 0.5, (3, 5, 2))
    Z = rng.uniform(0.2, 3.0, (3, 5))
    np.testing.assert_allclose(sv._fast_interaction(xy, Z), sv.interaction_matrix(xy[..., 0], xy[..., 1], Z),
                               rtol=1e-15, atol=1e-15)


def test_goal_pose_formula():
    wMx = Pose((0.4, 0.1, 0.2), (0.1, -0.2, 0.3)).matrix()
    goal = servo_tasks.goal_pose(wMx, 0.3, 0.5)
    rx = np.diag([1.0, -1.0, -1.0, 1.0])
    np.testing.assert_allclose(goal, wMx @ _trans(0, 0, 0.3) @ rx @ _rot_z(0.5), atol=1e-15)
    # the camera looks down the item's -z axis at the item origin
    np.testing.assert_allclose(goal[:3, 2], -wMx[:3, 2], atol=1e-15)
    np.testing.assert_allclose(cam.to_camera_frame(goal, wMx[:3, 3][None])[0], (0, 0, 0.3), atol=1e-15)


# ------------------------------------------------------------------------------------------
# hand-computed control steps


@pytest.mark.parametrize("mode", ["desired", "current", "mean"])
def test_hand_computed_lateral_offset(mode):
    """Camera δ to the right of its goal: every feature is δ/Z to the left; v = (−λδ, 0, …)."""
    goal = Pose((0.3, 0.2, 0.9), (math.pi, 0.1, 0.4)).matrix()
    delta, lam = 0.05, 0.7
    task = _free_task(goal, goal @ _trans(delta, 0, 0), _square(goal), gain=lam, interaction=mode)
    traj = sv.run_servo(task)
    np.testing.assert_allclose(traj.camera_velocity[0], [-lam * delta, 0, 0, 0, 0, 0], atol=1e-12)


def test_hand_computed_rotation_about_the_optical_axis():
    """Camera turned by θ about its z: s − s* = (cosθ−1)·(x, y) + sinθ·(y, −x), so with the goal's
    L (Z = 1): v = (0, 0, λ(1 − cosθ), 0, 0, −λ sinθ)."""
    goal = Pose((0.0, 0.0, 1.0), (math.pi, 0.0, 0.0)).matrix()
    theta, lam = 0.3, 1.0
    task = _free_task(goal, goal @ _rot_z(theta), _square(goal), gain=lam, interaction="desired")
    v0 = sv.run_servo(task).camera_velocity[0]
    np.testing.assert_allclose(v0, [0, 0, lam * (1 - math.cos(theta)), 0, 0, -lam * math.sin(theta)], atol=1e-12)


def test_free_camera_moves_by_the_exponential_in_its_own_frame():
    goal = Pose((0.1, 0.0, 0.8), (math.pi, 0.0, 0.2)).matrix()
    start = goal @ _trans(0.03, -0.02, -0.05) @ _rot_z(0.2)
    traj = sv.run_servo(_free_task(goal, start, _square(goal, Z=0.7)))
    for k in range(3):
        expected = traj.camera_poses[k] @ pin.exp6(traj.camera_velocity[k] * 0.04).homogeneous
        np.testing.assert_allclose(traj.camera_poses[k + 1], expected, atol=1e-12)
    np.testing.assert_allclose(traj.camera_poses[0], start, atol=1e-14)


def test_pure_translation_with_desired_interaction_shrinks_error_by_one_minus_lambda_dt():
    goal = Pose((0.2, -0.1, 0.7), (math.pi, 0.0, 0.3)).matrix()
    lam, dt, tol = 0.8, 0.05, 0.5
    task = _free_task(goal, goal @ _trans(0.04, -0.03, 0.0), _square(goal, a=0.08, Z=0.6),
                      gain=lam, dt=dt, tolerance=tol, interaction="desired")
    traj = sv.run_servo(task)
    assert traj.converged
    err = traj.features_px - traj.desired_px  # samples × N × 2
    ratio = 1 - lam * dt
    np.testing.assert_allclose(err[1:], ratio * err[:-1], rtol=1e-9, atol=1e-9)
    # the camera only translates, parallel to the image plane
    np.testing.assert_allclose(traj.camera_velocity[:, 2:], 0.0, atol=1e-12)
    e0 = np.sqrt((err[0] ** 2).sum(-1)).max()
    assert traj.iterations == math.ceil(math.log(tol / e0) / math.log(ratio))


# ------------------------------------------------------------------------------------------
# the arm


def test_eye_in_hand_final_pose_reproduces_desired_features(pc):
    task = servo_tasks.make_task(pc, "ram1", "gripper")
    traj = sv.run_servo(task)
    assert traj.converged and traj.q.shape == (traj.iterations + 1, 6)
    T = task.robot.camera_pose(traj.q[-1])
    seen = cam.project(task.camera, T, task.points_w)
    np.testing.assert_allclose(seen, traj.features_px[-1], atol=1e-9)
    assert np.sqrt(((seen - traj.desired_px) ** 2).sum(-1)).max() <= pc.servo.tolerance
    np.testing.assert_allclose(traj.q[0], pc.robot.home)


def _check_steps_against_pinv(task, traj):
    """Every recorded step: v = −λ pinv(L) e from the recorded features and poses (np.linalg.pinv),
    and for the arm q_{k+1} − q_k = dt · pinv(J_c(q_k)) v_k. The tolerance is rounding: the
    features are recomputed here from the joint angles, so e (which shrinks to ~1e-4) carries
    ~1e-16 differences that L⁺ amplifies to ~1e-14 (~1e-12 for few-mm feature squares)."""
    s = task.settings
    xs, ys, _ = _features(task.goal, task.points_w)
    s_star = np.column_stack([xs, ys]).reshape(-1)
    L_star = sv.interaction_matrix(xs, ys, _features(task.goal, task.points_w)[2])
    for k in range(traj.iterations):
        T = task.robot.camera_pose(traj.q[k]) if task.robot is not None else traj.camera_poses[k]
        np.testing.assert_allclose(T, traj.camera_poses[k], atol=1e-12)
        x, y, Z = _features(T, task.points_w)
        L = sv.interaction_matrix(x, y, Z)
        if s.interaction == "desired":
            L = L_star
        elif s.interaction == "mean":
            L = 0.5 * (L + L_star)
        e = np.column_stack([x, y]).reshape(-1) - s_star
        v = -s.gain * np.linalg.pinv(L) @ e
        # atol: L⁺ amplifies the ~1e-16 differences in e by cond(L), larger for the few-mm
        # feature squares of the bundled parts (~1e-12 on velocities of ~1e-6)
        np.testing.assert_allclose(traj.camera_velocity[k], v, rtol=1e-9, atol=1e-11)
        if task.robot is not None:
            J = task.robot.camera_jacobian(traj.q[k])
            qdot = np.linalg.pinv(J) @ traj.camera_velocity[k]
            np.testing.assert_allclose(traj.q[k + 1] - traj.q[k], s.dt * qdot, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("mode", ["current", "desired", "mean"])
def test_arm_steps_equal_pinv_control_law(pc, mode):
    product = pc.copy()
    product.servo.interaction = mode
    task = servo_tasks.make_task(product, "gpu", "gripper")
    traj = sv.run_servo(task)
    assert traj.converged
    _check_steps_against_pinv(task, traj)


def test_quality_measures_along_the_trajectory(pc):
    task = servo_tasks.make_task(pc, "cmos_battery", "pry_tool")
    traj = sv.run_servo(task)
    s, c, sn = np.sin, np.cos, traj.q
    a2, a3, d5 = -0.425, -0.39225, 0.09465
    analytic = np.abs(a2 * a3 * s(sn[:, 2]) * s(sn[:, 4])
                      * (a2 * c(sn[:, 1]) + a3 * c(sn[:, 1] + sn[:, 2]) + d5 * s(sn[:, 1] + sn[:, 2] + sn[:, 3])))
    np.testing.assert_allclose(traj.omega_r, analytic, rtol=1e-9)
    for k in range(0, traj.samples, 7):
        x, y, Z = _features(traj.camera_poses[k], task.points_w)
        svals = np.linalg.svd(sv.interaction_matrix(x, y, Z), compute_uv=False)
        assert traj.omega_v[k] == pytest.approx(np.prod(svals), rel=1e-9)
    np.testing.assert_allclose(traj.omega, pc.servo.k_r * traj.omega_r + pc.servo.k_v * traj.omega_v)
    assert traj.c_r == traj.omega.min()
    assert sv.servo_cost(traj, pc.servo) == pytest.approx(pc.servo.weight / traj.c_r)


def _panda_product(pc):
    product = pc.copy()
    product.robot = Robot(urdf="panda", tip_frame="tool0", home=PANDA_READY,
                          hand_eye=Pose((0.0, 0.0, 0.05), (0.0, 0.0, 0.0)))
    item = product.component("ram1")
    item.pose = Pose((0.33, 0.02, 0.15), (0.0, 0.0, -math.pi / 4 - math.pi / 2))
    return product


@pytest.mark.parametrize("mode", ["current", "desired", "mean"])
@pytest.mark.parametrize("robot", ["ur5", "panda", "free"])
def test_batched_steps_equal_pinv_control_law(pc, mode, robot):
    """Trajectories stepped together (the vectorised normal equations) follow pinv too."""
    product = _panda_product(pc) if robot == "panda" else pc.copy()
    product.servo.interaction = mode
    if robot == "free":
        goal = Pose((0.1, 0.0, 0.8), (math.pi, 0.0, 0.2)).matrix()
        tasks = [_free_task(goal, goal @ _trans(0.03, -0.02, -0.05) @ _rot_z(0.1 * i), _square(goal, Z=0.7),
                            interaction=mode, max_iterations=40) for i in range(3)]
    else:
        product.servo.max_iterations = 40  # all three still running at every step
        tasks = [servo_tasks.make_task(product, "ram1", t) for t in ("gripper", "pry_tool", "suction")]
    for task, traj in zip(tasks, sv.simulate(tasks)):
        assert traj.failure == "max_iterations" and traj.iterations == 40
        _check_steps_against_pinv(task, traj)


def test_redundant_arm_converges_with_minimum_norm_joint_velocities(pc):
    product = _panda_product(pc)
    task = servo_tasks.make_task(product, "ram1", "gripper")
    traj = sv.run_servo(task)
    assert traj.converged, traj.failure_message
    assert traj.q.shape[1] == 7 and np.all(traj.omega_r > 0)
    _check_steps_against_pinv(task, traj)
    for k in (0, traj.samples - 1):
        J = task.robot.camera_jacobian(traj.q[k])
        assert traj.omega_r[k] == pytest.approx(math.sqrt(np.linalg.det(J @ J.T)), rel=1e-9)


def test_degenerate_features_fall_back_to_pinv():
    """Collinear points make L rank deficient: the step is still np.linalg.pinv's."""
    goal = Pose((0.0, 0.0, 1.0), (math.pi, 0.0, 0.0)).matrix()
    pts = np.array([[-0.1, 0.0, 1.0], [0.0, 0.0, 1.0], [0.1, 0.0, 1.0], [0.2, 0.0, 1.0]])
    pw = pts @ goal[:3, :3].T + goal[:3, 3]
    task = _free_task(goal, goal @ _trans(0.02, 0.01, 0.0) @ _rot_z(0.05), pw, max_iterations=30)
    traj = sv.run_servo(task)
    assert traj.omega_v.max() < 1e-8  # rank deficient all along (a square would give ~1e-2)
    assert traj.iterations > 0
    _check_steps_against_pinv(task, traj)


def test_batch_equals_one_by_one(pc):
    tasks = [servo_tasks.make_task(pc, i, t) for i, t in [("ram1", "gripper"), ("psu", "gripper"), ("side_screw1", "screwdriver"),
                                                 ("io_shield", "pry_tool")]]
    goal = Pose((0.1, 0.0, 0.8), (math.pi, 0.0, 0.2)).matrix()
    tasks.append(_free_task(goal, goal @ _trans(0.03, -0.02, -0.05), _square(goal, Z=0.7)))
    tasks.append(_free_task(goal, goal @ _trans(0.01, 0.02, 0.05), _square(goal, Z=0.7)))
    batch = sv.simulate(tasks)
    for task, b in zip(tasks, batch):
        one = sv.run_servo(task)
        assert (b.converged, b.failure, b.iterations) == (one.converged, one.failure, one.iterations)
        for name in ("omega", "omega_v", "features_px", "camera_velocity", "camera_poses"):
            np.testing.assert_allclose(getattr(b, name), getattr(one, name), rtol=1e-12, atol=1e-14)
        assert b.c_r == pytest.approx(one.c_r, rel=1e-12)


# ------------------------------------------------------------------------------------------
# stop and failure rules


def test_behind_camera():
    goal = Pose((0.0, 0.0, 1.0), (math.pi, 0.0, 0.0)).matrix()
    task = _free_task(goal, goal @ _trans(0, 0, 1.2), _square(goal, Z=1.0))
    traj = sv.run_servo(task)
    assert (traj.converged, traj.failure, traj.iterations, traj.samples) == (False, "behind_camera", 0, 0)
    assert "behind" in traj.failure_message
    assert sv.servo_cost(traj, task.settings) == math.inf


def test_left_image_during_the_motion():
    """λ·dt = 2.5: the error is multiplied by −1.5 each step until a feature leaves the image."""
    goal = Pose((0.0, 0.0, 1.0), (math.pi, 0.0, 0.0)).matrix()
    task = _free_task(goal, goal @ _trans(0.02, 0.0, 0.0), _square(goal, a=0.1),
                      gain=62.5, dt=0.04, interaction="desired")
    traj = sv.run_servo(task)
    assert traj.failure == "left_image" and traj.iterations > 1
    assert traj.samples == traj.iterations  # the failing sample is not recorded
    assert cam.in_image(task.camera, traj.features_px).all()
    last = traj.camera_poses[-1] @ pin.exp6(traj.camera_velocity[-1] * 0.04).homogeneous
    assert not cam.in_image(task.camera, cam.project(task.camera, last, task.points_w)).all()


def test_joint_limit(pc):
    text = (ROOT / "resources" / "robots" / "ur5.urdf").read_text()
    old = '<limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.2"/>\n  </joint>\n  <joint name="base_link-base_fixed_joint"'
    assert old in text
    text = text.replace(old, '<limit lower="-0.05" upper="0.05" effort="28.0" velocity="3.2"/>\n  </joint>\n  <joint name="base_link-base_fixed_joint"')
    robot = build_robot(text, pc.robot)
    product = pc.copy()
    product.tools.append(Tool("twist", standoff=0.3, yaw=0.6))  # the goal turns the wrist
    traj = sv.run_servo(servo_tasks.make_task(product, "ram1", "twist", robot=robot))
    assert traj.failure == "joint_limit" and traj.iterations > 0
    assert "wrist_3_joint" in traj.failure_message
    assert np.all(np.abs(traj.q[:, 5]) <= 0.05)


def test_singular_arm():
    """Home with the wrist singular (q5 = 0); the item is in view but the trajectory stops at once."""
    robot = load_robot(Robot(urdf="ur5", home=(0.0, -1.5708, 1.5708, -1.5708, 0.0, 0.0)))
    T = robot.camera_pose(robot.home)
    goal = T @ _trans(0.02, 0.0, 0.0)
    task = servo_tasks.ServoTask("x", "t", _square(goal, a=0.05, Z=0.4), goal, Camera(), ServoSettings(), robot, robot.home)
    traj = sv.run_servo(task)
    assert (traj.failure, traj.iterations, traj.samples) == ("singular", 0, 1)
    assert traj.omega_r[0] < 1e-9


def test_max_iterations():
    goal = Pose((0.0, 0.0, 1.0), (math.pi, 0.0, 0.0)).matrix()
    task = _free_task(goal, goal @ _trans(0.05, 0.0, 0.0), _square(goal), max_iterations=3)
    traj = sv.run_servo(task)
    assert (traj.failure, traj.iterations, traj.samples, len(traj.camera_velocity)) == ("max_iterations", 3, 4, 3)


def test_goal_outside_the_image_fails_as_the_loop_gets_there_and_no_start():
    goal = Pose((0.0, 0.0, 1.0), (math.pi, 0.0, 0.0)).matrix()
    big = _free_task(goal, goal, _square(goal, a=0.8))  # ±0.4 normalized: 320 ± 320 px
    traj = sv.run_servo(big)
    assert (traj.failure, traj.iterations, traj.samples) == ("left_image", 0, 0)
    nostart = _free_task(goal, None, _square(goal))
    traj = sv.run_servo(nostart)
    assert traj.failure == "no_start" and traj.samples == 0 and traj.c_r is None


def test_converged_at_start_needs_no_step():
    goal = Pose((0.0, 0.0, 1.0), (math.pi, 0.0, 0.0)).matrix()
    traj = sv.run_servo(_free_task(goal, goal, _square(goal)))
    assert (traj.converged, traj.iterations, traj.samples) == (True, 0, 1)
    assert traj.omega_r is None and traj.c_r == pytest.approx(0.5 * traj.omega_v[0])


def test_make_task_input_errors(pc):
    with pytest.raises(servo_tasks.ServoInputError, match="unknown item 'nope'"):
        servo_tasks.make_task(pc, "nope", "gripper")
    with pytest.raises(servo_tasks.ServoInputError, match="unknown tool 'hammer'"):
        servo_tasks.make_task(pc, "ram1", "hammer")
    no_pose = pc.copy()
    no_pose.component("chassis").pose = None
    with pytest.raises(servo_tasks.ServoInputError, match="'chassis' has no pose"):
        servo_tasks.make_task(no_pose, "chassis", "gripper")
    bad = pc.copy()
    bad.servo = replace(bad.servo, interaction="both")
    with pytest.raises(servo_tasks.ServoInputError, match="servo.interaction"):
        servo_tasks.make_task(bad, "ram1", "gripper")


# ------------------------------------------------------------------------------------------
# JSON, progress, cancellation


def test_trajectory_json_follows_schema(pc):
    schema = json.loads((ROOT / "resources" / "schemas" / "servo.schema.json").read_text())
    arm = sv.run_servo(servo_tasks.make_task(pc, "hdd", "suction"))
    goal = Pose((0.0, 0.0, 1.0), (math.pi, 0.0, 0.0)).matrix()
    free = sv.run_servo(_free_task(goal, goal @ _trans(0.05, 0.0, 0.0), _square(goal)))
    failed = sv.run_servo(_free_task(goal, goal @ _trans(0, 0, 1.2), _square(goal)))
    for traj in (arm, free, failed):
        doc = json.loads(json.dumps(sv.trajectory_to_json(traj, sv.servo_cost(traj, pc.servo)), allow_nan=False))
        jsonschema.validate(doc, schema)
        n = len(doc["omega"])
        assert len(doc["omega_v"]) == len(doc["features_px"]) == n
        assert len(doc["camera_velocity"]) == doc["iterations"] or doc["failure"] in ("behind_camera",)
    arm_doc = sv.trajectory_to_json(arm)
    assert len(arm_doc["q"]) == len(arm_doc["omega_r"]) == len(arm_doc["omega"])
    assert arm_doc["format"] == "disasm-servo/1" and arm_doc["failure"] is None
    free_doc = sv.trajectory_to_json(free)
    assert "q" not in free_doc and free_doc["omega_r"] is None
    assert sv.trajectory_to_json(failed, math.inf)["servo_cost"] is None


def test_progress_and_cancellation(pc):
    tasks = [servo_tasks.make_task(pc, i, "gripper") for i in ("ram1", "ram2", "gpu")]
    seen = []
    state = TaskState(on_progress=lambda f, m: seen.append(f))
    out = sv.simulate(tasks, state)
    assert all(t.converged for t in out)
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)

    cancelled = TaskState()
    cancelled.cancel()
    assert sv.simulate(tasks, cancelled) == [None, None, None]


def test_free_camera_product(pc):
    """robot: {type: free_camera, start}: the camera starts where the UR5 home would put it."""
    from disasm_gui.core.servo import costs
    from disasm_gui.core.product.model import FREE_CAMERA

    T = servo_tasks.resolve_robot(pc).camera_pose(pc.robot.home)
    roll, pitch, yaw = math.atan2(T[2, 1], T[2, 2]), -math.asin(T[2, 0]), math.atan2(T[1, 0], T[0, 0])
    product = pc.copy()
    product.robot = Robot(type=FREE_CAMERA, start=Pose(tuple(T[:3, 3]), (roll, pitch, yaw)))
    task = servo_tasks.make_task(product, "ram1", "gripper")
    assert task.robot is None
    np.testing.assert_allclose(task.start, T, atol=1e-12)
    traj = sv.run_servo(task)
    assert traj.converged and traj.q is None and traj.omega_r is None
    np.testing.assert_allclose(traj.omega, product.servo.k_v * traj.omega_v)
    _check_steps_against_pinv(task, traj)
    table = costs.servo_cost_table(product, pairs=[("ram1", "gripper")])
    assert table[("ram1", "gripper")] == pytest.approx(product.servo.weight / traj.c_r)
