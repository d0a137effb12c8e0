"""The optimal planner against an independent brute force, on hundreds of random products.

Every plan is re-executed by the independent replay checker (tests/brute_force.py) and
validated against resources/schemas/plan.schema.json.
"""

import copy
import json
import math
import random
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest

from brute_force import World, brute_force_cost, replay
from disasm_gui.core.product.generate import (
    generate_modular_product,
    generate_product,
    random_offenders,
    random_servo_table,
)
from disasm_gui.core.product.model import Component, Fastener, PlannerSettings, Product, Subassembly, Tool, Union
from disasm_gui.core.planning.plan import (
    PlanState,
    PlanStateError,
    load_state,
    plan_from_json,
    plan_to_json,
    save_state,
    state_after,
)
from disasm_gui.core.planning.planner import Search, plan_optimal, relevant
from disasm_gui.core.progress import TaskState
from disasm_gui.core.planning.rules import PlanningError, Rules, UnreachableTarget
from disasm_gui.core.product.validation import validate_product

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = json.loads((ROOT / "resources" / "schemas" / "plan.schema.json").read_text())
jsonschema.Draft202012Validator.check_schema(SCHEMA)
PLAN_SCHEMA = jsonschema.Draft202012Validator(SCHEMA)


def close(a, b):
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def small_product(seed, lo=2, hi=6):
    rng = random.Random(seed)
    return generate_product(
        rng.randint(lo, hi), seed,
        n_tools=rng.randint(1, 3),
        n_subassemblies=rng.randint(0, 3),
        n_fasteners=rng.randint(0, 4),
        closure_share=rng.choice([0.2, 0.4, 0.6]),
        route_share=rng.choice([0.0, 0.5, 0.8]),
        nested_closures=rng.random() < 0.5,  # False: subassemblies can block each other
    )


def targets(product):
    return product.component_ids() + product.subassembly_ids()


def check_against_brute_force(product, target, servo, start=None, ex_tools=(), ex_items=(),
                              offenders=None):
    """Plan, replay, schema, and compare with the brute-force optimum. Returns the plan."""
    bf_start = None if start is None else (start.extracted, start.removed, start.tool)
    want = brute_force_cost(product, target, servo, bf_start, ex_tools, ex_items, offenders)
    try:
        plan = plan_optimal(product, target, servo, start, ex_tools, ex_items, offenders=offenders)
    except UnreachableTarget as exc:
        assert want is None, f"{target}: planner says unreachable ({exc.reasons}), brute force {want}"
        assert exc.reasons and all(isinstance(r, str) and r for r in exc.reasons)
        return None
    assert want is not None, f"{target}: brute force finds no plan, planner {plan.total_cost}"
    doc = plan_to_json(plan)
    PLAN_SCHEMA.validate(doc)
    got = replay(product, doc, servo, bf_start, ex_tools, ex_items, offenders=offenders)
    assert close(got["total_cost"], plan.total_cost)
    assert plan.optimal
    assert close(plan.total_cost, want), f"{target}: planner {plan.total_cost}, brute force {want}"
    return plan


@pytest.mark.parametrize("seed", range(300))
def test_optimal_equals_brute_force_small(seed):
    product = small_product(seed)
    servo = random_servo_table(product, seed, inf_share=0.08)
    for target in targets(product):
        check_against_brute_force(product, target, servo)


@pytest.mark.parametrize("seed", range(1000, 1080))
def test_optimal_equals_brute_force_nested(seed):
    rng = random.Random(seed)
    product = generate_product(rng.randint(6, 8), seed, n_tools=rng.randint(2, 3),
                               n_subassemblies=rng.randint(2, 3), n_fasteners=rng.randint(2, 4),
                               max_depth=3, closure_share=0.4, route_share=0.5)
    servo = random_servo_table(product, seed, inf_share=0.03)
    for target in rng.sample(targets(product), 3):
        check_against_brute_force(product, target, servo)


@pytest.mark.parametrize("seed", range(6000, 6150))
def test_optimal_equals_brute_force_many_closures_and_routes(seed):
    rng = random.Random(seed)
    product = generate_product(rng.randint(6, 9), seed, n_tools=rng.randint(2, 4),
                               n_subassemblies=rng.randint(1, 3), n_fasteners=rng.randint(2, 5),
                               closure_share=0.6, route_share=0.7, nested_closures=rng.random() < 0.5)
    servo = random_servo_table(product, seed, inf_share=0.05)
    for target in rng.sample(targets(product), 3):
        check_against_brute_force(product, target, servo)


def route_list_product(seed):
    rng = random.Random(seed)
    product = generate_product(rng.randint(5, 9), seed, n_tools=rng.randint(2, 3),
                               n_subassemblies=rng.randint(0, 3), n_fasteners=rng.randint(1, 4),
                               closure_share=0.7, route_share=0.8, list_route_share=0.6,
                               nested_closures=rng.random() < 0.5)
    return rng, product


@pytest.mark.parametrize("seed", range(6500, 6620))
def test_optimal_equals_brute_force_with_route_lists(seed):
    """SPEC §6: closers whose route is a list of labels belong to each of those routes."""
    rng, product = route_list_product(seed)
    assert not validate_product(product)
    servo = random_servo_table(product, seed, inf_share=0.03)
    for target in rng.sample(targets(product), 3):
        check_against_brute_force(product, target, servo)


def test_route_lists_occur_in_the_random_products():
    lists = sum(isinstance(u.route, list) and len(u.route) > 1
                for seed in range(6500, 6620) for u in route_list_product(seed)[1].unions)
    assert lists > 50


def random_start(product, rng, steps):
    """A reachable state: random enabled steps, judged by the independent World."""
    w = World(product)
    extracted, removed = set(), set()
    for _ in range(steps):
        moves = [("f", f) for f in w.fasteners if w.can_unfasten(f, extracted, removed)
                 and w.tool_costs(w.fasteners[f].costs, f)]
        for x in w.removables:
            if w.can_remove(x, extracted, removed) and all(
                    w.tool_costs(u.costs, x) for u in w.open_unions(x, extracted)):
                moves.append(("x", x))
        if not moves:
            break
        kind, item = rng.choice(moves)
        (removed if kind == "f" else extracted).add(item)
    tool = rng.choice([None] + product.tool_ids())
    return PlanState(frozenset(extracted), frozenset(removed), tool)


@pytest.mark.parametrize("seed", range(2000, 2150))
def test_start_states_and_exclusions_equal_brute_force(seed):
    rng = random.Random(seed)
    product = small_product(seed, 3, 7)
    servo = random_servo_table(product, seed, inf_share=0.03)
    start = random_start(product, rng, rng.randint(0, 4))
    ex_tools = rng.sample(product.tool_ids(), 1) if rng.random() < 0.3 else []
    pool = product.component_ids() + product.fastener_ids() + product.subassembly_ids()
    ex_items = rng.sample(pool, rng.randint(0, 2))
    for target in targets(product):
        check_against_brute_force(product, target, servo, start, ex_tools, ex_items)


@pytest.mark.parametrize("seed", range(3000, 3060))
def test_replanning_from_the_middle_gives_the_rest(seed):
    rng = random.Random(seed)
    product = small_product(seed, 4, 8)
    servo = random_servo_table(product, seed, inf_share=0.0)
    for target in rng.sample(targets(product), 2):
        try:
            plan = plan_optimal(product, target, servo)
        except UnreachableTarget:
            continue
        steps = plan.steps
        # the states a plan passes through: after each unfasten and each extract
        cuts = [i + 1 for i, s in enumerate(steps) if s.action in ("unfasten", "extract")]
        for cut in cuts:
            state = state_after(plan.start, steps[:cut])
            rest = math.fsum([s.cost for s in steps[cut:]] + [s.tool_change_cost for s in steps[cut:]])
            again = plan_optimal(product, target, servo, start=state)
            assert again.optimal
            assert close(again.total_cost, rest), (target, cut, again.total_cost, rest)
            replay(product, plan_to_json(again), servo, (state.extracted, state.removed, state.tool))


def neighbour_product():
    """x is wedged against q; moving x is expensive for the servo, moving q is cheap."""
    return Product(
        name="neighbour",
        tools=[Tool("g", change_cost=1.0)],
        components=[Component("x"), Component("q"), Component("base")],
        unions=[
            Union(("x", "q"), "contact", {"g": 2.0}),
            Union(("x", "base"), "contact", {"g": 1.0}),
            Union(("q", "base"), "contact", {"g": 0.5}),
        ],
    )


def test_removing_a_neighbour_first_when_cheaper():
    product = neighbour_product()
    servo = {("x", "g"): 3.0, ("q", "g"): 0.1, ("base", "g"): 5.0}
    # x directly: (2 + 3) + (1 + 3) + change 1 = 10
    # q first: (2 + 0.1) + (0.5 + 0.1) + change 1, then x: (1 + 3) = 7.7
    # base first: (1 + 5) + (0.5 + 5) + change 1, then x: (2 + 3) = 17.5
    plan = plan_optimal(product, "x", servo)
    assert plan.optimal and plan.removal_order == ["q", "x"]
    assert close(plan.total_cost, 7.7) and close(plan.tool_change_cost, 1.0)
    assert close(plan.servo_cost, 0.1 + 0.1 + 3.0)
    servo[("q", "g")] = 2.0  # now q first costs (2+2)+(0.5+2)+1+(1+3) = 11.5 > 10
    plan = plan_optimal(product, "x", servo)
    assert plan.removal_order == ["x"] and close(plan.total_cost, 10.0)


def test_only_the_top_item_on_an_ends_line_separates_a_union():
    """p sits in subassembly m and touches t. p cannot come out before m, and taking m
    out separates p from t, so only t and m can separate that union: the bound prices it
    at the cheaper of those two, never at p's cheap servo cost."""
    product = Product(
        name="deep",
        tools=[Tool("g", change_cost=1.0)],
        components=[Component("t"), Component("p"), Component("q")],
        subassemblies=[Subassembly("m", members=["p", "q"])],
        unions=[Union(("t", "p"), "contact", {"g": 1.0}), Union(("p", "q"), "contact", {"g": 0.5})],
    )
    servo = {("t", "g"): 5.0, ("p", "g"): 0.0, ("m", "g"): 10.0, ("q", "g"): 2.0}
    rules = Rules(product, servo)
    t = rules.target_index("t")
    E0, Fr0, m0 = rules.state_bits(None)
    search = Search(rules, t, (E0, Fr0, m0), 10.0)
    k = next(i for i, u in enumerate(product.unions) if set(u.between) == {"t", "p"})
    assert sorted(search._movers_in(k, -1)) == sorted([t, rules.item_index["m"]])
    # t alone: t-p (1 + servo 5) + mounting g (1) = 7; m first: (1 + 10) + 1, then t for
    # nothing = 12. The bound is 7 (pricing t-p at p's servo would give 1 + 0 + 1 = 2).
    assert close(search.heuristic(E0, Fr0, m0), 7.0)
    plan = check_against_brute_force(product, "t", servo)
    assert plan.removal_order == ["t"] and close(plan.total_cost, 7.0)


def test_a_union_two_items_can_separate_comes_after_what_both_wait_for():
    """c closes a and b, so a-b (either can separate it, with s) comes after c's removal
    (g); t, closed by a, needs g again. Every plan mounts g, s, g: changes 2 + 1.5 + 2 =
    5.5, and the chain bound sees them (with a-b unordered it saw s, g: 3.5). Operations
    1 + 1 + 0.5 + 1: the optimum is 9."""
    product = Product(
        name="after",
        tools=[Tool("g", change_cost=2.0), Tool("s", change_cost=1.5)],
        components=[Component("c"), Component("a"), Component("b"), Component("t"), Component("base")],
        unions=[Union(("c", "a"), "closure", {"g": 0.5}), Union(("c", "b"), "closure", {"g": 0.5}),
                Union(("a", "b"), "contact", {"s": 1.0}), Union(("a", "t"), "closure", {"g": 0.5}),
                Union(("t", "base"), "contact", {"g": 1.0})],
    )
    rules = Rules(product, {}, exclude_items=["base"])
    E0, Fr0, m0 = rules.state_bits(None)
    search = Search(rules, rules.target_index("t"), (E0, Fr0, m0), 10.0)
    assert close(search.change_bound(E0, Fr0, m0), 5.5)
    plan = check_against_brute_force(product, "t", {}, ex_items=["base"])
    assert close(plan.total_cost, 9.0) and close(plan.tool_change_cost, 5.5)


def test_tool_changes_and_the_tool_left_mounted():
    """Two screws (screwdriver) then a union that either tool can separate."""
    product = Product(
        name="tools",
        tools=[Tool("sd", change_cost=3.0), Tool("gr", change_cost=2.0)],
        components=[Component("lid"), Component("box")],
        fasteners=[Fastener("s1", fastens=["lid", "box"], costs={"sd": 1.0}),
                   Fastener("s2", fastens=["lid", "box"], costs={"sd": 1.0})],
        unions=[Union(("lid", "box"), "contact", {"gr": 0.5, "sd": 2.0})],
        planner=PlannerSettings(initial_tool="gr"),
    )
    # from gr: change to sd (3) + 1 + 1, then sd 2.0 (no change) = 7 < gr 0.5 + change 2 = 7.5
    plan = plan_optimal(product, "lid")
    assert close(plan.total_cost, 7.0)
    assert [s.tool for s in plan.steps] == ["sd", "sd", "sd", None]
    assert [s.tool_change_cost for s in plan.steps] == [3.0, 0.0, 0.0, 0.0]
    start = PlanState(frozenset(), frozenset({"s1", "s2"}), "gr")
    again = plan_optimal(product, "lid", start=start)
    assert close(again.total_cost, 0.5) and again.steps[0].tool == "gr"


def twin_product():
    """A lid held by two screwdriver-only screws (twins), a clip either tool undoes, and a
    screw that also fastens the lid to a neighbour (it holds the neighbour too)."""
    return Product(
        name="twins",
        tools=[Tool("sd", change_cost=3.0), Tool("gr", change_cost=2.0)],
        components=[Component("lid"), Component("box"), Component("side")],
        fasteners=[Fastener("s1", fastens=["lid", "box"], costs={"sd": 1.0}),
                   Fastener("clip", fastens=["lid", "box"], costs={"sd": 2.0, "gr": 0.25}),
                   Fastener("s2", fastens=["box", "lid"], costs={"sd": 1.5}),
                   Fastener("s3", fastens=["lid", "side"], costs={"sd": 0.5})],
        unions=[Union(("lid", "box"), "contact", {"gr": 0.5}), Union(("side", "box"), "contact", {"gr": 0.5})],
        planner=PlannerSettings(initial_tool="gr"),
    )


def test_twin_fasteners_come_out_in_one_step():
    """s1 and s2 (same parent, same items held, one same tool) are one class: the search
    unfastens them in one step, the plan lists both; the clip (two tools) and s3 (it also
    holds the side) stay on their own. Brute force agrees on every start."""
    product = twin_product()
    rules = Rules(product)
    search = Search(rules, rules.target_index("lid"), rules.state_bits(None), 10.0)
    s1, clip, s2, s3 = (rules.fasteners.index(f) for f in ("s1", "clip", "s2", "s3"))
    assert list(search.twins) == [s1]
    assert search.twins[s1][0] == (1 << s1) | (1 << s2) and search.twin_members == (1 << s1) | (1 << s2)
    E0 = rules.state_bits(None)[0]
    # no tool mounted, so nothing is forced: one successor per fastener and tool, the class one
    steps = [(nFr, a) for _c, _E, nFr, _m, a in search.successors(E0, 0, -1) if a[0] != "remove"]
    assert sorted(nFr for nFr, _a in steps) == sorted([1 << s1 | 1 << s2, 1 << clip, 1 << clip, 1 << s3])
    assert ((1 << s1) | (1 << s2), ("unfastens", (s1, s2), rules.tool_index["sd"])) in steps
    # what is left of a class: s1 already out, s2 alone
    rest = [(nFr, a) for _c, _E, nFr, _m, a in search.successors(E0, 1 << s1, -1) if a[0] != "remove"]
    assert ((1 << s1) | (1 << s2), ("unfasten", s2, rules.tool_index["sd"])) in rest
    plan = check_against_brute_force(product, "lid", {})
    ids = [s.item for s in plan.steps]
    i = ids.index("s1")
    assert ids[i + 1] == "s2" or ids[i - 1] == "s2"
    for start in (PlanState(frozenset(), frozenset({"s2"}), "sd"), PlanState(frozenset(), frozenset(), "sd"),
                  PlanState(frozenset(), frozenset({"s1", "s3"}), None)):
        check_against_brute_force(product, "lid", {}, start=start)
        check_against_brute_force(product, "side", {}, start=start)


def test_excluded_component_still_moves_inside_its_subassembly():
    product = Product(
        name="moves",
        tools=[Tool("g")],
        components=[Component("a"), Component("b"), Component("base")],
        subassemblies=[Subassembly("m", members=["a", "b"])],
        unions=[Union(("a", "base"), "contact", {"g": 1.0}), Union(("a", "b"), "contact", {"g": 2.0})],
    )
    servo = {("base", "g"): 1.0}  # so that taking the base away first costs more
    # m (a–base 1.0), then b out of m (a–b 2.0): a never moves on its own
    plan = plan_optimal(product, "b", servo, exclude_items=["a"])
    assert plan.removal_order == ["m", "b"] and close(plan.total_cost, 3.0)
    with pytest.raises(UnreachableTarget) as info:
        plan_optimal(product, "a", exclude_items=["a"])
    assert "component a is excluded" in info.value.reasons


def test_unreachable_names_the_blocker():
    product = neighbour_product()
    with pytest.raises(UnreachableTarget) as info:
        plan_optimal(product, "x", exclude_tools=["g"])
    text = "\n".join(info.value.reasons)
    assert "tool g is excluded" in text and "contact x–q" in text
    with pytest.raises(PlanningError, match="target 'nope'"):
        plan_optimal(product, "nope")


def test_target_already_out_gives_an_empty_plan():
    plan = plan_optimal(neighbour_product(), "x",
                        start=PlanState(frozenset({"x"}), frozenset(), "g"))
    assert plan.steps == [] and plan.total_cost == 0 and plan.optimal


@pytest.mark.parametrize("seed", range(4000, 4080))
def test_heuristic_is_admissible_and_relevance_keeps_the_chain(seed):
    product = small_product(seed, 3, 7)
    servo = random_servo_table(product, seed, inf_share=0.03)
    rules = Rules(product, servo)
    for target in targets(product):
        t = rules.target_index(target)
        items, _f = relevant(rules, t)
        assert all(items >> a & 1 for a in (t, *rules.anc[t]))
        want = brute_force_cost(product, target, servo)
        if want is None:
            continue
        search = Search(rules, t, (0, 0, rules.state_bits(None)[2]), 10.0)
        assert search.heuristic(0, 0, rules.state_bits(None)[2]) <= want + 1e-9


def hard_product():
    """A product where the search needs several expansions (tool changes, routes)."""
    for seed in range(5000, 5400):
        product = small_product(seed, 6, 8)
        servo = random_servo_table(product, seed, inf_share=0.0)
        for target in targets(product):
            try:
                plan = plan_optimal(product, target, servo)
            except UnreachableTarget:
                continue
            if plan.states_expanded >= 20:
                return product, servo, target, plan
    raise AssertionError("no product needed 20 expansions")


def test_anytime_result_with_a_bound_and_cancellation():
    product, servo, target, full = hard_product()
    want = brute_force_cost(product, target, servo)
    assert close(full.total_cost, want)
    cut = plan_optimal(product, target, servo, max_expansions=1)
    assert not cut.optimal and cut.states_expanded == 1
    assert cut.lower_bound is not None and cut.lower_bound <= want + 1e-9 <= cut.total_cost + 2e-9
    doc = plan_to_json(cut)
    PLAN_SCHEMA.validate(doc)
    assert doc["lower_bound"] == cut.lower_bound
    replay(product, doc, servo)
    task = TaskState()
    task.cancel()
    cancelled = plan_optimal(product, target, servo, state=task)
    assert not cancelled.optimal and cancelled.total_cost >= want - 1e-9
    replay(product, plan_to_json(cancelled), servo)


def test_progress_and_partial_results_reach_the_task_state():
    product, servo, target, full = hard_product()
    seen, partial = [], []
    task = TaskState(on_progress=lambda f, m: seen.append((f, m)), on_partial=partial.append)
    plan = plan_optimal(product, target, servo, state=task)
    assert seen[-1] == (1.0, "done")
    assert partial and partial[-1].total_cost >= plan.total_cost - 1e-9
    assert close(plan.total_cost, full.total_cost)


def test_plan_json_round_trip_and_state_files(tmp_path):
    product, servo, target, plan = hard_product()
    doc = plan_to_json(plan)
    again = plan_to_json(plan_from_json(json.loads(json.dumps(doc))))
    assert again == doc
    state = state_after(plan.start, plan.steps[:2])
    path = tmp_path / "state.json"
    save_state(state, path)
    assert load_state(path) == state
    path.write_text('{"extracted": ["a"], "removed": 3}')
    with pytest.raises(PlanStateError, match="removed must be a list"):
        load_state(path)
    path.write_text("{not json")
    with pytest.raises(PlanStateError, match="not valid JSON"):
        load_state(path)
    with pytest.raises(PlanStateError, match="cannot read"):
        load_state(tmp_path / "missing.json")


@pytest.mark.parametrize("n", [1, 2, 5, 20, 50, 200])
def test_generated_products_are_valid_and_repeatable(n):
    for seed in range(10):
        product = generate_product(n, seed)
        assert validate_product(product) == []
        assert len(product.components) == n
        assert generate_product(n, seed) == product
    assert generate_product(n, 1) != generate_product(n, 2) or n == 1


# --- the bundled desktop PC and the command line ------------------------------------------


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "disasm_gui.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def test_desktop_pc_every_component_proven_optimal():
    from disasm_gui.core.servo.costs import servo_cost_table
    from disasm_gui.core.loading import load_product

    product = load_product(ROOT / "products" / "desktop_pc.yaml")
    servo = servo_cost_table(product)
    for target in product.component_ids():
        try:
            plan = plan_optimal(product, target, servo)
        except UnreachableTarget as exc:  # e.g. a servo trajectory that fails
            assert exc.reasons
            continue
        assert plan.optimal, target
        doc = plan_to_json(plan)
        PLAN_SCHEMA.validate(doc)
        replay(product, doc, servo)
        base = plan_optimal(product, target)  # no servo: base costs only
        assert base.optimal and base.servo_cost == 0.0
        replay(product, plan_to_json(base), {})


def test_cli_plan_json_and_table(tmp_path):
    out = run_cli("plan", "products/desktop_pc.yaml", "--target", "ram1", "--json", "-", "--no-servo")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    PLAN_SCHEMA.validate(doc)
    assert doc["optimal"] and doc["target"] == "ram1" and doc["servo"] is False
    from disasm_gui.core.loading import load_product

    product = load_product(ROOT / "products" / "desktop_pc.yaml")
    assert close(replay(product, doc, {})["total_cost"], doc["total_cost"])
    table = run_cli("plan", "products/desktop_pc.yaml", "--target", "ram1", "--no-servo",
                    "--planner", "paper")
    assert table.returncode == 0 and "paper plan for ram1" in table.stdout and "total cost" in table.stdout
    # replanning from the state after the first removal, with a tool excluded
    state = tmp_path / "state.json"
    save_state(state_after(plan_from_json(doc).start, plan_from_json(doc).steps[:3]), state)
    again = run_cli("plan", "products/desktop_pc.yaml", "--target", "ram1", "--no-servo",
                    "--from", str(state), "--exclude-tool", "suction", "--json", str(tmp_path / "p.json"))
    assert again.returncode == 0, again.stderr
    rest = json.loads((tmp_path / "p.json").read_text())
    PLAN_SCHEMA.validate(rest)
    st = load_state(state)
    replay(product, rest, {}, (st.extracted, st.removed, st.tool), ["suction"])
    assert rest["excluded_tools"] == ["suction"]


def test_cli_plan_unreachable_and_bad_input(tmp_path):
    out = run_cli("plan", "products/desktop_pc.yaml", "--target", "cpu", "--no-servo",
                  "--exclude-item", "mobo_screw2", "--json", str(tmp_path / "x.json"))
    assert out.returncode == 3
    assert "unreachable" in out.stderr and "mobo_screw2" in out.stderr
    assert "Traceback" not in out.stderr and not (tmp_path / "x.json").exists()
    for args, words in [
        (("--target", "nope"), "nope"),
        (("--target", "cpu", "--exclude-tool", "hammer"), "hammer"),
        (("--target", "cpu", "--from", str(tmp_path / "missing.json")), "cannot read"),
        (("--target", "cpu", "--time-limit", "0"), "time-limit"),
    ]:
        bad = run_cli("plan", "products/desktop_pc.yaml", "--no-servo", *args)
        assert bad.returncode == 2 and words in bad.stderr and "Traceback" not in bad.stderr


def test_route_lists_pass_the_product_schema_and_bad_routes_do_not():
    import yaml
    from disasm_gui.core.product.productfile import dump_product_text

    schema = json.loads((ROOT / "resources" / "schemas" / "product.schema.json").read_text())
    _rng, product = route_list_product(6501)
    doc = yaml.safe_load(dump_product_text(product))
    assert any(isinstance(u.get("route"), list) for u in doc["unions"])
    jsonschema.validate(doc, schema)
    closure = next(u for u in doc["unions"] if u.get("kind") == "closure")
    for bad in ([], [""], ["a", "a"], [3], ""):
        closure["route"] = bad
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(doc, schema)


# --- offenders (SPEC §7) -------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(7000, 7200))
def test_optimal_equals_brute_force_with_offenders(seed):
    rng = random.Random(seed)
    product = generate_product(rng.randint(4, 8), seed, n_tools=rng.randint(1, 3),
                               n_subassemblies=rng.randint(0, 3), n_fasteners=rng.randint(0, 4),
                               closure_share=rng.choice([0.2, 0.5]), route_share=0.5,
                               list_route_share=0.3, nested_closures=rng.random() < 0.5)
    servo = random_servo_table(product, seed, inf_share=0.03)
    offenders = random_offenders(product, seed, share=rng.choice([0.1, 0.3, 0.6]))
    start = random_start(product, rng, rng.randint(0, 2)) if seed % 3 == 0 else None
    for target in rng.sample(targets(product), min(3, len(targets(product)))):
        check_against_brute_force(product, target, servo, start, offenders=offenders)


def test_offenders_change_the_plan_and_are_named_when_unreachable():
    # ram1 sits under side_cover; with the gripper the camera sees ram1 only once the cover
    # is out, the suction cup is blocked by fan (which stays).
    product = Product(
        name="offenders",
        tools=[Tool("gripper", change_cost=1.0), Tool("suction", change_cost=1.0)],
        components=[Component(c) for c in ("side_cover", "ram1", "board", "fan", "case")],
        fasteners=[Fastener("s1", fastens=["side_cover", "case"], costs={"gripper": 1.0})],
        unions=[
            Union(("ram1", "board"), "contact", {"gripper": 1.0, "suction": 5.0}),
            Union(("side_cover", "case"), "contact", {"gripper": 2.0}),
            Union(("fan", "board"), "contact", {"gripper": 9.0}),
        ],
        planner=PlannerSettings(initial_tool="gripper"),
    )
    offenders = {("ram1", "gripper"): {"side_cover": "side_cover occludes feature 0 at sample 0"},
                 ("ram1", "suction"): {"fan": "fan collides with link wrist_3 at sample 12"}}
    # without offenders: ram1 with the gripper, 1.0
    assert close(plan_optimal(product, "ram1").total_cost, 1.0)
    # with them: suction is blocked for good (fan stays unless moved, 9.0 + change), so
    # s1 (1.0), side_cover (2.0), then ram1 with the gripper (1.0): 4.0 < 9 + 5 + 1 + ...
    plan = plan_optimal(product, "ram1", offenders=offenders)
    assert plan.removal_order == ["side_cover", "ram1"] and close(plan.total_cost, 4.0)
    assert close(plan.total_cost, brute_force_cost(product, "ram1", offenders=offenders))
    replay(product, plan_to_json(plan), offenders=offenders)
    with pytest.raises(Exception):
        replay(product, plan_to_json(plan_optimal(product, "ram1")), offenders=offenders)
    # an offender that cannot leave (its screw cannot be undone); board stays too (taking
    # it out first would leave ram1 with nothing to separate, so no tool needed)
    with pytest.raises(UnreachableTarget) as info:
        plan_optimal(product, "ram1", offenders=offenders, exclude_items=["s1", "fan", "board"])
    reasons = info.value.reasons
    assert "ram1 with gripper: side_cover occludes feature 0 at sample 0" in reasons
    assert "ram1 with suction: fan collides with link wrist_3 at sample 12" in reasons
    text = "\n".join(reasons)
    assert "fastener s1 holding it is excluded" in text and "component fan is excluded" in text
    # two moves waiting on each other
    cyc = {("ram1", "gripper"): {"side_cover": "side_cover occludes ram1"},
           ("side_cover", "gripper"): {"ram1": "ram1 collides"},
           ("ram1", "suction"): {"fan": "fan in the way"}}
    with pytest.raises(UnreachableTarget) as info:
        plan_optimal(product, "ram1", offenders=cyc, exclude_items=["fan", "board", "case"])
    assert any("block each other" in r for r in info.value.reasons)
    assert brute_force_cost(product, "ram1", offenders=cyc, exclude_items=["fan", "board", "case"]) is None
    with pytest.raises(PlanningError, match="nope"):
        plan_optimal(product, "ram1", offenders={("ram1", "gripper"): {"nope": "x"}})
    with pytest.raises(PlanningError, match="hammer"):
        plan_optimal(product, "ram1", offenders={("ram1", "hammer"): {"fan": "x"}})


def test_relevant_pairs_follow_the_offenders():
    from disasm_gui.core.planning.planner import relevant_pairs

    product = Product(
        name="far",
        tools=[Tool("g")],
        components=[Component(c, pose=None) for c in ("x", "base", "far", "far_base")],
        fasteners=[Fastener("s", fastens=["far", "far_base"], costs={"g": 1.0})],
        unions=[Union(("x", "base"), "contact", {"g": 1.0}),
                Union(("far", "far_base"), "contact", {"g": 1.0})],
    )
    rules = Rules(product)
    items, fasteners = relevant(rules, rules.item_index["x"])
    assert items == (1 << rules.item_index["x"]) | (1 << rules.item_index["base"]) and fasteners == 0
    rules = Rules(product, offenders={("x", "g"): {"far": "far occludes x"}})
    items, fasteners = relevant(rules, rules.item_index["x"])
    assert items >> rules.item_index["far"] & 1 and fasteners == 1
    assert relevant_pairs(product, "x") == relevant_pairs(product, "x", offenders={})


# --- products shaped like real ones (issue 12) ------------------------------------------------


def modular_targets(product, seed, k):
    parts = [c for c in product.component_ids() if c.startswith("part")]
    return random.Random(seed).sample(parts, min(k, len(parts)))


@pytest.mark.parametrize("seed", range(8000, 8016))
def test_modular_products_equal_brute_force_when_small(seed):
    """The shape class of the large benchmark (frames, covers with routes, neighbour
    fasteners), small enough for the exhaustive reference."""
    rng = random.Random(seed)
    product = generate_modular_product(rng.randint(7, 10), seed, free_tool_changes=seed % 2 == 0,
                                       n_tools=rng.randint(2, 4))
    assert not validate_product(product)
    servo = random_servo_table(product, seed, inf_share=0.0)
    for target in modular_targets(product, seed, 2):
        check_against_brute_force(product, target, servo)


def independent_lower_bound(product, target, servo):
    """A bound computed without the planner: every item on the target's chain comes out, so
    each fastener holding one of them is undone (at its cheapest tool) and each union with
    exactly one end inside one of them and both ends in the product is separated (at its
    cheapest tool and mover among the items holding exactly one end)."""
    w = World(product, servo)
    chain = w.ancestors(target)[::-1] + [target]
    fasteners = {f for x in chain for f in w.holding(x)}
    total = 0.0
    for f in fasteners:
        total += min(w.tool_costs(w.fasteners[f].costs, f).values())
    crossing = {id(u): u for x in chain for u in w.unions
                if (u.a in w.inside(x)) != (u.b in w.inside(x))}
    for u in crossing.values():
        movers = [y for y in w.removables if (u.a in w.inside(y)) != (u.b in w.inside(y))]
        total += min(c for y in movers for c in w.tool_costs(u.costs, y).values())
    return total


@pytest.mark.parametrize("n, free", [(80, True), (80, False), (160, True)])
def test_modular_products_at_scale_replay_and_respect_the_bounds(n, free):
    from disasm_gui.core.planning.paper_planner import plan_paper

    product = generate_modular_product(n, 1, free_tool_changes=free)
    assert not validate_product(product) and len(product.components) == n
    servo = random_servo_table(product, 1, inf_share=0.0)
    for target in modular_targets(product, n, 2):
        plan = plan_optimal(product, target, servo, time_limit=20.0)
        doc = plan_to_json(plan)
        PLAN_SCHEMA.validate(doc)
        got = replay(product, doc, servo)
        assert close(got["total_cost"], plan.total_cost)
        assert plan.total_cost >= independent_lower_bound(product, target, servo) - 1e-9
        if not plan.optimal:
            assert plan.lower_bound <= plan.total_cost + 1e-9
        # never worse than the paper planner's plan when that one is feasible
        paper = plan_paper(product, target, servo)
        if paper.feasible:
            assert plan.total_cost <= paper.total_cost + 1e-9


# --- limits, determinism, overflow (issues 12 and 16) ---------------------------------------


def hard_modular():
    product = generate_modular_product(80, 0, free_tool_changes=False)
    servo = random_servo_table(product, 0, inf_share=0.0)
    return product, servo, "part79"


def test_max_states_gives_the_same_plan_every_run():
    product, servo, target = hard_modular()
    runs = [plan_to_json(plan_optimal(product, target, servo, max_expansions=700)) for _ in range(2)]
    for doc in runs:
        PLAN_SCHEMA.validate(doc)
        assert doc["stopped_by"] == "max_states" and not doc["optimal"]
        assert doc["timing_dependent"] == ["elapsed_s"]
        assert doc["states_expanded"] == 700
        replay(product, doc, servo)
        assert doc["lower_bound"] <= doc["total_cost"]
    a, b = ({k: v for k, v in d.items() if k not in d["timing_dependent"]} for d in runs)
    assert a == b


def test_memory_limit_stops_with_the_best_plan_and_says_so():
    from disasm_gui.core.planning.planner import MEMORY_EVERY, resident_bytes

    product, servo, target = hard_modular()
    plan = plan_optimal(product, target, servo, memory_limit=resident_bytes() // 2)
    assert plan.stopped_by == "memory" and not plan.optimal
    assert plan.states_expanded <= 2 * MEMORY_EVERY + 1
    doc = plan_to_json(plan)
    PLAN_SCHEMA.validate(doc)
    assert "steps" in doc["timing_dependent"]
    replay(product, doc, servo)
    assert "stopped by the memory limit" in plan_to_text_of(plan)


def plan_to_text_of(plan):
    from disasm_gui.core.planning.plan import plan_to_text

    return plan_to_text(plan)


def test_time_limit_stops_with_the_best_plan_and_says_so():
    product, servo, target = hard_modular()
    plan = plan_optimal(product, target, servo, time_limit=0.05)
    assert plan.stopped_by == "time" and not plan.optimal
    assert "total_cost" in plan.timing_dependent
    replay(product, plan_to_json(plan), servo)


def test_cost_sums_that_overflow_are_reported_not_raised():
    from disasm_gui.core.planning.paper_planner import plan_paper

    product = Product(name="huge", tools=[Tool("g")], components=[Component("a"), Component("b")],
                      fasteners=[Fastener("s", fastens=["a", "b"], costs={"g": 1.5e308})],
                      unions=[Union(("a", "b"), "contact", {"g": 1.5e308})])
    paper = plan_paper(product, "a")
    assert not paper.feasible and "overflows" in paper.reasons[-1]
    doc = plan_to_json(paper)
    PLAN_SCHEMA.validate(doc)
    assert doc["total_cost"] is None
    json.dumps(doc, allow_nan=False)
    with pytest.raises(UnreachableTarget) as info:
        plan_optimal(product, "a")
    assert "overflows" in info.value.reasons[0]
    # one operation alone is fine
    product.fasteners[0].costs["g"] = 1.0
    assert close(plan_optimal(product, "a").total_cost, 1.5e308 + 1.0)


def test_cli_max_states(tmp_path):
    path = tmp_path / "p.yaml"
    from disasm_gui.core.product.productfile import dump_product_text

    product, _servo, target = hard_modular()
    path.write_text(dump_product_text(product))
    out = []
    for _ in range(2):
        res = subprocess.run([sys.executable, "-m", "disasm_gui.cli", "plan", str(path), "--target", target,
                              "--no-servo", "--max-states", "300", "--json", "-"],
                             capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
        doc = json.loads(res.stdout)
        assert doc["stopped_by"] == "max_states" and doc["states_expanded"] == 300
        out.append({k: v for k, v in doc.items() if k not in doc["timing_dependent"]})
    assert out[0] == out[1]
    res = subprocess.run([sys.executable, "-m", "disasm_gui.cli", "plan", str(path), "--target", target,
                          "--max-states", "0"], capture_output=True, text=True)
    assert res.returncode == 2 and "--max-states" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.parametrize("seed", range(8100, 8180))
def test_bound_with_tool_change_chains_is_admissible_from_random_states(seed):
    """The heuristic (operation bound, tool-change chains, route choices) never exceeds the
    exhaustive optimum from the state it is evaluated in."""
    rng = random.Random(seed)
    if seed % 2:
        product = generate_modular_product(rng.randint(6, 8), seed, n_tools=rng.randint(2, 4))
    else:
        product = small_product(seed, 4, 7)
    servo = random_servo_table(product, seed, inf_share=0.0)
    rules = Rules(product, servo)
    for target in rng.sample(targets(product), min(2, len(targets(product)))):
        start = random_start(product, rng, rng.randint(0, 4))
        if target in start.extracted:
            continue
        want = brute_force_cost(product, target, servo, (start.extracted, start.removed, start.tool))
        if want is None:
            continue
        E, Fr, m = rules.state_bits(start)
        search = Search(rules, rules.target_index(target), (E, Fr, m), 10.0)
        assert search.heuristic(E, Fr, m) <= want + 1e-9
        if search.use_chains:
            assert search.change_bound(E, Fr, m) >= 0.0


def committed(product, rules, target, state):
    """The goal a search started from nothing assumes in ``state``: every fastener removed
    on the way holds an item that comes out (an item of the target's relevant part, by
    World.holding), else that step could go."""
    world = World(product)
    items, _f = relevant(rules, rules.target_index(target))
    ids = [x for i, x in enumerate(rules.items) if items >> i & 1]
    held = {f: {x for x in ids if f in world.holding(x)} for f in state.removed}
    return lambda extracted: all(held[f] & extracted for f in held)


@pytest.mark.parametrize("seed", range(8220, 8260))
def test_bound_stays_admissible_when_one_search_meets_many_states(seed):
    """The heuristic's memo tables (keyed by what each bound looks at: the conditional
    fasteners of route options among them) never hand one state's value to another: one
    Search evaluates random states in random order, each checked against brute force —
    without the commitments of the fasteners removed on the way, against the plain
    optimum; with them, against the optimum that also extracts an item each holds."""
    rng = random.Random(seed)
    product = generate_modular_product(rng.randint(7, 9), seed, n_tools=rng.randint(2, 4))
    servo = random_servo_table(product, seed, inf_share=0.0)
    rules = Rules(product, servo)
    for target in rng.sample(targets(product), min(2, len(targets(product)))):
        search = Search(rules, rules.target_index(target), rules.state_bits(None), 10.0)
        for i in range(10):
            start = random_start(product, rng, rng.randint(0, 5))
            if target in start.extracted:
                continue
            E, Fr, m = rules.state_bits(start)
            h = search.heuristic(E, Fr, m)
            plain = search.heuristic(E, Fr, m, commits=False)
            assert plain <= h + 1e-12
            if i < 3:
                s0 = (start.extracted, start.removed, start.tool)
                want = brute_force_cost(product, target, servo, s0)
                assert want is None or plain <= want + 1e-9
                want = brute_force_cost(product, target, servo, s0,
                                        also=committed(product, rules, target, start))
                assert want is None or h <= want + 1e-9
            fresh = Search(rules, rules.target_index(target), (E, Fr, m), 10.0)
            # from a start of its own, nothing removed before commits to anything
            assert plain == pytest.approx(fresh.heuristic(E, Fr, m), abs=1e-12)


def test_removed_fasteners_commit_the_bound_to_an_item_they_hold():
    """A fastener removed on the way (not at the start) whose items are neither out nor
    landmarks raises the bound by the cheapest of extracting one of them, and the bound
    stays below the optimum of the plans that do extract one (brute force with that goal);
    the plain optimum may be lower — such a removal is a step an optimal plan leaves out."""
    raised = below_plain = 0
    for seed in range(8600, 8640):
        rng = random.Random(seed)
        product = generate_modular_product(rng.randint(7, 9), seed, n_tools=rng.randint(2, 4))
        servo = random_servo_table(product, seed, inf_share=0.0)
        rules = Rules(product, servo)
        target = rng.choice(modular_targets(product, seed, 3))
        search = Search(rules, rules.target_index(target), rules.state_bits(None), 10.0)
        start = random_start(product, rng, rng.randint(1, 4))
        if target in start.extracted:
            continue
        E, Fr, m = rules.state_bits(start)
        h, plain = search.heuristic(E, Fr, m), search.heuristic(E, Fr, m, commits=False)
        if h <= plain + 1e-9:
            continue
        raised += 1
        s0 = (start.extracted, start.removed, start.tool)
        want = brute_force_cost(product, target, servo, s0, also=committed(product, rules, target, start))
        assert want is not None and h <= want + 1e-9
        if h > brute_force_cost(product, target, servo, s0) + 1e-9:
            below_plain += 1
    assert raised >= 5 and below_plain >= 1, (raised, below_plain)


@pytest.mark.parametrize("seed", range(8300, 8380))
def test_free_tool_changes_equal_brute_force(seed):
    """With every change cost 0 the planner forgets the mounted tool and takes required
    fasteners at once; the optimum stays the exhaustive one."""
    rng = random.Random(seed)
    product = small_product(seed, 4, 8)
    for tool in product.tools:
        tool.change_cost = 0.0
    servo = random_servo_table(product, seed, inf_share=0.03)
    offenders = random_offenders(product, seed, share=0.2) if seed % 2 else None
    for target in rng.sample(targets(product), min(3, len(targets(product)))):
        check_against_brute_force(product, target, servo, offenders=offenders)


@pytest.mark.parametrize("seed", range(8400, 8460))
def test_retool_gives_a_fixed_order_its_cheapest_tools(seed):
    """retool (the free-changes plan's order, given tools under the real change costs)
    against every tool choice and separation order, enumerated by the reference code."""
    from brute_force import _removal_by_end_tool
    from disasm_gui.core.planning.planner import retool

    rng = random.Random(seed)
    product = small_product(seed, 3, 7)
    servo = random_servo_table(product, seed, inf_share=0.0)
    rules = Rules(product, servo)
    for target in rng.sample(targets(product), min(2, len(targets(product)))):
        try:
            plan = plan_optimal(product, target, servo)
        except UnreachableTarget:
            continue
        seq = [(s.action, s.item) for s in plan.steps if s.action != "separate"]
        actions = [("unfasten", rules.fastener_index[i], 0) if a == "unfasten"
                   else ("remove", rules.item_index[i], ()) for a, i in seq]
        got = retool(rules, actions, rules.state_bits(None))
        w = World(product, servo)
        layer = {product.planner.initial_tool: 0.0}
        extracted, removed = set(), set()
        for a, i in seq:
            nxt = {}
            for tool, c in layer.items():
                if a == "unfasten":
                    for t, v in w.tool_costs(w.fasteners[i].costs, i).items():
                        total = c + v + (w.change[t] if t != tool else 0.0)
                        nxt[t] = min(nxt.get(t, math.inf), total)
                else:
                    options = [w.tool_costs(u.costs, i) for u in w.open_unions(i, extracted)]
                    for t, v in _removal_by_end_tool(w, options, tool).items():
                        nxt[t] = min(nxt.get(t, math.inf), c + v)
            (removed if a == "unfasten" else extracted).add(i)
            layer = nxt
        assert close(got[0], min(layer.values()))
        assert got[0] <= plan.total_cost + 1e-9


def test_chain_graphs_leave_no_reference_cycles():
    """The search holds Python's GC off, so whatever its bounds build must be freed by
    reference counts: the tool-change chain graphs of many states leave no cyclic garbage
    (nested closures calling each other once kept every graph's lists alive, which grew the
    memory and made the final collection overrun the time limit)."""
    import gc

    product = generate_modular_product(60, 3)
    servo = random_servo_table(product, 3, inf_share=0.0)
    rules = Rules(product, servo)
    target = [c for c in product.component_ids() if c.startswith("part")][-1]
    search = Search(rules, rules.target_index(target), rules.state_bits(None), 10.0)
    states = [search.start]
    for _ in range(3):
        states += [(nE, nFr, nm) for _c, nE, nFr, nm, _a in search.successors(*states[-1])]
    gc.collect()
    gc.disable()
    try:
        built = 0
        for E, Fr, m in states:
            search.chain_memo.clear()
            search.required(E)
            if search._chain_graph(E) is not None:
                built += 1
        search.chain_memo.clear()
        assert built > 0
        assert gc.collect() == 0
    finally:
        gc.enable()


@pytest.mark.parametrize("seed", range(8500, 8530))
def test_tool_bounds_are_the_change_bound_with_the_other_tools_free(seed):
    """tool_bounds' mounts of tool t equal change_bound computed with every other tool's
    change cost set to 0 (the projection it stands for), from random states; its extra
    bound is at least its mounts; the heuristic stays below brute force."""
    rng = random.Random(seed)
    product = generate_modular_product(rng.randint(7, 20), seed, n_tools=rng.randint(2, 5))
    servo = random_servo_table(product, seed, inf_share=0.0)
    rules = Rules(product, servo)
    for target in rng.sample(targets(product), min(2, len(targets(product)))):
        for _ in range(4):
            start = random_start(product, rng, rng.randint(0, 5))
            if target in start.extracted:
                continue
            E, Fr, m = rules.state_bits(start)
            search = Search(rules, rules.target_index(target), (E, Fr, m), 10.0)
            mounts, extra = search.tool_bounds(E, Fr, m)
            for t, cost in enumerate(rules.change):
                alone = copy.copy(rules)
                alone.change = [cost if u == t else 0.0 for u in range(len(rules.change))]
                projected = Search(alone, rules.target_index(target), (E, Fr, m), 10.0)
                want = projected.change_bound(E, Fr, m) if cost > 0 else 0.0
                assert mounts[t] == pytest.approx(want, abs=1e-12)
                assert extra[t] >= mounts[t] - 1e-12
            if len(product.components) <= 9:
                best = brute_force_cost(product, target, servo, (start.extracted, start.removed, start.tool))
                assert best is None or search.heuristic(E, Fr, m) <= best + 1e-9


def test_a_landmark_separated_at_the_least_cost_with_the_mounted_tool_goes_at_once():
    """y closes the target x, so y must come out; with g mounted, g separates both of y's
    unions at the least any item can pay (base could separate y-base too, at a dearer
    servo cost): the removal of y is the one successor. With s mounted it is not."""
    product = Product(
        name="forced",
        tools=[Tool("g", change_cost=1.0), Tool("s", change_cost=1.0)],
        components=[Component("x"), Component("y"), Component("base")],
        unions=[
            Union(("y", "x"), "closure", {"g": 0.5}),
            Union(("y", "base"), "contact", {"g": 1.0, "s": 3.0}),
            Union(("x", "base"), "contact", {"s": 1.0}),
        ],
        planner=PlannerSettings(initial_tool="g"),
    )
    servo = {("base", "g"): 5.0, ("base", "s"): 5.0}
    rules = Rules(product, servo)
    x, y = rules.target_index("x"), rules.target_index("y")
    E, Fr, m = rules.state_bits(None)
    search = Search(rules, x, (E, Fr, m), 10.0)
    forced = search.forced(E, Fr, m)
    assert forced is not None and forced[4][:2] == ("remove", y)
    assert {t for _k, t in forced[4][2]} == {m} and close(forced[0], 1.5)
    assert search.successors(E, Fr, m) == [forced]
    s_mounted = rules.state_bits(PlanState(tool="s"))
    assert Search(rules, x, s_mounted, 10.0).forced(*s_mounted) is None
    # y with g (1.5), then x with s (change 1 + 1): 3.5, as brute force finds
    plan = check_against_brute_force(product, "x", servo)
    assert close(plan.total_cost, 3.5) and plan.removal_order == ["y", "x"]
