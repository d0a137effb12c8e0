"""The planning rules of SPEC §2 on compact states, shared by both planners.

A planning state is three numbers: ``E`` (bit i set: item i extracted; items are the
components in file order, then the subassemblies in file order), ``Fr`` (bit j set:
fastener j removed) and ``m`` (index of the mounted tool, -1 for none).

The words of SPEC §2, as the lead fixed them:

- parent(item) = the subassembly listing it, or the root; free(P): P is the root or extracted.
- workpiece(c) = the nearest extracted ancestor-or-self of c, else the root.
- holding fasteners of X: fasteners not below X fastening a component in inside(X).
- open unions of X: unions with exactly one end in inside(X) and both ends in the same
  workpiece (before the removal).
- remove(X) closure condition: for every b in inside(X) and its closers a outside inside(X):
  every closer without a route is in another workpiece than b; if b has routed closers
  (outside X), for at least one route label all of them are in another workpiece than b.
- separating a union u while removing X with tool t costs costs(u)[t] + servo(X, t);
  unfastening f with t costs costs(f)[t] + servo(f, t). A servo cost of inf, an excluded
  tool or a tool missing from costs make that operation impossible with that tool.
- Excluded fasteners cannot be unfastened; excluded components/subassemblies cannot be
  removed (they still move inside an extracted ancestor).
- Tool changes: every unfasten/separate whose tool is not the mounted one pays the tool's
  change_cost first; inside one removal the separations may be done in any order
  (``best_separations`` chooses order and tools jointly, for each tool left mounted).

The domain is monotone: extracting or unfastening never disables another step (workpieces
only split, open-union sets only shrink), so ``fixpoint`` decides reachability exactly.
"""

from __future__ import annotations

import math
from collections import defaultdict

from ..product.hierarchy import build_hierarchy
from ..product.model import CLOSURE, Product
from .plan import EXTRACT, SEPARATE, UNFASTEN, PlanState, Step

INF = math.inf
ROOT = -1  # the workpiece / parent index of the product root


class PlanningError(ValueError):
    """Bad planning input (unknown target, tool or item, an impossible start state)."""


class UnreachableTarget(Exception):
    """No sequence of steps extracts the target; ``reasons`` name what blocks it."""

    def __init__(self, target: str, reasons: list):
        self.target = target
        self.reasons = list(reasons)
        super().__init__(f"target {target} is unreachable: " + "; ".join(self.reasons))


def _finite_servo(value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return INF
    if math.isnan(v) or v < 0.0:
        return INF
    return v


class Rules:
    """A product compiled for planning: indices, bitmasks, costs and the SPEC §2 tests."""

    def __init__(self, product: Product, servo=None, exclude_tools=(), exclude_items=(),
                 offenders=None):
        self.product = product
        self.hierarchy = h = build_hierarchy(product)
        self.servo_table = dict(servo or {})

        # --- indices ---------------------------------------------------------------------
        self.tools = product.tool_ids()
        self.tool_index = {t: i for i, t in enumerate(self.tools)}
        self.change = [float(t.change_cost) for t in product.tools]
        self.components = product.component_ids()
        self.subassemblies = product.subassembly_ids()
        self.items = self.components + self.subassemblies
        self.n_components = len(self.components)
        self.item_index = {x: i for i, x in enumerate(self.items)}
        self.fasteners = product.fastener_ids()
        self.fastener_index = {f: j for j, f in enumerate(self.fasteners)}

        # --- exclusions --------------------------------------------------------------------
        for t in exclude_tools:
            if t not in self.tool_index:
                raise PlanningError(f"excluded tool {t!r}: no such tool in {product.name}")
        for x in exclude_items:
            if x not in self.item_index and x not in self.fastener_index:
                raise PlanningError(
                    f"excluded item {x!r}: no component, fastener or subassembly with that id"
                )
        self.excluded_tools = tuple(t for t in self.tools if t in set(exclude_tools))
        self.excluded_items = tuple(dict.fromkeys(exclude_items))
        self.tool_ok = [t not in set(exclude_tools) for t in self.tools]
        self.item_excluded = [x in set(exclude_items) for x in self.items]
        self.fastener_excluded = [f in set(exclude_items) for f in self.fasteners]

        # --- hierarchy -----------------------------------------------------------------------
        def index_of(parent_id):
            return ROOT if parent_id is None else self.item_index[parent_id]

        n = len(self.items)
        self.parent = [index_of(h.parent.get(x)) for x in self.items]
        self.fparent = [index_of(h.parent.get(f)) for f in self.fasteners]
        self.anc = [tuple(self.item_index[a] for a in h.ancestors(x)) for x in self.items]
        self.anc_mask = [_mask(a) for a in self.anc]
        self.inside_list = [tuple(self.item_index[c] for c in h.inside(x)) for x in self.items]
        self.inside = [_mask(c) for c in self.inside_list]
        self.below = [
            _mask(self.item_index[d] for d in h.descendants(x) if d in self.item_index)
            for x in self.items
        ]
        fbelow = [
            {d for d in h.descendants(x) if d in self.fastener_index} for x in self.items
        ]
        self.fastens = [
            tuple(self.item_index[c] for c in f.fastens if c in self.item_index)
            for f in product.fasteners
        ]
        fastening = [0] * n  # per component: the fasteners fastening it
        for j, comps in enumerate(self.fastens):
            for c in comps:
                fastening[c] |= 1 << j
        self.holding = [0] * n
        for i in range(n):
            m = 0
            for c in self.inside_list[i]:
                m |= fastening[c]
            for f in fbelow[i]:
                m &= ~(1 << self.fastener_index[f])
            self.holding[i] = m
        self.holding_list = [_bits(m) for m in self.holding]

        # --- unions ---------------------------------------------------------------------------
        self.unions = list(product.unions)
        self.uend = [(self.item_index[u.a], self.item_index[u.b]) for u in self.unions]
        # touching[X]: (union index, its end outside inside(X)) for unions crossing X's border
        # (the items holding exactly one end are the ends' lines below their common ancestor)
        rows = [[] for _ in range(n)]
        for k, (p, q) in enumerate(self.uend):
            for end, other in ((p, q), (q, p)):
                for x in (end, *self.anc[end]):
                    if self.inside[x] >> other & 1:
                        break
                    rows[x].append((k, other))
        self.touching = [tuple(sorted(row)) for row in rows]
        # closers of each component: (closer, route labels (() without route), union index);
        # a closer with a list of labels belongs to each of those routes (SPEC §6)
        closers = defaultdict(list)
        for k, u in enumerate(self.unions):
            if u.kind == CLOSURE:
                a, b = self.uend[k]
                closers[b].append((a, tuple(u.route_labels()), k))
        self.closers = [tuple(closers.get(c, ())) for c in range(n)]
        # closure constraints of removing X: per b in inside(X), closers outside inside(X):
        # (b, unrouted ((a, k), ...), routes ((label, ((a, k), ...)), ...))
        self.closure_constraints = []
        for i in range(n):
            rows = []
            for b in self.inside_list[i]:
                plain, routes = [], {}
                for a, labels, k in self.closers[b]:
                    if self.inside[i] >> a & 1:
                        continue
                    if not labels:
                        plain.append((a, k))
                    for label in labels:
                        routes.setdefault(label, []).append((a, k))
                if plain or routes:
                    rows.append(
                        (b, tuple(plain), tuple((lab, tuple(v)) for lab, v in routes.items()))
                    )
            self.closure_constraints.append(tuple(rows))
        # dep[X]: the items whose extraction can change whether / how X can be removed
        self.dep = []
        for i in range(n):
            m = self.anc_mask[i]
            for _k, o in self.touching[i]:
                m |= (1 << o) | self.anc_mask[o]
            for _b, plain, routes in self.closure_constraints[i]:
                for a, _k in plain:
                    m |= (1 << a) | self.anc_mask[a]
                for _lab, group in routes:
                    for a, _k in group:
                        m |= (1 << a) | self.anc_mask[a]
            self.dep.append(m)

        # --- costs ----------------------------------------------------------------------------
        self.fcosts = []  # per fastener: {tool index: (base, servo)} usable only
        for j, f in enumerate(product.fasteners):
            row = {}
            if not self.fastener_excluded[j]:
                for t, base in f.costs.items():
                    ti = self.tool_index.get(t)
                    if ti is None or not self.tool_ok[ti]:
                        continue
                    s = self.servo(f.id, t)
                    if s < INF:
                        row[ti] = (float(base), s)
            self.fcosts.append(_sorted_dict(row))
        self._ucost_memo = {}
        self._setup_offenders(offenders)

    # --- offenders (SPEC §7) ----------------------------------------------------------------
    def _setup_offenders(self, offenders):
        """Compile ``offenders`` {(item id, tool id): {offender id: reason text}}.

        An offender is *present* while neither it nor an ancestor is extracted (a fastener
        offender: also while it is not removed). Per moved item / fastener and tool, the
        offenders are kept as (E mask, Fr mask, offender id, reason): the offender is gone
        once E shares a bit with the E mask or Fr with the Fr mask.
        """
        self.offenders = {}
        self.item_offenders = [{} for _ in self.items]  # per item: {tool index: (rec, ...)}
        self.fastener_offenders = [{} for _ in self.fasteners]
        self.offender_fasteners = 0  # fasteners that are an offender somewhere
        if not offenders:
            self.has_offenders = False
            return
        fanc = [(self.fparent[j], *self.anc[self.fparent[j]]) if self.fparent[j] != ROOT else ()
                for j in range(len(self.fasteners))]
        for key, found in dict(offenders).items():
            if not isinstance(key, tuple) or len(key) != 2:
                raise PlanningError(f"offenders: key {key!r} is not an (item id, tool id) pair")
            item_id, tool_id = key
            if tool_id not in self.tool_index:
                raise PlanningError(f"offenders of ({item_id}, {tool_id}): no tool {tool_id!r}")
            if item_id in self.item_index:
                table = self.item_offenders[self.item_index[item_id]]
            elif item_id in self.fastener_index:
                table = self.fastener_offenders[self.fastener_index[item_id]]
            else:
                raise PlanningError(f"offenders of ({item_id}, {tool_id}): no item {item_id!r}")
            recs = []
            for oid, reason in dict(found or {}).items():
                if oid in self.item_index:
                    o = self.item_index[oid]
                    recs.append((_mask((o, *self.anc[o])), 0, oid, str(reason)))
                elif oid in self.fastener_index:
                    j = self.fastener_index[oid]
                    self.offender_fasteners |= 1 << j
                    recs.append((_mask(fanc[j]), 1 << j, oid, str(reason)))
                else:
                    raise PlanningError(
                        f"offenders of ({item_id}, {tool_id}): no item {oid!r} in {self.product.name}")
            if recs:
                ti = self.tool_index[tool_id]
                table[ti] = table.get(ti, ()) + tuple(recs)
                self.offenders[(item_id, tool_id)] = {r[2]: r[3] for r in table[ti]}
        self.has_offenders = bool(self.offenders)

    @staticmethod
    def _blocked(table: dict, E: int, Fr: int) -> int:
        mask = 0
        for t, recs in table.items():
            for em, fm, _oid, _why in recs:
                if not (E & em) and not (Fr & fm):
                    mask |= 1 << t
                    break
        return mask

    def blocked_tools(self, x: int, E: int, Fr: int) -> int:
        """Mask of the tools that cannot move item x in (E, Fr): an offender is present."""
        table = self.item_offenders[x]
        return self._blocked(table, E, Fr) if table else 0

    def fastener_blocked(self, j: int, E: int, Fr: int) -> int:
        """Mask of the tools that cannot unfasten fastener j in (E, Fr)."""
        table = self.fastener_offenders[j]
        return self._blocked(table, E, Fr) if table else 0

    def present_offenders(self, table: dict, t: int, E: int, Fr: int) -> list:
        """[(offender id, reason)] of tool t in an offender table, present in (E, Fr)."""
        return [(oid, why) for em, fm, oid, why in table.get(t, ())
                if not (E & em) and not (Fr & fm)]

    def fastener_tools(self, j: int, E: int, Fr: int) -> dict:
        """{tool index: (base, servo)} usable for unfasten(j) in (E, Fr)."""
        costs = self.fcosts[j]
        blocked = self.fastener_blocked(j, E, Fr) if self.fastener_offenders[j] else 0
        if not blocked:
            return costs
        return {t: c for t, c in costs.items() if not blocked >> t & 1}

    # --- costs ------------------------------------------------------------------------------
    def servo(self, item_id: str, tool_id: str) -> float:
        """servo(X, t) from the table: 0.0 when missing, inf when the trajectory failed."""
        return _finite_servo(self.servo_table.get((item_id, tool_id), 0.0))

    def union_costs(self, k: int, x: int) -> dict:
        """Usable tools for separating union k while removing item x: {tool: (base, servo)}."""
        key = (k, x)
        got = self._ucost_memo.get(key)
        if got is None:
            row = {}
            for t, base in self.unions[k].costs.items():
                ti = self.tool_index.get(t)
                if ti is None or not self.tool_ok[ti]:
                    continue
                s = self.servo(self.items[x], t)
                if s < INF:
                    row[ti] = (float(base), s)
            got = self._ucost_memo[key] = _sorted_dict(row)
        return got

    # --- state words ------------------------------------------------------------------------
    def workpiece(self, E: int, c: int) -> int:
        """Nearest extracted ancestor-or-self of item c, or ROOT."""
        if E >> c & 1:
            return c
        for a in self.anc[c]:
            if E >> a & 1:
                return a
        return ROOT

    def workpiece_above(self, E: int, x: int) -> int:
        """Nearest extracted proper ancestor of x, or ROOT: the workpiece x is removed from."""
        for a in self.anc[x]:
            if E >> a & 1:
                return a
        return ROOT

    def is_free(self, E: int, p: int) -> bool:
        return p == ROOT or bool(E >> p & 1)

    def open_unions(self, x: int, E: int) -> tuple:
        """Union indices separated by remove(x) in state E (file order)."""
        w = self.workpiece_above(E, x)
        return tuple(k for k, o in self.touching[x] if self.workpiece(E, o) == w)

    def closure_blocks(self, x: int, E: int) -> list:
        """Closures that forbid remove(x) in state E: (closer, closed, route or None, union).

        For a component whose every route is blocked, one blocking closer per route is named.
        """
        w = self.workpiece_above(E, x)
        out = []
        for b, plain, routes in self.closure_constraints[x]:
            for a, k in plain:
                if self.workpiece(E, a) == w:
                    out.append((a, b, None, k))
            if routes:
                blocked = []
                for label, group in routes:
                    stay = [(a, k) for a, k in group if self.workpiece(E, a) == w]
                    if not stay:
                        blocked = None
                        break
                    blocked.append((stay[0][0], b, label, stay[0][1]))
                if blocked:
                    out.extend(blocked)
        return out

    def closure_ok(self, x: int, E: int) -> bool:
        w = self.workpiece_above(E, x)
        for _b, plain, routes in self.closure_constraints[x]:
            for a, _k in plain:
                if self.workpiece(E, a) == w:
                    return False
            if routes:
                for _label, group in routes:
                    if all(self.workpiece(E, a) != w for a, _k in group):
                        break
                else:
                    return False
        return True

    def removal(self, x: int, E: int, Fr: int, blocked=None):
        """Whether remove(x) is enabled: (open unions tuple, None) or (None, why).

        ``why`` is one of "extracted", "excluded", "parent", "fasteners", "closure", "tools",
        "offenders" (every usable tool of an open union has an offender present).
        ``blocked``: the mask of tools blocked by offenders (default: from E and Fr).
        """
        if E >> x & 1:
            return None, "extracted"
        if self.item_excluded[x]:
            return None, "excluded"
        if not self.is_free(E, self.parent[x]):
            return None, "parent"
        if self.holding[x] & ~Fr:
            return None, "fasteners"
        if not self.closure_ok(x, E):
            return None, "closure"
        opened = self.open_unions(x, E)
        for k in opened:
            if not self.union_costs(k, x):
                return None, "tools"
        if opened:
            if blocked is None:
                blocked = self.blocked_tools(x, E, Fr)
            if blocked:
                for k in opened:
                    if all(blocked >> t & 1 for t in self.union_costs(k, x)):
                        return None, "offenders"
        return opened, None

    def can_unfasten(self, j: int, E: int, Fr: int) -> bool:
        return (
            not (Fr >> j & 1)
            and bool(self.fcosts[j])
            and self.is_free(E, self.fparent[j])
            and bool(self.fastener_tools(j, E, Fr))
        )

    # --- reachability ----------------------------------------------------------------------
    def fixpoint(self, E: int, Fr: int, items_mask: int = -1, fasteners_mask: int = -1):
        """Apply every enabled step until none is left (order does not matter: monotone)."""
        changed = True
        while changed:
            changed = False
            for j in range(len(self.fasteners)):
                if fasteners_mask >> j & 1 and self.can_unfasten(j, E, Fr):
                    Fr |= 1 << j
                    changed = True
            for x in range(len(self.items)):
                if items_mask >> x & 1 and not (E >> x & 1):
                    opened, _why = self.removal(x, E, Fr)
                    if opened is not None:
                        E |= 1 << x
                        changed = True
        return E, Fr

    # --- states ----------------------------------------------------------------------------
    def target_index(self, target: str) -> int:
        if target not in self.item_index:
            kind = self.product.kind_of(target)
            if kind is None:
                raise PlanningError(f"target {target!r}: no component or subassembly with that id")
            raise PlanningError(f"target {target!r} is a {kind}; a target is a component or subassembly")
        return self.item_index[target]

    def state_bits(self, state: PlanState | None):
        """(E, Fr, m) of a PlanState, checking it could be reached by a plan."""
        if state is None:
            state = PlanState(tool=self.product.planner.initial_tool)
        E = Fr = 0
        for x in sorted(state.extracted):
            if x not in self.item_index:
                raise PlanningError(f"start state: extracted {x!r} is not a component or subassembly")
            E |= 1 << self.item_index[x]
        for f in sorted(state.removed):
            if f not in self.fastener_index:
                raise PlanningError(f"start state: removed {f!r} is not a fastener")
            Fr |= 1 << self.fastener_index[f]
        if state.tool is None:
            m = -1
        elif state.tool in self.tool_index:
            m = self.tool_index[state.tool]
        else:
            raise PlanningError(f"start state: mounted tool {state.tool!r} is not a tool")
        for i in _bits(E):
            for a in self.anc[i]:
                if not (E >> a & 1):
                    raise PlanningError(
                        f"start state: {self.items[i]} is extracted but its subassembly "
                        f"{self.items[a]} is not"
                    )
            missing = self.holding[i] & ~Fr
            if missing:
                names = ", ".join(self.fasteners[j] for j in _bits(missing))
                raise PlanningError(
                    f"start state: {self.items[i]} is extracted but fastener(s) {names} holding it are not removed"
                )
        for j in _bits(Fr):
            if not self.is_free(E, self.fparent[j]):
                raise PlanningError(
                    f"start state: fastener {self.fasteners[j]} is removed but its subassembly "
                    f"{self.items[self.fparent[j]]} is not extracted"
                )
        self._check_closures_in_state(E)
        return E, Fr, m

    def _check_closures_in_state(self, E: int) -> None:
        """Some order must take the extracted items out with every closure on each opened
        first: extract, among them, whatever the closures allow until nothing changes."""
        done = 0
        changed = True
        while changed:
            changed = False
            for i in _bits(E & ~done):
                if self.is_free(done, self.parent[i]) and self.closure_ok(i, done):
                    done |= 1 << i
                    changed = True
        if done != E:
            stuck = [self.items[i] for i in _bits(E & ~done)]
            raise PlanningError(
                f"start state: {', '.join(stuck)} extracted, but a closure on "
                f"{'it' if len(stuck) == 1 else 'them'} is still in place (no plan reaches this state)"
            )

    # --- steps -----------------------------------------------------------------------------
    def make_steps(self, actions, mounted: int) -> list:
        """Plan steps from actions, paying tool changes from ``mounted`` on.

        An action is ("unfasten", fastener index, tool index) or
        ("remove", item index, ((union index, tool index), ...)).
        """
        steps = []
        for act in actions:
            if act[0] == UNFASTEN:
                _, j, t = act
                base, servo = self.fcosts[j][t]
                change = self.change[t] if t != mounted else 0.0
                mounted = t
                steps.append(Step(UNFASTEN, self.fasteners[j], self.tools[t], base, servo, change))
            else:
                _, x, seps = act
                for k, t in seps:
                    base, servo = self.union_costs(k, x)[t]
                    change = self.change[t] if t != mounted else 0.0
                    mounted = t
                    u = self.unions[k]
                    steps.append(
                        Step(SEPARATE, self.items[x], self.tools[t], base, servo, change,
                             union=tuple(u.between), kind=u.kind, route=u.route)
                    )
                steps.append(Step(EXTRACT, self.items[x]))
        return steps

    def describe_union(self, k: int) -> str:
        u = self.unions[k]
        if u.kind == CLOSURE:
            text = f"closure {u.a} closes {u.b}" + route_note(u.route_labels())
        else:
            text = f"contact {u.a}–{u.b}"
        return "union " + text

    def describe_item(self, x: int) -> str:
        kind = "component" if x < self.n_components else "subassembly"
        return f"{kind} {self.items[x]}"

    def describe_workpiece(self, w: int) -> str:
        return "the product" if w == ROOT else f"extracted {self.items[w]}"

    def top_container(self, c: int, w: int) -> int:
        """The item to take out of workpiece w so that c leaves it: the ancestor-or-self of c
        whose parent is w."""
        line = (c,) + self.anc[c]
        for z in line:
            if self.parent[z] == w:
                return z
        return line[-1]


# --- why a target cannot be reached --------------------------------------------------------


def explain_unreachable(rules: Rules, target: int, E: int, Fr: int) -> list:
    """Reasons, by name, why no plan from (E, Fr) extracts the target; [] when one does.

    Works on the fixpoint (everything that can ever be done, done): the first item of the
    target's chain still in place is explained, and, indented below, why the closers that
    hold it cannot be carried away. Items that wait on each other are named as such.
    """
    E, Fr = rules.fixpoint(E, Fr)
    if E >> target & 1:
        return []
    chain = list(reversed(rules.anc[target])) + [target]
    first = next(c for c in chain if not (E >> c & 1))
    out = []
    if first != target:
        out.append(f"{rules.items[target]} lies in {rules.describe_item(first)}, which cannot be taken out")
    _explain_item(rules, first, E, Fr, out, [], set(), 0)
    if len(out) == (1 if first != target else 0):
        out.append(f"{rules.describe_item(first)} cannot be removed")
    return list(dict.fromkeys(out))


def tool_troubles(rules: Rules, costs: dict, item_id: str) -> str:
    """Why none of the tools in ``costs`` can be used to move ``item_id``."""
    if not costs:
        return "no tool has a cost for it"
    parts = []
    for t in costs:
        ti = rules.tool_index.get(t)
        if ti is None:
            parts.append(f"tool {t} does not exist")
        elif not rules.tool_ok[ti]:
            parts.append(f"tool {t} is excluded")
        elif rules.servo(item_id, t) == INF:
            parts.append(f"the servo trajectory for {item_id} with {t} fails")
    return ", ".join(parts)


def _explain_item(rules: Rules, x: int, E: int, Fr: int, out: list, stack: list, seen: set, depth: int):
    """Append why item x cannot be removed at the fixpoint (E, Fr). ``stack`` holds
    (item, closure) for the items waiting on x through a closure."""
    pad = "  " * depth
    names = [i for i, _ in stack]
    if x in names:
        cycle = stack[names.index(x):]
        items = " and ".join(rules.describe_item(i) for i, _ in cycle)
        edges = "; ".join(why for _, why in cycle)
        how = " through closures" if all(" closes " in why for _, why in cycle) else ""
        out.append(f"{pad}{items} block each other{how}: {edges}")
        return
    if x in seen or depth > 8:
        return
    seen.add(x)
    name = rules.items[x]
    if rules.item_excluded[x]:
        out.append(f"{pad}{rules.describe_item(x)} is excluded")
        return
    if not rules.is_free(E, rules.parent[x]):
        _explain_item(rules, rules.parent[x], E, Fr, out, stack, seen, depth)
        return
    for j in bits(rules.holding[x] & ~Fr):
        _explain_fastener(rules, j, f"{name}: fastener {rules.fasteners[j]} holding it", x,
                          E, Fr, out, stack, seen, depth)
    if rules.holding[x] & ~Fr:
        return
    w = rules.workpiece_above(E, x)
    for a, b, route, _k in rules.closure_blocks(x, E):
        why = f"{rules.items[a]} closes {rules.items[b]}" + route_note(route)
        out.append(f"{pad}{rules.describe_item(x)} cannot come out: {why} and {rules.items[a]} "
                   f"is still in {rules.describe_workpiece(w)}")
        z = rules.top_container(a, w)
        _explain_item(rules, z, E, Fr, out, stack + [(x, why)], seen, depth + 1)
    if not rules.closure_ok(x, E):
        return
    troubles = {}
    blocked = rules.blocked_tools(x, E, Fr)
    in_the_way = set()
    for k in rules.open_unions(x, E):
        usable = rules.union_costs(k, x)
        if not usable:
            text = tool_troubles(rules, rules.unions[k].costs, name)
            troubles.setdefault(text, []).append(rules.describe_union(k))
        elif all(blocked >> t & 1 for t in usable):
            in_the_way.update(usable)
    for text, unions in troubles.items():
        out.append(f"{pad}{name}: no tool can separate {', '.join(unions)} when removing {name}: {text}")
    if in_the_way:
        _explain_offenders(rules, rules.item_offenders[x], sorted(in_the_way), name, x,
                           E, Fr, out, stack, seen, depth)


def _explain_fastener(rules: Rules, j: int, head: str, x: int, E: int, Fr: int, out: list,
                      stack: list, seen: set, depth: int):
    """Append why fastener j cannot be unfastened at the fixpoint; ``head`` starts the line
    ("ram: fastener s2 holding it"); x is the item waiting on it."""
    pad = "  " * depth
    f = rules.product.fasteners[j]
    if ("fastener", j) in seen:
        return
    seen.add(("fastener", j))
    if rules.fastener_excluded[j]:
        out.append(f"{pad}{head} is excluded")
    elif not rules.is_free(E, rules.fparent[j]):
        _explain_item(rules, rules.fparent[j], E, Fr, out, stack, seen, depth)
    elif not rules.fcosts[j]:
        out.append(f"{pad}{head}: no tool can undo it: " + tool_troubles(rules, f.costs, f.id))
    else:
        out.append(f"{pad}{head} cannot be undone: something is in the way of every tool")
        _explain_offenders(rules, rules.fastener_offenders[j], sorted(rules.fcosts[j]), f.id, x,
                           E, Fr, out, stack, seen, depth)


def _explain_offenders(rules: Rules, table: dict, tools, mover: str, x: int, E: int, Fr: int,
                       out: list, stack: list, seen: set, depth: int):
    """One line per offender present for moving ``mover`` with each of ``tools``
    ("ram1 with gripper: <reason>"), each followed, indented, by why the offender cannot
    leave. x is the item waiting on the move (for cycles)."""
    pad = "  " * depth
    for t in tools:
        for oid, why in rules.present_offenders(table, t, E, Fr):
            line = f"{mover} with {rules.tools[t]}: {why}"
            out.append(f"{pad}{line}")
            if oid in rules.item_index:
                _explain_item(rules, rules.item_index[oid], E, Fr, out, stack + [(x, line)], seen,
                              depth + 1)
            elif oid in rules.fastener_index:
                _explain_fastener(rules, rules.fastener_index[oid], f"fastener {oid}", x, E, Fr, out,
                                  stack + [(x, line)], seen, depth + 1)


def best_separations(options, mounted: int, change) -> dict:
    """The cheapest way to do one removal's separations, for each tool left mounted.

    ``options``: per separation, {tool index: cost (base + servo)}, each non-empty.
    ``mounted``: the tool mounted before (-1 none). ``change``: change cost per tool.
    Returns {end tool: (total cost incl. tool changes, ((separation, tool), ...))}; with no
    separations the mounted tool stays: {mounted: (0.0, ())}.

    Exact: for every subset S of the tools and end tool e in S, each separation takes its
    cheapest tool in S (one separation is moved onto e at the least extra cost if none is
    there); the order is the mounted tool's group first (when it is not the end tool), the
    other tools in file order, e's group last. Any order of a fixed assignment pays at
    least one change per used tool other than the mounted one, plus the mounted one again
    when it ends the removal after other tools, so this order is optimal for that
    assignment and the enumeration covers the optimal assignment.
    """
    if not options:
        return {mounted: (0.0, ())}
    tools = sorted(set().union(*options))
    n = len(tools)
    best = {}
    for smask in range(1, 1 << n):
        subset = [tools[j] for j in range(n) if smask >> j & 1]
        assign = []
        for opt in options:
            bt, bc = None, INF
            for t in subset:
                c = opt.get(t)
                if c is not None and c < bc:
                    bt, bc = t, c
            if bt is None:
                break
            assign.append(bt)
        else:
            for e in subset:
                tools_of = list(assign)
                if e not in tools_of:
                    bi, bx = None, INF
                    for i, opt in enumerate(options):
                        c = opt.get(e)
                        if c is not None and c - opt[tools_of[i]] < bx:
                            bi, bx = i, c - opt[tools_of[i]]
                    if bi is None:
                        continue
                    tools_of[bi] = e
                order = grouped_order(tools_of, mounted, e)
                total = separation_cost(order, options, mounted, change)
                old = best.get(e)
                if old is None or total < old[0]:
                    best[e] = (total, order)
    return best


def grouped_order(tools_of, mounted: int, end: int) -> tuple:
    """Separations grouped by tool: mounted group first (unless it is the end tool),
    the other tools in file order, the end tool's group last."""
    used = sorted(set(tools_of))
    sequence = []
    if mounted in used and mounted != end:
        sequence.append(mounted)
    sequence.extend(t for t in used if t != mounted and t != end)
    sequence.append(end)
    order = []
    for t in sequence:
        order.extend((i, t) for i, ti in enumerate(tools_of) if ti == t)
    return tuple(order)


def separation_cost(order, options, mounted: int, change) -> float:
    parts = []
    for i, t in order:
        parts.append(options[i][t])
        if t != mounted:
            parts.append(change[t])
            mounted = t
    return math.fsum(parts)


def route_note(labels) -> str:
    """" (route a)" / " (routes a, b)" for messages; "" without route."""
    if isinstance(labels, str):
        labels = (labels,)
    labels = tuple(labels or ())
    if not labels:
        return ""
    return (" (route " if len(labels) == 1 else " (routes ") + ", ".join(labels) + ")"


def _sorted_dict(d: dict) -> dict:
    return {k: d[k] for k in sorted(d)}


def _mask(indices) -> int:
    m = 0
    for i in indices:
        m |= 1 << i
    return m


def _bits(mask: int) -> list:
    """The set bit positions of a non-negative mask, lowest first: one step per set bit
    (the lowest set bit is ``mask & -mask``), not per bit position."""
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


bits = _bits  # public name: the set bit positions of a mask, lowest first
