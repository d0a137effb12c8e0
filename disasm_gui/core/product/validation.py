"""The semantic rules of SPEC §1 on a Product, every problem with its document path.

``validate_product`` works on any Product (loaded from a file or edited in the GUI) and
returns a list of ``Problem``; an empty list means the product is valid. Paths use the
indices of the product's lists, which are the file's indices when the product was loaded
(``index`` maps them back when some file entries could not be read at all).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from .paths import bundled_robots, find_urdf
from .model import (
    BOX, CLOSURE, CONTACT, CYLINDER, FREE_CAMERA, INTERACTION_MODES, MESH, SPHERE, UNION_KINDS, Component, Fastener,
    Product, Subassembly, Tool, Union,
)
from .problems import Problem

ID_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*\Z")
SECTIONS = (
    ("tools", "tool"),
    ("components", "component"),
    ("fasteners", "fastener"),
    ("subassemblies", "subassembly"),
)


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


_FLOAT_INT = frozenset((float, int))


def plain_floats(values):
    """The values as a tuple of floats when every one is a plain, finite float or int (not a
    bool, as read from a file), else None: _finite of each, at once."""
    if set(map(type, values)) <= _FLOAT_INT:
        try:
            out = tuple(map(float, values))
        except OverflowError:
            return None
        if all(map(math.isfinite, out)):
            return out
    return None


def _all_finite(values) -> bool:
    """_finite of every value."""
    return plain_floats(values) is not None or all(_finite(v) for v in values)


SECTIONS_ORDER = ("ids", "tools", "poses", "shapes", "hierarchy", "fasteners", "unions", "settings")
# Sections whose problems LiveValidation may keep across an edit ("ids" and "hierarchy" with
# the look-up tables they make, kept in the memo).
REUSABLE = SECTIONS_ORDER


def validate_product(product: Product, base_dir=None, index=None, **_ignored) -> list:
    """Every rule of SPEC §1 that concerns meaning (structure is checked while reading)."""
    parts = validate_parts(product, base_dir=base_dir, index=index)
    return [p for s in SECTIONS_ORDER for p in parts[s]]


def validate_parts(product: Product, base_dir=None, index=None, keep=None, memo=None, stale=None) -> dict:
    """validate_product's problems by section (SECTIONS_ORDER). ``keep`` maps sections of
    REUSABLE to their problems as already known: those sections are taken as given.
    ``memo``: a dict kept between calls on one product whose ids and tools did not change,
    holding the look-up tables of "ids" and "hierarchy" and each union's own problems;
    ``stale``: the id() of the unions changed since."""
    keep = keep or {}
    parts = {s: [] for s in SECTIONS_ORDER}
    memo = memo if memo is not None and not index else None

    def at(section, i):
        real = index[section][i] if index and section in index else i
        return f"{section}[{real}]"

    def add(path, message):
        problems.append(Problem(message, path))

    # --- ids ------------------------------------------------------------------------------
    problems = parts["ids"]
    ctx = memo.get("ids") if memo is not None and "ids" in keep else None
    if ctx is not None:  # no id changed since: the look-up tables are as they were
        parts["ids"] = list(keep["ids"])
        owner, kind_of, tool_ids = ctx
    else:
        owner = {}  # id -> (section, index)
        kind_of = {}
        for section, kind in SECTIONS:
            for i, item in enumerate(getattr(product, section)):
                path = f"{at(section, i)}.id"
                if not item.id:
                    add(path, f"the {kind} id is missing")
                    continue
                if not ID_PATTERN.match(item.id):
                    add(path, f"id '{item.id}' is not valid: it must start with a letter or _ and hold only letters, digits, _ . -")
                if item.id in owner:
                    s, j = owner[item.id]
                    add(path, f"id '{item.id}' is already used by {at(s, j)}")
                    continue
                owner[item.id] = (section, i)
                kind_of[item.id] = kind
        tool_ids = [t.id for t in product.tools]
        if memo is not None:
            memo["ids"] = (owner, kind_of, tool_ids)

    def check_costs(costs, path):
        for tool, cost in costs.items():
            if tool not in tool_ids:
                add(f"{path}.{tool}", f"unknown tool '{tool}'")
            elif not _finite(cost) or not cost > 0:
                add(f"{path}.{tool}", f"cost must be a finite number > 0, not {cost!r}")

    def check_component_ref(ref, path, what):
        if not ref:
            add(path, f"{what} is missing")
            return False
        k = kind_of.get(ref)
        if k is None:
            add(path, f"unknown component '{ref}'")
            return False
        if k != "component":
            add(path, f"'{ref}' is a {k}, not a component")
            return False
        return True

    # --- tools ----------------------------------------------------------------------------
    problems = parts["tools"]
    if "tools" in keep:
        parts["tools"] = list(keep["tools"])
    else:
        for i, t in enumerate(product.tools):
            p = at("tools", i)
            if not _finite(t.change_cost) or t.change_cost < 0:
                add(f"{p}.change_cost", f"change_cost must be a finite number >= 0, not {t.change_cost!r}")
            if not _finite(t.standoff) or t.standoff <= 0:
                add(f"{p}.standoff", f"standoff must be a finite distance > 0 (m), not {t.standoff!r}")
            if not _finite(t.yaw):
                add(f"{p}.yaw", f"yaw must be a finite angle (rad), not {t.yaw!r}")

    # --- poses and features ---------------------------------------------------------------
    problems = parts["poses"]
    if "poses" in keep:
        parts["poses"] = list(keep["poses"])
    else:
        for section, _kind in SECTIONS[1:]:
            for i, item in enumerate(getattr(product, section)):
                p = at(section, i)
                if item.pose is not None:
                    for key in ("xyz", "rpy"):
                        vec = getattr(item.pose, key)
                        if len(vec) != 3 or not _all_finite(vec):
                            add(f"{p}.pose.{key}", f"{key} must be three finite numbers")
                if item.features is not None:
                    if len(item.features) == 0:
                        add(f"{p}.features", "features must hold at least one point")
                    for j, pt in enumerate(item.features):
                        if len(pt) != 3 or not _all_finite(pt):
                            add(f"{p}.features[{j}]", "a feature point is three finite numbers [x, y, z]")

    # --- shapes and extraction directions (SPEC §6) ----------------------------------------
    problems = parts["shapes"]
    if "shapes" in keep:
        parts["shapes"] = list(keep["shapes"])
    else:
        for section in ("components", "fasteners"):
            for i, item in enumerate(getattr(product, section)):
                problems.extend(shape_problems(item, at(section, i), base_dir))

    # --- subassemblies: members, uniqueness, cycles, emptiness -----------------------------
    problems = parts["hierarchy"]
    ctx = memo.get("hierarchy") if memo is not None and "hierarchy" in keep else None
    if ctx is not None:  # no membership changed since
        parts["hierarchy"] = list(keep["hierarchy"])
        parent, parent_path, in_cycle = ctx
    else:
        parent = {}  # member id -> subassembly id
        parent_path = {}
        for i, s in enumerate(product.subassemblies):
            p = at("subassemblies", i)
            if not s.members:
                add(f"{p}.members", f"subassembly '{s.id}' is empty: it needs at least one member")
            for j, m in enumerate(s.members):
                mp = f"{p}.members[{j}]"
                if not m:
                    add(mp, "a member id is missing")
                    continue
                k = kind_of.get(m)
                if k == "tool":
                    add(mp, f"'{m}' is a tool; only components, fasteners and subassemblies can be members")
                    continue
                if k is None:
                    add(mp, f"unknown item '{m}'")
                    continue
                if m == s.id:
                    add(mp, f"subassembly '{s.id}' lists itself as a member (a cycle in the hierarchy)")
                    continue
                if m in parent:
                    add(mp, f"'{m}' is already a member of subassembly '{parent[m]}' ({parent_path[m]}); an item belongs to one subassembly")
                    continue
                parent[m] = s.id
                parent_path[m] = mp
        # cycles: follow parents from every subassembly
        reported = set()
        for i, s in enumerate(product.subassemblies):
            seen = [s.id]
            cur = parent.get(s.id)
            while cur is not None:
                if cur == s.id:
                    cycle = frozenset(seen)
                    if cycle not in reported:
                        reported.add(cycle)
                        chain = " ⊂ ".join(seen + [s.id])
                        add(f"{at('subassemblies', i)}.members", f"the hierarchy has a cycle: {chain}")
                    break
                if cur in seen:
                    break
                seen.append(cur)
                cur = parent.get(cur)
        in_cycle = set().union(*reported) if reported else set()
        if memo is not None:
            memo["hierarchy"] = (parent, parent_path, in_cycle)

    def ancestors(item_id):
        out = []
        cur = parent.get(item_id)
        while cur is not None and cur not in out:
            out.append(cur)
            cur = parent.get(cur)
        return out

    # --- fasteners ------------------------------------------------------------------------
    problems = parts["fasteners"]
    if "fasteners" in keep:
        parts["fasteners"] = list(keep["fasteners"])
    else:
        for i, f in enumerate(product.fasteners):
            p = at("fasteners", i)
            check_costs(f.costs, f"{p}.costs")
            fparent = parent.get(f.id)
            for j, c in enumerate(f.fastens):
                if not check_component_ref(c, f"{p}.fastens[{j}]", "a fastened component id"):
                    continue
                if fparent is not None and fparent not in in_cycle and fparent not in ancestors(c):
                    add(
                        f"{p}.fastens[{j}]",
                        f"fastener '{f.id}' is a member of subassembly '{fparent}' but fastens '{c}', "
                        f"which is not inside '{fparent}'",
                    )

    # --- unions ---------------------------------------------------------------------------
    problems = parts["unions"]
    if "unions" in keep:
        parts["unions"] = list(keep["unions"])
    else:
        seen_unions = {}
        closure_edges = []  # (a, b, union index) for closures without route

        def union_alone(u, p):
            """The problems of one union by itself; its key when it can repeat another."""
            if u.kind not in UNION_KINDS:
                add(f"{p}.kind", f"kind must be 'contact' or 'closure', not {u.kind!r}")
            if u.route is not None:
                if u.kind == CONTACT:
                    add(f"{p}.route", "route is only for closures (a contact has no alternatives)")
                elif not u.route_labels() or not all(isinstance(x, str) and x for x in u.route_labels()):
                    add(f"{p}.route", "route must be a non-empty label or a list of them")
                elif len(set(u.route_labels())) != len(u.route_labels()):
                    add(f"{p}.route", "route lists a label twice")
            check_costs(u.costs, f"{p}.costs")
            if len(u.between) != 2:
                add(f"{p}.between", f"a union is between exactly two components, this lists {len(u.between)}")
                return None
            ok = [check_component_ref(c, f"{p}.between[{j}]", "a component id") for j, c in enumerate(u.between)]
            if not all(ok):
                return None
            a, b = u.between
            if a == b:
                add(f"{p}.between[1]", f"a union on one component ('{a}'): it must join two different components")
                return None
            if u.kind not in UNION_KINDS:
                return None
            return (u.kind, a, b) if u.kind == CLOSURE else (u.kind,) + tuple(sorted((a, b)))

        stale = stale or ()
        for i, u in enumerate(product.unions):
            p = at("unions", i)
            entry = memo.get(id(u)) if memo is not None else None
            if entry is None or entry[0] is not u or id(u) in stale:
                mark = len(problems)
                key = union_alone(u, p)
                if memo is not None:
                    memo[id(u)] = (u, p, problems[mark:], key)
            else:
                _, was, alone, key = entry  # the same union, unchanged, maybe at another index
                problems.extend(alone if was == p else [Problem(x.message, p + x.path[len(was):]) for x in alone])
            if key is None:
                continue
            a, b = u.between
            if key in seen_unions:
                add(p, f"the {u.kind} between '{a}' and '{b}' repeats unions[{seen_unions[key]}]")
                continue
            seen_unions[key] = i if not index else index["unions"][i]
            if u.kind == CLOSURE and u.route is None:
                closure_edges.append((a, b, i))
        cycles = memo.get("cycles") if memo is not None else None
        if cycles is None or cycles[0] != closure_edges:
            cycles = (closure_edges, _closure_cycles(closure_edges))
            if memo is not None:
                memo["cycles"] = cycles
        for cycle, i in cycles[1]:
            add(at("unions", i), "closures without routes form a cycle, so none of them can come out: " + " closes ".join(cycle))

    # --- robot, camera, servo, planner ----------------------------------------------------
    problems = parts["settings"]
    if "settings" in keep:
        parts["settings"] = list(keep["settings"])
    else:
        robot = product.robot
        if robot.type == FREE_CAMERA:
            if robot.start is None:
                add("robot.start", "a free camera needs a start pose {xyz, rpy}")
        else:
            if not robot.urdf:
                add("robot.urdf", "urdf is missing")
            elif find_urdf(robot.urdf, base_dir) is None:
                names = ", ".join(bundled_robots()) or "none"
                add("robot.urdf", f"no bundled robot named '{robot.urdf}' (bundled: {names}) and no such file next to the product")
            if not robot.tip_frame:
                add("robot.tip_frame", "tip_frame is missing")
            if not all(_finite(v) for v in robot.home):
                add("robot.home", "home must be a list of finite joint angles")
        cam = product.camera
        for key in ("fx", "fy"):
            v = getattr(cam, key)
            if not _finite(v) or v <= 0:
                add(f"camera.{key}", f"{key} must be a focal length > 0 (pixels), not {v!r}")
        for key in ("cx", "cy"):
            if not _finite(getattr(cam, key)):
                add(f"camera.{key}", f"{key} must be a finite number")
        for key in ("width", "height"):
            v = getattr(cam, key)
            if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
                add(f"camera.{key}", f"{key} must be a whole number of pixels > 0, not {v!r}")
        servo = product.servo
        for key, low, strict in (("gain", 0, True), ("dt", 0, True), ("tolerance", 0, True),
                                 ("k_r", 0, False), ("k_v", 0, False), ("weight", 0, False)):
            v = getattr(servo, key)
            bad = not _finite(v) or (v <= low if strict else v < low)
            if bad:
                add(f"servo.{key}", f"{key} must be a finite number {'>' if strict else '>='} {low}, not {v!r}")
        if not isinstance(servo.max_iterations, int) or servo.max_iterations < 0:
            add("servo.max_iterations", f"max_iterations must be a whole number >= 0, not {servo.max_iterations!r}")
        if servo.interaction not in INTERACTION_MODES:
            add("servo.interaction", f"interaction must be one of {', '.join(INTERACTION_MODES)}, not {servo.interaction!r}")
        it = product.planner.initial_tool
        if it is not None and it not in tool_ids:
            add("planner.initial_tool", f"unknown tool '{it}'")
    return parts

def shape_problems(item, p, base_dir=None) -> list:
    """SPEC §6 rules on one item's ``shape`` and ``extract`` (``p``: its document path).
    Whether a mesh file can be read needs the geometry package: ``core.loading`` adds that
    check (``geometry.checks.mesh_problems``); here only that the file exists."""
    out = []
    shape = getattr(item, "shape", None)
    if shape is not None:
        if item.pose is None:
            out.append(Problem(f"'{item.id}' has a shape but no pose: a shape needs a pose to be placed", f"{p}.shape"))
        if shape.kind == BOX:
            if len(shape.size) != 3 or not all(_finite(v) and v > 0 for v in shape.size):
                out.append(Problem(f"box sizes must be three finite lengths > 0 (m), not {list(shape.size)}", f"{p}.shape.box"))
        elif shape.kind == SPHERE:
            if not _finite(shape.radius) or shape.radius <= 0:
                out.append(Problem(f"sphere radius must be a finite length > 0 (m), not {shape.radius!r}", f"{p}.shape.sphere"))
        elif shape.kind == CYLINDER:
            for key in ("radius", "length"):
                v = getattr(shape, key)
                if not _finite(v) or v <= 0:
                    out.append(Problem(f"cylinder {key} must be a finite length > 0 (m), not {v!r}", f"{p}.shape.cylinder.{key}"))
        elif shape.kind == MESH:
            if not _finite(shape.scale) or shape.scale <= 0:
                out.append(Problem(f"mesh scale must be a finite number > 0, not {shape.scale!r}", f"{p}.shape.scale"))
            if not shape.mesh:
                out.append(Problem("mesh file name is empty", f"{p}.shape.mesh"))
            else:
                path = Path(shape.mesh)
                if not path.is_absolute() and base_dir is not None:
                    path = Path(base_dir) / path
                if not path.is_file():
                    out.append(Problem(f"mesh file not found: {shape.mesh}", f"{p}.shape.mesh"))
    extract = getattr(item, "extract", None)
    if extract is not None:
        for label, d in extract.items():
            if len(d) != 3 or not all(_finite(v) for v in d):
                out.append(Problem(f"extract direction '{label}' must be three finite numbers", f"{p}.extract.{label}"))
            elif not any(v != 0 for v in d):
                out.append(Problem(f"extract direction '{label}' is the zero vector: it has no direction", f"{p}.extract.{label}"))
    return out


def _closure_cycles(edges):
    """Cycles in the 'closes' graph: yields (list of ids around the cycle, union index of one edge)."""
    graph = {}
    for a, b, i in edges:
        graph.setdefault(a, []).append((b, i))
    color = {}
    found = []
    reported = set()

    for start in list(graph):
        if color.get(start):
            continue
        # iterative DFS keeping the path
        stack = [(start, iter(graph.get(start, ())))]
        path = [start]
        on_path = {start: 0}
        color[start] = 1
        edge_idx = []
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                stack.pop()
                path.pop()
                on_path.pop(node, None)
                color[node] = 2
                if edge_idx:
                    edge_idx.pop()
                continue
            b, i = nxt
            if b in on_path:
                cyc = path[on_path[b]:] + [b]
                key = frozenset(cyc)
                if key not in reported:
                    reported.add(key)
                    found.append((cyc, i))
            elif not color.get(b):
                color[b] = 1
                on_path[b] = len(path)
                path.append(b)
                edge_idx.append(i)
                stack.append((b, iter(graph.get(b, ()))))
    return found


def is_valid(product: Product, base_dir=None) -> bool:
    return not validate_product(product, base_dir=base_dir)


# --------------------------------------------------------------------------------------------
# Live validation: the problems of a product kept up to date edit by edit
# --------------------------------------------------------------------------------------------
def sections_touched(product: Product, touches):
    """The sections of validate_parts an edit can change, or None for "all of them".

    ``touches`` lists what the edit changed (``commands.touches``): ``(obj, attr, _)`` for an
    attribute set on obj, ``(lst, None, entry)`` for a list that got or lost an entry. Anything not known here to be read
    by one section only (an id, a list of items, an attribute no rule reads yet) counts as
    "all": a new rule elsewhere stays correct, just not incremental.
    """
    dirty = set()
    settings_objects = (product.robot, product.camera, product.servo, product.planner)
    for obj, attr, _entry in touches:
        if attr is None:
            if obj is product.unions:
                dirty.add("unions")
                continue
            return None
        if attr == "id":
            return None
        if attr == "name" and not isinstance(obj, Union):
            continue  # names are free text no rule reads
        if isinstance(obj, Union):
            dirty.add("unions")
        elif isinstance(obj, Tool) and attr in ("change_cost", "standoff", "yaw"):
            dirty.add("tools")
        elif isinstance(obj, (Component, Fastener, Subassembly)) and attr in ("pose", "features"):
            dirty.update(("poses", "shapes"))  # a shape needs a pose
        elif isinstance(obj, (Component, Fastener)) and attr in ("shape", "extract"):
            dirty.add("shapes")
        elif isinstance(obj, Fastener) and attr in ("fastens", "costs"):
            dirty.add("fasteners")
        elif isinstance(obj, Subassembly) and attr == "members":
            dirty.update(("hierarchy", "fasteners"))  # fasteners are checked against the hierarchy
        elif any(obj is s for s in settings_objects):
            dirty.add("settings")
        elif obj is product and attr == "explicit_sections":
            continue
        else:
            return None
    return dirty


class LiveValidation:
    """validate_product of one product, kept up to date by rechecking after each edit only
    the sections the edit touched (``recheck``). ``problems`` is always exactly what
    ``validate_product(product, base_dir)`` gives for the product as it is now."""

    def __init__(self):
        self._parts = None
        self._base_dir = None
        self._memo = {}  # validate_parts' per-union memo; valid while ids and tools stay

    @property
    def problems(self) -> list:
        return [p for s in SECTIONS_ORDER for p in self._parts[s]] if self._parts is not None else []

    def check(self, product: Product, base_dir=None) -> list:
        """Check everything."""
        self._memo = {}
        self._parts = validate_parts(product, base_dir=base_dir, memo=self._memo)
        self._base_dir = base_dir
        return self.problems

    def recheck(self, product: Product, touches, base_dir=None) -> list:
        """The problems after an edit (or its undo) that changed ``touches`` (see sections_touched)."""
        dirty = sections_touched(product, touches) if self._parts is not None else None
        if dirty is None:
            return self.check(product, base_dir)
        if base_dir != self._base_dir:
            dirty.update(("settings", "shapes"))  # URDF and mesh files are looked for there
        keep = {s: self._parts[s] for s in REUSABLE if s not in dirty}
        stale = set()
        for obj, _attr, entry in touches:
            stale.add(id(entry if _attr is None else obj))
        if len(self._memo) > 2 * len(product.unions) + 16:  # forget unions long gone
            alive = {id(u) for u in product.unions} | {"cycles", "ids", "hierarchy"}
            self._memo = {k: v for k, v in self._memo.items() if k in alive}
        self._parts = validate_parts(product, base_dir=base_dir, keep=keep, memo=self._memo, stale=stale)
        self._base_dir = base_dir
        return self.problems
