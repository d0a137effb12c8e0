"""Hierarchy questions on a *valid* product: parents, members, inside(X), ancestors.

SPEC §2 words: the product root holds everything not listed in a subassembly; inside(X)
is X itself for a component, all components below X for a subassembly.
"""

from __future__ import annotations

from dataclasses import dataclass

from .model import Product

ROOT = None  # the parent of top-level items


@dataclass(frozen=True)
class Hierarchy:
    parent: dict  # item id -> subassembly id, or None (root), for components, fasteners, subassemblies
    members: dict  # subassembly id -> tuple of member ids; None -> top-level ids (file order)
    kind: dict  # item id -> "component" | "fastener" | "subassembly"

    def ancestors(self, item_id) -> list:
        """Proper ancestors of item_id, nearest first (the root not included)."""
        out = []
        p = self.parent.get(item_id)
        while p is not None and p not in out:
            out.append(p)
            p = self.parent.get(p)
        return out

    def chain(self, item_id) -> list:
        """The outermost subassembly holding item_id down to item_id itself."""
        return list(reversed(self.ancestors(item_id))) + [item_id]

    def descendants(self, item_id) -> list:
        """Every item below item_id (members, their members, ...), depth first, file order."""
        out = []
        stack = list(reversed(self.members.get(item_id, ())))
        while stack:
            x = stack.pop()
            if x in out:
                continue
            out.append(x)
            stack.extend(reversed(self.members.get(x, ())))
        return out

    def inside(self, item_id) -> list:
        """inside(X): X for a component, every component below X for a subassembly."""
        if self.kind.get(item_id) == "component":
            return [item_id]
        return [d for d in self.descendants(item_id) if self.kind.get(d) == "component"]

    def is_below(self, item_id, ancestor_id) -> bool:
        """True when item_id is a (transitive) member of ancestor_id."""
        return ancestor_id in self.ancestors(item_id)


def build_hierarchy(product: Product) -> Hierarchy:
    kind = {}
    for c in product.components:
        kind[c.id] = "component"
    for f in product.fasteners:
        kind[f.id] = "fastener"
    for s in product.subassemblies:
        kind[s.id] = "subassembly"
    parent = {i: ROOT for i in kind}
    members = {}
    for s in product.subassemblies:
        members[s.id] = tuple(s.members)
        for m in s.members:
            if m in parent and parent[m] is ROOT:
                parent[m] = s.id
    members[ROOT] = tuple(i for i in kind if parent[i] is ROOT)
    return Hierarchy(parent=parent, members=members, kind=kind)
