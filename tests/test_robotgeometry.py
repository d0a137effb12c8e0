"""Robot geometry (SPEC §6): the bundled arms' primitives, user URDF geometry, poses."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from disasm_gui.core.product import paths
from disasm_gui.core.product.model import Pose, Robot
from disasm_gui.core.servo.robot import RobotError, build_robot, load_robot
from disasm_gui.core.servo.robotgeometry import (
    CAMERA_BOX,
    camera_poses,
    joint_poses,
    robot_geometry,
    segment_points,
    shape_poses,
)

UR5_HOME = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
PANDA_READY = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)
UR5_LINKS = ["base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"]
PANDA_LINKS = [f"panda_link{i}" for i in range(8)]


def ur5():
    return load_robot(Robot(urdf="ur5", home=UR5_HOME, hand_eye=Pose((0, 0, 0.05), (0, 0, 0.3))))


def panda():
    return load_robot(Robot(urdf="panda", home=PANDA_READY))


def random_q(robot, n, seed=0):
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.lower, -math.pi)
    hi = np.minimum(robot.upper, math.pi)
    return lo + (hi - lo) * rng.random((n, robot.n))


def _inside(shape, T, p, eps=1e-9):
    """p (3,) inside the primitive `shape` placed at world pose T (computed by hand)."""
    local = T[:3, :3].T @ (p - T[:3, 3])
    if shape.kind == "box":
        return bool(np.all(np.abs(local) <= np.array(shape.size) / 2 + eps))
    if shape.kind == "cylinder":
        r, length = shape.size
        return bool(math.hypot(local[0], local[1]) <= r + eps and abs(local[2]) <= length / 2 + eps)
    if shape.kind == "sphere":
        return bool(np.linalg.norm(local) <= shape.size[0] + eps)
    raise AssertionError(shape.kind)


def _urdf_elements(name, tag):
    """(link, geometry kind, numbers) of each <tag> in the bundled URDF, read with ElementTree."""
    root = ET.parse(paths.find_urdf(name, None)).getroot()
    out = []
    for link in root.findall("link"):
        for el in link.findall(tag):
            g = el.find("geometry")[0]
            if g.tag == "box":
                nums = tuple(float(v) for v in g.get("size").split())
            elif g.tag == "cylinder":
                nums = (float(g.get("radius")), float(g.get("length")))
            else:
                nums = (float(g.get("radius")),)
            out.append((link.get("name"), g.tag, nums))
    return out


@pytest.mark.parametrize("make,name,links", [(ur5, "ur5", UR5_LINKS), (panda, "panda", PANDA_LINKS)])
def test_bundled_arms_carry_the_urdf_collision_primitives_on_every_link(make, name, links):
    geom = robot_geometry(make())
    got = [(s.link, s.kind, tuple(round(v, 9) for v in s.size)) for s in geom.shapes]
    want = [(link, kind, tuple(round(v, 9) for v in nums)) for link, kind, nums in _urdf_elements(name, "collision")]
    assert got == want
    assert {s.source for s in geom.shapes} == {"collision"}
    assert geom.links() == links
    assert geom.segments == []  # every link has geometry
    assert geom.geometry_model.ngeoms == len(geom.shapes)
    # the visual elements are the same primitives (drawn as they collide)
    assert sorted(_urdf_elements(name, "visual")) == sorted(_urdf_elements(name, "collision"))


@pytest.mark.parametrize("make", [ur5, panda])
def test_shape_poses_equal_pinocchio_geometry_placements(make):
    robot = make()
    geom = robot_geometry(robot)
    Q = random_q(robot, 25)
    poses = shape_poses(geom, joint_poses(robot, Q))
    data = robot.model.createData()
    gdata = geom.geometry_model.createData()
    for k, q in enumerate(Q):
        pin.updateGeometryPlacements(robot.model, data, geom.geometry_model, gdata, q)
        want = np.stack([gdata.oMg[i].homogeneous for i in range(geom.geometry_model.ngeoms)])
        np.testing.assert_allclose(poses[k], want, atol=1e-12)


@pytest.mark.parametrize("make", [ur5, panda])
def test_camera_box_pose_is_the_camera_frame(make):
    robot = make()
    geom = robot_geometry(robot)
    Q = random_q(robot, 10, seed=3)
    got = camera_poses(geom, joint_poses(robot, Q))
    for k, q in enumerate(Q):
        np.testing.assert_allclose(got[k], robot.camera_pose(q), atol=1e-12)
    assert geom.camera_box == CAMERA_BOX == (0.06, 0.04, 0.04)


def test_ur5_shapes_enclose_its_kinematic_chain():
    """Every point of the chain base → joint origins → flange lies inside some link shape
    (the housings and tubes join up), at random configurations."""
    robot = ur5()
    geom = robot_geometry(robot)
    Q = random_q(robot, 8, seed=5)
    oMi = joint_poses(robot, Q)
    poses = shape_poses(geom, oMi)
    frames = ["base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link",
              "wrist_2_link", "wrist_3_link", "tool0"]
    for k, q in enumerate(Q):
        chain = [robot.frame_pose(q, f)[:3, 3] for f in frames]
        # the UR5 chain between joint origins is a path of axis-aligned offsets in each link
        # frame: follow the link's own translation component by component, z first (the
        # upper arm's tube runs in line with the shoulder, the elbow offset is at its end)
        points = []
        for f0, f1 in zip(frames, frames[1:]):
            T0 = robot.frame_pose(q, f0)
            local = T0[:3, :3].T @ (robot.frame_pose(q, f1)[:3, 3] - T0[:3, 3])
            corner = T0[:3, 3].copy()
            for axis in (2, 0, 1):
                step = np.zeros(3)
                step[axis] = local[axis]
                nxt = corner + T0[:3, :3] @ step
                points += [corner + t * (nxt - corner) for t in np.linspace(0, 1, 41)]
                corner = nxt
            np.testing.assert_allclose(corner, chain[frames.index(f1)], atol=1e-9)
        for p in points:
            assert any(_inside(s, poses[k, i], p, eps=1e-6) for i, s in enumerate(geom.shapes)), (q, p)


def test_panda_joint_origins_and_flange_lie_inside_link_shapes():
    robot = panda()
    geom = robot_geometry(robot)
    Q = random_q(robot, 8, seed=6)
    oMi = joint_poses(robot, Q)
    poses = shape_poses(geom, oMi)
    for k, q in enumerate(Q):
        points = [oMi[k, j, :3, 3] for j in range(1, robot.model.njoints)] + [robot.frame_pose(q, "tool0")[:3, 3]]
        for p in points:
            assert any(_inside(s, poses[k, i], p, eps=1e-6) for i, s in enumerate(geom.shapes)), (q, p)


def test_joint_poses_equal_pinocchio_forward_kinematics_sample_by_sample():
    robot = panda()
    Q = random_q(robot, 6, seed=1)
    got = joint_poses(robot, Q)
    data = robot.model.createData()
    for k, q in enumerate(Q):
        pin.forwardKinematics(robot.model, data, q)
        for j in range(robot.model.njoints):
            np.testing.assert_allclose(got[k, j], data.oMi[j].homogeneous, atol=1e-14)
    with pytest.raises(RobotError, match="length 3"):
        joint_poses(robot, np.zeros((2, 3)))


TWO_LINK = """<robot name="two">
  <link name="base"><collision><origin xyz="0 0 0.05"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision>
    <visual><geometry><sphere radius="0.3"/></geometry></visual></link>
  <link name="l1"><visual><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.03" length="0.5"/></geometry></visual></link>
  <link name="l2"/>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.5"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="jt" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.4 0 0"/></joint>
</robot>"""


def test_user_urdf_collision_before_visual_and_a_bare_link_is_a_segment():
    robot = build_robot(TWO_LINK, Robot(urdf="x", tip_frame="tip", home=(0.0, 0.0)))
    geom = robot_geometry(robot)
    assert [(s.link, s.kind, s.source) for s in geom.shapes] == [("base", "box", "collision"), ("l1", "cylinder", "visual")]
    # l2 has no geometry: a line from joint j2 to the tip (0.4 along l2's x)
    assert len(geom.segments) == 1
    q = np.array([[0.0, 0.0], [0.3, -math.pi / 2]])
    ends = segment_points(geom, joint_poses(robot, q))
    for k in range(2):
        np.testing.assert_allclose(ends[k, 0, 0], robot.frame_pose(q[k], "l2")[:3, 3], atol=1e-12)
        np.testing.assert_allclose(ends[k, 0, 1], robot.frame_pose(q[k], "tip")[:3, 3], atol=1e-12)
    # at q = (0.3, -pi/2), by hand: j2 at 0.1 z + 0.5 (sin .3, 0, cos .3); the tip 0.4 further
    # along l2's x, turned by 0.3 - pi/2 about y
    j2 = np.array([0.5 * math.sin(0.3), 0, 0.1 + 0.5 * math.cos(0.3)])
    a = 0.3 - math.pi / 2
    np.testing.assert_allclose(ends[1, 0, 1], j2 + 0.4 * np.array([math.cos(a), 0, -math.sin(a)]), atol=1e-12)


def test_user_urdf_mesh_is_found_next_to_the_urdf_and_a_missing_one_is_a_located_error(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "tet.stl").write_text(
        "solid t\n" + "".join(
            f"facet normal 0 0 0\nouter loop\n{a}\n{b}\n{c}\nendloop\nendfacet\n"
            for a, b, c in [("vertex 0 0 0", "vertex 0 1 0", "vertex 1 0 0"),
                            ("vertex 0 0 0", "vertex 1 0 0", "vertex 0 0 1"),
                            ("vertex 0 0 0", "vertex 0 0 1", "vertex 0 1 0"),
                            ("vertex 1 0 0", "vertex 0 1 0", "vertex 0 0 1")]
        ) + "endsolid t\n"
    )
    text = TWO_LINK.replace('<cylinder radius="0.03" length="0.5"/>', '<mesh filename="meshes/tet.stl" scale="0.1 0.2 0.3"/>')
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(text)
    robot = load_robot(Robot(urdf=str(urdf), tip_frame="tip", home=(0.0, 0.0)))
    geom = robot_geometry(robot)
    mesh = geom.shapes[1]
    assert mesh.kind == "mesh" and mesh.size == (0.1, 0.2, 0.3)
    assert mesh.mesh_path == str(tmp_path / "meshes" / "tet.stl")
    urdf.write_text(text.replace("tet.stl", "gone.stl"))
    robot = load_robot(Robot(urdf=str(urdf), tip_frame="tip", home=(0.0, 0.0)))
    with pytest.raises(RobotError, match=r"arm\.urdf: robot geometry: .*gone\.stl"):
        robot_geometry(robot)
