"""The paper's planner, exactly as SPEC §2 words it.

For X in the chain of the target (outermost subassembly down to the target):
unfasten each holding fastener of X not yet removed (file order), each with its cheapest
tool (cost including servo; ties: the first tool in file order); then separate the open
unions of X (file order, cheapest tool each) and extract X.

It ignores closures, tool changes and offenders (SPEC §7) when choosing. The plan reports
the tool-change cost of executing it in that order from the start tool, and
``feasible: false`` with the reasons when a removal breaks a closure condition (closer,
closed component) or a step uses a tool while one of its offenders is present (the
offender and the servo's reason). An operation with no usable tool at all makes the
target unreachable for this planner.
"""

from __future__ import annotations

import time

from .plan import Plan, PlanState
from .rules import INF, Rules, UnreachableTarget, route_note, tool_troubles


def cheapest_tool(costs: dict) -> int:
    """The tool index with the least base + servo cost; ties: first in file order."""
    best, best_cost = None, INF
    for t in sorted(costs):
        b, s = costs[t]
        if b + s < best_cost:
            best, best_cost = t, b + s
    return best


def plan_paper(product, target: str, servo=None, start: PlanState | None = None,
               exclude_tools=(), exclude_items=(), offenders=None) -> Plan:
    """The paper planner's plan for ``target``; ``optimal`` is always false.
    ``offenders``: as for ``plan_optimal``; a step taken while one is present is a break."""
    began = time.monotonic()
    rules = Rules(product, servo, exclude_tools, exclude_items, offenders)
    t = rules.target_index(target)
    E, Fr, m0 = rules.state_bits(start)
    start_state = start if start is not None else PlanState(tool=product.planner.initial_tool)
    chain = [*reversed(rules.anc[t]), t]
    actions = []
    reasons = []
    for x in chain:
        if E >> x & 1:
            continue
        name = rules.items[x]
        if rules.item_excluded[x]:
            raise UnreachableTarget(target, [f"{rules.describe_item(x)} is excluded"])
        for j in rules.holding_list[x]:
            if Fr >> j & 1:
                continue
            f = product.fasteners[j]
            if rules.fastener_excluded[j]:
                raise UnreachableTarget(target, [f"fastener {f.id} (holding {name}) is excluded"])
            if not rules.fcosts[j]:
                raise UnreachableTarget(
                    target,
                    [f"no tool can undo fastener {f.id} (holding {name}): "
                     + tool_troubles(rules, f.costs, f.id)],
                )
            tool = cheapest_tool(rules.fcosts[j])
            for oid, why in rules.present_offenders(rules.fastener_offenders[j], tool, E, Fr):
                reasons.append(f"unfasten({f.id}) with {rules.tools[tool]} while {oid} is present: {why}")
            actions.append(("unfasten", j, tool))
            Fr |= 1 << j
        w = rules.workpiece_above(E, x)
        for a, b, route, _k in rules.closure_blocks(x, E):
            reasons.append(
                f"remove({name}) breaks a closure: {rules.items[a]} closes {rules.items[b]}"
                + route_note(route)
                + f" and {rules.items[a]} is still in {rules.describe_workpiece(w)}"
            )
        seps = []
        for k in rules.open_unions(x, E):
            costs = rules.union_costs(k, x)
            if not costs:
                u = rules.unions[k]
                raise UnreachableTarget(
                    target,
                    [f"no tool can separate {rules.describe_union(k)} when removing {name}: "
                     + tool_troubles(rules, u.costs, name)],
                )
            seps.append((k, cheapest_tool(costs)))
        for tool in dict.fromkeys(tool for _k, tool in seps):
            for oid, why in rules.present_offenders(rules.item_offenders[x], tool, E, Fr):
                reasons.append(f"remove({name}) separates with {rules.tools[tool]} while {oid} "
                               f"is present: {why}")
        actions.append(("remove", x, tuple(seps)))
        E |= 1 << x
    plan = Plan(
        product=product.name,
        target=target,
        planner="paper",
        steps=rules.make_steps(actions, m0),
        optimal=False,
        feasible=not reasons,
        reasons=reasons,
        start=start_state,
        excluded_tools=tuple(rules.excluded_tools),
        excluded_items=tuple(rules.excluded_items),
        servo=servo is not None,
        elapsed_s=time.monotonic() - began,
    )
    if plan.overflows:
        plan.feasible = False
        plan.reasons.append("the plan's costs add up to more than the largest number this machine "
                            "holds (the cost sum overflows); make the costs smaller")
    return plan
