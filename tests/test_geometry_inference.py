"""Union inference (SPEC §6) on assemblies whose answer is known by hand, and on random
axis-aligned box assemblies against a closed-form computation written here independently."""

import itertools
import math

import numpy as np
import pytest
import trimesh

from disasm_gui.core.geometry import inference
from disasm_gui.core.product.model import (
    Component, Fastener, GeometrySettings, Pose, Product, Shape, Tool, Union,
)

T = 0.001


def C(item_id, size, xyz, rpy=(0, 0, 0), extract=None):
    return Component(item_id, pose=Pose(tuple(xyz), tuple(rpy)), shape=Shape("box", tuple(size)), extract=extract)


def product(components, fasteners=(), unions=()):
    return Product(tools=[Tool("g")], components=list(components), fasteners=list(fasteners),
                   unions=list(unions), geometry=GeometrySettings(T))


def contacts(r):
    return {frozenset((a, b)) for a, b, _ in r.contacts}


def closures(r):
    return {(c.closer, c.closed, None if c.routes is None else tuple(c.routes)) for c in r.closures}


DOWN = {"down": (0, 0, -1)}
UP_SIDE = {"up": (0, 0, 1), "side": (1, 0, 0)}


def lid_box_part():
    """An open box (floor and four walls) with a part inside on the floor and a lid on top.
    The floor leaves downwards (it is the base that stays on the table)."""
    return product([
        C("lid", (0.20, 0.20, 0.01), (0, 0, 0.105)),
        C("part", (0.05, 0.05, 0.05), (0, 0, 0.035)),
        C("floor", (0.20, 0.20, 0.01), (0, 0, 0.005), extract=DOWN),
        C("wall_n", (0.20, 0.01, 0.09), (0, 0.095, 0.055)),
        C("wall_s", (0.20, 0.01, 0.09), (0, -0.095, 0.055)),
        C("wall_e", (0.01, 0.18, 0.09), (0.095, 0, 0.055)),
        C("wall_w", (0.01, 0.18, 0.09), (-0.095, 0, 0.055)),
    ])


def test_lid_on_a_box_with_a_part_inside():
    r = inference.infer(lid_box_part())
    walls = ("wall_n", "wall_s", "wall_e", "wall_w")
    expected_contacts = {frozenset(("part", "floor"))}
    expected_contacts |= {frozenset(("lid", w)) for w in walls} | {frozenset(("floor", w)) for w in walls}
    expected_contacts |= {frozenset(p) for p in itertools.product(("wall_n", "wall_s"), ("wall_e", "wall_w"))}
    assert contacts(r) == expected_contacts
    # the part and every wall come out upwards through the lid only; lid and floor are free
    assert closures(r) == {("lid", "part", None)} | {("lid", w, None) for w in walls}
    assert r.free["lid"] == ["z"] and r.free["floor"] == ["down"] and r.free["part"] == []
    assert r.overlaps == []


def test_a_stack_every_part_above_blocks():
    p = product([
        C("a", (0.1, 0.1, 0.02), (0, 0, 0.01)),
        C("b", (0.1, 0.1, 0.02), (0, 0, 0.03)),
        C("c", (0.05, 0.05, 0.02), (0.02, 0.02, 0.05)),
    ])
    r = inference.infer(p)
    assert contacts(r) == {frozenset("ab"), frozenset("bc")}
    assert closures(r) == {("b", "a", None), ("c", "a", None), ("c", "b", None)}
    assert r.free == {"a": [], "b": [], "c": ["z"]}
    d = dict(((a, b), dist) for a, b, dist in r.contacts)
    assert d[("a", "b")] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("gap, touching", [(0.0, True), (0.5 * T, True), (0.99 * T, True), (2 * T, False), (1.5 * T, False)])
def test_side_by_side_touching_and_apart(gap, touching):
    p = product([C("a", (0.1, 0.1, 0.1), (0, 0, 0.05)), C("b", (0.1, 0.1, 0.1), (0.1 + gap, 0, 0.05))])
    r = inference.infer(p)
    assert (contacts(r) == {frozenset("ab")}) is touching
    if touching:
        assert r.contacts[0][2] == pytest.approx(gap, abs=1e-9)
    assert r.closures == [] and r.overlaps == []


def test_free_sideways_but_blocked_upward():
    p = product([
        C("part", (0.05, 0.05, 0.05), (0, 0, 0.025), extract=UP_SIDE),
        C("roof", (0.2, 0.2, 0.01), (0, 0, 0.1)),
    ])
    r = inference.infer(p)
    assert r.blockers["part"] == {"up": ["roof"], "side": []}
    assert r.free["part"] == ["side"]
    assert closures(r) == set()


def test_two_routes_and_a_closer_on_both():
    # the part leaves up or sideways (+x); the roof is in the way up, the door sideways, and
    # the hood, a plank at 45° over the part's upper right edge, is in both ways
    p = product([
        C("part", (0.05, 0.05, 0.05), (0, 0, 0.025), extract=UP_SIDE),
        C("roof", (0.05, 0.05, 0.01), (0, 0, 0.2)),
        C("door", (0.01, 0.05, 0.05), (0.15, 0, 0.025)),
        C("hood", (0.1, 0.05, 0.02), (0.045, 0, 0.07), rpy=(0, math.pi / 4, 0)),
    ])
    r = inference.infer(p)
    assert r.blockers["part"] == {"up": ["roof", "hood"], "side": ["door", "hood"]}
    assert r.overlaps == [] and r.contacts == []
    assert {c for c in closures(r) if c[1] == "part"} == {
        ("roof", "part", ("up",)), ("door", "part", ("side",)), ("hood", "part", None)}
    written = {u.label() for u in r.unions()}
    assert "roof → part [up]" in written and "hood → part" in written


def test_a_screw_through_two_plates_fastens_both():
    screw = Fastener("screw", pose=Pose((0, 0, 0.01)), shape=Shape("cylinder", radius=0.002, length=0.03))
    p = product([
        C("top", (0.1, 0.1, 0.01), (0, 0, 0.015)),
        C("bottom", (0.1, 0.1, 0.01), (0, 0, 0.005), extract=DOWN),
        C("far", (0.1, 0.1, 0.01), (0.3, 0, 0.005)),
    ], [screw])
    r = inference.infer(p)
    assert r.fastens == {"screw": ["top", "bottom"]}
    assert r.overlaps == []  # a fastener may pass through what it fastens
    assert contacts(r) == {frozenset(("top", "bottom"))}


def test_overlap_at_rest_is_reported_with_its_depth():
    p = product([C("a", (0.1, 0.1, 0.1), (0, 0, 0)), C("b", (0.1, 0.1, 0.1), (0.07, 0, 0))])
    r = inference.infer(p)
    assert [(a, b) for a, b, _ in r.overlaps] == [("a", "b")]
    assert r.overlaps[0][2] == pytest.approx(0.03, abs=1e-9)
    shallow = product([C("a", (0.1, 0.1, 0.1), (0, 0, 0)), C("b", (0.1, 0.1, 0.1), (0.0995, 0, 0))])
    assert inference.infer(shallow).overlaps == []  # 0.5 mm <= T


@pytest.mark.parametrize("mover, blocker, blocked", [(0.5 * T, 0.05, True), (0.05, 0.5 * T, True),
                                                     (0.5 * T, 0.5 * T, False), (1.2 * T, 1.2 * T, True)])
def test_thin_parts_are_not_stepped_over(mover, blocker, blocked):
    # a part sweeping up through a sheet 0.3 m above, one of them thinner than T: at the
    # deepest, the smallest separating translation is the thicker one's depth, far above T.
    # Two sheets both thinner than T never penetrate by more than T: not blocked.
    p = product([
        C("part", (0.05, 0.05, mover), (0, 0, mover / 2)),
        C("sheet", (0.2, 0.2, blocker), (0, 0, 0.3)),
    ])
    assert (closures(inference.infer(p)) == {("sheet", "part", None)}) is blocked


@pytest.mark.parametrize("overlap, blocked", [(1.5 * T, True), (0.5 * T, False), (1.01 * T, True), (0.99 * T, False)])
def test_a_grazing_blocker_blocks_when_it_overlaps_the_path_by_more_than_T(overlap, blocked):
    # the roof overhangs the part's path by ``overlap``: pushed sideways by that much, they part
    p = product([
        C("part", (0.05, 0.05, 0.05), (0, 0, 0.025)),
        C("roof", (0.2, 0.2, 0.01), (0.025 + 0.1 - overlap, 0, 0.3)),
    ])
    assert (closures(inference.infer(p)) == {("roof", "part", None)}) is blocked


def test_rotated_items():
    # a wall standing on edge (rotated 90° about x) and a part whose extraction is item +z,
    # turned by roll -90° so it points to world +y, towards the wall
    p = product([
        C("part", (0.04, 0.04, 0.04), (0, 0, 0.02), rpy=(-math.pi / 2, 0, 0)),
        C("wall", (0.2, 0.1, 0.01), (0, 0.1, 0.05), rpy=(math.pi / 2, 0, 0), extract={"up": (0, 1, 0)}),
        C("lid", (0.2, 0.2, 0.01), (0, 0, 0.2)),
    ])
    r = inference.infer(p)
    # the part is blocked towards +y by the wall; the wall's item +y is world +z: the lid
    assert closures(r) == {("wall", "part", None), ("lid", "wall", None)}
    assert r.blockers["part"] == {"z": ["wall"]} and r.blockers["wall"] == {"up": ["lid"]}
    # a yaw of 30° moves a box's corner out to touch its neighbour
    q = product([C("a", (0.1, 0.1, 0.1), (0, 0, 0)), C("b", (0.1, 0.1, 0.1), (0.05 + 0.05 * (math.cos(math.pi / 6) + math.sin(math.pi / 6)) + 0.0005, 0, 0), rpy=(0, 0, math.pi / 6))])
    assert contacts(inference.infer(q)) == {frozenset("ab")}


def test_meshes_and_primitives_give_the_same_result(tmp_path):
    base = lid_box_part()
    meshed = base.copy()
    for c in meshed.components:
        if c.id in ("lid", "wall_e"):
            m = trimesh.creation.box(extents=[v * 1000 for v in c.shape.size])  # in mm
            m.export(str(tmp_path / f"{c.id}.stl"))
            c.shape = Shape("mesh", mesh=f"{c.id}.stl", scale=0.001)
    a = inference.infer(base)
    b = inference.infer(meshed, base_dir=tmp_path)
    assert contacts(a) == contacts(b) and closures(a) == closures(b) and a.free == b.free


def test_cylinder_in_a_cup_of_boxes():
    # a cylinder standing between four blocks comes out upwards; a sphere on top blocks it
    p = product([
        Component("pin", pose=Pose((0, 0, 0.05)), shape=Shape("cylinder", radius=0.01, length=0.1)),
        Component("ball", pose=Pose((0, 0, 0.13)), shape=Shape("sphere", radius=0.009)),
        C("block", (0.1, 0.1, 0.1), (0.06, 0, 0.05)),
    ])
    r = inference.infer(p)
    assert contacts(r) == {frozenset(("pin", "block"))}  # 0.06 - 0.05 = 0.01 = radius: touching
    assert closures(r) == {("ball", "pin", None)}


# --------------------------------------------------------------------------------------------
# Comparing and applying
# --------------------------------------------------------------------------------------------
def test_apply_keeps_the_file_and_adds_suggestions_without_costs():
    p = product(
        [C("a", (0.1, 0.1, 0.02), (0, 0, 0.01)), C("b", (0.1, 0.1, 0.02), (0, 0, 0.03)), C("z", (0.1, 0.1, 0.1), (1, 1, 1))],
        unions=[Union(("b", "a"), "contact", {"g": 2.0}),
                Union(("b", "a"), "closure", {"g": 0.5}, "weird"),
                Union(("a", "z"), "contact", {"g": 1.0})],
    )
    r = inference.infer(p)
    d = inference.differences(p, r)
    assert d["new_unions"] == []
    assert [i for i, _ in d["unions_not_inferred"]] == [2]
    assert [i for i, _, _ in d["route_differs"]] == [1]
    out = inference.apply(p, r)
    assert out.unions == p.unions  # kept as they were: costs and route
    p.unions = p.unions[2:]
    out = inference.apply(p, r)
    assert [(u.between, u.kind, u.costs, u.route) for u in out.unions[1:]] == [
        (("a", "b"), "contact", {}, None), (("b", "a"), "closure", {}, None)]
    assert inference.uncosted_unions(out) == [1, 2]


def test_apply_adds_fastened_components_and_keeps_the_fastens_list():
    screw = Fastener("s", fastens=["far"], pose=Pose((0, 0, 0.01)), shape=Shape("cylinder", radius=0.002, length=0.03))
    p = product([C("top", (0.1, 0.1, 0.01), (0, 0, 0.015)), C("far", (0.1, 0.1, 0.01), (0.3, 0, 0.005))], [screw])
    r = inference.infer(p)
    d = inference.differences(p, r)
    assert d["new_fastens"] == {"s": ["top"]} and d["fastens_not_inferred"] == {"s": ["far"]}
    assert inference.apply(p, r).fastener("s").fastens == ["far", "top"]


def test_components_without_shapes_are_left_out():
    p = product([C("a", (0.1, 0.1, 0.1), (0, 0, 0)), Component("ghost", pose=Pose((0, 0, 0)))],
                unions=[Union(("a", "ghost"), "contact", {"g": 1.0})])
    r = inference.infer(p)
    assert r.components == ["a"]
    assert inference.differences(p, r)["unions_not_inferred"] == []  # not checkable


# --------------------------------------------------------------------------------------------
# Random axis-aligned boxes against a closed form of SPEC §6
# --------------------------------------------------------------------------------------------
AXES = {"px": (1, 0, 0), "nx": (-1, 0, 0), "py": (0, 1, 0), "ny": (0, -1, 0), "pz": (0, 0, 1), "nz": (0, 0, -1)}
QUARTER_TURNS = [(0, 0, 0), (0, 0, math.pi / 2), (math.pi / 2, 0, 0), (0, math.pi / 2, 0), (0, 0, math.pi), (math.pi / 2, 0, math.pi / 2)]


def rot(rpy):
    from disasm_gui.core.product.model import rpy_matrix
    return np.round(rpy_matrix(rpy))  # quarter turns: an exact signed permutation


def closed_form(boxes, T):
    """boxes: id -> (centre, half sizes in world, {label: world axis unit vector}).
    Returns contacts, overlaps, closures, free per SPEC §6 with the exact box formulas."""
    ids = list(boxes)
    lo = np.min([c - h for c, h, _ in boxes.values()], axis=0)
    hi = np.max([c + h for c, h, _ in boxes.values()], axis=0)
    cont, over = set(), set()
    for a, b in itertools.combinations(ids, 2):
        ca, ha, _ = boxes[a]
        cb, hb, _ = boxes[b]
        gap = np.maximum(0, np.abs(cb - ca) - ha - hb)
        if np.linalg.norm(gap) <= T:
            cont.add(frozenset((a, b)))
        if np.all(ha + hb - np.abs(cb - ca) > T):
            over.add(frozenset((a, b)))
    clos, free = set(), {}
    for b in ids:
        cb, hb, dirs = boxes[b]
        blocked = {}
        for label, d in dirs.items():
            k = int(np.argmax(np.abs(d)))
            sign = d[k]
            S = (hi[k] - (cb[k] - hb[k])) if sign > 0 else ((cb[k] + hb[k]) - lo[k])
            blocked[label] = []
            for a in ids:
                if a == b:
                    continue
                ca, ha, _ = boxes[a]
                x = (cb[k] - ca[k]) * sign  # centre offset along the motion, growing with s
                others = [ha[i] + hb[i] - abs(cb[i] - ca[i]) for i in range(3) if i != k]
                # sup over s in (0, S] of ha+hb-|x+s|: nearest approach of |x+s| to 0
                nearest = 0.0 if 0 < -x <= S else (abs(x) if -x <= 0 else abs(x + S))
                if min(min(others), ha[k] + hb[k] - nearest) > T:
                    blocked[label].append(a)
        free[b] = [label for label in dirs if not blocked[label]]
        if free[b]:
            continue
        for a in ids:
            along = [label for label in dirs if a in blocked[label]]
            if along:
                clos.add((a, b, None if len(along) == len(dirs) else tuple(along)))
    return cont, over, clos, free


@pytest.mark.parametrize("seed", range(12))
def test_random_box_assemblies_match_the_closed_form(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 9))
    comps, boxes = [], {}
    for i in range(n):
        size = rng.integers(1, 6, 3) * 0.01
        centre = rng.integers(0, 12, 3) * 0.01 + (size / 2)  # on a 1 cm grid: touching is exact
        rpy = QUARTER_TURNS[int(rng.integers(len(QUARTER_TURNS)))]
        R = rot(rpy)
        labels = list(rng.choice(list(AXES), size=int(rng.integers(1, 4)), replace=False))
        extract = {lab: AXES[lab] for lab in labels}
        # the file gives item-frame size and directions: undo the turn
        item_size = np.abs(R.T @ size)
        comps.append(Component(f"c{i}", pose=Pose(tuple(centre), rpy), shape=Shape("box", tuple(item_size)),
                               extract={lab: tuple(R.T @ np.array(d, dtype=float)) for lab, d in extract.items()}))
        boxes[f"c{i}"] = (centre, size / 2, {lab: np.array(d, dtype=float) for lab, d in extract.items()})
    r = inference.infer(product(comps))
    cont, over, clos, free = closed_form(boxes, T)
    assert contacts(r) == cont
    assert {frozenset((a, b)) for a, b, _ in r.overlaps} == over
    assert closures(r) == clos
    assert r.free == free


def test_the_random_cases_are_not_trivial():
    """The closed-form comparison above sees contacts, overlaps, closures with and without
    routes over its seeds (else it would test little)."""
    seen = {"contact": 0, "overlap": 0, "route": 0, "no_route": 0}
    for seed in range(12):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(4, 9))
        boxes = {}
        for i in range(n):
            size = rng.integers(1, 6, 3) * 0.01
            centre = rng.integers(0, 12, 3) * 0.01 + (size / 2)
            R = rot(QUARTER_TURNS[int(rng.integers(len(QUARTER_TURNS)))])
            labels = list(rng.choice(list(AXES), size=int(rng.integers(1, 4)), replace=False))
            boxes[f"c{i}"] = (centre, size / 2, {lab: np.array(AXES[lab], dtype=float) for lab in labels})
        cont, over, clos, _ = closed_form(boxes, T)
        seen["contact"] += len(cont)
        seen["overlap"] += len(over)
        seen["route"] += sum(1 for c in clos if c[2] is not None)
        seen["no_route"] += sum(1 for c in clos if c[2] is None)
    assert all(v > 0 for v in seen.values()), seen
