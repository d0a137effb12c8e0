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

Heuristic (admissible): the operations every completion must still do, each counted
once. The landmark items L are the items every completion must still extract: the
target's chain, the ancestors of items in L, and for an item y in L the item z that must
carry away a closer of a component inside y (an unrouted closer, or every closer of a
route when only one route is left open), or the far end of a union crossing y's border
that no item on y's side can separate (no usable tool). z is the child of LCA(a, b) on
the closer's line: nothing else can split the two workpieces in time. The operations
are the holding fasteners of L not yet removed and the unions crossing the border of an
item of L whose two ends are still in one workpiece (they must end up in different ones,
and workpieces only split by separating such a union); each costs at least its cheapest
cost with a tool of a set S (a union: over the items that can still separate it — on
each end's line the child of the ends' common ancestor, since an item below it waits for
its parent's extraction, which separates the union; never the closed side of a closure
without route), plus the change costs of S's tools other than the mounted one,
minimised over S. When several routes are open for a closed component, at least one
route's closers must go: the cheapest route's extra operations are added, for route
choices whose operations do not overlap. With change costs, a second bound on the
changes: those forced along the dearest chain of operations that every completion does
in a fixed order with a known tool (``change_bound``; a route choice counts the chains
through whichever route is taken), and per tool the same DP with the other tools'
changes free (``tool_bounds``: a plan pays Σ_t change(t) × mounts of t, so the tools'
bounds add up, each on its own chain); per S the largest is added. A second bound
(``floor``): the operations at their cheapest with any tool plus, per tool, the larger
of its change and a chain in which each operation whose one cheapest tool is t either
mounts t or pays its next cheapest tool's extra cost. With change costs, f is also at
least the free-changes optimum (or its bound) plus the changes the path paid plus the
heuristic's change-only bound. A search uses the same DPs compiled (``boundkernel``, the
same values) from the start when this process has them, or switches after a second when
numba's cache holds them.

Commitments: a plan that unfastens a fastener and then extracts no item it holds costs no
less without that step (the fastener only keeps its items in; it is no offender), so the
search looks only at plans where every fastener removed on the way holds an item that
comes out. From a state, each removed fastener whose items are neither out nor landmarks
is a choice of one of its items to extract, priced like a route choice
(``_commit_choices``); a removed fastener thus costs its f-value the extraction it stands
for, and the subsets of conditional fasteners that no cheap plan extends stop being flat.

Twins: fasteners with the same parent, holding the same relevant items, with one and the
same tool and no offenders either way, come out in one step (``_twin_classes``): in any
plan each can move to just before the last of its class at no extra cost.

Pruning that keeps an optimal plan (``forced``): a required fastener whose cheapest tool
is mounted (any tool, when no change costs anything) is unfastened at once; a landmark
item with no union left to separate is extracted at once, and so is one that separates
each of its open unions with the mounted tool (any tool, when no change costs anything)
at the least any item can pay for it. When no change costs anything, states do not
remember the mounted tool.

Anytime: a greedy dive and a weighted A* (f = g + 2h) give a first plan; with
change costs, first the plan with changes made free (a quarter of the time), whose
order is then given its cheapest tools (``retool``, done to every incumbent) and whose
cost bounds the real optimum from below. The A* then prunes with the incumbent, which
greedy dives from the state being expanded improve now and then (every 3000 expansions,
the wait doubling after each dive that finds nothing better). When
the search cannot finish within the time limit, the expansion budget or the memory
limit (or is cancelled) the best plan so far comes back with ``optimal: false``, the
limit that stopped it, and the smallest f-value left open as a lower bound.
``states_expanded`` counts the states expanded by the weighted and the exact A* and
the free-changes search (greedy dives not counted).
"""

from __future__ import annotations

import copy
import dataclasses
import gc
import heapq
import math
import os
import sys
import time

import numpy as np

from . import boundkernel
from .plan import Plan, PlanState
from ..product.model import CLOSURE
from ..product.moves import relevant_pairs as planning_pairs
from ..progress import Cancelled
from .rules import (
    INF,
    _mask,
    ROOT,
    Rules,
    UnreachableTarget,
    best_separations,
    bits,
    explain_unreachable,
)

MAX_HEURISTIC_TOOLS = 12
DIVE_EVERY = 3000  # expansions between greedy dives (doubled after each that finds nothing better)
TEARDOWN_PER_ENTRY = 7e-7  # s to free one open-list entry with its table rows (measured)
WEIGHT = 2.0  # the weighted A* that looks for a good first plan ...
WEIGHTED_BUDGET = 60000  # ... expands at most this many states
WEIGHTED_SHARE = 0.3  # ... within this share of the time limit
REPORT_EVERY = 0.25  # s between progress reports to a task state
FREE_SHARE = 0.25  # with tool changes on, the free-changes plan first gets this share
TOL = 1e-9
MEMORY_LIMIT = 2 * 1024 ** 3  # bytes of resident memory at which a search stops with its best plan
MEMORY_EVERY = 512  # expansions between memory checks
COMPILE_AFTER = 1.0  # s: a search still running then has the compiled bounds made (boundkernel)
COMPILE_EVERY = 256  # expansions between looks at the clock for that
TIMING_FIELDS = ("states_expanded", "optimal", "lower_bound", "total_cost", "operations_cost",
                 "tool_change_cost", "servo_cost", "removal_order", "steps")


def resident_bytes() -> int:
    """The resident memory of this process (Linux /proc; elsewhere the peak so far)."""
    try:
        with open("/proc/self/statm", "rb") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError, AttributeError):
        import resource

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak if sys.platform == "darwin" else peak * 1024


def relevant(rules: Rules, target: int):
    """(items mask, fasteners mask) of the steps that can matter for extracting target."""
    items = 0
    fasteners = 0
    below_target = rules.below[target]
    todo = [target, *rules.anc[target]]
    ftodo = []

    def offenders_of(table):  # items and fasteners whose presence blocks a tool (SPEC §7)
        for recs in table.values():
            for _em, _fm, oid, _why in recs:
                if oid in rules.item_index:
                    todo.append(rules.item_index[oid])
                else:
                    ftodo.append(rules.fastener_index[oid])

    while todo or ftodo:
        if ftodo:
            j = ftodo.pop()
            if fasteners >> j & 1:
                continue
            fasteners |= 1 << j
            if rules.fparent[j] != ROOT:
                todo.append(rules.fparent[j])
            offenders_of(rules.fastener_offenders[j])
            continue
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
        ftodo.extend(rules.holding_list[x])
        offenders_of(rules.item_offenders[x])
    return items, fasteners


def retool(rules: Rules, actions, start):
    """The cheapest tools and separation orders for a fixed sequence of unfasten / remove
    actions from ``start`` (E, Fr, mounted tool): a shortest path over the mounted tool
    after each action. Returns (cost, actions) or None when the sequence is not valid."""
    E, Fr, m0 = start
    change = rules.change
    layers = []  # per action: {tool after it: (cost, tool before it, action)}
    costs = {m0: 0.0}
    for act in actions:
        nxt = {}
        if act[0] == "unfasten":
            j = act[1]
            usable = rules.fastener_tools(j, E, Fr)
            if Fr >> j & 1 or not usable or not rules.is_free(E, rules.fparent[j]):
                return None
            for m, c in costs.items():
                for t, (b, sv) in usable.items():
                    v = c + b + sv + (change[t] if t != m else 0.0)
                    if v < nxt.get(t, (INF,))[0]:
                        nxt[t] = (v, m, ("unfasten", j, t))
            Fr |= 1 << j
        else:
            x = act[1]
            if rules.holding[x] & ~Fr:
                return None
            blocked = rules.blocked_tools(x, E, Fr)
            opened, _why = rules.removal(x, E, Fr, blocked)
            if opened is None:
                return None
            options = [{t: b + sv for t, (b, sv) in rules.union_costs(k, x).items()
                        if not blocked >> t & 1} for k in opened]
            for m, c in costs.items():
                for e, (v, order) in best_separations(options, m, change).items():
                    if c + v < nxt.get(e, (INF,))[0]:
                        nxt[e] = (c + v, m, ("remove", x, tuple((opened[i], t) for i, t in order)))
            E |= 1 << x
        if not nxt:
            return None
        layers.append(nxt)
        costs = {t: v[0] for t, v in nxt.items()}
    if not layers:
        return 0.0, []
    end = min(costs, key=lambda t: costs[t])
    total = costs[end]
    out = []
    for layer in reversed(layers):
        _v, before, act = layer[end]
        out.append(act)
        end = before
    out.reverse()
    return total, out


def relevant_pairs(product, target: str, exclude_tools=(), exclude_items=(), offenders=None) -> list:
    """The (item id, tool id) servo pairs planning for ``target`` can use: the product's
    planning pairs (``product.moves.relevant_pairs``) of the items and fasteners that can matter.

    ``offenders`` (SPEC §7, as for ``plan_optimal``) make the offenders of relevant pairs
    relevant too: a caller that computes offenders pair by pair calls this again with what
    it found until no new pair appears."""
    rules = Rules(product, None, exclude_tools, exclude_items, offenders)
    items, fasteners = relevant(rules, rules.target_index(target))
    keep = {rules.items[x] for x in bits(items)} | {rules.fasteners[j] for j in bits(fasteners)}
    return [pair for pair in planning_pairs(product) if pair[0] in keep]


def _merged(best: list, row) -> dict:
    """The chains ending at or before any of the nodes ``row``: {last tools: dearest value}."""
    out = {}
    for v in row:
        for S, value in best[v].items():
            if value > out.get(S, -1.0):
                out[S] = value
    return out


def _either(rows: tuple) -> dict:
    """Chains one of which is done whichever option is taken (``change_bound``): for each
    value v up to the least option's dearest, the union over the options of the tools
    their chains worth at least v may end with."""
    if not rows or any(not row for row in rows):
        return {}
    ceiling = min(max(row.values()) for row in rows)
    out = {}
    for v in sorted({value for row in rows for value in row.values() if value <= ceiling}):
        S = 0
        for row in rows:
            for mask, value in row.items():
                if value >= v:
                    S |= mask
        if v > out.get(S, -1.0):
            out[S] = v
    return out


def _cheapest_tool(costs: dict) -> int:
    """The tool of least base + servo cost in {tool: (base, servo)} (ties: the lowest index)."""
    return min(costs, key=lambda u: (costs[u][0] + costs[u][1], u))


def _steps(action) -> tuple:
    """The plan's actions of a search step: a twin class's unfastens one by one."""
    if action[0] == "unfastens":
        _kind, js, t = action
        return tuple(("unfasten", j, t) for j in js)
    return (action,)


def _changes_paid(action, m: int, change) -> float:
    """The tool changes a step pays from mounted tool m (SPEC §2 rule 3): an unfasten, or
    each separation of a removal, whose tool is not the one mounted before it."""
    if action[0] != "remove":  # an unfasten, or a twin class's unfastens
        t = action[2]
        return change[t] if t != m else 0.0
    paid = 0.0
    for _k, t in action[2]:
        if t != m:
            paid += change[t]
            m = t
    return paid


def _either_on_off(on_v: list, off_v: list, rows: tuple) -> tuple:
    """``_either``'s rule for ``Search.tool_bounds``' two classes (the tool may be on, it
    is off): (on, off, the least option's dearest value or 0 when an option has none),
    -1 for a class no chain ends in."""
    on, ceiling = -1.0, INF
    for row in rows:
        r_on = max((on_v[v] for v in row), default=-1.0)
        r_off = max((off_v[v] for v in row), default=-1.0)
        ceiling = min(ceiling, max(r_on, r_off))
        on = max(on, r_on)
    if not rows or ceiling < 0.0:
        return -1.0, -1.0, 0.0
    return (min(ceiling, on) if on >= 0.0 else -1.0), (ceiling if ceiling > on else -1.0), ceiling


class Search:
    """One A* search for one target from one start state."""

    def __init__(self, rules: Rules, target: int, start, time_limit: float, state=None,
                 max_expansions=None, on_incumbent=None, deadline=None,
                 memory_limit=MEMORY_LIMIT):
        self.rules = r = rules
        self.target = target
        self.start = start
        self.deadline = time.monotonic() + float(time_limit) if deadline is None else deadline
        self.memory_limit = memory_limit
        self.stopped = None  # why the search stopped early: "time", "memory", "max_states", "cancelled"
        self.timing_cut = False  # whether a clock or memory reading cut a phase short
        self.last_report = time.monotonic()
        self.task = state
        self.max_expansions = max_expansions
        self.items, self.fasteners = relevant(r, target)
        self.item_list = [x for x in bits(self.items) if not r.item_excluded[x]]
        self.fastener_list = [j for j in bits(self.fasteners) if r.fcosts[j]]
        self.holds = dict.fromkeys(self.fastener_list, 0)  # fastener -> relevant items it holds
        for x in self.item_list:
            for j in bits(r.holding[x] & self.fasteners):
                if j in self.holds:
                    self.holds[j] |= 1 << x
        self.twins, self.twin_members = self._twin_classes()
        # fasteners whose removal on the way commits a plan to extract an item they hold
        # (``_commit_choices``): not removed at the start, not an offender (SPEC §7)
        self.committing = 0
        for j in self.fastener_list:
            if not (start[1] >> j & 1 or r.offender_fasteners >> j & 1):
                self.committing |= 1 << j
        self.began = time.monotonic()
        self.compiled = False  # the tool-change bounds by boundkernel (same values, faster)
        self.options_memo = {}
        self.removal_memo = {}
        self.enabled_memo = {}
        self.sep_memo = {}
        self._setup_heuristic()
        self.expanded = 0
        self.incumbent = None  # (cost, actions)
        self.on_incumbent = on_incumbent

    def _twin_classes(self) -> tuple:
        """({first member: (mask, members, tool, costs)}, mask of all their members) for the
        classes of two or more relevant fasteners with the same parent, holding the same
        relevant items, with one and the same usable tool, and neither kept from it by
        offenders nor an offender themselves (SPEC §7). A class's members come out
        together: they are enabled together and the first removal that needs one needs
        all, so in any plan each member can move to just before the last one is unfastened
        (same tool, now mounted: no change; the epoch it leaves pays no more), which costs
        no more. One successor unfastens what is left of a class."""
        r = self.rules
        holds = self.holds
        groups = {}
        for j in self.fastener_list:
            if (len(r.fcosts[j]) == 1 and not r.fastener_offenders[j]
                    and not r.offender_fasteners >> j & 1):
                (t, _c), = r.fcosts[j].items()
                groups.setdefault((r.fparent[j], holds[j], t), []).append(j)
        twins, in_twins = {}, 0
        for (_p, _f, t), members in groups.items():
            if len(members) > 1:
                mask = 0
                for j in members:
                    mask |= 1 << j
                costs = tuple(r.fcosts[j][t][0] + r.fcosts[j][t][1] for j in members)
                twins[members[0]] = (mask, tuple(members), t, costs)
                in_twins |= mask
        return twins, in_twins

    def _twin_step(self, twin, rest: int, E: int, Fr: int, m: int):
        """The successor unfastening the members ``rest`` of a twin class."""
        mask, members, t, costs = twin
        if rest == mask:
            js, cost = members, math.fsum(costs)
        else:
            picked = [(j, c) for j, c in zip(members, costs) if rest >> j & 1]
            js, cost = tuple(j for j, _c in picked), math.fsum(c for _j, c in picked)
        act = ("unfasten", js[0], t) if len(js) == 1 else ("unfastens", js, t)
        if self.free_changes:
            return (cost, E, Fr | rest, -1, act)
        return (cost + (self.rules.change[t] if t != m else 0.0), E, Fr | rest, t, act)

    # --- heuristic ------------------------------------------------------------------------
    def _setup_heuristic(self):
        r = self.rules
        self.chain = [*r.anc[self.target], self.target]
        # unrouted closers must leave b's workpiece before any removal of an item holding b
        # but not them: the child of LCA(a, b) on a's line (z) must then be extracted.
        self.must_split = []
        for b in range(len(r.items)):
            rows = []
            if b < r.n_components:
                for a, labels, _k in r.closers[b]:
                    if not labels:
                        rows.append((a, self._split_item(a, b)))
            self.must_split.append(tuple(rows))
        # routed closers, per item y and component b inside it: for each route label of the
        # closers outside y, (closer a, z, whether y is the item whose removal needs it):
        # when an ancestor of y below LCA(a, b) holds b, that ancestor's extraction splits a
        # from b before y comes out.
        self.route_groups = []
        for y in range(len(r.items)):
            rows = []
            for b in r.inside_list[y]:
                groups = {}
                for a, labels, _k in r.closers[b]:
                    if not labels or r.inside[y] >> a & 1:
                        continue
                    own = self._split_item(b, a) == y
                    for label in labels:  # a closer with a list of labels is in each route
                        groups.setdefault(label, []).append((a, self._split_item(a, b), own))
                if groups:
                    rows.append((b, tuple((lab, tuple(v)) for lab, v in groups.items())))
            self.route_groups.append(tuple(rows))
        # unions crossing y's border that no item on y's side can separate (no usable
        # tool): the other side must move, so the child of LCA on its line is extracted.
        self.stuck = []
        for y in range(len(r.items)):
            rows = []
            for k, o in r.touching[y]:
                p, q = r.uend[k]
                mine = q if o == p else p
                side = [z for z in (y, *r.anc[y]) if not (r.inside[z] >> o & 1)]
                if not any(r.union_costs(k, z) for z in side if not r.item_excluded[z]):
                    rows.append((o, self._split_item(o, mine)))
            self.stuck.append(tuple(rows))
        usable = [t for t in range(len(r.tools)) if r.tool_ok[t]]
        if len(usable) > MAX_HEURISTIC_TOOLS:
            columns = [usable]  # one column: every tool, no change costs counted
            charge = False
        else:
            columns = [[usable[i] for i in range(len(usable)) if s >> i & 1]
                       for s in range(1 << len(usable))]
            charge = True
        self.columns = columns
        n_cols = len(columns)
        n_tools = len(r.tools)
        # tool_changes[m][t, S]: the change of tool t when S holds it and it is not m
        self.tool_changes = np.zeros((n_tools + 1, n_tools, n_cols))
        if charge:
            for m in range(-1, n_tools):
                for s_i, col in enumerate(columns):
                    for t in col:
                        if t != m:
                            self.tool_changes[m][t, s_i] = r.change[t]
        self.change_rows = self.tool_changes.sum(axis=1)
        self.zero_row = np.zeros(n_cols)
        self.f_rows = {}
        self.n_fasteners = len(r.fasteners)
        self.fastener_rows = None
        self.removed_last = (None, None)
        self.movers_memo = {}
        self.chain_memo = {}
        self.packed_memo = {}
        self.tool_rows_memo = {}
        self.unfasten_memo = {}
        self.forced_memo = {}
        self.floor_memo = {}
        self.mover_rows = {}
        self.delta_memo = {}
        self.choices_memo = {}
        self.chain_fasteners = {}
        self.hits_memo = {}
        self.choice_span = {}
        self.pair_rows = {}
        self.use_chains = any(c > 0.0 for c in r.change) and len(self.columns) > 1
        # no tool change costs anything: states need not remember the mounted tool
        self.free_changes = all(c == 0.0 for c in r.change)
        self.h_memo = {}
        self.e_memo = {}
        self.vec_memo = {}
        self.required_memo = {}
        self.choice_memo = {}
        self.commit_memo = {}
        self.held_memo = {}
        self.shared_memo = {}
        self.item_option_memo = {}
        self.option_value_memo = {}

    def _split_item(self, a: int, b: int) -> int:
        r = self.rules
        a_line = (a, *r.anc[a])
        b_anc = set(r.anc[b])
        for i, z in enumerate(a_line[1:], 1):
            if z in b_anc:
                return a_line[i - 1]
        return a_line[-1]

    def _row(self, lb: dict):
        return np.array([min((lb[t] for t in col if t in lb), default=INF) for col in self.columns])

    def _fastener_rows(self):
        """Every fastener's ``_fastener_row``, one row per fastener."""
        if self.fastener_rows is None:
            self.fastener_rows = np.array([self._fastener_row(j) for j in range(self.n_fasteners)]).reshape(
                self.n_fasteners, len(self.columns))
        return self.fastener_rows

    def _fastener_row(self, j: int):
        row = self.f_rows.get(j)
        if row is None:
            row = self.f_rows[j] = self._row({t: b + s for t, (b, s) in self.rules.fcosts[j].items()})
        return row

    def _holds_one_end(self, k: int, x: int) -> bool:
        """Whether item x holds exactly one end of union k."""
        r = self.rules
        p, q = r.uend[k]
        return (r.inside[x] >> p & 1) != (r.inside[x] >> q & 1)

    def _can_separate(self, k: int, x: int) -> bool:
        """Whether remove(x) can ever separate union k: x holds exactly one end, and not
        only the closed end of a closure without route (while its closer is in the same
        workpiece, x cannot come out; once it is not, the union is not open)."""
        if not self._holds_one_end(k, x):
            return False
        r = self.rules
        u = r.unions[k]
        return not (r.inside[x] >> r.uend[k][1] & 1 and u.kind == CLOSURE and not u.route_labels())

    def _movers_in(self, k: int, w: int) -> tuple:
        """The items that can still separate union k when both ends are in workpiece w: on
        each end's line, the child of the ends' common ancestor (when it can come out)."""
        key = (k, w)
        got = self.movers_memo.get(key)
        if got is None:
            r = self.rules
            movers = []
            for end in r.uend[k]:
                # only the child of the ends' common ancestor on this end's line can come
                # out first: an item below it waits for its parent to be extracted, and that
                # extraction separates the union
                top = None
                for x in (end, *r.anc[end]):
                    if x == w or not self._holds_one_end(k, x):
                        break
                    top = x
                if (top is not None and self.items >> top & 1 and not r.item_excluded[top]
                        and self._can_separate(k, top)):
                    movers.append(top)
            got = self.movers_memo[key] = tuple(movers)
        return got

    # --- tool changes every completion pays ------------------------------------------------
    def _chain_graph(self, E: int):
        """The operations every completion from E must do, with a tool each must use, in a
        precedence order every completion respects (a DAG, topologically sorted):

        - a fastener node per required fastener (its tool when it has only one);
        - a removal node per landmark item y: the tools of the unions only y can still
          separate (each needs one of its usable tools for y);
        - edges: a holding fastener of y before y's removal; a subassembly's removal before
          its members' removals and before undoing fasteners that are its members; an item
          that must carry a closer (or the far end of a stuck union) away before y;
        - a choice node per route choice of a landmark y (at least one route's closers
          must go before y), before y's removal: its options are the removal nodes of each
          option's items, *conditional* nodes (done only when that option is taken), each
          after its holding fasteners (conditional fastener nodes when not required) and
          its parent's removal (conditional when the parent is not a landmark);
        - a union node per union open in E that crosses a removal node's item y and that
          several items could separate: it is separated (one of their tools) after what
          comes before the removal of every one of them (``_removal_preds``) and before
          y's successors; with several such unions, a group node for them (after what
          comes before all of them).

        Returns (nodes, preds, options): nodes[i] = (kind, index, some, hits, required,
        cheapest) with kind "f", "x", "c" (choice), "u" (union), "g" (group) or "j" (join),
        ``some`` the mask of the tools it may use (0: none known), ``hits`` None when it
        uses one of them, else the least sets of tools it must mount with their change
        costs (``_hits``), ``required`` whether every completion does it, ``cheapest`` the
        least change cost of ``some``'s tools; preds[i] = node indices that come before i;
        options[i] = per option of a choice node, the node indices of its items.
        None when the precedences form a cycle (then no bound is taken from them)."""
        got = self.chain_memo.get(E, False)
        if got is not False:
            return got
        r = self.rules
        fmask, _umask, L, _extra, _uvec = self.required(E)
        choices = self.choices_memo.get(E, ())
        node_of = {}
        nodes = []
        for j in bits(fmask):
            node_of[("f", j)] = len(nodes)
            nodes.append(("f", j, _mask(r.fcosts[j]), None, True))
        for y in bits(L):
            node_of[("x", y)] = len(nodes)
            nodes.append(("x", y, *self._removal_tools(E, y), True))
        preds = [[] for _ in nodes]
        for y in bits(L):
            preds[node_of[("x", y)]].extend(self._removal_preds(E, y, node_of))
        for j in bits(fmask):
            p = r.fparent[j]
            if p != ROOT and ("x", p) in node_of:
                preds[node_of[("f", j)]].append(node_of[("x", p)])
        options = {}

        choice_rows = []
        for y, choice in choices:
            rows = [[self._conditional_removal(E, z, nodes, preds, node_of) for z in dict.fromkeys(option)]
                    for option in choice]
            i = len(nodes)
            nodes.append(("c", y, 0, None, True))
            preds.append([])
            choice_rows.append((i, rows))
            preds[node_of[("x", y)]].append(i)
        # union nodes: a union k crossing a removal node's item y, open in E, that several
        # items could separate is separated (with one of their tools) by the time y comes
        # out, after what comes before the removal of every one of them: before y's successors
        union_of = {}
        later = {}  # removal node -> the union nodes that come no later than it
        for (kind, y), i in list(node_of.items()):
            if kind != "x":
                continue
            w = r.workpiece_above(E, y)
            for k, o in r.touching[y]:
                if r.workpiece(E, o) != w:
                    continue
                movers = self._movers_in(k, w)
                if len(movers) < 2:
                    continue  # y alone: in y's own tools
                u = union_of.get(k)
                if u is None:
                    some, common = 0, None
                    for x in movers:
                        some |= _mask(r.union_costs(k, x))
                        before = set(self._removal_preds(E, x, node_of))
                        common = before if common is None else common & before
                    if not some:
                        continue
                    u = union_of[k] = len(nodes)
                    nodes.append(("u", k, some, None, nodes[i][4]))
                    preds.append(sorted(common))
                elif nodes[i][4] and not nodes[u][4]:
                    nodes[u] = nodes[u][:4] + (True,)
                later.setdefault(i, []).append(u)
        # a group node per removal node with several union nodes: they all come after the
        # nodes common to their own, and each uses one of its tools
        for i, us in list(later.items()):
            if len(us) < 2:
                continue
            hits = self._hits([nodes[u][2] for u in us])
            if hits is None:
                continue
            common = set(preds[us[0]])
            for u in us[1:]:
                common &= set(preds[u])
            some = 0
            for u in us:
                some |= nodes[u][2]
            g = len(nodes)
            nodes.append(("g", nodes[i][1], some, hits, nodes[i][4]))
            preds.append(sorted(common))
            us.append(g)
        if later:
            # a join node per such removal node: after it and its union (and group) nodes;
            # what followed the removal node follows the join
            join = {}
            for i, us in later.items():
                j = join[i] = len(nodes)
                nodes.append(("j", nodes[i][1], 0, None, False))
                preds.append([i, *us])
            for v in range(len(nodes)):
                if nodes[v][0] not in ("u", "g", "j"):
                    preds[v] = [join.get(p, p) for p in preds[v]]
            for _i, rows in choice_rows:
                for row in rows:
                    row[:] = [join.get(p, p) for p in row]
        for i, rows in choice_rows:
            rows = tuple(tuple(dict.fromkeys(row)) for row in rows)
            options[i] = rows
            preds[i] = sorted({v for row in rows for v in row})
        # topological order (depth first); a cycle means no bound from here
        order, state = [], [0] * len(nodes)
        for start in range(len(nodes)):
            if state[start]:
                continue
            stack = [(start, 0)]
            while stack:
                v, i = stack.pop()
                if i == 0:
                    if state[v] == 2:
                        continue
                    state[v] = 1
                if i < len(preds[v]):
                    stack.append((v, i + 1))
                    u = preds[v][i]
                    if state[u] == 1:
                        self.chain_memo[E] = None
                        return None
                    if state[u] == 0:
                        stack.append((u, 0))
                else:
                    state[v] = 2
                    order.append(v)
        pos = {v: i for i, v in enumerate(order)}
        change = r.change
        got = (tuple(nodes[v] + (min((change[t] for t in bits(nodes[v][2])), default=0.0),) for v in order),
               tuple(tuple(pos[u] for u in preds[v]) for v in order),
               {pos[v]: tuple(tuple(pos[u] for u in row) for row in rows) for v, rows in options.items()})
        self.chain_memo[E] = got
        return got

    def _removal_preds(self, E: int, y: int, node_of: dict) -> list:
        """The nodes of ``node_of`` that come before any removal of y from E: y's holding
        fasteners, its parent's removal (a member comes out of an extracted parent), and
        the items that must carry a closer of a component inside y (or the far end of a
        union stuck on y's side) away first."""
        r = self.rules
        out = [node_of[("f", j)] for j in bits(r.holding[y]) if ("f", j) in node_of]
        p = r.parent[y]
        if p != ROOT and ("x", p) in node_of:
            out.append(node_of[("x", p)])
        w = r.workpiece_above(E, y)
        ins = r.inside[y]
        for b in r.inside_list[y]:
            for a, z in self.must_split[b]:
                if not (ins >> a & 1) and r.workpiece(E, a) == w and ("x", z) in node_of:
                    out.append(node_of[("x", z)])
        for o, z in self.stuck[y]:
            if r.workpiece(E, o) == w and ("x", z) in node_of:
                out.append(node_of[("x", z)])
        return out

    def _conditional_removal(self, E: int, z: int, nodes: list, preds: list, node_of: dict) -> int:
        """The node of z's removal in ``_chain_graph``'s lists: a landmark's, or a new
        conditional one with its parent's removal and its holding fasteners before it.
        (Methods, not closures: two closures calling each other form a reference cycle
        that keeps every graph's lists alive while the search holds the GC off.)"""
        if ("x", z) in node_of:
            return node_of[("x", z)]
        r = self.rules
        i = node_of[("x", z)] = len(nodes)
        nodes.append(("x", z, *self._removal_tools(E, z), False))
        preds.append([])
        before = []
        p = r.parent[z]
        if p != ROOT and not E >> p & 1:
            before.append(self._conditional_removal(E, p, nodes, preds, node_of))
        for j in bits(r.holding[z]):
            before.append(self._conditional_fastener(E, j, nodes, preds, node_of))
        preds[i].extend(before)
        return i

    def _conditional_fastener(self, E: int, j: int, nodes: list, preds: list, node_of: dict) -> int:
        """The node of unfastening j (``_conditional_removal``'s fasteners)."""
        if ("f", j) in node_of:
            return node_of[("f", j)]
        r = self.rules
        i = node_of[("f", j)] = len(nodes)
        nodes.append(("f", j, _mask(r.fcosts[j]), None, False))
        preds.append([])
        p = r.fparent[j]
        if p != ROOT and not E >> p & 1:
            preds[i].append(self._conditional_removal(E, p, nodes, preds, node_of))
        return i

    def _chain_fasteners(self, E: int) -> int:
        """The mask of the conditional fastener nodes of ``_chain_graph(E)``: whether they
        are removed changes ``change_bound`` (the required ones are in the heuristic's key)."""
        got = self.chain_fasteners.get(E)
        if got is None:
            graph = self._chain_graph(E)
            got = 0
            if graph is not None:
                for kind, index, _some, _hits, required, _cheapest in graph[0]:
                    if kind == "f" and not required:
                        got |= 1 << index
            self.chain_fasteners[E] = got
        return got

    def _removal_tools(self, E: int, y: int) -> tuple:
        """(some, hits) of y's removal from E: the tools of the unions only y can still
        separate, and the ways of using one tool of each (``_hits``; None: one of
        ``some`` is all that is known)."""
        r = self.rules
        w = r.workpiece_above(E, y)
        some = 0
        sets = []
        for k, o in r.touching[y]:
            if r.workpiece(E, o) != w:
                continue
            if self._movers_in(k, w) == (y,):
                usable = _mask(r.union_costs(k, y))
                some |= usable
                sets.append(usable)
        return some, self._hits(sets)

    def _hits(self, sets):
        """The least tool sets H meeting every mask of ``sets`` (operations that must each use
        one of their tools), as ((H, Σ change costs of H), ...); None when one tool of their
        union would do (a single operation's knowledge)."""
        sets = [m for m in set(sets) if m]
        sets = tuple(sorted(m for m in sets if not any(o != m and o & m == o for o in sets)))
        if len(sets) < 2:
            return None
        got = self.hits_memo.get(sets)
        if got is None:
            union = 0
            for m in sets:
                union |= m
            tools = bits(union)
            change = self.rules.change
            found = []
            for pick in range(1, 1 << len(tools)):
                H = 0
                for i, t in enumerate(tools):
                    if pick >> i & 1:
                        H |= 1 << t
                # a subset of H has a smaller pick, so it came first: what is kept is minimal
                if all(H & m for m in sets) and not any(G & H == G for G, _c in found):
                    found.append((H, math.fsum(change[t] for t in bits(H))))
            got = self.hits_memo[sets] = tuple(found)
        return got

    def change_bound(self, E: int, Fr: int, m: int) -> float:
        """A lower bound of the tool-change cost every completion from (E, Fr, m) pays,
        from the dearest chain of operations in precedence order (``_chain_graph``).
        Along a chain, the DP keeps the set of tools the last operation may have used
        (the mounted tool at the start): an operation that must use one of its tools pays
        the cheapest of their change costs unless the set meets them; a removal or a group
        that must use several tools mounts each tool of one of its least sets (``hits``),
        less the dearest one that may be on already. Interleaving other operations cannot
        remove those changes, so every chain's count is a lower bound and so is the
        largest. A conditional node's
        chains count only through a choice: for each value v, the tools the last operation
        may be are the union, over the options, of those of each option's chains worth at
        least v: whichever option is taken, such a chain is done."""
        graph = self._chain_graph(E)
        if graph is None:
            return 0.0
        if self.compiled:
            return boundkernel.change_bound(self._packed(E), self._removed(E, Fr), m)
        nodes, preds, options = graph
        change = self.rules.change
        start = 0 if m < 0 else 1 << m
        best = []  # per node: {mask of the tools the last one may be: the dearest chain's bound}
        top = 0.0
        for i, (kind, index, some, hits, required, cheapest) in enumerate(nodes):
            if kind == "c":
                out = _either(tuple(_merged(best, row) for row in options[i]))
                for v in out.values():
                    top = max(top, v)
                best.append(out)
                continue
            into = {start: 0.0}
            for p in preds[i]:
                for S, v in best[p].items():
                    if v > into.get(S, -1.0):
                        into[S] = v
            if not some or (kind == "f" and Fr >> index & 1):
                best.append(into)
                continue
            out = dict(into)  # chains that skip this node
            for S, v in into.items():
                if hits is None:
                    # one of the node's tools: a change unless the last tool may be one
                    c = 0.0 if S & some else cheapest
                else:
                    # the tools of one way H are each mounted here; one may be on already
                    c = min(cost - max((change[t] for t in bits(H & S)), default=0.0) for H, cost in hits)
                if v + c > out.get(some, -1.0):
                    out[some] = v + c
                    if required and v + c > top:
                        top = v + c
            best.append(out)
        return top

    def _packed(self, E: int) -> tuple:
        """``_chain_graph(E)`` (not None) and its deltas packed for boundkernel."""
        got = self.packed_memo.get(E)
        if got is None:
            got = self.packed_memo[E] = boundkernel.pack(self._chain_graph(E), self._node_deltas(E),
                                                        len(self.rules.tools), self.rules.change)
        return got

    def _removed(self, E: int, Fr: int):
        """``boundkernel.removed_nodes`` of ``_packed(E)`` in Fr, kept for the one state
        both compiled DPs are asked about in turn."""
        key = (E, Fr)
        if self.removed_last[0] != key:
            self.removed_last = (key, boundkernel.removed_nodes(self._packed(E), Fr))
        return self.removed_last[1]

    def _node_deltas(self, E: int) -> tuple:
        """Per node of ``_chain_graph(E)``, per tool t: what the operations it must do cost
        beyond their cheapest (the operation bound's count) when t is not used for them:
        inf when some operation has no other tool, Σ over the operations whose one cheapest
        tool is t of (their next cheapest − cheapest) for a required fastener or removal
        node, else 0 (a node whose cost the operation bound may count otherwise)."""
        got = self.delta_memo.get(E)
        if got is not None:
            return got
        r = self.rules
        n_tools = len(r.tools)
        nodes = self._chain_graph(E)[0]
        out = []
        for kind, index, some, hits, required, _cheapest in nodes:
            d = [0.0] * n_tools
            if required and kind == "f":
                rows = [{t: b + s for t, (b, s) in r.fcosts[index].items()}]
            elif required and kind == "x":
                w = r.workpiece_above(E, index)
                rows = [{t: b + s for t, (b, s) in r.union_costs(k, index).items()}
                        for k, o in r.touching[index]
                        if r.workpiece(E, o) == w and self._movers_in(k, w) == (index,)]
            else:
                rows = []
            for row in rows:
                if not row:
                    continue
                order = sorted(row.values())
                for t, c in row.items():
                    if len(row) == 1:
                        d[t] = INF
                    elif c == order[0] and order[1] > c:
                        d[t] += order[1] - c
            out.append(tuple(d))
        got = self.delta_memo[E] = tuple(out)
        return got

    def tool_bounds(self, E: int, Fr: int, m: int) -> tuple:
        """Per tool t, two lower bounds from (E, Fr, m), by ``change_bound``'s DP with
        every other tool's change made free (the dearest chain for t alone):

        - ``mounts[t]``: of what mounting t costs every completion. A plan pays
          Σ_t change(t) × (times t is mounted), so these add up over the tools (each tool
          may take its own chain), where ``change_bound`` takes one chain for all.
        - ``extra[t]``: of that plus what the operations whose one cheapest tool is t cost
          beyond their cheapest when done without t (``_node_deltas``): a node whose
          operations avoid t pays those instead of mounting t. Added to the operations at
          their cheapest (each counted once there), they add up too: each operation has
          one cheapest tool.

        Per tool the DP needs only whether the last operation may have used t: a node
        that must mount t (its only tool, or in each of its least tool sets) pays
        change(t) unless t may be on (or, for ``extra``, the lesser of that and its
        delta); a node with t among its tools may leave t on; one without t takes it
        off. Route choices are ``_either``'s rule on those two classes."""
        graph = self._chain_graph(E)
        n_tools = len(self.rules.tools)
        if graph is None:
            return [0.0] * n_tools, [0.0] * n_tools
        if self.compiled:
            return boundkernel.tool_bounds(self._packed(E), self._removed(E, Fr), m)
        _nodes, preds, options = graph
        mounts, extra = [], []
        for t, cost in enumerate(self.rules.change):
            if cost <= 0.0:
                mounts.append(0.0)
                extra.append(0.0)
                continue
            rows = self._tool_rows(E, t)
            if rows is None:  # no node pays anything for t: both bounds are 0
                mounts.append(0.0)
                extra.append(0.0)
                continue
            plain, with_ops = self._tool_chain(rows, preds, options, Fr, m == t)
            mounts.append(plain)
            extra.append(with_ops)
        return mounts, extra

    def _tool_rows(self, E: int, t: int) -> tuple:
        """Per node of ``_chain_graph(E)``, what ``_tool_chain`` needs for tool t: (kind:
        0 no tool, 1 may use t, 2 cannot use t, 3 route choice; the fastener's bit, 0 for
        other nodes; what it pays to mount t when t is off, for the mounts and for the
        extra bound; whether every completion does it); None when no node pays anything."""
        key = (E, t)
        got = self.tool_rows_memo.get(key)
        if got is None:
            nodes = self._chain_graph(E)[0]
            deltas = self._node_deltas(E)
            cost = self.rules.change[t]
            bit = 1 << t
            rows = []
            for i, (kind, index, some, hits, required, _cheapest) in enumerate(nodes):
                fbit = 1 << index if kind == "f" else 0
                if kind == "c":
                    rows.append((3, 0, 0.0, 0.0, required))
                elif not some:
                    rows.append((0, fbit, 0.0, 0.0, required))
                elif some & bit:
                    pay = cost if boundkernel.need_mask(some, hits) & bit else 0.0
                    rows.append((1, fbit, pay, min(cost, max(pay, deltas[i][t])), required))
                else:
                    rows.append((2, fbit, 0.0, 0.0, required))
            paying = any(row[2] > 0.0 or row[3] > 0.0 for row in rows)
            got = self.tool_rows_memo[key] = tuple(rows) if paying else None
        return got

    @staticmethod
    def _tool_chain(rows, preds, options, Fr: int, mounted: bool) -> tuple:
        """``tool_bounds``' DP for one tool (``_tool_rows``), for the mounts and for the
        extra bound at once: (mounts, extra)."""
        # per node and bound: the dearest chain ending with t possibly on, ... with t off
        # (-1: none)
        on0, off0 = (0.0, -1.0) if mounted else (-1.0, 0.0)
        on_v, off_v, on2_v, off2_v = [], [], [], []
        top = top2 = 0.0
        for i, (kind, fbit, pay, pay2, required) in enumerate(rows):
            if kind == 3:
                on, off, ceiling = _either_on_off(on_v, off_v, options[i])
                on2, off2, ceiling2 = _either_on_off(on2_v, off2_v, options[i])
                top = max(top, ceiling)
                top2 = max(top2, ceiling2)
            else:
                on = on2 = on0
                off = off2 = off0
                for p in preds[i]:
                    if on_v[p] > on:
                        on = on_v[p]
                    if off_v[p] > off:
                        off = off_v[p]
                    if on2_v[p] > on2:
                        on2 = on2_v[p]
                    if off2_v[p] > off2:
                        off2 = off2_v[p]
                if kind and not Fr & fbit:
                    if kind == 1:
                        v = max(on, off + pay if off >= 0.0 else off)
                        if v > on:
                            on = v
                        v2 = max(on2, off2 + pay2 if off2 >= 0.0 else off2)
                        if v2 > on2:
                            on2 = v2
                    else:
                        v = max(on, off)
                        if v > off:
                            off = v
                        v2 = max(on2, off2)
                        if v2 > off2:
                            off2 = v2
                    if required:
                        if v > top:
                            top = v
                        if v2 > top2:
                            top2 = v2
            on_v.append(on)
            off_v.append(off)
            on2_v.append(on2)
            off2_v.append(off2)
        return top, top2

    def landmarks(self, E: int):
        """(L, choices): L = the items every completion from E must still extract — the
        target's chain, ancestors of such items, items that must carry a closer (or the far
        end of a union no item on this side can separate) away before one of them comes
        out; choices = (y, [[items of one route], ...]) where at least one route's items
        must be extracted before y comes out."""
        r = self.rules
        L = 0
        choices = []
        todo = list(self.chain)
        while todo:
            y = todo.pop()
            if L >> y & 1 or E >> y & 1:
                continue
            L |= 1 << y
            todo.extend(r.anc[y])
            w = r.workpiece_above(E, y)
            ins = r.inside[y]
            for b in r.inside_list[y]:
                for a, z in self.must_split[b]:
                    if not (ins >> a & 1) and r.workpiece(E, a) == w:
                        todo.append(z)
            for o, z in self.stuck[y]:
                if r.workpiece(E, o) == w:
                    todo.append(z)
            for _b, groups in self.route_groups[y]:
                options = []
                for _label, closers in groups:
                    option = [z for a, z, own in closers if own and r.workpiece(E, a) == w]
                    if not option:
                        break  # this route is (or will be) clear
                    options.append(option)
                else:
                    if len(options) == 1:
                        todo.extend(options[0])
                    else:
                        choices.append((y, options))
        return L, choices

    def _ops_of(self, E: int, items) -> tuple:
        """(fasteners, unions) masks of the operations extracting ``items`` needs from E."""
        r = self.rules
        fmask = umask = 0
        for y in items:
            fmask |= r.holding[y]
            for k, _o in r.touching[y]:
                if umask >> k & 1:
                    continue
                p, q = r.uend[k]
                if r.workpiece(E, p) == r.workpiece(E, q):
                    umask |= 1 << k
        return fmask, umask

    def required(self, E: int):
        """(fasteners, unions, L, choices): masks of the operations every completion from E
        must still do (fasteners before removing Fr), the landmark items, and for each
        route choice the operations of each option beyond those (None: impossible)."""
        got = self.required_memo.get(E)
        if got is None:
            L, choices = self.landmarks(E)
            self.choices_memo[E] = choices
            fmask, umask = self._ops_of(E, bits(L))
            extra = []
            for _y, options in choices:
                choice = self._priced_choice(E, L, fmask, umask, options)
                if choice is not None:
                    extra.append(choice)
            span = span_u = 0  # the operations the route choices look at
            for _priced, span_f, su in extra:
                span |= span_f
                span_u |= su
            uvec, self.shared_memo[E] = self._unions_vector(E, umask, L, span_u)
            self.choice_span[E] = span
            got = self.required_memo[E] = (fmask, umask, L, tuple(extra), uvec)
        return got

    def _priced_choice(self, E: int, L: int, fmask: int, umask: int, options):
        """A choice of which at least one option's items must still be extracted, priced
        for ``_choice_cost``: (per option, (its unions' cheapest costs, ((bit, cheapest
        cost) of its fasteners, ...)), the fasteners and the unions of all options), the
        operations of L (fmask, umask) left out; None when no option is possible."""
        r = self.rules
        rows = []
        for option in options:
            items = [z for z in dict.fromkeys(option) if not (L >> z & 1)]
            if any(r.item_excluded[z] for z in items):
                continue
            of, ou = self._ops_of(E, items)
            rows.append((of & ~fmask, ou & ~umask))
        if not rows:
            return None
        span_f = span_u = 0
        for of, ou in rows:
            span_f |= of
            span_u |= ou
        # per option: the unions' cheapest costs (fixed) and its fasteners with their
        # cheapest costs (those already removed drop out per state)
        priced = tuple(
            (math.fsum(float(self._union_row_in(k, r.workpiece(E, r.uend[k][0]))[-1]) for k in bits(ou)),
             tuple((1 << j, self._cheapest_fastener(j)) for j in bits(of)))
            for of, ou in rows
        )
        return priced, span_f, span_u

    def _commit_choices(self, E: int, pending: int) -> tuple:
        """(choices, the fasteners they look at) for the fasteners ``pending``: removed on
        the way, holding no item extracted or in L. A plan that removes a fastener and
        then extracts no item it holds costs no less without that step (the fastener only
        keeps the items it holds in: the relevance argument), so the search may assume
        every such fastener commits the plan to extracting one of its items: a choice
        whose options are those items (``_priced_choice``)."""
        key = (E, pending)
        got = self.commit_memo.get(key)
        if got is None:
            choices, span = [], 0
            seen = set()
            for j in bits(pending):
                held = self.holds[j]
                if held in seen:
                    continue
                seen.add(held)
                hkey = (E, held)
                if hkey not in self.held_memo:
                    self.held_memo[hkey] = self._held_choice(E, held)
                choice = self.held_memo[hkey]
                if choice is not None:
                    choices.append(choice)
                    span |= choice[1]
            got = self.commit_memo[key] = (tuple(choices), span)
        return got

    def _held_choice(self, E: int, held: int):
        """``_priced_choice`` of extracting one of the items ``held`` (none in L), with each
        item's option priced once per extraction set. The unions the union bound may share
        out (``_unions_vector``) are left out: counted once."""
        rows = []
        span_f = span_u = 0
        for y in bits(held):
            key = (E, y)
            row = self.item_option_memo.get(key)
            if row is None:
                fmask, umask, L, _extra, _uvec = self.required(E)
                umask |= self.shared_memo[E]
                choice = self._priced_choice(E, L, fmask, umask, [[y]])
                row = self.item_option_memo[key] = choice if choice is not None else ()
            if row:
                rows.append(row[0][0])
                span_f |= row[1]
                span_u |= row[2]
        if not rows:
            return None
        return tuple(rows), span_f, span_u

    def _pair_row(self, k: int, x: int):
        key = (k, x)
        row = self.pair_rows.get(key)
        if row is None:
            row = self.pair_rows[key] = self._row(
                {t: b + s for t, (b, s) in self.rules.union_costs(k, x).items()})
        return row

    def _unions_vector(self, E: int, umask: int, L: int, span_u: int) -> tuple:
        """(per tool column, a lower bound of separating the unions in ``umask``; the
        unions it shares out, below).

        Each union is separated by one of the items that can still do it. An item x
        outside the landmarks L is extracted only for that, and then every union crossing
        its border that still joins its workpiece (and is not counted otherwise: not in
        ``umask``, not in a route choice's ``span_u``) must be separated too, at its
        cheapest. That extra cost S(x) is shared: each such union's cost is divided among
        the outside items needing it, and S(x) among the unions x could separate. So
        Σ_k min_x [cost(k, x) + S(x)/n_x (x outside L)] never counts an operation twice."""
        r = self.rules
        movers = []
        uses = {}
        for k in bits(umask):
            ms = self._movers_in(k, r.workpiece(E, r.uend[k][0]))
            movers.append((k, ms))
            for x in ms:
                if not L >> x & 1:
                    uses[x] = uses.get(x, 0) + 1
        need = {}
        count = {}
        for x in uses:
            w = r.workpiece_above(E, x)
            ks = [k2 for k2, o in r.touching[x]
                  if not (umask >> k2 & 1) and not (span_u >> k2 & 1) and r.workpiece(E, o) == w]
            need[x] = (w, ks)
            for k2 in ks:
                count[k2] = count.get(k2, 0) + 1
        share = {}
        shared = 0
        for x, (w, ks) in need.items():
            for k2 in ks:
                shared |= 1 << k2
            extra = self.zero_row.copy()
            for k2 in ks:
                extra += self._union_row_in(k2, w) / count[k2]
            share[x] = extra / uses[x]
        uvec = self.zero_row.copy()
        for k, ms in movers:
            best = None
            for x in ms:
                row = self._pair_row(k, x)
                if x in share:
                    row = row + share[x]
                best = row if best is None else np.minimum(best, row)
            uvec += best if best is not None else INF
        return uvec, shared

    def _cheapest_fastener(self, j: int) -> float:
        return float(self._fastener_row(j)[-1])

    def _choice_cost(self, extra, Fr: int) -> float:
        """A lower bound of the route choices' extra operations: each choice costs at least
        its cheapest option; choices are added while their operations do not overlap."""
        if not extra:
            return 0.0
        values = []
        memo = self.option_value_memo
        for priced, span_f, span_u in extra:
            # a choice's value depends on which of its fasteners are out; the memos that
            # hold its priced options keep them alive for the search, so id() names them
            key = (id(priced), Fr & span_f)
            best = memo.get(key)
            if best is None:
                best = INF
                for ucost, fasteners in priced:
                    v = ucost
                    for bit, c in fasteners:
                        if not Fr & bit:
                            v += c
                    if v < best:
                        best = v
                memo[key] = best
            values.append((best, span_f & ~Fr, span_u))
        values.sort(key=lambda x: -x[0])
        used_f = used_u = 0
        total = 0.0
        for v, sf, su in values:
            if v <= 0.0 or sf & used_f or su & used_u:
                continue
            total += v
            used_f |= sf
            used_u |= su
        return total

    def heuristic(self, E: int, Fr: int, m: int, commits: bool = True) -> float:
        return self.heuristic_parts(E, Fr, m, commits)[0]

    def heuristic_parts(self, E: int, Fr: int, m: int, commits: bool = True) -> tuple:
        """(h, c): the heuristic, and c a lower bound of the tool changes alone that every
        completion from (E, Fr, m) still pays (the least over the tool columns).
        ``commits``: with the choices of the fasteners removed on the way
        (``_commit_choices``; the greedy dives go without them, they are dear to
        compute for the many states a dive looks at once)."""
        rec = self.e_memo.get(E)
        if rec is None:
            fmask, _umask, L, extra, uvec = self.required(E)
            # what the bounds look at besides E: the required fasteners, the route options'
            # (their memo key) and the conditional fasteners of the chains'
            chains = self._chain_fasteners(E) if self.use_chains else 0
            # the fasteners whose removal commits to an item they hold, in E
            open_commits = 0
            for j in bits(self.committing):
                if not self.holds[j] & (E | L):
                    open_commits |= 1 << j
            rec = self.e_memo[E] = (fmask, extra, uvec, self.choice_span[E], chains, open_commits)
        fmask, extra, uvec, span, chains, open_commits = rec
        key = (fmask & ~Fr, E, m, Fr & chains)
        hc = self.h_memo.get(key)
        if hc is None:
            hc = self.h_memo[key] = self._base_heuristic(fmask & ~Fr, E, uvec, m, Fr)
        pending = Fr & open_commits if commits else 0
        if pending:
            commits, cspan = self._commit_choices(E, pending)
            ckey = (E, Fr & (span | cspan), pending)
            c = self.choice_memo.get(ckey)
            if c is None:
                c = self.choice_memo[ckey] = self._choice_cost(extra + commits, Fr)
            return hc[0] + c, hc[1]
        if extra:
            ckey = (E, Fr & span)
            c = self.choice_memo.get(ckey)
            if c is None:
                c = self.choice_memo[ckey] = self._choice_cost(extra, Fr)
            return hc[0] + c, hc[1]
        return hc

    def _base_heuristic(self, fmask: int, E: int, uvec, m: int, Fr: int = 0) -> tuple:
        """(the bound of the operations ``fmask`` and ``uvec`` and of the changes, the bound
        of the changes alone), each minimised over the tool columns (``_rows``);
        ``heuristic`` keeps them by what they look at."""
        ops, changes, floor = self._rows(fmask, E, uvec, m, Fr)
        total = ops + changes if floor is None else np.maximum(ops + changes, floor)
        return float(np.min(total)), float(np.min(changes))

    def _rows(self, fmask: int, E: int, uvec, m: int, Fr: int) -> tuple:
        """Per tool column S, for a completion using the tools S: (ops, changes, floor).
        ``ops`` bounds its operations (the fasteners ``fmask`` and the unions ``uvec``);
        ``changes`` its changes: per tool in S other than the mounted one m its change or,
        with change costs, the larger of that and its mounts (``tool_bounds``), summed;
        at least the dearest chain's (``change_bound``). ``floor`` (with change costs,
        else None) bounds its whole cost another way: the operations at their cheapest
        with any tool plus, per tool, the larger of its change in S and its ``extra``."""
        vec = self.vec_memo.get(fmask)
        if vec is None:
            # the fasteners' rows added in index order (cumsum: the order of the additions
            # is fixed, so the floats are those of a loop over the rows)
            rows = self._fastener_rows()[boundkernel.bit_array(fmask, self.n_fasteners)]
            vec = np.cumsum(rows, axis=0)[-1] if len(rows) else self.zero_row.copy()
            self.vec_memo[fmask] = vec
        ops = vec + uvec
        changes = self.change_rows[m]
        if self.use_chains:
            # per tool, the larger of its bound and its change in S (when S holds it)
            mounts, extra = self.tool_bounds(E, Fr, m)
            rows = self.tool_changes[m]
            changes = np.maximum(np.maximum(np.array(mounts)[:, None], rows).sum(axis=0),
                                 self.change_bound(E, Fr, m))
            # the operations at their cheapest with any tool (the last column: every tool)
            # plus, per tool, its mounts or its operations' extra cost without it
            floor = ops[-1] + np.maximum(np.array(extra)[:, None], rows).sum(axis=0)
            return ops, changes, floor
        return ops, changes, None

    # --- transitions ------------------------------------------------------------------------
    def _removal_options(self, x: int, E: int, blocked: int = 0):
        """Separations of remove(x) in E as cost options, or None when not enabled
        (fasteners not considered). ``blocked``: tools an offender keeps from moving x."""
        key = (x, E & self.rules.dep[x], blocked)
        got = self.removal_memo.get(key, False)
        if got is False:
            r = self.rules
            opened, _why = r.removal(x, E, -1, blocked)
            if opened is None:
                got = None
            else:
                got = (opened, tuple(
                    {t: b + s for t, (b, s) in r.union_costs(k, x).items() if not blocked >> t & 1}
                    for k in opened
                ))
            self.removal_memo[key] = got
        return got

    def forced(self, E: int, Fr: int, m: int):
        """A step some optimal completion from (E, Fr, m) starts with, or None.

        - A fastener every completion must remove, enabled, whose cheapest tool is the
          mounted one (or any tool, when no tool change costs anything): doing it now
          costs no change and nothing later costs more.
        - An item every completion must extract, enabled, with no union left to separate:
          it costs nothing, mounts nothing and splits no workpiece that a union or closure
          still joins.
        - An item every completion must extract, enabled, that can separate each of its
          open unions at the least cost any item ever can (``_union_floor``), with the
          mounted tool (any tool, when no change costs anything).
        """
        key = (E, m)
        table = self.forced_memo.get(key)
        if table is None:
            table = self.forced_memo[key] = self._forced_table(E, m)
        fastener_rows, removal_rows = table
        r = self.rules
        after = -1 if self.free_changes else m  # the tool a step leaves (free: none kept)
        for bit, j, t, cost, offended in fastener_rows:
            if Fr & bit or (offended and r.fastener_blocked(j, E, Fr) >> t & 1):
                continue
            return (cost, E, Fr | bit, after, ("unfasten", j, t))
        for holding, y, cost, order in removal_rows:
            if not holding & ~Fr:
                return (cost, E | (1 << y), Fr, m if not order else after, ("remove", y, order))
        return None

    def _forced_table(self, E: int, m: int) -> tuple:
        """``forced``'s candidates in E with m mounted, in the order it tries them (what
        depends on Fr is left for each call): (bit, fastener, tool, cost, has offenders)
        for the required fasteners enabled in E with their cheapest tool (the mounted one,
        with change costs), then (holding fasteners, item, cost, separations) for the
        landmarks whose removal goes at once when their holding fasteners are out."""
        r = self.rules
        fmask, _umask, L, _extra, _uvec = self.required(E)
        fastener_rows = []
        if self.free_changes or m >= 0:
            for j in bits(fmask):
                costs = r.fcosts[j]
                if not costs or not r.is_free(E, r.fparent[j]):
                    continue
                if self.free_changes:
                    # no change costs at all: the mounted tool never matters, so a required
                    # fastener enabled with its cheapest tool goes first (monotone: it
                    # disables nothing)
                    t = _cheapest_tool(costs)
                else:
                    t = m
                    if m not in costs or not all(costs[m][0] + costs[m][1] <= b2 + s2 for b2, s2 in costs.values()):
                        continue
                b, s = costs[t]
                fastener_rows.append((1 << j, j, t, b + s, bool(r.fastener_offenders[j])))
        removal_rows = []
        for y in bits(L):
            if r.item_excluded[y]:
                continue
            got = self._removal_options(y, E)
            if got is None:
                continue
            opened, options = got
            if not opened:
                removal_rows.append((r.holding[y], y, 0.0, ()))
                continue
            if r.item_offenders[y]:
                continue
            if not self.free_changes and m < 0:
                continue
            w = r.workpiece_above(E, y)
            floor = self._union_floor
            if self.free_changes:
                if not all(opt and min(opt.values()) <= floor(k, w) for k, opt in zip(opened, options)):
                    continue
                order = tuple((k, min(opt, key=lambda t: (opt[t], t))) for k, opt in zip(opened, options))
            else:
                if not all(m in opt and opt[m] <= floor(k, w) for k, opt in zip(opened, options)):
                    continue
                order = tuple((k, m) for k in opened)
            cost = math.fsum(opt[t] for (_k, t), opt in zip(order, options))
            removal_rows.append((r.holding[y], y, cost, order))
        return tuple(fastener_rows), tuple(removal_rows)

    def _union_floor(self, k: int, w: int) -> float:
        """The least any item can ever pay for separating union k while its two ends are
        in workpiece w, with any tool. An item every completion must extract that can
        separate each of its open unions at that floor with one tool, the mounted one
        (any tool, with free changes), is extracted at once (``forced``): whoever would
        have separated them pays no less, a completion without that step costs no more
        (its other steps' costs do not depend on it, deleting a step never raises a tool
        change), and extracting disables nothing."""
        key = (k, w)
        got = self.floor_memo.get(key)
        if got is None:
            # the last tool column holds every usable tool
            got = self.floor_memo[key] = float(self._union_row_in(k, w)[-1])
        return got

    def _union_row_in(self, k: int, w: int):
        """Least cost per tool column of separating union k in workpiece w, over the items
        that can still do it (``_movers_in``)."""
        key = (k, w)
        row = self.mover_rows.get(key)
        if row is None:
            lb = {}
            for x in self._movers_in(k, w):
                for t, (b, s) in self.rules.union_costs(k, x).items():
                    if b + s < lb.get(t, INF):
                        lb[t] = b + s
            row = self.mover_rows[key] = self._row(lb)
        return row

    def successors(self, E: int, Fr: int, m: int):
        """(cost, E', Fr', m', action) for every enabled step in the relevant part."""
        r = self.rules
        forced = self.forced(E, Fr, m)
        if forced is not None:
            return [forced]
        out = []
        change = r.change
        in_twins = self.twin_members
        fasteners, removals = self._enabled(E, Fr)
        for j, twin in self.twins.items():  # a twin class: what is left of it, in one step
            rest = twin[0] & ~Fr
            if rest and r.is_free(E, r.fparent[j]):
                out.append(self._twin_step(twin, rest, E, Fr, m))
        if self.free_changes:
            # one successor per fastener: its cheapest tool; the state keeps no tool
            for bit, j, cost, act in self._cheapest_unfastens(E, fasteners):
                if (Fr | in_twins) & bit:
                    continue
                if act is None:  # offenders may keep tools from it: look now
                    usable = r.fastener_tools(j, E, Fr)
                    if usable:
                        t = _cheapest_tool(usable)
                        out.append((usable[t][0] + usable[t][1], E, Fr | bit, -1, ("unfasten", j, t)))
                    continue
                out.append((cost, E, Fr | bit, -1, act))
        else:
            for j in fasteners:
                if (Fr | in_twins) >> j & 1:
                    continue
                nFr = Fr | (1 << j)
                for t, (b, s) in r.fastener_tools(j, E, Fr).items():
                    cost = b + s + (change[t] if t != m else 0.0)
                    out.append((cost, E, nFr, t, ("unfasten", j, t)))
        for x, holding, opened, options, blocked in removals:
            if holding & ~Fr:
                continue
            skey = (x, opened, m, blocked)
            seps = self.sep_memo.get(skey)
            if seps is None:
                seps = best_separations(list(options), m, change)
                seps = self.sep_memo[skey] = tuple(
                    (e, cost, tuple((opened[i], t) for i, t in order))
                    for e, (cost, order) in seps.items()
                )
            nE = E | (1 << x)
            if self.free_changes:
                cost, order = min(((c, o) for _e, c, o in seps), key=lambda co: co[0])
                out.append((cost, nE, Fr, -1, ("remove", x, order)))
                continue
            for e, cost, order in seps:
                out.append((cost, nE, Fr, e, ("remove", x, order)))
        return out

    def _cheapest_unfastens(self, E: int, fasteners) -> tuple:
        """With free changes: (bit, fastener, cost, action) per fastener enabled in E, in
        order, with its cheapest tool (action None for one with offenders: its tools
        depend on the state)."""
        got = self.unfasten_memo.get(E)
        if got is None:
            r = self.rules
            rows = []
            for j in fasteners:
                if r.fastener_offenders[j]:
                    rows.append((1 << j, j, 0.0, None))
                    continue
                costs = r.fcosts[j]
                t = _cheapest_tool(costs)
                rows.append((1 << j, j, costs[t][0] + costs[t][1], ("unfasten", j, t)))
            got = self.unfasten_memo[E] = tuple(rows)
        return got

    def _enabled(self, E: int, Fr: int):
        """For extraction state E (and, with offenders, the removed offender fasteners):
        the relevant fasteners whose parent is free, and the relevant removals enabled as
        far as E goes (holding fasteners aside): (item, holding fasteners mask, open unions,
        cost options, tools blocked by offenders)."""
        r = self.rules
        key = (E, Fr & r.offender_fasteners) if r.has_offenders else E
        got = self.enabled_memo.get(key)
        if got is None:
            fasteners = tuple(j for j in self.fastener_list if r.is_free(E, r.fparent[j]))
            removals = []
            for x in self.item_list:
                if E >> x & 1:
                    continue
                blocked = r.blocked_tools(x, E, Fr) if r.item_offenders[x] else 0
                opt = self._removal_options(x, E, blocked)
                if opt is not None:
                    removals.append((x, r.holding[x], opt[0], opt[1], blocked))
            got = self.enabled_memo[key] = (fasteners, tuple(removals))
        return got

    # --- search ------------------------------------------------------------------------------
    def dive(self, E: int, Fr: int, m: int, g: float, actions: list, bounded: bool = False):
        """Greedy completion: always the successor with the least f = g + h. ``bounded``:
        give up (None) at the deadline."""
        t = self.target
        actions = list(actions)
        while not (E >> t & 1):
            if bounded and time.monotonic() > self.deadline:
                self.timing_cut = True
                return None
            best = None
            for cost, nE, nFr, nm, act in self.successors(E, Fr, m):
                f = g + cost + self.heuristic(nE, nFr, nm, commits=False)
                if best is None or f < best[0] - TOL or (abs(f - best[0]) <= TOL and cost > best[1]):
                    best = (f, cost, nE, nFr, nm, act)
            if best is None or best[0] == INF:
                return None
            _f, cost, E, Fr, m, act = best
            g += cost
            actions.extend(_steps(act))
        return g, actions

    def _offer(self, result):
        if result is None:
            return False
        cost, actions = result
        if not self.free_changes and (self.incumbent is None or cost < self.incumbent[0] - TOL):
            better = retool(self.rules, actions, self.start)  # same order, best tools
            if better is not None and better[0] < cost - TOL:
                cost, actions = better
        if self.incumbent is None or cost < self.incumbent[0] - TOL:
            self.incumbent = (cost, actions)
            if self.on_incumbent is not None:
                self.on_incumbent(cost, actions)
            return True
        return False

    def path(self, key, parents) -> list:
        acts = []
        while True:
            prev = parents.get(key)
            if prev is None:
                break
            key, act = prev
            acts.append(act)
        return [step for act in reversed(acts) for step in _steps(act)]

    MEMOS = ("options_memo", "removal_memo", "enabled_memo", "sep_memo", "h_memo", "vec_memo",
             "required_memo", "choice_memo", "movers_memo", "chain_memo", "choices_memo",
             "chain_fasteners", "e_memo", "forced_memo", "unfasten_memo", "tool_rows_memo",
             "delta_memo", "packed_memo", "floor_memo", "mover_rows", "choice_span", "pair_rows", "commit_memo",
             "held_memo", "item_option_memo", "shared_memo",
             "option_value_memo")

    def _entries(self) -> int:
        """Entries in the search's memo tables (what freeing them costs)."""
        return (len(self.h_memo) + len(self.choice_memo) + 4 * len(self.required_memo)
                + 2 * len(self.enabled_memo) + len(self.removal_memo) + 2 * len(self.chain_memo))

    def release(self):
        """Drop the search tables (the memory goes back before the plan is returned)."""
        for name in self.MEMOS:
            setattr(self, name, {})

    def _report_due(self) -> bool:
        """Progress goes to the task state about every REPORT_EVERY seconds."""
        now = time.monotonic()
        if now - self.last_report < REPORT_EVERY:
            return False
        self.last_report = now
        return True

    def _memory_full(self) -> bool:
        if self.memory_limit is None or resident_bytes() < self.memory_limit:
            return False
        self.stopped = "memory"
        self.timing_cut = True
        return True

    def _maybe_compile(self) -> None:
        """Once the search has run ``COMPILE_AFTER`` seconds with change bounds to compute,
        have boundkernel's compiled DPs (the same values) made in the background, and use
        them once they are ready (importing numba costs about half a second, compiling them
        the first time several: more than a short search has)."""
        if self.compiled or not self.use_chains or len(self.rules.tools) > boundkernel.MAX_TOOLS:
            return
        if boundkernel.loaded():
            self.compiled = True
        elif time.monotonic() - self.began >= COMPILE_AFTER:
            boundkernel.load_in_background()

    def _stopped(self) -> bool:
        if self.max_expansions is not None and self.expanded >= self.max_expansions:
            return True
        task = self.task
        return time.monotonic() > self.deadline or (task is not None and task.cancelled)

    def weighted(self, weight: float, budget: int, seconds: float):
        """Weighted A* (f = g + weight·h) from the start for a good first plan quickly;
        pruned by the incumbent. Offers what it finds; gives up after ``budget``
        expansions or ``seconds``."""
        E0, Fr0, m0 = self.start
        t = self.target
        until = min(self.deadline, time.monotonic() + seconds)
        start_key = (E0, Fr0, m0)
        best_g = {start_key: 0.0}
        parents = {start_key: None}
        h_start = self.heuristic(E0, Fr0, m0)
        heap = [(weight * h_start, 0.0, 0, start_key)]
        seq = 1
        done = 0
        while heap and done < budget:
            _f, g, _s, key = heapq.heappop(heap)
            if g > best_g.get(key, INF) + TOL:
                continue
            E, Fr, m = key
            if E >> t & 1:
                self._offer((g, self.path(key, parents)))
                return
            if self.max_expansions is not None and self.expanded >= self.max_expansions:
                return
            if self.task is not None and self.task.cancelled:
                return
            if time.monotonic() > until:
                self.timing_cut = True
                return
            if done % MEMORY_EVERY == 0 and done and self._memory_full():
                return
            if self.task is not None and self.incumbent is not None and self._report_due():
                inc = self.incumbent[0]
                frac = h_start / inc if 0 < inc < INF else 0.0
                self.task.progress(min(0.99, frac), f"{self.expanded} states; bound {h_start:.3f}, best {inc:.3f}")
            done += 1
            self.expanded += 1
            if self.expanded % COMPILE_EVERY == 0:
                self._maybe_compile()
            inc = self.incumbent[0] if self.incumbent is not None else INF
            for cost, nE, nFr, nm, act in self.successors(E, Fr, m):
                ng = g + cost
                nkey = (nE, nFr, nm)
                if ng >= best_g.get(nkey, INF) - TOL:
                    continue
                h = self.heuristic(nE, nFr, nm)
                if ng + h >= inc - TOL:
                    continue
                best_g[nkey] = ng
                parents[nkey] = (key, act)
                heapq.heappush(heap, (ng + weight * h, ng, seq, nkey))
                seq += 1

    def _free_first(self):
        """With tool changes on: plan first as if changes were free (an easier search:
        the states forget the tool), then give that plan's order its best tools with
        the real change costs. Its cost, proven or bounded, also bounds the real optimum
        from below (changes only add)."""
        free_rules = copy.copy(self.rules)
        free_rules.change = [0.0] * len(self.rules.change)
        now = time.monotonic()
        budget = None
        if self.max_expansions is not None:
            budget = max(1, int(FREE_SHARE * self.max_expansions))
        def found(cost, actions):  # the free plans, retooled, are the main search's too
            self._offer(retool(self.rules, actions, self.start))

        sub = Search(free_rules, self.target, self.start, 0.0, self.task, budget, found,
                     deadline=now + FREE_SHARE * max(0.0, self.deadline - now),
                     memory_limit=self.memory_limit)
        try:
            result = sub.run()
        except Cancelled:
            result = None
        self.expanded += sub.expanded
        self.timing_cut = self.timing_cut or sub.timing_cut
        sub.release()
        if result is None:
            return
        cost, actions, proven, lower = result
        self.free_ops = cost if proven else lower
        self.free_lower = self._free_bound(self.free_ops)
        better = retool(self.rules, actions, self.start)
        if better is not None:
            self._offer(better)

    def _free_bound(self, free: float) -> float:
        """A lower bound of the real optimum from ``free``, one of the optimum with changes
        made free: a completion using the tools S costs at least max(free, ops[S]) for its
        operations and max(S's changes, the chains') for its changes, minimised over S."""
        E, Fr, m = self.start
        fmask, _umask, _L, extra, uvec = self.required(E)
        ops, changes, floor = self._rows(fmask & ~Fr, E, uvec, m, Fr)
        choice = self._choice_cost(extra, Fr) if extra else 0.0
        total = np.maximum(ops + choice, free) + changes
        if floor is not None:
            total = np.maximum(total, floor + choice)
        return max(free, float(np.min(total)))

    def run(self):
        """Returns (cost, actions, optimal, lower bound)."""
        E0, Fr0, m0 = self.start
        t = self.target
        self._maybe_compile()  # compiled bounds already loaded in this process: from the start
        h0 = self.heuristic(E0, Fr0, m0)
        self._offer(self.dive(E0, Fr0, m0, 0.0, []))
        self.free_lower = 0.0
        self.free_ops = 0.0  # a lower bound of any plan's operations (changes aside)
        if not self.free_changes and (self.incumbent is None or self.incumbent[0] > h0 + TOL):
            self._free_first()
        if self.incumbent is not None and self.incumbent[0] <= max(h0, self.free_lower) + TOL:
            return self.incumbent[0], self.incumbent[1], True, self.incumbent[0]
        if self.incumbent is None or self.incumbent[0] > h0 + TOL:
            span = max(0.0, self.deadline - time.monotonic())
            budget = WEIGHTED_BUDGET
            if self.max_expansions is not None:
                budget = min(budget, max(1, int(WEIGHTED_SHARE * self.max_expansions)))
            self.weighted(WEIGHT, budget, WEIGHTED_SHARE * span)
        start_key = (E0, Fr0, m0)
        best_g = {start_key: 0.0}
        parents = {start_key: None}
        # an entry: (f, -g, sequence, E, Fr, m, the tool changes g paid)
        heap = [(h0, -0.0, 0, E0, Fr0, m0, 0.0)]
        seq = 1
        lower = h0
        task = self.task
        change = self.rules.change
        free_ops = self.free_ops
        # greedy dives every DIVE_EVERY expansions; after a dive that found nothing better
        # the wait doubles (their time goes to the proof), after one that did it is reset
        dive_gap = DIVE_EVERY
        next_dive = self.expanded + dive_gap
        while heap:
            f, ng, _s, E, Fr, m, paid = heapq.heappop(heap)
            g = -ng
            key = (E, Fr, m)
            if g > best_g.get(key, INF) + TOL:
                continue  # stale entry
            lower = max(lower, f)
            if self.incumbent is not None and max(f, self.free_lower) >= self.incumbent[0] - TOL:
                # nothing left open can beat the incumbent
                return self.incumbent[0], self.incumbent[1], True, self.incumbent[0]
            if E >> t & 1:
                actions = self.path(key, parents)
                self._offer((g, actions))
                return g, actions, True, g
            stop = None
            if self.max_expansions is not None and self.expanded >= self.max_expansions:
                stop = "max_states"
            elif task is not None and task.cancelled:
                stop = "cancelled"
            elif (time.monotonic() + TEARDOWN_PER_ENTRY * (len(heap) + 2 * len(best_g) + self._entries())
                  > self.deadline):
                # freeing the open list and the tables takes time too: stop early enough for it
                stop = "time"
            elif self.expanded % MEMORY_EVERY == 0 and self.expanded and self._memory_full():
                stop = "memory"
            if task is not None and self._report_due():
                inc = self.incumbent[0] if self.incumbent else INF
                frac = lower / inc if 0 < inc < INF else 0.0
                task.progress(min(0.99, frac), f"{self.expanded} states; bound {lower:.3f}, best {inc:.3f}")
            if stop:
                # f is the smallest f-value still open: no plan costs less
                self.stopped = stop
                if stop in ("time", "memory"):
                    self.timing_cut = True
                if self.incumbent is None:
                    if task is not None and task.cancelled:
                        raise Cancelled()
                    self._offer(self.dive(E, Fr, m, g, self.path(key, parents)))
                if self.incumbent is None:
                    raise Cancelled()
                bound = max(f, self.free_lower)
                return self.incumbent[0], self.incumbent[1], False, min(bound, self.incumbent[0])
            self.expanded += 1
            if self.expanded % COMPILE_EVERY == 0:
                self._maybe_compile()
            if self.expanded >= next_dive:
                better = self._offer(self.dive(E, Fr, m, g, self.path(key, parents), bounded=True))
                dive_gap = DIVE_EVERY if better else 2 * dive_gap
                next_dive = self.expanded + dive_gap
            inc = self.incumbent[0] if self.incumbent is not None else INF
            for cost, nE, nFr, nm, act in self.successors(E, Fr, m):
                ng2 = g + cost
                nkey = (nE, nFr, nm)
                if ng2 >= best_g.get(nkey, INF) - TOL:
                    continue
                h, hc = self.heuristic_parts(nE, nFr, nm)
                nf = ng2 + h
                npaid = paid
                if free_ops:
                    # any plan's operations cost at least free_ops; its changes are those
                    # this path paid and at least hc more
                    npaid += _changes_paid(act, m, change)
                    nf = max(nf, free_ops + npaid + hc)
                if nf >= inc - TOL:
                    continue
                best_g[nkey] = ng2
                parents[nkey] = (key, act)
                heapq.heappush(heap, (nf, -ng2, seq, nE, nFr, nm, npaid))
                seq += 1
        if self.incumbent is None:
            return None
        return self.incumbent[0], self.incumbent[1], True, self.incumbent[0]


DEFAULT_TIME_LIMIT = 10.0  # s: the optimal search's default time limit (the CLI's and the app's)


def plan_optimal(product, target: str, servo=None, start: PlanState | None = None,
                 exclude_tools=(), exclude_items=(), time_limit: float = DEFAULT_TIME_LIMIT, state=None,
                 max_expansions=None, offenders=None, memory_limit=MEMORY_LIMIT) -> Plan:
    """The least-cost plan that extracts ``target`` (SPEC §2).

    ``time_limit`` (s, counted from the call) and ``max_expansions`` (states expanded, a
    reproducible limit) stop the search with its best plan, ``optimal: false`` and a lower
    bound; so does ``memory_limit`` (bytes of resident memory, None: no limit). The plan
    says which limit stopped it (``stopped_by``) and which of its fields depend on timing
    (``timing_dependent``).
    ``servo``: {(item id, tool id): servo cost} (missing pairs cost 0; inf = unusable).
    ``offenders`` (SPEC §7): {(item id, tool id): {offender id: reason text}}; that tool
    cannot move that item (unfasten / separate) while an offender is present.
    ``start``: where to start (default: nothing extracted, ``planner.initial_tool``).
    Raises ``UnreachableTarget`` (with reasons) when no plan exists, ``PlanningError`` on
    bad ids or an impossible start state, ``progress.Cancelled`` when cancelled before any
    plan was found.
    """
    began = time.monotonic()
    rules = Rules(product, servo, exclude_tools, exclude_items, offenders)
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

    search = Search(rules, t, (E0, Fr0, m0), time_limit, state, max_expansions, partial,
                    deadline=began + float(time_limit), memory_limit=memory_limit)
    collecting = gc.isenabled()
    gc.disable()  # the search makes millions of small tuples and no cycles: skip the GC pauses
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # overflowing bounds are inf: fine
            result = search.run()
        search.release()
    finally:
        if collecting:
            gc.enable()
    if result is None or not math.isfinite(result[0]):
        # reachable (tested above), so every plan's cost sum overflows
        raise UnreachableTarget(target, [
            f"every plan for {target} costs more than the largest number this machine holds "
            f"(the cost sum overflows); make the costs smaller"])
    cost, actions, proven, lower = result
    plan.steps = rules.make_steps(actions, m0)
    plan.optimal = bool(proven)
    plan.states_expanded = search.expanded
    plan.lower_bound = None if proven else float(lower)
    plan.stopped_by = None if proven else search.stopped
    plan.timing_dependent = ["elapsed_s"] + (list(TIMING_FIELDS) if search.timing_cut else [])
    plan.elapsed_s = time.monotonic() - began
    if state is not None:
        state.progress(1.0, "done")
    assert math.isclose(plan.total_cost, cost, rel_tol=1e-9, abs_tol=1e-9), (plan.total_cost, cost)
    return plan
