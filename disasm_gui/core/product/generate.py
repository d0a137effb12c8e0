"""Random valid products for tests, benchmarks and GUI performance tests.

``generate_product(n_components, seed)`` builds a product that passes SPEC §1 validation:
a random forest of nested subassemblies (every one non-empty), a connected union graph
with contact and closure unions (closures acyclic, some with routes), fasteners placed in
the lowest subassembly holding all their components, costs > 0 on random tool subsets,
tool change costs and an initial tool. Same arguments, same product.
"""

from __future__ import annotations

import math
import random

from .model import (
    CLOSURE,
    CONTACT,
    Component,
    Fastener,
    PlannerSettings,
    Pose,
    Product,
    Subassembly,
    Tool,
    Union,
)

TOOL_NAMES = ("screwdriver", "gripper", "suction", "pliers", "hex_key", "spudger", "cutter", "wrench")


def _cost(rng: random.Random) -> float:
    return round(rng.uniform(0.5, 5.0), 1)


def generate_product(
    n_components: int = 10,
    seed: int = 0,
    *,
    n_tools: int | None = None,
    n_subassemblies: int | None = None,
    n_fasteners: int | None = None,
    max_depth: int = 3,
    closure_share: float = 0.3,
    route_share: float = 0.3,
    extra_unions: float = 0.4,
    poses: bool = True,
    initial_tool: str | None = "random",
    nested_closures: bool = True,
    list_route_share: float = 0.0,
) -> Product:
    """A random valid product with ``n_components`` components (>= 1)."""
    rng = random.Random(seed)
    n = max(1, int(n_components))
    if n_tools is None:
        n_tools = rng.randint(2, 4)
    n_tools = max(1, n_tools)
    if n_subassemblies is None:
        n_subassemblies = rng.randint(0, max(0, n // 4))
    n_sub = max(0, min(n_subassemblies, n))
    if n_fasteners is None:
        n_fasteners = rng.randint(n // 3, max(n // 3, (2 * n) // 3))

    tools = []
    for i in range(n_tools):
        tid = TOOL_NAMES[i] if i < len(TOOL_NAMES) else f"tool{i}"
        change = 0.0 if rng.random() < 0.15 else round(rng.uniform(0.2, 3.0), 1)
        tools.append(Tool(id=tid, change_cost=change, standoff=0.25 + 0.05 * (i % 3)))
    tool_ids = [t.id for t in tools]

    # --- hierarchy: parent of every subassembly and component (None = root) -------------
    sub_ids = [f"m{i}" for i in range(n_sub)]
    sub_parent = {}
    depth = {}
    for i, s in enumerate(sub_ids):
        options = [None] + [p for p in sub_ids[:i] if depth[p] < max_depth]
        p = rng.choice(options) if rng.random() < 0.6 else None
        sub_parent[s] = p
        depth[s] = 1 if p is None else depth[p] + 1
    comp_ids = [f"c{i}" for i in range(n)]
    comp_parent = {}
    order = list(range(n))
    rng.shuffle(order)
    for k, ci in enumerate(order):
        c = comp_ids[ci]
        if k < n_sub:
            comp_parent[c] = sub_ids[k]  # every subassembly gets a component
        elif n_sub and rng.random() < 0.55:
            comp_parent[c] = rng.choice(sub_ids)
        else:
            comp_parent[c] = None

    def line(item_parent):  # the subassemblies from item_parent up to the root
        out = []
        p = item_parent
        while p is not None:
            out.append(p)
            p = sub_parent[p]
        return out

    # --- unions ------------------------------------------------------------------------------
    # Closures follow a random rank of items. With nested_closures, a closes b only when, at
    # their lowest common ancestor, the branch holding a ranks before the branch holding b:
    # closures then never make sibling subassemblies wait on each other. Otherwise only the
    # components' ranks count (acyclic, but subassemblies can block each other).
    rank = {x: r for r, x in enumerate(rng.sample(comp_ids + sub_ids, len(comp_ids) + len(sub_ids)))}

    def branch_ranks(a, b):
        la = [a] + line(comp_parent[a])
        lb = [b] + line(comp_parent[b])
        for i, z in enumerate(la):
            if z in lb:
                return rank[la[i - 1]], rank[lb[lb.index(z) - 1]]
        return rank[la[-1]], rank[lb[-1]]

    pairs = set()
    unions = []

    def add_union(a, b):
        key = frozenset((a, b))
        if a == b or key in pairs:
            return
        pairs.add(key)
        kind = CLOSURE if rng.random() < closure_share else CONTACT
        ra, rb = branch_ranks(a, b) if nested_closures else (rank[a], rank[b])
        if kind == CLOSURE and ra > rb:
            a, b = b, a  # closures follow the rank: acyclic
        route = None
        if kind == CLOSURE and rng.random() < route_share:
            route = rng.choice(("left", "right"))
            if list_route_share > 0.0 and rng.random() < list_route_share:
                route = rng.sample(("left", "right", "top"), rng.randint(1, 2))  # SPEC §6 list
        k = rng.randint(1, min(3, n_tools))
        costs = {t: _cost(rng) for t in rng.sample(tool_ids, k)}
        unions.append(Union(between=(a, b), kind=kind, costs=costs, route=route))

    for k in range(1, n):
        c = comp_ids[order[k]]
        earlier = [comp_ids[order[i]] for i in range(k)]
        same = [e for e in earlier if comp_parent[e] == comp_parent[c]]
        pool = same if same and rng.random() < 0.6 else earlier
        add_union(rng.choice(pool), c)
    for _ in range(int(round(extra_unions * n))):
        if n < 2:
            break
        a, b = rng.sample(comp_ids, 2)
        add_union(a, b)

    # --- fasteners ------------------------------------------------------------------------------
    fasteners = []
    fast_parent = {}
    for i in range(n_fasteners):
        roll = rng.random()
        if unions and roll < 0.75:
            u = rng.choice(unions)
            fastens = list(u.between)
        elif n >= 3 and roll < 0.85:
            fastens = rng.sample(comp_ids, 3)
        else:
            fastens = [rng.choice(comp_ids)]
        lines = [line(comp_parent[c]) for c in fastens]
        common = [s for s in lines[0] if all(s in ln for ln in lines[1:])]  # nearest first
        candidates = common + [None]
        parent = candidates[0] if rng.random() < 0.8 else rng.choice(candidates)
        fid = f"f{i}"
        fast_parent[fid] = parent
        k = 1 if rng.random() < 0.7 else min(2, n_tools)
        chosen = [tool_ids[0]] if k == 1 and rng.random() < 0.6 else rng.sample(tool_ids, k)
        pose = _random_pose(rng) if poses else None
        fasteners.append(Fastener(id=fid, fastens=fastens, costs={t: _cost(rng) for t in chosen}, pose=pose))

    components = [Component(id=c, pose=_random_pose(rng) if poses else None) for c in comp_ids]
    subassemblies = []
    for s in sub_ids:
        members = [c for c in comp_ids if comp_parent[c] == s]
        members += [f.id for f in fasteners if fast_parent[f.id] == s]
        members += [m for m in sub_ids if sub_parent[m] == s]
        pose = _random_pose(rng) if poses and rng.random() < 0.7 else None
        subassemblies.append(Subassembly(id=s, members=members, pose=pose))

    if initial_tool == "random":
        initial = rng.choice([None] + tool_ids)
    else:
        initial = initial_tool
    return Product(
        name=f"Generated product {n} (seed {seed})",
        tools=tools,
        components=components,
        fasteners=fasteners,
        subassemblies=subassemblies,
        unions=unions,
        planner=PlannerSettings(initial_tool=initial),
    )


def _random_pose(rng: random.Random) -> Pose:
    return Pose(
        (round(rng.uniform(0.35, 0.6), 3), round(rng.uniform(-0.2, 0.2), 3), round(rng.uniform(0.0, 0.25), 3)),
        (0.0, 0.0, round(rng.uniform(-math.pi / 4, math.pi / 4), 3)),
    )


def random_servo_table(product: Product, seed: int = 0, zero_share: float = 0.3,
                       inf_share: float = 0.05) -> dict:
    """A random servo-cost table {(item, tool): cost} for planning tests: some pairs
    missing (0), some infinite (failed trajectory), the rest in [0, 1]."""
    rng = random.Random(seed)
    table = {}
    items = product.component_ids() + product.subassembly_ids() + product.fastener_ids()
    for x in items:
        for t in product.tool_ids():
            roll = rng.random()
            if roll < zero_share:
                continue
            if roll < zero_share + inf_share:
                table[(x, t)] = math.inf
            else:
                table[(x, t)] = round(rng.uniform(0.0, 1.0), 2)
    return table


def random_offenders(product: Product, seed: int = 0, share: float = 0.2, most: int = 2) -> dict:
    """A random offender table (SPEC §7) {(item, tool): {offender: reason}} for planning
    tests: for a ``share`` of the (item, tool) pairs, 1..``most`` offenders among the
    components, subassemblies and fasteners that are not the item and not below it."""
    rng = random.Random(seed)
    parent = {}
    for s in product.subassemblies:
        for m in s.members:
            parent[m] = s.id

    def below(x, y):  # x is y or inside y
        while x is not None:
            if x == y:
                return True
            x = parent.get(x)
        return False

    everything = product.component_ids() + product.subassembly_ids() + product.fastener_ids()
    table = {}
    for x in everything:
        for t in product.tool_ids():
            if rng.random() >= share:
                continue
            pool = [o for o in everything if not below(o, x)]
            if not pool:
                continue
            chosen = rng.sample(pool, rng.randint(1, min(most, len(pool))))
            table[(x, t)] = {o: f"{o} {rng.choice(('occludes', 'collides with'))} the move of {x} "
                                f"with {t} (sample {rng.randint(0, 40)})" for o in chosen}
    return table


# --- products shaped like real ones ---------------------------------------------------------

REAL_TOOLS = (("screwdriver", 3.0), ("gripper", 2.0), ("suction", 1.5), ("spudger", 1.0),
              ("hex_key", 2.5))


def generate_modular_product(n_components: int = 80, seed: int = 0, *, n_tools: int = 4,
                             free_tool_changes: bool = False, two_route_share: float = 0.35,
                             neighbour_fastener_share: float = 0.25, max_depth: int = 3,
                             list_route_share: float = 0.2, poses: bool = True) -> Product:
    """A valid product shaped like a real one, with about ``n_components`` components.

    A chassis at the root holds modules (subassemblies) nested up to ``max_depth``; each
    module has a frame, parts and submodules in contact with the frame, and one or two
    covers screwed to the frame. A module's covers close what lies under them (its parts,
    the covers of its submodules, some parts deeper down): a part under one cover is closed
    without route; a part under two (``two_route_share``) is closed by each cover along its
    own route ("top", "side"), sometimes a cover by a list of labels (``list_route_share``).
    Parts are screwed or clipped to the frame, some to a neighbour in another module
    (``neighbour_fastener_share``; the fastener then sits in the lowest common module).
    ``free_tool_changes``: every change cost is 0. Same arguments, same product.
    """
    rng = random.Random(seed)
    n_target = max(8, int(n_components))
    tools = [Tool(id=name, change_cost=0.0 if free_tool_changes else cost,
                  standoff=0.25 + 0.05 * (i % 3))
             for i, (name, cost) in enumerate(REAL_TOOLS[:max(2, min(n_tools, len(REAL_TOOLS)))])]
    tool_ids = [t.id for t in tools]
    screw, grip = tool_ids[0], tool_ids[1]
    others = tool_ids[1:]

    components, fasteners, subassemblies, unions = [], [], [], []
    parent = {}  # item -> module id (None: root)
    pairs = set()

    def comp(cid, module):
        components.append(Component(id=cid, pose=_random_pose(rng) if poses else None))
        parent[cid] = module
        return cid

    def union(a, b, kind=CONTACT, route=None, tools_from=None):
        key = frozenset((a, b))
        if a == b or key in pairs:
            return
        pairs.add(key)
        pool = tools_from or others
        k = 1 if rng.random() < 0.6 else min(2, len(pool))
        costs = {t: _cost(rng) for t in rng.sample(pool, k)}
        unions.append(Union(between=(a, b), kind=kind, costs=costs, route=route))

    def line(m):
        out = []
        while m is not None:
            out.append(m)
            m = parent.get(m)
        return out

    def fasten(parts, module_hint=None):
        lines = [line(parent[c]) for c in parts]
        common = [m for m in lines[0] if all(m in ln for ln in lines[1:])]
        home = common[0] if common else None
        fid = f"f{len(fasteners)}"
        kind = rng.random()
        if kind < 0.7:
            costs = {screw: _cost(rng)}
        elif kind < 0.9:
            costs = {t: _cost(rng) for t in rng.sample(others, min(2, len(others)))}
        else:
            costs = {screw: _cost(rng), rng.choice(others): _cost(rng)}
        fasteners.append(Fastener(id=fid, fastens=list(parts), costs=costs,
                                  pose=_random_pose(rng) if poses else None))
        parent[fid] = home
        return fid

    counter = [0]

    def name(prefix):
        counter[0] += 1
        return f"{prefix}{counter[0]}"

    budget = [n_target]

    def module(mid, depth, frame_of_parent, size):
        """Build a module of about ``size`` components under ``mid`` (None: root)."""
        frame = comp(name("frame"), mid)
        budget[0] -= 1
        if frame_of_parent is not None:
            union(frame, frame_of_parent)
            for _ in range(rng.randint(1, 2)):
                fasten([frame, frame_of_parent])
        n_covers = 1 if size < 6 or rng.random() < 0.4 else 2
        covers = []
        for ci in range(n_covers):
            cov = comp(name("cover"), mid)
            budget[0] -= 1
            covers.append(cov)
            union(cov, frame)
            for _ in range(rng.randint(1, 3)):
                fasten([cov, frame])
        left = max(0, size - 1 - n_covers)
        parts, subs = [], []
        while left > 0 and budget[0] > 0:
            if depth < max_depth and left >= 6 and rng.random() < 0.3:
                sub_size = rng.randint(4, max(4, min(left, size // 2 + 2)))
                sid = f"m{len(subassemblies) + len(pending)}"
                pending.append(sid)
                parent[sid] = mid
                sub_frame, sub_covers = module(sid, depth + 1, frame, sub_size)
                subs.append((sid, sub_frame, sub_covers))
                left -= sub_size
            else:
                p = comp(name("part"), mid)
                budget[0] -= 1
                parts.append(p)
                left -= 1
                union(p, frame)
                if parts[:-1] and rng.random() < 0.5:
                    union(p, rng.choice(parts[:-1]))
                if rng.random() < 0.6:
                    fasten([p, frame])
        # covers close what lies under them
        under = parts + [c for _s, _f, cs in subs for c in cs]
        deeper = [c.id for c in components if c.id.startswith("part") and parent[c.id] != mid
                  and mid in line(parent[c.id])[1:] + ([] if mid is None else [])]
        for item in under + rng.sample(deeper, min(len(deeper), len(under) // 4)):
            if len(covers) == 2 and rng.random() < two_route_share:
                for cov, label in zip(covers, ("top", "side")):
                    route = label
                    if rng.random() < list_route_share:
                        route = [label, "front"]
                    union(cov, item, CLOSURE, route, tools_from=[grip])
            else:
                union(rng.choice(covers), item, CLOSURE, None, tools_from=[grip])
        return frame, covers

    pending = []
    # the root: chassis and its modules
    chassis_frame, _covers = module(None, 0, None, n_target)
    # fasteners to neighbours in other modules
    part_ids = [c.id for c in components if c.id.startswith("part")]
    for _ in range(int(neighbour_fastener_share * len(part_ids))):
        a, b = rng.sample(part_ids, 2)
        if parent[a] != parent[b]:
            union(a, b)
            fasten([a, b])

    members = {}
    for x, m in parent.items():
        if m is not None:
            members.setdefault(m, []).append(x)
    for sid in pending:
        subassemblies.append(Subassembly(id=sid, members=sorted(members.get(sid, []), key=_order(parent)),
                                         pose=_random_pose(rng) if poses else None))
    return Product(
        name=f"Modular product {len(components)} (seed {seed}"
             + (", free tool changes)" if free_tool_changes else ")"),
        tools=tools, components=components, fasteners=fasteners, subassemblies=subassemblies,
        unions=unions, planner=PlannerSettings(initial_tool=None),
    )


def _order(parent):
    def key(x):
        digits = "".join(ch for ch in x if ch.isdigit())
        return (x.rstrip("0123456789"), int(digits) if digits else 0)
    return key
