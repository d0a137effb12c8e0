"""The headless 3D scene (issue 14): link poses, camera, frustum, presence per plan step."""

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from disasm_gui.core.loading import load_product
from disasm_gui.core.planning.plan import EXTRACT, UNFASTEN
from disasm_gui.core.planning.planner import plan_optimal
from disasm_gui.core.product.model import FREE_CAMERA, Camera, Component, Fastener, Pose, Product, Robot, Subassembly
from disasm_gui.core.servo import camera as cam
from disasm_gui.core.servo.robotgeometry import robot_geometry
from disasm_gui.core.servo.scene import (
    HIDE,
    MOVE_MARGIN,
    MOVE_OUT,
    ItemMesh,
    arm_at,
    extraction_direction,
    frustum_corners,
    item_poses,
    present_items,
    trajectory_scene,
)
from disasm_gui.core.servo.servo import run_servo
from disasm_gui.core.servo.tasks import make_task

DESKTOP = Path(__file__).resolve().parents[1] / "products" / "desktop_pc.yaml"


@pytest.fixture(scope="module")
def ram1():
    product = load_product(DESKTOP)
    task = make_task(product, "ram1", "gripper")
    traj = run_servo(task)
    assert traj.converged and traj.samples > 10
    return product, task, traj


def test_link_and_camera_poses_at_every_sample_are_pinocchio_forward_kinematics(ram1):
    product, task, traj = ram1
    robot = task.robot
    geom = robot_geometry(robot)
    scene = trajectory_scene(traj, task, geom)
    assert scene.samples == traj.samples
    assert scene.link_poses.shape == (traj.samples, len(geom.shapes), 4, 4)
    data = robot.model.createData()
    gdata = geom.geometry_model.createData()
    for k in range(0, traj.samples, max(1, traj.samples // 15)):
        q = traj.q[k]
        pin.updateGeometryPlacements(robot.model, data, geom.geometry_model, gdata, q)
        for i in range(geom.geometry_model.ngeoms):
            np.testing.assert_allclose(scene.link_poses[k, i], gdata.oMg[i].homogeneous, atol=1e-12)
        pin.framesForwardKinematics(robot.model, data, q)
        np.testing.assert_allclose(scene.camera_poses[k], data.oMf[robot.camera_frame_id].homogeneous, atol=1e-12)
    # the servo loop's own camera poses are the same
    np.testing.assert_allclose(scene.camera_poses, traj.camera_poses, atol=1e-9)
    # path = camera centres; the last one is at the goal (converged within 0.5 px)
    np.testing.assert_allclose(scene.path, traj.camera_poses[:, :3, 3])
    assert np.linalg.norm(scene.path[-1] - task.goal[:3, 3]) < 2e-3
    # ghosts: the arm at the start and at the last sample
    np.testing.assert_allclose(arm_at(robot, geom, traj.q[0]), scene.link_poses[0], atol=1e-12)
    np.testing.assert_allclose(arm_at(robot, geom, traj.q[-1]), scene.link_poses[-1], atol=1e-12)


def test_frustum_corners_project_onto_the_image_corners_at_the_chosen_depth(ram1):
    product, task, traj = ram1
    scene = trajectory_scene(traj, task, depth=0.2)
    c = task.camera
    want = np.array([[0, 0], [c.width, 0], [c.width, c.height], [0, c.height]], dtype=float)
    for k in (0, traj.samples // 2, traj.samples - 1):
        uv = cam.project(c, scene.camera_poses[k], scene.frustums[k])
        np.testing.assert_allclose(uv, want, atol=1e-7)
        Z = cam.to_camera_frame(scene.camera_poses[k], scene.frustums[k])[:, 2]
        np.testing.assert_allclose(Z, 0.2, atol=1e-12)
    np.testing.assert_allclose(cam.project(c, task.goal, scene.goal_frustum), want, atol=1e-7)
    # the default depth: the features' mean depth at the goal = the gripper's standoff (0.3 m)
    # less the height of the features above the item origin (they lie on its top face)
    z_features = product.component("ram1").feature_points()[:, 2].mean()
    assert trajectory_scene(traj, task).depth == pytest.approx(0.3 - z_features, abs=1e-9)


def test_frustum_by_hand_for_an_identity_camera():
    camera = Camera(fx=100, fy=200, cx=50, cy=40, width=100, height=80)
    got = frustum_corners(camera, np.eye(4), 2.0)
    # (u - cx)/fx * Z: u = 0 -> -1, u = 100 -> +1; (v - cy)/fy * Z: v = 0 -> -0.4, v = 80 -> 0.4
    np.testing.assert_allclose(got, [[-1, -0.4, 2], [1, -0.4, 2], [1, 0.4, 2], [-1, 0.4, 2]])


def test_lines_of_sight_join_the_camera_centre_to_the_feature_points(ram1):
    product, task, traj = ram1
    scene = trajectory_scene(traj, task)
    k = traj.samples // 3
    los = scene.lines_of_sight(k)
    assert los.shape == (task.points_w.shape[0], 2, 3)
    np.testing.assert_allclose(los[:, 0], np.tile(traj.camera_poses[k, :3, 3], (task.points_w.shape[0], 1)), atol=1e-9)
    np.testing.assert_allclose(los[:, 1], task.points_w)
    # seen from sample k, each line of sight projects to one point: the feature's pixel
    uv = cam.project(task.camera, scene.camera_poses[k], los[:, 1])
    np.testing.assert_allclose(uv, traj.features_px[k], atol=1e-6)


def test_free_camera_scene_uses_the_trajectory_camera_poses():
    product = load_product(DESKTOP)
    # the camera starts 3 cm beside the goal, looking down like it
    goal = make_task(product, "ram1", "gripper").goal
    xyz = goal[:3, 3] + (0.03, 0.0, 0.0)
    product.robot = Robot(type=FREE_CAMERA, start=Pose(tuple(xyz), (math.pi, 0.0, 0.0)))
    task = make_task(product, "ram1", "gripper")
    traj = run_servo(task)
    assert traj.samples > 2
    scene = trajectory_scene(traj, task)
    np.testing.assert_allclose(scene.camera_poses, traj.camera_poses)
    assert scene.link_poses.shape[1] == 0


def _hidden_brute_force(product, steps):
    """Items hidden after `steps`: extracted ones, every member (recursively) of an
    extracted subassembly, removed fasteners — expanded from the member lists downwards."""
    subs = {s.id: s.members for s in product.subassemblies}
    hidden = set()
    for st in steps:
        if st.action == UNFASTEN:
            hidden.add(st.item)
        elif st.action == EXTRACT:
            todo = [st.item]
            while todo:
                x = todo.pop()
                hidden.add(x)
                todo.extend(subs.get(x, ()))
    return hidden


def test_presence_per_plan_step_of_the_desktop_pc_plan():
    product = load_product(DESKTOP)
    plan = plan_optimal(product, "ram1", servo=None)
    assert any(s.action == EXTRACT for s in plan.steps) and len(plan.steps) > 3
    everything = {x.id for x in product.components} | {x.id for x in product.fasteners}
    extracted, removed = set(), set()
    for s in range(len(plan.steps) + 1):
        got = present_items(product, extracted, removed)
        assert got == everything - _hidden_brute_force(product, plan.steps[:s]), s
        if s < len(plan.steps):
            st = plan.steps[s]
            (extracted if st.action == EXTRACT else removed if st.action == UNFASTEN else set()).add(st.item)
    assert "ram1" not in got


def _box_mesh(item_id, kind, centre, half, pose=None):
    V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * half
    T = np.eye(4) if pose is None else pose
    T = T.copy()
    if pose is None:
        T[:3, 3] = centre
    W = V @ T[:3, :3].T + T[:3, 3]
    return ItemMesh(item_id, kind, V, np.zeros((0, 3), dtype=np.int64), T, W.min(0), W.max(0))


def test_extracted_items_hidden_or_moved_out_along_their_extraction_direction():
    # a 0.4 m base plate, a lid on it leaving along world +x (its extract label 'side'), a
    # subassembly of a card and its screw leaving along its +z, a loose screw
    lid_pose = Pose((0.0, 0.0, 0.05), (0.0, 0.0, 0.0))
    product = Product(
        name="t",
        components=[
            Component("base", pose=Pose((0, 0, 0), (0, 0, 0))),
            Component("lid", pose=lid_pose, extract={"side": (2.0, 0.0, 0.0)}),
            Component("card", pose=Pose((0.1, 0, 0.02), (0, 0, 0))),
        ],
        fasteners=[Fastener("s1", fastens=["card", "base"], pose=Pose((0.1, 0, 0.02), (0, 0, 0))),
                   Fastener("s2", fastens=["lid", "base"], pose=Pose((0, 0, 0.05), (0, 0, 0)))],
        subassemblies=[Subassembly("card_asm", members=["card", "s1"], pose=Pose((0.1, 0, 0.02), (math.pi / 2, 0, 0)))],
    )
    meshes = {
        "base": _box_mesh("base", "component", (0, 0, 0), (0.2, 0.2, 0.01)),
        "lid": _box_mesh("lid", "component", (0, 0, 0.05), (0.1, 0.1, 0.01)),
        "card": _box_mesh("card", "component", (0.1, 0, 0.02), (0.02, 0.01, 0.01)),
        "s1": _box_mesh("s1", "fastener", (0.1, 0, 0.02), (0.005, 0.005, 0.005)),
        "s2": _box_mesh("s2", "fastener", (0, 0, 0.05), (0.005, 0.005, 0.005)),
    }
    np.testing.assert_allclose(extraction_direction(product, "lid"), [1, 0, 0])
    # card_asm's +z turned by rx = pi/2: world -y
    np.testing.assert_allclose(extraction_direction(product, "card_asm"), [0, -1, 0], atol=1e-12)

    hidden = item_poses(product, meshes, extracted={"lid", "card_asm"}, removed={"s2"}, mode=HIDE)
    assert {i for i, T in hidden.items() if T is None} == {"lid", "card", "s1", "s2"}
    np.testing.assert_allclose(hidden["base"], meshes["base"].pose)

    moved = item_poses(product, meshes, extracted={"lid", "card_asm"}, removed={"s2"}, mode=MOVE_OUT)
    assert moved["s2"] is None  # a removed fastener not inside anything extracted
    np.testing.assert_allclose(moved["base"], meshes["base"].pose)
    # lid: x from [-0.1, 0.1] must pass the product's x max 0.2: s = 0.3, plus the margin
    np.testing.assert_allclose(moved["lid"][:3, 3], [0.3 + MOVE_MARGIN, 0, 0.05], atol=1e-12)
    np.testing.assert_allclose(moved["lid"][:3, :3], np.eye(3))
    # card_asm (card + s1 together, box y in [-0.01, 0.01]) along -y: its y max 0.01 must
    # pass the product's y min -0.2: s = 0.21
    for i in ("card", "s1"):
        want = meshes[i].pose[:3, 3] + (0.21 + MOVE_MARGIN) * np.array([0, -1.0, 0])
        np.testing.assert_allclose(moved[i][:3, 3], want, atol=1e-12)


def _closed_box(item_id, pose, half):
    """A box as 12 triangles (by hand) at `pose`."""
    V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * half
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    W = V @ pose[:3, :3].T + pose[:3, 3]
    return ItemMesh(item_id, "component", V, F, pose, W.min(0), W.max(0))


def test_pick_returns_the_nearest_present_item_along_the_ray():
    from disasm_gui.core.servo.scene import pick

    near = np.eye(4)
    near[:3, 3] = (0, 0, 0.5)
    far = np.eye(4)
    far[:3, 3] = (0, 0, 0.1)
    turned = np.array([[0, -1, 0, 0.5], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])  # Rz(90°) at x = 0.5
    meshes = {"near": _closed_box("near", near, (0.05, 0.05, 0.05)),
              "far": _closed_box("far", far, (0.2, 0.2, 0.02)),
              "side": _closed_box("side", turned, (0.1, 0.01, 0.01))}
    poses = {i: m.pose for i, m in meshes.items()}
    # looking straight down from z = 1: the top face of "near" at z = 0.55
    got = pick((0, 0, 1), (0, 0, -1), meshes, poses)
    assert got[0] == "near" and got[1] == pytest.approx(0.45)
    # with "near" hidden, the plate's top at z = 0.12
    poses["near"] = None
    got = pick((0, 0, 1), (0, 0, -2), meshes, poses)
    assert got[0] == "far" and got[1] == pytest.approx(0.88)
    # "side" is long along world y after its turn: hit at y = 0.08, missed at x = 0.58
    assert pick((0.5, 0.08, 1), (0, 0, -1), meshes, poses)[0] == "side"
    assert pick((0.58, 0.0, 1), (0, 0, -1), meshes, poses) is None
    assert pick((0, 0, 1), (0, 0, 1), meshes, poses) is None  # behind the ray's origin


def test_items_without_a_shape_are_drawn_as_their_feature_polygon():
    from disasm_gui.core.servo.scene import item_markers

    product = load_product(DESKTOP)
    markers = item_markers(product)
    assert set(markers) == {x.id for x in product.components + product.fasteners if x.pose is not None}
    m = markers["ram1"]
    pts = product.component("ram1").feature_points()
    np.testing.assert_allclose(m.V, pts)
    assert m.F.shape == (pts.shape[0] - 2, 3)
    W = pts @ m.pose[:3, :3].T + m.pose[:3, 3]
    np.testing.assert_allclose(m.lo, W.min(0))
    assert set(item_markers(product, skip={"ram1"})) == set(markers) - {"ram1"}


def test_product_meshes_are_the_shapes_in_their_item_frames_at_their_poses():
    from disasm_gui.core.geometry.meshes import read_mesh
    from disasm_gui.core.servo.scene import product_meshes

    pump = Path(__file__).resolve().parents[1] / "products" / "gear_pump.yaml"
    product = load_product(pump)
    meshes = product_meshes(product)
    shaped = [x for x in product.components + product.fasteners if x.shape is not None and x.pose is not None]
    assert list(meshes) == [x.id for x in shaped] and len(meshes) >= 10
    cover = meshes["cover"]
    np.testing.assert_allclose(cover.V.max(0) - cover.V.min(0), (0.09, 0.09, 0.02), atol=1e-12)
    T = product.component("cover").pose.matrix()
    np.testing.assert_allclose(cover.pose, T)
    W = cover.V @ T[:3, :3].T + T[:3, 3]
    np.testing.assert_allclose(cover.lo, W.min(0))
    np.testing.assert_allclose(cover.hi, W.max(0))
    # yaw -90°: the box's world extents are its item extents (x and y swapped, equal here)
    np.testing.assert_allclose(cover.hi - cover.lo, (0.09, 0.09, 0.02), atol=1e-6)  # yaw -1.5708, not -pi/2
    screw = meshes["screw1"]
    assert screw.kind == "fastener"
    r = np.hypot(screw.V[:, 0], screw.V[:, 1])
    assert r.max() == pytest.approx(0.002) and np.ptp(screw.V[:, 2]) == pytest.approx(0.03)
    body = product.component("body")
    V, F = read_mesh(pump.parent / body.shape.mesh, body.shape.scale)
    np.testing.assert_allclose(meshes["body"].V, V)
    np.testing.assert_array_equal(meshes["body"].F, F)
