"""The matrices of the paper's Table 1 (SPEC §2), as labelled numpy arrays.

Rows and columns follow file order. ``C[t][j, k]`` is the cost of the union c_j–c_k with
tool t when c_j moves: the base cost plus servo(c_j, t); 0 where the operation is
impossible (no cost for t, or a failed trajectory). ``C_fasteners[i, t]`` likewise.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field

import numpy as np

from .model import CLOSURE, CONTACT, Fastener, Product, Subassembly, Union

FORMAT = "disasm-matrices/1"
BINARY = ("U_closure", "U_contact", "U", "F", "A", "A_fasteners", "A_assemblies")


@dataclass
class Matrices:
    components: list
    fasteners: list
    subassemblies: list
    tools: list
    U_closure: np.ndarray
    U_contact: np.ndarray
    U: np.ndarray
    F: np.ndarray
    A: np.ndarray
    A_fasteners: np.ndarray
    A_assemblies: np.ndarray
    C: dict  # tool id -> (n × n) array
    C_fasteners: np.ndarray  # (v × h)
    C_base: dict = field(default_factory=dict)  # the same without servo, for tooltips
    C_fasteners_base: np.ndarray = None

    def labels(self, name: str):
        """(row labels, column labels) of a matrix by name ('C:tool' for a tool's C)."""
        if name.startswith("C:") or name in ("U_closure", "U_contact", "U"):
            return self.components, self.components
        return {
            "F": (self.components, self.fasteners),
            "A": (self.components, self.subassemblies),
            "A_fasteners": (self.fasteners, self.subassemblies),
            "A_assemblies": (self.subassemblies, self.subassemblies),
            "C_fasteners": (self.fasteners, self.tools),
        }[name]

    def named(self):
        """(name, array) for every matrix, C^t as 'C:tool', in the order of SPEC §5."""
        out = [(n, getattr(self, n)) for n in BINARY]
        out += [(f"C:{t}", self.C[t]) for t in self.tools]
        out.append(("C_fasteners", self.C_fasteners))
        return out


def compute_matrices(product: Product, servo_table=None) -> Matrices:
    """Every SPEC §2 matrix of the product; ``servo_table`` maps (item, tool) → servo cost.

    Works on a product with problems too: a reference to an unknown id or tool adds nothing.
    """
    servo_table = servo_table or {}
    comps = product.component_ids()
    fasts = product.fastener_ids()
    subs = product.subassembly_ids()
    tools = product.tool_ids()
    n, v, m, h = len(comps), len(fasts), len(subs), len(tools)
    mx = Matrices(
        components=comps, fasteners=fasts, subassemblies=subs, tools=tools,
        U_closure=np.zeros((n, n)), U_contact=np.zeros((n, n)), U=None, F=np.zeros((n, v)), A=np.zeros((n, m)),
        A_fasteners=np.zeros((v, m)), A_assemblies=np.zeros((m, m)), C={t: np.zeros((n, n)) for t in tools},
        C_fasteners=np.zeros((v, h)), C_base={t: np.zeros((n, n)) for t in tools}, C_fasteners_base=np.zeros((v, h)),
    )
    ix = _Indices(mx)
    _fill_unions(mx, ix, product, servo_table)
    mx.U = mx.U_closure + mx.U_contact
    for f in product.fasteners:
        _fill_fastener(mx, ix, f, servo_table)
    _fill_membership(mx, ix, product)
    return mx


class _Indices:
    """Row/column index of each label (the last one where an id repeats, as before)."""

    def __init__(self, mx: Matrices):
        self.c = {c: i for i, c in enumerate(mx.components)}
        self.f = {f: i for i, f in enumerate(mx.fasteners)}
        self.s = {s: i for i, s in enumerate(mx.subassemblies)}
        self.t = {t: i for i, t in enumerate(mx.tools)}


def _fill_unions(mx: Matrices, ix: _Indices, product: Product, servo_table, only=None):
    """Add every union's entries to U_closure, U_contact and C (base and full); with
    ``only`` (a set of (row, col)), to those cells alone. The same additions in the same
    order either way, so a partial refill gives the very numbers of a full one."""
    ci = ix.c
    for u in product.unions:
        if len(u.between) != 2:
            continue
        a, b = u.between
        j, k = ci.get(a), ci.get(b)
        if j is None or k is None:
            continue
        if only is not None and (j, k) not in only and (k, j) not in only:
            continue
        if u.kind == CLOSURE:
            if only is None or (j, k) in only:
                mx.U_closure[j, k] = 1
        elif u.kind == CONTACT:
            for cell in ((j, k), (k, j)):
                if only is None or cell in only:
                    mx.U_contact[cell] = 1
        for t, cost in u.costs.items():
            if t not in mx.C_base:
                continue
            for mover, row, col in ((a, j, k), (b, k, j)):
                if only is not None and (row, col) not in only:
                    continue
                s = servo_table.get((mover, t), 0.0)
                if math.isfinite(s):
                    mx.C_base[t][row, col] += cost
                    mx.C[t][row, col] += cost + s


def _fill_fastener(mx: Matrices, ix: _Indices, f, servo_table):
    i = ix.f[f.id]
    for c in f.fastens:
        if c in ix.c:
            mx.F[ix.c[c], i] = 1
    for t, cost in f.costs.items():
        if t not in ix.t:
            continue
        s = servo_table.get((f.id, t), 0.0)
        if math.isfinite(s):
            mx.C_fasteners_base[i, ix.t[t]] = cost
            mx.C_fasteners[i, ix.t[t]] = cost + s


def _fill_membership(mx: Matrices, ix: _Indices, product: Product):
    for s in product.subassemblies:
        col = ix.s[s.id]
        for x in s.members:
            if x in ix.c:
                mx.A[ix.c[x], col] = 1
            elif x in ix.f:
                mx.A_fasteners[ix.f[x], col] = 1
            elif x in ix.s:
                mx.A_assemblies[ix.s[x], col] = 1


def _labels_if_unchanged(mx: Matrices, product: Product):
    """The product's (component, fastener, subassembly, tool) ids when they are still the
    rows and columns of ``mx`` and none repeats (repeated ids share a row: only a full
    computation knows which wins); None otherwise."""
    labels = (product.component_ids(), product.fastener_ids(), product.subassembly_ids(), product.tool_ids())
    if labels != (mx.components, mx.fasteners, mx.subassemblies, mx.tools):
        return None
    if any(len(set(x)) != len(x) for x in labels):
        return None
    return labels


def _refill_union_cells(mx: Matrices, ix, product: Product, table, only) -> None:
    """Clear the union cells ``only`` (both orders) of U_closure, U_contact, U and every C^t,
    and fill them again from the product's unions and the servo cost ``table``."""
    for name in ("U_closure", "U_contact"):
        arr = getattr(mx, name)
        for cell in only:
            arr[cell] = 0.0
    for t in mx.tools:
        for cell in only:
            mx.C_base[t][cell] = 0.0
            mx.C[t][cell] = 0.0
    _fill_unions(mx, ix, product, table, only)
    for cell in only:
        mx.U[cell] = mx.U_closure[cell] + mx.U_contact[cell]


def update_servo(mx: Matrices, product: Product, old_table, new_table):
    """Bring ``mx`` up to date in place for a new servo cost table (the product as it was);
    returns the changed cells as update_matrices does, or None (compute them again) when
    the labels moved or too much changed for a partial refill to pay."""
    old_table, new_table = old_table or {}, new_table or {}
    labels = _labels_if_unchanged(mx, product)
    if labels is None:
        return None
    changed = {k for k in set(old_table) | set(new_table) if old_table.get(k, 0.0) != new_table.get(k, 0.0)}
    if len(changed) > max(64, len(labels[0]) // 4):
        return None
    movers = {item for item, _tool in changed}
    ix = _Indices(mx)
    only = set()
    for u in product.unions:
        if len(u.between) == 2 and (u.between[0] in movers or u.between[1] in movers):
            j, k = ix.c.get(u.between[0]), ix.c.get(u.between[1])
            if j is not None and k is not None:
                only.update(((j, k), (k, j)))
    cells = {}
    if only:
        _refill_union_cells(mx, ix, product, new_table, only)
        cells["C"] = [(r, c, r, c) for r, c in sorted(only)]
    for f in product.fasteners:
        if f.id in movers and f.id in ix.f:
            i = ix.f[f.id]
            mx.C_fasteners[i, :] = 0.0
            mx.C_fasteners_base[i, :] = 0.0
            _fill_fastener(mx, ix, f, new_table)
            cells.setdefault("C_fasteners", []).extend((i, c, i, c) for c in range(len(mx.tools)))
    return cells


# Attributes no matrix reads: an edit of only these leaves the matrices as they are.
_NOT_IN_MATRICES = {"name", "pose", "features", "change_cost", "standoff", "yaw", "route"}


def update_matrices(mx: Matrices, product: Product, servo_table, touches):
    """Bring ``mx`` (the matrices before an edit) up to date in place after an edit that
    changed ``touches`` (``commands.touches``: (obj, attr, value) triples). Returns the
    changed cells, {matrix name ("C" for every C^t): [(row0, col0, row1, col1), ...]}, or
    None when the edit is not one this can follow (compute the matrices again then).
    The numbers are exactly those compute_matrices gives."""
    labels = _labels_if_unchanged(mx, product)
    if labels is None:
        return None
    settings = (product.robot, product.camera, product.servo, product.planner, product)
    ix = _Indices(mx)
    pairs, fasteners, membership = set(), [], False
    for obj, attr, value in touches:
        if attr is None:  # a list got or lost an entry: only unions come and go in place
            if obj is not product.unions or not isinstance(value, Union):
                return None
            obj, attr = value, "costs"  # its cells, as for a change of its costs
        if attr in ("id", "between"):
            return None  # rows renamed, or a union's old ends unknown
        if isinstance(obj, Union):
            if attr in ("costs", "kind"):
                ends = [ix.c.get(x) for x in obj.between]
                if len(ends) == 2 and None not in ends:
                    pairs.add(tuple(ends))
            elif attr not in _NOT_IN_MATRICES:
                return None
        elif isinstance(obj, Fastener) and attr in ("fastens", "costs"):
            fasteners.append(obj)
        elif isinstance(obj, Subassembly) and attr == "members":
            membership = True
        elif attr in _NOT_IN_MATRICES or (attr == "explicit_sections" and obj is product):
            continue
        elif any(obj is x for x in settings[:-1]):
            continue  # robot, camera, servo and planner settings: no matrix holds them
        else:
            return None
    cells = {}
    if pairs:
        only = {(j, k) for j, k in pairs} | {(k, j) for j, k in pairs}
        _refill_union_cells(mx, ix, product, servo_table or {}, only)
        rects = [(r, c, r, c) for r, c in sorted(only)]
        for name in ("U_closure", "U_contact", "U", "C"):
            cells[name] = rects
    for f in {id(f): f for f in fasteners}.values():
        i = ix.f.get(f.id)
        if i is None:
            return None
        was = mx.F[:, i].copy()
        mx.F[:, i] = 0.0
        mx.C_fasteners[i, :] = 0.0
        mx.C_fasteners_base[i, :] = 0.0
        _fill_fastener(mx, ix, f, servo_table or {})
        # cells one by one (a view repaints a range as a whole): the F cells that changed,
        # every cost cell of the fastener (its tooltip shows the base cost, even where a
        # failed trajectory leaves the number at 0)
        for r in np.flatnonzero(was != mx.F[:, i]):
            cells.setdefault("F", []).append((int(r), i, int(r), i))
        cells.setdefault("C_fasteners", []).extend((i, c, i, c) for c in range(len(mx.tools)))
    if membership:
        for arr in (mx.A, mx.A_fasteners, mx.A_assemblies):
            arr[:] = 0.0
        _fill_membership(mx, ix, product)
        for name, arr in (("A", mx.A), ("A_fasteners", mx.A_fasteners), ("A_assemblies", mx.A_assemblies)):
            cells[name] = [(0, 0, arr.shape[0] - 1, arr.shape[1] - 1)]
    return cells


# --------------------------------------------------------------------------------------------
# Export
# --------------------------------------------------------------------------------------------
def _rows(a: np.ndarray):
    """An array as lists of rows; whole numbers as ints so 0/1 matrices read as such."""
    return [[int(x) if float(x).is_integer() else float(x) for x in row] for row in a.tolist()]


def matrices_to_json(mx: Matrices) -> dict:
    doc = {
        "format": FORMAT,
        "components": list(mx.components),
        "fasteners": list(mx.fasteners),
        "subassemblies": list(mx.subassemblies),
        "tools": list(mx.tools),
    }
    for name in BINARY:
        doc[name] = _rows(getattr(mx, name))
    doc["C"] = {t: _rows(mx.C[t]) for t in mx.tools}
    doc["C_fasteners"] = _rows(mx.C_fasteners)
    return doc


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:.6g}"


def matrix_csv(mx: Matrices, name: str) -> str:
    """One matrix as CSV: a header row of column labels, then a labelled row each."""
    arr = mx.C[name[2:]] if name.startswith("C:") else getattr(mx, name)
    rows, cols = mx.labels(name)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([""] + list(cols))
    for label, row in zip(rows, arr.tolist()):
        w.writerow([label] + [_fmt(x) for x in row])
    return buf.getvalue()


def csv_file_name(name: str) -> str:
    return (f"C_{name[2:]}" if name.startswith("C:") else name) + ".csv"


def matrix_text(mx: Matrices, name: str) -> str:
    """One matrix as an aligned text table under its name."""
    arr = mx.C[name[2:]] if name.startswith("C:") else getattr(mx, name)
    rows, cols = mx.labels(name)
    title = f"C^{name[2:]}" if name.startswith("C:") else name
    if not rows or not cols:
        return f"{title} ({len(rows)} × {len(cols)}): empty\n"
    cells = [[_fmt(x) for x in row] for row in arr.tolist()]
    lw = max(len(r) for r in rows)
    cw = [max([len(c)] + [len(cells[i][j]) for i in range(len(rows))]) for j, c in enumerate(cols)]
    out = [f"{title} ({len(rows)} × {len(cols)})"]
    out.append(" " * lw + "  " + "  ".join(c.rjust(cw[j]) for j, c in enumerate(cols)))
    for i, r in enumerate(rows):
        out.append(r.ljust(lw) + "  " + "  ".join(cells[i][j].rjust(cw[j]) for j in range(len(cols))))
    return "\n".join(out) + "\n"
