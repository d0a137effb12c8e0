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
