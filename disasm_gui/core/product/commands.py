"""Edits of a Product as command objects, and the headless undo/redo stack that runs them.

A command describes one edit the user can make (add an item, rename an id, set a cost,
toggle a matrix cell...). ``build(product)`` turns it into a short list of primitive
operations (set an attribute, insert into a list, remove from a list) computed against the
current product; ``do`` applies them, ``undo`` reverts them in reverse order. The same
objects are kept throughout, so anything holding a reference to an item stays valid across
undo and redo.

``CommandStack.push`` runs a command, then checks the product with a validator (by default
``validation.validate_product``). A command that would leave the product with a new problem
is undone at once and refused: ``CommandRefused(message)`` is raised and the product is
exactly as before. Listeners (plain callables) hear about every push, undo, redo and clean
state change.
"""

from __future__ import annotations

import copy
import math
import os
import re
from dataclasses import dataclass
from typing import Callable, Optional

from .model import CLOSURE, CONTACT, SHAPE_KINDS, Component, Fastener, Pose, Product, Shape, Subassembly, Tool, Union

ID_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*\Z")
KIND_LIST = {
    "component": "components",
    "fastener": "fasteners",
    "subassembly": "subassemblies",
    "tool": "tools",
}
KIND_CLASS = {"component": Component, "fastener": Fastener, "subassembly": Subassembly, "tool": Tool}
TOOL_FIELDS = ("change_cost", "standoff", "yaw")


class CommandRefused(Exception):
    """An edit that would break a SPEC rule (or makes no sense). The product is untouched."""

    def __init__(self, message: str):
        self.message = message
        super().__init__(message)


# --------------------------------------------------------------------------------------------
# Primitive operations: each one applies and reverts exactly.
# --------------------------------------------------------------------------------------------
class SetAttr:
    def __init__(self, obj, name: str, value):
        self.obj, self.name, self.value = obj, name, value
        self.old = None

    def apply(self):
        self.old = getattr(self.obj, self.name)
        setattr(self.obj, self.name, self.value)

    def revert(self):
        setattr(self.obj, self.name, self.old)


class Insert:
    """Insert value into a list at index (None: at the end)."""

    def __init__(self, lst: list, index: Optional[int], value):
        self.lst, self.index, self.value = lst, index, value
        self.at = None

    def apply(self):
        self.at = len(self.lst) if self.index is None else min(self.index, len(self.lst))
        self.lst.insert(self.at, self.value)

    def revert(self):
        del self.lst[self.at]


class Remove:
    """Remove one object (by identity) from a list."""

    def __init__(self, lst: list, value):
        self.lst, self.value = lst, value
        self.at = None

    def apply(self):
        self.at = next(i for i, v in enumerate(self.lst) if v is self.value)
        del self.lst[self.at]

    def revert(self):
        self.lst.insert(self.at, self.value)


# --------------------------------------------------------------------------------------------
# Commands
# --------------------------------------------------------------------------------------------
class Command:
    """One undoable edit. Subclasses set ``text`` and implement ``build``.

    After ``do``: ``ids`` names the items whose data changed, ``structural`` says whether
    items were added, removed, moved between subassemblies or renamed, and ``renamed`` maps
    old id -> new id.
    """

    text = "Edit"
    structural = False

    def __init__(self):
        self._ops = None
        self.ids = frozenset()
        self.renamed = {}

    def build(self, product: Product) -> list:
        raise NotImplementedError

    def do(self, product: Product) -> None:
        if self._ops is None:
            self._ops = list(self.build(product))
        applied = []
        try:
            for op in self._ops:
                op.apply()
                applied.append(op)
        except Exception:
            for op in reversed(applied):
                op.revert()
            raise

    def undo(self, product: Product) -> None:
        for op in reversed(self._ops or ()):
            op.revert()

    @property
    def empty(self) -> bool:
        """True once built when the edit changes nothing (setting a value it already has)."""
        return self._ops is not None and not self._ops


class Macro(Command):
    """Several commands run as one edit (one undo step). Validated as a whole."""

    def __init__(self, text: str, commands: list):
        super().__init__()
        self.text = text
        self.commands = list(commands)

    def build(self, product):
        return []

    def do(self, product):
        done = []
        try:
            for c in self.commands:
                c.do(product)
                done.append(c)
        except Exception:
            for c in reversed(done):
                c.undo(product)
            raise
        self._ops = [op for c in self.commands for op in (c._ops or ())]
        self.structural = any(c.structural for c in self.commands)
        self.ids = frozenset().union(*(c.ids for c in self.commands)) if self.commands else frozenset()
        self.renamed = {}
        for c in self.commands:
            self.renamed.update(c.renamed)

    def undo(self, product):
        for c in reversed(self.commands):
            c.undo(product)


# --- helpers on a product --------------------------------------------------------------------
def _item(product: Product, item_id: str, kinds=None):
    item = product.item(item_id)
    kind = product.kind_of(item_id)
    if item is None or (kinds and kind not in kinds):
        what = " or ".join(kinds) if kinds else "item"
        raise CommandRefused(f"there is no {what} '{item_id}'")
    return item


def parent_of(product: Product, item_id: str) -> Optional[Subassembly]:
    """The subassembly listing item_id as a member, or None (the product root)."""
    for s in product.subassemblies:
        if item_id in s.members:
            return s
    return None


def descendants(product: Product, item_id: str) -> list:
    """Every id below a subassembly (depth first); [] for anything else."""
    out, stack = [], [item_id]
    while stack:
        x = stack.pop()
        s = product.item(x)
        if isinstance(s, Subassembly):
            for m in reversed(s.members):
                if m not in out and m != item_id:
                    out.append(m)
                    stack.append(m)
    return out


def check_id(product: Product, new_id: str, old_id: Optional[str] = None) -> None:
    if not isinstance(new_id, str) or not ID_PATTERN.match(new_id):
        raise CommandRefused(
            f"'{new_id}' is not a valid id: it must start with a letter or _ and hold only letters, digits, _ . -"
        )
    if new_id != old_id and product.item(new_id) is not None:
        raise CommandRefused(f"the id '{new_id}' is already used by a {product.kind_of(new_id)}")


def unique_id(product: Product, base: str, taken=()) -> str:
    """base, or base2, base3, ... whichever is used neither in the product nor in taken."""
    base = base if ID_PATTERN.match(base or "") else "item"

    def free(i):
        return product.item(i) is None and i not in taken

    if free(base):
        return base
    m = re.match(r"(.*?)(\d+)\Z", base)
    stem, n = (m.group(1), int(m.group(2))) if m and m.group(1) else (base, 1)
    while not free(f"{stem}{n + 1}"):
        n += 1
    return f"{stem}{n + 1}"


def check_number(value, what: str, minimum=None, strict=False) -> float:
    """A finite float (>= or > minimum), or CommandRefused saying what is wrong."""
    if isinstance(value, bool):
        raise CommandRefused(f"{what} must be a number, not {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise CommandRefused(f"{what} must be a number, not {value!r}") from None
    if not math.isfinite(x):
        raise CommandRefused(f"{what} must be a finite number, not {value!r}")
    if minimum is not None and (x <= minimum if strict else x < minimum):
        raise CommandRefused(f"{what} must be {'>' if strict else '>='} {minimum}, not {value!r}")
    return x


def check_cost(value) -> Optional[float]:
    """None (the tool cannot do it) for None or 0; else a finite cost > 0."""
    if value is None:
        return None
    x = check_number(value, "a cost", minimum=0.0)
    return None if x == 0.0 else x


def _costs_with(costs: dict, tool: str, value: Optional[float]) -> dict:
    out = dict(costs)
    if value is None:
        out.pop(tool, None)
    else:
        out[tool] = value
    return out


def find_union(product: Product, a: str, b: str, kind: str) -> Optional[Union]:
    """The union of this kind: a closure exactly a→b, a contact either way round."""
    for u in product.unions:
        if u.kind != kind or len(u.between) != 2:
            continue
        if tuple(u.between) == (a, b) or (kind == CONTACT and tuple(u.between) == (b, a)):
            return u
    return None


# --- structure ---------------------------------------------------------------------------------
class AddItem(Command):
    """Add a component, fastener, subassembly or tool (at index in its list; into parent)."""

    structural = True

    def __init__(self, item, parent: Optional[str] = None, index: Optional[int] = None):
        super().__init__()
        self.item, self.parent, self.index = item, parent, index
        self.kind = next(k for k, cls in KIND_CLASS.items() if isinstance(item, cls))
        self.text = f"Add {self.kind} {item.id}"

    def build(self, product):
        check_id(product, self.item.id)
        ops = [Insert(getattr(product, KIND_LIST[self.kind]), self.index, self.item)]
        if self.parent is not None:
            if self.kind == "tool":
                raise CommandRefused("a tool is not part of the product tree; it cannot go into a subassembly")
            sub = _item(product, self.parent, ["subassembly"])
            ops.append(SetAttr(sub, "members", sub.members + [self.item.id]))
        self.ids = frozenset({self.item.id} | ({self.parent} if self.parent else set()))
        return ops


def new_item(product: Product, kind: str, parent: Optional[str] = None) -> "AddItem":
    """An AddItem for a fresh item of this kind with an unused id (component1, ...)."""
    base = {"component": "component1", "fastener": "fastener1", "subassembly": "subassembly1", "tool": "tool1"}[kind]
    item = KIND_CLASS[kind](id=unique_id(product, base))
    return AddItem(item, parent=parent)


class DeleteItems(Command):
    """Delete items and every reference to them; a subassembly goes with all its contents.

    Deleting a component removes its unions and takes it out of the fasteners that fasten
    it; deleting a tool removes its costs (and unsets it as the initial tool).
    """

    structural = True

    def __init__(self, ids):
        super().__init__()
        self.item_ids = list(dict.fromkeys(ids))
        self.text = f"Delete {self.item_ids[0]}" if len(self.item_ids) == 1 else f"Delete {len(self.item_ids)} items"

    def build(self, product):
        if not self.item_ids:
            raise CommandRefused("nothing to delete")
        gone = []
        for i in self.item_ids:
            _item(product, i)
            gone.append(i)
            gone.extend(descendants(product, i))
        gone_set = set(gone)
        ops = []
        for s in product.subassemblies:
            if s.id not in gone_set and any(m in gone_set for m in s.members):
                ops.append(SetAttr(s, "members", [m for m in s.members if m not in gone_set]))
        for f in product.fasteners:
            if f.id in gone_set:
                continue
            if any(c in gone_set for c in f.fastens):
                ops.append(SetAttr(f, "fastens", [c for c in f.fastens if c not in gone_set]))
            if any(t in gone_set for t in f.costs):
                ops.append(SetAttr(f, "costs", {t: v for t, v in f.costs.items() if t not in gone_set}))
        for u in product.unions:
            if any(c in gone_set for c in u.between):
                ops.append(Remove(product.unions, u))
            elif any(t in gone_set for t in u.costs):
                ops.append(SetAttr(u, "costs", {t: v for t, v in u.costs.items() if t not in gone_set}))
        if product.planner.initial_tool in gone_set:
            ops.append(SetAttr(product.planner, "initial_tool", None))
        for i in gone:
            kind = product.kind_of(i)
            ops.append(Remove(getattr(product, KIND_LIST[kind]), product.item(i)))
        self.ids = frozenset(gone_set)
        return ops


class RenameId(Command):
    """Change an id; every reference (members, fastens, unions, costs, initial tool) follows."""

    structural = True

    def __init__(self, old: str, new: str):
        super().__init__()
        self.old, self.new = old, new
        self.text = f"Rename {old} to {new}"

    def build(self, product):
        item = _item(product, self.old)
        if self.new == self.old:
            return []
        check_id(product, self.new, self.old)
        old, new = self.old, self.new

        def swap(seq):
            return [new if x == old else x for x in seq]

        def swap_keys(d):
            return {(new if k == old else k): v for k, v in d.items()}

        ops = [SetAttr(item, "id", new)]
        if item.name == old:  # a name that defaulted to the id follows it
            ops.append(SetAttr(item, "name", new))
        for s in product.subassemblies:
            if old in s.members:
                ops.append(SetAttr(s, "members", swap(s.members)))
        for f in product.fasteners:
            if old in f.fastens:
                ops.append(SetAttr(f, "fastens", swap(f.fastens)))
            if old in f.costs:
                ops.append(SetAttr(f, "costs", swap_keys(f.costs)))
        for u in product.unions:
            if old in u.between:
                ops.append(SetAttr(u, "between", tuple(swap(u.between))))
            if old in u.costs:
                ops.append(SetAttr(u, "costs", swap_keys(u.costs)))
        if product.planner.initial_tool == old:
            ops.append(SetAttr(product.planner, "initial_tool", new))
        self.ids = frozenset({old, new})
        self.renamed = {old: new}
        return ops


class MoveItem(Command):
    """Move a component, fastener or subassembly into another subassembly (None: the root)."""

    structural = True

    def __init__(self, item_id: str, parent: Optional[str], index: Optional[int] = None):
        super().__init__()
        self.item_id, self.parent, self.index = item_id, parent, index
        self.text = f"Move {item_id} to {parent or 'the product'}"

    def build(self, product):
        _item(product, self.item_id, ["component", "fastener", "subassembly"])
        old = parent_of(product, self.item_id)
        new = None if self.parent is None else _item(product, self.parent, ["subassembly"])
        if new is not None:
            if new.id == self.item_id:
                raise CommandRefused(f"'{self.item_id}' cannot be a member of itself")
            if new.id in descendants(product, self.item_id):
                raise CommandRefused(
                    f"'{self.parent}' is inside '{self.item_id}': moving '{self.item_id}' into it would make a cycle"
                )
        if old is new:
            return []
        ops = []
        if old is not None:
            ops.append(SetAttr(old, "members", [m for m in old.members if m != self.item_id]))
        if new is not None:
            members = list(new.members)
            members.insert(len(members) if self.index is None else self.index, self.item_id)
            ops.append(SetAttr(new, "members", members))
        self.ids = frozenset({self.item_id} | {s.id for s in (old, new) if s is not None})
        return ops


def _fresh_copy(product: Product, item, taken: set):
    dup = copy.deepcopy(item)
    dup.id = unique_id(product, f"{item.id}_copy", taken)
    taken.add(dup.id)
    if item.name == item.id:
        dup.name = dup.id
    return dup


class DuplicateItem(Command):
    """Copy an item next to the original with a fresh id.

    A component copies its name, pose and features (not its unions); a fastener also what
    it fastens and its costs; a subassembly copies its whole contents, with the unions and
    fastenings among the copied components; a tool copies its settings.
    """

    structural = True

    def __init__(self, item_id: str):
        super().__init__()
        self.item_id = item_id
        self.text = f"Duplicate {item_id}"
        self.new_id = None

    def build(self, product):
        item = _item(product, self.item_id)
        kind = product.kind_of(self.item_id)
        ids = [self.item_id] + descendants(product, self.item_id)
        taken = set()
        mapping = {}
        copies = []
        for i in ids:
            dup = _fresh_copy(product, product.item(i), taken)
            mapping[i] = dup.id
            copies.append((product.kind_of(i), dup))
        ops = []
        for k, dup in copies:
            if isinstance(dup, Subassembly):
                dup.members = [mapping.get(m, m) for m in dup.members]
            if isinstance(dup, Fastener):
                dup.fastens = [mapping.get(c, c) for c in dup.fastens]
            lst = getattr(product, KIND_LIST[k])
            ops.append(Insert(lst, None, dup))
        if kind != "tool":
            parent = parent_of(product, self.item_id)
            if parent is not None:
                ops.append(SetAttr(parent, "members", parent.members + [mapping[self.item_id]]))
            copied = {i for i in ids if product.kind_of(i) == "component"}
            for u in product.unions:
                if len(copied) > 1 and all(c in copied for c in u.between):
                    d = copy.deepcopy(u)
                    d.between = tuple(mapping[c] for c in u.between)
                    ops.append(Insert(product.unions, None, d))
        self.new_id = mapping[self.item_id]
        self.ids = frozenset(mapping.values())
        return ops


# --- item data ---------------------------------------------------------------------------------
class SetName(Command):
    """Set an item's name (None: the product's). An empty name goes back to the id."""

    def __init__(self, item_id: Optional[str], name: str):
        super().__init__()
        self.item_id, self.name = item_id, name
        self.text = f"Rename {item_id or 'product'} to “{name}”"

    def build(self, product):
        name = (self.name or "").strip()
        if self.item_id is None:
            if not name:
                raise CommandRefused("the product needs a name")
            target = product
        else:
            target = _item(product, self.item_id)
            name = name or target.id
        self.ids = frozenset({self.item_id} if self.item_id else ())
        return [] if target.name == name else [SetAttr(target, "name", name)]


class SetPose(Command):
    """Set (or, with None, clear) the pose of a component, fastener or subassembly."""

    def __init__(self, item_id: str, pose: Optional[Pose]):
        super().__init__()
        self.item_id, self.pose = item_id, pose
        self.text = f"Set pose of {item_id}" if pose is not None else f"Clear pose of {item_id}"

    def build(self, product):
        item = _item(product, self.item_id, ["component", "fastener", "subassembly"])
        pose = None
        if self.pose is not None:
            xyz = tuple(check_number(v, "a position coordinate") for v in self.pose.xyz)
            rpy = tuple(check_number(v, "an angle") for v in self.pose.rpy)
            if len(xyz) != 3 or len(rpy) != 3:
                raise CommandRefused("a pose is three coordinates (m) and three angles (rad)")
            pose = Pose(xyz, rpy)
        self.ids = frozenset({self.item_id})
        return [] if item.pose == pose else [SetAttr(item, "pose", pose)]


class SetFeatures(Command):
    """Set the feature points (list of [x, y, z]) of an item; None means the default square."""

    def __init__(self, item_id: str, features):
        super().__init__()
        self.item_id, self.features = item_id, features
        self.text = f"Set features of {item_id}"

    def build(self, product):
        item = _item(product, self.item_id, ["component", "fastener", "subassembly"])
        feats = None
        if self.features is not None:
            feats = []
            for p in self.features:
                if len(p) != 3:
                    raise CommandRefused("a feature point is three numbers [x, y, z]")
                feats.append([check_number(v, "a feature coordinate") for v in p])
            if not feats:
                raise CommandRefused("features must hold at least one point (or use the default square)")
        self.ids = frozenset({self.item_id})
        return [] if item.features == feats else [SetAttr(item, "features", feats)]


class SetShape(Command):
    """Set (or, with None, clear) the shape of a component or fastener (SPEC §6)."""

    def __init__(self, item_id: str, shape):
        super().__init__()
        self.item_id, self.shape = item_id, shape
        self.text = f"Set shape of {item_id}" if shape is not None else f"Clear shape of {item_id}"

    def build(self, product):
        item = _item(product, self.item_id, ["component", "fastener"])
        shape = None
        if self.shape is not None:
            s = self.shape
            if s.kind not in SHAPE_KINDS:
                raise CommandRefused(f"a shape is one of {', '.join(SHAPE_KINDS)}, not {s.kind!r}")
            if item.pose is None:
                raise CommandRefused(f"'{item.id}' has no pose: give it a pose first (a shape needs one to be placed)")
            if s.kind == "box":
                size = tuple(check_number(v, "a box size", 0, strict=True) for v in s.size)
                if len(size) != 3:
                    raise CommandRefused("a box has three sizes sx, sy, sz (m)")
                shape = Shape("box", size)
            elif s.kind == "cylinder":
                shape = Shape("cylinder", radius=check_number(s.radius, "a cylinder radius", 0, strict=True),
                              length=check_number(s.length, "a cylinder length", 0, strict=True))
            elif s.kind == "sphere":
                shape = Shape("sphere", radius=check_number(s.radius, "a sphere radius", 0, strict=True))
            else:
                if not str(s.mesh).strip():
                    raise CommandRefused("give the mesh file (relative to the product file)")
                shape = Shape("mesh", mesh=str(s.mesh).strip(),
                              scale=check_number(s.scale, "a mesh scale", 0, strict=True))
        self.ids = frozenset({self.item_id})
        return [] if item.shape == shape else [SetAttr(item, "shape", shape)]


class SetExtract(Command):
    """Set a component's extraction directions {label: (x, y, z)} (None: the default +z)."""

    def __init__(self, item_id: str, extract):
        super().__init__()
        self.item_id, self.extract = item_id, extract
        self.text = f"Set extraction directions of {item_id}"

    def build(self, product):
        item = _item(product, self.item_id, ["component"])
        extract = None
        if self.extract is not None:
            extract = {}
            for label, d in dict(self.extract).items():
                label = str(label).strip()
                if not label:
                    raise CommandRefused("an extraction direction needs a label")
                v = tuple(check_number(x, "a direction coordinate") for x in d)
                if len(v) != 3:
                    raise CommandRefused(f"direction '{label}' is three numbers x, y, z")
                if not any(v):
                    raise CommandRefused(f"direction '{label}' is the zero vector: it has no direction")
                extract[label] = v
            if not extract:
                raise CommandRefused("give at least one direction (or use the default +z)")
        self.ids = frozenset({self.item_id})
        return [] if item.extract == extract else [SetAttr(item, "extract", extract)]


class AddInferred(Command):
    """Add what union inference suggests (SPEC §6) as one edit: new unions (no costs) after
    the file's, and new fastened components after each fastener's own. Nothing is removed;
    a union already there (same pair and kind) is left as it is."""

    structural = False

    def __init__(self, unions, fastens=None, text="Add inferred unions"):
        super().__init__()
        self.unions = [(tuple(b), k, r) for b, k, r in unions]  # (between, kind, route)
        self.fastens = {f: list(cs) for f, cs in (fastens or {}).items()}
        self.text = text

    def build(self, product):
        ops, ids, have = [], set(), set()
        for u in product.unions:
            have.add((u.kind, u.a, u.b) if u.kind == CLOSURE else (u.kind,) + tuple(sorted(u.between)))
        comps = set(product.component_ids())
        for between, kind, route in self.unions:
            if kind not in (CONTACT, CLOSURE) or len(between) != 2 or not set(between) <= comps:
                raise CommandRefused(f"cannot add the {kind} between {' and '.join(between)}: unknown components")
            key = (kind,) + (tuple(between) if kind == CLOSURE else tuple(sorted(between)))
            if key in have:
                continue
            have.add(key)
            ops.append(Insert(product.unions, None, Union(tuple(between), kind, {}, route)))
            ids |= set(between)
        for fid, cs in self.fastens.items():
            f = _item(product, fid, ["fastener"])
            new = f.fastens + [c for c in cs if c not in f.fastens and c in comps]
            if new != f.fastens:
                ops.append(SetAttr(f, "fastens", new))
                ids |= {fid} | set(cs)
        self.ids = frozenset(ids)
        return ops


class SetToolField(Command):
    """Set a tool's change_cost, standoff or yaw."""

    def __init__(self, tool_id: str, name: str, value):
        super().__init__()
        self.tool_id, self.name, self.value = tool_id, name, value
        self.text = f"Set {name} of {tool_id}"

    def build(self, product):
        tool = _item(product, self.tool_id, ["tool"])
        if self.name not in TOOL_FIELDS:
            raise CommandRefused(f"a tool has no field '{self.name}'")
        if self.name == "change_cost":
            x = check_number(self.value, "change_cost", minimum=0.0)
        elif self.name == "standoff":
            x = check_number(self.value, "standoff", minimum=0.0, strict=True)
        else:
            x = check_number(self.value, "yaw")
        self.ids = frozenset({self.tool_id})
        return [] if getattr(tool, self.name) == x else [SetAttr(tool, self.name, x)]


class SetInitialTool(Command):
    def __init__(self, tool_id: Optional[str]):
        super().__init__()
        self.tool_id = tool_id
        self.text = f"Set initial tool to {tool_id or 'none'}"

    def build(self, product):
        if self.tool_id is not None:
            _item(product, self.tool_id, ["tool"])
        if product.planner.initial_tool == self.tool_id:
            return []
        return [SetAttr(product.planner, "initial_tool", self.tool_id)]


# The product-wide settings the editor can change: section -> field -> kind of value.
SETTINGS = {
    "servo": {"enabled": "bool", "gain": "number", "dt": "number", "max_iterations": "whole",
              "tolerance": "number", "interaction": "text", "k_r": "number", "k_v": "number", "weight": "number"},
    "camera": {"fx": "number", "fy": "number", "cx": "number", "cy": "number", "width": "whole", "height": "whole"},
    "robot": {"urdf": "text", "tip_frame": "text"},
}


class SetSetting(Command):
    """Set one product-wide setting (servo, camera, robot). The section is then written out
    on save even when it matches the defaults; camera intrinsics typed in replace a
    calibration file."""

    def __init__(self, section: str, name: str, value):
        super().__init__()
        self.section, self.name, self.value = section, name, value
        self.text = f"Set {section}.{name}"

    def build(self, product):
        kinds = SETTINGS.get(self.section)
        if kinds is None or self.name not in kinds:
            raise CommandRefused(f"there is no setting {self.section}.{self.name}")
        kind = kinds[self.name]
        what = f"{self.section}.{self.name}"
        if kind == "bool":
            if not isinstance(self.value, bool):
                raise CommandRefused(f"{what} is true or false, not {self.value!r}")
            value = self.value
        elif kind == "number":
            value = check_number(self.value, what)
        elif kind == "whole":
            x = check_number(self.value, what)
            if x != int(x):
                raise CommandRefused(f"{what} must be a whole number, not {self.value!r}")
            value = int(x)
        else:
            value = str(self.value or "").strip()
        target = getattr(product, self.section)
        ops = []
        if getattr(target, self.name) != value:
            ops.append(SetAttr(target, self.name, value))
            if self.section == "camera" and product.camera.calibration:
                ops.append(SetAttr(product.camera, "calibration", None))
            if self.section not in product.explicit_sections:
                ops.append(SetAttr(product, "explicit_sections", set(product.explicit_sections) | {self.section}))
        return ops


# --- unions, fastenings, costs (the matrix cells) ----------------------------------------------
class SetUnion(Command):
    """Add (present=True) or remove a union. For a closure, a closes b."""

    def __init__(self, a: str, b: str, kind: str, present: bool, costs=None, route=None):
        super().__init__()
        self.a, self.b, self.kind, self.present = a, b, kind, bool(present)
        self.costs, self.route = dict(costs or {}), route
        sign = "closes" if kind == CLOSURE else "touches"
        self.text = f"{'Add' if present else 'Remove'} {kind}: {a} {sign} {b}"

    def build(self, product):
        if self.kind not in (CONTACT, CLOSURE):
            raise CommandRefused(f"a union is a contact or a closure, not {self.kind!r}")
        _item(product, self.a, ["component"])
        _item(product, self.b, ["component"])
        if self.a == self.b:
            raise CommandRefused(f"a union joins two different components, not '{self.a}' with itself")
        u = find_union(product, self.a, self.b, self.kind)
        self.ids = frozenset({self.a, self.b})
        if self.present:
            if u is not None:
                return []
            costs = {t: check_cost(v) for t, v in self.costs.items()}
            costs = {t: v for t, v in costs.items() if v is not None}
            route = self.route if self.kind == CLOSURE else None
            return [Insert(product.unions, None, Union((self.a, self.b), self.kind, costs, route))]
        return [] if u is None else [Remove(product.unions, u)]


class SetUnionCost(Command):
    """Set the base cost of a union with a tool (None or 0: the tool cannot separate it)."""

    def __init__(self, a: str, b: str, kind: str, tool: str, value):
        super().__init__()
        self.a, self.b, self.kind, self.tool, self.value = a, b, kind, tool, value
        self.text = f"Set {tool} cost of {kind} {a}–{b}"

    def build(self, product):
        _item(product, self.tool, ["tool"])
        u = find_union(product, self.a, self.b, self.kind)
        if u is None:
            raise CommandRefused(f"there is no {self.kind} between '{self.a}' and '{self.b}'; add the union first")
        value = check_cost(self.value)
        self.ids = frozenset(u.between)
        if u.costs.get(self.tool) == value:
            return []
        return [SetAttr(u, "costs", _costs_with(u.costs, self.tool, value))]


class SetUnionRoute(Command):
    """Set the route label of a closure (None: no route)."""

    def __init__(self, a: str, b: str, route: Optional[str]):
        super().__init__()
        self.a, self.b, self.route = a, b, route
        self.text = f"Set route of closure {a}→{b}"

    def build(self, product):
        u = find_union(product, self.a, self.b, CLOSURE)
        if u is None:
            raise CommandRefused(f"'{self.a}' does not close '{self.b}'")
        route = (self.route or "").strip() or None
        self.ids = frozenset(u.between)
        return [] if u.route == route else [SetAttr(u, "route", route)]


class SetFastens(Command):
    """Make a fastener fasten (present=True) or no longer fasten a component."""

    def __init__(self, fastener: str, component: str, present: bool):
        super().__init__()
        self.fastener, self.component, self.present = fastener, component, bool(present)
        verb = "fastens" if present else "no longer fastens"
        self.text = f"{fastener} {verb} {component}"

    def build(self, product):
        f = _item(product, self.fastener, ["fastener"])
        _item(product, self.component, ["component"])
        self.ids = frozenset({self.fastener, self.component})
        has = self.component in f.fastens
        if has == self.present:
            return []
        new = f.fastens + [self.component] if self.present else [c for c in f.fastens if c != self.component]
        return [SetAttr(f, "fastens", new)]


class SetFastenerCost(Command):
    """Set a fastener's base cost with a tool (None or 0: the tool cannot remove it)."""

    def __init__(self, fastener: str, tool: str, value):
        super().__init__()
        self.fastener, self.tool, self.value = fastener, tool, value
        self.text = f"Set {tool} cost of {fastener}"

    def build(self, product):
        f = _item(product, self.fastener, ["fastener"])
        _item(product, self.tool, ["tool"])
        value = check_cost(self.value)
        self.ids = frozenset({self.fastener})
        if f.costs.get(self.tool) == value:
            return []
        return [SetAttr(f, "costs", _costs_with(f.costs, self.tool, value))]


def set_membership(product: Product, item_id: str, subassembly: str, present: bool) -> Command:
    """A[i, j] as an edit: 1 moves the item into subassembly j; 0 takes it out of j, up
    into j's own parent (the root for a top-level subassembly)."""
    if present:
        return MoveItem(item_id, subassembly)
    current = parent_of(product, item_id)
    if current is not None and current.id == subassembly:
        up = parent_of(product, subassembly)
        return MoveItem(item_id, up.id if up is not None else None)
    return MoveItem(item_id, current.id if current is not None else None)  # already not a member


def group_items(product: Product, ids, new_id: Optional[str] = None) -> Command:
    """A new subassembly holding ids (which must share a parent), placed in that parent."""
    ids = list(dict.fromkeys(ids))
    if not ids:
        raise CommandRefused("select the items to put in the new subassembly")
    for i in ids:
        _item(product, i, ["component", "fastener", "subassembly"])
    parents = {getattr(parent_of(product, i), "id", None) for i in ids}
    if len(parents) != 1:
        raise CommandRefused("the items to group must all be in the same subassembly")
    parent = parents.pop()
    sub = Subassembly(id=new_id or unique_id(product, "subassembly1"))
    moves = [MoveItem(i, sub.id) for i in ids]
    return Macro(f"Group {len(ids)} item{'s' if len(ids) > 1 else ''} into {sub.id}", [AddItem(sub, parent)] + moves)


MATRIX_SHAPES = {
    # name: (row kind, column kind)
    "U_closure": ("component", "component"),
    "U_contact": ("component", "component"),
    "U": ("component", "component"),
    "F": ("component", "fastener"),
    "A": ("component", "subassembly"),
    "A_fasteners": ("fastener", "subassembly"),
    "A_assemblies": ("subassembly", "subassembly"),
    "C": ("component", "component"),
    "C_fasteners": ("fastener", "tool"),
}
BINARY_MATRICES = ("U_closure", "U_contact", "F", "A", "A_fasteners", "A_assemblies")


def matrix_labels(product: Product, kind: str) -> list:
    return [x.id for x in getattr(product, KIND_LIST[kind])]


def parse_binary(value) -> bool:
    """0/1 cell input: 0, 1, True, False, '0', '1' (spaces allowed); anything else refused."""
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip() in ("0", "1"):
        return value.strip() == "1"
    raise CommandRefused(f"a cell of this matrix is 0 or 1, not {value!r}")


def parse_cost(value) -> Optional[float]:
    """Cost cell input: a number >= 0 (0 or empty: impossible); text or negatives refused."""
    if value is None or (isinstance(value, str) and value.strip() == ""):
        return None
    if isinstance(value, str):
        text = value.strip()
        try:
            value = float(text)
        except ValueError:
            raise CommandRefused(f"a cost is a number >= 0 (0: impossible), not '{text}'") from None
    return check_cost(value)


def cell_command(product: Product, matrix: str, row: int, col: int, value, tool: Optional[str] = None) -> Command:
    """The edit that sets cell (row, col) of a SPEC §2 matrix to value.

    The binary matrices take 0/1; ``C`` (with ``tool``) and ``C_fasteners`` take costs. C[j, k]
    is the base cost of the union between c_j and c_k (a contact, or else the closure either
    way round); the servo part of C is computed, not edited.
    """
    if matrix not in MATRIX_SHAPES:
        raise CommandRefused(f"there is no matrix '{matrix}'")
    if matrix == "U":
        raise CommandRefused("U = U_closure + U_contact is derived; edit U_closure or U_contact")
    rk, ck = MATRIX_SHAPES[matrix]
    rows, cols = matrix_labels(product, rk), matrix_labels(product, ck)
    if not (0 <= row < len(rows) and 0 <= col < len(cols)):
        raise CommandRefused(f"cell ({row}, {col}) is outside {matrix} ({len(rows)}×{len(cols)})")
    r, c = rows[row], cols[col]
    if matrix == "U_closure":
        return SetUnion(r, c, CLOSURE, parse_binary(value))
    if matrix == "U_contact":
        return SetUnion(r, c, CONTACT, parse_binary(value))
    if matrix == "F":
        return SetFastens(c, r, parse_binary(value))
    if matrix in ("A", "A_fasteners", "A_assemblies"):
        return set_membership(product, r, c, parse_binary(value))
    if matrix == "C_fasteners":
        return SetFastenerCost(r, c, parse_cost(value))
    # C
    if tool is None:
        raise CommandRefused("C is one matrix per tool: say which tool")
    value = parse_cost(value)
    kind = union_kind_for_cost(product, r, c)
    if kind is None:
        raise CommandRefused(f"there is no union between '{r}' and '{c}'; add one in U_contact or U_closure first")
    a, b = (r, c) if kind == CONTACT or find_union(product, r, c, CLOSURE) else (c, r)
    return SetUnionCost(a, b, kind, tool, value)


def union_kind_for_cost(product: Product, a: str, b: str) -> Optional[str]:
    """Which union C[a, b] edits: the one union (contact, or closure either way) joining a
    and b. None when there is none; refused when several join them, since C then holds
    their sum and one number cannot say which to change."""
    found = [k for k, x, y in ((CONTACT, a, b), (CLOSURE, a, b), (CLOSURE, b, a)) if find_union(product, x, y, k)]
    if len(found) > 1:
        raise CommandRefused(
            f"several unions join '{a}' and '{b}' and C holds their sum; set each one's cost in the inspector"
        )
    return found[0] if found else None


# --------------------------------------------------------------------------------------------
# The stack
# --------------------------------------------------------------------------------------------
def default_validator(product: Product) -> list:
    from .validation import validate_product

    return validate_product(product, base_dir=_base_dir(product))


def _base_dir(product: Product):
    return os.path.dirname(product.source) if product.source else None


def touches(command: Command) -> list:
    """What a done command changed, as ``(obj, attr, None)`` per attribute set and
    ``(list, None, entry)`` per entry put into or taken out of a list; for
    ``validation.sections_touched`` and ``matrices.update_matrices``."""
    out = []
    for op in command._ops or ():
        if isinstance(op, SetAttr):
            out.append((op.obj, op.name, None))
        elif isinstance(op, (Insert, Remove)):
            out.append((op.lst, None, op.value))
        else:
            out.append((None, None, None))  # an operation nobody described: redo everything
    return out


@dataclass
class StackEvent:
    kind: str  # "do", "undo", "redo", "clean", "clear"
    command: Optional[Command] = None


class CommandStack:
    """Undo/redo history of commands on one product (headless; QUndoStack-like semantics).

    ``index`` is the number of commands applied; ``clean_index`` the index at the last save
    (-1 when that state can no longer be reached). ``problems()`` are the validator's
    problems of the product as it is now; with the default validator they are kept up to
    date after every push, undo and redo by ``validation.LiveValidation``, which rechecks
    only what the edit touched.
    """

    def __init__(self, product: Product, validate: Optional[Callable] = default_validator):
        self.product = product
        self.validate = validate
        self.commands = []
        self.index = 0
        self.clean_index = 0
        self._listeners = []
        self._problems = None  # problems of the current state, when known
        self._live = None
        if validate is default_validator:
            from .validation import LiveValidation

            self._live = LiveValidation()

    # listeners
    def add_listener(self, fn: Callable) -> None:
        self._listeners.append(fn)

    def remove_listener(self, fn: Callable) -> None:
        if fn in self._listeners:
            self._listeners.remove(fn)

    def _emit(self, kind, command=None):
        event = StackEvent(kind, command)
        for fn in list(self._listeners):
            fn(event)

    # validation
    def problems(self) -> list:
        """Every problem of the product as it is now ([] without a validator)."""
        if self.validate is None:
            return []
        if self._problems is None:
            self._problems = self._check(None)
        return list(self._problems)

    def revalidate(self) -> list:
        """Check the whole product again (after a change made outside the stack, or a save
        that moved its file: the robot's URDF is looked for next to it)."""
        self._problems = None
        return self.problems()

    def _check(self, command: Optional[Command]) -> list:
        """The problems now; ``command`` just done or undone (None: check everything)."""
        if self._live is None:
            return list(self.validate(self.product))
        if command is None:
            return self._live.check(self.product, _base_dir(self.product))
        return self._live.recheck(self.product, touches(command), _base_dir(self.product))

    def _after(self, command: Command) -> None:
        """Undo or redo of command happened: the live check follows, others check lazily."""
        self._problems = self._check(command) if self._live is not None and self._problems is not None else None

    # editing
    def push(self, command: Command) -> bool:
        """Run command; keep it on the stack. False when it changed nothing (not kept)."""
        was_clean = self.is_clean()
        known = {p.message for p in self.problems()} if self.validate is not None else None
        command.do(self.product)
        if command.empty:
            return False
        if self.validate is not None:
            problems = self._check(command)
            new = [p for p in problems if p.message not in known]
            if new:
                command.undo(self.product)
                self._after(command)
                lines = "; ".join(p.message for p in new[:5])
                more = f" (and {len(new) - 5} more)" if len(new) > 5 else ""
                raise CommandRefused(f"{command.text}: refused: {lines}{more}")
            self._problems = problems
        del self.commands[self.index:]
        if self.clean_index > self.index:
            self.clean_index = -1
        self.commands.append(command)
        self.index += 1
        self._emit("do", command)
        self._clean_event(was_clean)
        return True

    def undo(self) -> Optional[Command]:
        if not self.can_undo():
            return None
        was_clean = self.is_clean()
        command = self.commands[self.index - 1]
        command.undo(self.product)
        self.index -= 1
        self._after(command)
        self._emit("undo", command)
        self._clean_event(was_clean)
        return command

    def redo(self) -> Optional[Command]:
        if not self.can_redo():
            return None
        was_clean = self.is_clean()
        command = self.commands[self.index]
        command.do(self.product)
        self.index += 1
        self._after(command)
        self._emit("redo", command)
        self._clean_event(was_clean)
        return command

    def _clean_event(self, was_clean):
        if was_clean != self.is_clean():
            self._emit("clean")

    # state
    def can_undo(self) -> bool:
        return self.index > 0

    def can_redo(self) -> bool:
        return self.index < len(self.commands)

    def undo_text(self) -> str:
        return self.commands[self.index - 1].text if self.can_undo() else ""

    def redo_text(self) -> str:
        return self.commands[self.index].text if self.can_redo() else ""

    def is_clean(self) -> bool:
        return self.index == self.clean_index

    def set_clean(self) -> None:
        was_clean = self.is_clean()
        self.clean_index = self.index
        self._clean_event(was_clean)

    def reset_clean(self) -> None:
        """Leave the clean state for good (a recovered document: never saved as it is)."""
        was_clean = self.is_clean()
        self.clean_index = -1
        self._clean_event(was_clean)

    def clear(self) -> None:
        self.commands = []
        self.index = 0
        self.clean_index = 0
        self._problems = None
        self._emit("clear")
