"""The paper planner: hand-computed sums, an independent re-implementation of SPEC §2's
wording on random products, replay of its plans, and never beating the optimum."""

import json
import math
import random
from pathlib import Path

import jsonschema
import pytest

from brute_force import ReplayError, World, replay
from disasm_gui.core.product.generate import generate_product, random_offenders, random_servo_table
from disasm_gui.core.product.model import Component, Fastener, PlannerSettings, Product, Subassembly, Tool, Union
from disasm_gui.core.planning.paper_planner import plan_paper
from disasm_gui.core.planning.plan import PlanState, plan_to_json
from disasm_gui.core.planning.planner import plan_optimal
from disasm_gui.core.planning.rules import UnreachableTarget

ROOT = Path(__file__).resolve().parents[1]
PLAN_SCHEMA = jsonschema.Draft202012Validator(
    json.loads((ROOT / "resources" / "schemas" / "plan.schema.json").read_text()))


def close(a, b):
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def hand_product(initial_tool=None):
    return Product(
        name="hand",
        tools=[Tool("sd", change_cost=3.0), Tool("gr", change_cost=2.0), Tool("su", change_cost=1.0)],
        components=[Component(c) for c in ("cover", "chassis", "board", "ram")],
        fasteners=[
            Fastener("s1", fastens=["cover", "chassis"], costs={"sd": 2.0}),
            Fastener("s2", fastens=["board", "chassis"], costs={"gr": 1.5, "sd": 1.5}),
            Fastener("s3", fastens=["ram", "board"], costs={"gr": 1.0, "sd": 0.8}),
        ],
        subassemblies=[Subassembly("M", members=["board", "ram", "s3"])],
        unions=[
            Union(("cover", "chassis"), "contact", {"gr": 1.0, "su": 0.8}),
            Union(("cover", "board"), "closure", {"gr": 0.3}),
            Union(("board", "chassis"), "contact", {"gr": 1.5, "su": 2.0}),
            Union(("ram", "board"), "contact", {"gr": 0.6, "sd": 0.5}),
        ],
        planner=PlannerSettings(initial_tool=initial_tool),
    )


SERVO = {("cover", "su"): 0.5, ("M", "gr"): 0.2}


def test_hand_computed_ram_plan_breaks_the_cover_closure():
    plan = plan_paper(hand_product(), "ram", SERVO)
    # M: s2 (tie 1.5/1.5 -> sd, first in file order); cover->board gr 0.3+0.2;
    #    board-chassis gr 1.5+0.2 (su 2.0); then ram: s3 sd 0.8 (gr 1.0); ram-board sd 0.5.
    got = [(s.action, s.item, s.tool) for s in plan.steps]
    assert got == [
        ("unfasten", "s2", "sd"),
        ("separate", "M", "gr"),
        ("separate", "M", "gr"),
        ("extract", "M", None),
        ("unfasten", "s3", "sd"),
        ("separate", "ram", "sd"),
        ("extract", "ram", None),
    ]
    assert [s.union for s in plan.steps if s.action == "separate"] == [
        ("cover", "board"), ("board", "chassis"), ("ram", "board")]
    assert close(plan.operations_cost, 1.5 + 0.5 + 1.7 + 0.8 + 0.5)
    assert close(plan.tool_change_cost, 3.0 + 2.0 + 3.0)
    assert close(plan.total_cost, 13.0)
    assert close(plan.servo_cost, 0.4)
    assert not plan.feasible and not plan.optimal
    assert plan.reasons == ["remove(M) breaks a closure: cover closes board and cover is still in the product"]
    doc = plan_to_json(plan)
    PLAN_SCHEMA.validate(doc)
    assert doc["reason"] == plan.reasons[0]
    with pytest.raises(ReplayError, match="breaks closures"):
        replay(hand_product(), doc, SERVO)
    result = replay(hand_product(), doc, SERVO, allow_closure_breaks=True)
    assert result["breaks"] == [("M", "cover", "board")]
    # the optimal plan takes the cover away before M, obeying the closure
    best = plan_optimal(hand_product(), "ram", SERVO)
    order = best.removal_order
    assert order.index("cover") < order.index("M")
    replay(hand_product(), plan_to_json(best), SERVO)


def test_hand_computed_cover_plan_and_the_start_tool():
    plan = plan_paper(hand_product(), "cover", SERVO)
    # s1 sd 2.0 (change 3); cover-chassis gr 1.0 (su 0.8+0.5=1.3), change 2; cover->board gr 0.3
    assert [(s.action, s.tool) for s in plan.steps] == [
        ("unfasten", "sd"), ("separate", "gr"), ("separate", "gr"), ("extract", None)]
    assert close(plan.total_cost, 2.0 + 1.0 + 0.3 + 3.0 + 2.0) and plan.feasible
    assert close(plan.total_cost, plan_optimal(hand_product(), "cover", SERVO).total_cost)
    # starting with the gripper mounted: the same choices, still two changes (sd then gr)
    plan = plan_paper(hand_product("gr"), "cover", SERVO)
    assert close(plan.tool_change_cost, 5.0)
    # starting from a state where s1 is out and sd is mounted: only the gripper change
    plan = plan_paper(hand_product(), "cover", SERVO, start=PlanState(frozenset(), frozenset({"s1"}), "sd"))
    assert close(plan.total_cost, 1.3 + 2.0)


def test_unreachable_for_the_paper_planner_names_the_operation():
    with pytest.raises(UnreachableTarget) as info:
        plan_paper(hand_product(), "ram", SERVO, exclude_tools=["gr"])
    assert "closure cover closes board" in info.value.reasons[0] and "gr is excluded" in info.value.reasons[0]
    with pytest.raises(UnreachableTarget) as info:
        plan_paper(hand_product(), "ram", {("s2", "sd"): math.inf, ("s2", "gr"): math.inf})
    assert "fastener s2" in info.value.reasons[0] and "servo trajectory for s2 with sd fails" in info.value.reasons[0]
    with pytest.raises(UnreachableTarget, match="s3"):
        plan_paper(hand_product(), "ram", SERVO, exclude_items=["s3"])


def paper_by_the_words(product, target, servo, tool, offenders=None):
    """SPEC §2's paper algorithm written again from its wording, with the test World.
    Returns ([(action, item, tool)], total cost, closure breaks + offender breaks) or None
    (no tool)."""
    w = World(product, servo, offenders=offenders)
    chain = list(reversed(w.ancestors(target))) + [target]
    extracted, removed = set(), set()
    steps, costs, breaks = [], [], []

    def cheapest(options):
        if not options:
            return None
        tools = [t.id for t in product.tools if t.id in options]
        return min(tools, key=lambda t: (options[t], tools.index(t)))

    def pay(t):
        nonlocal tool
        costs.append(w.change[t] if t != tool else 0.0)
        tool = t

    for x in chain:
        for f in w.fasteners:  # file order
            if f in w.holding(x) and f not in removed:
                opts = w.tool_costs(w.fasteners[f].costs, f)
                t = cheapest(opts)
                if t is None:
                    return None
                pay(t)
                costs.append(opts[t])
                breaks.extend(("offender", f, t, o) for o in w.in_the_way(f, t, extracted, removed))
                steps.append(("unfasten", f, t))
                removed.add(f)
        breaks.extend(w.closure_breaks(x, extracted))
        for u in w.open_unions(x, extracted):  # file order
            opts = w.tool_costs(u.costs, x)
            t = cheapest(opts)
            if t is None:
                return None
            pay(t)
            costs.append(opts[t])
            breaks.extend(("offender", x, t, o) for o in w.in_the_way(x, t, extracted, removed))
            steps.append(("separate", x, t))
        steps.append(("extract", x, None))
        extracted.add(x)
    return steps, math.fsum(costs), breaks


@pytest.mark.parametrize("seed", range(260))
def test_paper_planner_follows_the_words_and_never_beats_the_optimum(seed):
    rng = random.Random(seed)
    product = generate_product(rng.randint(3, 9), seed, n_tools=rng.randint(1, 4),
                               n_subassemblies=rng.randint(0, 3), n_fasteners=rng.randint(0, 5),
                               closure_share=0.4, route_share=0.4,
                               list_route_share=0.0 if seed < 200 else 0.6)  # SPEC §6 lists
    servo = random_servo_table(product, seed, inf_share=0.05)
    offenders = random_offenders(product, seed, share=0.3) if seed >= 230 else None
    for target in product.component_ids() + product.subassembly_ids():
        want = paper_by_the_words(product, target, servo, product.planner.initial_tool, offenders)
        try:
            plan = plan_paper(product, target, servo, offenders=offenders)
        except UnreachableTarget as exc:
            assert want is None and exc.reasons
            continue
        assert want is not None
        steps, total, breaks = want
        assert [(s.action, s.item, s.tool) for s in plan.steps] == steps
        assert close(plan.total_cost, total)
        assert plan.feasible == (not breaks)
        doc = plan_to_json(plan)
        PLAN_SCHEMA.validate(doc)
        if plan.feasible:
            result = replay(product, doc, servo, offenders=offenders)
            assert close(result["total_cost"], plan.total_cost)
            try:
                best = plan_optimal(product, target, servo, offenders=offenders)
            except UnreachableTarget:
                raise AssertionError("a feasible paper plan exists, so the target is reachable")
            assert best.total_cost <= plan.total_cost + 1e-9
        else:
            result = replay(product, doc, servo, allow_closure_breaks=True, offenders=offenders)
            assert result["breaks"] or result["offender_breaks"]
            assert len(result["offender_breaks"]) == sum(b[0] == "offender" for b in breaks)
            # every reason names a real break, and every removal that breaks one has a reason
            for r in plan.reasons:
                assert (any(f"remove({x})" in r and f"{a} closes {b}" in r for x, a, b in result["breaks"])
                        or any(f"{'unfasten' if a == 'unfasten' else 'remove'}({x}) " in r
                               and f" with {t} while {o} is present: " in r
                               for a, x, t, o in result["offender_breaks"]))
            for x, _a, _b in result["breaks"]:
                assert any(f"remove({x})" in r for r in plan.reasons)
            for _a, x, t, o in result["offender_breaks"]:
                assert any(f"({x}) " in r and f"{t} while {o} is present" in r for r in plan.reasons)
