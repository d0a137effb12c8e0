"""Independent reference code for the planner tests: SPEC §2 re-implemented from scratch
with plain sets and strings (nothing from disasm_gui.core.planning.rules / hierarchy / planner).

- ``World``: the words of SPEC §2 (parent, inside, workpiece, holding fasteners, open
  unions, the closure condition) on a Product.
- ``brute_force_cost``: Dijkstra over every state of the whole product (no pruning, no
  heuristic); a removal tries every order of its separations and every tool for each.
- ``replay``: re-executes a plan JSON step by step under SPEC §2 and recomputes its costs.
"""

from __future__ import annotations

import heapq
import itertools
import math

ROOT = "<root>"


class World:
    def __init__(self, product, servo=None, exclude_tools=(), exclude_items=(), offenders=None):
        self.product = product
        self.offenders = {key: dict(v) for key, v in (offenders or {}).items()}
        self.servo = dict(servo or {})
        self.bad_tools = set(exclude_tools)
        self.bad_items = set(exclude_items)
        self.parent = {}
        for s in product.subassemblies:
            for m in s.members:
                self.parent[m] = s.id
        self.components = [c.id for c in product.components]
        self.subassemblies = [s.id for s in product.subassemblies]
        self.removables = self.components + self.subassemblies
        self.fasteners = {f.id: f for f in product.fasteners}
        self.change = {t.id: t.change_cost for t in product.tools}
        self.unions = list(product.unions)

    def parent_of(self, x):
        return self.parent.get(x, ROOT)

    def ancestors(self, x):
        out = []
        p = self.parent_of(x)
        while p != ROOT:
            out.append(p)
            p = self.parent_of(p)
        return out

    def inside(self, x):
        if x in self.components:
            return {x}
        return {c for c in self.components if x in self.ancestors(c)}

    def workpiece(self, c, extracted):
        for y in [c] + self.ancestors(c):
            if y in extracted:
                return y
        return ROOT

    def free(self, p, extracted):
        return p == ROOT or p in extracted

    def holding(self, x):
        ins = self.inside(x)
        return [f for f, fa in self.fasteners.items()
                if x not in self.ancestors(f) and any(c in ins for c in fa.fastens)]

    def open_unions(self, x, extracted):
        ins = self.inside(x)
        return [u for u in self.unions
                if (u.a in ins) != (u.b in ins)
                and self.workpiece(u.a, extracted) == self.workpiece(u.b, extracted)]

    def closure_breaks(self, x, extracted):
        """[(closer, closed)] that forbid remove(x); empty when the condition holds."""
        ins = self.inside(x)
        out = []
        for b in sorted(ins):
            wb = self.workpiece(b, extracted)
            plain = [u.a for u in self.unions
                     if u.kind == "closure" and u.b == b and u.a not in ins and u.route is None]
            routed = {}
            for u in self.unions:
                if u.kind == "closure" and u.b == b and u.a not in ins and u.route is not None:
                    # SPEC §6: a route is one label or a list; the closer is in each route
                    labels = [u.route] if isinstance(u.route, str) else list(u.route)
                    for label in labels:
                        routed.setdefault(label, []).append(u.a)
            for a in plain:
                if self.workpiece(a, extracted) == wb:
                    out.append((a, b))
            if routed:
                ok_routes = [r for r, group in routed.items()
                             if all(self.workpiece(a, extracted) != wb for a in group)]
                if not ok_routes:
                    for group in routed.values():
                        out.extend((a, b) for a in group if self.workpiece(a, extracted) == wb)
        return out

    def present(self, o, extracted, removed):
        """SPEC §7: an offender is present while it (a fastener: removed) and every
        subassembly above it are not extracted."""
        if o in self.fasteners and o in removed:
            return False
        return o not in extracted and not any(a in extracted for a in self.ancestors(o))

    def in_the_way(self, mover, t, extracted, removed):
        """The offenders of (mover, t) present in the state."""
        return [o for o in self.offenders.get((mover, t), {})
                if self.present(o, extracted, removed)]

    def servo_of(self, x, t):
        v = self.servo.get((x, t), 0.0)
        return math.inf if (v != v or v == math.inf) else float(v)

    def tool_costs(self, costs, mover, state=None):
        """{tool: base + servo} usable for an operation moving ``mover``; with ``state``
        (extracted, removed) also leaving out tools with an offender present."""
        out = {}
        for t, base in costs.items():
            if t in self.bad_tools or t not in self.change:
                continue
            if state is not None and self.in_the_way(mover, t, *state):
                continue
            s = self.servo_of(mover, t)
            if s == math.inf:
                continue
            out[t] = base + s
        return out

    def can_remove(self, x, extracted, removed):
        return (x not in self.bad_items and x not in extracted
                and self.free(self.parent_of(x), extracted)
                and all(f in removed for f in self.holding(x))
                and not self.closure_breaks(x, extracted))

    def can_unfasten(self, f, extracted, removed):
        return (f not in self.bad_items and f not in removed
                and self.free(self.parent_of(f), extracted))


def _removal_by_end_tool(world, options, tool):
    """Brute force over every order and tool choice: {end tool: least cost}."""
    if not options:
        return {tool: 0.0}
    best = {}
    k = len(options)
    for perm in itertools.permutations(range(k)):
        for choice in itertools.product(*[sorted(options[i]) for i in perm]):
            mounted = tool
            cost = 0.0
            for i, t in zip(perm, choice):
                if t != mounted:
                    cost += world.change[t]
                    mounted = t
                cost += options[i][t]
            if cost < best.get(mounted, math.inf):
                best[mounted] = cost
    return best


def brute_force_cost(product, target, servo=None, start=None, exclude_tools=(), exclude_items=(),
                     offenders=None, also=None):
    """The least total cost that extracts ``target``, or None when no plan does.

    ``start``: (extracted ids, removed fastener ids, mounted tool) or None for the
    initial state with ``planner.initial_tool``. ``also``: a further goal, a predicate of
    the extracted ids that must hold too when the target is out.
    """
    world = World(product, servo, exclude_tools, exclude_items, offenders)
    if start is None:
        s0 = (frozenset(), frozenset(), product.planner.initial_tool)
    else:
        s0 = (frozenset(start[0]), frozenset(start[1]), start[2])
    dist = {s0: 0.0}
    heap = [(0.0, 0, s0)]
    counter = 1
    memo = {}
    while heap:
        d, _c, s = heapq.heappop(heap)
        if d > dist[s]:
            continue
        extracted, removed, tool = s
        if target in extracted and (also is None or also(extracted)):
            return d
        moves = []
        for f, fa in world.fasteners.items():
            if world.can_unfasten(f, extracted, removed):
                for t, c in world.tool_costs(fa.costs, f, (extracted, removed)).items():
                    moves.append((c + (world.change[t] if t != tool else 0.0),
                                  (extracted, removed | {f}, t)))
        for x in world.removables:
            if not world.can_remove(x, extracted, removed):
                continue
            opened = world.open_unions(x, extracted)
            options = [world.tool_costs(u.costs, x, (extracted, removed)) for u in opened]
            if any(not o for o in options):
                continue
            key = (x, tuple(id(u) for u in opened), tool, tuple(tuple(sorted(o)) for o in options))
            if key not in memo:
                memo[key] = _removal_by_end_tool(world, options, tool)
            for end, c in memo[key].items():
                moves.append((c, (extracted | {x}, removed, end)))
        for c, ns in moves:
            nd = d + c
            if nd < dist.get(ns, math.inf) - 1e-12:
                dist[ns] = nd
                heapq.heappush(heap, (nd, counter, ns))
                counter += 1
    return None


class ReplayError(AssertionError):
    pass


def replay(product, plan, servo=None, start=None, exclude_tools=(), exclude_items=(),
           allow_closure_breaks=False, offenders=None):
    """Re-execute the plan JSON ``plan`` under SPEC §2 (and §7 with ``offenders``); raise
    ReplayError on any rule broken or number wrong. Returns {"total_cost",
    "tool_change_cost", ..., "breaks", "offender_breaks"}.

    ``allow_closure_breaks``: record closure violations in "breaks" and steps taken while an
    offender is present in "offender_breaks" [(step action, item, tool, offender)] instead
    of failing.
    """
    world = World(product, servo, exclude_tools, exclude_items, offenders)
    offender_breaks = []

    def check_offenders(i, action, mover, t):
        for o in world.in_the_way(mover, t, extracted, removed):
            if not allow_closure_breaks:
                fail(f"step {i+1}: {action} {mover} with {t} while offender {o} is present")
            offender_breaks.append((action, mover, t, o))
    if start is None:
        extracted, removed, tool = set(), set(), product.planner.initial_tool
    else:
        extracted, removed, tool = set(start[0]), set(start[1]), start[2]

    def close(a, b):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)

    def fail(msg):
        raise ReplayError(msg)

    steps = plan["steps"]
    ops, changes, servo_sum = [], [], []
    breaks = []
    order = []
    i = 0
    for k, st in enumerate(steps):
        if st["index"] != k + 1:
            fail(f"step {k}: index {st['index']}")
    while i < len(steps):
        st = steps[i]
        if st["action"] == "unfasten":
            f = st["item"]
            if f not in world.fasteners:
                fail(f"step {i+1}: {f} is not a fastener")
            if not world.can_unfasten(f, extracted, removed):
                fail(f"step {i+1}: unfasten {f} not enabled")
            t = st["tool"]
            usable = world.tool_costs(world.fasteners[f].costs, f)
            if t not in usable:
                fail(f"step {i+1}: tool {t} cannot unfasten {f}")
            check_offenders(i, "unfasten", f, t)
            change = world.change[t] if t != tool else 0.0
            if not close(st["cost"], usable[t]) or not close(st["tool_change_cost"], change):
                fail(f"step {i+1}: cost {st['cost']}/{st['tool_change_cost']} expected {usable[t]}/{change}")
            if not close(st["servo_cost"], world.servo_of(f, t)):
                fail(f"step {i+1}: servo cost")
            ops.append(usable[t])
            changes.append(change)
            servo_sum.append(world.servo_of(f, t))
            tool = t
            removed.add(f)
            i += 1
            continue
        x = st["item"]
        j = i
        while j < len(steps) and steps[j]["action"] == "separate":
            if steps[j]["item"] != x:
                fail(f"step {j+1}: separate for {steps[j]['item']} inside the removal of {x}")
            j += 1
        if j >= len(steps) or steps[j]["action"] != "extract" or steps[j]["item"] != x:
            fail(f"step {i+1}: separations of {x} not followed by extract {x}")
        if x not in world.removables:
            fail(f"step {j+1}: {x} cannot be removed")
        if x in world.bad_items or x in extracted:
            fail(f"step {j+1}: remove {x}: excluded or already extracted")
        if not world.free(world.parent_of(x), extracted):
            fail(f"step {j+1}: remove {x}: parent not free")
        missing = [f for f in world.holding(x) if f not in removed]
        if missing:
            fail(f"step {j+1}: remove {x}: fasteners {missing} still in")
        br = world.closure_breaks(x, extracted)
        if br:
            if not allow_closure_breaks:
                fail(f"step {j+1}: remove {x} breaks closures {br}")
            breaks.extend((x, a, b) for a, b in br)
        opened = world.open_unions(x, extracted)
        want = sorted((tuple(u.between), u.kind) for u in opened)
        got = sorted((tuple(steps[s]["union"]), steps[s]["kind"]) for s in range(i, j))
        if want != got:
            fail(f"step {i+1}: remove {x} separates {got}, open unions are {want}")
        by_key = {(tuple(u.between), u.kind): u for u in opened}
        for s in range(i, j):
            sp = steps[s]
            u = by_key[(tuple(sp["union"]), sp["kind"])]
            usable = world.tool_costs(u.costs, x)
            t = sp["tool"]
            if t not in usable:
                fail(f"step {s+1}: tool {t} cannot separate {u.between} moving {x}")
            check_offenders(s, "separate", x, t)
            change = world.change[t] if t != tool else 0.0
            if not close(sp["cost"], usable[t]) or not close(sp["tool_change_cost"], change):
                fail(f"step {s+1}: cost {sp['cost']}/{sp['tool_change_cost']} expected {usable[t]}/{change}")
            if not close(sp["servo_cost"], world.servo_of(x, t)):
                fail(f"step {s+1}: servo cost")
            ops.append(usable[t])
            changes.append(change)
            servo_sum.append(world.servo_of(x, t))
            tool = t
        ex = steps[j]
        if ex["tool"] is not None or ex["cost"] != 0 or ex["tool_change_cost"] != 0:
            fail(f"step {j+1}: extract must cost 0 with no tool")
        extracted.add(x)
        order.append(x)
        i = j + 1
    if plan["target"] not in extracted:
        fail("the plan does not extract the target")
    if order and order[-1] != plan["target"]:
        fail("the plan goes on after extracting the target")
    total = math.fsum(ops) + math.fsum(changes)
    result = {
        "total_cost": total,
        "operations_cost": math.fsum(ops),
        "tool_change_cost": math.fsum(changes),
        "servo_cost": math.fsum(servo_sum),
        "breaks": breaks,
        "offender_breaks": offender_breaks,
    }
    for key in ("total_cost", "operations_cost", "tool_change_cost", "servo_cost"):
        if not close(plan[key], result[key]):
            fail(f"{key} {plan[key]} but the steps add up to {result[key]}")
    if plan["removal_order"] != order:
        fail(f"removal_order {plan['removal_order']} but the steps extract {order}")
    return result
