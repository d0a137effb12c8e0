"""Why a plan takes things out in its order, in words (SPEC §7 offenders).

``offender_notes(product, plan, offenders)``: for every step that moves an item X (or
unfastens a fastener) with a tool t whose trajectory has offenders, one line saying which
earlier step got each offender out of the way and why it had to go, e.g.

    ram1 (RAM module 1) with gripper (step 12) needs side_cover (Side cover) out first
    (step 5): the camera's view of feature 0 is blocked by side_cover from sample 0

``offenders`` is the plain {(item id, tool id): {offender id: reason text}} planning takes;
this module does not know how it was computed.
"""

from __future__ import annotations

from ..product.hierarchy import build_hierarchy
from ..product.problems import printable
from .plan import EXTRACT, SEPARATE, UNFASTEN


def _label(product, item_id: str) -> str:
    item = product.item(item_id)
    name = getattr(item, "name", "") if item is not None else ""
    return printable(item_id) + (f" ({printable(name)})" if name and name != item_id else "")


def offender_notes(product, plan, offenders: dict) -> list:
    """One line per (step item, tool) with offenders: where each offender went, and why."""
    if not offenders:
        return []
    h = build_hierarchy(product)
    gone_at = {}  # item or fastener id -> 1-based step number at which it is out of the way
    for i, step in enumerate(plan.steps, 1):
        if step.action == UNFASTEN:
            gone_at.setdefault(step.item, i)
        elif step.action == EXTRACT:
            for x in [step.item] + h.descendants(step.item):
                gone_at.setdefault(x, i)
    start_gone = set(plan.start.extracted) | set(plan.start.removed)
    lines = []
    seen = set()
    for i, step in enumerate(plan.steps, 1):
        if step.action not in (UNFASTEN, SEPARATE) or step.tool is None:
            continue
        key = (step.item, step.tool)
        found = offenders.get(key)
        if not found or key in seen:
            continue
        seen.add(key)
        parts = []
        for oid, why in found.items():
            if oid in start_gone or any(a in start_gone for a in h.ancestors(oid)):
                where = "already out at the start"
            elif oid in gone_at and gone_at[oid] < i:
                where = f"step {gone_at[oid]}"
            else:
                where = "NOT out yet"
            parts.append(f"{_label(product, oid)} out first ({where}): {printable(why)}")
        lines.append(f"{_label(product, step.item)} with {printable(step.tool)} (step {i}) needs "
                     + "; and ".join(parts))
    return lines


def notes_text(lines: list) -> str:
    """The notes under a plan table ('' when there are none)."""
    if not lines:
        return ""
    return "\n".join(["offenders (SPEC §7: what the camera must see past, what the arm must miss):"]
                     + [f"  {line}" for line in lines])
