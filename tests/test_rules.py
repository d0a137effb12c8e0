"""SPEC §2 state semantics in disasm_gui.core.planning.rules, checked on hand-built products against
values worked out by hand, and the per-removal tool/order optimisation against brute force."""

import itertools
import math
import random

import pytest

from disasm_gui.core.product.model import Component, Fastener, Product, Subassembly, Tool, Union
from disasm_gui.core.planning.plan import PlanState
from disasm_gui.core.planning.rules import (
    ROOT,
    PlanningError,
    Rules,
    best_separations,
    bits,
    explain_unreachable,
)


def pc_like():
    """cover/chassis shell; board subassembly M = {board, ram, fan, clip}; drive D = {cage, hdd}.

    cover closes board; ram is closed by cover (route side) or top (route top).
    """
    return Product(
        name="pc-like",
        tools=[Tool("sd", change_cost=3.0), Tool("gr", change_cost=2.0), Tool("su", change_cost=1.5)],
        components=[Component(c) for c in ("cover", "top", "chassis", "board", "ram", "fan", "cage", "hdd")],
        fasteners=[
            Fastener("s1", fastens=["cover", "chassis"], costs={"sd": 2.0}),
            Fastener("s2", fastens=["board", "chassis"], costs={"sd": 1.5}),
            Fastener("clip", fastens=["fan", "board"], costs={"gr": 1.0, "sd": 0.5}),
            Fastener("s3", fastens=["cage", "chassis"], costs={"sd": 1.0}),
        ],
        subassemblies=[
            Subassembly("M", members=["board", "ram", "fan", "clip"]),
            Subassembly("D", members=["cage", "hdd"]),
        ],
        unions=[
            Union(("cover", "chassis"), "contact", {"gr": 1.0, "su": 0.8}),
            Union(("top", "chassis"), "contact", {"gr": 1.0}),
            Union(("cover", "board"), "closure", {"gr": 0.3}),
            Union(("cover", "ram"), "closure", {"gr": 0.2}, route="side"),
            Union(("top", "ram"), "closure", {"gr": 0.2}, route="top"),
            Union(("board", "chassis"), "contact", {"gr": 1.5}),
            Union(("ram", "board"), "contact", {"gr": 0.6, "sd": 0.5}),
            Union(("fan", "board"), "contact", {"gr": 0.5}),
            Union(("cage", "chassis"), "contact", {"gr": 1.0}),
            Union(("hdd", "cage"), "contact", {"su": 0.7}),
            Union(("hdd", "board"), "contact", {"gr": 0.3}),
        ],
    )


def E_of(r, *ids):
    e = 0
    for x in ids:
        e |= 1 << r.item_index[x]
    return e


def F_of(r, *ids):
    m = 0
    for f in ids:
        m |= 1 << r.fastener_index[f]
    return m


def names(r, union_indices):
    return sorted(tuple(r.unions[k].between) for k in union_indices)


def test_holding_fasteners_and_inside():
    r = Rules(pc_like())
    holding = {x: sorted(r.fasteners[j] for j in r.holding_list[r.item_index[x]]) for x in r.items}
    assert holding["M"] == ["s2"]  # clip is below M: it moves with M
    assert holding["board"] == ["clip", "s2"]
    assert holding["fan"] == ["clip"]
    assert holding["cover"] == ["s1"]
    assert holding["D"] == ["s3"]
    assert holding["hdd"] == []
    assert sorted(r.items[c] for c in r.inside_list[r.item_index["M"]]) == ["board", "fan", "ram"]
    assert r.inside_list[r.item_index["cover"]] == (r.item_index["cover"],)


def test_workpiece_and_free():
    r = Rules(pc_like())
    i = r.item_index
    assert r.workpiece(0, i["board"]) == ROOT
    E = E_of(r, "M")
    assert r.workpiece(E, i["board"]) == i["M"]
    assert r.workpiece(E, i["cover"]) == ROOT
    E = E_of(r, "M", "board")
    assert r.workpiece(E, i["board"]) == i["board"]
    assert r.workpiece(E, i["ram"]) == i["M"]
    assert r.is_free(0, r.parent[i["cover"]])
    assert not r.is_free(0, r.parent[i["ram"]])
    assert r.is_free(E_of(r, "M"), r.parent[i["ram"]])


def test_open_unions_follow_workpieces():
    r = Rules(pc_like())
    i = r.item_index
    # M from the product: every union crossing M's border (both kinds), nothing inside M
    assert names(r, r.open_unions(i["M"], 0)) == [
        ("board", "chassis"), ("cover", "board"), ("cover", "ram"), ("hdd", "board"), ("top", "ram")]
    # once the cover and D are out, their unions with M are no longer open
    E = E_of(r, "cover", "D")
    assert names(r, r.open_unions(i["M"], E)) == [("board", "chassis"), ("top", "ram")]
    # ram from the extracted M: only its union with the board, which is in the same workpiece
    E = E_of(r, "cover", "top", "M")
    assert names(r, r.open_unions(i["ram"], E)) == [("ram", "board")]
    # hdd taken out of extracted D while M is still in: hdd-board crosses workpieces already
    E = E_of(r, "D")
    assert names(r, r.open_unions(i["hdd"], E)) == [("hdd", "cage")]


def test_closure_condition_with_routes():
    r = Rules(pc_like())
    i = r.item_index
    Fall = -1
    # M holds board (closed by cover) and ram (closed by cover/side or top/top)
    _o, why = r.removal(i["M"], 0, Fall)
    assert why == "closure"
    blocks = {(r.items[a], r.items[b], route) for a, b, route, _k in r.closure_blocks(i["M"], 0)}
    assert ("cover", "board", None) in blocks
    # cover out: board is free; ram has the side route (cover) satisfied
    assert r.removal(i["M"], E_of(r, "cover"), Fall)[1] is None
    # top out only: ram fine through route top, but board still closed by cover
    assert r.removal(i["M"], E_of(r, "top"), Fall)[1] == "closure"
    # ram itself from extracted M: the closers are outside ram; one route suffices
    assert r.removal(i["ram"], E_of(r, "cover", "M"), Fall)[1] is None
    # once M is out, ram's closers (cover, top) are in another workpiece whatever happened
    assert r.removal(i["ram"], E_of(r, "M"), Fall)[1] is None
    # a closer inside X does not count: remove a subassembly holding both closer and closed
    p = pc_like()
    p.subassemblies.append(Subassembly("shell", members=["cover", "top", "chassis", "s1"]))
    r2 = Rules(p)
    # cover and top are inside shell: only closers outside shell count, and there are none
    assert r2.closure_constraints[r2.item_index["shell"]] == ()
    # board's closer cover is outside M: still a constraint of M
    assert len(r2.closure_constraints[r2.item_index["M"]]) == 2


def test_route_needs_all_closers_of_one_label():
    p = Product(
        name="routes",
        tools=[Tool("g")],
        components=[Component(c) for c in ("a1", "a2", "b1", "x")],
        unions=[
            Union(("a1", "x"), "closure", {"g": 1.0}, route="r"),
            Union(("a2", "x"), "closure", {"g": 1.0}, route="r"),
            Union(("b1", "x"), "closure", {"g": 1.0}, route="s"),
        ],
    )
    r = Rules(p)
    x = r.item_index["x"]
    assert not r.closure_ok(x, 0)
    assert not r.closure_ok(x, E_of(r, "a1"))  # route r still has a2
    assert r.closure_ok(x, E_of(r, "a1", "a2"))
    assert r.closure_ok(x, E_of(r, "b1"))


def test_route_list_puts_the_closer_in_each_route():
    # SPEC §6: lid closes x along routes up and side; wall only along side; top only up.
    p = Product(
        name="route lists",
        tools=[Tool("g")],
        components=[Component(c) for c in ("lid", "wall", "top", "x")],
        unions=[
            Union(("lid", "x"), "closure", {"g": 1.0}, route=["up", "side"]),
            Union(("wall", "x"), "closure", {"g": 1.0}, route="side"),
            Union(("top", "x"), "closure", {"g": 1.0}, route=["up"]),
        ],
    )
    r = Rules(p)
    x = r.item_index["x"]
    # by hand: route up = {lid, top}, route side = {lid, wall}
    assert not r.closure_ok(x, 0)
    assert not r.closure_ok(x, E_of(r, "lid"))  # top blocks up, wall blocks side
    assert not r.closure_ok(x, E_of(r, "top", "wall"))  # lid is in both routes
    assert r.closure_ok(x, E_of(r, "lid", "top"))
    assert r.closure_ok(x, E_of(r, "lid", "wall"))
    blocks = {(r.items[a], route) for a, _b, route, _k in r.closure_blocks(x, E_of(r, "lid"))}
    assert blocks == {("top", "up"), ("wall", "side")}
    reasons = explain_unreachable(r, x, 0, 0)
    assert reasons == []  # lid and top can come out first
    assert "(routes up, side)" in r.describe_union(0)


def test_exclusions_and_servo_make_operations_impossible():
    p = pc_like()
    servo = {("cover", "gr"): math.inf, ("cover", "su"): 0.25, ("s1", "sd"): 0.5}
    r = Rules(p, servo, exclude_tools=["sd"], exclude_items=["s3", "hdd"])
    assert r.fcosts[r.fastener_index["s1"]] == {}  # sd excluded
    assert r.fcosts[r.fastener_index["s3"]] == {}
    k = [u.between for u in p.unions].index(("cover", "chassis"))
    assert r.union_costs(k, r.item_index["cover"]) == {r.tool_index["su"]: (0.8, 0.25)}
    assert r.item_excluded[r.item_index["hdd"]]
    assert r.removal(r.item_index["hdd"], E_of(r, "D"), -1) == (None, "excluded")
    r = Rules(p, servo)
    assert r.fcosts[r.fastener_index["s1"]] == {r.tool_index["sd"]: (2.0, 0.5)}
    with pytest.raises(PlanningError, match="no such tool"):
        Rules(p, exclude_tools=["hammer"])
    with pytest.raises(PlanningError, match="nope"):
        Rules(p, exclude_items=["nope"])


def test_state_bits_checks_the_state():
    r = Rules(pc_like())
    E, Fr, m = r.state_bits(PlanState(frozenset({"cover"}), frozenset({"s1"}), "gr"))
    assert E == E_of(r, "cover") and Fr == F_of(r, "s1") and m == r.tool_index["gr"]
    assert r.state_bits(None) == (0, 0, -1)
    with pytest.raises(PlanningError, match="board is extracted but its subassembly M"):
        r.state_bits(PlanState(frozenset({"board"}), frozenset({"s2", "clip"})))
    with pytest.raises(PlanningError, match="s1 holding it"):
        r.state_bits(PlanState(frozenset({"cover"}), frozenset()))
    with pytest.raises(PlanningError, match="clip is removed but its subassembly M"):
        r.state_bits(PlanState(frozenset(), frozenset({"clip"})))
    with pytest.raises(PlanningError, match="not a tool"):
        r.state_bits(PlanState(tool="laser"))


def test_fixpoint_reaches_what_any_order_reaches():
    r = Rules(pc_like())
    E, Fr = r.fixpoint(0, 0)
    assert E == (1 << len(r.items)) - 1  # everything can come out
    assert Fr == (1 << len(r.fasteners)) - 1
    r = Rules(pc_like(), exclude_items=["cover"])
    E, _ = r.fixpoint(0, 0)
    out = {r.items[i] for i in bits(E)}
    assert "M" not in out and "board" not in out and "cover" not in out
    assert {"top", "D", "cage", "hdd"} <= out


def test_explanations_name_what_blocks():
    r = Rules(pc_like(), exclude_tools=["sd"])
    reasons = explain_unreachable(r, r.item_index["ram"], 0, 0)
    text = "\n".join(reasons)
    assert "ram lies in subassembly M" in text
    assert "fastener s2" in text and "tool sd is excluded" in text
    r = Rules(pc_like(), exclude_items=["cover"])
    text = "\n".join(explain_unreachable(r, r.item_index["board"], 0, 0))
    assert "cover closes board" in text and "component cover is excluded" in text
    # two subassemblies whose closures block each other
    p = Product(
        name="deadlock",
        tools=[Tool("g")],
        components=[Component(c) for c in ("a", "d", "b", "c", "base")],
        subassemblies=[Subassembly("M1", members=["a", "d"]), Subassembly("M2", members=["b", "c"])],
        unions=[
            Union(("a", "b"), "closure", {"g": 1.0}),
            Union(("c", "d"), "closure", {"g": 1.0}),
            Union(("a", "base"), "contact", {"g": 1.0}),
        ],
    )
    r = Rules(p)
    text = "\n".join(explain_unreachable(r, r.item_index["a"], 0, 0))
    assert "block each other through closures" in text
    assert "subassembly M1" in text and "subassembly M2" in text
    assert "c closes d" in text and "a closes b" in text
    assert explain_unreachable(r, r.item_index["base"], 0, 0) == []
    # a union no tool can undo
    p.unions.append(Union(("base", "b"), "contact", {"g": 1.0}))
    r = Rules(p, {("base", "g"): math.inf})
    text = "\n".join(explain_unreachable(r, r.item_index["base"], 0, 0))
    assert "contact a–base" in text and "servo trajectory for base with g fails" in text


def _orders_brute_force(options, mounted, change):
    best = {}
    for perm in itertools.permutations(range(len(options))):
        for tools in itertools.product(*[sorted(options[i]) for i in perm]):
            m, cost = mounted, 0.0
            for i, t in zip(perm, tools):
                if t != m:
                    cost += change[t]
                    m = t
                cost += options[i][t]
            if cost < best.get(m, math.inf):
                best[m] = cost
    return best


@pytest.mark.parametrize("seed", range(150))
def test_best_separations_matches_every_order(seed):
    rng = random.Random(seed)
    n_tools = rng.randint(1, 4)
    change = [rng.choice([0.0, 0.5, 1.0, 2.0, 3.0]) for _ in range(n_tools)]
    options = []
    for _ in range(rng.randint(0, 5)):
        tools = rng.sample(range(n_tools), rng.randint(1, n_tools))
        options.append({t: round(rng.uniform(0.1, 3.0), 1) for t in tools})
    mounted = rng.randint(-1, n_tools - 1)
    got = best_separations(options, mounted, change)
    want = _orders_brute_force(options, mounted, change)
    assert set(got) == set(want)
    for e, cost in want.items():
        assert math.isclose(got[e][0], cost, abs_tol=1e-9)
        order = got[e][1]
        assert sorted(i for i, _ in order) == list(range(len(options)))  # each separation once
        m, total = mounted, 0.0
        for i, t in order:  # the order given really costs what is claimed and ends with e
            total += options[i][t] + (change[t] if t != m else 0.0)
            m = t
        assert math.isclose(total, cost, abs_tol=1e-9) and m == e


def test_offenders_are_present_until_they_or_an_ancestor_leave():
    r = Rules(pc_like(), offenders={
        ("hdd", "su"): {"fan": "fan occludes hdd", "s1": "s1 collides with the camera"},
        ("clip", "gr"): {"cover": "cover occludes clip"},
    })
    i, t = r.item_index, r.tool_index
    hdd, su, gr = i["hdd"], t["su"], t["gr"]
    j = r.fastener_index["clip"]
    assert r.blocked_tools(hdd, 0, 0) == 1 << su
    assert r.blocked_tools(hdd, E_of(r, "fan"), 0) == 1 << su  # s1 still in
    assert r.blocked_tools(hdd, E_of(r, "fan"), F_of(r, "s1")) == 0
    assert r.blocked_tools(hdd, E_of(r, "M"), F_of(r, "s1")) == 0  # fan inside extracted M
    assert r.blocked_tools(hdd, 0, F_of(r, "s1")) == 1 << su
    assert [o for o, _ in r.present_offenders(r.item_offenders[hdd], su, E_of(r, "M"), 0)] == ["s1"]
    # clip with gr blocked while cover is in; sd is still usable
    assert set(r.fastener_tools(j, E_of(r, "M"), 0)) == {t["sd"]}
    assert set(r.fastener_tools(j, E_of(r, "M", "cover"), 0)) == {gr, t["sd"]}
    # hdd's only union tools are su (hdd–cage) and gr (hdd–board): out of extracted D with
    # su blocked, hdd cannot come out; once s1 is out and fan gone it can
    E = E_of(r, "D")
    assert r.removal(hdd, E, -1, r.blocked_tools(hdd, E, 0))[1] == "offenders"
    assert r.removal(hdd, E_of(r, "D", "fan"), F_of(r, "s1"))[1] is None
    with pytest.raises(PlanningError, match="nope"):
        Rules(pc_like(), offenders={("hdd", "su"): {"nope": "?"}})
    with pytest.raises(PlanningError):
        Rules(pc_like(), offenders={"hdd": {"fan": "?"}})
