"""The compiled SPEC §7 checks (checkkernel.py) against the references: their forward
kinematics against Pinocchio (UR5, Panda and a URDF that is neither), their candidate lists
against a plain enumeration, and their offenders against the numpy checks of offenders.py
(which tests/test_offenders.py checks against hand-worked cases, brute force and Coal) on
random sweeps and on the bundled products."""

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
import trimesh

from disasm_gui.core.loading import load_product
from disasm_gui.core.product.model import Component, Pose, Product, Robot, Shape
from disasm_gui.core.product.moves import all_pairs
from disasm_gui.core.servo import checkkernel, costs
from disasm_gui.core.servo import offenders as geo
from disasm_gui.core.servo.robot import build_robot, load_robot

from test_chain import ODD_HOME, ODD_URDF, PANDA_READY, UR5_HOME

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module", autouse=True)
def compiled():
    assert checkkernel.load(), "numba is a dependency: the compiled checks must load here"


def odd_robot_with_shapes():
    """test_chain's odd arm (a prismatic joint on an unaligned axis, negative and unaligned
    revolute axes, rotated origins, a branch) with a box, a cylinder or a sphere on each link."""
    text = ODD_URDF
    shapes = {
        "l1": '<box size="0.08 0.06 0.1"/>', "l2": '<cylinder radius="0.03" length="0.28"/>',
        "l3": '<box size="0.05 0.05 0.2"/>', "l4": '<sphere radius="0.04"/>',
        "l5": '<box size="0.04 0.07 0.05"/>', "l6": '<cylinder radius="0.025" length="0.06"/>',
        "side": '<sphere radius="0.03"/>',
    }
    for link, geometry in shapes.items():
        element = f'<collision><origin xyz="0.01 -0.02 0.05" rpy="0.3 0.1 -0.2"/><geometry>{geometry}</geometry></collision>'
        text = text.replace(f'<link name="{link}"/>', f'<link name="{link}">{element}</link>')
    assert text.count("<collision>") == len(shapes)
    return build_robot(text, Robot(urdf="odd.urdf", tip_frame="tool0", home=ODD_HOME,
                                   hand_eye=Pose((0.01, 0.0, 0.04), (0.0, 0.1, 0.2))), name="odd")


def arms():
    return {
        "ur5": load_robot(Robot(urdf="ur5", home=UR5_HOME)),
        "panda": load_robot(Robot(urdf="panda", home=PANDA_READY)),
        "odd": odd_robot_with_shapes(),
    }


@pytest.fixture(scope="module")
def robots():
    return arms()


# --------------------------------------------------------------------------------------
# forward kinematics


@pytest.mark.parametrize("name", ["ur5", "panda", "odd"])
def test_shape_centres_equal_pinocchio(robots, name):
    robot = robots[name]
    model, data = robot.model, robot.model.createData()
    model_k = checkkernel.joint_model(robot)
    assert model_k is not None
    rng = np.random.default_rng(21)
    Q = rng.uniform(-3, 3, size=(50, model.nq))
    joints = np.arange(model.njoints).repeat(2)  # two points per joint frame, the base's included
    points = rng.uniform(-0.2, 0.2, size=(joints.size, 3))
    got = checkkernel.shape_centres(model_k, Q, joints, points)
    for k, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        for s, (j, p) in enumerate(zip(joints, points)):
            want = data.oMi[int(j)].rotation @ p + data.oMi[int(j)].translation
            np.testing.assert_allclose(got[k, s], want, rtol=0, atol=1e-12)


def test_a_joint_the_kernel_does_not_model_leaves_the_numpy_checks():
    """A helical joint: no joint model; the sweep is the numpy one (joint_poses asks
    Pinocchio), and asking for the compiled one is an error."""
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    j2 = model.addJoint(j1, pin.JointModelHZ(0.01), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.2])), "j2")
    robot = SimpleNamespace(model=model, n=model.nq)
    assert checkkernel.joint_model(robot) is None
    link = geo.LinkShape("l2", j2, np.eye(4), None, -np.ones(3) * 0.01, np.ones(3) * 0.01)
    Q = np.array([[0.1, 0.2], [0.3, -0.4]])
    traj = SimpleNamespace(camera_poses=np.tile(np.eye(4), (2, 1, 1)), q=Q)
    sweep = geo.sweep_of([traj], [np.zeros((1, 3))], [link], robot)
    assert sweep.centres is None and sweep.shape_poses is not None
    data = model.createData()
    for k, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        np.testing.assert_allclose(sweep.shape_poses[k, 0], data.oMi[j2].homogeneous, atol=1e-12)
    with pytest.raises(ValueError):
        geo.sweep_of([traj], [np.zeros((1, 3))], [link], robot, compiled=True)


# --------------------------------------------------------------------------------------
# random sweeps: the compiled checks find what the numpy ones find


def _mesh_file(tmp_path, rng):
    """A mesh of three bodies (item frame): a box (its hull is its box: exact depths), an
    icosphere and a tetrahedron (Coal decides)."""
    box = trimesh.creation.box(extents=rng.uniform(0.02, 0.08, 3))
    ball = trimesh.creation.icosphere(subdivisions=1, radius=rng.uniform(0.01, 0.04))
    ball.apply_translation(rng.uniform(-0.08, 0.08, 3))
    tet = trimesh.Trimesh(rng.uniform(-0.04, 0.04, (4, 3)) + rng.uniform(-0.08, 0.08, 3),
                          [[0, 1, 2], [0, 3, 1], [1, 3, 2], [0, 2, 3]])
    path = tmp_path / f"m{rng.integers(1 << 30)}.obj"
    trimesh.util.concatenate([box, ball, tet]).export(str(path))
    return path


def _random_shape(rng, tmp_path, scale):
    kind = rng.choice(["box", "box", "cylinder", "sphere", "mesh"])
    if kind == "box":
        return Shape("box", size=tuple(rng.uniform(0.1, 1.0, 3) * scale))
    if kind == "cylinder":
        return Shape("cylinder", radius=float(rng.uniform(0.05, 0.5) * scale), length=float(rng.uniform(0.1, 1.0) * scale))
    if kind == "sphere":
        return Shape("sphere", radius=float(rng.uniform(0.05, 0.5) * scale))
    return Shape("mesh", mesh=str(_mesh_file(tmp_path, rng)), scale=float(rng.uniform(0.5, 2.0) * scale / 0.1))


def _random_sweep(rng, robot, J):
    """J trajectories: smooth random joint paths (or free camera paths) of 1 to 60 samples,
    each with 1 to 6 feature points about 0.3 m ahead of its last camera pose."""
    trajs, points = [], []
    for _ in range(J):
        n = int(rng.integers(1, 61))
        s = (1 - np.cos(np.linspace(0, math.pi, n))) / 2
        if robot is not None:
            qa = np.array(robot.home) + rng.uniform(-0.6, 0.6, robot.n)
            qb = qa + rng.uniform(-0.8, 0.8, robot.n)
            Q = qa + s[:, None] * (qb - qa)
            poses = np.array([robot.camera_pose(q) for q in Q])
        else:
            Q = None
            a, b = rng.uniform(-0.3, 0.3, (2, 3)) + (0.5, 0.0, 0.4)
            poses = np.tile(np.eye(4), (n, 1, 1))
            poses[:, :3, :3] = Pose((0, 0, 0), (math.pi, 0.1, 0.2)).matrix()[:3, :3]
            poses[:, :3, 3] = a + s[:, None] * (b - a)
        last = poses[-1]
        ahead = last[:3, 3] + 0.3 * last[:3, 2]
        points.append(ahead + rng.uniform(-0.04, 0.04, (int(rng.integers(1, 7)), 3)))
        trajs.append(SimpleNamespace(camera_poses=poses, q=Q))
    return trajs, points


def _random_obstacles(rng, tmp_path, trajs, points, robot, links, count):
    """Shapes where things happen: on random lines of sight (the last sample's, often: hidden
    at the goal only), at random link shapes' or camera positions, and anywhere nearby."""
    comps = []
    for i in range(count):
        j = int(rng.integers(len(trajs)))
        t = trajs[j]
        k = int(rng.integers(t.camera_poses.shape[0]))
        where = rng.choice(["sight", "goal", "link", "camera", "near"])
        scale = 0.05
        if where in ("sight", "goal"):
            if where == "goal":
                k = t.camera_poses.shape[0] - 1
            p = points[j][int(rng.integers(len(points[j])))]
            xyz = t.camera_poses[k, :3, 3] + rng.uniform(0.2, 0.8) * (p - t.camera_poses[k, :3, 3])
            scale = 0.02 if where == "goal" else 0.06
        elif where == "link" and links:
            s = links[int(rng.integers(len(links)))]
            from disasm_gui.core.servo.robotgeometry import joint_poses

            M = joint_poses(robot, t.q[k: k + 1])[0, s.joint] @ s.placement
            xyz = M[:3, 3] + rng.uniform(-0.08, 0.08, 3)
        elif where == "camera":
            xyz = t.camera_poses[k, :3, 3] + rng.uniform(-0.04, 0.04, 3)
        else:
            xyz = t.camera_poses[k, :3, 3] + rng.uniform(-0.1, 0.1, 3)
        shape = _random_shape(rng, tmp_path, scale)
        comps.append(Component(f"o{i}", pose=Pose(tuple(float(v) for v in xyz), tuple(rng.uniform(-3, 3, 3))), shape=shape))
    product = Product(name="random", components=comps)
    return geo.product_obstacles(product, str(tmp_path))


def _tally(results):
    n = {"occludes": 0, "collides": 0, "camera": 0}
    for row in results:
        for occ, col in row.values():
            n["occludes"] += occ is not None
            n["collides"] += col is not None and col.link != geo.CAMERA
            n["camera"] += col is not None and col.link == geo.CAMERA
    return n


@pytest.mark.parametrize("name", ["ur5", "panda", "odd", "free camera"])
def test_compiled_checks_equal_numpy_on_random_sweeps(robots, name, tmp_path):
    robot = robots.get(name)
    links = geo.robot_link_shapes(robot)
    rng = np.random.default_rng(sum(map(ord, name)))
    total = {"occludes": 0, "collides": 0, "camera": 0}
    loose = 0
    for round_ in range(6):
        trajs, points = _random_sweep(rng, robot, J=int(rng.integers(1, 9)))
        obstacles = _random_obstacles(rng, tmp_path, trajs, points, robot, links, count=int(rng.integers(5, 25)))
        loose += sum(not p.box for o in obstacles for p in o.parts)
        wanted = [[o for o in obstacles if rng.random() < 0.8] for _ in trajs]
        T = float(rng.choice([0.0, 0.001, rng.uniform(0, 0.01)]))
        fast = geo.sweep_of(trajs, points, links, robot, compiled=True)
        slow = geo.sweep_of(trajs, points, links, robot, compiled=False)
        assert fast.centres is not None and slow.shape_poses is not None
        got = geo.check_sweep(fast, links, wanted, T)
        want = geo.check_sweep(slow, links, wanted, T)
        assert got == want
        for key, n in _tally(want).items():
            total[key] += n
    # the sweeps are not trivial: every kind of hit happens, and Coal has parts to decide
    assert total["occludes"] >= 10 and total["camera"] >= 3 and loose >= 10
    if name != "free camera":
        assert total["collides"] >= 5


def test_the_mesh_pieces_are_exact_where_the_hull_is_its_box(tmp_path):
    rng = np.random.default_rng(4)
    product = Product(name="m", components=[
        Component("m", pose=Pose((0, 0, 0)), shape=Shape("mesh", mesh=str(_mesh_file(tmp_path, rng))))])
    [ob] = geo.product_obstacles(product, str(tmp_path))
    assert sorted(p.box for p in ob.parts) == [False, False, True]


# --------------------------------------------------------------------------------------
# more candidates than the first buffer holds


def test_collision_candidates_equal_a_plain_enumeration_past_the_buffer():
    rng = np.random.default_rng(8)
    K, S, M = 700, 3, 5
    centres = rng.uniform(-1, 1, (K, S, 3))
    radii = rng.uniform(0.05, 0.3, S)
    starts = np.array([0, 250, 250, 600, K])
    allowed = rng.random((4, M)) < 0.7
    olo = rng.uniform(-1, 0.3, (M, 3))
    ohi = olo + rng.uniform(0.3, 1.5, (M, 3))
    rows = checkkernel.collision_candidates(centres, radii, starts, allowed, olo, ohi)
    want = []
    for j in range(4):
        for m in range(M):
            if not allowed[j, m]:
                continue
            for k in range(starts[j], starts[j + 1]):
                for i in range(S):
                    if np.all(centres[k, i] - radii[i] <= ohi[m]) and np.all(centres[k, i] + radii[i] >= olo[m]):
                        want.append((m, k, i))
    assert len(want) > 1024
    assert rows.tolist() == [list(w) for w in want]


def test_many_unconfirmed_occlusion_candidates(tmp_path):
    """Lines of sight through a tall cylinder's box corner, outside the cylinder, at every
    sample: more candidates than the first buffer holds, all put to Coal; the cylinder's
    side hides the last feature only from late samples on. Compiled = numpy = brute force."""
    n = 400
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, 3] = np.c_[np.linspace(0.088, 0.02, n), np.full(n, 0.088), np.full(n, 0.5)]
    points = [np.array([[0.088, 0.088, -0.5], [0.089, 0.087, -0.5], [0.087, 0.089, -0.5], [0.086, 0.086, -0.5]])]
    trajs = [SimpleNamespace(camera_poses=poses, q=None)]
    product = Product(name="c", components=[Component("c", pose=Pose((0, 0, 0)), shape=Shape("cylinder", radius=0.1, length=0.6))])
    obstacles = geo.product_obstacles(product, str(tmp_path))
    sweeps = {c: geo.sweep_of(trajs, points, [], None, compiled=c) for c in (True, False)}
    got = {c: geo.check_sweep(s, [], [obstacles], 0.001) for c, s in sweeps.items()}
    assert got[True] == got[False]
    occ, col = got[True][0]["c"]
    assert col is None and occ is not None
    # brute force: the first (sample, feature) whose segment reaches into the cylinder by > T
    import coal

    cyl = obstacles[0].pieces[0]
    first = None
    for k in range(n):
        for f, p in enumerate(points[0]):
            seg, Ts = geo._segment(poses[k, :3, 3], p)
            d = coal.distance(seg, geo._tf(Ts), cyl, geo._tf(np.eye(4)), coal.DistanceRequest(), coal.DistanceResult())
            if -d > 0.001:
                first = (k, f)
                break
        if first:
            break
    assert first is not None and first[0] > 100 and (occ.sample, occ.feature) == first
    s = sweeps[True]
    part = obstacles[0].parts[0]
    lo, hi = part.lo, part.hi
    hits, rows = checkkernel.occlusions(
        s.camera_centres, s.starts, s.points, s.valid, np.ones((1, 1), bool), np.eye(3)[None], np.zeros((1, 3)),
        ((lo + hi) / 2)[None], ((hi - lo) / 2)[None], np.zeros((1, 3)), np.array([np.linalg.norm(hi - lo) / 2]),
        lo[None], hi[None], np.zeros(1, bool), 0.001)
    # every line of sight is deeper than T into the box: all of them, in order
    assert (hits == -1).all()
    assert rows[:, 2:].tolist() == [[k, f] for k in range(n) for f in range(4)]


# --------------------------------------------------------------------------------------
# the bundled products


@pytest.mark.parametrize("name", ["desktop_pc", "gear_pump"])
def test_compiled_checks_equal_numpy_on_the_bundled_products(name, monkeypatch):
    product = load_product(str(ROOT / "products" / f"{name}.yaml"))
    trajs = costs.compute_trajectories(product, all_pairs(product))
    fast = costs.compute_offenders(product, trajs)
    monkeypatch.setattr(checkkernel, "load", lambda: False)
    slow = costs.compute_offenders(product, trajs)
    assert fast == slow
    assert sum(1 for offs in fast.values() if offs) >= 3


def test_a_small_free_camera_sweep_does_not_import_numba():
    """Without the servo kernel (a free camera) a small sweep is checked by numpy: importing
    numba would cost more than it saves."""
    import subprocess
    import sys

    code = """
import sys
sys.path.insert(0, "tests")
from test_offenders import _free_camera_product
from disasm_gui.core.product.model import Shape
from disasm_gui.core.servo import costs
p = _free_camera_product([("cover", (0.5, 0.0, 0.1), Shape("box", size=(0.3, 0.3, 0.004)))])
offs = costs.compute_offenders(p, costs.compute_trajectories(p, [("part", "gripper")]))
print([o.item for o in offs[("part", "gripper")]], "numba" in sys.modules)
"""
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[-2] == "['cover'] False"
