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

from .model import CLOSURE, CONTACT, Product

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
    """Every SPEC §2 matrix of the product; ``servo_table`` maps (item, tool) → servo cost."""
    servo_table = servo_table or {}
    comps = product.component_ids()
    fasts = product.fastener_ids()
    subs = product.subassembly_ids()
    tools = product.tool_ids()
    ci = {c: i for i, c in enumerate(comps)}
    fi = {f: i for i, f in enumerate(fasts)}
    si = {s: i for i, s in enumerate(subs)}
    ti = {t: i for i, t in enumerate(tools)}
    n, v, m, h = len(comps), len(fasts), len(subs), len(tools)

    u_closure = np.zeros((n, n))
    u_contact = np.zeros((n, n))
    c_base = {t: np.zeros((n, n)) for t in tools}
    c_full = {t: np.zeros((n, n)) for t in tools}
    for u in product.unions:
        a, b = u.between
        j, k = ci[a], ci[b]
        if u.kind == CLOSURE:
            u_closure[j, k] = 1
        elif u.kind == CONTACT:
            u_contact[j, k] = u_contact[k, j] = 1
        for t, cost in u.costs.items():
            for mover, row, col in ((a, j, k), (b, k, j)):
                s = servo_table.get((mover, t), 0.0)
                if math.isfinite(s):
                    c_base[t][row, col] += cost
                    c_full[t][row, col] += cost + s

    F = np.zeros((n, v))
    cf = np.zeros((v, h))
    cf_base = np.zeros((v, h))
    for f in product.fasteners:
        for c in f.fastens:
            F[ci[c], fi[f.id]] = 1
        for t, cost in f.costs.items():
            s = servo_table.get((f.id, t), 0.0)
            if math.isfinite(s):
                cf_base[fi[f.id], ti[t]] = cost
                cf[fi[f.id], ti[t]] = cost + s

    A = np.zeros((n, m))
    A_f = np.zeros((v, m))
    A_m = np.zeros((m, m))
    for s in product.subassemblies:
        for x in s.members:
            if x in ci:
                A[ci[x], si[s.id]] = 1
            elif x in fi:
                A_f[fi[x], si[s.id]] = 1
            elif x in si:
                A_m[si[x], si[s.id]] = 1

    return Matrices(
        components=comps, fasteners=fasts, subassemblies=subs, tools=tools,
        U_closure=u_closure, U_contact=u_contact, U=u_closure + u_contact, F=F, A=A,
        A_fasteners=A_f, A_assemblies=A_m, C=c_full, C_fasteners=cf, C_base=c_base,
        C_fasteners_base=cf_base,
    )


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
