"""The core commands behind the window's item actions (add, delete), as data: which command an
action makes from the product and the selection, or why it cannot. No Qt."""

from __future__ import annotations

from ..core.product.commands import AddItem, Macro, group_items, new_item, parent_of, unique_id
from ..core.product.model import Component, Subassembly

PLACED = ("component", "fastener", "subassembly")


def target_parent(product, kind, item_id):
    """The subassembly new items go into when ``item_id`` (of ``kind``) is current: the
    subassembly itself, or the item's parent (None: the product)."""
    if kind == "subassembly":
        return item_id
    if kind in ("component", "fastener"):
        par = parent_of(product, item_id)
        return par.id if par is not None else None
    return None


def same_parent(product, ids) -> bool:
    return len({getattr(parent_of(product, i), "id", None) for i in ids}) == 1


def add_command(product, kind: str, selected_ids, parent):
    """(command, None) adding a new ``kind`` item, or (None, why not).

    A subassembly groups the selected placed items (all in one subassembly), or else starts
    with a new component; other kinds go into ``parent``."""
    if kind == "tool":
        return new_item(product, "tool"), None
    if kind == "subassembly":
        chosen = [i for i in selected_ids if product.kind_of(i) in PLACED]
        if chosen:
            if not same_parent(product, chosen):
                return None, "the items to group must all be in the same subassembly"
            return group_items(product, chosen), None
        sub = Subassembly(unique_id(product, "subassembly1"))
        comp = Component(unique_id(product, "component1"))
        return Macro(f"Add subassembly {sub.id}", [AddItem(sub, parent), AddItem(comp, sub.id)]), None
    return new_item(product, kind, parent), None


def added_id(command) -> str:
    """The id of the item an add command makes (a subassembly's, for a Macro)."""
    return command.commands[0].item.id if isinstance(command, Macro) else command.item.id


def deletion_effects(product, ids) -> tuple:
    """(what goes, ask first) when the items ``ids`` are deleted (core DeleteItems).

    What goes is a list of lines: the items, the members of deleted subassemblies, the unions
    of deleted components, the fasteners that stop fastening them, the costs of deleted
    tools. Ask first when more than one item goes or an item takes anything with it."""
    from ..core.product.commands import descendants

    ids = [i for i in dict.fromkeys(ids) if product.kind_of(i) is not None]
    gone, lines = [], []
    for i in ids:
        below = [d for d in descendants(product, i) if d not in gone]
        gone.append(i)
        gone.extend(below)
        kind = product.kind_of(i)
        line = f"{kind} {i}"
        if below:
            line += f" with its {len(below)} member{'s' if len(below) > 1 else ''}: {', '.join(below)}"
        lines.append(line)
    gone_set = set(gone)
    unions = [u for u in product.unions if any(c in gone_set for c in u.between)]
    if unions:
        text = ", ".join(f"{u.between[0]} closes {u.between[1]}" if u.kind == "closure"
                         else f"{u.between[0]}–{u.between[1]} contact" for u in unions)
        lines.append(f"{len(unions)} union{'s' if len(unions) > 1 else ''}: {text}")
    for f in product.fasteners:
        if f.id not in gone_set:
            lost = [c for c in f.fastens if c in gone_set]
            if lost:
                lines.append(f"{f.id} no longer fastens {', '.join(lost)}")
    tools = [i for i in gone if product.kind_of(i) == "tool"]
    for t in tools:
        n = sum(t in u.costs for u in product.unions if u not in unions) + \
            sum(t in f.costs for f in product.fasteners if f.id not in gone_set)
        if n:
            lines.append(f"the costs of {t} in {n} union{'s' if n > 1 else ''} or fastener{'s' if n > 1 else ''}")
    ask = len(gone) > 1 or len(lines) > len(ids)
    return lines, ask
