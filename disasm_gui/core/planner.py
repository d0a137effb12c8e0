"""The optimal planner: least-cost selective disassembly of one target (SPEC §2).

A* over states (extracted items E, removed fasteners Fr, mounted tool m), see ``rules``.
Transitions are ``unfasten(f, t)`` and ``remove(X)``; a removal is one transition whose
separations are ordered and given tools jointly (``rules.best_separations``), one
transition per tool it can leave mounted.

Only the part of the product that can matter is searched (``relevant``): the target's
chain, and recursively for every item X in the set its ancestors, the other ends of the
unions crossing X's border, the closers of the components inside X, and the holding
fasteners of X. Whether a step in the set is enabled and what it costs depends only on
the extraction state of items in the set and the removal state of those fasteners, so
deleting every other step from any plan leaves a valid plan that costs no more (deleting
a step never raises a later tool change: a change pays only for the tool mounted).

Heuristic (admissible and consistent): the operations every completion must still do —
the holding fasteners of the target's chain not yet removed, and the unions crossing the
border of a chain item whose two ends are still in one workpiece (those ends must end up
in different workpieces, and workpieces only split by separating such a union) — each at
its cheapest cost with a tool of a set S, plus the change costs of S's tools other than
the mounted one, minimised over S. A union's cheapest cost uses the smallest servo cost
of any item that could move it.

Anytime: a greedy dive gives a first plan; more dives run during the search; when the
search cannot finish within the time limit (or is cancelled) the best plan so far comes
back with ``optimal: false`` and the smallest f-value left open as a lower bound.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import time

import numpy as np

from .plan import Plan, PlanState
from .progress import Cancelled
from .rules import (
    INF,
    ROOT,
    Rules,
    UnreachableTarget,
    best_separations,
    bits,
    explain_unreachable,
)

MAX_HEURISTIC_TOOLS = 12
DIVE_EVERY = 3000  # expansions between greedy dives
TOL = 1e-9


def relevant(rules: Rules, target: int):
    """(items mask, fasteners mask) of the steps that can matter for extracting target."""
    items = 0
    fasteners = 0
    below_target = rules.below[target]
    todo = [target, *rules.anc[target]]
    while todo:
        x = todo.pop()
        if items >> x & 1 or below_target >> x & 1:
            continue
        items |= 1 << x
        todo.extend(rules.anc[x])
        todo.extend(o for _k, o in rules.touching[x])
        for _b, plain, routes in rules.closure_constraints[x]:
            todo.extend(a for a, _k in plain)
            for _label, group in routes:
                todo.extend(a for a, _k in group)
        for j in rules.holding_list[x]:
            fasteners |= 1 << j
            if rules.fparent[j] != ROOT:
                todo.append(rules.fparent[j])
    return items, fasteners


def relevant_pairs(product, target: str, exclude_tools=(), exclude_items=()) -> list:
    """The (item id, tool id) servo pairs planning for ``target`` can use."""
    rules = Rules(product, None, exclude_tools, exclude_items)
    t = rules.target_index(target)
    items, fasteners = relevant(rules, t)
    pairs = []
    for j in bits(fasteners):
        f = product.fasteners[j]
        pairs.extend((f.id, tool) for tool in f.costs if tool in rules.tool_index)
    for x in bits(items):
        tools = set()
        for k, _o in rules.touching[x]:
            tools.update(rules.unions[k].costs)
        pairs.extend((rules.items[x], tool) for tool in rules.tools if tool in tools)
    return list(dict.fromkeys(pairs))


class Search:
    """One A* search for one target from one start state."""

    def __init__(self, rules: Rules, target: int, start, time_limit: float, state=None,
                 max_expansions=None, on_incumbent=None):
        self.rules = r = rules
        self.target = target
        self.start = start
        self.deadline = time.monotonic() + float(time_limit)
        self.task = state
        self.max_expansions = max_expansions
        self.items, self.fasteners = relevant(r, target)
        self.item_list = [x for x in bits(self.items) if not r.item_excluded[x]]
        self.fastener_list = [j for j in bits(self.fasteners) if r.fcosts[j]]
        self.options_memo = {}
        self.removal_memo = {}
        self.sep_memo = {}
        self._setup_heuristic()
        self.expanded = 0
        self.incumbent = None  # (cost, actions)
        self.on_incumbent = on_incumbent

    # --- heuristic ------------------------------------------------------------------------
    def _setup_heuristic(self):
        r = self.rules
        chain = [*r.anc[self.target], self.target]
        self.req_fasteners = 0
        unions = {}
        for c in chain:
            self.req_fasteners |= r.holding[c]
            for k, _o in r.touching[c]:
                unions[k] = True
        self.req_unions = sorted(unions)
        self.req_union_pos = {k: i for i, k in enumerate(self.req_unions)}
        dep = 0
        for k in self.req_unions:
            for e in r.uend[k]:
                dep |= (1 << e) | r.anc_mask[e]
        self.req_union_dep = dep
        movers = [x for x in self.item_list]
        usable = [t for t in range(len(r.tools)) if r.tool_ok[t]]
        if len(usable) > MAX_HEURISTIC_TOOLS:
            columns = [usable]  # one column: every tool, no change costs counted
            charge = False
        else:
            columns = [[usable[i] for i in range(len(usable)) if s >> i & 1]
                       for s in range(1 << len(usable))]
            charge = True
        n_cols = len(columns)

        def row(lb):  # lb: {tool: cheapest cost}
            return np.array([min((lb[t] for t in col if t in lb), default=INF) for col in columns])

        self.f_rows = {}
        for j in bits(self.req_fasteners):
            lb = {t: b + s for t, (b, s) in r.fcosts[j].items()}
            self.f_rows[j] = row(lb)
        self.u_rows = []
        for k in self.req_unions:
            p, q = r.uend[k]
            lb = {}
            for x in movers:
                if (r.inside[x] >> p & 1) != (r.inside[x] >> q & 1):
                    for t, (b, s) in r.union_costs(k, x).items():
                        if b + s < lb.get(t, INF):
                            lb[t] = b + s
            self.u_rows.append(row(lb))
        n_tools = len(r.tools)
        self.change_rows = np.zeros((n_tools + 1, n_cols))
        if charge:
            for m in range(-1, n_tools):
                self.change_rows[m] = [sum(r.change[t] for t in col if t != m) for col in columns]
        self.zero_row = np.zeros(n_cols)
        self.h_memo = {}
        self.vec_memo = {}
        self.same_memo = {}

    def _same_workpiece_unions(self, E: int) -> int:
        key = E & self.req_union_dep
        got = self.same_memo.get(key)
        if got is None:
            r = self.rules
            got = 0
            for i, k in enumerate(self.req_unions):
                p, q = r.uend[k]
                if r.workpiece(E, p) == r.workpiece(E, q):
                    got |= 1 << i
            self.same_memo[key] = got
        return got

    def heuristic(self, E: int, Fr: int, m: int) -> float:
        fmask = self.req_fasteners & ~Fr
        umask = self._same_workpiece_unions(E)
        key = (fmask, umask, m)
        h = self.h_memo.get(key)
        if h is None:
            vkey = (fmask, umask)
            vec = self.vec_memo.get(vkey)
            if vec is None:
                vec = self.zero_row.copy()
                for j in bits(fmask):
                    vec += self.f_rows[j]
                for i in bits(umask):
                    vec += self.u_rows[i]
                self.vec_memo[vkey] = vec
            h = float(np.min(vec + self.change_rows[m]))
            self.h_memo[key] = h
        return h

    # --- transitions ------------------------------------------------------------------------
    def _removal_options(self, x: int, E: int):
        """Separations of remove(x) in E as cost options, or None when not enabled
        (fasteners not considered)."""
        key = (x, E & self.rules.dep[x])
        got = self.removal_memo.get(key, False)
        if got is False:
            r = self.rules
            opened, _why = r.removal(x, E, -1)
            if opened is None:
                got = None
            else:
                got = (opened, tuple(
                    {t: b + s for t, (b, s) in r.union_costs(k, x).items()} for k in opened
                ))
            self.removal_memo[key] = got
        return got

    def successors(self, E: int, Fr: int, m: int):
        """(cost, E', Fr', m', action) for every enabled step in the relevant part."""
        r = self.rules
        out = []
        change = r.change
        for j in self.fastener_list:
            if Fr >> j & 1 or not r.is_free(E, r.fparent[j]):
                continue
            nFr = Fr | (1 << j)
            for t, (b, s) in r.fcosts[j].items():
                cost = b + s + (change[t] if t != m else 0.0)
                out.append((cost, E, nFr, t, ("unfasten", j, t)))
        for x in self.item_list:
            if E >> x & 1 or r.holding[x] & ~Fr:
                continue
            got = self._removal_options(x, E)
            if got is None:
                continue
            opened, options = got
            skey = (x, opened, m)
            seps = self.sep_memo.get(skey)
            if seps is None:
                seps = best_separations(list(options), m, change)
                seps = self.sep_memo[skey] = tuple(
                    (e, cost, tuple((opened[i], t) for i, t in order))
                    for e, (cost, order) in seps.items()
                )
            nE = E | (1 << x)
            for e, cost, order in seps:
                out.append((cost, nE, Fr, e, ("remove", x, order)))
        return out

    # --- search ------------------------------------------------------------------------------
    def dive(self, E: int, Fr: int, m: int, g: float, actions: list):
        """Greedy completion: always the successor with the least f = g + h."""
        t = self.target
        actions = list(actions)
        while not (E >> t & 1):
            best = None
            for cost, nE, nFr, nm, act in self.successors(E, Fr, m):
                f = g + cost + self.heuristic(nE, nFr, nm)
                if best is None or f < best[0] - TOL or (abs(f - best[0]) <= TOL and cost > best[1]):
                    best = (f, cost, nE, nFr, nm, act)
            if best is None or best[0] == INF:
                return None
            _f, cost, E, Fr, m, act = best
            g += cost
            actions.append(act)
        return g, actions

    def _offer(self, result):
        if result is None:
            return False
        cost, actions = result
        if self.incumbent is None or cost < self.incumbent[0] - TOL:
            self.incumbent = (cost, actions)
            if self.on_incumbent is not None:
                self.on_incumbent(cost, actions)
            return True
        return False

    def path(self, key, parents) -> list:
        actions = []
        while True:
            prev = parents.get(key)
            if prev is None:
                break
            key, act = prev
            actions.append(act)
        actions.reverse()
        return actions

    def run(self):
        """Returns (cost, actions, optimal, lower bound)."""
        E0, Fr0, m0 = self.start
        t = self.target
        h0 = self.heuristic(E0, Fr0, m0)
        self._offer(self.dive(E0, Fr0, m0, 0.0, []))
        start_key = (E0, Fr0, m0)
        best_g = {start_key: 0.0}
        parents = {start_key: None}
        heap = [(h0, -0.0, 0, E0, Fr0, m0)]
        seq = 1
        lower = h0
        task = self.task
        while heap:
            f, ng, _s, E, Fr, m = heapq.heappop(heap)
            g = -ng
            key = (E, Fr, m)
            if g > best_g.get(key, INF) + TOL:
                continue  # stale entry
            lower = max(lower, f)
            if self.incumbent is not None and f >= self.incumbent[0] - TOL:
                # nothing left open can beat the incumbent
                return self.incumbent[0], self.incumbent[1], True, self.incumbent[0]
            if E >> t & 1:
                actions = self.path(key, parents)
                self._offer((g, actions))
                return g, actions, True, g
            self.expanded += 1
            if self.expanded % 256 == 0:
                stop = time.monotonic() > self.deadline or (task is not None and task.cancelled)
                if self.max_expansions is not None and self.expanded >= self.max_expansions:
                    stop = True
                if stop:
                    heap.append((f, ng, _s, E, Fr, m))
                    bound = min(x[0] for x in heap)
                    if self.incumbent is None:
                        if task is not None and task.cancelled:
                            raise Cancelled()
                        self._offer(self.dive(E, Fr, m, g, self.path(key, parents)))
                    if self.incumbent is None:
                        raise Cancelled()
                    return self.incumbent[0], self.incumbent[1], False, min(bound, self.incumbent[0])
                if task is not None and self.expanded % 1024 == 0:
                    inc = self.incumbent[0] if self.incumbent else INF
                    frac = lower / inc if inc < INF and inc > 0 else 0.0
                    task.progress(min(0.99, frac),
                                  f"{self.expanded} states; bound {lower:.3f}, best {inc:.3f}")
            if self.expanded % DIVE_EVERY == 0:
                self._offer(self.dive(E, Fr, m, g, self.path(key, parents)))
            inc = self.incumbent[0] if self.incumbent is not None else INF
            for cost, nE, nFr, nm, act in self.successors(E, Fr, m):
                ng2 = g + cost
                nkey = (nE, nFr, nm)
                if ng2 >= best_g.get(nkey, INF) - TOL:
                    continue
                nf = ng2 + self.heuristic(nE, nFr, nm)
                if nf >= inc - TOL:
                    continue
                best_g[nkey] = ng2
                parents[nkey] = (key, act)
                heapq.heappush(heap, (nf, -ng2, seq, nE, nFr, nm))
                seq += 1
        if self.incumbent is None:
            return None
        return self.incumbent[0], self.incumbent[1], True, self.incumbent[0]


def plan_optimal(product, target: str, servo=None, start: PlanState | None = None,
                 exclude_tools=(), exclude_items=(), time_limit: float = 10.0, state=None,
                 max_expansions=None) -> Plan:
    """The least-cost plan that extracts ``target`` (SPEC §2).

    ``servo``: {(item id, tool id): servo cost} (missing pairs cost 0; inf = unusable).
    ``start``: where to start (default: nothing extracted, ``planner.initial_tool``).
    Raises ``UnreachableTarget`` (with reasons) when no plan exists, ``PlanningError`` on
    bad ids or an impossible start state, ``progress.Cancelled`` when cancelled before any
    plan was found.
    """
    began = time.monotonic()
    rules = Rules(product, servo, exclude_tools, exclude_items)
    t = rules.target_index(target)
    E0, Fr0, m0 = rules.state_bits(start)
    start_state = start if start is not None else PlanState(tool=product.planner.initial_tool)
    plan = Plan(product=product.name, target=target, planner="optimal", start=start_state,
                excluded_tools=tuple(rules.excluded_tools), excluded_items=tuple(rules.excluded_items),
                servo=servo is not None)
    if E0 >> t & 1:
        plan.optimal = True
        plan.elapsed_s = time.monotonic() - began
        return plan
    reasons = explain_unreachable(rules, t, E0, Fr0)
    if reasons:
        raise UnreachableTarget(target, reasons)
    def partial(cost, actions):
        if state is not None:
            best = dataclasses.replace(plan, steps=rules.make_steps(actions, m0),
                                       optimal=False, lower_bound=None)
            state.set_partial(best)

    search = Search(rules, t, (E0, Fr0, m0), time_limit, state, max_expansions, partial)
    result = search.run()
    if result is None:  # cannot happen after the reachability test; kept as a guard
        raise UnreachableTarget(target, [f"no plan found for {target}"])
    cost, actions, proven, lower = result
    plan.steps = rules.make_steps(actions, m0)
    plan.optimal = bool(proven)
    plan.states_expanded = search.expanded
    plan.lower_bound = None if proven else float(lower)
    plan.elapsed_s = time.monotonic() - began
    if state is not None:
        state.progress(1.0, "done")
    assert math.isclose(plan.total_cost, cost, rel_tol=1e-9, abs_tol=1e-9), (plan.total_cost, cost)
    return plan
