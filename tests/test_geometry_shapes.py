"""core.geometry.shapes and meshes against closed forms (boxes, spheres) and by hand."""

import numpy as np
import pytest
import trimesh

from disasm_gui.core.geometry import meshes, shapes
from disasm_gui.core.geometry.meshes import MeshError, read_mesh
from disasm_gui.core.product.model import Component, Fastener, Pose, Product, Shape, pose_matrix


def box(item_id, size, xyz, rpy=(0, 0, 0)):
    return shapes.item_geometry(item_id, Shape("box", tuple(size)), pose_matrix(xyz, rpy))


def sphere(item_id, r, xyz):
    return shapes.item_geometry(item_id, Shape("sphere", radius=r), pose_matrix(xyz, (0, 0, 0)))


def aabb_distance(ca, ha, cb, hb):
    gap = np.maximum(0.0, np.abs(np.subtract(cb, ca)) - (np.add(ha, hb)))
    return float(np.linalg.norm(gap))


def aabb_penetration(ca, ha, cb, hb):
    overlap = np.add(ha, hb) - np.abs(np.subtract(cb, ca))
    return float(overlap.min()) if np.all(overlap > 0) else 0.0


def test_the_brief_example_two_boxes_0_08_apart_penetrate_by_0_02():
    a = box("a", (0.1, 0.1, 0.1), (0, 0, 0))
    b = box("b", (0.1, 0.1, 0.1), (0.08, 0, 0))
    assert shapes.penetration(a, b) == pytest.approx(0.02, abs=1e-9)
    assert shapes.distance(a, b) == 0.0


def test_random_axis_aligned_boxes_match_the_closed_forms():
    rng = np.random.default_rng(7)
    for _ in range(300):
        sa, sb = rng.uniform(0.01, 0.2, 3), rng.uniform(0.01, 0.2, 3)
        ca, cb = rng.uniform(-0.15, 0.15, 3), rng.uniform(-0.15, 0.15, 3)
        a, b = box("a", sa, ca), box("b", sb, cb)
        assert shapes.distance(a, b) == pytest.approx(aabb_distance(ca, sa / 2, cb, sb / 2), abs=1e-7)
        assert shapes.penetration(a, b) == pytest.approx(aabb_penetration(ca, sa / 2, cb, sb / 2), abs=1e-7)


def test_spheres_match_the_closed_forms():
    rng = np.random.default_rng(3)
    for _ in range(100):
        ra, rb = rng.uniform(0.01, 0.1, 2)
        ca, cb = rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.1, 0.1, 3)
        a, b = sphere("a", ra, ca), sphere("b", rb, cb)
        d = np.linalg.norm(cb - ca) - ra - rb
        assert shapes.distance(a, b) == pytest.approx(max(0.0, d), abs=1e-7)
        assert shapes.penetration(a, b) == pytest.approx(max(0.0, -d), abs=1e-6)


def test_sphere_near_a_box_corner_is_at_the_euclidean_distance():
    a = box("a", (0.2, 0.2, 0.2), (0, 0, 0))
    s = sphere("s", 0.05, (0.2, 0.25, 0.1))
    corner_gap = np.linalg.norm([0.1, 0.15, 0.0]) - 0.05
    assert shapes.distance(a, s) == pytest.approx(corner_gap, abs=1e-7)


def test_rotated_box_penetration_by_hand():
    # b turned 45° about z: its corner reaches sqrt(2)·0.05 from its centre along x.
    a = box("a", (0.1, 0.1, 0.1), (0, 0, 0))
    b = box("b", (0.1, 0.1, 0.1), (0.12, 0, 0), (0, 0, np.pi / 4))
    reach = 0.05 * np.sqrt(2)
    assert shapes.penetration(a, b) == pytest.approx(0.05 + reach - 0.12, abs=1e-6)


def test_world_aabb_of_primitives_is_tight(tmp_path):
    rng = np.random.default_rng(1)
    for kind in ("box", "cylinder", "sphere"):
        s = Shape("box", (0.1, 0.05, 0.02)) if kind == "box" else (
            Shape("cylinder", radius=0.03, length=0.1) if kind == "cylinder" else Shape("sphere", radius=0.04))
        for _ in range(10):
            m = pose_matrix(rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3))
            g = shapes.item_geometry("x", s, m)
            V, _ = shapes.triangles(s)
            W = V @ m[:3, :3].T + m[:3, 3]
            assert np.all(W >= g.lo - 1e-9) and np.all(W <= g.hi + 1e-9)
            # a tessellation reaches to within the sagitta of its true box
            assert np.allclose(W.min(axis=0), g.lo, atol=2e-3) and np.allclose(W.max(axis=0), g.hi, atol=2e-3)


def write_box_stl(path, size, centre=(0, 0, 0)):
    m = trimesh.creation.box(extents=size)
    m.apply_translation(centre)
    m.export(str(path))
    return path


def test_a_box_mesh_gives_the_primitive_box_distances(tmp_path):
    write_box_stl(tmp_path / "b.stl", (0.1, 0.06, 0.02))
    prim = Shape("box", (0.1, 0.06, 0.02))
    mesh = Shape("mesh", mesh="b.stl")
    other = box("o", (0.05, 0.05, 0.05), (0.09, 0.01, 0.0), (0.1, 0.2, 0.3))
    m = pose_matrix((0.0, 0.0, 0.0), (0.3, -0.2, 0.5))
    gp = shapes.item_geometry("p", prim, m)
    gm = shapes.item_geometry("m", mesh, m, base_dir=tmp_path)
    assert shapes.penetration(gm, other) == pytest.approx(shapes.penetration(gp, other), abs=1e-7)
    other.tf = shapes.transform(pose_matrix((0.3, 0.0, 0.0), (0, 0, 0)))
    assert shapes.distance(gm, other) == pytest.approx(shapes.distance(gp, other), abs=1e-7)
    assert np.allclose(gm.lo, gp.lo) and np.allclose(gm.hi, gp.hi)


def test_mesh_scale_and_bodies(tmp_path):
    a = trimesh.creation.box(extents=(10, 10, 10))
    b = trimesh.creation.box(extents=(10, 10, 10))
    b.apply_translation((30, 0, 0))
    trimesh.util.concatenate([a, b]).export(str(tmp_path / "two.stl"))
    s = Shape("mesh", mesh="two.stl", scale=0.001)
    pieces = shapes.coal_pieces(s, tmp_path)
    assert len(pieces) == 2
    g = shapes.item_geometry("two", s, np.eye(4), tmp_path)
    assert np.allclose(g.lo, (-0.005, -0.005, -0.005)) and np.allclose(g.hi, (0.035, 0.005, 0.005))
    # a cube sitting in the gap between the two bodies touches neither body's hull
    mid = box("mid", (0.01, 0.01, 0.01), (0.015, 0, 0))
    assert shapes.distance(g, mid) == pytest.approx(0.005, abs=1e-7)
    assert shapes.penetration(g, mid) == 0.0


def test_read_mesh_errors_are_one_line_mesh_errors(tmp_path):
    with pytest.raises(MeshError, match="not found"):
        read_mesh(tmp_path / "nope.stl")
    (tmp_path / "bad.stl").write_bytes(b"solid x\nfacet garbage\n\x00\x01\x02")
    with pytest.raises(MeshError) as e:
        read_mesh(tmp_path / "bad.stl")
    assert "\n" not in str(e.value)
    (tmp_path / "empty.obj").write_text("# nothing here\n")
    with pytest.raises(MeshError, match="no triangles|cannot read"):
        read_mesh(tmp_path / "empty.obj")
    (tmp_path / "x.xyz").write_text("1 2 3\n")
    with pytest.raises(MeshError, match="unknown format"):
        read_mesh(tmp_path / "x.xyz")
    assert issubclass(MeshError, ValueError)


def test_a_flat_mesh_is_an_error_not_a_crash(tmp_path):
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    F = np.array([[0, 1, 2], [0, 2, 3]])
    trimesh.Trimesh(V, F, process=False).export(str(tmp_path / "flat.stl"))
    with pytest.raises(MeshError, match="no volume"):
        shapes.coal_pieces(Shape("mesh", mesh="flat.stl"), tmp_path)


def test_read_mesh_cache_follows_the_file(tmp_path):
    p = write_box_stl(tmp_path / "c.stl", (1, 1, 1))
    V1, F1 = read_mesh(p)
    assert read_mesh(p)[0] is V1  # cached
    assert not V1.flags.writeable
    V2, _ = read_mesh(p, scale=2.0)
    assert np.allclose(np.ptp(V2, axis=0), 2.0)
    import os
    write_box_stl(p, (3, 3, 3))
    os.utime(p, ns=(os.stat(p).st_mtime_ns + 10**9,) * 2)
    assert np.allclose(np.ptp(read_mesh(p)[0], axis=0), 3.0)


def test_connected_bodies_of_a_chain_of_triangles():
    n = 500  # a strip of triangles: one body, whatever its length
    V = np.zeros((n + 2, 3))
    F = np.array([[i, i + 1, i + 2] for i in range(n)])
    assert len(meshes.connected_bodies(V, F)) == 1
    F2 = np.vstack([F, F + n + 2])
    bodies = meshes.connected_bodies(np.zeros((2 * n + 4, 3)), F2)
    assert [len(b) for b in bodies] == [n, n]


def test_item_geometries_needs_shape_and_pose():
    p = Product(components=[
        Component("a", pose=Pose((0, 0, 0)), shape=Shape("box", (0.1, 0.1, 0.1))),
        Component("no_pose", shape=Shape("box", (0.1, 0.1, 0.1))),
        Component("no_shape", pose=Pose((0, 0, 0))),
    ], fasteners=[Fastener("f", pose=Pose((0, 0, 0.05)), shape=Shape("cylinder", radius=0.002, length=0.01))])
    g = shapes.item_geometries(p)
    assert list(g) == ["a", "f"]
    assert g["f"].kind == "fastener"
    assert np.allclose(g["f"].lo, (-0.002, -0.002, 0.045))


def test_triangles_of_primitives_are_closed_and_centred():
    for s in (Shape("box", (0.1, 0.2, 0.3)), Shape("cylinder", radius=0.05, length=0.2), Shape("sphere", radius=0.1)):
        V, F = shapes.triangles(s)
        m = trimesh.Trimesh(V, F)
        assert m.is_watertight
        assert np.allclose(V.min(axis=0) + V.max(axis=0), 0.0, atol=1e-9)
