"""SPEC §7 offenders: occlusion and collision along servo trajectories, against answers
computed another way (separating-axis penetration depths written here in plain Python,
Pinocchio's own forward kinematics), and their cache."""

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from disasm_gui.core.product.model import (
    FREE_CAMERA, Component, Pose, Product, Robot, Shape, Subassembly, Tool, Union,
)
from disasm_gui.core.servo import checkkernel, costs
from disasm_gui.core.servo import offenders as geo

ROOT = Path(__file__).resolve().parents[1]
T = 0.001


@pytest.fixture(params=["compiled", "numpy"])
def checks(request, monkeypatch):
    """The checks by the compiled loops (checkkernel.py) or by the numpy fallback: every
    test taking this fixture holds for both."""
    if request.param == "compiled":
        assert checkkernel.load()
    else:
        monkeypatch.setattr(checkkernel, "load", lambda: False)
    return request.param


# --------------------------------------------------------------------------------------
# independent penetration depths: separating axes (exact for polytopes: a segment's
# Minkowski difference with a box is a zonotope whose face normals are the box axes and
# the cross products of the segment with them; two boxes: 3 + 3 + 9 axes)


def _overlap(axis, pts_a, pts_b):
    n = np.linalg.norm(axis)
    if n < 1e-12:
        return math.inf
    axis = axis / n
    pa, pb = pts_a @ axis, pts_b @ axis
    return min(pa.max() - pb.min(), pb.max() - pa.min())


def _box_corners(pose, size):
    h = np.asarray(size) / 2
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    return corners @ pose[:3, :3].T + pose[:3, 3]


def segment_box_penetration(a, b, pose, size):
    pts_s = np.array([a, b], dtype=float)
    pts_b = _box_corners(pose, size)
    d = pts_s[1] - pts_s[0]
    axes = [pose[:3, i] for i in range(3)] + [np.cross(d, pose[:3, i]) for i in range(3)]
    return max(0.0, min(_overlap(ax, pts_s, pts_b) for ax in axes))


def box_box_penetration(pose_a, size_a, pose_b, size_b):
    pa, pb = _box_corners(pose_a, size_a), _box_corners(pose_b, size_b)
    axes = [pose_a[:3, i] for i in range(3)] + [pose_b[:3, i] for i in range(3)]
    axes += [np.cross(pose_a[:3, i], pose_b[:3, j]) for i in range(3) for j in range(3)]
    return max(0.0, min(_overlap(ax, pa, pb) for ax in axes))


def test_the_independent_depths_are_right_on_cases_worked_by_hand():
    I = np.eye(4)
    # a vertical segment through the middle of a 0.004 plate, ending 0.05 below it:
    # the smallest separating move lifts it by 0.05 + 0.002
    assert segment_box_penetration([0, 0, 0.3], [0, 0, -0.05], I, (0.4, 0.4, 0.004)) == pytest.approx(0.052)
    # 0.01 inside the plate's edge: sliding it out sideways is shorter
    assert segment_box_penetration([0.19, 0, 0.3], [0.19, 0, -0.05], I, (0.4, 0.4, 0.004)) == pytest.approx(0.01)
    assert segment_box_penetration([0.21, 0, 0.3], [0.21, 0, -0.05], I, (0.4, 0.4, 0.004)) == 0.0
    B = np.eye(4)
    B[:3, 3] = (0.09, 0, 0)
    assert box_box_penetration(I, (0.1, 0.1, 0.1), B, (0.1, 0.1, 0.1)) == pytest.approx(0.01)


# --------------------------------------------------------------------------------------
# hand-made products with a free camera looking down at a part at the origin


def _free_camera_product(obstacles, start=(0.12, 0.08, 0.5)):
    """part at (0.5, 0, 0) with the default features, seen from 0.3 above (free camera
    starting ``start`` off the part, looking down), plus the given (id, pose, shape)."""
    comps = [Component("part", pose=Pose((0.5, 0.0, 0.0), (0, 0, 0)), shape=Shape("box", size=(0.06, 0.06, 0.01)))]
    for oid, xyz, shape in obstacles:
        comps.append(Component(oid, pose=Pose(tuple(xyz), (0, 0, 0)), shape=shape))
    unions = [Union((c.id, "part"), "contact", {"gripper": 1.0}) for c in comps[1:]]
    return Product(
        name="hand-made",
        tools=[Tool("gripper", standoff=0.3)],
        components=comps,
        unions=unions,
        robot=Robot(type=FREE_CAMERA, start=Pose((0.5 + start[0], start[1], start[2]), (math.pi, 0.0, 0.0))),
    )


def _run(product, pairs=(("part", "gripper"),), cache=None):
    trajs = costs.compute_trajectories(product, list(pairs), cache=cache)
    return trajs, costs.compute_offenders(product, trajs, cache)


def _first_segment_hit(traj, points, pose, size):
    for k, c in enumerate(traj.camera_poses[:, :3, 3]):
        for n, p in enumerate(points):
            if segment_box_penetration(c, p, pose, size) > T:
                return k, n
    return None


def _points(product, item_id="part"):
    item = product.component(item_id)
    M = item.pose.matrix()
    return item.feature_points() @ M[:3, :3].T + M[:3, 3]


def test_a_cover_over_the_part_occludes_it_from_the_first_sample(checks):
    size = (0.3, 0.3, 0.004)
    product = _free_camera_product([("cover", (0.5, 0.0, 0.1), Shape("box", size=size))])
    trajs, offs = _run(product)
    traj = trajs[("part", "gripper")]
    assert traj.converged and traj.samples > 10
    pose = product.component("cover").pose.matrix()
    points = _points(product)
    # every line of sight of every sample crosses the cover, by far more than T
    depths = [segment_box_penetration(c, p, pose, size) for c in traj.camera_poses[:, :3, 3] for p in points]
    assert min(depths) > T
    [o] = offs[("part", "gripper")]
    assert o.item == "cover" and o.collides is None
    assert (o.occludes.sample, o.occludes.feature) == _first_segment_hit(traj, points, pose, size) == (0, 0)
    assert geo.reasons([o]) == {"cover": "the camera's view of feature 0 is blocked by cover from sample 0"}


def test_a_part_beside_the_camera_path_is_no_offender(checks):
    size = (0.05, 0.05, 0.4)
    product = _free_camera_product([("tower", (0.75, -0.1, 0.2), Shape("box", size=size))])
    trajs, offs = _run(product)
    traj = trajs[("part", "gripper")]
    pose = product.component("tower").pose.matrix()
    assert _first_segment_hit(traj, _points(product), pose, size) is None
    camera = [box_box_penetration(P, geo.CAMERA_BOX, pose, size) for P in traj.camera_poses]
    assert max(camera) == 0.0
    assert offs[("part", "gripper")] == []


def test_a_feature_hidden_only_at_the_goal(checks):
    # a 6 mm cube on the goal's line of sight to feature 2, a fifth of the way down
    goal = np.array([0.5, 0.0, 0.3])
    p2 = np.array([0.5 + 0.02, 0.02, 0.0])
    size = (0.006, 0.006, 0.006)
    # (the camera comes from -x, -y: no other line of sight passes the bead on the way)
    product = _free_camera_product([("bead", tuple(0.8 * goal + 0.2 * p2), Shape("box", size=size))],
                                   start=(-0.12, -0.08, 0.5))
    trajs, offs = _run(product)
    traj = trajs[("part", "gripper")]
    pose = product.component("bead").pose.matrix()
    points = _points(product)
    expected = _first_segment_hit(traj, points, pose, size)
    assert expected is not None and expected[1] == 2 and expected[0] > 20
    # at the start no line of sight is hidden, at the goal feature 2's is
    c0, c_last = traj.camera_poses[0, :3, 3], traj.camera_poses[-1, :3, 3]
    assert max(segment_box_penetration(c0, p, pose, size) for p in points) == 0.0
    assert segment_box_penetration(c_last, points[2], pose, size) > T
    [o] = offs[("part", "gripper")]
    assert (o.item, o.occludes.sample, o.occludes.feature) == ("bead", *expected)


def test_shapes_inside_the_moving_item_are_no_obstacles_and_geometry_can_be_turned_off(checks):
    size = (0.3, 0.3, 0.004)
    product = _free_camera_product([("cover", (0.5, 0.0, 0.1), Shape("box", size=size))])
    product.subassemblies.append(Subassembly("asm", members=["part", "cover"], pose=Pose((0.5, 0.0, 0.0))))
    product.unions = []
    trajs, offs = _run(product, pairs=(("asm", "gripper"), ("part", "gripper")))
    assert offs[("asm", "gripper")] == []  # the cover moves with asm
    assert [o.item for o in offs[("part", "gripper")]] == ["cover"]
    product.servo.geometry = False
    assert costs.compute_offenders(product, trajs) == {}


def test_the_camera_box_collides(checks):
    # a post reaching up to the goal camera's height
    size = (0.03, 0.03, 0.4)
    product = _free_camera_product([("post", (0.5 + 0.035, 0.0, 0.3), Shape("box", size=size))])
    trajs, offs = _run(product)
    traj = trajs[("part", "gripper")]
    pose = product.component("post").pose.matrix()
    expected = next(k for k, P in enumerate(traj.camera_poses) if box_box_penetration(P, geo.CAMERA_BOX, pose, size) > T)
    [o] = offs[("part", "gripper")]
    assert o.collides == geo.Collision(expected, "camera")
    assert "the camera hits post at sample" in o.reason()


# --------------------------------------------------------------------------------------
# an arm whose forearm sweeps a tall part

FOREARM_BOX = (0.08, 0.08, 0.40)  # along the forearm link's z, from the elbow


def _ur5_with_forearm_box(tmp_path):
    import re

    text = (ROOT / "resources" / "robots" / "ur5.urdf").read_text()
    # the forearm's box alone: the bundled shapes of the other links out of the way
    text = re.sub(r"<!--.*?-->", "", text, flags=re.S)
    text = re.sub(r"<(collision|visual)>.*?</\1>", "", text, flags=re.S)
    head, sep, tail = text.partition('<link name="forearm_link">')
    assert sep
    text = head + sep + (
        f'<collision><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><box size="{FOREARM_BOX[0]} '
        f'{FOREARM_BOX[1]} {FOREARM_BOX[2]}"/></geometry></collision>') + tail
    path = tmp_path / "ur5_forearm.urdf"
    path.write_text(text)
    return path


def _forearm_boxes(urdf_path, q_samples):
    """World poses of the forearm box by Pinocchio's own kinematics."""
    model = pin.buildModelFromUrdf(str(urdf_path))
    gmodel = pin.buildGeomFromUrdf(model, str(urdf_path), pin.GeometryType.COLLISION)
    data, gdata = model.createData(), gmodel.createData()
    out = []
    for q in q_samples:
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, gmodel, gdata)
        out.append(gdata.oMg[0].homogeneous.copy())
    return out


def test_the_forearm_sweeps_a_tall_part_at_a_known_sample(tmp_path, checks):
    urdf = _ur5_with_forearm_box(tmp_path)
    product = Product(
        name="arm",
        tools=[Tool("gripper", standoff=0.3)],
        components=[Component("ram", pose=Pose((0.5, 0.1, 0.05), (0, 0, -math.pi / 2)))],
        robot=Robot(urdf=str(urdf)),
    )
    product.source = str(tmp_path / "arm.yaml")
    trajs = costs.compute_trajectories(product, [("ram", "gripper")])
    traj = trajs[("ram", "gripper")]
    assert traj.converged
    boxes = _forearm_boxes(urdf, traj.q)
    # the forearm sinks a little on the way: a thin post under its far end, reaching 2 mm
    # into its lowest corner at 3/5 of the way
    k0 = 3 * traj.samples // 5
    end = boxes[k0] @ np.array([0.0, 0.0, 0.17, 1.0])
    corners = _box_corners(boxes[k0], FOREARM_BOX)
    top = corners[:, 2].min() + 0.002
    size = (0.02, 0.02, top)
    product.components.append(Component("tower", pose=Pose((end[0], end[1], top / 2), (0, 0, 0)),
                                        shape=Shape("box", size=size)))
    pose = product.component("tower").pose.matrix()
    depth = [box_box_penetration(B, FOREARM_BOX, pose, size) for B in boxes]
    expected = next(k for k, d in enumerate(depth) if d > T)
    assert 0 < expected < traj.samples - 1 and depth[0] == 0.0
    offs = costs.compute_offenders(product, trajs)
    [o] = offs[("ram", "gripper")]
    assert o.item == "tower" and o.collides == geo.Collision(expected, "forearm_link")
    assert o.reason().endswith(f"the forearm (link forearm_link) hits tower at sample {expected}")


def test_vectorised_joint_poses_equal_pinocchio():
    from disasm_gui.core.product.model import Robot as RobotSettings
    from disasm_gui.core.servo.robot import load_robot
    from disasm_gui.core.servo.robotgeometry import joint_poses

    for name in ("ur5", "panda"):
        robot = load_robot(RobotSettings(urdf=name, home=(0.0,) * (6 if name == "ur5" else 7)))
        model, data = robot.model, robot.model.createData()
        Q = np.random.default_rng(3).uniform(-3, 3, size=(7, model.nq))
        got = joint_poses(robot, Q)
        for k, q in enumerate(Q):
            pin.forwardKinematics(model, data, q)
            for j in range(model.njoints):
                assert np.allclose(got[k, j], data.oMi[j].homogeneous, atol=1e-12)


# --------------------------------------------------------------------------------------
# the cache: an edited pose recomputes the checks it touches, no more


def test_an_edited_pose_recomputes_only_the_checks_it_touches(checks):
    shapes = [
        ("cover", (0.5, 0.0, 0.1), Shape("box", size=(0.3, 0.3, 0.004))),
        ("tower", (0.75, -0.1, 0.2), Shape("box", size=(0.05, 0.05, 0.4))),
        ("knob", (0.3, 0.2, 0.05), Shape("sphere", radius=0.02)),
    ]
    product = _free_camera_product(shapes)
    pairs = [(c.id, "gripper") for c in product.components]
    cache = costs.TrajectoryCache()
    _, first = _run(product, pairs, cache)
    n_items = len(product.components)
    assert cache.checks_computed == len(pairs) * (n_items - 1)
    _run(product, pairs, cache)
    assert cache.checks_computed == len(pairs) * (n_items - 1)  # all hits
    product.component("tower").pose = Pose((0.5, 0.0, 0.2), (0, 0, 0))  # now over the part
    before = cache.checks_computed
    _, second = _run(product, pairs, cache)
    # tower's own trajectory against the 3 others, every other trajectory against tower
    assert cache.checks_computed - before == (n_items - 1) + (len(pairs) - 1)
    assert "tower" in [o.item for o in second[("part", "gripper")]]
    assert "tower" not in [o.item for o in first[("part", "gripper")]]
    _, fresh = _run(product, pairs, None)
    assert fresh == second


def test_planning_tables_give_reasons_for_offending_pairs(checks):
    product = _free_camera_product([("cover", (0.5, 0.0, 0.1), Shape("box", size=(0.3, 0.3, 0.004)))])
    table, offenders = costs.planning_tables(product)
    assert set(table) == {("part", "gripper"), ("cover", "gripper")}
    assert offenders == {("part", "gripper"): {"cover": "the camera's view of feature 0 is blocked by cover from sample 0"}}


# --------------------------------------------------------------------------------------
# the command line and the schemas


def _shaped_minimal(tmp_path):
    text = (ROOT / "products" / "minimal.yaml").read_text()
    text = text.replace("    pose: {xyz: [0.49, 0.11, 0.12], rpy: [0, 0, -1.5708]}\n",
                        "    pose: {xyz: [0.49, 0.11, 0.12], rpy: [0, 0, -1.5708]}\n    shape: {box: [0.2, 0.2, 0.004]}\n")
    text = text.replace("    pose: {xyz: [0.48, 0.10, 0.08], rpy: [0, 0, -1.5708]}\n",
                        "    pose: {xyz: [0.48, 0.10, 0.08], rpy: [0, 0, -1.5708]}\n    shape: {box: [0.1, 0.1, 0.004]}\n")
    assert text.count("shape:") == 2
    # the screw's features (its head) just above the cover's top face, not inside the cover
    text = text.replace("pose: {xyz: [0.52, 0.14, 0.12], rpy", "pose: {xyz: [0.52, 0.14, 0.1225], rpy")
    path = tmp_path / "minimal_shapes.yaml"
    path.write_text(text)
    return path


def test_servo_and_costs_json_carry_the_offenders(tmp_path):
    import json
    import subprocess
    import sys

    import jsonschema

    path = _shaped_minimal(tmp_path)
    run = lambda *a: subprocess.run([sys.executable, "-m", "disasm_gui.cli", *map(str, a)], cwd=ROOT,
                                    capture_output=True, text=True)
    out = run("costs", path, "--json", "-")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    jsonschema.validate(doc, json.loads((ROOT / "resources/schemas/costs.schema.json").read_text()))
    by_pair = {(t["item"], t["tool"]): t["offenders"] for t in doc["trajectories"]}
    # the cover (0.004 thick, 4 cm above the board) hides the board from the very start
    assert by_pair[("board", "gripper")] == [{"id": "cover", "occludes": {"sample": 0, "feature": 0}, "collides": None}]
    assert by_pair[("cover", "gripper")] == []
    out = run("servo", path, "--item", "board", "--tool", "gripper", "--json", "-")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    jsonschema.validate(doc, json.loads((ROOT / "resources/schemas/servo.schema.json").read_text()))
    assert doc["offenders"] == by_pair[("board", "gripper")]
    out = run("servo", path, "--item", "board", "--tool", "gripper")
    assert "offender cover: the camera's view of feature 0 is blocked by cover from sample 0" in out.stdout


def test_the_plan_takes_the_cover_off_first_though_a_cheaper_plan_without_geometry_exists(tmp_path, checks):
    from disasm_gui.core.planning.explain import offender_notes
    from disasm_gui.core.planning.planner import plan_optimal, relevant_pairs
    from disasm_gui.core.product.model import Fastener

    product = _free_camera_product([("cover", (0.5, 0.0, 0.1), Shape("box", size=(0.3, 0.3, 0.004))),
                                    ("base", (0.5, 0.0, -0.05), Shape("box", size=(0.4, 0.4, 0.02)))])
    product.tools.append(Tool("screwdriver", standoff=0.25))
    # no closure: without geometry nothing says the cover is in the way
    product.unions = [Union(("part", "base"), "contact", {"gripper": 1.0}),
                      Union(("cover", "base"), "contact", {"gripper": 1.0})]
    product.fasteners = [Fastener("s", fastens=["cover", "base"], costs={"screwdriver": 5.0},
                                  pose=Pose((0.62, 0.1, 0.1025)))]

    def plan(p):
        table, offenders = costs.planning_tables_for(p, lambda o: relevant_pairs(p, "part", offenders=o))
        return plan_optimal(p, "part", table, offenders=offenders), offenders

    flat = product.copy()
    flat.servo.geometry = False
    cheap, none = plan(flat)
    assert none == {} and cheap.removal_order == ["part"]
    shaped, offenders = plan(product)
    assert list(offenders[("part", "gripper")]) == ["cover"]
    assert [(s.action, s.item) for s in shaped.steps] == [
        ("unfasten", "s"), ("separate", "cover"), ("extract", "cover"), ("separate", "part"), ("extract", "part")]
    assert shaped.total_cost > cheap.total_cost
    [note] = offender_notes(product, shaped, offenders)
    assert note.startswith("part with gripper (step 4) needs cover out first (step 3): the camera's view")


def test_separating_axis_depths_equal_coal_on_random_segments_and_boxes():
    import coal

    rng = np.random.default_rng(11)
    n_deep = 0
    for _ in range(300):
        h = rng.uniform(0.005, 0.2, 3)
        a, b = rng.uniform(-0.25, 0.25, (2, 3))
        depth = float(geo.segment_box_depths(a[None], b[None], h[None])[0])
        seg, Ts = geo._segment(a, b)
        d = coal.distance(seg, geo._tf(Ts), coal.Box(*(2 * h)), geo._tf(np.eye(4)),
                          coal.DistanceRequest(), coal.DistanceResult())
        if d < 0:
            n_deep += 1
            assert depth == pytest.approx(-d, abs=1e-7)
        else:
            assert depth <= 1e-9
    assert n_deep > 50


def test_cylinder_and_sphere_obstacles_go_through_coal(checks):
    # a disc over the part hides it; a ball beside the path does not
    product = _free_camera_product([("disc", (0.5, 0.0, 0.1), Shape("cylinder", radius=0.15, length=0.004)),
                                    ("ball", (0.8, -0.2, 0.1), Shape("sphere", radius=0.03))])
    trajs, offs = _run(product)
    [o] = offs[("part", "gripper")]
    assert (o.item, o.occludes, o.collides) == ("disc", geo.Occlusion(0, 0), None)
    # the ball: its distance to every line of sight, by the closed form, stays > its radius
    traj = trajs[("part", "gripper")]
    centre = np.array([0.8, -0.2, 0.1])
    for c in traj.camera_poses[:, :3, 3]:
        for p in _points(product):
            u = np.clip((centre - c) @ (p - c) / ((p - c) @ (p - c)), 0, 1)
            assert np.linalg.norm(c + u * (p - c) - centre) > 0.03


def test_the_culls_change_nothing_brute_force_on_random_boxes(checks):
    """Every sample × feature × obstacle by the plain-Python depths above, against the
    culled, batched checks, on boxes strewn round the parts and the camera paths."""
    rng = np.random.default_rng(5)
    boxes = []
    for i in range(18):
        xyz = (0.5 + rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.03, 0.35))
        size = tuple(rng.uniform(0.004, 0.05, 3))
        boxes.append((f"b{i}", xyz, Shape("box", size=size)))
    product = _free_camera_product(boxes, start=(0.1, -0.12, 0.55))
    for i, (oid, xyz, shape) in enumerate(boxes):
        product.component(oid).pose = Pose(xyz, tuple(rng.uniform(-1, 1, 3)))
    pairs = [("part", "gripper"), ("b0", "gripper"), ("b1", "gripper")]
    trajs = costs.compute_trajectories(product, pairs)
    offs = costs.compute_offenders(product, trajs)
    n_found = 0
    for pair in pairs:
        traj = trajs[pair]
        points = _points(product, pair[0])
        expected = {}
        for oid, _xyz, shape in boxes:
            if oid == pair[0]:
                continue
            pose = product.component(oid).pose.matrix()
            occ = _first_segment_hit(traj, points, pose, shape.size)
            col = next((k for k, P in enumerate(traj.camera_poses)
                        if box_box_penetration(P, geo.CAMERA_BOX, pose, shape.size) > T), None)
            if occ is not None or col is not None:
                expected[oid] = (occ, col)
        got = {o.item: ((o.occludes.sample, o.occludes.feature) if o.occludes else None,
                        o.collides.sample if o.collides else None) for o in offs[pair]}
        assert got == expected
        n_found += len(expected)
    assert n_found >= 4
