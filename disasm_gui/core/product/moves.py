"""The (item, tool) pairs a plan can move: what the servo must compute for planning.

Planning asks for servo(X, t) only for these pairs; ``servo.costs`` computes exactly them
(``servo_cost_table``), and ``disasm costs`` runs ``all_pairs``. The rule is a fact of the
product (its hierarchy, unions and fastener costs), so it lives here where both the planner
and the servo can read it without importing each other.
"""

from __future__ import annotations

from .hierarchy import build_hierarchy
from .model import Product


def relevant_pairs(product: Product) -> list:
    """Every (item, tool) planning can need a servo cost for (file order).

    (f, t) for each fastener f with a pose and t in costs(f); (X, t) for each component or
    subassembly X with a pose and each tool t in the costs of a union with exactly one end in
    inside(X). Items without a pose are left out (their servo cost is 0).
    """
    h = build_hierarchy(product)
    tools = product.tool_ids()
    pairs = []
    for group in (product.components, product.fasteners, product.subassemblies):
        for x in group:
            if x.pose is None:
                continue
            if group is product.fasteners:
                usable = set(x.costs)
            else:
                inside = set(h.inside(x.id))
                usable = set()
                for u in product.unions:
                    if (u.a in inside) != (u.b in inside):
                        usable.update(u.costs)
            pairs.extend((x.id, t) for t in tools if t in usable)
    return pairs


def all_pairs(product: Product) -> list:
    """Every item with a pose (components, fasteners, subassemblies, file order) × every tool."""
    pairs = []
    for group in (product.components, product.fasteners, product.subassemblies):
        for x in group:
            if x.pose is not None:
                pairs.extend((x.id, t.id) for t in product.tools)
    return pairs
