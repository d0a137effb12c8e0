"""Every SPEC §2 matrix as a QAbstractTableModel reading the document's numpy arrays.

``data()`` indexes the cached ``Matrices`` arrays directly; nothing is copied per cell.
After an edit that keeps the row and column labels (a cell, a cost, a move between
subassemblies) the model only announces ``dataChanged``: for the cells the document says
changed (``Change.cells``), else for the table; when labels change length (an item added
or deleted) it resets. Editing a cell pushes the core command
``commands.cell_command``; input the core refuses is not stored: the cell is marked (red,
the reason in its tooltip) until the next edit, and the reason goes to the status line
(``Editor.refusedInPlace``), no message box. A cost of 0 (or an empty cost cell) means the
tool cannot do it; when that takes a tool away the status line says so (``Editor.tell``).
"""

from __future__ import annotations

import math

from PySide6.QtCore import QAbstractTableModel, QModelIndex
from PySide6.QtGui import QBrush, QColor

from ..core.product.commands import (
    BINARY_MATRICES, MATRIX_SHAPES, CommandRefused, cell_command, find_union, matrix_labels,
)
from ..core.product.model import CLOSURE, CONTACT
from .roles import (
    ALIGN_CENTER, ALIGNMENT, BACKGROUND, DISPLAY, EDIT, EDITABLE, EDITABLE_CELL, HORIZONTAL, NO_FLAGS, READ_ONLY_CELL,
    TOOLTIP, VERTICAL,
)

TITLES = {
    "U_closure": "U closure",
    "U_contact": "U contact",
    "U": "U",
    "F": "F",
    "A": "A",
    "A_fasteners": "A fasteners",
    "A_assemblies": "A assemblies",
    "C": "C^t",
    "C_fasteners": "C fasteners",
}
MATRIX_NAMES = tuple(TITLES)
DESCRIPTIONS = {
    "U_closure": "U_closure[i, j] = 1: c_i closes c_j",
    "U_contact": "U_contact[i, j] = 1: c_i and c_j touch (symmetric)",
    "U": "U = U_closure + U_contact (derived, read-only)",
    "F": "F[i, j] = 1: c_i is fastened by f_j",
    "A": "A[i, j] = 1: c_i is a direct member of m_j",
    "A_fasteners": "A_fasteners[i, j] = 1: f_i is a direct member of m_j",
    "A_assemblies": "A_assemblies[i, j] = 1: m_i is a direct member of m_j",
    "C": "C^t[j, k]: cost of the union c_j–c_k with tool t when c_j moves (base + servo; blank: impossible)",
    "C_fasteners": "C_fasteners[i, t]: cost of removing f_i with tool t (base + servo; blank: impossible)",
}

ON = QBrush(QColor("#bcd3f2"))
DIAGONAL = QBrush(QColor("#e4e4e4"))
READ_ONLY = QBrush(QColor("#f2f2f2"))
SERVO = QBrush(QColor("#f7dcb4"))
COST = QBrush(QColor("#dcebd2"))
REFUSED = QBrush(QColor("#f4b6b6"))


_HOW_TO_ADD = ": double-click (or Space) to add it, or Edit › Add union… (Ctrl+Shift+U) to give its costs and route"
_ROLES = frozenset((DISPLAY, EDIT, TOOLTIP, ALIGNMENT, BACKGROUND))


def format_number(x: float) -> str:
    if math.isinf(x):
        return "∞"
    return f"{x:.4g}"


class MatrixModel(QAbstractTableModel):
    """One matrix of the document (for C: the matrix of ``tool``, chosen with set_tool)."""

    def __init__(self, editor, name: str, tool=None, parent=None):
        super().__init__(parent)
        if name not in MATRIX_SHAPES:
            raise ValueError(f"no matrix {name!r}")
        self.editor = editor
        self.name = name
        self.binary = name in BINARY_MATRICES or name == "U"
        self.square = name in ("U_closure", "U_contact", "U", "A_assemblies", "C")
        self._cache = None  # (array, base array) from the document's matrices
        self._refused = {}  # (row, col) -> why the last input there was refused
        self.tool = tool
        self._rows, self._cols = self._labels()
        if name == "C" and self.tool is None and self.editor.product.tools:
            self.tool = self.editor.product.tools[0].id
        editor.changed.connect(self._on_change)
        editor.documentReplaced.connect(self._on_replaced)

    # --- labels and arrays -----------------------------------------------------------------
    def _labels(self):
        rk, ck = MATRIX_SHAPES[self.name]
        p = self.editor.product
        return matrix_labels(p, rk), matrix_labels(p, ck)

    def row_ids(self) -> list:
        return list(self._rows)

    def column_ids(self) -> list:
        return list(self._cols)

    def set_tool(self, tool) -> None:
        """Show C of another tool (same shape: only the data changes)."""
        if self.name != "C" or tool == self.tool:
            return
        self.tool = tool
        self._cache = None
        self._announce_all()

    def _announce_all(self):
        if self._rows and self._cols:
            self.dataChanged.emit(self.index(0, 0), self.index(len(self._rows) - 1, len(self._cols) - 1))

    def _on_replaced(self, _doc):
        self.beginResetModel()
        self._refused = {}
        self._cache = None
        self._rows, self._cols = self._labels()
        if self.name == "C":
            tools = self.editor.product.tool_ids()
            self.tool = tools[0] if tools else None
        self.endResetModel()

    def _on_change(self, change):
        if change.kind not in ("edit", "servo"):
            return
        self._cache = None
        if change.kind == "edit":
            self.clear_refused()
        if change.cells is not None and (change.kind == "servo" or not change.structural):
            # no item came, went or was renamed: the labels are as they were
            for r0, c0, r1, c1 in change.cells.get(self.name, ()):
                self.dataChanged.emit(self.index(r0, c0), self.index(r1, c1))
            return
        rows, cols = self._labels()
        if self.name == "C" and self.tool not in self.editor.product.tool_ids():
            renamed = change.renamed.get(self.tool)
            tools = self.editor.product.tool_ids()
            self.tool = renamed if renamed in tools else (tools[0] if tools else None)
        if len(rows) != len(self._rows) or len(cols) != len(self._cols):
            self.beginResetModel()
            self._rows, self._cols = rows, cols
            self.endResetModel()
            return
        if rows != self._rows:
            self._rows = rows
            if rows:
                self.headerDataChanged.emit(VERTICAL, 0, len(rows) - 1)
        if cols != self._cols:
            self._cols = cols
            if cols:
                self.headerDataChanged.emit(HORIZONTAL, 0, len(cols) - 1)
        cells = getattr(change, "cells", None)
        if cells is None or change.kind != "edit":
            self._announce_all()
            return
        for r0, c0, r1, c1 in cells.get(self.name, ()):  # only what the edit changed
            self.dataChanged.emit(self.index(r0, c0), self.index(r1, c1))

    # --- QAbstractTableModel ------------------------------------------------------------------
    def rowCount(self, parent=QModelIndex()):
        return 0 if parent.isValid() else len(self._rows)

    def columnCount(self, parent=QModelIndex()):
        if parent.isValid() or (self.name == "C" and self.tool is None):
            return 0
        return len(self._cols)

    def headerData(self, section, orientation, role=DISPLAY):
        if role != DISPLAY and role != TOOLTIP:
            return None
        labels = self._cols if orientation == HORIZONTAL else self._rows
        if not 0 <= section < len(labels):
            return None
        if role == DISPLAY:
            return labels[section]
        item = self.editor.product.item(labels[section])
        return f"{labels[section]}: {item.name}" if item is not None else labels[section]

    def _square_diagonal(self, r, c) -> bool:
        return r == c and self.square

    def _arrays(self):
        """(values, base values or None) of this matrix, from the document's cache."""
        if self._cache is None:
            mx = self.editor.document.matrices()
            if self.name == "C":
                self._cache = (mx.C.get(self.tool), mx.C_base.get(self.tool))
            elif self.name == "C_fasteners":
                self._cache = (mx.C_fasteners, mx.C_fasteners_base)
            else:
                self._cache = (getattr(mx, self.name), None)
        return self._cache

    def data(self, index, role=DISPLAY):
        if role not in _ROLES or not index.isValid():
            return None
        if role == ALIGNMENT:
            return ALIGN_CENTER
        r, c = index.row(), index.column()
        arr, base = self._arrays()
        if arr is None or r >= arr.shape[0] or c >= arr.shape[1]:
            return None
        v = float(arr[r, c])
        if role == DISPLAY:
            if self.binary:
                return "1" if v else ""
            return format_number(v) if v else ""
        if role == BACKGROUND:
            if self._refused and (r, c) in self._refused:
                return REFUSED
            if r == c and self.square:
                return DIAGONAL
            if self.binary:
                return ON if v else (READ_ONLY if self.name == "U" else None)
            if v and v > base[r, c]:
                return SERVO
            return COST if v else None
        if role == EDIT:
            if self.binary:
                return int(v)
            cost = self.base_cost(r, c)
            return "" if cost is None else format_number(cost)
        if self._refused and (r, c) in self._refused:
            return f"Refused: {self._refused[r, c]}\n{self.tooltip(r, c, v)}"
        return self.tooltip(r, c, v)

    def base_cost(self, r, c):
        """The base cost (from the product) behind a C / C_fasteners cell, or None."""
        p = self.editor.product
        if self.name == "C_fasteners":
            return p.fastener(self._rows[r]).costs.get(self._cols[c])
        if self.name == "C":
            a, b = self._rows[r], self._cols[c]
            total = [u.costs[self.tool] for u in p.unions
                     if set(u.between) == {a, b} and a != b and self.tool in u.costs]
            return sum(total) if total else None
        return None

    def servo_part(self, r, c) -> float:
        """The servo cost included in a C / C_fasteners cell (0 when none)."""
        arr, base = self._arrays()
        if base is None:
            return 0.0
        v = float(arr[r, c])
        return v - float(base[r, c]) if v else 0.0

    def tooltip(self, r, c, v) -> str:
        a, b = self._rows[r], self._cols[c]
        p = self.editor.product
        if self.name == "U_closure":
            return f"{a} closes {b}" if v else f"{a} does not close {b}{_HOW_TO_ADD if a != b else ''}"
        if self.name == "U_contact":
            return f"{a} and {b} touch" if v else f"{a} and {b} do not touch{_HOW_TO_ADD if a != b else ''}"
        if self.name == "U":
            kinds = [k for k, x, y in ((CLOSURE, a, b), (CONTACT, a, b)) if find_union(p, x, y, k)]
            return f"{a} – {b}: {' + '.join(kinds) if kinds else 'no union'} (derived, read-only)"
        if self.name == "F":
            return f"{a} is fastened by {b}" if v else f"{b} does not fasten {a}"
        if self.name in ("A", "A_fasteners", "A_assemblies"):
            return f"{a} is a member of {b}" if v else f"{a} is not a member of {b}"
        tool = self.tool if self.name == "C" else b
        what = f"{a}–{b} with {tool} (moving {a})" if self.name == "C" else f"{a} with {tool}"
        base = self.base_cost(r, c)
        if base is None:
            return f"{what}: impossible (type a cost > 0 to make it possible; 0 or empty: the tool cannot)"
        servo = self.servo_part(r, c)
        if not v:
            return f"{what}: impossible (the servo trajectory fails; base {format_number(base)})"
        if servo:
            return f"{what}: base {format_number(base)} + servo {format_number(servo)} = {format_number(v)}"
        return f"{what}: {format_number(v)}"

    def flags(self, index):
        if not index.isValid():
            return NO_FLAGS
        if self.name == "U" or (self.square and index.row() == index.column()):
            return READ_ONLY_CELL
        return EDITABLE_CELL

    def setData(self, index, value, role=EDIT):
        if role != EDIT or not index.isValid():
            return False
        self.clear_refused()
        r, c = index.row(), index.column()
        before = self.base_cost(r, c) if not self.binary else None
        try:
            command = cell_command(self.editor.product, self.name, r, c, value, self.tool)
        except CommandRefused as exc:
            self.refuse_cell(index, exc.message)
            return False
        done = self.editor.push(command, in_place=True)
        if not done and self.editor.last_refusal is not None:
            self._mark(index, self.editor.last_refusal)
            return False
        if not self.binary and self.base_cost(r, c) is None:
            self.editor.tell(self._cannot_message(r, c, removed=before is not None))
        return done

    def _cannot_message(self, r, c, removed: bool) -> str:
        """What a cost of 0 (or none) in cell (r, c) means, for the status line."""
        a, b = self._rows[r], self._cols[c]
        if self.name == "C_fasteners":
            tool, what, verb = b, a, "remove"
            left = [t for t in self.editor.product.fastener(a).costs]
        else:
            tool, what, verb = self.tool, f"{a}–{b}", "separate"
            left = sorted({t for u in self.editor.product.unions if set(u.between) == {a, b} for t in u.costs})
        others = f"still possible with {', '.join(left)}" if left else f"no tool can {verb} it now"
        if removed:
            return f"Cost 0: {tool} can no longer {verb} {what} ({others})"
        return f"{tool} already cannot {verb} {what} (0 or empty: this tool cannot)"

    def refuse_cell(self, index, message: str) -> None:
        """Input for this cell was refused: mark it, and tell the editor (status line)."""
        self._mark(index, message)
        self.editor.refuse(message, in_place=True)

    def _mark(self, index, message):
        self._refused[index.row(), index.column()] = message
        self.dataChanged.emit(index, index)

    def refused_message(self, row, col):
        """Why the last input in this cell was refused (None: it was not)."""
        return self._refused.get((row, col))

    def clear_refused(self) -> None:
        marked, self._refused = self._refused, {}
        for r, c in marked:
            if r < len(self._rows) and c < len(self._cols):
                self.dataChanged.emit(self.index(r, c), self.index(r, c))

    def toggle(self, index) -> bool:
        """Flip a 0/1 cell (double click, space)."""
        if not self.binary or not (self.flags(index) & EDITABLE):
            return False
        return self.setData(index, 0 if index.data(EDIT) else 1)

    def describe(self) -> str:
        return DESCRIPTIONS[self.name]
